"""``gekko-tow reproduce``'s result cache and ETA lines, on cases whose "solve" is instant.

The solver is replaced by a stand-in that returns a real :class:`TrajectoryResult` (saved and
loaded by the cache like any other) and counts its calls, so what is tested is the cache's
logic: which changes make a case new, that an unchanged case is re-used and says so, that
``--fresh`` solves again, and that a damaged entry is solved again rather than trusted.
"""
import dataclasses
import io
import re
import sys
import types

import numpy as np
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.interface import cli
from gekko_tow.optimisation.report import SolveReport
from gekko_tow.optimisation.robust import starts
from gekko_tow.reporting import cache as cache_module
from gekko_tow.reporting import study
from gekko_tow.reporting.cache import ResultCache, case_key

SYSTEM = gt.load_system("flight_test")
PATH = gt.ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)
PROBLEM = gt.TrackingProblem(SYSTEM, PATH, (0.0, 0.0, 0.0), 8.0)


def instant_result(problem, tuning=gt.MPCTuning(), guess=None, **_):
    links = problem.system.cable.links
    state = gt.InitialState(np.array([0.0, 0.0, -150.0]), np.array([12.0, 0.0, 0.0]),
                            gt.CableState(np.zeros((links, 3)), np.zeros((links, 3))))
    report = SolveReport(iterations=7, wall_time_s=0.01, solver_time_s=0.01, objective=1.5, status="ok",
                         run_folder=None)
    times = problem.solve_times
    frame = pd.DataFrame({gt.TIME: times, "drogue_n_m": np.sin(times) * problem.wind[1],
                          **{c: 0.0 * times for j in range(1, links + 1)
                             for c in (*gt.position_columns(f"joint{j}"), gt.tension_column(j))}})
    return gt.TrajectoryResult(problem, tuning, frame, state, state, 1.5, {"tracking": 1.25}, report, report, 3.0)


@pytest.fixture
def solves(monkeypatch):
    """The stand-in solver; the list of problems it was asked to solve."""
    calls = []

    def solve(problem, tuning=gt.MPCTuning(), guess=None, **kwargs):
        calls.append(problem)
        return instant_result(problem, tuning, guess)

    monkeypatch.setattr(study, "solve_trajectory", solve)
    return calls


def test_the_key_changes_with_whatever_defines_a_case(monkeypatch):
    case = gt.study.Case("free_wind5", PROBLEM)
    key = case_key("sec5a", case)
    assert key == case_key("sec5a", gt.study.Case("free_wind5", gt.TrackingProblem(SYSTEM, PATH, (0.0, 0.0, 0.0), 8.0)))
    changed = {
        "study": case_key("sec5b", case),
        "name": case_key("sec5a", dataclasses.replace(case, name="other")),
        "wind": case_key("sec5a", dataclasses.replace(case, problem=gt.with_wind(PROBLEM, (0.0, 5.0, 0.0)))),
        "horizon": case_key("sec5a", dataclasses.replace(case, problem=dataclasses.replace(PROBLEM, duration=10.0))),
        "system": case_key("sec5a", dataclasses.replace(case, problem=dataclasses.replace(
            PROBLEM, system=SYSTEM.with_links(3)))),
        "tuning": case_key("sec5a", dataclasses.replace(case, tuning=gt.MPCTuning(dcost=0.1))),
        "guess": case_key("sec5a", dataclasses.replace(case, guess=instant_result(PROBLEM))),
    }
    monkeypatch.setattr(cache_module, "_version", lambda name: "9.9" if name == "gekko_tow" else "1.0")
    changed["version"] = case_key("sec5a", case)
    monkeypatch.setattr(cache_module, "code_digest", lambda: "edited")
    changed["code"] = case_key("sec5a", case)
    assert all(k != key for k in changed.values()), [n for n, k in changed.items() if k == key]
    assert len(set(changed.values())) == len(changed)


def test_a_path_the_archive_cannot_store_is_not_cached(tmp_path, solves):
    class Line:
        period = None

        def position(self, ns, t):
            return (12.0 * t, 0 * t, -100.0 + 0 * t)

        def velocity(self, t):
            t = np.asarray(t, dtype=float)
            return np.array([12.0 + 0 * t, 0 * t, 0 * t])

    case = gt.study.Case("line", gt.TrackingProblem(SYSTEM, Line(), (0.0, 0.0, 0.0), 8.0))
    assert case_key("mine", case) is None
    cache = ResultCache(tmp_path)
    assert not cache.put("mine", case, instant_result(case.problem)) and cache.get("mine", case) is None


