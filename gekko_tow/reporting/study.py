"""Running a study's cases: progress on the terminal, parallel processes, failures kept.

A case that fails (the solver gives up, the trajectory breaks its limits, its worker process
dies) is reported with its status and does not stop the others.  Cases run in parallel on the
job engine (:mod:`gekko_tow.reporting.jobs`, the one ``gekko-tow sweep`` runs on); an interrupt
(Ctrl-C, or SIGTERM as :class:`~gekko_tow.errors.Terminated`) stops them all: queued cases are
dropped and busy workers end at once, their ``apm`` with them, their run folders removed.
"""
from __future__ import annotations

import contextlib
import contextvars
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import pandas as pd

from ..checks import typed_arguments
from ..errors import ScenarioError, SolveError, Terminated, WorkerDied
from ..optimisation.problem import MPCTuning, TrackingProblem
from ..optimisation.robust import robust_solve, starts
from ..optimisation.trajectory import TrajectoryResult, solve_trajectory
from ..simulation.replay import BAND_TOLERANCE, DRIFT_LIMIT_M
from .cache import ResultCache
from .jobs import job_batch
from .markdown import markdown_table, staged_output
from .summary import integer_counts, paper_results, summarize


@dataclass(frozen=True)
class Case:
    """One case of a study: a named problem and its tuning.

    Parameters
    ----------
    name : str
        Short name, used in file names and tables (e.g. ``"free_wind5"``).
    problem : TrackingProblem
        What to solve.
    tuning : MPCTuning
        How to discretise and weight it.
    guess : TrajectoryResult or None
        A neighbouring problem's solution to warm-start from (``solve_trajectory``'s
        ``guess``); None: the library's fly-in.
    started_from : str
        How that guess was found, for the study's table (``"fly-in"``, or the wind
        continuation it came from: :func:`continue_in_wind`).
    robust : bool
        Solve from several starts instead (:func:`~gekko_tow.optimisation.robust.robust_solve`,
        ``guess`` unused), for a case on a knife edge; its outcome's ``spread`` tells how they
        went (the study's ``started from`` column), and it is never re-used from a cache.
    """

    name: str
    problem: TrackingProblem
    tuning: MPCTuning = MPCTuning()
    guess: TrajectoryResult | None = None
    started_from: str = "fly-in"
    robust: bool = False


@dataclass(frozen=True)
class Outcome:
    """What became of a case: a result, or the error that stopped it (the study goes on).

    Parameters
    ----------
    case : Case
        The case.
    result : TrajectoryResult or None
        The solved, replayed trajectory; ``None`` if the case failed.
    error : str or None
        Why it failed (the solver's status), if it did.
    spread : str or None
        A robust case's starts and how many reached its optimum
        (:meth:`~gekko_tow.optimisation.robust.RobustSolve.describe`).
    """

    case: Case
    result: TrajectoryResult | None
    error: str | None = None
    spread: str | None = None

    @property
    def ok(self) -> bool:
        """Whether the case was solved."""
        return self.result is not None


def _solve(case: Case) -> tuple[Outcome, float]:
    """The case's outcome and its wall time, s (a failed case's too)."""
    start = time.perf_counter()
    try:
        if case.robust:
            solved = robust_solve(case.problem, case.tuning)
            outcome = Outcome(case, solved.result, spread=solved.describe())
        else:
            outcome = Outcome(case, solve_trajectory(case.problem, case.tuning, guess=case.guess))
    except SolveError as err:
        outcome = Outcome(case, None, str(err))
    return outcome, time.perf_counter() - start


