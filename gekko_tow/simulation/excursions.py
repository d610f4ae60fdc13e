"""Every excursion of a flight outside its limits: how far, how long, when and where.

A limit is **hard** (:data:`HARD_LIMITS`) when crossing it ends a flight test: the cable's
tension band (a cable that snaps or goes slack and wraps) and the ground.  The mothership's
bands (airspeed, flight-path angle, heading rate) are soft: a gust takes the airspeed out of
its band at once, no command undoes that within a step, and the controller brings it back.

A sample is outside a band when it is beyond it by more than
:data:`~gekko_tow.simulation.replay.BAND_TOLERANCE` of the band's width (as the optimiser's own
limits check has it); outside the ground when any joint, the mothership included, is below it.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..model.system import Band, Limits
from ..model.table import TIME, cable_bodies, cv_column, cv_limit, links_in, position_columns
from .replay import BAND_TOLERANCE

HARD_LIMITS = ("tension", "ground")  # a band named tension<j> (link j's), and the ground
GROUND = "ground"


def is_hard(name: str) -> bool:
    """Whether crossing the limit ``name`` (``"airspeed"``, ``"tension2"``, ``"ground"``) ends a flight.

    Parameters
    ----------
    name : str

    Returns
    -------
    bool
    """
    return name.rstrip("0123456789") in HARD_LIMITS


def _runs(outside: np.ndarray) -> list[tuple[int, int]]:
    """The (first, last) sample index of every run of True."""
    edges = np.diff(np.concatenate([[0], outside.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


def limit_excursions(frame: pd.DataFrame, bands: dict[str, Band]) -> pd.DataFrame:
    """One row per limit of a flight (each band, then the ground): its worst excursion and the
    time spent outside it.

    Parameters
    ----------
    frame : pandas.DataFrame
        A flight on a uniform grid (the plant's table).
    bands : dict
        Limit name → Band.

    Returns
    -------
    pandas.DataFrame
        ``limit``, ``hard``, ``unit``; ``worst_excess`` (beyond the band, in ``unit``; below the
        ground, m) and ``worst_pct`` (of the band's width; NaN for the ground), with
        ``worst_time_s`` and where: ``worst_n_m``, ``worst_e_m``, ``worst_altitude_m`` (the
        mothership's position; the lowest joint's for the ground); ``time_outside_s`` and
        ``time_outside_pct`` (of the flight's samples), ``intervals`` (separate spells outside),
        ``first_start_s``/``first_end_s`` and ``longest_start_s``/``longest_end_s`` (the first
        and last sample outside of each; NaN when never outside); ``broken`` (ever outside).
    """
    t = frame[TIME].to_numpy(dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    mothership = frame[position_columns("mothership")].to_numpy(dtype=float)
    bodies = cable_bodies(links_in(frame))
    heights = -np.stack([frame[f"{body}_d_m"].to_numpy(dtype=float) for body in bodies])  # NED: altitude = -d
    rows = []
    for name, band in bands.items():
        y = frame[cv_column(name)].to_numpy(dtype=float)
        width = band.high - band.low
        excess = np.maximum(np.maximum(y - band.high, band.low - y), 0.0)
        rows.append(_row(name, Limits.unit(cv_limit(name)), excess, 100 * excess / width,
                         excess > BAND_TOLERANCE * width, mothership, t, dt))
    lowest = np.argmin(heights, axis=0)
    below = np.maximum(-heights.min(axis=0), 0.0)
    where = np.stack([frame[position_columns(bodies[b])].to_numpy(dtype=float)[i] for i, b in enumerate(lowest)]) \
        if t.size else mothership
    rows.append(_row(GROUND, "m", below, np.full(t.size, np.nan), below > 0, where, t, dt))
    return pd.DataFrame(rows)


def _row(name: str, unit: str, excess: np.ndarray, pct: np.ndarray, outside: np.ndarray, where: np.ndarray,
         t: np.ndarray, dt: float) -> dict:
    i = int(np.argmax(excess)) if excess.size else 0
    runs = _runs(outside)
    first = runs[0] if runs else None
    longest = max(runs, key=lambda r: r[1] - r[0]) if runs else None
    span = (lambda run, end: float(t[run[end]]) if run else np.nan)
    return {
        "limit": name, "hard": is_hard(name), "unit": unit,
        "worst_excess": float(excess[i]) if excess.size else 0.0,
        "worst_pct": float(pct[i]) if excess.size else np.nan,
        "worst_time_s": float(t[i]) if excess.size else np.nan,
        **dict(zip(("worst_n_m", "worst_e_m"), where[i, :2] if excess.size else (np.nan, np.nan))),
        "worst_altitude_m": float(-where[i, 2]) if excess.size else np.nan,
        "time_outside_s": float(outside.sum() * dt),
        "time_outside_pct": 100 * float(outside.mean()) if outside.size else 0.0,
        "intervals": len(runs),
        "first_start_s": span(first, 0), "first_end_s": span(first, 1),
        "longest_start_s": span(longest, 0), "longest_end_s": span(longest, 1),
        "broken": bool(outside.any()),
    }


def excursion_lines(table: pd.DataFrame) -> list[str]:
    """Each limit left (``worst_excess`` > 0) in words, one line each: worst, when, where, time
    outside, first and longest spell.

    Parameters
    ----------
    table : pandas.DataFrame
        From :func:`limit_excursions`.

    Returns
    -------
    list of str
        Empty when the flight stayed inside every limit.
    """
    lines = []
    for r in table[table["worst_excess"] > 0].itertuples():
        worst = f"{r.worst_excess:.3g} {r.unit} below" if r.limit == GROUND else \
            f"{r.worst_excess:.3g} {r.unit} ({r.worst_pct:.1f} % of its band) outside"
        whose = "the lowest joint" if r.limit == GROUND else "the mothership"
        line = (f"{r.limit}{' (hard)' if r.hard else ''}: worst {worst} at t = {r.worst_time_s:.1f} s, {whose} "
                f"at N {r.worst_n_m:.0f} m, E {r.worst_e_m:.0f} m, altitude {r.worst_altitude_m:.1f} m")
        if r.intervals:
            spells = f"{r.intervals} spell{'s' * (r.intervals > 1)}"
            line += (f"; outside {r.time_outside_s:.1f} s ({r.time_outside_pct:.1f} % of the flight) in {spells}, "
                     f"first {r.first_start_s:.1f}-{r.first_end_s:.1f} s, "
                     f"longest {r.longest_start_s:.1f}-{r.longest_end_s:.1f} s")
        else:
            line += f"; within the {100 * BAND_TOLERANCE:g} % tolerance"
        lines.append(line)
    return lines
