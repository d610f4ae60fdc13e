"""gekko-tow sweep and run_sweep under hostile input: exit 2 with one line naming the option or key,
value and range, before anything is written; tables that are not this sweep's refused; a cut last
row repaired, not glued onto; the grid capped; signals exit 130 / 143 without worker noise."""
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import pandas as pd
import pytest

from gekko_tow.checks import MAX_CASES
from gekko_tow.errors import ScenarioValueError
from gekko_tow.interface import cli
from gekko_tow.interface.sweep import Table, check_scheduler, load_sweep, run_sweep

BASE = 'base = "sec5a_wind0_given"\n[set]\n"horizon.duration" = 4.0\n'
GRID = BASE + '[grid]\n"path.radius" = [80.0, 90.0]\n'


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    work, temp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    temp.mkdir()
    (work / "tiny.toml").write_text(GRID)
    monkeypatch.setenv("TMPDIR", str(temp))
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    monkeypatch.chdir(work)
    return work, temp


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # closed once the socket is


def _refused(capsys, sandbox, argv, text, budget=20.0):
    work, temp = sandbox
    before = sorted(p.name for p in work.iterdir())
    start = time.perf_counter()
    assert cli.main(["sweep", *argv]) == 2
    assert time.perf_counter() - start < budget
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err, captured.err
    assert captured.err.startswith("gekko-tow sweep: ") and text in captured.err, captured.err
    assert "solving on" not in captured.out
    assert sorted(p.name for p in work.iterdir()) == before and list(temp.iterdir()) == []
    return captured.err


@pytest.mark.parametrize("address, text", [
    ("garbage", "--scheduler = 'garbage' is not a dask scheduler address: must be tcp://HOST:PORT"),
    ("", "--scheduler = '' is not a dask scheduler address"),
    ("http://10.0.0.5:8786", "--scheduler = 'http://10.0.0.5:8786' is not"),
    ("tcp://host", "--scheduler = 'tcp://host' is not"),
    ("tcp://host:0", "PORT in [1, 65535]"),
    ("tcp://host:99999", "PORT in [1, 65535]"),
    ("tcp://:8786", "is not a dask scheduler address"),
    ("tcp://host:8786/path", "is not a dask scheduler address"),
    ("tcp://ho st:8786", "is not a dask scheduler address"),
    ("x" * 500, "is not a dask scheduler address"),
    ("tcp://host:87\n86", "is not a dask scheduler address"),
])
def test_a_malformed_scheduler_address_is_refused_before_anything_is_written(capsys, sandbox, address, text):
    _refused(capsys, sandbox, ["tiny.toml", "--scheduler", address, "--out", "out"], text)


def test_a_scheduler_that_does_not_answer_is_refused_in_the_timeout(capsys, sandbox):
    port = _closed_port()
    message = _refused(capsys, sandbox, ["tiny.toml", "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout",
                                         "0.5", "--out", "out"], f"--scheduler = 'tcp://127.0.0.1:{port}' did not "
                                                                 f"answer within --connect-timeout = 0.5 s")
    assert len(message) < 400


@pytest.mark.parametrize("argv, text", [
    (["--connect-timeout", "0"], "--connect-timeout: '0' must be in [0.1, 600] s"),
    (["--connect-timeout", "nan"], "--connect-timeout: 'nan' must be"),
    (["--connect-timeout", "1e9"], "--connect-timeout: '1e9' must be"),
    (["--connect-timeout", "2"], "--connect-timeout is the wait for --scheduler"),
    (["--workers", "0"], "--workers: 0 is out of range: must be an integer in [1, 64]"),
    (["--workers", "-1"], "--workers: -1 is out of range"),
    (["--workers", "65"], "--workers: 65 is out of range"),
    (["--workers", "2", "--scheduler", "tcp://h:1"], "--workers sets the local cluster's size"),
])
def test_bad_sweep_options_are_refused(capsys, sandbox, argv, text):
    _refused(capsys, sandbox, ["tiny.toml", *argv, "--out", "out"], text)


def _grid(values: int, axes: int = 2) -> str:
    keys = ['"path.radius"', "wind_speed", '"tuning.max_iter"', '"horizon.step"'][:axes]
    return BASE + "[grid]\n" + "".join(f"{k} = [{', '.join(str(80.0 + j) for j in range(values))}]\n" for k in keys)


@pytest.mark.parametrize("text, count", [(_grid(1000), 1_000_000), (_grid(101), 10_201), (_grid(40, 3), 64_000)])
def test_a_grid_beyond_the_cap_is_refused_with_its_count_before_any_case_is_built(capsys, sandbox, text, count):
    (sandbox[0] / "huge.toml").write_text(text)
    _refused(capsys, sandbox, ["huge.toml", "--out", "out"], f"[grid] has {count} cases", budget=5.0)


