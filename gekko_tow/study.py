"""Running a study's cases: progress on the terminal, parallel processes, failures kept.

A case that fails (the solver gives up, the replay is not honest) is
reported with its status and does not stop the others.
"""
from __future__ import annotations

import concurrent.futures
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import SolveError
from .mpc import MPCTuning, TrackingProblem, TrajectoryResult, solve_trajectory
from .summary import summarize


@dataclass(frozen=True)
class Case:
    name: str
    problem: TrackingProblem
    tuning: MPCTuning = MPCTuning()


@dataclass(frozen=True)
class Outcome:
    case: Case
    result: TrajectoryResult | None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.result is not None


def _solve(case: Case) -> Outcome:
    try:
        return Outcome(case, solve_trajectory(case.problem, case.tuning))
    except SolveError as err:
        return Outcome(case, None, str(err))


def run_cases(cases: list[Case], jobs: int = 1, out=sys.stdout) -> list[Outcome]:
    """Solve every case (``jobs`` processes at a time), printing each start and finish."""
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
        with concurrent.futures.ProcessPoolExecutor(jobs) as pool:
            futures = {pool.submit(_solve, case): case for case in cases}
            for case in cases:
                print(f"[{time.perf_counter() - start:6.1f} s] {case.name}: queued", file=out, flush=True)
            for future in concurrent.futures.as_completed(futures):
                outcome = future.result()
                outcomes[outcome.case.name] = outcome
                finished(outcome)
    return [outcomes[case.name] for case in cases]


def outcome_table(outcomes: list[Outcome]) -> pd.DataFrame:
    """One summary row per case; failed cases keep their name and status."""
    rows = []
    for o in outcomes:
        row = {"case": o.case.name, "status": "ok" if o.ok else "failed"}
        row.update(summarize(o.result) if o.ok else {"error": o.error})
        rows.append(row)
    return pd.DataFrame(rows)


def write_trajectories(outcomes: list[Outcome], folder: Path, prefix: str) -> None:
    """The optimised trajectory (time points) and its replay (fine grid) of every solved case."""
    for o in outcomes:
        if o.ok:
            o.result.frame.to_csv(folder / f"{prefix}_{o.case.name}.csv", index=False)
            if o.result.replay is not None:
                o.result.replay.frame.to_csv(folder / f"{prefix}_{o.case.name}_replay.csv", index=False)
