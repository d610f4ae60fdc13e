"""initial = "periodic": one lap of a closed path, every state and a_m periodic, replayed over laps."""
import dataclasses
import sys

import numpy as np
import pandas as pd
import pytest

from gekko_tow.errors import ScenarioError
from gekko_tow.interface.scenario import scenario_from_dict
from gekko_tow.model.paths import ConstantGroundSpeedCircle, StraightToOrbit
from gekko_tow.model.system import load_system, models_dir
from gekko_tow.model.table import TIME, joint_arrays, position_columns, vector_columns
from gekko_tow.optimisation.problem import REPLAY_LAPS, TrackingProblem
from gekko_tow.optimisation.trajectory import TrajectoryResult, solve_trajectory
from gekko_tow.simulation.replay import DRIFT_LIMIT_M, limit_violations, periodic_laps

SYSTEM = load_system("flight_test")
CALM = (0.0, 0.0, 0.0)
# A 60 m circle at 12 m/s: a 31.4 s lap, 16 steps of 1.96 s, to keep the real solve short.
SMALL = ConstantGroundSpeedCircle(60.0, 12.0, 100.0)

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib


def _scenario_data(name):
    return tomllib.loads((models_dir() / "scenarios" / f"{name}.toml").read_text(encoding="utf-8"))


def test_periodic_needs_a_closed_path_one_line_before_any_work():
    open_path = StraightToOrbit(100.0, 12.0, 100.0, 20.0)
    with pytest.raises(ScenarioError) as err:
        TrackingProblem(SYSTEM, open_path, CALM, 40.0, initial="periodic")
    message = str(err.value)
    assert "\n" not in message
    assert "TrackingProblem.initial = 'periodic'" in message
    assert "StraightToOrbit is open" in message and "'given' or 'free'" in message


def test_periodic_in_a_scenario_file_names_its_key():
    data = _scenario_data("sec5c_towin_wind0")
    data["initial"] = {"mode": "periodic"}
    with pytest.raises(ScenarioError, match=r"^initial\.mode = 'periodic' needs a closed desired path"):
        scenario_from_dict(data, "towin_periodic")
    data["initial"] = {"mode": "periodic", "lead_in": 10.0}
    with pytest.raises(ScenarioError, match="initial.lead_in applies only to mode = 'free', not 'periodic'"):
        scenario_from_dict(data, "towin_periodic")


def test_periodic_scenario_file_loads_for_a_circle():
    data = _scenario_data("sec5a_wind5_free")
    data["initial"] = {"mode": "periodic"}
    problem = scenario_from_dict(data, "sec5a_wind5_periodic").problem
    assert problem.initial == "periodic" and problem.solve_times[-1] == pytest.approx(problem.path.period)


def test_periodic_horizon_is_one_lap_in_whole_steps():
    circle = ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
    problem = TrackingProblem(SYSTEM, circle, CALM, 70.0, initial="periodic")
    times = problem.solve_times
    assert times[0] == 0.0 and times[-1] == pytest.approx(circle.period, rel=1e-12)
    assert len(times) == 27  # 52.36 s / 2 s → 26 steps of 2.014 s
    assert problem.solve_step == pytest.approx(circle.period / 26)
    assert problem.laps == REPLAY_LAPS  # 3 laps cover the 70 s
    assert dataclasses.replace(problem, duration=200.0).laps == 4
    assert dataclasses.replace(problem, initial="free").laps == 1


def test_periodic_laps_repeat_one_lap_shifted_by_its_period():
    frame = pd.DataFrame({TIME: np.linspace(0.0, 3.0, 4), "x": [0, 1, 2, 0]})
    laps = periodic_laps(frame, 3)
    assert laps[TIME].tolist() == pytest.approx([0, 1, 2, 3, 4, 5, 6, 7, 8, 9])
    assert laps["x"].tolist() == [0, 1, 2, 0, 1, 2, 0, 1, 2, 0]


@pytest.fixture(scope="module")
def periodic_calm():
    """Still air, the small circle, periodic: one real solve shared by the tests below."""
    return solve_trajectory(TrackingProblem(SYSTEM, SMALL, CALM, 40.0, initial="periodic"))


@pytest.mark.slow
def test_periodic_solution_repeats_and_replays_over_laps(periodic_calm):
    result = periodic_calm
    frame = result.frame
    assert frame[TIME].iloc[0] == 0.0 and frame[TIME].iloc[-1] == pytest.approx(SMALL.period)
    # Every state and a_m ends the lap where it starts (GEKKO's periodic objects).
    links = SYSTEM.cable.links
    positions, velocities = joint_arrays(frame, links)
    for column in (*position_columns("mothership"), *vector_columns("mothership_air_vel", "m_s"),
                   *vector_columns("mothership_acc", "m_s2")):
        assert frame[column].iloc[-1] == pytest.approx(frame[column].iloc[0], abs=1e-5)
    assert positions[:, :, -1] == pytest.approx(positions[:, :, 0], abs=1e-5)
    assert velocities[:, :, -1] == pytest.approx(velocities[:, :, 0], abs=1e-5)
    # The replay starts from the optimised state at t = 0 and flies 3 laps of it.
    assert result.start.cable.positions == pytest.approx(positions[:, :, 0])
    replayed = result.replay
    assert replayed.laps == 3 and len(replayed.lap_drift_m) == 3 and len(replayed.lap_difference_m) == 2
    assert replayed.frame[TIME].iloc[-1] == pytest.approx(3 * SMALL.period)
    assert max(replayed.lap_drift_m) == replayed.drift_m <= DRIFT_LIMIT_M
    assert max(replayed.lap_difference_m) <= DRIFT_LIMIT_M
    assert limit_violations(frame, result.problem.cv_bands, links, replayed) == []
    assert result.tracking_errors.max() < 0.5  # still air: the drogue sits on its circle


@pytest.mark.slow
def test_periodic_result_saves_its_laps(periodic_calm, tmp_path):
    loaded = TrajectoryResult.load(periodic_calm.save(tmp_path))
    assert loaded.problem == periodic_calm.problem
    for field in ("laps", "lap_drift_m", "lap_difference_m", "tracking_integral"):
        assert getattr(loaded.replay, field) == getattr(periodic_calm.replay, field)


@pytest.mark.slow
def test_a_lap_that_does_not_close_fails_its_replay(periodic_calm):
    """Doctored: a_m biased by 0.01 m/s² north, so the mothership gains 0.3 m/s a lap and the
    laps drift apart — the replay must say so, not pass it."""
    result = periodic_calm
    frame = result.frame.copy()
    frame["mothership_acc_n_m_s2"] += 0.01
    doctored = dataclasses.replace(result, frame=frame)
    replayed = doctored.run_replay()
    assert max(replayed.lap_difference_m) > DRIFT_LIMIT_M
    found = {v.quantity for v in limit_violations(frame, result.problem.cv_bands, SYSTEM.cable.links, replayed)}
    assert "drogue lap-to-lap difference" in found and "drogue replay drift" in found
