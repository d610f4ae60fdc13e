"""One row per solved case, and the paper's reported numbers beside it."""
from __future__ import annotations

import sys

import numpy as np
import pandas as pd

from ..checks import typed_arguments
from ..model.system import models_dir
from ..model.table import tension_column
from ..optimisation.trajectory import TrajectoryResult
from ..simulation.replay import excursions

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib


def excursions_pct(frame: pd.DataFrame, bands: dict) -> dict[str, float]:
    """Each CV's largest distance outside its band, as a percentage of the band's width."""
    return {name: 100 * excess / (bands[name].high - bands[name].low)
            for name, excess in excursions(frame, bands).items()}


@typed_arguments
def summarize(result: TrajectoryResult) -> dict:
    """Solve figures, Φ and its parts, limit excursions and replay verdict of one case.

    Excursions are the largest distance outside the true limits, as a
    percentage of the band's width, on the time points (``opt``) and on the
    replay's 0.1 s grid (``replay``), per CV (``{cv}_excursion_{source}_pct``)
    and the worst of them (``worst_excursion_{source}_pct``).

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
        also the laps replayed and the largest lap-to-lap difference of the drogue.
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
        "objective": result.objective,
        "tracking_m2s": result.objective_parts["tracking"],
        "tracking_rms_m": float(np.sqrt(np.mean(result.tracking_errors ** 2))),
        "tracking_max_m": float(result.tracking_errors.max()),
        "moves_penalty": result.objective_parts["moves"],
    }
    for source, frame in (("opt", result.frame), ("replay", result.replay.frame if result.replay else None)):
        if frame is None:
            continue
        relative = excursions_pct(frame, bands)
        row.update({f"{name}_excursion_{source}_pct": pct for name, pct in relative.items()})
        row[f"worst_excursion_{source}_pct"] = max(relative.values(), default=0.0)
    for j in range(1, problem.system.cable.links + 1):
        source = result.replay.frame if result.replay else result.frame
        row[f"tension{j}_min_N"] = float(source[tension_column(j)].min())
        row[f"tension{j}_max_N"] = float(source[tension_column(j)].max())
    if result.replay:
        row["replay_drift_m"] = result.replay.drift_m
        row["replay_tracking_m2s"] = result.replay.tracking_integral
        row["replay_mach_max"] = result.replay.max_mach
    if result.replay and result.replay.laps > 1:
        row["replay_laps"] = result.replay.laps
        row["replay_lap_difference_m"] = max(result.replay.lap_difference_m)
    return row


INTEGER_COLUMNS = ("iterations",)  # counts among summarize()'s columns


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
