"""Figures of flights through the plant (closed and open loop); each returns a matplotlib Figure.

As in :mod:`gekko_tow.reporting.plots`: ``ax=`` or ``fig=`` draws into the caller's axes or
(sub)figure; colour tells the flights apart, line style the bodies; limits are bands.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..checks import Choice
from ..errors import ScenarioValueError
from ..model.table import AXES, TIME, cv_column, cv_label, links_in, tension_column, vector_columns
from .plots import _cable_points, _canvas, _legend_below, _nearest_rows, _single, coordinate, root_figure, shade_limits

_BODY_STYLES = {"drogue": {"linestyle": "-", "lw": 1.4}, "mothership": {"linestyle": "--", "lw": 0.9, "alpha": 0.8}}
_DESIRED = {"color": "k", "linestyle": ":", "lw": 1.2}
_CABLE = {"color": "0.45", "lw": 0.8, "marker": ".", "ms": 3}


def plot_flight_paths(flights: dict, *, snapshots: int = 4, title: str = "", fig=None) -> Figure:
    """Mothership and drogue of each flight (label → FlightResult) and the desired drogue path:
    top-down and side views with the first flight's cable at ``snapshots`` instants, and the
    drogue's altitude against time.

    Parameters
    ----------
    flights : dict
        Label → :class:`~gekko_tow.optimisation.closed_loop.FlightResult`.
    snapshots : int
        Cable snapshots of the first flight, evenly spread over it.
    title : str
        Figure title (none if empty).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
    """
    canvas = _canvas(fig, (15, 5.4))
    top, side, height = canvas.subplots(1, 3, width_ratios=(1, 1, 1.15))
    handles, shown = [], [(label, r.flight) for label, r in flights.items() if len(r.flight)]
    for k, (label, f) in enumerate(shown):
        for body, style in _BODY_STYLES.items():
            east = coordinate(f, body, "east")
            top.plot(east, coordinate(f, body, "north"), color=f"C{k}", **style)
            side.plot(east, coordinate(f, body, "altitude"), color=f"C{k}", **style)
        height.plot(f[TIME], coordinate(f, "drogue", "altitude"), color=f"C{k}", **_BODY_STYLES["drogue"])
        handles.append(Line2D([], [], color=f"C{k}", lw=1.4, label=label))
    handles += [Line2D([], [], color="0.3", label=body, **style) for body, style in _BODY_STYLES.items()]
    if shown:
        f = shown[0][1]
        top.plot(coordinate(f, "desired", "east"), coordinate(f, "desired", "north"), **_DESIRED)
        side.plot(coordinate(f, "desired", "east"), coordinate(f, "desired", "altitude"), **_DESIRED)
        height.plot(f[TIME], coordinate(f, "desired", "altitude"), **_DESIRED)
        handles.append(Line2D([], [], label="desired drogue path", **_DESIRED))
        times = np.linspace(float(f[TIME].iloc[0]), float(f[TIME].iloc[-1]), snapshots) if snapshots else []
        for row in _nearest_rows(f, times):
            points = _cable_points(f, row)
            top.plot(points["east"], points["north"], **_CABLE)
            side.plot(points["east"], points["altitude"], **_CABLE)
        if len(times):
            handles.append(Line2D([], [], **_CABLE, label=f"{shown[0][0]}: cable ({links_in(f)} links) at t = "
                                  + ", ".join(f"{t:.0f}" for t in times) + " s"))
    top.set(xlabel="east (m)", ylabel="north (m)", title="top-down")
    top.set_aspect("equal", "datalim")
    side.set(xlabel="east (m)", ylabel="altitude (m)", title="side (looking north)")
    height.set(xlabel="time (s)", ylabel="drogue altitude (m)", title="drogue altitude")
    for ax in (top, side, height):
        ax.grid(True, alpha=0.3)
    canvas.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 6), fontsize="small")
    if title:
        canvas.suptitle(title)
    return root_figure(canvas)


def plot_tracking_errors(flights: dict, *, title: str = "", ax=None) -> Figure:
    """‖p_dr - p_dr^d‖ against time for each flight (label → FlightResult), RMS in the legend.

    Parameters
    ----------
    flights : dict
        Label → :class:`~gekko_tow.optimisation.closed_loop.FlightResult`.
    title : str
        Axes title (default "tracking error").
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _single(ax, (8, 4))
    for k, (label, result) in enumerate(flights.items()):
        f = result.flight
        if len(f):
            rms = float(np.sqrt(np.mean(result.errors ** 2)))
            ax.plot(f[TIME], f["tracking_error_m"], color=f"C{k}", label=f"{label} (RMS {rms:.1f} m)")
    ax.set(xlabel="time (s)", ylabel="drogue tracking error (m)", title=title or "tracking error")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def plot_flight_limits(flights: dict, *, title: str = "", fig=None) -> Figure:
    """Each limited quantity of each flight (label → FlightResult) against time, in its band
    (the flights' ``bands``, as checked in the plant).  With tension limits, one axis holds
    the largest and the smallest tension over the plant's links — what the band bounds.

    Parameters
    ----------
    flights : dict
        Label → :class:`~gekko_tow.optimisation.closed_loop.FlightResult`.
    title : str
        Figure title (none if empty).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        One axis per mothership limit, one for the tensions, sharing the time axis.
    """
    bands = next(iter(flights.values())).bands if flights else {}
    cvs = [name for name in bands if not name.startswith("tension")]
    tension = next((band for name, band in bands.items() if name.startswith("tension")), None)
    rows = len(cvs) + (tension is not None)
    canvas = _canvas(fig, (8, 1.2 + 2.0 * max(rows, 1)))
    axes = canvas.subplots(max(rows, 1), 1, sharex=True, squeeze=False)[:, 0]
    flown = [(k, label, r.flight) for k, (label, r) in enumerate(flights.items()) if len(r.flight)]
    for ax, name in zip(axes, cvs):
        for k, label, f in flown:
            ax.plot(f[TIME], f[cv_column(name)], color=f"C{k}", lw=1.0, label=label)
        shade_limits(ax, bands[name])
        ax.set_ylabel(cv_label(name))
    if tension is not None:
        ax = axes[len(cvs)]
        for k, label, f in flown:
            values = f[[tension_column(j) for j in range(1, links_in(f) + 1)]].to_numpy()
            ax.plot(f[TIME], values.max(axis=1), color=f"C{k}", lw=1.0, label=label)
            ax.plot(f[TIME], values.min(axis=1), color=f"C{k}", lw=0.8, linestyle="--")
        shade_limits(ax, tension)
        ax.set_ylabel("link tension (N)")
        for style, words in (("-", "largest"), ("--", "smallest")):
            ax.plot([], [], color="0.3", linestyle=style, lw=0.9, label=f"{words} tension over the links")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    _legend_below(canvas, *axes)
    axes[-1].set_xlabel("time (s)")
    if title:
        canvas.suptitle(title)
    return root_figure(canvas)


