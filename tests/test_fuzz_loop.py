"""gekko-tow fly and the public functions of the closed loop and the plant under hostile input: every
limit that depends on the lead-in, limits.on or the plant refused before any work, in the words of the
option or key the user set; the API's typed one-line errors with the ranges of checks.py."""
import math

import numpy as np
import pytest

import gekko_tow as gt
from gekko_tow.checks import MAX_STEPS, PLANT_LINKS
from gekko_tow.errors import ScenarioError, ScenarioValueError
from gekko_tow.interface import cli
from gekko_tow.interface.scenario import scenarios_dir
from gekko_tow.optimisation.closed_loop import ClosedLoopSettings, flight_start, start_problem
from gekko_tow.simulation.plant import Plant

SYSTEM = gt.load_system("flight_test")
PROBLEM = gt.TrackingProblem(SYSTEM, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 5.0, 0.0), 20.0)
BASE = (scenarios_dir() / "sec5a_wind5_given.toml").read_text(encoding="utf-8")


def _refused(capsys, tmp_path, argv, text):
    assert cli.main(["fly", *argv, "--out", str(tmp_path / "out")]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    assert text in captured.err, captured.err
    assert "flying" not in captured.out and "open loop" not in captured.out  # before any work
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, text", [
    # a free initial state (the scenario's) flies its lead-in first: it counts
    (["sec5a_wind5_free", "--duration", "1990"], "--duration = 1990.0 s is out of range: in steps of step = 2 s "
                                                 f"and initial.lead_in = 54 s before t = 0 the solve has 1022 steps, "
                                                 f"at most {MAX_STEPS}"),
    (["sec5a_wind5_free", "--horizon", "1990"], "--horizon = 1990.0 s is out of range: in steps of step = 2 s and "
                                                "initial.lead_in = 54 s"),
    (["--duration", "2100", "--no-open-loop"], "--duration = 2100.0 s is out of range"),
    (["--duration", "3"], "--duration = 3.0 s is not a whole number"),
    (["--horizon", "2100"], "--horizon = 2100.0 s is out of range: in steps of step = 2 s the solve has 1050"),
    (["--horizon", "3"], "--horizon = 3.0 s is not a whole number"),
    (["--horizon", "7200"], "--horizon = 7200.0 s is out of range: must be in (0, 3600] s"),
    (["--duration", "0"], "--duration: '0' must be in (0, 1e6) s"),
    (["--duration", "inf"], "--duration: 'inf' must be"),
    (["--horizon", "-30"], "--horizon: '-30' must be"),
    (["--plant-links", "51"], f"--plant-links: '51' must be in [{PLANT_LINKS.low}, {PLANT_LINKS.high}]"),
    (["--plant-links", "2.5"], "--plant-links: '2.5' is not an integer"),
    (["--seed", "x"], "--seed: 'x' is not an integer"),
    (["--wind", "gusty"], "invalid choice: 'gusty'"),
    (["--tau", "nan"], "--tau: 'nan' must be 0 or"),
])
def test_fly_options_are_checked_before_any_work(capsys, tmp_path, argv, text):
    _refused(capsys, tmp_path, argv if argv[0].startswith("sec") else ["sec5a_wind5_given", *argv], text)


@pytest.mark.parametrize("edit, text", [
    (lambda s: s + '\n[limits]\non = "ground"\n', "limits.on = 'ground' is not supported in closed loop: only 'air'"),
    (lambda s: s.replace('mode = "given"', 'mode = "periodic"'), "initial.mode = 'periodic' is not flown"),
])
def test_fly_refuses_scenario_keys_the_closed_loop_cannot_fly_before_any_solve(capsys, tmp_path, edit, text):
    path = tmp_path / "case.toml"
    path.write_text(edit(BASE), encoding="utf-8")
    _refused(capsys, tmp_path, [str(path)], text)


@pytest.mark.parametrize("kwargs, text", [
    (dict(horizon=-4.0), "flight_start.horizon = -4.0 s is out of range: must be in (0, 3600] s"),
    (dict(horizon=0.0), "flight_start.horizon = 0.0 s is out of range"),
    (dict(horizon=math.nan), "flight_start.horizon = nan s is out of range"),
    (dict(horizon="30"), "flight_start.horizon = '30' is not a number"),
    (dict(horizon=True), "flight_start.horizon = True is not a number"),
    (dict(horizon=30.0, initial="open"), "flight_start.initial = 'open' is not one of 'free', 'given'"),
])
def test_flight_start_checks_its_arguments_before_any_work(kwargs, text):
    plant = Plant.in_turbulence(SYSTEM, PROBLEM.wind, None)
    with pytest.raises(ScenarioValueError) as caught:
        flight_start(PROBLEM, plant, **kwargs)
    assert text in str(caught.value)
    with pytest.raises(ScenarioValueError):
        start_problem(PROBLEM, **kwargs)


