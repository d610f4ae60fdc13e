"""The result object (save, load, replay again), the ``extend`` hook and its altitude floor."""
import json

import numpy as np
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.interface.scenario import scenarios_dir
from gekko_tow.optimisation import archive
from gekko_tow.optimisation.extensions import extension_violations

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


def test_scenario_files_set_the_solver_options(tmp_path):
    base = (scenarios_dir() / "sec5a_wind0_free.toml").read_text(encoding="utf-8")
    path = tmp_path / "x.toml"
    path.write_text(base + '\n[tuning]\nsolver_options = ["mu_strategy monotone", "tol 1e-7"]\nmv_dcost_slope = 0.1\n')
    tuning = gt.load_scenario(str(path)).tuning
    assert tuning.solver_options == ("mu_strategy monotone", "tol 1e-7") and tuning.mv_dcost_slope == 0.1
    path.write_text(base + '\n[tuning]\nsolver_options = "tol 1e-7"\n')
    with pytest.raises(gt.ScenarioError, match="tuning.solver_options = 'tol 1e-7' is not a list"):
        gt.load_scenario(str(path))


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
def test_extend_may_add_a_hard_inequality_that_binds(plain):
    """An inequality's slack is a degree of freedom: the hook's equations join after the COLDSTART pass
    (a simulation, DOF 0), so they constrain the optimisation without breaking the pass."""
    def floor(m, variables):
        m.Equation(-variables.mothership_position[2] >= 150.0)

    bound = gt.solve_trajectory(PROBLEM, extend=floor)
    lowest = float((-bound.frame["mothership_d_m"]).min())
    assert float((-plain.frame["mothership_d_m"]).min()) < 145.0  # unconstrained, it sinks below the bound
    assert lowest == pytest.approx(150.0, abs=1e-3)  # held, and binding


@pytest.mark.slow
def test_altitude_floor_binds_and_the_replay_honours_it(plain, floored):
    assert FLOOR.shortfall_m(plain.frame) > 5.0  # the unconstrained solution breaks the floor
    assert FLOOR.shortfall_m(floored.frame) == 0.0
    assert FLOOR.shortfall_m(floored.replay.frame) == 0.0
    lowest = (-floored.frame["mothership_d_m"]).min()
    assert lowest < FLOOR.min_altitude_m + 2 * FLOOR.margin_m  # binding: it flies down to the floor
    assert floored.replay.drift_m <= gt.DRIFT_LIMIT_M
    # The floor is a limit like the built-in ones: solve_trajectory checked it (floored did not raise), and
    # on the unconstrained trajectory the same check reports it broken, at the nodes and in the replay.
    broken = extension_violations(FLOOR, plain.frame, plain.replay)
    assert [v.where for v in broken] == ["nodes", "replay"]
    assert all(v.quantity == "mothership altitude" and v.excess > 5.0 for v in broken)
    assert extension_violations(FLOOR, floored.frame, floored.replay) == []


# ---- Saving and loading a result ----

@pytest.mark.parametrize("path, options", [
    (CIRCLE, dict(limits_on="ground")),
    (gt.ConstantAirspeedCircle(100.0, 12.0, 100.0, (0.0, 5.0, 0.0), center_ne=(10.0, -5.0)), dict(initial="free")),
    (gt.StraightToOrbit(t_a=20.0), dict(p_m0=(30.0, 100.0, -120.0), v_m0=(-12.0, 0.0, 0.0))),
    (gt.OrbitToStraight(t_b=40.0, exit_theta=1.0), {}),
])
def test_problem_and_tuning_round_trip_through_plain_data(path, options):
    wind = getattr(path, "wind", (0.0, 5.0, 0.0))
    problem = gt.TrackingProblem(SYSTEM.with_links(3), path, wind, 60.0, tension_limits=True,
                                 cable_model=gt.CableModel(lift="printed", slack="linear"), **options)
    data = json.loads(json.dumps(archive.problem_to_dict(problem)))
    assert archive.problem_from_dict(data) == problem
    tuning = gt.MPCTuning(nodes=3, mv_type=0, solver_options=("mu_strategy monotone", "tol 1e-7"), mv_dcost_slope=0.1)
    assert archive.tuning_from_dict(json.loads(json.dumps(archive.tuning_to_dict(tuning)))) == tuning


