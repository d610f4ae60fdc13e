"""The command line under malformed and absurd input: exit 2 before any work, one line naming the key
or option, no traceback, and nothing left in --out or the temp folder.

None of these cases reaches a solver: each must be refused by validation (a case that slipped
through would start a solve and blow the time budget of this file, a few seconds).
"""
import math
import os
import subprocess
import sys
import tempfile

import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_scenario import LOITER, SHORT

from gekko_tow.checks import ALTITUDE, RADIUS, SPEED
from gekko_tow.errors import ScenarioError
from gekko_tow.interface import cli
from gekko_tow.interface.scenario import scenario_from_dict


def _set(old, new):
    def edit(text):
        assert old in text, old
        return text.replace(old, new)
    return edit


def _add(lines):
    return lambda text: text + "\n" + lines + "\n"


AIRSPEED_PATH = _set('type = "constant_ground_speed_circle"\nradius = 100.0\nground_speed = 12.0',
                     'type = "constant_airspeed_circle"\nradius = 100.0\nairspeed = 12.0')


def _path(lines):
    return _set('type = "constant_ground_speed_circle"\nradius = 100.0\nground_speed = 12.0\naltitude = 100.0',
                lines)


SCENARIO_CASES = [  # (id, edit of SHORT, text the one line must contain)
    ("radius huge", _set("radius = 100.0", "radius = 1e9"), "path.radius = 1000000000.0 m is out of range"),
    ("radius negative", _set("radius = 100.0", "radius = -1.0"), "path.radius"),
    ("radius nan", _set("radius = 100.0", "radius = nan"), "path.radius = nan"),
    ("radius inf", _set("radius = 100.0", "radius = inf"), "path.radius = inf"),
    ("radius text", _set("radius = 100.0", 'radius = "big"'), "path.radius = 'big' is not a number"),
    ("radius bool", _set("radius = 100.0", "radius = true"), "path.radius = True is not a number"),
    ("radius array", _set("radius = 100.0", "radius = [100.0]"), "path.radius"),
    ("radius table", _set("radius = 100.0", "radius = {r = 1}"), "path.radius"),
    ("radius date", _set("radius = 100.0", "radius = 1979-05-27"), "path.radius"),
    ("ground speed 1e6", _set("ground_speed = 12.0", "ground_speed = 1e6"), "path.ground_speed"),
    ("ground speed 0", _set("ground_speed = 12.0", "ground_speed = 0"), "path.ground_speed"),
    ("altitude negative", _set("altitude = 100.0", "altitude = -5.0"), "path.altitude"),
    ("altitude 1e300", _set("altitude = 100.0", "altitude = 1e300"), "path.altitude"),
    ("centre far", _set("altitude = 100.0", "altitude = 100.0\ncenter_ne = [1e12, 0.0]"), "path.center_ne"),
    ("centre short", _set("altitude = 100.0", "altitude = 100.0\ncenter_ne = [0.0]"), "path.center_ne"),
    ("centre text", _set("altitude = 100.0", "altitude = 100.0\ncenter_ne = 'x'"), "path.center_ne"),
    ("theta0 nan", _set("altitude = 100.0", "altitude = 100.0\ntheta0 = nan"), "path.theta0"),
    ("theta0 huge", _set("altitude = 100.0", "altitude = 100.0\ntheta0 = 1e9"), "path.theta0"),
    ("clockwise int", _set("altitude = 100.0", "altitude = 100.0\nclockwise = 1"), "path.clockwise"),
    ("links float 1e20", _set('model = "flight_test"', 'model = "flight_test"\nlinks = 1e20'), "system.links"),
    ("links int 1e20", _set('model = "flight_test"', 'model = "flight_test"\nlinks = 100000000000000000000'),
     "system.links"),
    ("links zero", _set('model = "flight_test"', 'model = "flight_test"\nlinks = 0'), "system.links"),
    ("links 21", _set('model = "flight_test"', 'model = "flight_test"\nlinks = 21'), "system.links"),
    ("links bool", _set('model = "flight_test"', 'model = "flight_test"\nlinks = true'), "system.links"),
    ("step 1e-300", _set("step = 2.0", "step = 1e-300"), "horizon.step"),
    ("step zero", _set("step = 2.0", "step = 0.0"), "horizon.step"),
    ("step negative", _set("step = 2.0", "step = -2.0"), "horizon.step"),
    ("step nan", _set("step = 2.0", "step = nan"), "horizon.step"),
    ("duration 1e300", _set("duration = 12.0", "duration = 1e300"), "horizon.duration"),
    ("duration not whole", _set("duration = 12.0", "duration = 13.0"), "horizon.duration = 13.0 s is not a whole"),
    ("duration zero", _set("duration = 12.0", "duration = 0.0"), "horizon.duration"),
    ("too many steps", _set("duration = 12.0\nstep = 2.0", "duration = 3600.0\nstep = 0.1"),
     "horizon.duration = 3600.0 s is out of range: in steps of horizon.step = 0.1 s"),
    ("wind 100", _set("wind = [0.0, 0.0, 0.0]", "wind = [100.0, 0.0, 0.0]"), "wind = [100.0, 0.0, 0.0] m/s"),
    ("wind 30", _set("wind = [0.0, 0.0, 0.0]", "wind = [0.0, 30.0, 0.0]"), "wind = [0.0, 30.0, 0.0] m/s"),
    ("wind 15 beats the fly-in", _set("wind = [0.0, 0.0, 0.0]", "wind = [0.0, 15.0, 0.0]"),
     "wind = [0.0, 15.0, 0.0] m/s is too strong for the fly-in"),
    ("wind short", _set("wind = [0.0, 0.0, 0.0]", "wind = [0.0, 0.0]"), "wind = [0.0, 0.0]"),
    ("wind nan", _set("wind = [0.0, 0.0, 0.0]", "wind = [nan, 0.0, 0.0]"), "wind = [nan, 0.0, 0.0]"),
    ("wind text", _set("wind = [0.0, 0.0, 0.0]", 'wind = "east"'), "wind = 'east'"),
    ("wind bools", _set("wind = [0.0, 0.0, 0.0]", "wind = [true, false, false]"), "wind = [True, False, False]"),
    ("wind overflow", _set("wind = [0.0, 0.0, 0.0]", "wind = [1e308, 1e308, 0.0]"), "wind = [1e+308, 1e+308"),
    ("mode unknown", _set('mode = "given"', 'mode = "guessed"'), "initial.mode = 'guessed'"),
    ("mode int", _set('mode = "given"', "mode = 1"), "initial.mode = 1"),
    ("lead-in negative", _set('mode = "given"', 'mode = "free"\nlead_in = -1.0'), "initial.lead_in = -1.0"),
    ("lead-in huge", _set('mode = "given"', 'mode = "free"\nlead_in = 1e9'), "initial.lead_in = 1000000000.0"),
    ("lead-in not whole", _set('mode = "given"', 'mode = "free"\nlead_in = 3.0'), "initial.lead_in = 3.0 s"),
    ("path type unknown", _set('"constant_ground_speed_circle"', '"spiral"'), "path.type = 'spiral'"),
    ("path type int", _set('"constant_ground_speed_circle"', "5"), "path.type = 5"),
    ("airspeed against 11.99 m/s", lambda t: AIRSPEED_PATH(t).replace("wind = [0.0, 0.0, 0.0]",
                                                                      "wind = [0.0, 11.99, 0.0]"),
     "path.airspeed = 12.0 m/s does not beat wind = [0.0, 11.99, 0.0] m/s"),
    ("airspeed 1e6", lambda t: AIRSPEED_PATH(t).replace("airspeed = 12.0", "airspeed = 1e6"), "path.airspeed"),
    ("t_a negative", _path('type = "straight_to_orbit"\nt_a = -1.0'), "path.t_a = -1.0"),
    ("start_ne three", _path('type = "straight_to_orbit"\nstart_ne = [1.0, 2.0, 3.0]'), "path.start_ne"),
    ("exit_theta text", _path('type = "orbit_to_straight"\nexit_theta = "north"'), "path.exit_theta = 'north'"),
    ("transition against 45 m/s", lambda t: _path('type = "straight_to_orbit"')(t).replace(
        "wind = [0.0, 0.0, 0.0]", "wind = [0.0, 45.0, 0.0]"), "wind = [0.0, 45.0, 0.0] m/s makes the path unflyable"),
    ("band reversed", _add("[limits]\nairspeed = [20.0, 10.0]"), "limits.airspeed = [20.0, 10.0]"),
    ("band zero airspeed", _add("[limits]\nairspeed = [0.0, 20.0]"), "limits.airspeed = [0.0, 20.0] m/s"),
    ("band nan", _add("[limits]\nheading_rate = [nan, 1.0]"), "limits.heading_rate = [nan, 1.0]"),
    ("tension flag text", _add("[limits]\ntension_limits = 'yes'"), "limits.tension_limits = 'yes'"),
    ("nodes 100", _add("[tuning]\nnodes = 100"), "tuning.nodes = 100"),
    ("max_time inf", _add("[tuning]\nmax_time = inf"), "tuning.max_time = inf"),
    ("max_iter float", _add("[tuning]\nmax_iter = 1e9"), "tuning.max_iter = 1000000000.0 is not an integer"),
    ("cv_weight negative", _add("[tuning]\ncv_weight = -1.0"), "tuning.cv_weight = -1.0"),
    ("dcost bool", _add("[tuning]\ndcost = true"), "tuning.dcost = True"),
    ("band_margin half", _add("[tuning]\nband_margin = 0.5"), "tuning.band_margin = 0.5"),
    ("slack smoothing zero", _add("[cable_model]\nslack_smoothing = 0.0"), "cable_model.slack_smoothing = 0.0"),
    ("lift int", _add("[cable_model]\nlift = 3"), "cable_model.lift = 3"),
    ("model /dev/zero", _set('model = "flight_test"', 'model = "/dev/zero"'), "system.model = '/dev/zero'"),
    ("model int", _set('model = "flight_test"', "model = 5"), "system.model = 5"),
    ("model empty", _set('model = "flight_test"', 'model = ""'), "system.model = ''"),
    ("model directory", _set('model = "flight_test"', 'model = "folder.toml"'), "system.model = 'folder.toml'"),
    ("model fifo", _set('model = "flight_test"', 'model = "pipe.toml"'), "system.model = 'pipe.toml'"),
    ("title int", _set('title = "short calm orbit"', "title = 5"), "title = 5 is not a string"),
    ("key with a newline", _add('"bogus\\nkey" = 1'), "unknown key 'initial.bogus\\nkey'"),
    ("unknown key", _set("step = 2.0", "step = 2.0\nsteps = 3"), "horizon.steps"),
    ("unknown section", _add("[colour]\nred = 1"), "unknown key colour in the file"),
    ("section not a table", lambda t: "horizon = 3\n" + t.replace("[horizon]\nduration = 12.0\nstep = 2.0\n", ""),
     "[horizon] = 3 is not a table of keys"),
    ("deep nesting", lambda t: "x = " + "[" * 50_000 + "]" * 50_000 + "\n" + t, "nested too deeply"),
    ("TOML syntax", _set("[horizon]", "[horizon"), "invalid TOML"),
    ("too big", lambda t: t + "# " + "x" * (1 << 20) + "\n", "is larger than 1048576 bytes"),
]

