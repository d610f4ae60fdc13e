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


def test_the_jacobian_is_the_derivative_of_every_operation():
    """Each traced operation's forward derivative, against central differences of the function."""
    def build(ns, x, k):
        a = (x[0] - 2.5) / x[1]
        return [ns.sqrt(a * a + 1e-12) ** 3, -k[0] * ns.cos(x[1]) + ns.sin(x[0]) * ns.tanh(x[1]) - x[0],
                4.0, k[0] - x[1], 2.0 / x[0], -(x[0] * x[1])]

    f, jacobian = straight_line(build, (2, 1), "f"), straight_line(build, (2, 1), "df", wrt=0)
    x, k, h = [3.7, -0.3], [2.0], 1e-6
    rows = [[(f([x[0] + h * (i == 0), x[1] + h * (i == 1)], k)[j] - f([x[0] - h * (i == 0), x[1] - h * (i == 1)],
                                                                      k)[j]) / (2 * h) for i in range(2)]
            for j in range(6)]
    assert jacobian(x, k) == pytest.approx([d for row in rows for d in row], rel=1e-7, abs=1e-8)
