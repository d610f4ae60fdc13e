"""One row per solved case, and the paper's reported numbers beside it."""
from __future__ import annotations

import sys

import numpy as np
import pandas as pd

from ..checks import typed_arguments
from ..model.system import models_dir
from ..model.table import MACH, TIME, position_columns, tension_column
from ..optimisation.trajectory import TrajectoryResult
from ..simulation.replay import excursions, tracking_integral

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib


def excursions_pct(frame: pd.DataFrame, bands: dict) -> dict[str, float]:
    """Each CV's largest distance outside its band, as a percentage of the band's width."""
    return {name: 100 * excess / (bands[name].high - bands[name].low)
            for name, excess in excursions(frame, bands).items()}


def _span(frame: pd.DataFrame, lead_in: bool) -> pd.DataFrame:
    """The rows of the reported horizon t >= 0, or (``lead_in``) of the lead-in t <= 0."""
    t = frame[TIME].to_numpy()
    return frame[t <= 1e-9] if lead_in else frame[t >= -1e-9]


def _drift(result: TrajectoryResult, lead_in: bool) -> float:
    """max ‖drogue_replay − drogue_optimised‖ over the optimiser's time points of one span, m."""
    optimised = _span(result.frame, lead_in)
    replayed = result.replay.frame
    rows = replayed.iloc[np.searchsorted(replayed[TIME].to_numpy(), optimised[TIME].to_numpy() - 1e-9)]
    drogue = position_columns("drogue")
    return float(np.linalg.norm(rows[drogue].to_numpy() - optimised[drogue].to_numpy(), axis=1).max())


@typed_arguments
def summarize(result: TrajectoryResult) -> dict:
    """Solve figures, Φ and its parts, limit excursions and replay verdict of one case.

    Every column but the solve's own figures covers the reported horizon [0, t1] (one lap
    [0, T], replayed over [0, duration], for a periodic problem); a free initial state's lead-in
    [-lead_in, 0] is reported apart, in the ``lead_in_*`` columns, so that the tracking, the
    excursions, the tensions and the replay drift of the answer are not mixed with those of
    the run-up to it.  Excursions are the largest distance outside the true limits, as a
    percentage of the band's width, on the time points (``opt``) and on the replay's 0.1 s
    grid (``replay``), per CV (``{cv}_excursion_{source}_pct``) and the worst of them
    (``worst_excursion_{source}_pct``).  ``iterations`` is both solves' IPOPT iterations,
    ``presolve_iterations`` and ``optimisation_iterations`` each one's.  ``moves_penalty`` is
    the move-suppression term as OBJFCNVAL holds it, over the whole solve grid (the lead-in and
    the first move from a_m's fixed initial value included).

    Parameters
    ----------
    result : TrajectoryResult
        A solved (and, normally, replayed) case.

    Returns
    -------
    dict
        One table row: wind, initial mode and state, wall and solve time, IPOPT iterations,
        Φ (``objective``) and its parts, RMS and max tracking error, excursions, link tensions
        (from the replay when there is one), replay drift and replayed tracking integral; for a
        periodic problem (``tracking_m2s`` over one lap, ``replay_tracking_m2s`` over [0, duration])
        also the laps replayed and the largest lap-to-lap difference of the drogue; for a free
        initial state the lead-in's length, tracking integral, worst excursions and replay drift.
    """
    problem = result.problem
    bands = problem.cv_bands
    row = {
        "wind_n_m_s": problem.wind[0], "wind_e_m_s": problem.wind[1], "wind_d_m_s": problem.wind[2],
        "initial": problem.initial,
        **{f"p_m0_{a}_m": v for a, v in zip("ned", result.initial.mothership_position)},
        **{f"v_m0_{a}_m_s": v for a, v in zip("ned", result.initial.mothership_air_velocity)},
        "wall_time_s": result.wall_time_s,
        "solve_time_s": result.presolve.wall_time_s + result.report.wall_time_s,
        "iterations": result.iterations,
        "presolve_iterations": result.presolve.iterations,
        "optimisation_iterations": result.report.iterations,
        "objective": result.objective,
        "tracking_m2s": result.objective_parts["tracking"],
        "tracking_rms_m": float(np.sqrt(np.mean(result.tracking_errors ** 2))),
        "tracking_max_m": float(result.tracking_errors.max()),
        "moves_penalty": result.objective_parts["moves"],
    }
    replayed = result.replay.frame if result.replay else None
    for source, frame in (("opt", result.frame), ("replay", replayed)):
        if frame is None:
            continue
        relative = excursions_pct(_span(frame, False), bands)
        row.update({f"{name}_excursion_{source}_pct": pct for name, pct in relative.items()})
        row[f"worst_excursion_{source}_pct"] = max(relative.values(), default=0.0)
    tensions = _span(result.frame if replayed is None else replayed, False)
    for j in range(1, problem.system.cable.links + 1):
        row[f"tension{j}_min_N"] = float(tensions[tension_column(j)].min())
        row[f"tension{j}_max_N"] = float(tensions[tension_column(j)].max())
    if result.replay:
        row["replay_drift_m"] = result.replay.drift_m if result.replay.laps > 1 else _drift(result, False)
        row["replay_tracking_m2s"] = result.replay.tracking_integral
        row["replay_mach_max"] = float(_span(replayed, False)[MACH].max())
    if result.replay and result.replay.laps > 1:
        row["replay_laps"] = result.replay.laps
        row["replay_lap_difference_m"] = max(result.replay.lap_difference_m)
    if problem.initial == "free":
        row["lead_in_s"] = problem.lead_in
        row["lead_in_tracking_m2s"] = tracking_integral(_span(result.frame, True))
        for source, frame in (("opt", result.frame), ("replay", replayed)):
            if frame is not None:
                row[f"lead_in_worst_excursion_{source}_pct"] = max(
                    excursions_pct(_span(frame, True), bands).values(), default=0.0)
        if result.replay:
            row["lead_in_replay_drift_m"] = _drift(result, True)
    return row


INTEGER_COLUMNS = ("iterations", "presolve_iterations", "optimisation_iterations")  # summarize()'s counts


@typed_arguments
def integer_counts(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with its :data:`INTEGER_COLUMNS` (those present) as nullable integers ``Int64``.

    A failed case's row has no iteration count, and the NaN pandas fills in (or reads from a
    CSV) turns the whole column to float (``49.0``); as ``Int64`` the counts stay integers.

    Parameters
    ----------
    table : pandas.DataFrame
        A table whose counts may have been read or filled in as floats.

    Returns
    -------
    pandas.DataFrame
        A copy, counts as ``Int64`` (missing ones ``pd.NA``).
    """
    counts = [c for c in INTEGER_COLUMNS if c in table.columns]
    return table.astype({c: "Int64" for c in counts}) if counts else table


def paper_results(table: str) -> pd.DataFrame:
    """The paper's Table 2, 3 or 4 (``"table2"`` …) from ``models/paper/results.toml``.

    Parameters
    ----------
    table : {"table2", "table3", "table4"}
        Which table.

    Returns
    -------
    pandas.DataFrame
        One row per wind (``wind_e_m_s``): the paper's p_m^0, v_m^0, solve time and Φ.
    """
    text = (models_dir() / "paper" / "results.toml").read_text(encoding="utf-8")
    rows = tomllib.loads(text)[table]
    return pd.DataFrame([{
        "wind_e_m_s": r["wind"][1], "paper_p_m0_m": tuple(r["p_m0"]), "paper_v_m0_m_s": tuple(r["v_m0"]),
        "paper_solve_time_s": r["solve_time"], "paper_objective": r["objective"]} for r in rows])