SIMULATION_CASES = [  # (id, edit of LOITER, text)
    ("duration 1e9", _set("duration = 4.0", "duration = 1e9"), "simulation.duration = 1000000000.0 s"),
    ("output step 1e-9", _set("output_step = 0.5", "output_step = 1e-9"), "simulation.output_step = 1e-09 s"),
    ("too many samples", _set("duration = 4.0\noutput_step = 0.5", "duration = 90000.0\noutput_step = 0.5"),
     "simulation.output_step = 0.5 s is out of range: simulation.duration = 90000 s would give"),
    ("too many laps", _set("duration = 4.0", "until_periodic = true\nmax_laps = 1000"), "simulation.max_laps = 1000"),
    ("rtol zero", _set("rtol = 1e-6", "rtol = 0.0"), "simulation.rtol = 0.0"),
    ("tolerance negative", _set("duration = 4.0", "until_periodic = true\ntolerance = -1.0"),
     "simulation.tolerance = -1.0 m"),
    ("loiter too slow", _set("speed = 14.0", "speed = 3.0"), "mothership.speed = 3.0 m/s does not beat wind"),
    ("loiter radius 1e9", _set("radius = 100.0", "radius = 1e9"), "mothership.radius = 1000000000.0 m"),
    ("speed reference", _set("speed = 14.0", "speed = 14.0\nspeed_reference = 'water'"),
     "mothership.speed_reference = 'water'"),
    ("until_periodic text", _set("duration = 4.0", "until_periodic = 'yes'"), "simulation.until_periodic = 'yes'"),
]


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A working folder with odd files, TMPDIR (and tempfile's cache of it) pointed at a private folder."""
    work, temp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    temp.mkdir()
    os.mkfifo(work / "pipe.toml")
    (work / "folder.toml").mkdir()
    monkeypatch.setenv("TMPDIR", str(temp))
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.chdir(work)
    return work, temp


def _refused(capsys, sandbox, argv, text):
    """``main(argv)`` exits 2 with one line containing ``text``, no traceback, and leaves nothing behind."""
    work, temp = sandbox
    before = sorted(p.name for p in work.iterdir())
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    assert captured.err.startswith("gekko-tow") and text in captured.err, captured.err
    assert "solving" not in captured.out and "simulating" not in captured.out
    assert sorted(p.name for p in work.iterdir()) == before  # no --out, no staging folder, no results/
    assert list(temp.iterdir()) == []                        # no GEKKO run folder


@pytest.mark.parametrize("edit, text", [c[1:] for c in SCENARIO_CASES], ids=[c[0] for c in SCENARIO_CASES])
def test_malformed_solve_scenario_is_refused(capsys, sandbox, edit, text):
    path = sandbox[0] / "case.toml"
    path.write_text(edit(SHORT), encoding="utf-8")
    _refused(capsys, sandbox, ["solve", str(path), "--out", str(sandbox[0] / "out")], text)


@pytest.mark.parametrize("edit, text", [c[1:] for c in SIMULATION_CASES], ids=[c[0] for c in SIMULATION_CASES])
def test_malformed_simulation_scenario_is_refused(capsys, sandbox, edit, text):
    path = sandbox[0] / "case.toml"
    path.write_text(edit(LOITER), encoding="utf-8")
    _refused(capsys, sandbox, ["simulate", str(path), "--out", str(sandbox[0] / "out")], text)


OPTION_CASES = [  # (id, argv, text); "case.toml" is a valid scenario, "afile" a file in the working folder
    ("out is a file", ["solve", "case.toml", "--out", "afile"], "--out = 'afile' exists and is not a directory"),
    ("out under a file", ["solve", "case.toml", "--out", "afile/sub"], "--out = 'afile/sub' lies under 'afile'"),
    ("out empty", ["solve", "case.toml", "--out", ""], "--out = '' is empty"),
    ("out in /proc", ["solve", "case.toml", "--out", "/proc/gekko_tow_out"], "--out = '/proc/gekko_tow_out' cannot"),
    ("out /dev/null", ["solve", "case.toml", "--out", "/dev/null"], "--out = '/dev/null' exists and is not a dir"),
    ("out a fifo", ["solve", "case.toml", "--out", "pipe.toml"], "--out = 'pipe.toml' exists and is not a dir"),
    ("out name too long", ["solve", "case.toml", "--out", "a" * 300], "--out = 'aaaa"),
    ("out nul", ["solve", "case.toml", "--out", "a\x00b"], "--out = 'a\\x00b' is not a usable path"),
    ("default out under a file", ["solve", "results.toml"], "--out = 'results/results' lies under 'results'"),
    ("simulate out is a file", ["simulate", "loiter.toml", "--out", "afile"], "--out = 'afile' exists"),
    ("reproduce out is a file", ["reproduce", "--out", "afile"], "--out = 'afile' exists and is not a directory"),
    ("reproduce out under a file", ["reproduce", "--out", "afile/x/y"], "--out = 'afile/x/y' lies under 'afile'"),
    ("jobs zero", ["reproduce", "--jobs", "0"], "--jobs: 0 is out of range: must be an integer in [1, 64]"),
    ("jobs huge", ["reproduce", "--jobs", "1000000"], "--jobs: 1000000 is out of range"),
    ("jobs text", ["reproduce", "--jobs", "many"], "--jobs: 'many' is not an integer"),
    ("jobs 5000 digits", ["reproduce", "--jobs", "9" * 5000], "--jobs"),
    ("only unknown", ["reproduce", "--only", "sec9"], "--only 'sec9': unknown study sec9"),
    ("no scenario", ["solve"], "SCENARIO"),
    ("unknown option", ["solve", "case.toml", "--fast"], "unrecognized arguments: --fast"),
    ("scenario is a fifo", ["solve", "pipe.toml"], "pipe.toml: is not a regular file"),
    ("scenario is a folder", ["solve", "folder.toml"], "folder.toml: is a directory"),
    ("scenario /dev/zero", ["solve", "/dev/zero"], "/dev/zero: is not a regular file"),
    ("scenario missing", ["solve", "missing.toml"], "missing.toml: no such scenario file"),
    ("shipped name unknown", ["solve", "sec9_nothing"], "no shipped scenario named 'sec9_nothing'"),
    ("wrong command", ["solve", "loiter.toml"], "run it with gekko-tow simulate"),
]


@pytest.mark.parametrize("argv, text", [c[1:] for c in OPTION_CASES], ids=[c[0] for c in OPTION_CASES])
def test_bad_option_is_refused(capsys, sandbox, argv, text):
    work = sandbox[0]
    (work / "case.toml").write_text(SHORT, encoding="utf-8")
    (work / "results.toml").write_text(SHORT, encoding="utf-8")
    (work / "loiter.toml").write_text(LOITER, encoding="utf-8")
    (work / "afile").write_text("", encoding="utf-8")
    (work / "results").write_text("a file where the default output folder would go", encoding="utf-8")
    if argv[0] == "reproduce":  # would run every study if the check came after the work
        argv = argv + (["--only", "sec3"] if "--only" not in argv else [])
    _refused(capsys, sandbox, argv, text)


def test_enough_cases():
    assert len(SCENARIO_CASES) + len(SIMULATION_CASES) + len(OPTION_CASES) >= 100


RANGED_KEYS = [("radius", RADIUS), ("ground_speed", SPEED), ("altitude", ALTITUDE)]


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_value_outside_a_path_range_is_refused(capsys, sandbox, data):
    key, rule = data.draw(st.sampled_from(RANGED_KEYS))
    value = data.draw(st.one_of(
        st.floats(max_value=rule.low, exclude_max=True), st.floats(min_value=rule.high, exclude_min=True),
        st.sampled_from(["nan", "inf", "-inf", "true", '"1"', "[1.0]", "{}"])))
    old = {"radius": "radius = 100.0", "ground_speed": "ground_speed = 12.0", "altitude": "altitude = 100.0"}[key]
    path = sandbox[0] / "case.toml"
    path.write_text(SHORT.replace(old, f"{key} = {value!r}" if isinstance(value, float) else f"{key} = {value}"),
                    encoding="utf-8")
    _refused(capsys, sandbox, ["solve", str(path), "--out", str(sandbox[0] / "out")], f"path.{key} = ")


@pytest.mark.parametrize("argv, text", [
    (["solve", "pipe.toml"], "pipe.toml: is not a regular file"),
    (["solve", "case.toml", "--out", "afile"], "--out = 'afile' exists and is not a directory"),
    (["simulate", "deep.toml"], "nested too deeply"),
])
def test_module_entry_point_refuses_in_one_line(tmp_path, argv, text):
    work, temp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    temp.mkdir()
    os.mkfifo(work / "pipe.toml")
    (work / "case.toml").write_text(SHORT.replace("radius = 100.0", "radius = 1e9"), encoding="utf-8")
    (work / "afile").write_text("", encoding="utf-8")
    (work / "deep.toml").write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n", encoding="utf-8")
    before = sorted(p.name for p in work.iterdir())
    done = subprocess.run([sys.executable, "-m", "gekko_tow", *argv], cwd=work, capture_output=True, text=True,
                          timeout=60, env={**os.environ, "TMPDIR": str(temp)})
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr and text in done.stderr, done.stderr
    assert sorted(p.name for p in work.iterdir()) == before and list(temp.iterdir()) == []


JUNK = st.one_of(
    st.text(max_size=12), st.booleans(), st.datetimes(),
    st.integers(min_value=10 ** 6, max_value=10 ** 30), st.integers(min_value=-10 ** 30, max_value=-1),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300, 5e-324]),
    st.lists(st.one_of(st.integers(), st.text(max_size=3)), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3))


