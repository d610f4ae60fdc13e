"""Every public function that takes the package's own objects checks them before any work.

A string where a TrackingProblem belongs is one line naming the function and argument
(gekko_tow.checks.typed_arguments), never an AttributeError from inside a solve.
"""
import inspect

import pytest

import gekko_tow as gt
from gekko_tow.checks import _argument_kinds
from gekko_tow.errors import ScenarioValueError


def _public_functions():
    names = [getattr(gt, n) for n in gt.__all__] + [getattr(gt.study, n) for n in gt.study.__all__]
    return [f for f in names if inspect.isfunction(f)]


def _checked_parameters(func):
    return _argument_kinds(inspect.unwrap(func), inspect.signature(func))


TYPED = [f for f in _public_functions() if _checked_parameters(f)]


def test_every_public_function_taking_package_objects_checks_them():
    unchecked = [f.__name__ for f in TYPED if not getattr(f, "__wrapped_arguments__", False)]
    assert unchecked == []
    assert len(TYPED) >= 20  # the finder itself finds them (solve_trajectory, simulate, replay, ...)


@pytest.mark.parametrize("func", TYPED, ids=lambda f: f.__name__)
def test_a_string_for_a_package_object_is_one_line_naming_the_argument(func):
    signature = inspect.signature(func)
    required = [p for p in signature.parameters.values()
                if p.default is inspect.Parameter.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    first = next(name for name in signature.parameters if name in _checked_parameters(func))
    args = ["not an object"] * max(len(required), list(signature.parameters).index(first) + 1)
    with pytest.raises(ScenarioValueError) as caught:
        func(*args)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(f"{func.__name__}.{first} = 'not an object' is not ")


def test_none_passes_where_the_annotation_allows_it_and_the_right_object_passes():
    system, model = gt.load_system("flight_test"), gt.CableModel()
    with pytest.raises(ScenarioValueError, match=r"^simulate\.initial = 3 is not a CableState or None$"):
        gt.simulate(system, None, 10.0, model=model, initial=3)
    with pytest.raises(ScenarioValueError, match=r"^simulate\.model = "):
        gt.simulate(system, None, 10.0, model="crossflow")
    cable = gt.quasi_static_cable(system, model, [0.0, 0.0, -150.0], [12.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert isinstance(cable, gt.CableState)  # right objects (keyword or not) are let through