def plot_flight_wind(result, *, title: str = "", fig=None) -> Figure:
    """The wind a flight met, gusts included: north, east and down components at the
    mothership and at the drogue against time, with the wind the controller's model used at
    the mothership at each step (where it had one).

    Parameters
    ----------
    result : FlightResult
        A flight (its table holds ``wind_*`` at the mothership and ``drogue_wind_*``).
    title : str
        Figure title (none if empty).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (north, east, down) sharing the time axis.
    """
    canvas = _canvas(fig, (8, 6.5))
    axes = canvas.subplots(3, 1, sharex=True)
    f, steps = result.flight, result.steps
    model = vector_columns("model_wind", "m_s")
    for k, (ax, axis) in enumerate(zip(axes, AXES)):
        if len(f):
            ax.plot(f[TIME], f[f"wind_{axis}_m_s"], color="C0", lw=1.0, label="at the mothership")
            ax.plot(f[TIME], f[f"drogue_wind_{axis}_m_s"], color="C3", lw=1.0, label="at the drogue")
        if len(steps) and model[k] in steps and np.isfinite(steps[model[k]]).any():
            # each step's value held to the next, the last one's to the end of its step
            times = np.append(steps["time_s"].to_numpy(), steps["time_s"].iloc[-1] + result.step)
            held = np.append(steps[model[k]].to_numpy(), steps[model[k]].iloc[-1])
            ax.step(times, held, where="post", color="k", lw=1.0, linestyle="--",
                    label="controller's model, at the mothership")
        ax.set_ylabel(f"w_{axis} (m/s)" + (", down +" if axis == "d" else ""))
        ax.grid(True, alpha=0.3)
    _legend_below(canvas, *axes)
    axes[-1].set_xlabel("time (s)")
    canvas.suptitle(title or f"wind, {result.label}")
    return root_figure(canvas)


def plot_solve_times(result, *, title: str = "", ax=None) -> Figure:
    """Wall time of each re-solve against the control step (real time below it), fallbacks marked.

    Parameters
    ----------
    result : FlightResult
        A closed-loop flight.
    title : str
        Axes title (default "solve time per step").
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _single(ax, (8, 4))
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


FLIGHT_FIGURES = ("paths", "error", "limits", "wind", "solve_times")


def plot_flight(result, kind: str = "paths", **keywords) -> Figure:
    """One figure of one flight (what :meth:`~gekko_tow.optimisation.closed_loop.FlightResult.plot` draws).

    Parameters
    ----------
    result : FlightResult
        A flight.
    kind : {"paths", "error", "limits", "wind", "solve_times"}
        :func:`plot_flight_paths`, :func:`plot_tracking_errors`, :func:`plot_flight_limits`,
        :func:`plot_flight_wind` or :func:`plot_solve_times` (a closed loop's).
    **keywords
        Passed to that function (``title``, ``ax`` or ``fig`` …).

    Returns
    -------
    matplotlib.figure.Figure
    """
    Choice(FLIGHT_FIGURES).check("plot.kind", kind, ScenarioValueError)
    one = {result.label: result}
    if kind == "paths":
        return plot_flight_paths(one, **keywords)
    if kind == "error":
        return plot_tracking_errors(one, **keywords)
    if kind == "limits":
        return plot_flight_limits(one, **keywords)
    if kind == "wind":
        return plot_flight_wind(result, **keywords)
    return plot_solve_times(result, **keywords)