def test_the_open_loop_problem_is_refused_when_its_lead_in_makes_it_too_long():
    long = gt.TrackingProblem(SYSTEM, PROBLEM.path, PROBLEM.wind, 1990.0)
    with pytest.raises(ScenarioValueError, match="TrackingProblem.duration = 1990.0 s is out of range"):
        start_problem(long, 30.0)
    assert start_problem(long, 30.0, "given").duration == 1990.0


def test_limits_on_ground_is_refused_before_the_open_loop_solve():
    ground = gt.TrackingProblem(SYSTEM, PROBLEM.path, PROBLEM.wind, 20.0, limits_on="ground")
    with pytest.raises(ScenarioValueError, match="TrackingProblem.limits_on = 'ground' is not supported"):
        flight_start(ground, Plant.in_turbulence(SYSTEM, PROBLEM.wind, None), 30.0)


@pytest.mark.parametrize("kwargs, text", [
    (dict(mean_wind=(0.0, 1e6, 0.0)), "Plant.in_turbulence.mean_wind = [0.0, 1000000.0, 0.0] m/s is out of range: "
                                      "its magnitude 1e+06 m/s must be in [0, 50] m/s"),
    (dict(mean_wind=(0.0, math.nan, 0.0)), "Plant.in_turbulence.mean_wind"),
    (dict(mean_wind=(0.0, 5.0)), "Plant.in_turbulence.mean_wind = (0.0, 5.0) is not a list of 3 numbers"),
    (dict(mean_wind="calm"), "Plant.in_turbulence.mean_wind = 'calm' is not a list of 3 numbers"),
    (dict(links=0), "Plant.in_turbulence.links = 0 is out of range: must be an integer in [1, 50]"),
    (dict(links=5.0), "Plant.in_turbulence.links = 5.0 is not an integer"),
    (dict(altitude=-100.0), "Plant.in_turbulence.altitude = -100.0 m is out of range: must be in [10, 10000] m"),
    (dict(altitude=1e9), "Plant.in_turbulence.altitude"),
])
def test_plant_in_turbulence_checks_its_arguments(kwargs, text):
    arguments = dict(mean_wind=(0.0, 5.0, 0.0), intensity="moderate") | kwargs
    with pytest.raises(ScenarioValueError) as caught:
        Plant.in_turbulence(SYSTEM, **arguments)
    assert text in str(caught.value) and "\n" not in str(caught.value)


def test_a_plant_in_a_wind_beyond_the_scenario_range_is_refused():
    with pytest.raises(ScenarioValueError, match=r"Plant.mean_wind = \[1000000.0, 0.0, 0.0\] m/s is out of range"):
        Plant(SYSTEM, (1e6, 0.0, 0.0))


@pytest.mark.parametrize("options, text", [
    ("abc", "ClosedLoopSettings.solver_options = 'abc' is not a list of 'name value' strings"),
    (("tol",), "ClosedLoopSettings.solver_options = ('tol',) is not a list"),
    ((5,), "ClosedLoopSettings.solver_options"),
    (None, "ClosedLoopSettings.solver_options = None"),
])
def test_closed_loop_settings_check_the_solver_options(options, text):
    with pytest.raises(ScenarioValueError) as caught:
        ClosedLoopSettings(solver_options=options)
    assert text in str(caught.value)
    assert ClosedLoopSettings(solver_options=["tol  1e-6"]).solver_options == ("tol 1e-6",)


@pytest.mark.parametrize("kwargs", [dict(horizon=-1.0), dict(wind="gusty"), dict(max_iter=0), dict(feedback=2.0),
                                    dict(time_budget=math.inf), dict(gust_memory=-1.0)])
def test_closed_loop_settings_refuse_the_rest_in_one_line(kwargs):
    with pytest.raises(ScenarioError) as caught:
        ClosedLoopSettings(**kwargs)
    assert "\n" not in str(caught.value) and next(iter(kwargs)) in str(caught.value)


class _Junk:
    pass