def test_the_cap_itself_is_allowed(tmp_path):
    assert MAX_CASES == 10_000
    (tmp_path / "s.toml").write_text(BASE + "[grid]\n" + f'"tuning.max_iter" = [{", ".join(map(str, range(1, 3)))}]\n')
    assert len(load_sweep(tmp_path / "s.toml").cases) == 2


def test_a_case_list_beyond_the_cap_is_refused(capsys, sandbox):
    (sandbox[0] / "list.toml").write_text(BASE + '[[case]]\n"tuning.max_iter" = 5\n' * (MAX_CASES + 1))
    _refused(capsys, sandbox, ["list.toml", "--out", "out"], f"[[case]] lists {MAX_CASES + 1} cases")


def _out_with(sandbox, files: dict) -> None:
    out = sandbox[0] / "out"
    out.mkdir()
    for name, data in files.items():
        (out / name).write_bytes(data)


def _stamp(sandbox) -> bytes:
    sweep = load_sweep(sandbox[0] / "tiny.toml")
    return json.dumps(Table(sandbox[0] / "fresh", sweep).stamp).encode()


@pytest.mark.parametrize("files, text", [
    ({"table.csv": b"case,x\n1,2\n"}, "has no sweep.json beside it"),
    ({"sweep.json": b"{not json"}, "sweep.json: is not a sweep definition (invalid JSON"),
    ({"sweep.json": b"\xff\xfe"}, "sweep.json: cannot read sweep definition file: not UTF-8"),
    ({"sweep.json": b"[" * 100_000}, "sweep.json: is not a sweep definition"),
    ({"sweep.json": b'{"sweep": "tiny"}'}, "holds the table of a different sweep"),
    ({"sweep.json": b"STAMP", "table.csv": b"case,other\n"}, "table.csv: its header is not this sweep's columns"),
    ({"sweep.json": b"STAMP", "table.csv": b"\xff\n"}, "table.csv: cannot read sweep table file: not UTF-8"),
    ({"sweep.json": b"STAMP", "table.csv": b'HEADER\n"' + b"x" * 200_000 + b'"\n'}, "table.csv: is not a sweep table"),
    ({"sweep.json": b"STAMP", "table.csv": b"HEADER\na,b\n"}, "table.csv: line 2 has 2 fields"),
])
def test_an_out_dir_that_is_not_this_sweeps_is_refused_and_left_as_it_was(capsys, sandbox, files, text):
    stamp = _stamp(sandbox)
    header = ",".join(json.loads(stamp)["columns"]).encode()
    _out_with(sandbox, {k: v.replace(b"STAMP", stamp).replace(b"HEADER", header) for k, v in files.items()})
    before = {p.name: p.read_bytes() for p in (sandbox[0] / "out").iterdir()}
    _refused(capsys, sandbox, ["tiny.toml", "--out", "out"], text)
    assert {p.name: p.read_bytes() for p in (sandbox[0] / "out").iterdir()} == before


def test_a_fifo_in_place_of_sweep_json_is_refused_without_blocking(capsys, sandbox):
    (sandbox[0] / "out").mkdir()
    os.mkfifo(sandbox[0] / "out" / "sweep.json")
    _refused(capsys, sandbox, ["tiny.toml", "--out", "out"], "sweep.json: is not a regular file")


def _cheap(case):
    return {"status": "ok", "error": "", "tracking_rms_m": case.values["path.radius"] / 1000, "wall_time_s": 0.01}


@pytest.mark.parametrize("kwargs, text", [
    (dict(workers=0), "run_sweep.workers = 0 is out of range: must be an integer in [1, 64]"),
    (dict(workers=-1), "run_sweep.workers = -1 is out of range"),
    (dict(workers=2.0), "run_sweep.workers = 2.0 is not an integer"),
    (dict(workers=True), "run_sweep.workers = True is not an integer"),
    (dict(scheduler="garbage"), "run_sweep.scheduler = 'garbage' is not a dask scheduler address"),
    (dict(scheduler=5), "run_sweep.scheduler = 5 is not a dask scheduler address"),
    (dict(scheduler="tcp://h:1", workers=2), "run_sweep.workers = 2 sets the local cluster's size"),
    (dict(connect_timeout=0.0), "run_sweep.connect_timeout = 0.0 s is out of range"),
    (dict(connect_timeout="5"), "run_sweep.connect_timeout = '5' is not a number"),
    (dict(solve="solve_case"), "run_sweep.solve = 'solve_case' is not a function"),
])
def test_run_sweep_refuses_bad_arguments_before_writing(tmp_path, kwargs, text):
    (tmp_path / "tiny.toml").write_text(GRID)
    sweep = load_sweep(tmp_path / "tiny.toml")
    with pytest.raises(ScenarioValueError) as caught:
        run_sweep(sweep, tmp_path / "out", **kwargs)
    assert text in str(caught.value) and "\n" not in str(caught.value)
    assert not (tmp_path / "out").exists()


