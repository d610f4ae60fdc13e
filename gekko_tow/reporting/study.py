"""Running a study's cases: progress on the terminal, parallel processes, failures kept.

A case that fails (the solver gives up, the trajectory breaks its limits) is
reported with its status and does not stop the others.  An interrupt (Ctrl-C,
or SIGTERM as :class:`~gekko_tow.errors.Terminated`) stops them all: queued
cases are cancelled and the worker processes are terminated, each killing its
``apm`` and removing its run folder before it exits.
"""
from __future__ import annotations

import concurrent.futures
import os
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..checks import typed_arguments
from ..errors import SolveError, Terminated
from ..optimisation.problem import MPCTuning, TrackingProblem
from ..optimisation.trajectory import TrajectoryResult, solve_trajectory
from ..simulation.replay import BAND_TOLERANCE, DRIFT_LIMIT_M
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
    """

    name: str
    problem: TrackingProblem
    tuning: MPCTuning = MPCTuning()
    guess: TrajectoryResult | None = None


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
    """

    case: Case
    result: TrajectoryResult | None
    error: str | None = None

    @property
    def ok(self) -> bool:
        """Whether the case was solved."""
        return self.result is not None


def _solve(case: Case) -> Outcome:
    try:
        return Outcome(case, solve_trajectory(case.problem, case.tuning, guess=case.guess))
    except SolveError as err:
        return Outcome(case, None, str(err))


WORKER_EXIT_S = 5.0  # how long terminated workers get to clean up before they are killed
_solving = False     # in a worker process: a case is being solved (its cleanup must run)
_stopping = False    # in a worker process: SIGTERM has arrived; take no further case


def _start_worker() -> None:
    """Worker processes leave Ctrl-C to the parent (a terminal sends it to all of them) and
    turn SIGTERM, which the parent sends to stop them, into :class:`Terminated`."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _worker_terminated)


def _worker_terminated(signum, frame) -> None:
    global _stopping
    if _stopping:
        return
    _stopping = True
    if _solving:
        raise Terminated()
    os._exit(128 + signum)  # idle: nothing to clean up


def _solve_in_worker(case: Case) -> Outcome:
    global _solving
    if _stopping:
        os._exit(128 + signal.SIGTERM)
    _solving = True
    try:
        return _solve(case)
    except Terminated:
        # apm was killed and the run folder removed on the way here; exit without a result.
        os._exit(128 + signal.SIGTERM)
    finally:
        _solving = False


def _stop(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel the queued cases; terminate the workers, then kill any still alive after WORKER_EXIT_S."""
    # The executor offers no public handle on its processes (and drops it once it is broken).
    workers = list((pool._processes or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for worker in workers:
        worker.terminate()
    deadline = time.monotonic() + WORKER_EXIT_S
    for worker in workers:
        worker.join(max(0.0, deadline - time.monotonic()))
        if worker.is_alive():
            worker.kill()
            worker.join()


def run_cases(cases: list[Case], jobs: int = 1, out=sys.stdout) -> list[Outcome]:
    """Solve every case (``jobs`` processes at a time), printing each start and finish.

    A :class:`SolveError` (failed solve, or limits violated) becomes a failed :class:`Outcome`,
    so one bad case does not cost the others.

    Parameters
    ----------
    cases : list of Case
        The cases, independent of each other.
    jobs : int
        Processes at a time; 1 solves in this process.
    out : file-like
        Where progress lines go.

    Returns
    -------
    list of Outcome
        In the order of ``cases``.
    """
    start = time.perf_counter()

    def finished(outcome: Outcome) -> None:
        elapsed = time.perf_counter() - start
        if outcome.ok:
            r = outcome.result
            drift = f", replay drift {r.replay.drift_m:.3f} m" if r.replay else ""
            print(f"[{elapsed:6.1f} s] {outcome.case.name}: done in {r.wall_time_s:.1f} s, "
                  f"{r.iterations} IPOPT iterations, objective {r.objective:.4g}{drift}",
                  file=out, flush=True)
        else:
            print(f"[{elapsed:6.1f} s] {outcome.case.name}: FAILED — {outcome.error}", file=out, flush=True)

    outcomes = {}
    if jobs <= 1:
        for case in cases:
            print(f"[{time.perf_counter() - start:6.1f} s] {case.name}: solving", file=out, flush=True)
            outcomes[case.name] = _solve(case)
            finished(outcomes[case.name])
    else:
        pool = concurrent.futures.ProcessPoolExecutor(jobs, initializer=_start_worker)
        try:
            futures = {pool.submit(_solve_in_worker, case): case for case in cases}
            for case in cases:
                print(f"[{time.perf_counter() - start:6.1f} s] {case.name}: queued", file=out, flush=True)
            for future in concurrent.futures.as_completed(futures):
                outcome = future.result()
                outcomes[outcome.case.name] = outcome
                finished(outcome)
        except BaseException:
            _stop(pool)
            raise
        pool.shutdown()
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
        ``status`` and (failed cases) ``error``.
    """
    rows = []
    for o in outcomes:
        row = {"case": o.case.name, "status": "ok" if o.ok else "failed"}
        if o.ok:
            row.update(summarize(o.result))
        else:
            wind = o.case.problem.wind
            row.update(wind_n_m_s=wind[0], wind_e_m_s=wind[1], wind_d_m_s=wind[2],
                       initial=o.case.problem.initial, error=o.error)
        rows.append(row)
    return integer_counts(pd.DataFrame(rows))


TABLE_HEADERS = {
    "case": "case", "status": "status", "p_m0": "p_m^0 (m)", "v_m0": "v_m^0 (m/s)",
    "wall_time_s": "wall (s)", "iterations": "IPOPT it.", "objective": "Φ (OBJFCNVAL)",
    "tracking_m2s": "∫‖e‖²dt (m²s)", "tracking_rms_m": "RMS err (m)", "tracking_max_m": "max err (m)",
    "worst_excursion_opt_pct": "worst CV excursion, nodes (%)",
    "worst_excursion_replay_pct": "worst CV excursion, replay (%)",
    "replay_drift_m": "replay drift (m)", "paper_p_m0_m": "paper p_m^0 (m)",
    "paper_solve_time_s": "paper time (s)", "paper_objective": "paper Φ",
}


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
    for row in table[table["status"] == "ok"].itertuples():
        lines.append(claim(
            f"{row.case}: every CV within its limits (≤ {tolerance:g} % of the band) at every "
            f"node and in the replay",
            row.worst_excursion_opt_pct <= tolerance
            and row.worst_excursion_replay_pct <= tolerance,
            f"worst {row.worst_excursion_opt_pct:.2f} % at nodes, {row.worst_excursion_replay_pct:.2f} % in replay"))
        lines.append(claim(f"{row.case}: replay reproduces the drogue path within {DRIFT_LIMIT_M} m",
                           row.replay_drift_m <= DRIFT_LIMIT_M, f"drift {row.replay_drift_m:.3f} m"))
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
            "views": plots.plot_trajectory(r.frame, title=label),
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