SURFACE_CALLS = {  # every public callable of the new surfaces, one argument at a time given junk
    "read_waypoints.file": lambda j: _read_waypoints(j),
    "WaypointPath.file": lambda j: gt.WaypointPath(j, ground_speed=10.0),
    "load_sweep.source": lambda j: gt.load_sweep(j),
    "sweep_from_dict.data": lambda j: gt.sweep_from_dict(j, "x"),
    "sweep_from_dict.folder": lambda j: gt.sweep_from_dict({"base": "x.toml", "grid": {"path.radius": [80.0]}}, "x", j),
    "solve_case.case": lambda j: gt.solve_case(j),
    "run_sweep.sweep": lambda j: gt.run_sweep(j, "never"),
    "apply.data": lambda j: _sweep_module().apply(j, {}),
    "apply.values": lambda j: _sweep_module().apply({}, j),
    "binding_limits.result": lambda j: _sweep_module().binding_limits(j),
    "TrajectoryResult.load.directory": lambda j: gt.TrajectoryResult.load(j),
    "check_closed_loop.problem": lambda j: _closed_loop().check_closed_loop(j),
    "start_problem.problem": lambda j: start_problem(j, 30.0),
    "flight_start.problem": lambda j: flight_start(j, Plant(SYSTEM, (0.0, 0.0, 0.0)), 30.0),
    "flight_start.plant": lambda j: flight_start(PROBLEM, j, 30.0),
    "fly_closed_loop.problem": lambda j: gt.fly_closed_loop(j, j),
    "Plant.system": lambda j: Plant(j, (0.0, 0.0, 0.0)),
    "Plant.mean_wind": lambda j: Plant(SYSTEM, j),
    "Plant.in_turbulence.intensity": lambda j: Plant.in_turbulence(SYSTEM, (0.0, 0.0, 0.0), j),
    "WindEstimator.settings": lambda j: gt.WindEstimator(j, PROBLEM, Plant(SYSTEM, (0.0, 5.0, 0.0))),
    "WindEstimator.problem": lambda j: gt.WindEstimator(ClosedLoopSettings(), j, Plant(SYSTEM, (0.0, 5.0, 0.0))),
    "WindEstimator.plant": lambda j: gt.WindEstimator(ClosedLoopSettings(), PROBLEM, j),
    "ExactSensors.plant": lambda j: gt.ExactSensors(j, 2),
    "ExactSensors.links": lambda j: gt.ExactSensors(Plant(SYSTEM, (0.0, 5.0, 0.0)), j),
    "Flight.plant": lambda j: gt.Flight(j, None, PROBLEM.path, 2.0),
    "Flight.step": lambda j: gt.Flight(Plant(SYSTEM, (0.0, 5.0, 0.0)), _state(), PROBLEM.path, j),
    "fly_closed_loop.sensors": lambda j: gt.fly_closed_loop(PROBLEM, Plant(SYSTEM, (0.0, 5.0, 0.0)), sensors=j),
    "fly_closed_loop.estimator": lambda j: gt.fly_closed_loop(PROBLEM, Plant(SYSTEM, (0.0, 5.0, 0.0)), estimator=j),
}
NONE_IS_THE_DEFAULT = {"Plant.in_turbulence.intensity": "calm air", "fly_closed_loop.sensors": "ExactSensors",
                       "fly_closed_loop.estimator": "the settings' WindEstimator"}


def _state():
    plant = Plant(SYSTEM, (0.0, 5.0, 0.0))
    pm, vg = np.array([0.0, 0.0, -150.0]), np.array([14.0, 5.0, 0.0])
    return plant.start(0.0, pm, vg, np.zeros(3), gt.quasi_static_cable(SYSTEM, plant.model, pm, vg, plant.mean_wind))


def _read_waypoints(j):
    from gekko_tow.model.fitted import read_waypoints
    return read_waypoints(j)


def _sweep_module():
    from gekko_tow.interface import sweep
    return sweep


def _closed_loop():
    from gekko_tow.optimisation import closed_loop
    return closed_loop


@pytest.mark.parametrize("junk", [_Junk(), None, -1, [1], "", "\0"],
                         ids=["object", "None", "-1", "list", "empty", "NUL"])
@pytest.mark.parametrize("where", list(SURFACE_CALLS))
def test_the_new_surfaces_callables_refuse_junk_with_a_typed_line(tmp_path, monkeypatch, where, junk):
    monkeypatch.chdir(tmp_path)
    if junk is None and where in NONE_IS_THE_DEFAULT:
        pytest.skip(f"None is {NONE_IS_THE_DEFAULT[where]}, a value accepted")
    try:
        SURFACE_CALLS[where](junk)
    except gt.GekkoTowError as err:
        assert "\n" not in str(err)
    else:
        pytest.fail(f"{where} accepted {junk!r}")
    assert list(tmp_path.iterdir()) == []  # nothing written (run_sweep's "never" included)