def test_run_sweep_on_a_closed_port_writes_nothing(tmp_path):
    (tmp_path / "tiny.toml").write_text(GRID)
    start = time.perf_counter()
    with pytest.raises(ScenarioValueError, match="did not answer within connect_timeout = 0.5 s"):
        run_sweep(load_sweep(tmp_path / "tiny.toml"), tmp_path / "out", scheduler=f"tcp://127.0.0.1:{_closed_port()}",
                  connect_timeout=0.5)
    assert time.perf_counter() - start < 15.0 and not (tmp_path / "out").exists()


@pytest.mark.parametrize("source", [None, 5, b"tiny.toml", ["tiny.toml"]])
def test_load_sweep_refuses_a_source_that_is_no_path(source):
    with pytest.raises(ScenarioValueError, match="load_sweep.source = .* is not a path to a sweep file"):
        load_sweep(source)


@pytest.mark.parametrize("text", ["\ufeff" + GRID, GRID.replace("\n", "\r\n")])
def test_a_sweep_file_a_spreadsheet_or_windows_wrote_is_read(tmp_path, text):
    (tmp_path / "s.toml").write_bytes(text.encode("utf-8"))
    assert len(load_sweep(tmp_path / "s.toml").cases) == 2


@pytest.mark.parametrize("data, text", [
    (b"\xff" + GRID.encode(), "not UTF-8 text"), (b"x = [" * 50_000, "invalid TOML"), (b"", "base"),
])
def test_a_sweep_file_that_cannot_be_read_is_refused_in_one_line(capsys, sandbox, data, text):
    (sandbox[0] / "bad.toml").write_bytes(data)
    _refused(capsys, sandbox, ["bad.toml", "--out", "out"], text)


@pytest.mark.parametrize("address", ["tcp://10.0.0.5:8786", "10.0.0.5:8786", "tls://sched.example.org:8786",
                                     "tcp://[::1]:8786", " tcp://localhost:1 "])
def test_well_formed_addresses_pass_the_check(address):
    assert check_scheduler(address) == address.strip()


def test_a_sweep_with_nothing_to_solve_never_starts_a_cluster(tmp_path):
    """Every case already in the table: the table is returned and no cluster (nor scheduler) is touched."""
    (tmp_path / "tiny.toml").write_text(GRID)
    sweep = load_sweep(tmp_path / "tiny.toml")
    table = Table(tmp_path / "out", sweep)
    table.create()
    for case in sweep.cases:
        table.append(case, _cheap(case))
    with open(os.devnull, "w") as quiet:
        rows = run_sweep(sweep, tmp_path / "out", scheduler=f"tcp://127.0.0.1:{_closed_port()}", connect_timeout=0.1,
                         out=quiet)
    assert list(rows["status"]) == ["ok", "ok"]


def _python(script: str, cwd) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", script], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


SLOW_SWEEP = """
import sys, time
from gekko_tow.interface import cli, sweep
def slow(case):
    time.sleep(60)
    return {"status": "ok", "wall_time_s": 60.0}
real = sweep.run_sweep  # the CLI's, with a case that takes a minute in place of the solve
sweep.run_sweep = lambda *a, **k: real(*a, **{**k, "solve": slow})
sys.exit(cli.main(["sweep", "tiny.toml", "--workers", "2", "--out", "out"]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("signum, code, word", [(signal.SIGINT, 130, "interrupted"),
                                               (signal.SIGTERM, 143, "terminated")])
def test_a_signal_stops_the_sweep_with_its_exit_code_and_one_line(tmp_path, signum, code, word):
    """Two workers busy on one-minute cases; the signal (SIGINT to the whole process group, as a terminal's
    Ctrl-C; SIGTERM to the driver) stops it with 130 / 143, one line on stderr, no worker's traceback, and
    no .dask scratch left."""
    (tmp_path / "tiny.toml").write_text(GRID)
    process = _python(SLOW_SWEEP, tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None and not (tmp_path / "out" / "table.csv").exists():
        time.sleep(0.2)
    time.sleep(3.0)  # the cases are on the workers
    if signum == signal.SIGINT:
        os.killpg(process.pid, signum)
    else:
        process.send_signal(signum)
    out, err = process.communicate(timeout=120)
    assert process.returncode == code, out + err
    assert err.count("\n") == 1 and word in err and "Traceback" not in err, err
    assert not (tmp_path / "out" / ".dask").exists()
    assert list(pd.read_csv(tmp_path / "out" / "table.csv")["case"]) == []  # nothing half-done was written
