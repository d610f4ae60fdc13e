"""Robust solves: one problem from several starts, the best honest optimum kept, the spread reported.

A case on a knife edge (``sec5b_wind10_free``: Φ_tracking 251 m²s with one BLAS kernel, 2.2·10⁵
with another, measured) lands in different local optima from starts that differ in the 13th
digit. :func:`robust_solve` solves it from each of :func:`starts` — the library's initial guess
(the fly-in for a circle), that guess perturbed by ROBUST_PERTURBATION (the size of such a
kernel change), for a circle in wind the track of the fly-in without its correction for the
wind, and in wind a continuation from half the wind
(:func:`~gekko_tow.optimisation.trajectory.wind_continuation`) — and keeps the lowest
Φ_tracking among the honest ones (solved, within the limits, replayed, passed the quality
gate). Every start begins at the problem's own start (the fly-in's state at the first solve
time), so they solve the same problem. How many reached the best optimum (within AGREEMENT)
says how fragile the case is.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from ..checks import typed_arguments
from ..errors import LimitsViolated, PoorLocalOptimum, SolveError
from ..model.table import TIME
from .guess import Guess, fly_in, fly_onto, initial_guess
from .problem import CIRCLES, MPCTuning, TrackingProblem
from .trajectory import TrajectoryResult, solve_trajectory, wind_continuation

ROBUST_PERTURBATION = 1e-12  # relative: another BLAS kernel changes the model's coefficients this much
AGREEMENT = 1e-3             # a start within 0.1 % of the best Φ_tracking reached the same optimum
CONTINUE_FROM = 0.5          # the wind continuation first solves the problem in this fraction of its wind
SEED = 0                     # of the perturbation: a robust solve is reproducible


@dataclass(frozen=True)
class RobustSolve:
    """The best honest optimum of several starts, and what every start gave.

    Parameters
    ----------
    result : TrajectoryResult
        The start with the lowest Φ_tracking among the honest ones.
    starts : pandas.DataFrame
        One row per start: ``start``, ``status`` (``"ok"`` or the error's first words),
        ``tracking_m2s``, ``objective``, ``iterations``, ``wall_time_s`` and ``at_best``
        (honest and within AGREEMENT of the best Φ_tracking); a failed start's Φ is that of its converged
        trajectory if it had one (limits violated, poor local optimum), else NaN.
    """

    result: TrajectoryResult
    starts: pd.DataFrame

    @property
    def best_start(self) -> str:
        """The name of the start that gave ``result``."""
        honest = self.starts[self.starts["status"] == "ok"]
        return str(honest.loc[honest["tracking_m2s"].idxmin(), "start"])

    def describe(self) -> str:
        """One line for tables and the terminal.

        Returns
        -------
        str
            How many starts, which won, how many reached its Φ within AGREEMENT.
        """
        n, at_best = len(self.starts), int(self.starts["at_best"].sum())
        return (f"robust: best of {n} starts ({self.best_start}); {at_best} of {n} within "
                f"{AGREEMENT:.1%} of its Φ_tracking")


@typed_arguments
def perturbed(guess: Guess, relative: float = ROBUST_PERTURBATION, seed: int = SEED) -> Guess:
    """``guess`` with every value after the first time point (the fixed start stays) scaled by
    1 + ``relative`` × u, u uniform in [-1, 1] from ``seed``.

    Parameters
    ----------
    guess : Guess
        The flight to perturb.
    relative : float
        The perturbation's relative size.
    seed : int
        Of the random numbers.

    Returns
    -------
    Guess
        The same start; the frame and accelerations perturbed.
    """
    rng = np.random.default_rng(seed)
    frame = guess.frame.copy()
    columns = [c for c in frame.columns if c != TIME]
    values = frame[columns].to_numpy(dtype=float, copy=True)
    values[1:] *= 1 + relative * rng.uniform(-1, 1, values[1:].shape)
    frame[columns] = values
    accelerations = np.array(guess.accelerations, dtype=float)
    accelerations[:, 1:] *= 1 + relative * rng.uniform(-1, 1, accelerations[:, 1:].shape)
    return Guess(guess.start, frame, accelerations)


def starts(problem: TrackingProblem, tuning: MPCTuning = MPCTuning(), *,
           check_replay: bool = True) -> list[tuple[str, Callable[[], TrajectoryResult]]]:
    """The starts of a robust solve of ``problem``, each a name and a function solving from it.

    Parameters
    ----------
    problem, tuning : TrackingProblem, MPCTuning
        What to solve and how.
    check_replay : bool
        Replay every solve.

    Returns
    -------
    list of (str, callable)
        The library's initial guess (the fly-in for a circle), that guess perturbed, the uncorrected
        fly-in's track (circle in wind), wind continuation (in wind).
    """
    flown = {}

    def library() -> Guess:  # the fly-in is a forward simulation: flown once for two starts
        if "guess" not in flown:
            flown["guess"] = initial_guess(problem)
        return flown["guess"]

    def solve(guess) -> TrajectoryResult:
        return solve_trajectory(problem, tuning, guess=guess, check_replay=check_replay, retry=False)

    found = [("initial guess", lambda: solve(library())),
             (f"initial guess perturbed by {ROBUST_PERTURBATION:g}", lambda: solve(perturbed(library())))]
    if any(problem.wind):
        if isinstance(problem.path, CIRCLES):  # its track, flown from the problem's own start
            found.append(("fly-in without wind correction", lambda: solve(
                fly_onto(problem, library().start, fly_in(problem, correct=False).frame))))
        found.append((f"wind continuation from {CONTINUE_FROM:g} x its wind",
                      lambda: wind_continuation(problem, tuning, fractions=(CONTINUE_FROM,),
                                                check_replay=check_replay)[-1]))
    return found


def _row(name: str, outcome: TrajectoryResult | SolveError) -> dict:
    result = outcome if isinstance(outcome, TrajectoryResult) else getattr(outcome, "result", None)
    status = "ok" if isinstance(outcome, TrajectoryResult) else str(outcome).split(":")[0]
    return {"start": name, "status": status,
            "tracking_m2s": np.nan if result is None else float(result.objective_parts["tracking"]),
            "objective": np.nan if result is None else float(result.objective),
            "iterations": -1 if result is None else int(result.iterations),
            "wall_time_s": np.nan if result is None else float(result.wall_time_s)}


@typed_arguments
def robust_solve(problem: TrackingProblem, tuning: MPCTuning = MPCTuning(), *,
                 check_replay: bool = True) -> RobustSolve:
    """Solve ``problem`` from every one of :func:`starts`; keep the best honest optimum.

    Parameters
    ----------
    problem, tuning : TrackingProblem, MPCTuning
        What to solve and how.
    check_replay : bool
        Replay every solve (and check its limits there).

    Returns
    -------
    RobustSolve
        The best honest result and the table of starts.

    Raises
    ------
    SolveError
        If no start gave an honest optimum: the fly-in's error as it was if it carries a
        trajectory (:class:`LimitsViolated`, :class:`PoorLocalOptimum`), else of its type with
        every start's status in its message.
    """
    outcomes = []
    for name, solve in starts(problem, tuning, check_replay=check_replay):
        try:
            outcomes.append((name, solve()))
        except SolveError as err:
            outcomes.append((name, err))
    table = pd.DataFrame([_row(name, outcome) for name, outcome in outcomes])
    honest = [(r.objective_parts["tracking"], i) for i, (_, r) in enumerate(outcomes)
              if isinstance(r, TrajectoryResult)]
    if not honest:
        first = outcomes[0][1]
        listed = "; ".join(f"{row.start}: {row.status}" for row in table.itertuples())
        if isinstance(first, (LimitsViolated, PoorLocalOptimum)):
            raise first
        raise type(first)(f"no start gave an honest optimum ({listed})", first.iterations, first.run_folder,
                          first.folder_kept, first.objective, first.log)
    best, index = min(honest)
    table["at_best"] = (table["status"] == "ok") & ((table["tracking_m2s"] - best).abs() <= AGREEMENT * best)
    return RobustSolve(outcomes[index][1], table)