@pytest.mark.parametrize("scenario", ["racetrack_wind0", "waypoints_loop"])
def test_shipped_patterns_and_waypoint_paths_round_trip_by_value(scenario):
    """A waypoint path is stored as its fitted curve: the same positions, and no file needed."""
    problem = gt.load_scenario(scenario).problem
    data = json.loads(json.dumps(archive.problem_to_dict(problem)))
    loaded = archive.problem_from_dict(data)
    assert loaded.system == problem.system and loaded.wind == problem.wind
    t = np.linspace(-30.0, 200.0, 47)
    assert np.array_equal(gt.sample(loaded.path, t), gt.sample(problem.path, t))


def test_unknown_path_types_and_damaged_files_are_refused(tmp_path):
    with pytest.raises(gt.ScenarioError, match="cannot be stored"):
        archive.path_to_dict(object())
    with pytest.raises(gt.ResultFileError, match="no such saved result file"):
        gt.TrajectoryResult.load(tmp_path)
    (tmp_path / "result.json").write_text('{"format": "gekko_tow.TrajectoryResult", "version": 99}')
    with pytest.raises(gt.ResultFileError, match="version 2"):
        gt.TrajectoryResult.load(tmp_path)
    (tmp_path / "result.json").write_text('{"format": "gekko_tow.TrajectoryResult", "version": 2}')
    with pytest.raises(gt.ResultFileError, match="damaged"):
        gt.TrajectoryResult.load(tmp_path)


@pytest.mark.slow
def test_saved_result_reloads_plots_summarises_and_replays_again(floored, tmp_path):
    from matplotlib.figure import Figure

    floored.save(tmp_path / "run")
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["replay.csv", "result.json", "trajectory.csv"]
    loaded = gt.TrajectoryResult.load(tmp_path / "run")
    pd.testing.assert_frame_equal(loaded.frame, floored.frame, check_exact=True)
    pd.testing.assert_frame_equal(loaded.replay.frame, floored.replay.frame, check_exact=True)
    assert loaded.to_pandas() is loaded.frame
    assert loaded.problem == floored.problem and loaded.tuning == floored.tuning
    for state in ("initial", "start"):
        a, b = getattr(loaded, state), getattr(floored, state)
        assert np.array_equal(a.mothership_position, b.mothership_position)
        assert np.array_equal(a.cable.positions, b.cable.positions)
        assert np.array_equal(a.cable.velocities, b.cable.velocities)
    assert (loaded.objective, loaded.objective_parts, loaded.presolve, loaded.report, loaded.extension) == \
        (floored.objective, floored.objective_parts, floored.presolve, floored.report, floored.extension)
    assert loaded.extension.startswith("AltitudeFloor(min_altitude_m=150.0")
    assert gt.summarize(loaded) == gt.summarize(floored)
    figures = [gt.plots.plot_trajectory(loaded.frame),
               gt.plots.plot_limits(loaded.frame, loaded.problem.cv_bands, replay=loaded.replay.frame),
               gt.plots.plot_acceleration(loaded.frame)]
    for k, figure in enumerate(figures):
        assert isinstance(figure, Figure)
        figure.savefig(tmp_path / f"figure{k}.png")
    again = loaded.run_replay()  # the same integration from the same stored inputs
    assert again.drift_m == pytest.approx(floored.replay.drift_m, abs=1e-9)
    assert np.abs(again.frame.to_numpy() - floored.replay.frame.to_numpy()).max() < 1e-9
