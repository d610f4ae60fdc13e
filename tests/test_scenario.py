"""Scenario files: the shipped ones load and match the studies; a malformed one names its field."""
import re
import shutil

import pytest

from gekko_tow.errors import ScenarioError
from gekko_tow.interface.cli import load_study
from gekko_tow.interface.scenario import SimulationScenario, TrackingScenario, available_scenarios, load_scenario
from gekko_tow.model.paths import ConstantAirspeedCircle, StraightToOrbit
from gekko_tow.model.system import models_dir
from gekko_tow.model.table import TIME

SHORT = """\
title = "short calm orbit"
wind = [0.0, 0.0, 0.0]

[system]
model = "flight_test"

[horizon]
duration = 12.0
step = 2.0

[path]
type = "constant_ground_speed_circle"
radius = 100.0
ground_speed = 12.0
altitude = 100.0

[initial]
mode = "given"
"""

LOITER = """\
wind = [0.5, -4.0, 0.0]

[system]
model = "flight_test"
links = 1

[mothership]
type = "loiter"
center_ne = [0.0, 0.0]
radius = 100.0
altitude = 125.0
speed = 14.0

[simulation]
duration = 4.0
output_step = 0.5
rtol = 1e-6
"""


def _study(name):
    return load_study(name.split("_")[0])


