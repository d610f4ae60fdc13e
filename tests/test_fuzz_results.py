"""Saved results (TrajectoryResult.save / load) under damage and tampering: every failure a typed
ResultFileError (or ScenarioValueError for an argument that is no path) in one line naming the file,
never a silent NaN, a KeyError later or an untyped exception.

The result saved is built from the library's fly-in guess (no solve): the file format does not care
where the numbers came from, and the file stays small and quick to make.
"""
import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gekko_tow as gt
from gekko_tow.errors import ResultFileError, ScenarioValueError
from gekko_tow.optimisation.report import SolveReport

SYSTEM = gt.load_system("flight_test").with_links(2)
PROBLEM = gt.TrackingProblem(SYSTEM, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 0.0, 0.0), 6.0)


@pytest.fixture(scope="module")
def result():
    guess = gt.initial_guess(PROBLEM)
    frame = guess.frame.copy()
    for axis, values in zip("ned", np.asarray(guess.accelerations, dtype=float).reshape(3, -1)):
        frame[f"mothership_acc_{axis}_m_s2"] = values  # the a_m the replay flies
        frame[f"mothership_air_vel_{axis}_m_s"] = frame[f"mothership_vel_{axis}_m_s"]  # still air
    for axis, values in zip("ned", gt.sample(PROBLEM.path, frame["time_s"].to_numpy())):
        frame[f"desired_{axis}_m"] = values
    report = SolveReport(iterations=3, wall_time_s=0.5, solver_time_s=0.25, objective=12.5, status="ok",
                         run_folder=None)
    made = gt.TrajectoryResult(PROBLEM, gt.MPCTuning(), frame, guess.start, guess.start, 12.5,
                               {"tracking": 1.0, "moves": 0.5}, report, report, 1.0, None, None, {"guess": 0.1})
    return gt.TrajectoryResult(**{**{f: getattr(made, f) for f in made.__dataclass_fields__},
                                  "replay": made.run_replay()})


@pytest.fixture
def saved(result, tmp_path):
    return result.save(tmp_path / "run")


def _refused(folder, text):
    with pytest.raises(ResultFileError, match=text) as caught:
        gt.TrajectoryResult.load(folder)
    assert "\n" not in str(caught.value) and str(folder) in str(caught.value)
    return str(caught.value)


def _edit_json(folder, edit):
    path = folder / "result.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    edit(data)
    path.write_text(json.dumps(data), encoding="utf-8")


def test_a_saved_result_loads_back_exactly(result, saved):
    assert sorted(p.name for p in saved.iterdir()) == ["replay.csv", "result.json", "trajectory.csv"]
    loaded = gt.TrajectoryResult.load(saved)
    pd.testing.assert_frame_equal(loaded.frame, result.frame, check_exact=True)
    pd.testing.assert_frame_equal(loaded.replay.frame, result.replay.frame, check_exact=True)
    assert loaded.problem == result.problem and loaded.presolve == result.presolve
    assert (loaded.objective_parts, loaded.timings, loaded.replay.drift_m) == \
        (result.objective_parts, result.timings, result.replay.drift_m)


@pytest.mark.parametrize("table", ["trajectory.csv", "replay.csv"])
@pytest.mark.parametrize("damage", ["cut mid-row", "one digit", "row dropped", "emptied", "deleted", "a directory"])
def test_a_cut_or_edited_table_is_refused(saved, table, damage):
    path = saved / table
    data = path.read_bytes()
    if damage == "cut mid-row":
        path.write_bytes(data[: data.rfind(b"\n", 0, len(data) - 1) + 7])
    elif damage == "one digit":
        k = data.index(b"1", data.index(b"\n"))
        path.write_bytes(data[:k] + b"2" + data[k + 1:])
    elif damage == "row dropped":
        path.write_bytes(data[: data.rfind(b"\n", 0, len(data) - 1) + 1])
    elif damage == "emptied":
        path.write_bytes(b"")
    elif damage == "deleted":
        path.unlink()
    else:
        path.unlink()
        path.mkdir()
    _refused(saved, {"deleted": "no such saved table file", "a directory": "is a directory"}.get(
        damage, "SHA-256 differs from the one save.. recorded"))


