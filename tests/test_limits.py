"""The limits check that turns a converged but limit-breaking trajectory into LimitsViolated."""
import numpy as np
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.model.system import Band
from gekko_tow.simulation.replay import BAND_TOLERANCE, DRIFT_LIMIT_M, ReplayReport, limit_violations

BANDS = {"airspeed": Band(10.0, 20.0), "flight_path_angle": Band(-0.35, 0.35), "tension1": Band(0.0, 10.0)}


def frame(**changes) -> pd.DataFrame:
    """Five time points inside every band, 50 m up; ``changes`` replaces columns."""
    t = np.arange(-2.0, 8.0, 2.0)
    data = {"time_s": t, "airspeed_m_s": np.full(5, 15.0), "flight_path_angle_rad": np.zeros(5),
            "tension1_N": np.full(5, 5.0), "mothership_d_m": np.full(5, -100.0),
            "joint1_d_m": np.full(5, -80.0), "joint2_d_m": np.full(5, -50.0)}
    data.update(changes)
    return pd.DataFrame(data)


def replayed(table: pd.DataFrame, drift: float = 0.1, when: float = 4.0) -> ReplayReport:
    return ReplayReport(table, drift, 0.0, when, {}, 0.0)


def test_inside_the_bands_and_above_ground_is_no_violation():
    edge = 20.0 + 0.99 * BAND_TOLERANCE * 10.0  # just inside the tolerance: within the limits
    table = frame(airspeed_m_s=np.array([15, 15, edge, 15, 15.0]))
    assert limit_violations(table, BANDS, 2, replayed(table, drift=DRIFT_LIMIT_M)) == []


def test_a_cv_past_the_tolerance_says_which_by_how_much_and_when():
    table = frame(airspeed_m_s=np.array([15, 15, 20.15, 15, 15.0]),
                  flight_path_angle_rad=np.array([0, -0.5, 0, 0, 0.0]))
    found = limit_violations(table, BANDS, 2)
    assert [(v.quantity, v.where) for v in found] == [("airspeed", "nodes"), ("flight_path_angle", "nodes")]
    airspeed, angle = found
    assert airspeed.excess == pytest.approx(0.15) and airspeed.band_pct == pytest.approx(1.5)
    assert airspeed.time_s == 2.0 and airspeed.unit == "m/s"
    assert str(airspeed) == ("airspeed 0.15 m/s above its band [10, 20] m/s (1.5 % of its width) "
                             "at t = 2.0 s at the nodes")
    assert angle.excess == pytest.approx(0.15) and angle.time_s == 0.0 and angle.unit == "rad"
    assert "below its band [-0.35, 0.35] rad" in str(angle)


def test_the_replay_is_checked_too_and_drift_is_a_violation():
    nodes = frame()
    fine = frame(tension1_N=np.array([5, 5, 5, 11.0, 5]))
    found = limit_violations(nodes, BANDS, 2, replayed(fine, drift=DRIFT_LIMIT_M + 0.3, when=6.0))
    assert [(v.quantity, v.where) for v in found] == [("tension1", "replay"), ("drogue replay drift", "replay")]
    tension, drift = found
    assert tension.unit == "N" and tension.band_pct == pytest.approx(10.0) and tension.time_s == 4.0
    assert drift.excess == pytest.approx(0.3) and drift.time_s == 6.0
    assert str(drift) == "drogue replay drift 0.3 m over its 0.5 m limit at t = 6.0 s in the replay"


def test_below_ground_is_a_violation_for_the_mothership_and_every_joint():
    table = frame(mothership_d_m=np.array([-100, -100, 3.0, -100, -100]),
                  joint2_d_m=np.array([-50, -50, -50, -50, 243.0]))
    found = limit_violations(table, BANDS, 2)
    assert [(v.quantity, v.excess, v.time_s) for v in found] == [("mothership altitude", 3.0, 2.0),
                                                                 ("joint2 altitude", 243.0, 6.0)]
    assert found[1].band_pct is None and "243 m below the ground" in str(found[1])


def test_limits_violated_is_a_solve_error_naming_every_violation():
    class Result:  # the two fields LimitsViolated reads, as a TrajectoryResult has them
        iterations = 31
        report = type("Report", (), {"run_folder": None, "objective": 2.5})()
    violations = limit_violations(frame(airspeed_m_s=np.full(5, 32.0)), BANDS, 2)
    error = gt.LimitsViolated(Result(), violations)
    assert isinstance(error, gt.SolveError) and error.violations == tuple(violations)
    assert str(error) == ("limits violated: airspeed 12 m/s above its band [10, 20] m/s (120.0 % of its "
                          "width) at t = -2.0 s at the nodes (IPOPT converged in 31 iterations, but this "
                          "trajectory is not a solution)")