def write(tmp_path, text, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_every_paper_case_is_shipped():
    names = available_scenarios()
    assert "sec3_loiter" in names
    assert {f"sec5a_wind{w}_{m}" for w in (0, 5, 10) for m in ("given", "free")} <= set(names)


@pytest.mark.parametrize("name", available_scenarios())
def test_shipped_scenarios_load(name):
    scenario = load_scenario(name)
    assert scenario.name == name and scenario.title
    kind = SimulationScenario if name.startswith("sec3") else TrackingScenario
    assert isinstance(scenario, kind)
    assert repr(load_scenario(models_dir() / "scenarios" / f"{name}.toml")) == repr(scenario)  # by path


def test_sec5a_scenarios_are_the_studys_cases():
    study = _study("sec5a_constant_ground_speed")
    cases = {c.name: c for c in study.cases()}
    for wind in (0, 5, 10):
        for mode in ("given", "free"):
            scenario = load_scenario(f"sec5a_wind{wind}_{mode}")
            case = cases[study.case_name(float(wind), mode)]
            assert scenario.problem == case.problem and scenario.tuning == case.tuning


def test_sec3_scenario_is_the_studys_loiter():
    study = _study("sec3_model_validation")
    scenario = load_scenario("sec3_loiter")
    loiter = scenario.mothership
    for key, value in study.LOITER.items():
        assert tuple(getattr(loiter, key)) == value if key in ("wind", "center_ne") \
            else getattr(loiter, key) == value, key
    assert scenario.duration is None and scenario.system.cable.links == 2
    settings = study.FULL
    assert scenario.periodic_options == {k: settings[k] for k in ("tolerance", "max_laps")}
    assert (scenario.output_step, scenario.rtol) == (settings["output_step"], settings["rtol"])
    assert scenario.cable_model.lift == "crossflow"


def test_optional_sections_are_applied(tmp_path):
    text = SHORT.replace('mode = "given"', 'mode = "free"\nlead_in = 20.0') + """
[limits]
airspeed = [11, 19]
tension_limits = true

[tuning]
nodes = 5
cv_weight = 1e4

[cable_model]
lift = "printed"
"""
    scenario = load_scenario(write(tmp_path, text))
    problem = scenario.problem
    assert (problem.initial, problem.lead_in) == ("free", 20.0)
    assert (problem.system.limits.airspeed.low, problem.system.limits.airspeed.high) == (11.0, 19.0)
    assert {"tension1", "tension2"} <= set(problem.cv_bands)
    assert (scenario.tuning.nodes, scenario.tuning.cv_weight) == (5, 1e4)
    assert (problem.cable_model.lift, problem.cable_model.slack) == ("printed", "tension_only")


def test_paper_readings_are_scenario_options(tmp_path):
    text = SHORT.replace('mode = "given"', 'mode = "given"\np_m0 = [-79, 90, -157]\nv_m0 = [-10, -8, 0]') + """
[limits]
on = "ground"

[tuning]
preset = "paper_defaults"
dcost = 0.1
"""
    scenario = load_scenario(write(tmp_path, text))
    problem, tuning = scenario.problem, scenario.tuning
    assert problem.limits_on == "ground" and "ground_speed" in problem.cv_bands
    assert (problem.p_m0, problem.v_m0) == ((-79.0, 90.0, -157.0), (-10.0, -8.0, 0.0))
    assert (tuning.nodes, tuning.mv_type, tuning.band_margin, tuning.dcost) == (2, 0, 0.0, 0.1)


def test_model_path_is_relative_to_the_scenario(tmp_path):
    (tmp_path / "vehicles").mkdir()
    shutil.copy(models_dir() / "flight_test.toml", tmp_path / "vehicles" / "my_uav.toml")
    text = SHORT.replace('model = "flight_test"', 'model = "vehicles/my_uav.toml"\nlinks = 3')
    system = load_scenario(write(tmp_path, text)).problem.system
    assert (system.name, system.cable.links) == ("my_uav", 3)


def test_other_path_types_plug_in(tmp_path):
    air = SHORT.replace("wind = [0.0, 0.0, 0.0]", "wind = [0.0, 5.0, 0.0]").replace(
        'type = "constant_ground_speed_circle"\nradius = 100.0\nground_speed = 12.0',
        'type = "constant_airspeed_circle"\nradius = 100.0\nairspeed = 12.0')
    path = load_scenario(write(tmp_path, air)).problem.path
    assert isinstance(path, ConstantAirspeedCircle) and path.wind == (0.0, 5.0, 0.0)  # the scenario's
    transition = SHORT.replace(SHORT[SHORT.index("[path]"):SHORT.index("[initial]")],
                               '[path]\ntype = "straight_to_orbit"\nt_a = 20.0\n\n')
    assert isinstance(load_scenario(write(tmp_path, transition)).problem.path, StraightToOrbit)


def test_simulation_scenario_runs(tmp_path):
    scenario = load_scenario(write(tmp_path, LOITER))
    run = scenario.run()
    frame = run.frame
    assert run.laps is None and run.final.positions.shape == run.initial.positions.shape
    assert frame[TIME].iloc[0] == 0.0 and frame[TIME].iloc[-1] == pytest.approx(4.0)
    assert len(frame) == 9


def _replace(old, new):
    return lambda text: text.replace(old, new)


MALFORMED = [  # (edit of SHORT, text the message must contain)
    ("missing key", _replace("duration = 12.0\n", ""), "horizon.duration"),
    ("unknown key", _replace("step = 2.0", "step = 2.0\nsteps = 3"), "horizon.steps"),
    ("unknown section", _replace("title =", "colour = 1\ntitle ="), "colour"),
    ("bad path type", _replace('"constant_ground_speed_circle"', '"spiral"'), "path.type = 'spiral'"),
    ("no path type", _replace('type = "constant_ground_speed_circle"\n', ""), "path.type"),
    ("non-numeric", _replace("altitude = 100.0", 'altitude = "high"'), "path.altitude = 'high' is not a number"),
    ("non-numeric step", _replace("step = 2.0", 'step = "2"'), "horizon.step"),
    ("not whole steps", _replace("duration = 12.0", "duration = 13.0"), "duration = 13.0 s is not a whole number"),
    ("negative radius", _replace("radius = 100.0", "radius = -100.0"), "radius = -100.0 m"),
    ("unknown system", _replace('"flight_test"', '"nope"'), "system.model = 'nope'"),
    ("missing system file", _replace('"flight_test"', '"nope.toml"'), "no such model file"),
    ("bad links", _replace('model = "flight_test"', 'model = "flight_test"\nlinks = 0'), "system.links = 0"),
    ("bad mode", _replace('"given"', '"guessed"'), "initial.mode = 'guessed'"),
    ("lead-in of a given state", _replace('mode = "given"', 'mode = "given"\nlead_in = 10.0'),
     "initial.lead_in"),
    ("lead-in not whole steps", _replace('mode = "given"', 'mode = "free"\nlead_in = 3.0'), "lead_in"),
    ("short wind", _replace("wind = [0.0, 0.0, 0.0]", "wind = [0.0, 0.0]"), "wind = [0.0, 0.0]"),
    ("no wind", _replace("wind = [0.0, 0.0, 0.0]", ""), "missing key wind"),
    ("wind in the path", _replace("altitude = 100.0", "altitude = 100.0\nwind = [0, 0, 0]"), "path.wind"),
    ("three-number centre", _replace("altitude = 100.0", "altitude = 100.0\ncenter_ne = [1, 2, 3]"),
     "path.center_ne"),
    ("non-boolean", _replace("altitude = 100.0", "altitude = 100.0\nclockwise = 1"), "path.clockwise = 1"),
    ("band order", lambda t: t + "[limits]\nairspeed = [30.0, 20.0]\n", "limits.airspeed"),
    ("band range", lambda t: t + "[limits]\nairspeed = [0.0, 20.0]\n", "limits.airspeed = [0.0, 20.0] m/s"),
    ("band shape", lambda t: t + "[limits]\nheading_rate = 0.3\n", "limits.heading_rate = 0.3"),
    ("tuning range", lambda t: t + "[tuning]\nnodes = 1\n", "nodes = 1"),
    ("tuning preset", lambda t: t + "[tuning]\npreset = 'gekko'\n", "tuning.preset = 'gekko'"),
    ("limits velocity", lambda t: t + "[limits]\non = 'wind'\n", "limits.on = 'wind'"),
    ("p_m0 without v_m0", _replace('mode = "given"', 'mode = "given"\np_m0 = [-79, 90, -157]'),
     "initial.v_m0"),
    ("p_m0 of a free state", _replace('mode = "given"', 'mode = "free"\np_m0 = [-79, 90, -157]\n'
                                      'v_m0 = [-10, -8, 0]'), "initial.p_m0"),
    ("short v_m0", _replace('mode = "given"', 'mode = "given"\np_m0 = [-79, 90, -157]\nv_m0 = [-10, -8]'),
     "initial.v_m0"),
    ("tuning type", lambda t: t + "[tuning]\nnodes = 4.0\n", "tuning.nodes = 4.0 is not an integer"),
    ("tuning key", lambda t: t + "[tuning]\nnode = 4\n", "tuning.node"),
    ("cable model", lambda t: t + "[cable_model]\nlift = 'sideways'\n", "lift = 'sideways'"),
    ("section not a table", lambda t: "horizon = 3\n" + t.replace("[horizon]\nduration = 12.0\nstep = 2.0\n", ""),
     "[horizon] = 3 is not a table of keys"),
    ("both kinds", lambda t: t + "[mothership]\ntype = 'loiter'\n", "either a [path]"),
    ("TOML syntax", _replace("[horizon]", "[horizon"), "invalid TOML"),
]


@pytest.mark.parametrize("edit, field", [m[1:] for m in MALFORMED], ids=[m[0] for m in MALFORMED])
def test_malformed_scenario_names_the_field(tmp_path, edit, field):
    path = write(tmp_path, edit(SHORT), "bad.toml")
    with pytest.raises(ScenarioError, match=re.escape(field)) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(f"{path}: ")
    assert "\n" not in str(caught.value)


SIMULATION_MALFORMED = [
    ("duration and until_periodic", _replace("duration = 4.0", "duration = 4.0\nuntil_periodic = true"),
     "exactly one of simulation.duration"),
    ("tolerance without until_periodic", _replace("rtol = 1e-6", "rtol = 1e-6\ntolerance = 0.1"),
     "simulation.tolerance"),
    ("output step beyond duration", _replace("output_step = 0.5", "output_step = 5.0"),
     "simulation.output_step = 5.0 s"),
    ("bad mothership type", _replace('type = "loiter"', 'type = "figure_eight"'), "mothership.type"),
    ("loiter too slow for the wind", _replace("speed = 14.0", "speed = 3.0"),
     "mothership.speed = 3.0 m/s does not beat wind = [0.5, -4.0, 0.0] m/s"),
    ("missing loiter key", _replace("radius = 100.0\n", ""), "mothership.radius"),
]


@pytest.mark.parametrize("edit, field", [m[1:] for m in SIMULATION_MALFORMED],
                         ids=[m[0] for m in SIMULATION_MALFORMED])
def test_malformed_simulation_scenario_names_the_field(tmp_path, edit, field):
    path = write(tmp_path, edit(LOITER), "bad.toml")
    with pytest.raises(ScenarioError, match=re.escape(field)):
        load_scenario(path)


def test_unknown_names_and_missing_files(tmp_path):
    with pytest.raises(ScenarioError, match="no shipped scenario named 'nope'; available: .*sec3_loiter"):
        load_scenario("nope")
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario(tmp_path / "missing.toml")


def test_sec5b_and_sec5c_scenarios_are_the_studys_cases():
    airspeed = {c.name: c for c in _study("sec5b_constant_airspeed").cases()}
    for wind in (5, 10):
        for mode in ("given", "free"):
            scenario = load_scenario(f"sec5b_wind{wind}_{mode}")
            assert repr(scenario.problem) == repr(airspeed[f"{mode}_wind{wind}"].problem)
    transition = {c.name: c for c in _study("sec5c_transition").cases()}
    for name in ("towin_wind0", "towin_wind5", "towin_wind10", "towout_wind0"):
        scenario = load_scenario(f"sec5c_{name}")
        assert repr(scenario.problem) == repr(transition[name].problem), name
