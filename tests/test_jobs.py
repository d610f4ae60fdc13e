"""The one job engine: ``reproduce``'s cases and sweeps run on it, on one cluster; a dead worker
or a killed ``apm`` is a failed case with its reason, not a hang."""
import os
import signal
import sys
import threading
import time
import types

import cloudpickle
import pandas as pd
import pytest
from test_reproduce_cache import PROBLEM, instant_result
from test_signals import descendants

import gekko_tow as gt
from gekko_tow.interface import cli
from gekko_tow.interface.sweep import load_sweep
from gekko_tow.reporting import jobs, study

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file

GRID = 'base = "sec5a_wind0_given"\n[set]\n"horizon.duration" = 4.0\n[grid]\n"path.radius" = [80.0, 90.0]\n'


def _instant_solve(case):
    """study._solve with an instant stand-in for the solver; a case named ``dies…`` kills its worker."""
    if case.name.startswith("dies"):
        os._exit(1)
    return study.Outcome(case, instant_result(case.problem, case.tuning, case.guess)), 0.01


def _cheap(case):
    return {"status": "ok", "error": "", "tracking_rms_m": case.values["path.radius"] / 1000,
            "wall_time_s": 0.01, "worker": jobs.worker_name()}


def _studies(tmp_path):
    """Two fake studies for ``reproduce``: one solves cases (run_cases), one runs a sweep (run_sweep)."""
    (tmp_path / "tiny.toml").write_text(GRID)

    def cases(out_dir, *, quick=False, jobs=1):
        cases = [gt.study.Case("a", PROBLEM), gt.study.Case("b", gt.with_wind(PROBLEM, (0.0, 1.0, 0.0)))]
        outcomes = gt.study.run_cases(cases, jobs=jobs, out=sys.stdout)
        out_dir.mkdir()
        return gt.study.StudyResult("cases", pd.DataFrame({"case": [o.case.name for o in outcomes]}), "# cases\n", [],
                              all(o.ok for o in outcomes))

    def swept(out_dir, *, quick=False, jobs=1):
        table = gt.run_sweep(load_sweep(tmp_path / "tiny.toml"), out_dir / "sweep", workers=jobs, solve=_cheap,
                             out=sys.stdout)
        return gt.study.StudyResult("swept", table, "# swept\n", [], bool((table["status"] == "ok").all()))

    return {name: types.SimpleNamespace(TITLE=name, run=run) for name, run in (("cases", cases), ("swept", swept))}


def test_reproduce_runs_its_cases_and_its_sweeps_on_one_engine(tmp_path, monkeypatch, capsys):
    """Both kinds of job go through the engine's Batch.submit, on the one cluster reproduce starts."""
    modules = _studies(tmp_path)
    monkeypatch.setattr(cli, "available_studies", lambda: {n: n for n in modules})
    monkeypatch.setattr(cli, "load_study", lambda name: modules[name])
    monkeypatch.setattr(study, "_solve", _instant_solve)
    submitted, started = [], []
    submit, start = jobs.Batch.submit, jobs.JobEngine.start

    def spy_submit(self, function, *args, tag=None):
        submitted.append((self._engine, function.__name__))
        return submit(self, function, *args, tag=tag)

    def spy_start(self):
        if self.client is None:
            started.append(self)
        return start(self)

    monkeypatch.setattr(jobs.Batch, "submit", spy_submit)
    monkeypatch.setattr(jobs.JobEngine, "start", spy_start)
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr("tempfile.tempdir", None)  # TMPDIR read afresh: the engine's scratch goes there
    code = cli.main(["reproduce", "--jobs", "2", "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache")])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert len(started) == 1 and started[0].where == "local cluster of 2 workers"
    assert sorted(name for _, name in submitted) == ["_cheap", "_cheap", "_instant_solve", "_instant_solve"]
    assert {engine for engine, _ in submitted} == {started[0]}
    assert "a: queued" in printed and "solving on local cluster of 2 workers" in printed
    rows = pd.read_csv(tmp_path / "out" / "swept" / "sweep" / "table.csv")
    assert set(rows["worker"].astype(str)) <= {"0", "1"}  # the shared cluster's workers
    assert list((tmp_path / "tmp").iterdir()) == []  # its scratch folder removed
    assert not (tmp_path / "out" / "swept" / "sweep" / ".dask").exists()


