"""Figures of flights through the plant (closed and open loop); each returns a matplotlib Figure."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..model.table import TIME
from .plots import coordinate


def plot_flight_paths(flights: dict, *, title: str = "") -> Figure:
    """Drogue path of each flight (label → FlightResult) and the desired one: top view, altitude.

    Parameters
    ----------
    flights : dict
        Label → :class:`~gekko_tow.optimisation.closed_loop.FlightResult`.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(11, 5), layout="constrained")
    top, side = fig.subplots(1, 2, width_ratios=(1, 1.3))
    desired = None
    for k, (label, result) in enumerate(flights.items()):
        f = result.flight
        if not len(f):
            continue
        desired = f
        top.plot(coordinate(f, "drogue", "east"), coordinate(f, "drogue", "north"), color=f"C{k}", label=label)
        side.plot(f[TIME], coordinate(f, "drogue", "altitude"), color=f"C{k}", label=label)
    if desired is not None:
        top.plot(coordinate(desired, "desired", "east"), coordinate(desired, "desired", "north"), "k--",
                 lw=1, label="desired")
        side.plot(desired[TIME], coordinate(desired, "desired", "altitude"), "k--", lw=1, label="desired")
    top.set(xlabel="east (m)", ylabel="north (m)", aspect="equal", title="drogue, top view")
    side.set(xlabel="time (s)", ylabel="altitude (m)", title="drogue altitude")
    top.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def plot_tracking_errors(flights: dict, *, title: str = "") -> Figure:
    """‖p_dr - p_dr^d‖ against time for each flight (label → FlightResult), RMS in the legend.

    Parameters
    ----------
    flights : dict
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for k, (label, result) in enumerate(flights.items()):
        f = result.flight
        if len(f):
            rms = float(np.sqrt(np.mean(result.errors ** 2)))
            ax.plot(f[TIME], f["tracking_error_m"], color=f"C{k}", label=f"{label} (RMS {rms:.1f} m)")
    ax.set(xlabel="time (s)", ylabel="drogue tracking error (m)", title=title or "tracking error")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
    return fig


def plot_solve_times(result, *, title: str = "") -> Figure:
    """Wall time of each re-solve against the control step (real time below it), fallbacks marked.

    Parameters
    ----------
    result : FlightResult
        A closed-loop flight.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    steps = result.steps[result.steps["time_s"] > 0]
    ok = ~steps["fallback"].astype(bool)
    ax.bar(steps["time_s"][ok], steps["solve_time_s"][ok], width=0.8 * result.step, color="C0", label="re-solve")
    if (~ok).any():
        ax.bar(steps["time_s"][~ok], steps["solve_time_s"][~ok], width=0.8 * result.step, color="C3",
               label="fallback (failed or late)")
    ax.axhline(result.step, color="k", ls="--", lw=1, label=f"control step {result.step:g} s")
    ax.set(xlabel="time (s)", ylabel="solve wall time (s)", title=title or "solve time per step")
    ax.legend(fontsize="small")
    return fig