def _leaves(table, prefix=()):
    for key, value in table.items():
        yield (*prefix, key)
        if isinstance(value, dict):
            yield from _leaves(value, (*prefix, key))


@settings(max_examples=150, deadline=None)  # 2 000 examples held too (run once by hand)
@given(data=st.data())
def test_any_key_of_a_scenario_given_junk_is_refused_by_the_packages_error(data):
    """Any key of either kind of scenario replaced by junk, deleted, or joined by an unknown key:
    loading ends in a one-line ScenarioError naming the file, never another exception."""
    parsed = tomllib.loads(data.draw(st.sampled_from([SHORT, LOITER])))
    where = data.draw(st.sampled_from(list(_leaves(parsed))))
    table = parsed
    for key in where[:-1]:
        table = table[key]
    action = data.draw(st.sampled_from(["junk", "delete", "unknown key"]))
    if action == "junk":
        table[where[-1]] = data.draw(JUNK)
    elif action == "delete":
        del table[where[-1]]
    else:
        table[data.draw(st.text(min_size=1, max_size=8))] = data.draw(JUNK)
    try:
        scenario_from_dict(parsed, "junk")
    except ScenarioError as err:
        assert str(err).isprintable(), str(err)  # one line, whatever the junk held
    # A junk value can happen to be valid (a bool for clockwise, a text title): then it loads.


def test_a_model_path_with_a_control_character_is_refused_in_one_printable_line():
    """Found by the test above on a CI machine: the file's path was printed raw in the message."""
    parsed = tomllib.loads(SHORT)
    parsed["system"]["model"] = "/\x1f"
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(parsed, "junk")
    assert str(caught.value).isprintable() and "no such model file" in str(caught.value), str(caught.value)