def run(cases, cache, jobs=1):
    out = io.StringIO()
    with study.running_study(study.StudyRun("sec5a", cache, later_s=120.0, unmeasured=("closed_loop",))):
        outcomes = gt.study.run_cases(cases, jobs=jobs, out=out)
    return outcomes, out.getvalue()


def test_a_second_run_reuses_what_did_not_change_and_says_so(tmp_path, solves):
    calm = gt.study.Case("given_wind0", PROBLEM)
    windy = gt.study.Case("given_wind5", gt.with_wind(PROBLEM, (0.0, 5.0, 0.0)))
    first, printed = run([calm, windy], ResultCache(tmp_path))
    assert len(solves) == 2 and all(o.ok for o in first)
    assert "re-used" not in printed
    assert re.search(r"ETA sec5a: \S+ for 2 cases left \(expected, 1 job\); whole run \S+ \+ closed_loop "
                     r"\(not measured yet\)", printed), printed
    assert "ETA sec5a: " in printed.split("given_wind0: done")[1]  # updated after the first case
    assert "for 0 cases left" not in printed

    changed = gt.study.Case("given_wind5", gt.with_wind(PROBLEM, (0.0, 6.0, 0.0)))
    second, printed = run([calm, changed], ResultCache(tmp_path))
    assert [p.wind for p in solves[2:]] == [(0.0, 6.0, 0.0)]  # only the changed case was solved
    assert "given_wind0: re-used from the cache" in printed and "given_wind5: re-used" not in printed
    assert "sec5a: 1 of 2 cases re-used from" in printed
    assert "(measured before, 1 job)" in printed  # given_wind5's cost was measured in the first run
    reused = second[0].result
    assert reused.frame.equals(first[0].result.frame) and reused.objective_parts == first[0].result.objective_parts

    fresh, printed = run([calm, changed], ResultCache(tmp_path, reuse=False))
    assert len(solves) == 5 and "re-used" not in printed
    _, printed = run([calm, changed], ResultCache(tmp_path))
    assert len(solves) == 5 and "2 of 2 cases re-used" in printed and "ETA" not in printed


def test_a_damaged_entry_is_solved_again(tmp_path, solves):
    case = gt.study.Case("given_wind0", PROBLEM)
    run([case], ResultCache(tmp_path))
    (entry,) = (tmp_path / "sec5a").iterdir()
    (entry / "result.json").write_text("{not json", encoding="utf-8")
    _, printed = run([case], ResultCache(tmp_path))
    assert len(solves) == 2 and "re-used" not in printed
    _, printed = run([case], ResultCache(tmp_path))
    assert len(solves) == 2 and "re-used" in printed  # the new solution replaced the damaged one


def test_failed_cases_are_solved_again_but_their_cost_is_kept(tmp_path, monkeypatch):
    def fail(problem, tuning=gt.MPCTuning(), guess=None, **kwargs):
        raise gt.SolveError("Maximum Number of Iterations Exceeded")

    monkeypatch.setattr(study, "solve_trajectory", fail)
    case = gt.study.Case("starved", PROBLEM)
    cache = ResultCache(tmp_path)
    outcomes, _ = run([case], cache)
    assert not outcomes[0].ok and cache.get("sec5a", case) is None
    assert ResultCache(tmp_path).cost("case:sec5a/starved") is not None


def test_the_eta_scales_with_the_cases_measured_so_far():
    cases = [gt.study.Case(f"c{i}", PROBLEM) for i in range(4)]
    estimate = study._Estimate(study.StudyRun("s"), cases, jobs=2)
    each = estimate.cost["c0"]
    assert each == pytest.approx(study.EXPECTED_S_PER_POINT_LINK * len(PROBLEM.solve_times) * 2)
    assert "ETA s: " + study.duration(2 * each) + " for 4 cases left (expected, 2 jobs)" in estimate.line(cases)
    estimate.finished(cases[0], 2 * each)  # took twice what was expected: the rest will too
    assert study.duration(3 * 2 * each / 2) in estimate.line(cases[1:])
    assert "x2.00 as measured so far" in estimate.line(cases[1:])
    assert [study.duration(s) for s in (0, 59.4, 61, 3725)] == ["0s", "59s", "1m01s", "1h02m"]


