"""Signals: SIGTERM is handled like Ctrl-C, nothing outlives the command, nothing is left behind.

Each test runs ``gekko-tow`` as a real subprocess with its own TMPDIR (where GEKKO makes its
run folders), waits until it is in the state the test is about — ``apm`` running, for the
solver cases — signals it, and then looks at /proc: no process the command started may be
left running (a zombie waiting for its reaper is not running).
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_scenario import LOITER, SHORT

import gekko_tow.optimisation.backends.gekko.runner as runner


def _processes() -> dict[int, tuple[int, str, str]]:
    """pid → (parent pid, name, state) of every process, from /proc."""
    table = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            name, rest = stat[stat.index("(") + 1:stat.rindex(")")], stat[stat.rindex(")") + 2:].split()
            table[int(entry.name)] = (int(rest[1]), name, rest[0])
    return table


def descendants(pid: int) -> dict[int, str]:
    """pid → name of every live (not zombie) descendant of ``pid``."""
    table = _processes()
    found, todo = {}, [pid]
    while todo:
        parent = todo.pop()
        for child, (ppid, name, state) in table.items():
            if ppid == parent and state != "Z":
                found[child] = name
                todo.append(child)
    return found


def running(pids) -> list[int]:
    table = _processes()
    return [p for p in pids if p in table and table[p][2] != "Z"]


def start(tmp_path: Path, *argv: str, new_session: bool = False) -> subprocess.Popen:
    (tmp_path / "tmp").mkdir()
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"))
    return subprocess.Popen([sys.executable, "-m", "gekko_tow", *argv], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=new_session)


def wait_for_apm(process: subprocess.Popen, timeout: float = 240.0) -> dict[int, str]:
    """The command's descendants as soon as one of them is ``apm``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = descendants(process.pid)
        if "apm" in found.values():
            return found
        assert process.poll() is None, process.communicate()
        time.sleep(0.05)
    process.kill()
    pytest.fail("apm never started")


def assert_nothing_left(tmp_path: Path, started: dict[int, str]) -> None:
    deadline = time.monotonic() + 2.0  # the kernel delivers PR_SET_PDEATHSIG asynchronously
    while running(started) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert running(started) == [], {p: started[p] for p in running(started)}
    assert list((tmp_path / "tmp").iterdir()) == []  # no GEKKO run folder
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "tmp") == ["case.toml"]  # no output, no scratch


def test_gekko_starts_apm_through_the_guarded_process():
    gekko_module = sys.modules["gekko.gekko"]  # the module: ``gekko.gekko`` names the class
    assert gekko_module.subprocess.Popen is runner.ApmProcess
    assert gekko_module.subprocess.PIPE is subprocess.PIPE


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_killed_python_takes_its_apm_with_it(tmp_path):
    """SIGKILL cannot be handled, so the kernel must end the child: PR_SET_PDEATHSIG."""
    script = ("import sys, time\nfrom gekko_tow.optimisation.backends.gekko.runner import ApmProcess\n"
              "child = ApmProcess(['sleep', '60'])\nprint(child.pid, flush=True)\ntime.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    assert running([child]) == [child]
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 2.0
    while running([child]) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert running([child]) == []


def test_sigterm_during_simulate_exits_143_and_leaves_nothing(tmp_path):
    (tmp_path / "case.toml").write_text(LOITER.replace("duration = 4.0", "duration = 3000.0"), encoding="utf-8")
    process = start(tmp_path, "simulate", "case.toml", "--out", "out")
    assert process.stdout.readline().startswith("simulating")
    time.sleep(1.0)  # well inside the integration
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 143, err
    assert err == "gekko-tow simulate: terminated; the output directory was left as it was\n"
    assert_nothing_left(tmp_path, {})


@pytest.mark.slow
def test_sigterm_during_solve_kills_apm_and_removes_the_run_folder(tmp_path):
    (tmp_path / "case.toml").write_text(SHORT.replace("duration = 12.0", "duration = 40.0"), encoding="utf-8")
    process = start(tmp_path, "solve", "case.toml", "--out", "out")
    started = wait_for_apm(process)
    assert len(list((tmp_path / "tmp").iterdir())) == 1  # GEKKO's run folder, while apm runs
    sent = time.monotonic()
    process.send_signal(signal.SIGTERM)  # to Python only, as `kill` or a batch system does
    out, err = process.communicate(timeout=30)
    assert process.returncode == 143, err
    assert time.monotonic() - sent < 10
    assert err == "gekko-tow solve: terminated; the output directory was left as it was\n"
    assert_nothing_left(tmp_path, started)


@pytest.mark.slow
def test_ctrl_c_of_reproduce_with_two_jobs_stops_everything(tmp_path):
    """Six cases of Section V.A, two solving and four queued when the terminal's Ctrl-C reaches
    the whole process group (``--quick`` would leave one case per study: no queue)."""
    (tmp_path / "case.toml").touch()
    process = start(tmp_path, "reproduce", "--only", "sec5a", "--jobs", "2", "--out", "out", new_session=True)
    started = wait_for_apm(process)
    assert sum(name != "apm" for name in started.values()) >= 2  # the two worker processes
    sent = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 130, err
    assert time.monotonic() - sent < 10
    assert err == "gekko-tow reproduce: interrupted; the output directory was left as it was\n"
    assert "done in" not in out and "FAILED" not in out and "solving" not in out  # no case ran on
    assert_nothing_left(tmp_path, started)


@pytest.mark.slow
def test_sigterm_to_a_study_script_stops_its_workers_and_leaves_nothing(tmp_path):
    """A study run as a script with its own worker pool (here the readings study, whose two quick
    solves go to two workers at once) gets SIGTERM while a worker's apm solves: the workers
    unwind, nothing is written.  (The closed-loop study's script, on the same job engine and
    ``run_script``, first solves its open-loop plan in the script itself: a minute before its
    workers start.)"""
    (tmp_path / "tmp").mkdir()
    (tmp_path / "case.toml").touch()
    env = dict(os.environ, TMPDIR=str(tmp_path / "tmp"))
    process = subprocess.Popen([sys.executable, "-m", "gekko_tow.studies.paper_readings", "--quick", "--jobs", "2",
                                "--out", "out"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240.0
    while time.monotonic() < deadline:  # an apm whose parent is a worker, not the script itself
        table = _processes()
        started = descendants(process.pid)
        if any(name == "apm" and table[pid][0] != process.pid for pid, name in started.items() if pid in table):
            break
        assert process.poll() is None, process.communicate()
        time.sleep(0.05)
    else:
        process.kill()
        pytest.fail("no worker started apm")
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 143, err
    assert err.strip().endswith("terminated")
    assert_nothing_left(tmp_path, started)