@pytest.mark.slow
def test_a_worker_that_dies_is_a_failed_case_and_the_others_are_solved(monkeypatch):
    monkeypatch.setattr(study, "_solve", _instant_solve)
    start = time.perf_counter()
    cases = [gt.study.Case("a", PROBLEM), gt.study.Case("dies", PROBLEM), gt.study.Case("b", PROBLEM)]
    outcomes = gt.study.run_cases(cases, jobs=2, out=open(os.devnull, "w"))
    assert [o.ok for o in outcomes] == [True, False, True]
    assert outcomes[1].error == ("the worker process running this job died 2 times (killed, out of memory or "
                                 "crashed); it has no result")
    assert time.perf_counter() - start < 300


def _square(x):
    return x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_each_returns_in_the_order_given_and_tells_each_result_as_it_arrives(workers):
    told = []
    assert jobs.each(_square, [3, 1, 2], workers, told.append) == [9, 1, 4]
    assert sorted(told) == [1, 4, 9]


@pytest.mark.slow
def test_a_cluster_left_without_workers_fails_the_waiting_jobs_instead_of_hanging(monkeypatch):
    """Seen once under load 15+: a dead worker's restart failed and the driver waited for ever.  Here
    both workers die and every restart fails (the nannies live in this process): the jobs left
    fail as WorkerDied."""
    from distributed.nanny import Nanny

    monkeypatch.setattr(study, "_solve", _instant_solve)
    monkeypatch.setattr(jobs, "NO_WORKER_GRACE_S", 3.0)
    instantiate, calls = Nanny.instantiate, []

    async def first_start_only(self):
        calls.append(self)
        if len(calls) > 2:  # the cluster's two first starts go through
            raise RuntimeError("restart refused by the test")
        return await instantiate(self)

    monkeypatch.setattr(Nanny, "instantiate", first_start_only)
    start = time.perf_counter()
    cases = [gt.study.Case("dies 1", PROBLEM), gt.study.Case("dies 2", PROBLEM), gt.study.Case("a", PROBLEM)]
    outcomes = gt.study.run_cases(cases, jobs=2, out=open(os.devnull, "w"))
    assert [o.ok for o in outcomes] == [False, False, False]
    assert all("no worker was left to run this job" in o.error for o in outcomes), [o.error for o in outcomes]
    assert len(calls) >= 3  # a restart was tried
    assert time.perf_counter() - start < 120


@pytest.mark.slow
def test_a_killed_apm_is_a_failed_case_with_its_reason(tmp_path, monkeypatch):
    """kill -9 of one case's apm, on a worker: that case fails with a SolveError saying so (GEKKO
    itself would raise a FileNotFoundError, or load an earlier solve's files); the other is solved."""
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    killed = []

    def kill_the_first_apm():
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and not killed:
            apm = [pid for pid, name in descendants(os.getpid()).items() if name == "apm"]
            if apm:
                try:
                    os.kill(apm[0], signal.SIGKILL)  # at once: a loaded machine may not leave it half a second
                    killed.append(apm[0])
                except ProcessLookupError:  # it ended first (its COLDSTART pass): the next apm is killed
                    pass
            time.sleep(0.02)

    threading.Thread(target=kill_the_first_apm, daemon=True).start()
    cases = [gt.study.Case("a", gt.TrackingProblem(PROBLEM.system, PROBLEM.path, (0.0, 0.0, 0.0), 12.0)),
             gt.study.Case("b", gt.TrackingProblem(PROBLEM.system, PROBLEM.path, (0.0, 1.0, 0.0), 12.0))]
    outcomes = gt.study.run_cases(cases, jobs=2, out=open(os.devnull, "w"))
    assert killed and sorted(o.ok for o in outcomes) == [False, True]
    failed = next(o for o in outcomes if not o.ok)
    assert failed.error.startswith("solve failed: apm was killed by SIGKILL") and "run folder removed" in failed.error
    assert list(tmp_path.iterdir()) == []  # the engine's scratch folder, with the killed solve's run folder
