"""The tracing namespace: arithmetic recorded once and compiled, what it refuses."""
import math

import pytest

from gekko_tow.model.straight_line import straight_line


def test_the_compiled_function_is_the_traced_arithmetic_in_order():
    def build(ns, x, k):
        a = (x[0] - 2.5) / x[1]
        unused = ns.tanh(x[0]) * 7.0  # noqa: F841 (no output reads it: not compiled)
        return [ns.sqrt(a * a + 1e-12) ** 3, -k[0] * ns.cos(x[1]) + ns.sin(0.5), 4.0]

    f = straight_line(build, (2, 1), "example")
    x, k = [3.7, -0.3], [2.0]
    a = (x[0] - 2.5) / x[1]
    assert f(x, k) == [math.sqrt(a * a + 1e-12) ** 3, -k[0] * math.cos(x[1]) + math.sin(0.5), 4.0]
    assert "_tanh" not in f.__code__.co_names


def test_physics_that_branches_on_the_state_cannot_be_traced():
    with pytest.raises(TypeError, match="no truth value"):
        straight_line(lambda ns, x: [x[0] if x[0] else 1.0], (1,), "branching")
    with pytest.raises(TypeError):
        straight_line(lambda ns, x: [max(x[0], 0.0)], (1,), "ordered")