@pytest.mark.parametrize("edit, text", [
    (lambda d: d["problem"].update(duration=8.0), "5 time points|4 time points are not the problem's solve grid"),
    (lambda d: d["problem"].update(step=3.0), "solve grid"),
    (lambda d: d["problem"]["system"]["cable"].update(links=3), "the system has 3 links"),
    (lambda d: d["initial"].update(cable_positions=d["initial"]["cable_positions"][:1]), "states \\[1, 2\\] joints"),
    (lambda d: d.update(objective="12.5"), "objective = '12.5' is not a number"),
    (lambda d: d.update(wall_time_s=None), "wall_time_s = None is not a number"),
    (lambda d: d.update(objective_parts={"tracking": "1"}), "objective_parts = .* is not a table of numbers"),
    (lambda d: d.update(timings=[1.0]), "timings"),
    (lambda d: d.update(extension=5), "extension = 5 is not a text or null"),
    (lambda d: d["report"].update(iterations="3"), "report.iterations = '3' is not an integer"),
    (lambda d: d["report"].update(iterations=3.0), "report.iterations = 3.0 is not an integer"),
    (lambda d: d["presolve"].update(objective=True), "report.objective = True is not a number"),
    (lambda d: d["report"].update(extra=1), "unknown key 'extra'"),
    (lambda d: d["report"].pop("status"), "missing key 'status'"),
    (lambda d: d["replay"].update(drift_m="0.1"), "replay.drift_m = '0.1' is not a number"),
    (lambda d: d["replay"].update(lap_drift_m=["x"]), "replay.lap_drift_m"),
    (lambda d: d["start"].update(mothership_position=["0", "0", "-100"]), "state.mothership_position"),
    (lambda d: d["start"].update(cable_velocities="fast"), "state.cable_velocities"),
    (lambda d: d["start"].update(cable_velocities=[[0.0, 0.0]]), "state.cable_velocities = .* rows of 3 numbers"),
    (lambda d: d["initial"].update(mothership_position=[0.0]), "state.mothership_position = \\[0.0\\] is not 3"),
    (lambda d: d["tables"]["trajectory"]["columns"].reverse(), "are not the ones result.json records"),
    (lambda d: d["tuning"].update(max_iter="abc"), "max_iter = 'abc' is not an integer"),
    (lambda d: d["problem"].update(wind=[0.0, 1e9, 0.0]), "wind"),
    (lambda d: d["problem"]["path"].update(radius="100"), "radius = '100' is not a number"),
    (lambda d: d["problem"]["path"].update(type="teleport"), "teleport"),
    (lambda d: d["tables"]["trajectory"].update(file="../result.json"), "not a file name"),
    (lambda d: d["tables"]["trajectory"].update(sha256=5), "SHA-256 differs"),
    (lambda d: d["tables"].pop("replay"), "replay"),
    (lambda d: d.pop("tables"), "tables"),
    (lambda d: d.pop("problem"), "problem"),
    (lambda d: d.update(version=1), "version 2"),
    (lambda d: d.update(format="something else"), "not a saved trajectory result"),
])
def test_a_tampered_result_json_is_refused_naming_the_key(saved, edit, text):
    _edit_json(saved, edit)
    _refused(saved, text)


@pytest.mark.parametrize("content, text", [
    (b"", "invalid JSON"), (b"\xff\xfe{}", "not UTF-8 text"), (b"[" * 100_000 + b"]" * 100_000, "invalid JSON|nested"),
    (b"[1, 2]", "not a saved trajectory result"), (b"NaN", "not a saved trajectory result"),
])
def test_a_broken_result_json_is_refused(saved, content, text):
    (saved / "result.json").write_bytes(content)
    _refused(saved, text)


def test_a_fifo_in_place_of_result_json_is_refused_without_blocking(saved):
    (saved / "result.json").unlink()
    os.mkfifo(saved / "result.json")
    _refused(saved, "not a regular file")


def test_a_missing_folder_is_refused(tmp_path):
    _refused(tmp_path / "nothing", "no such saved result file")


@pytest.mark.parametrize("directory", [5, None, b"run", ["run"], ""])
def test_load_and_save_refuse_an_argument_that_is_no_path(result, directory):
    for call in (gt.TrajectoryResult.load, result.save):
        with pytest.raises(ScenarioValueError, match=r"TrajectoryResult\.(load|save)\.directory = .* is not a path"):
            call(directory)


def test_save_onto_an_existing_file_is_refused_and_leaves_it(result, tmp_path):
    target = tmp_path / "taken"
    target.write_text("mine")
    with pytest.raises(ResultFileError, match="exists and is not a directory"):
        result.save(target)
    assert target.read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_save_again_replaces_and_leaves_no_temporary_files(result, saved):
    result.save(saved)
    assert sorted(p.name for p in saved.iterdir()) == ["replay.csv", "result.json", "trajectory.csv"]
    assert gt.TrajectoryResult.load(saved).objective == result.objective


def _leaves(data, prefix=()):
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _leaves(value, (*prefix, key))
    elif isinstance(data, list) and data:
        yield from _leaves(data[0], (*prefix, 0))
    else:
        yield prefix


JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20), st.floats(), st.text(max_size=8),
                 st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_value_of_result_json_given_junk_is_loaded_or_refused_in_one_line(result, tmp_path_factory, data):
    folder = result.save(tmp_path_factory.mktemp("fuzz") / "run")
    stored = json.loads((folder / "result.json").read_text(encoding="utf-8"))
    leaves = [p for p in _leaves(stored) if p[0] not in ("format", "version")]
    where = data.draw(st.sampled_from(leaves))
    junk = data.draw(JUNK)
    _edit_json(folder, lambda d: _set(d, where, junk))
    try:
        loaded = gt.TrajectoryResult.load(folder)
    except ResultFileError as err:
        assert "\n" not in str(err) and str(folder) in str(err)
    else:  # accepted only where the junk is a value of the right kind: the tables still match exactly
        assert np.array_equal(loaded.frame.to_numpy(), result.frame.to_numpy())
    shutil.rmtree(folder)


def _set(data, where, value):
    for key in where[:-1]:
        data = data[key]
    data[where[-1]] = value