@contextlib.contextmanager
def interrupts() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt and SIGTERM :class:`~gekko_tow.errors.Terminated` — the
    first one only: after it both are ignored while the program cleans up.  Without it SIGTERM
    kills Python at once, leaving ``apm`` running and its run folder behind.  (Main thread only.)

    Yields
    ------
    None
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum, frame):
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def run_script(main: Callable[[], int]) -> int:
    """A study script's ``main()`` under :func:`interrupts`: Ctrl-C or SIGTERM unwind it (no
    ``apm`` left, no run folder, no partial output) and end it with one line.

    Parameters
    ----------
    main : callable
        Returns the exit code.

    Returns
    -------
    int
        ``main``'s code, or 128 + the signal's number after an interrupt.
    """
    try:
        with interrupts():
            return main()
    except KeyboardInterrupt as stop:
        terminated = isinstance(stop, Terminated)
        print(f"{Path(sys.argv[0]).name}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return 128 + (signal.SIGTERM if terminated else signal.SIGINT)


@dataclass(frozen=True)
class StudyRun:
    """What ``gekko-tow reproduce`` tells :func:`run_cases` about the study it runs (:func:`running_study`).

    Parameters
    ----------
    study : str
        The study's name: the cache's folder and the cost records' prefix.
    cache : ResultCache or None
        Solved cases to re-use and keep, and what cases cost before; None: neither.
    later_s : float
        Expected wall time of the studies after this one, s (for the whole run's ETA).
    unmeasured : tuple of str
        Later studies with no measured cost yet (left out of ``later_s``).
    """

    study: str
    cache: ResultCache | None = None
    later_s: float = 0.0
    unmeasured: tuple[str, ...] = ()


_RUN: contextvars.ContextVar[StudyRun | None] = contextvars.ContextVar("gekko_tow_study_run", default=None)


@contextlib.contextmanager
def running_study(run: StudyRun) -> Iterator[None]:
    """Every :func:`run_cases` inside the block re-uses and keeps cases in ``run.cache`` and
    prints ETA lines for ``run.study`` and the whole run.

    Parameters
    ----------
    run : StudyRun
        The study and its cache.

    Yields
    ------
    None
    """
    token = _RUN.set(run)
    try:
        yield
    finally:
        _RUN.reset(token)


# Expected wall time of a case never measured before, s per time point per cable link: the
# paper's Section V cases took 0.3-0.8 s on the project's 2-core VM (e.g. 62 points x 2 links
# in 55-101 s).  The estimate is scaled by the cases measured as they finish.
EXPECTED_S_PER_POINT_LINK = 0.6


def duration(seconds: float) -> str:
    """``"1h02m"``, ``"3m05s"`` or ``"42s"``.

    Parameters
    ----------
    seconds : float
        A span, s (negative counts as 0).

    Returns
    -------
    str
    """
    s = round(max(0.0, seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s"


class _Estimate:
    """The remaining time of a study's cases: each case's last measured cost (or the expected
    one), all scaled by how the cases finished so far compare with their estimates."""

    def __init__(self, run: StudyRun, cases: list[Case], jobs: int):
        self.run, self.jobs, self.done, self.actual = run, max(1, jobs), 0.0, 0.0
        self.cost, measured = {}, 0
        for case in cases:
            known = run.cache.cost(f"case:{run.study}/{case.name}") if run.cache else None
            measured += known is not None
            points = len(case.problem.solve_times)
            solves = len(starts(case.problem, case.tuning)) if case.robust else 1  # one solve per start
            self.cost[case.name] = known if known is not None else \
                EXPECTED_S_PER_POINT_LINK * points * case.problem.system.cable.links * solves
        self.basis = "measured before" if measured == len(cases) else \
            "expected" if not measured else f"{measured} of {len(cases)} measured before"

    def finished(self, case: Case, seconds: float) -> None:
        self.done += self.cost[case.name]
        self.actual += seconds

    def line(self, left: list[Case]) -> str:
        scale = self.actual / self.done if self.done > 0 else 1.0
        costs = [scale * self.cost[c.name] for c in left]
        remaining = max(sum(costs) / min(self.jobs, len(costs)), max(costs)) if costs else 0.0
        whole = f"whole run {duration(remaining + self.run.later_s)}"
        if self.run.unmeasured:
            whole += f" + {', '.join(self.run.unmeasured)} (not measured yet)"
        basis = self.basis if not self.done else f"{self.basis}, x{scale:.2f} as measured so far"
        return (f"ETA {self.run.study}: {duration(remaining)} for {len(left)} case{'s' * (len(left) != 1)} "
                f"left ({basis}, {self.jobs} job{'s' * (self.jobs > 1)}); {whole}")


def run_cases(cases: list[Case], jobs: int = 1, out=sys.stdout) -> list[Outcome]:
    """Solve every case (``jobs`` processes at a time), printing each start and finish.

    A :class:`SolveError` (failed solve, or limits violated) or, with ``jobs`` > 1, the death of
    the worker process solving it (:class:`~gekko_tow.errors.WorkerDied`) becomes a failed
    :class:`Outcome`, so one bad case does not cost the others.  Inside :func:`running_study` (as ``gekko-tow
    reproduce`` runs a study) a case kept in the run's cache is re-used instead of solved (and
    says so), every solved case is kept, and an ETA line for the study and the whole run is
    printed at the start and after every case.

    Parameters
    ----------
    cases : list of Case
        The cases, independent of each other.
    jobs : int
        Processes at a time, on the job engine (:func:`~gekko_tow.reporting.jobs.job_batch`: the
        run's shared cluster inside ``gekko-tow reproduce``); 1 solves in this process.
    out : file-like
        Where progress lines go.

    Returns
    -------
    list of Outcome
        In the order of ``cases``.
    """
    start = time.perf_counter()
    run = _RUN.get()
    cache = run.cache if run is not None else None

    def say(text: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {text}", file=out, flush=True)

    outcomes = {}
    for case in cases:
        # A robust case is not kept: its spread of starts is part of its outcome.
        kept = cache.get(run.study, case) if cache is not None and not case.robust else None
        if kept is not None:
            result, solved = kept
            outcomes[case.name] = Outcome(case, result)
            say(f"{case.name}: re-used from the cache (solved {solved} in {result.wall_time_s:.1f} s, "
                f"{result.iterations} IPOPT iterations, objective {result.objective:.4g}); --fresh solves it again")
    todo = [case for case in cases if case.name not in outcomes]
    if cache is not None and outcomes:
        say(f"{run.study}: {len(outcomes)} of {len(cases)} cases re-used from {cache.directory}, "
            f"{len(todo)} to solve")
    estimate = _Estimate(run, todo, jobs) if run is not None and todo else None
    left = list(todo)

    def finished(outcome: Outcome, seconds: float | None) -> None:
        if outcome.ok:
            r = outcome.result
            drift = f", replay drift {r.replay.drift_m:.3f} m" if r.replay else ""
            say(f"{outcome.case.name}: done in {r.wall_time_s:.1f} s, {r.presolve.iterations} + {r.report.iterations} "
                f"iterations (COLDSTART pass + optimisation), "
                f"objective {r.objective:.4g}{drift}")
            if cache is not None and not outcome.case.robust and not cache.put(run.study, outcome.case, r):
                say(f"{outcome.case.name}: not kept in the cache (not describable as data, or the cache "
                    f"cannot be written); the next run solves it again")
        else:
            say(f"{outcome.case.name}: FAILED — {outcome.error}")
            if cache is not None and seconds is not None:
                cache.record(f"case:{run.study}/{outcome.case.name}", seconds)
        left[:] = [c for c in left if c.name != outcome.case.name]  # by name: a warm start's tables have no ==
        if estimate is not None and seconds is not None:
            estimate.finished(outcome.case, seconds)
            if left:
                say(estimate.line(left))

    if estimate is not None:
        say(estimate.line(left))
    if jobs <= 1:
        for case in todo:
            say(f"{case.name}: solving")
            outcome, seconds = _solve(case)
            outcomes[case.name] = outcome
            finished(outcome, seconds)
    elif todo:
        with job_batch(jobs) as batch:
            for case in todo:
                batch.submit(_solve, case, tag=case)
                say(f"{case.name}: queued")
            for job in batch:
                try:
                    outcome, seconds = job.result()
                except WorkerDied as err:  # no time measured: none is recorded
                    outcome, seconds = Outcome(job.tag, None, str(err)), None
                outcomes[outcome.case.name] = outcome
                finished(outcome, seconds)
    return [outcomes[case.name] for case in cases]


def outcome_table(outcomes: list[Outcome]) -> pd.DataFrame:
    """One summary row per case; failed cases keep their name, wind, mode and status.

    Parameters
    ----------
    outcomes : list of Outcome
        The study's cases, solved or failed.

    Returns
    -------
    pandas.DataFrame
        :func:`summarize`'s columns (:func:`integer_counts`: counts as integers), plus ``case``,
        ``status``, ``started_from`` and (failed cases) ``error``.
    """
    rows = []
    for o in outcomes:
        row = {"case": o.case.name, "status": "ok" if o.ok else "failed",
               "started_from": o.spread or ("robust" if o.case.robust else o.case.started_from)}
        if o.ok:
            row.update(summarize(o.result))
        else:
            wind = o.case.problem.wind
            row.update(wind_n_m_s=wind[0], wind_e_m_s=wind[1], wind_d_m_s=wind[2],
                       initial=o.case.problem.initial, error=o.error)
        rows.append(row)
    return integer_counts(pd.DataFrame(rows))


TABLE_HEADERS = {
    "case": "case", "status": "status", "started_from": "started from", "best": "best",
    "p_m0": "p_m^0 (m)", "v_m0": "v_m^0 (m/s)",
    "wall_time_s": "wall (s)", "iterations": "IPOPT it.", "objective": "Φ (OBJFCNVAL)",
    "tracking_m2s": "∫‖e‖²dt (m²s)", "tracking_rms_m": "RMS err (m)", "tracking_max_m": "max err (m)",
    "worst_excursion_opt_pct": "worst CV excursion, nodes (%)",
    "worst_excursion_replay_pct": "worst CV excursion, replay (%)",
    "replay_drift_m": "replay drift (m)", "paper_p_m0_m": "paper p_m^0 (m)",
    "paper_solve_time_s": "paper time (s)", "paper_objective": "paper Φ",
}


CONTINUED = "_continued"  # name suffix of a case solved again by wind continuation


def continue_in_wind(outcomes: list[Outcome], sources: dict, out=sys.stdout) -> list[Outcome]:
    """Cases of a study solved again by continuation in the wind, each warm-started from a calmer
    solution: in the windy cases the fly-in can stop in a far worse local optimum.

    ``sources`` maps a case's name to where its continuation starts, in the order to solve them:

    * another case's name (a calmer wind on the same path and grid): that case's continued
      solution if it has one by then, else its own — so ``{"w5": "w0", "w10": "w5"}`` follows
      0 → 5 → 10 m/s;
    * a fraction of the case's own wind: its problem in that wind (:func:`with_wind`, the same
      grid; a path that depends on the wind follows it) solved first from the fly-in.

    A continuation whose start did not solve fails too (it is not solved cold under its name).

    Parameters
    ----------
    outcomes : list of Outcome
        The study's cases as solved from the fly-in.
    sources : dict of str to str or float
        Case name → the case or the fraction of its wind its continuation starts from.
    out : file-like
        Where progress lines go.

    Returns
    -------
    list of Outcome
        One per entry of ``sources``, named ``case + CONTINUED``, with ``started_from`` saying
        how it was started.
    """
    from ..optimisation.trajectory import with_wind

    cases = {o.case.name: o for o in outcomes}
    unknown = sorted(({*sources} | {v for v in sources.values() if isinstance(v, str)}) - set(cases))
    if unknown:
        raise ScenarioError(f"sources: {', '.join(unknown)} not among the cases ({', '.join(cases) or 'none'})")
    continued: dict[str, Outcome] = {}
    for name, source in sources.items():
        case = cases[name].case
        if isinstance(source, str):
            start = continued.get(source)
            start = start if start is not None and start.ok else cases[source]
            how = f"wind continuation from {start.case.name}"
        else:
            step = Case(f"{name}_step{source:g}", with_wind(case.problem, [source * w for w in case.problem.wind]),
                        case.tuning)
            start = run_cases([step], out=out)[0]
            how = f"wind continuation from its path in {source:g} × its wind"
        target = Case(name + CONTINUED, case.problem, case.tuning, start.result, how)
        continued[name] = run_cases([target], out=out)[0] if start.ok else \
            Outcome(target, None, f"its warm start {start.case.name} did not solve: {start.error}")
    return list(continued.values())


def base_case(name: str) -> str:
    """The case a (possibly continued) case's name belongs to: ``"free_wind5_continued"`` →
    ``"free_wind5"``.

    Parameters
    ----------
    name : str
        A case's name.

    Returns
    -------
    str
        ``name`` without :data:`CONTINUED`.
    """
    return name.removesuffix(CONTINUED)


@typed_arguments
def mark_best(table: pd.DataFrame) -> pd.DataFrame:
    """``best`` (✓) on the solved row with the lowest Φ_tracking of each case among its starts
    (fly-in or wind continuation: :func:`base_case`).

    Every solved case of a study is honest: a trajectory that breaks its limits or drifts from
    its replay is a failed case (:class:`~gekko_tow.errors.LimitsViolated`).

    Parameters
    ----------
    table : pandas.DataFrame
        An :func:`outcome_table` (or :func:`comparison_table`).

    Returns
    -------
    pandas.DataFrame
        A copy with a ``best`` column.
    """
    table = table.copy()
    table["best"] = ""
    solved = table[table["status"] == "ok"]
    if len(solved):
        chosen = solved.groupby(solved["case"].map(base_case))["tracking_m2s"].idxmin()
        table.loc[chosen.to_numpy(), "best"] = "✓"
    return table


BEST_HEADERS = {"paper_case": "paper case", "paper_objective": "paper Φ",
                "best_tracking_m2s": "best honest Φ_tracking (m²s)", "ratio": "÷ paper", "best_case": "our case",
                "found_by": "found by", "candidates": "honest solutions (case: Φ_tracking)"}


@typed_arguments
def best_honest(table: pd.DataFrame, paper_table: str) -> pd.DataFrame:
    """Per number of the paper's table: our lowest honest Φ_tracking, which case and start found it,
    and every honest solution it was chosen from.

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`comparison_table`; rows without a paper Φ are left out.
    paper_table : {"table2", "table3", "table4"}
        The paper's table, for the row labels.

    Returns
    -------
    pandas.DataFrame
        One row per paper wind: ``paper_case``, ``paper_objective``, ``best_tracking_m2s``, ``ratio``
        (ours ÷ the paper's), ``best_case``, ``found_by`` (initial state and start) and ``candidates``;
        ``found_by`` is ``"no honest solution"`` when none solved.
    """
    rows = []
    for wind, cases in table[table["paper_objective"].notna()].groupby("wind_e_m_s", sort=True):
        paper = float(cases["paper_objective"].iloc[0])
        row = {"paper_case": f"Table {paper_table[-1]}, {wind:g} m/s", "paper_objective": paper}
        solved = cases[cases["status"] == "ok"]
        if solved.empty:
            rows.append({**row, "found_by": "no honest solution"})
            continue
        best = solved.loc[solved["tracking_m2s"].idxmin()]
        start = f"{best['initial']} initial state, {best['started_from']}" if "initial" in best \
            else best["started_from"]
        rows.append({**row, "best_tracking_m2s": best["tracking_m2s"], "ratio": best["tracking_m2s"] / paper,
                     "best_case": best["case"], "found_by": start,
                     "candidates": ", ".join(f"{r.case}: {r.tracking_m2s:.4g}" for r in solved.itertuples())})
    return pd.DataFrame(rows)


@typed_arguments
def best_section(table: pd.DataFrame, paper_table: str) -> tuple[str, ...]:
    """The Markdown section of :func:`best_honest`, to go after a study's table (``notes``).

    Parameters
    ----------
    table : pandas.DataFrame
        A :func:`comparison_table`.
    paper_table : {"table2", "table3", "table4"}
        The paper's table.

    Returns
    -------
    tuple of str
        Markdown lines.
    """
    best = best_honest(table, paper_table)
    for column in ("paper_objective", "best_tracking_m2s", "ratio"):  # 4 significant digits, 0.007 or 4203
        if column in best:
            best[column] = [f"{v:.4g}" if pd.notna(v) else v for v in best[column]]
    return ("## Best honest Φ per paper number", "",
            "The lowest Φ_tracking = ∫‖p_dr − p_dr^d‖² dt over [0, t1] among this study's honest solutions "
            "(every CV within its limits at the nodes and in the replay, replay drift ≤ "
            f"{DRIFT_LIMIT_M:g} m) of the paper's case, over initial states and starts (fly-in, wind "
            "continuation); ✓ in the table above marks each case's best start.", "",
            markdown_table(best, {k: v for k, v in BEST_HEADERS.items() if k in best.columns}), "")


def comparison_table(outcomes: list[Outcome], paper_table: str) -> pd.DataFrame:
    """Our rows (rounded p_m^0, v_m^0, worst excursions) beside the paper's, matched by wind.

    Parameters
    ----------
    outcomes : list of Outcome
        The study's cases, solved or failed.
    paper_table : {"table2", "table3", "table4"}
        The paper's table to set beside ours.

    Returns
    -------
    pandas.DataFrame
        :func:`outcome_table` with ``p_m0``/``v_m0`` tuples and the paper's ``paper_*`` columns.
    """
    table = outcome_table(outcomes)
    if "p_m0_n_m" in table:
        def rounded(columns, digits):
            return [tuple(round(float(v), digits) for v in row) if ok == "ok" else None
                    for row, ok in zip(table[columns].to_numpy(), table["status"])]
        table["p_m0"] = rounded(["p_m0_n_m", "p_m0_e_m", "p_m0_d_m"], 0)
        table["v_m0"] = rounded(["v_m0_n_m_s", "v_m0_e_m_s", "v_m0_d_m_s"], 1)
    return table.merge(paper_results(paper_table), on="wind_e_m_s", how="left")


def unsolved_status(reason: str) -> str:
    """The table status of a case whose not solving is a finding of its study, not a failure.

    Some cases are *expected* to be able to fail: a reading of the paper other than the one
    the library stands behind, say, whose infeasibility is the answer to the study's
    question.  Their rows say why they did not solve, and the study still succeeds
    (``StudyResult.findings``); a case that must solve and does not is a failure
    (``StudyResult.failures``).

    Parameters
    ----------
    reason : str
        Why it did not solve: IPOPT's or APM's status (``SolveError.status``) or the
        error's message.

    Returns
    -------
    str
        ``"infeasible (IPOPT: …)"`` for a point of local infeasibility, else ``"not solved (…)"``.
    """
    return f"infeasible (IPOPT: {reason})" if "infeasib" in reason.lower() else f"not solved ({reason})"


def claim(text: str, holds: bool, evidence: str) -> str:
    """One Markdown line: a claim of the paper, whether our numbers bear it out, and the numbers.

    Parameters
    ----------
    text : str
        The claim.
    holds : bool
        Whether it holds, computed from the numbers.
    evidence : str
        The numbers that decide it.

    Returns
    -------
    str
        A Markdown list item.
    """
    return f"- {'✅ holds' if holds else '❌ does not hold'}: {text} — {evidence}"


@typed_arguments
def honesty_claims(table: pd.DataFrame) -> list[str]:
    """Per solved case: every CV within its limits at the nodes and in the replay; replay drift.

    Parameters
    ----------
    table : pandas.DataFrame
        An :func:`outcome_table` (or :func:`comparison_table`).

    Returns
    -------
    list of str
        Two :func:`claim` lines per solved case.
    """
    lines, tolerance = [], 100 * BAND_TOLERANCE
    for row in table[table["status"] == "ok"].to_dict("records"):
        # The summary reports [0, t1] and a free lead-in apart: the claims cover both.
        nodes, replay, drift = (pd.Series([row[c], row.get(f"lead_in_{c}")], dtype=float).max()
                                for c in ("worst_excursion_opt_pct", "worst_excursion_replay_pct", "replay_drift_m"))
        lines.append(claim(
            f"{row['case']}: every CV within its limits (≤ {tolerance:g} % of the band) at every "
            f"node and in the replay",
            nodes <= tolerance and replay <= tolerance,
            f"worst {nodes:.2f} % at nodes, {replay:.2f} % in replay"))
        lines.append(claim(f"{row['case']}: replay reproduces the drogue path within {DRIFT_LIMIT_M} m",
                           drift <= DRIFT_LIMIT_M, f"drift {drift:.3f} m"))
    return lines


def case_figures(outcomes: list[Outcome], folder: Path, prefix: str, title: str) -> list[str]:
    """Views, constrained variables and a_m of every solved case, saved as PNG.

    Parameters
    ----------
    outcomes : list of Outcome
        The study's cases, solved or failed.
    folder : pathlib.Path
        Where to save them.
    prefix : str
        File-name prefix (the study's name).
    title : str
        Figure-title prefix.

    Returns
    -------
    list of str
        The file names written, ``{prefix}_{case}_{views,limits,accel}.png``.
    """
    from . import plots

    names = []
    for o in outcomes:
        if not o.ok:
            continue
        r = o.result
        label = f"{title}, {o.case.name}"
        figures = {
            "views": plots.plot_solution(r, "views", title=label),
            "limits": plots.plot_limits(r.frame, r.problem.cv_bands,
                                        replay=r.replay.frame if r.replay else None, title=label),
            "accel": plots.plot_acceleration(r.frame, title=label),
        }
        for kind, figure in figures.items():
            name = f"{prefix}_{o.case.name}_{kind}.png"
            figure.savefig(folder / name, dpi=110)
            names.append(name)
    return names


def write_trajectories(outcomes: list[Outcome], folder: Path, prefix: str) -> None:
    """The optimised trajectory (time points) and its replay (fine grid) of every solved case, as CSV.

    Parameters
    ----------
    outcomes : list of Outcome
        The study's cases, solved or failed.
    folder : pathlib.Path
        Where to write them.
    prefix : str
        File-name prefix (the study's name).
    """
    for o in outcomes:
        if o.ok:
            o.result.frame.to_csv(folder / f"{prefix}_{o.case.name}.csv", index=False)
            if o.result.replay is not None:
                o.result.replay.frame.to_csv(folder / f"{prefix}_{o.case.name}_replay.csv", index=False)


@typed_arguments
def write_study(name: str, title: str, outcomes: list[Outcome], table: pd.DataFrame,
                headers: dict, claims: list[str], out_dir, figure_title: str,
                notes: tuple[str, ...] = ()) -> StudyResult:
    """Write a trajectory study's table (CSV, Markdown with its claims), trajectories and figures
    into ``out_dir`` all at once (:func:`staged_output`), and return what ``gekko-tow reproduce``
    assembles.

    Parameters
    ----------
    name : str
        The study's short name (file-name prefix), e.g. ``"sec5a"``.
    title : str
        Heading of its Markdown section.
    outcomes : list of Outcome
        The study's cases, solved or failed.
    table : pandas.DataFrame
        The study's table (e.g. :func:`comparison_table`).
    headers : dict of str to str
        Column → Markdown header; columns absent from ``table`` are skipped.
    claims : list of str
        :func:`claim` lines.
    out_dir : str or os.PathLike
        The study's output folder.
    figure_title : str
        Figure-title prefix.
    notes : tuple of str
        Markdown paragraphs after the table.

    Returns
    -------
    StudyResult
        The table, the Markdown, the figure names and whether every case was solved.
    """
    headers = {k: v for k, v in headers.items() if k in table.columns}
    with staged_output(out_dir) as scratch:
        write_trajectories(outcomes, scratch, name)
        table.to_csv(scratch / f"{name}_table.csv", index=False)
        names = case_figures(outcomes, scratch, name, figure_title)
        text = "\n".join([f"# {title}", "", markdown_table(table, headers), "", *notes,
                          "## The paper's claims", "", *claims, "",
                          "## Figures", "", *[f"![{n}]({n})" for n in names], ""])
        (scratch / f"{name}_table.md").write_text(text, encoding="utf-8")
    failures = [f"{o.case.name}: {o.error}" for o in outcomes if not o.ok]
    return StudyResult(name, table, text, names, not failures, failures)


@dataclass(frozen=True)
class StudyResult:
    """One study's outcome, returned by ``run(out_dir, *, quick, jobs)`` of each study module.

    ``markdown`` is the study's report section; it links its figures by bare
    file name (relative to the study's output folder), and ``figures`` lists
    those names so the combined report can re-root the links.  ``ok`` is
    False when a case that must solve failed; ``failures`` says which, with the
    solver status.  ``findings`` lists the cases whose not solving (or not
    honestly) is a result the study reports in its table (:func:`unsolved_status`),
    which do not make it fail.

    Parameters
    ----------
    name : str
        The study's short name.
    table : pandas.DataFrame
        Its table.
    markdown : str
        Its report section.
    figures : list of str
        Figure file names the Markdown links.
    ok : bool
        Whether every case was solved.
    failures : list of str
        ``"case: status"`` per failed case.
    findings : list of str
        ``"case: status"`` per case whose failure is a finding, not a failure of the study.
    """

    name: str
    table: pd.DataFrame
    markdown: str
    figures: list[str] = field(default_factory=list)
    ok: bool = True
    failures: list[str] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)
