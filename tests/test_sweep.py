"""Sweeps: the sweep file, the incremental table, resuming, and a real tiny sweep on dask."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gekko_tow.errors import ScenarioError
from gekko_tow.interface.sweep import Table, load_sweep, run_sweep

BASE = '''base = "sec5a_wind0_given"
[set]
"horizon.duration" = 4.0
'''


def _sweep(tmp_path, text: str, name="tiny.toml") -> Path:
    file = tmp_path / name
    file.write_text(text)
    return file


def test_a_grid_is_every_combination_and_wind_goes_by_speed_and_direction(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, BASE + '[grid]\nwind_speed = [0.0, 5.0]\nwind_from_deg = [270.0, 180.0]\n'
                                               '"path.radius" = [80.0]\n'))
    assert len(sweep.cases) == 4 and sweep.axes == ("wind_speed", "wind_from_deg", "path.radius")
    assert sweep.columns == {"wind_speed": "wind_speed_m_s", "wind_from_deg": "wind_from_deg",
                             "path.radius": "path.radius_m"}
    winds = {(c.values["wind_speed"], c.values["wind_from_deg"]): c.scenario.problem.wind for c in sweep.cases}
    assert winds[(5.0, 270.0)] == pytest.approx((0.0, 5.0, 0.0), abs=1e-12)  # from the west: blows east
    assert winds[(5.0, 180.0)] == pytest.approx((5.0, 0.0, 0.0), abs=1e-12)  # from the south: blows north
    assert all(c.scenario.problem.duration == 4.0 and c.scenario.problem.path.radius == 80.0 for c in sweep.cases)
    assert sweep.map_axes == ("wind_speed", "wind_from_deg")
    assert len({c.case_id for c in sweep.cases}) == 4


def test_an_explicit_list_and_the_cases_the_checks_reject(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, BASE + '[[case]]\n"path.radius" = 100.0\n"system.links" = 3\n'
                                               '[[case]]\n"path.radius" = 5.0\n"system.links" = 2\n'))
    ok, rejected = sweep.cases
    assert ok.scenario.problem.system.cable.links == 3 and rejected.scenario is None
    assert "path.radius = 5.0 m is out of range" in rejected.rejected and sweep.map_axes == ("path.radius",
                                                                                             "system.links")


def test_the_cable_is_cut_to_length_with_its_mass(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, BASE + '[grid]\n"cable.length" = [42.5, -3.0]\n'))
    (half, bad) = sweep.cases
    cable = half.scenario.problem.system.cable
    assert cable.length == 42.5 and cable.mass == pytest.approx(0.02 / 2) and cable.links == 2
    assert bad.scenario is None and bad.rejected.startswith("cable.length = -3.0 m: cable.length = -3.0 m is out")
    assert sweep.columns == {"cable.length": "cable.length_m"}


@pytest.mark.parametrize("text, expected", [
    (BASE + '[grid]\n"path.radus" = [80.0, 90.0]\n', r"every case is rejected; .*unknown key path.radus"),
    (BASE + '[grid]\n"path.radius" = []\n', r"grid.path.radius = \[\] is not a non-empty list"),
    (BASE + '[grid]\n"path.radius" = [80.0]\n[[case]]\n"path.radius" = 80.0\n', r"exactly one of \[grid\]"),
    (BASE, r"exactly one of \[grid\]"),
    (BASE + '[[case]]\n"path.radius" = 80.0\n[[case]]\n"system.links" = 3\n',
     r"case 1 does not give system.links"),
    (BASE + '[grid]\n"path.radius" = [80.0]\nwind_speed = [1.0]\n[map]\nx = "path.radius"\ny = "wind"\n',
     r"map.y = 'wind' is not a varied key"),
    (BASE + '[grid]\n"horizon.duration" = [4.0]\n', r"set.horizon.duration is also varied"),
    ('base = "sec3_loiter"\n[grid]\n"path.radius" = [80.0]\n', r"not a trajectory-generation scenario"),
    ('base = "nope"\n[grid]\n"path.radius" = [80.0]\n', r"base = 'nope': no shipped scenario"),
    (BASE + 'extra = 1\n[grid]\n"path.radius" = [80.0]\n', r"unknown key extra"),
])
def test_bad_sweep_files_fail_in_one_line(tmp_path, text, expected):
    file = _sweep(tmp_path, text)
    with pytest.raises(ScenarioError, match=expected) as caught:
        load_sweep(file)
    assert str(caught.value).startswith(str(file)) and "\n" not in str(caught.value)


def test_the_table_grows_row_by_row_and_knows_what_is_finished(tmp_path):
    sweep = load_sweep(_sweep(tmp_path, BASE + '[grid]\n"path.radius" = [80.0, 90.0, 100.0]\n'))
    a, b, c = sweep.cases
    table = Table(tmp_path / "out", sweep)
    assert not (tmp_path / "out").exists()  # checking writes nothing
    assert table.create() is None
    table.append(a, {"status": "ok", "error": "", "tracking_rms_m": 0.5, "wall_time_s": 3.0})
    table.append(b, {"status": "worker_died", "error": "the worker solving this case died", "wall_time_s": 0.0})
    with open(table.path, "a") as handle:  # a row cut short by a crash
        handle.write(f"{c.case_id},100.0,ok,")
    rows = table.rows()
    assert list(rows["case"]) == [a.case_id, b.case_id] and rows["tracking_rms_m"].iloc[0] == 0.5
    assert table.finished() == {a.case_id}  # a case whose worker died is solved again
    resumed = Table(tmp_path / "out", sweep)
    assert "cut mid-line" in resumed.create()  # the cut row is dropped, not glued onto
    resumed.append(c, {"status": "ok", "error": "", "tracking_rms_m": 0.25, "wall_time_s": 1.0})
    assert list(resumed.rows()["case"]) == [a.case_id, b.case_id, c.case_id]
    assert pd.read_csv(table.path)["tracking_rms_m"].iloc[-1] == 0.25
    other = load_sweep(_sweep(tmp_path, BASE + '[grid]\n"path.radius" = [80.0]\n"system.links" = [2]\n',
                              name="other.toml"))
    with pytest.raises(ScenarioError, match="holds the table of a different sweep"):
        Table(tmp_path / "out", other)


def _dies_at_90(case):
    """A cheap stand-in for solve_case whose worker dies on the 90 m case."""
    if case.values["path.radius"] == 90.0:
        os._exit(1)
    return _cheap(case)


def _cheap(case):
    return {"status": "ok", "error": "", "tracking_rms_m": case.values["path.radius"] / 1000,
            "wall_time_s": 0.01, "worker": str(os.getpid())}


@pytest.mark.slow
def test_a_dying_worker_loses_only_its_case_and_the_resume_solves_it(tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    sweep = load_sweep(_sweep(tmp_path, BASE + '[grid]\n"path.radius" = [80.0, 90.0, 100.0]\n'))
    with open(tmp_path / "progress.txt", "w") as log:
        table = run_sweep(sweep, tmp_path / "out", workers=2, solve=_dies_at_90, out=log)
        status = table.set_index("path.radius_m")["status"]
        assert status[80.0] == status[100.0] == "ok" and status[90.0] == "worker_died"
        resumed = run_sweep(sweep, tmp_path / "out", workers=2, solve=_cheap, out=log)
    assert list(resumed.set_index("path.radius_m").loc[[80.0, 90.0, 100.0], "status"]) == ["ok"] * 3
    written = pd.read_csv(tmp_path / "out" / "table.csv")
    assert len(written) == 4 and list(written["status"]).count("worker_died") == 1  # only the lost case ran again
    assert "2 already in" in (tmp_path / "progress.txt").read_text()
    assert not (tmp_path / "out" / ".dask").exists()


def _rows(path: Path) -> pd.DataFrame:
    return pd.read_csv(path) if path.exists() else pd.DataFrame(columns=["status"])


@pytest.mark.slow
def test_a_real_sweep_is_interrupted_and_resumed(tmp_path):
    """Two workers, four cases: two solved, one stopped after one IPOPT iteration, one the checks
    reject; interrupted (SIGINT, as Ctrl-C) after its first solved row, then run again."""
    file = _sweep(tmp_path, BASE + '[[case]]\n"path.radius" = 80.0\n"tuning.max_iter" = 1000\n'
                                   '[[case]]\n"path.radius" = 100.0\n"tuning.max_iter" = 1000\n'
                                   '[[case]]\n"path.radius" = 100.0\n"tuning.max_iter" = 1\n'
                                   '[[case]]\n"path.radius" = 5.0\n"tuning.max_iter" = 1000\n')
    out = tmp_path / "out"
    command = [sys.executable, "-m", "gekko_tow", "sweep", str(file), "--workers", "2", "--out", str(out)]
    # From tmp_path: the repository root on sys.path would shadow the installed package (see conftest.py).
    first = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and first.poll() is None:
        if (_rows(out / "table.csv")["status"] != "rejected").any():
            break
        time.sleep(0.2)
    first.send_signal(signal.SIGINT)
    output = first.communicate(timeout=120)[0]
    assert first.returncode == 130, output
    before = _rows(out / "table.csv")
    assert 2 <= len(before) < 4, output  # the rejected row and at least one solved; not all
    second = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stdout + second.stderr
    assert f"{len(before)} already in" in second.stdout and "0 rejected by the checks" in second.stdout
    after = pd.read_csv(out / "table.csv")
    assert len(after) == 4 and after["case"].is_unique
    pd.testing.assert_frame_equal(after.iloc[:len(before)], before, check_dtype=False)  # kept, not redone
    status = after.set_index(["path.radius_m", "tuning.max_iter"])["status"]
    assert status[(80.0, 1000)] == status[(100.0, 1000)] == "ok"
    assert status[(100.0, 1)] == "solve_failed" and status[(5.0, 1000)] == "rejected"
    ok = after[after["status"] == "ok"]
    assert (ok["tracking_rms_m"] < 0.1).all() and (ok["replay_drift_m"] < 0.5).all()
    assert (ok["worst_excursion_replay_pct"] <= 1.0).all() and np.all(ok["iterations"] > 0)
    failed = after[after["status"] == "solve_failed"]["error"].iloc[0]
    assert f"{out}/.dask/" in failed and "run folder removed" in failed  # a per-worker GEKKO folder, removed
    assert not (out / ".dask").exists() and (out / "map.png").stat().st_size > 0


def test_the_envelope_study_is_found_and_reads_a_sweep_table():
    from gekko_tow.interface import cli

    studies = cli.available_studies()
    assert "envelope" in studies and list(studies)[0] == "sec3"  # the paper's sections first
    study = cli.load_study("envelope")
    quick = study.sweep(study.QUICK)
    assert len(quick.cases) == 2 and all(c.scenario.problem.duration == 6.0 for c in quick.cases)
    assert len(study.FULL["radii"]) * len(study.FULL["ground_speeds"]) * len(study.FULL["winds"]) == 108
    assert study.FULL["radii"][0] == 60.0 and study.FULL["radii"][-1] == 160.0
    rows = [(100.0, 12.0, 0.0, "ok", 0.2), (100.0, 12.0, 4.0, "ok", 0.8), (100.0, 12.0, 8.0, "ok", 1.5),
            (60.0, 12.0, 0.0, "ok", 0.3), (60.0, 12.0, 4.0, "limits_violated", 0.4), (60.0, 12.0, 8.0, "ok", 0.5)]
    table = pd.DataFrame(rows, columns=[study.RADIUS, study.SPEED, study.WIND, "status", "tracking_rms_m"])
    found = study.envelope(table).set_index(study.RADIUS)
    assert found.loc[100.0, "max_wind_m_s"] == 4.0 and found.loc[100.0, "first_failed_wind_m_s"] == 8.0
    assert found.loc[100.0, "first_failure"] == "RMS 1.5 m"
    # 8 m/s was flown at 60 m, but 4 m/s was not: the envelope stops at the first failure
    assert found.loc[60.0, "max_wind_m_s"] == 0.0 and found.loc[60.0, "first_failure"] == "limits_violated"
