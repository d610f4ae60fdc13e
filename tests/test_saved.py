"""One on-disk format: the folders of ``solve`` and ``fly`` are saved results that load, flights save
and load exactly, and ``gekko-tow animate`` draws them (GIF, 3-D HTML) or refuses bad input in one line.

No solve: the trajectory is the library's fly-in guess over 6 s (2 links, still air), replayed; the
flights fly its accelerations open loop through a 4-link plant in moderate turbulence for 6 s.  The
format and the drawings do not care where the numbers came from, and this keeps the file quick.
"""
import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from test_fuzz_results import JUNK, _leaves, _set
from test_scenario import SHORT

import gekko_tow as gt
from gekko_tow.errors import ResultFileError, ScenarioValueError
from gekko_tow.interface import cli
from gekko_tow.model.mothership import flight_variables
from gekko_tow.optimisation.closed_loop import FlightResult, FlightStart, _plant_state, fly_open_loop
from gekko_tow.optimisation.report import SolveReport
from gekko_tow.reporting import animation
from gekko_tow.reporting.flights import write_flights
from gekko_tow.reporting.saved import load_saved
from gekko_tow.simulation.plant import Plant

SYSTEM = gt.load_system("flight_test").with_links(2)
PROBLEM = gt.TrackingProblem(SYSTEM, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 0.0, 0.0), 6.0)
ACCELERATION = [f"mothership_acc_{axis}_m_s2" for axis in "ned"]


@pytest.fixture(scope="module")
def result():
    guess = gt.initial_guess(PROBLEM)
    frame = guess.frame.copy()
    frame[ACCELERATION] = np.asarray(guess.accelerations, dtype=float).T  # the a_m the replay flies
    for axis, values in zip("ned", gt.sample(PROBLEM.path, frame["time_s"].to_numpy())):
        frame[f"mothership_air_vel_{axis}_m_s"] = frame[f"mothership_vel_{axis}_m_s"]  # still air
        frame[f"desired_{axis}_m"] = values
    air, accel = frame[[f"mothership_vel_{a}_m_s" for a in "ned"]].to_numpy().T, frame[ACCELERATION].to_numpy().T
    for column, values in flight_variables(air, accel, SYSTEM.atmosphere.gravity).items():
        frame[column] = values  # airspeed, flight-path angle … as the solver's table has them
    report = SolveReport(iterations=3, wall_time_s=0.5, solver_time_s=0.25, objective=12.5, status="ok",
                         run_folder=None)
    made = gt.TrajectoryResult(PROBLEM, gt.MPCTuning(), frame, guess.start, guess.start, 12.5,
                               {"tracking": 1.0, "moves": 0.5}, report, report, 1.0, None, None, {"guess": 0.1})
    return gt.TrajectoryResult(**{**{f: getattr(made, f) for f in made.__dataclass_fields__},
                                  "replay": made.run_replay(output_step=0.2)})


@pytest.fixture(scope="module")
def flight(result):
    plant = Plant.in_turbulence(SYSTEM, PROBLEM.wind, "moderate", seed=3, links=4, altitude=100.0)
    state = _plant_state(plant, PROBLEM, result.initial, result.frame[ACCELERATION].to_numpy()[0])
    return fly_open_loop(PROBLEM, plant, FlightStart(state, None, result))


def _one_line(capsys, argv, code=2):
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_the_solve_folder_is_a_saved_result_that_loads(result, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "solve_trajectory", lambda problem, tuning, keep_folder: result)
    scenario = tmp_path / "short.toml"
    scenario.write_text(SHORT, encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["solve", str(scenario), "--out", str(out)]) == 0, capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == [
        "result.json", "short_accel.png", "short_limits.png", "short_replay.csv", "short_summary.csv",
        "short_summary.md", "short_tension.png", "short_tracking.png", "short_trajectory.csv", "short_views.png"]
    loaded = gt.TrajectoryResult.load(out)
    pd.testing.assert_frame_equal(loaded.frame, result.frame, check_exact=True)
    pd.testing.assert_frame_equal(loaded.replay.frame, result.replay.frame, check_exact=True)
    assert loaded.problem == result.problem and gt.summarize(loaded) == gt.summarize(result)
    # still the tables a spreadsheet opens
    assert pd.read_csv(out / "short_trajectory.csv")["time_s"].tolist() == result.frame["time_s"].tolist()
    assert pd.read_csv(out / "short_summary.csv")["scenario"].tolist() == ["short"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "short.toml"]  # no scratch left


