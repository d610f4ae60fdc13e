"""The ``extend`` hook and the shipped altitude floor, on short real solves."""
import numpy as np
import pytest

import gekko_tow as gt

SYSTEM = gt.load_system("flight_test")
CIRCLE = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
# 12 s into the 5 m/s orbit from the fly-in's state: unconstrained, the mothership sinks from
# 162 m to 141 m (measured), so a 150 m floor binds over the last time points.
PROBLEM = gt.TrackingProblem(SYSTEM, CIRCLE, (0.0, 5.0, 0.0), 12.0)
FLOOR = gt.altitude_floor(150.0)


class _Stop(Exception):
    pass


@pytest.fixture(scope="module")
def plain():
    return gt.solve_trajectory(PROBLEM)


@pytest.fixture(scope="module")
def floored():
    return gt.solve_trajectory(PROBLEM, extend=FLOOR)


def test_bad_extensions_are_rejected_before_any_work():
    with pytest.raises(gt.ScenarioError, match="extend"):
        gt.solve_trajectory(PROBLEM, extend="altitude_floor")
    for kwargs, key in ((dict(min_altitude_m=float("nan")), "min_altitude_m"),
                        (dict(min_altitude_m=100.0, margin_m=-1.0), "margin_m"),
                        (dict(min_altitude_m=100.0, weight=0.0), "weight")):
        with pytest.raises(gt.ScenarioError, match=key):
            gt.AltitudeFloor(**kwargs)


@pytest.mark.slow
def test_extend_sees_the_built_model_and_the_tuning_options():
    """The hook gets the model before any solve, with the tuning's solver options applied."""
    tuning = gt.MPCTuning(solver_options=("mu_strategy monotone", "max_cpu_time 100"), mv_dcost_slope=0.2)
    seen = {}

    def inspect(m, variables):
        seen.update(options=list(m.solver_options), slope=m.options.MV_DCOST_SLOPE, solver=m.options.SOLVER,
                    variables=variables)
        raise _Stop

    with pytest.raises(_Stop):
        gt.solve_trajectory(PROBLEM, tuning, extend=inspect)
    assert seen["options"] == ["mu_strategy monotone", "max_cpu_time 100"]
    assert seen["slope"] == 0.2 and seen["solver"] == 3
    v = seen["variables"]
    assert v.problem is PROBLEM and v.tuning is tuning and len(v.joint_positions) == SYSTEM.cable.links
    assert set(v.cvs) == set(PROBLEM.cv_bands) and len(v.tensions) == SYSTEM.cable.links
    assert np.array_equal(v.times, PROBLEM.solve_times)


@pytest.mark.slow
def test_altitude_floor_binds_and_the_replay_honours_it(plain, floored):
    assert FLOOR.shortfall_m(plain.frame) > 5.0  # the unconstrained solution breaks the floor
    assert FLOOR.shortfall_m(floored.frame) == 0.0
    assert FLOOR.shortfall_m(floored.replay.frame) == 0.0
    lowest = (-floored.frame["mothership_d_m"]).min()
    assert lowest < FLOOR.min_altitude_m + 2 * FLOOR.margin_m  # binding: it flies down to the floor
    assert floored.replay.drift_m <= gt.DRIFT_LIMIT_M
