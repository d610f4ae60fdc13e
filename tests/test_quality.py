"""The quality gate: a converged, feasible optimum clearly worse than a reference is not a solution."""
import dataclasses
import pickle
from types import SimpleNamespace

import pytest

import gekko_tow as gt
from gekko_tow.errors import PoorLocalOptimum
from gekko_tow.optimisation import quality
from gekko_tow.optimisation.guess import fly_in
from gekko_tow.simulation.replay import DRIFT_LIMIT_M

SYSTEM = gt.load_system("flight_test").with_links(2)
CIRCLE = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
PROBLEM = gt.TrackingProblem(SYSTEM, CIRCLE, (0.0, 0.0, 0.0), 12.0)  # 12 s: floor DRIFT_LIMIT_M² x 12 = 3 m²s


def _result(tracking: float):
    """What the gate reads of a result: its problem, Φ_tracking and (for the error) its reports."""
    report = SimpleNamespace(run_folder=None, objective=tracking)
    return SimpleNamespace(problem=PROBLEM, objective_parts={"tracking": tracking}, report=report, iterations=7)


def test_the_allowance_is_twice_the_reference_or_the_drift_floor_whichever_is_larger():
    span = quality.horizon_span(PROBLEM)
    assert span == 12.0
    floor = DRIFT_LIMIT_M ** 2 * span
    assert quality.allowance(0.0, span) == floor
    assert quality.allowance(1000.0, span) == 2000.0
    assert quality.allowance(1.0, span) == 1.0 + floor


def test_a_clearly_worse_optimum_is_refused_naming_the_reference_and_both_values():
    references = [quality.Reference("the fly-in", 250.0, True), quality.Reference("a neighbour", 400.0, True)]
    assert quality.gated(_result(499.0), references) is not None  # within twice the best
    with pytest.raises(PoorLocalOptimum) as caught:
        quality.gated(_result(218455.0), references)
    err = caught.value
    assert (err.reference, err.reference_tracking, err.tracking, err.allowed) == ("the fly-in", 250.0, 218455.0, 500.0)
    assert "218455" in str(err) and "250" in str(err) and "the fly-in" in str(err) and "not a solution" in str(err)
    assert isinstance(err, gt.SolveError)
    again = pickle.loads(pickle.dumps(err))
    assert (again.reference, again.tracking) == (err.reference, err.tracking)


def test_a_reference_outside_the_limits_is_no_rival():
    assert quality.rival(_result(1e6), [quality.Reference("a guess breaking its limits", 1.0, False)]) is None


def test_a_poor_optimum_is_retried_from_the_best_reference_that_has_a_start():
    start = object()
    seen = []
    references = [quality.Reference("its own guess", 10.0, True),  # where it started: nothing to retry
                  quality.Reference("another solution", 5.0, True, start)]
    retried = quality.gated(_result(100.0), references, lambda r: seen.append(r) or "retried")
    assert retried == "retried" and [r.start for r in seen] == [start]
    with pytest.raises(PoorLocalOptimum, match="its own guess"):
        quality.gated(_result(100.0), references[:1], lambda r: pytest.fail("nothing to retry from"))


def test_references_must_solve_the_same_problem():
    other = SimpleNamespace(problem=dataclasses.replace(PROBLEM, duration=14.0), objective_parts={"tracking": 1.0})
    with pytest.raises(gt.ScenarioError, match="another problem"):
        quality.result_reference(PROBLEM, other, "reference 1")
    with pytest.raises(gt.ScenarioError, match="references"):
        gt.solve_trajectory(PROBLEM, references=("not a result",))


@pytest.mark.slow
def test_a_solve_worse_than_a_reference_is_refused_or_retried_from_it():
    """A guess flown onto a circle 30 m off fixes a start the optimum cannot recover from in 12 s
    (Φ ~6·10³ m²s, measured); a solution of the same problem from its own start tracks to
    millimetres (Φ ~4·10⁻³ m²s)."""
    good = gt.solve_trajectory(PROBLEM)
    bad = fly_in(dataclasses.replace(PROBLEM, path=dataclasses.replace(CIRCLE, center_ne=(30.0, 0.0))))
    with pytest.raises(PoorLocalOptimum, match="reference 1") as caught:
        gt.solve_trajectory(PROBLEM, guess=bad, references=(good,), retry=False)
    poor = caught.value
    assert poor.tracking > 100 * poor.allowed and poor.reference_tracking == good.objective_parts["tracking"]
    retried = gt.solve_trajectory(PROBLEM, guess=bad, references=(good,))
    assert retried.objective_parts["tracking"] <= poor.allowed
    moved = retried.start.mothership_position - poor.result.start.mothership_position
    assert abs(moved[0]) > 20  # flown from the reference's start, not the bad one 30 m north


def test_the_still_air_steady_orbit_is_a_reference_from_the_solves_start():
    start = gt.initial_guess(PROBLEM).start
    orbit = quality.steady_orbit_reference(PROBLEM, start)
    assert orbit.within_limits and orbit.tracking_m2s < 1e-3 and orbit.start.start is start  # 4e-6 measured
    assert quality.steady_orbit_reference(dataclasses.replace(PROBLEM, wind=(0.0, 3.0, 0.0)), start) is None