def test_a_robust_case_is_expected_to_cost_a_solve_per_start():
    windy = dataclasses.replace(PROBLEM, wind=(0.0, 5.0, 0.0))
    cases = [gt.study.Case("one", windy), gt.study.Case("robust", windy, robust=True)]
    estimate = study._Estimate(study.StudyRun("s"), cases, jobs=1)
    n = len(starts(windy))  # the fly-in, perturbed, uncorrected and the continuation (whose first step is not counted)
    assert n >= 3 and estimate.cost["robust"] == pytest.approx(n * estimate.cost["one"])


def fake_study(name):
    module = types.ModuleType(f"fake_{name}")
    module.TITLE = f"Fake study {name}"

    def run_study(out_dir, *, quick=False, jobs=1):
        outcomes = gt.study.run_cases([gt.study.Case("given_wind0", PROBLEM)], jobs=jobs, out=sys.stdout)
        out_dir.mkdir()
        return gt.study.StudyResult(name, pd.DataFrame({"case": [o.case.name for o in outcomes]}), f"# {name}\n", [],
                                    all(o.ok for o in outcomes))

    module.run = run_study
    return module


def test_reproduce_reuses_the_cache_and_fresh_ignores_it(tmp_path, capsys, monkeypatch, solves):
    for name in ("sec5a", "sec5b"):
        monkeypatch.setitem(sys.modules, f"fake_{name}", fake_study(name))
    monkeypatch.setattr(cli, "available_studies", lambda: {n: f"fake_{n}" for n in ("sec5a", "sec5b")})
    argv = ["reproduce", "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache"), "--jobs", "1"]
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert len(solves) == 2 and "re-used" not in printed
    assert "ETA sec5a: not measured yet; whole run sec5a, sec5b (not measured yet)" in printed

    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert len(solves) == 2
    assert "given_wind0: re-used from the cache" in printed and "sec5b: 1 of 1 cases re-used" in printed
    assert re.search(r"ETA sec5a: \S+ last time \(1 job\); whole run \S+\n", printed), printed

    assert cli.main([*argv, "--fresh"]) == 0
    printed = capsys.readouterr().out
    assert len(solves) == 4 and "re-used" not in printed and "--fresh: solving every case again" in printed


def test_jobs_default_to_the_machines_cores():
    import os

    args = cli._parser().parse_args(["reproduce"])
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert args.jobs == min(cores, 64) and not args.fresh and args.cache is None


def test_a_cache_that_cannot_be_written_costs_a_solve_next_time_not_this_run(tmp_path, solves):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder", encoding="utf-8")
    outcomes, printed = run([gt.study.Case("given_wind0", PROBLEM)], ResultCache(blocker / "cache"))
    assert outcomes[0].ok and "given_wind0: not kept in the cache" in printed


def test_a_cache_folder_that_cannot_be_made_is_refused_before_any_work(tmp_path, capsys, solves):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder", encoding="utf-8")
    code = cli.main(["reproduce", "--only", "sec5a", "--out", str(tmp_path / "out"), "--cache", str(blocker / "c")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("gekko-tow reproduce: error: --cache = ")
    assert "lies under" in err and not solves
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def _instant_solve(case):
    """study._solve with the stand-in solver, for the engine's worker processes (which import the
    package afresh, so a monkeypatched solver does not reach them): (outcome, seconds)."""
    return study.Outcome(case, instant_result(case.problem, case.tuning, case.guess)), 0.01


def test_cases_warm_started_from_a_result_are_run_and_counted_down(tmp_path, solves, monkeypatch):
    """A case whose guess is a result (a continuation, a cross-check's warm start) is told apart by
    name: its tables have no truth value, so the countdown must not compare cases with ==."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    monkeypatch.setattr(study, "_solve", _instant_solve)
    warm = gt.study.Case("given_wind5", gt.with_wind(PROBLEM, (0.0, 5.0, 0.0)), guess=instant_result(PROBLEM))
    outcomes, printed = run([gt.study.Case("given_wind0", PROBLEM), warm], ResultCache(tmp_path), jobs=2)
    assert [o.ok for o in outcomes] == [True, True]  # solved in the workers (two jobs: the cases come back as copies)
    assert "for 1 case left" in printed