def test_a_flight_saves_and_loads_exactly(flight, tmp_path):
    assert flight.flight["wind_e_m_s"].std() > 0.1  # gusts: the plant's wind moves
    folder = flight.save(tmp_path / "flight")
    assert sorted(p.name for p in folder.iterdir()) == ["flight.csv", "flight.json", "steps.csv"]
    loaded = FlightResult.load(folder)
    pd.testing.assert_frame_equal(loaded.flight, flight.flight, check_exact=True)
    # the open loop records no iterations (None); a table stores that as an empty cell, read as NaN
    steps = flight.steps.astype({"iterations": float})
    pd.testing.assert_frame_equal(loaded.steps, steps, check_exact=True)
    assert (loaded.label, loaded.bands, loaded.step, loaded.stopped, loaded.info) == \
        (flight.label, flight.bands, flight.step, flight.stopped, flight.info)
    assert json.dumps(loaded.summary()) == json.dumps(flight.summary())  # NaN equal to NaN


def test_a_damaged_flight_is_refused_in_one_line(flight, tmp_path):
    folder = flight.save(tmp_path / "flight")
    table = folder / "flight.csv"
    table.write_bytes(table.read_bytes().replace(b"0.", b"1.", 1))
    with pytest.raises(ResultFileError, match="SHA-256 differs") as caught:
        FlightResult.load(folder)
    assert str(table) in str(caught.value) and "\n" not in str(caught.value)
    folder = flight.save(tmp_path / "flight")
    index = json.loads((folder / "flight.json").read_text(encoding="utf-8"))
    index["bands"]["airspeed"] = [20.0, "10"]
    (folder / "flight.json").write_text(json.dumps(index), encoding="utf-8")
    with pytest.raises(ResultFileError, match=r"damaged saved flight: bands.airspeed = \[20.0, '10'\]"):
        FlightResult.load(folder)
    with pytest.raises(ResultFileError, match="no such saved flight file"):
        FlightResult.load(tmp_path)


def test_the_fly_folder_holds_saved_flights_that_animate_reads(flight, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(animation, "MAX_FRAMES", 4)
    out = tmp_path / "x_fly"
    out.mkdir()
    write_flights({"closed_loop": flight, "open_loop": flight}, out, "x_fly", "two flights")
    assert set(load_saved(out)) == {"x_fly_closed_loop", "x_fly_open_loop"}
    assert cli.main(["animate", str(out), "--out", str(tmp_path / "pictures")]) == 0, capsys.readouterr().err
    written = sorted(p.name for p in (tmp_path / "pictures").iterdir())
    mp4 = "x_fly_closed_loop_animation.mp4" in written
    assert written == sorted(f"x_fly_{label}_{kind}" for label in ("closed_loop", "open_loop")
                             for kind in ("animation.gif", "3d.html", *(("animation.mp4",) if mp4 else ())))
    with Image.open(tmp_path / "pictures" / "x_fly_open_loop_animation.gif") as gif:
        assert gif.n_frames == 4 and gif.size == (720, 400)
    assert ("no ffmpeg" in capsys.readouterr().out) == (not mp4)


def test_animate_draws_a_trajectory_gif_and_a_self_contained_3d_view(result, flight, tmp_path):
    (gif,) = [p for p in animation.write_animation(result, tmp_path, "r", frames=5) if p.suffix == ".gif"]
    with Image.open(gif) as image:
        assert image.n_frames == 5
        first, last = np.asarray(image.convert("RGB")), None
        image.seek(4)
        last = np.asarray(image.convert("RGB"))
    assert (first != last).any()  # the system moves
    html = animation.write_view(flight, tmp_path / "f.html").read_text(encoding="utf-8")
    assert "<script src=" not in html and "plotly" in html.lower()  # plotly.js inside: opens offline
    figure = animation.view_3d(flight)
    names = [trace.name for trace in figure.data]
    assert names[:3] == ["desired path", "mothership", "drogue"] and names.count(names[3]) == animation.SNAPSHOTS
    assert names[-1] == "wind at mothership" and figure.layout.scene.aspectmode == "data"
    drogue = figure.data[2]
    assert np.allclose(drogue.z, -flight.flight["drogue_d_m"]) and np.allclose(drogue.x, flight.flight["drogue_e_m"])
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary file left


@pytest.mark.parametrize("make, text", [
    (lambda d: d / "missing", "missing: no such folder"),
    (lambda d: (d / "file.txt").write_text("x") and d / "file.txt", "is not a folder"),
    (lambda d: d, "holds no saved result (result.json) and no saved flight"),
    (lambda d: (d / "result.json").write_text("{") and d, "not a saved trajectory result (invalid JSON"),
    (lambda d: (d / "f").mkdir() or (d / "f" / "flight.json").write_text('{"format": 1}') and d,
     "not a saved flight of format"),
])
def test_bad_result_dir_is_one_line_before_any_work(make, text, tmp_path, capsys):
    folder = tmp_path / "in"
    folder.mkdir()
    target = make(folder)
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    err = _one_line(capsys, ["animate", str(target)])
    assert err.startswith("gekko-tow animate: error: ") and text in err, err
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before  # nothing written


def test_bad_animate_out_is_one_line_before_loading(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    err = _one_line(capsys, ["animate", str(tmp_path / "missing"), "--out", str(tmp_path / "file")])
    assert "--out" in err and "exists and is not a directory" in err
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


def test_a_flight_that_stopped_at_once_saves_loads_and_is_refused_by_animate(flight, tmp_path, capsys):
    stopped = dataclasses.replace(flight, flight=pd.DataFrame(), steps=flight.steps.iloc[:1],
                                  stopped="the cable went non-physical at t = 0.0 s")
    loaded = FlightResult.load(stopped.save(tmp_path / "stopped"))
    assert loaded.flight.empty and loaded.stopped == stopped.stopped and len(loaded.steps) == 1
    err = _one_line(capsys, ["animate", str(tmp_path / "stopped")])
    assert "the open loop flight has 0 time points: nothing to animate" in err
    assert sorted(p.name for p in (tmp_path / "stopped").iterdir()) == ["flight.csv", "flight.json", "steps.csv"]


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_value_of_flight_json_given_junk_is_loaded_or_refused_in_one_line(flight, tmp_path_factory, data):
    folder = flight.save(tmp_path_factory.mktemp("fuzz") / "flight")
    index = json.loads((folder / "flight.json").read_text(encoding="utf-8"))
    where = data.draw(st.sampled_from([p for p in _leaves(index) if p[0] not in ("format", "version")]))
    _set(index, where, data.draw(JUNK))
    (folder / "flight.json").write_text(json.dumps(index), encoding="utf-8")
    try:
        loaded = FlightResult.load(folder)
    except ResultFileError as err:
        assert "\n" not in str(err) and str(folder) in str(err)
    else:  # accepted only where the junk is a value of the right kind: the tables still match exactly
        pd.testing.assert_frame_equal(loaded.flight, flight.flight, check_exact=True)


@pytest.mark.parametrize("directory", [5, None, b"run", ["run"], ""])
def test_flight_load_and_save_refuse_an_argument_that_is_no_path(flight, directory):
    for call in (FlightResult.load, flight.save):
        with pytest.raises(ScenarioValueError, match=r"FlightResult\.(load|save)\.directory = .* is not a path"):
            call(directory)
