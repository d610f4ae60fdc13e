"""Figures of trajectory tables: each function takes result DataFrames and returns a Figure.

Figures are built with :class:`matplotlib.figure.Figure`, not pyplot: they
render through Agg when saved, never open a window, and are freed when no
longer referenced, so batch studies and tests can make any number of them.
Every function draws into the caller's ``ax=`` (one axes) or ``fig=`` (a
figure or subfigure, for several axes) when given, else into a new figure,
and returns the (root) figure.  Within a figure, colour identifies a label (a
run) and line style a body.  Limits are drawn as bands: the side outside the
limit shaded red, the limit dashed.
"""
from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from ..checks import Choice
from ..errors import ScenarioValueError
from ..model.fitted import waypoints_of
from ..model.system import Band
from ..model.table import (
    TIME,
    cable_bodies,
    cv_column,
    cv_label,
    links_in,
    position_columns,
    tension_column,
    vector_columns,
)

LINE_STYLES = ("-", "--", ":", "-.")
COORDINATES = ("north", "east", "altitude")
OUTSIDE = {"color": "tab:red", "alpha": 0.12, "linewidth": 0}  # the shaded side of a limit
LIMIT_LINE = {"color": "tab:red", "linestyle": "--", "linewidth": 0.8}


def coordinate(frame, body: str, name: str):
    """``name`` of ``body`` in metres: north, east or altitude (= -down).

    Parameters
    ----------
    frame : pandas.DataFrame
        A trajectory table.
    body : str
        ``"mothership"``, ``"drogue"``, ``"desired"`` or ``"joint{j}"``.
    name : {"north", "east", "altitude"}
        Which coordinate.

    Returns
    -------
    pandas.Series
        The coordinate, m.
    """
    n, e, d = position_columns(body)
    return {"north": frame[n], "east": frame[e], "altitude": -frame[d]}[name]


def root_figure(target) -> Figure:
    """The figure a figure, subfigure or axes belongs to (what the plot functions return).

    Parameters
    ----------
    target : matplotlib.figure.Figure, matplotlib.figure.SubFigure or matplotlib.axes.Axes
        Where a plot function drew.

    Returns
    -------
    matplotlib.figure.Figure
    """
    figure = target if isinstance(target, (Figure, SubFigure)) else target.figure
    while isinstance(figure, SubFigure):
        figure = figure.figure
    return figure


def _canvas(fig, size) -> tuple:
    """``fig`` (a figure or subfigure to draw into), or a new constrained-layout figure of ``size``."""
    return fig if fig is not None else Figure(figsize=size, layout="constrained")


def _single(ax, size) -> tuple:
    """(figure, axes): the caller's ``ax`` and its figure, or a new figure's only axes."""
    if ax is not None:
        return root_figure(ax), ax
    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots()


def shade_limits(ax, band, label: str | None = "outside the limits") -> None:
    """Draw ``band`` on ``ax`` after the data: the side outside each finite limit shaded, the limit dashed.

    The y range is widened to show both limits with a margin, so a band far from the data is
    still seen (and how far).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Axes whose data are drawn already.
    band : Band
        Anything with ``low`` and ``high`` (same unit as the y axis).
    label : str or None
        Legend label of the shading.
    """
    low, high = ax.get_ylim()
    finite = [v for v in (band.low, band.high) if np.isfinite(v)]
    if not finite:
        return
    bottom, top = min(low, *finite), max(high, *finite)
    margin = 0.08 * (top - bottom or 1.0)
    bottom, top = bottom - margin, top + margin
    if np.isfinite(band.low):
        ax.axhspan(bottom, band.low, **OUTSIDE, label=label)
        ax.axhline(band.low, **LIMIT_LINE)
        label = None
    if np.isfinite(band.high):
        ax.axhspan(band.high, top, **OUTSIDE, label=label)
        ax.axhline(band.high, **LIMIT_LINE)
    ax.set_ylim(bottom, top)


def _legend_below(canvas, *axes) -> None:
    """One legend under the figure of what ``axes`` drew (labels once each): outside the data."""
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    canvas.legend(entries.values(), entries.keys(), loc="outside lower center", ncols=min(len(entries), 4),
                  fontsize="small")


def _legend_right(ax) -> None:
    """The legend of ``ax`` beside it, clear of the data (constrained layout makes room)."""
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)


def _style(frames: dict, styles: dict | None):
    """Each label's line keywords: the caller's, else the next colour of the cycle."""
    styles = styles or {}
    return {label: {"color": f"C{k}", **styles.get(label, {})} for k, label in enumerate(frames)}


def _legend(target, label_styles: dict, body_styles: list, **keywords) -> None:
    """One entry per label (its colour) and per (body, line style, colour) of ``body_styles``."""
    handles = [Line2D([], [], linestyle="-", label=label, **style)
               for label, style in label_styles.items()]
    handles += [Line2D([], [], color=color, linestyle=style, label=body)
                for body, style, color in body_styles]
    target.legend(handles=handles, fontsize="small", **keywords)


def _body_styles(bodies, start: int = 0) -> list:
    """Grey legend entries telling bodies apart by line style, from ``LINE_STYLES[start]`` on."""
    return [(b, LINE_STYLES[k], "grey") for k, b in enumerate(bodies, start=start)]


def plot_time_histories(frames: dict, bodies=("drogue",), *, time_from_start: bool = False,
                        styles: dict | None = None, fig=None) -> Figure:
    """North, east and altitude of ``bodies`` against time, one line per label (cf. Fig. 7).

    ``time_from_start`` plots each frame against its own elapsed time, to
    overlay runs that cover the same phase at different absolute times
    (e.g. periodic laps reached after different numbers of laps).
    ``styles`` maps a label to extra line keywords (colour, width; not the
    line style, which marks the body).

    Parameters
    ----------
    frames : dict of str to pandas.DataFrame
        Trajectory tables by label (a run); each label gets its own colour.
    bodies : sequence of str
        Bodies to draw, told apart by line style.
    time_from_start : bool
        Plot each frame against its own elapsed time.
    styles : dict or None
        Label → extra line keywords (colour, width; not the line style, which marks the body).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (north, east, altitude) sharing the time axis.
    """
    canvas = _canvas(fig, (8, 7))
    axes = canvas.subplots(3, 1, sharex=True)
    label_styles = _style(frames, styles)
    for label, frame in frames.items():
        t = frame[TIME] - frame[TIME].iloc[0] if time_from_start else frame[TIME]
        for k, body in enumerate(bodies):
            for ax, name in zip(axes, COORDINATES):
                ax.plot(t, coordinate(frame, body, name), linestyle=LINE_STYLES[k],
                        **label_styles[label])
    for ax, name in zip(axes, COORDINATES):
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time from start (s)" if time_from_start else "time (s)")
    _legend(axes[0], label_styles, _body_styles(bodies) if len(bodies) > 1 else [])
    return root_figure(canvas)


def plot_orbits(frames: dict, bodies=("mothership", "drogue"), *, common_bodies=(),
                styles: dict | None = None, fig=None) -> Figure:
    """Top-down (east-north) and side (east-altitude) views of the orbits (cf. Figs. 4, 8).

    ``common_bodies`` follow the same path in every frame (a prescribed
    mothership): drawn once, from the first frame, in black.  Returns the
    figure; its axes are ``fig.axes[0]`` (top-down, equal scale) and
    ``fig.axes[1]`` (side), for callers adding e.g. cable snapshots.

    Parameters
    ----------
    frames : dict of str to pandas.DataFrame
        Trajectory tables by label (a run); each label gets its own colour.
    bodies : sequence of str
        Bodies drawn for every label, told apart by line style.
    common_bodies : sequence of str
        Bodies drawn once, in black.
    styles : dict or None
        Label → extra line keywords (colour, width; not the line style, which marks the body).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        Top-down and side views, legend outside on the right.
    """
    canvas = _canvas(fig, (12, 5.5))
    top, side = canvas.subplots(1, 2)
    label_styles = _style(frames, styles)

    def draw(frame, body, **style):
        east = coordinate(frame, body, "east")
        top.plot(east, coordinate(frame, body, "north"), **style)
        side.plot(east, coordinate(frame, body, "altitude"), **style)

    common = [(b, LINE_STYLES[k], "black") for k, b in enumerate(common_bodies)]
    for body, linestyle, color in common:
        draw(next(iter(frames.values())), body, linestyle=linestyle, color=color)
    for label, frame in frames.items():
        for k, body in enumerate(bodies, start=len(common)):
            draw(frame, body, linestyle=LINE_STYLES[k], **label_styles[label])
    top.set(xlabel="east (m)", ylabel="north (m)", title="top-down view", aspect="equal")
    side.set(xlabel="east (m)", ylabel="altitude (m)", title="side view (from the south)")
    for ax in (top, side):
        ax.grid(True, alpha=0.3)
    several = len(common) + len(bodies) > 1
    # Outside the axes: the orbits fill the top-down view, and callers add markers to it.
    _legend(canvas, label_styles, common + (_body_styles(bodies, len(common)) if several else []),
            loc="outside right upper")
    return root_figure(canvas)


def _cable_points(frame, row: int):
    """Mothership → joint 1 … joint N at one row: (north, east, altitude) arrays, m."""
    points = np.array([[frame[c].iloc[row] for c in position_columns(b)] for b in cable_bodies(links_in(frame))])
    return {"north": points[:, 0], "east": points[:, 1], "altitude": -points[:, 2]}


def _nearest_rows(frame, times) -> list[int]:
    t = frame[TIME].to_numpy()
    return [int(np.abs(t - s).argmin()) for s in times]


def plot_cable_snapshots(frame, times, ax, *, horizontal: str = "east",
                         vertical: str = "altitude", **line_keywords) -> Figure:
    """Draw the cable (mothership, joint 1 … joint N) at the samples nearest ``times``.

    A polyline, as the lumped-mass model knows the cable only at its joints.
    ``horizontal`` and ``vertical`` name the coordinates (north, east, altitude).

    Parameters
    ----------
    frame : pandas.DataFrame
        A trajectory table.
    times : sequence of float
        Instants to draw, s (the nearest samples are used).
    ax : matplotlib.axes.Axes
        Where to draw, e.g. ``plot_orbits(...).axes[0]``.
    horizontal, vertical : {"north", "east", "altitude"}
        The axes' coordinates.
    **line_keywords
        Passed to ``ax.plot`` (defaults: grey, thin, joints marked).

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``ax``.
    """
    line_keywords = {"color": "0.4", "linewidth": 0.8, "marker": ".", **line_keywords}
    for row in _nearest_rows(frame, times):
        points = _cable_points(frame, row)
        ax.plot(points[horizontal], points[vertical], **line_keywords)
    return root_figure(ax)


def _dense(frame, replay):
    """What to draw lines from: the replay over the optimised frame's span (a periodic replay
    flies more laps than the one solved), else the frame itself."""
    if replay is None:
        return frame
    t = replay[TIME]
    return replay[(t >= frame[TIME].iloc[0] - 1e-9) & (t <= frame[TIME].iloc[-1] + 1e-9)]


def _set_equal_3d(ax, xyz) -> None:
    """Limits just around the points and a box whose sides are in proportion to them: 1 m is
    as long on every axis of the 3-D view."""
    low, high = np.nanmin(xyz, axis=1), np.nanmax(xyz, axis=1)
    pad = 0.04 * float(np.max(high - low))
    low, high = low - pad, high + pad
    ax.set(xlim=(low[0], high[0]), ylim=(low[1], high[1]), zlim=(low[2], high[2]))
    ax.set_box_aspect(tuple(high - low))
    ax.zaxis.set_major_locator(MaxNLocator(3))  # a short axis: few ticks, legible


def plot_trajectory(frame, *, replay=None, waypoints=None, snapshots: int = 4, title: str = "",
                    fig=None) -> Figure:
    """3-D, top-down and side views of mothership, drogue and desired drogue path, with the
    cable drawn at ``snapshots`` instants of [0, t1] (cf. Figs. 9, 10, 12).

    The paths are drawn from ``replay`` (the integrator's fine grid) when given: the optimiser
    knows them only at its time points, 2 s apart, and a polygon through those is not the
    flight.  A lead-in before t = 0 (a free initial state) is drawn faint; the 3-D view is to
    scale (equal metres on every axis); the legend sits under the views.

    Parameters
    ----------
    frame : pandas.DataFrame
        An optimised (or replayed) trajectory table; ``desired_*`` columns are drawn if present.
    replay : pandas.DataFrame or None
        The replay's table (``ReplayReport.frame``, :class:`~gekko_tow.simulation.replay.ReplayReport`): paths and
        cable are drawn from it.
    waypoints : array_like or None
        (k, 3) NED positions of the waypoints the path was drawn through, m (marked), e.g.
        :func:`gekko_tow.model.fitted.waypoints_of`.
    snapshots : int
        Number of cable snapshots, evenly spread over the horizon.
    title : str
        Figure title (none if empty).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        A 3-D view, a top-down view and a side view.
    """
    canvas = _canvas(fig, (13, 7.5))
    # The top-down view (to scale, about square) on the left; the flat 3-D box and the side view,
    # both wider than tall, stacked on the right.
    grid = canvas.add_gridspec(2, 2, width_ratios=(1, 1.15))
    top = canvas.add_subplot(grid[:, 0])
    ax3, side = canvas.add_subplot(grid[0, 1], projection="3d"), canvas.add_subplot(grid[1, 1])
    dense = _dense(frame, replay)
    views = ((top, ("east", "north")), (side, ("east", "altitude")))

    def draw(points: dict, **keywords):
        ax3.plot(points["east"], points["north"], points["altitude"], **keywords)
        for ax, (x, y) in views:
            ax.plot(points[x], points[y], **keywords)

    handles, extent = [], []
    lead_in, horizon = dense[dense[TIME] < 0], dense[dense[TIME] >= 0]
    for body, label, color, style in (("mothership", "mothership", "C0", "-"), ("drogue", "drogue", "C3", "-"),
                                      ("desired", "desired drogue path", "k", ":")):
        if position_columns(body)[0] not in dense:
            continue
        for part, keywords in ((lead_in, {"alpha": 0.3, "lw": 0.8}), (horizon, {"lw": 1.5})):
            if len(part) >= 2:
                points = {c: coordinate(part, body, c).to_numpy() for c in COORDINATES}
                draw(points, color=color, linestyle=style, **keywords)
                extent.append(np.array([points["east"], points["north"], points["altitude"]]))
        handles.append(Line2D([], [], color=color, linestyle=style, lw=1.5, label=label))
    if len(lead_in) >= 2:
        handles.append(Line2D([], [], color="0.5", alpha=0.4, lw=0.8,
                              label=f"lead-in ({lead_in[TIME].iloc[0]:g} to 0 s, not scored)"))
    times = np.linspace(0.0, float(horizon[TIME].iloc[-1]), snapshots) if snapshots else []
    cable = {"color": "0.45", "lw": 0.8, "marker": ".", "ms": 4}
    for row in _nearest_rows(horizon, times):
        draw(_cable_points(horizon, row), **cable)
    if len(times):
        handles.append(Line2D([], [], **cable, label="cable at t = " + ", ".join(f"{t:.0f}" for t in times) + " s"))
    if waypoints is not None and len(waypoints):
        w = np.asarray(waypoints, dtype=float)
        marks = {"color": "k", "marker": "D", "ms": 5, "linestyle": "none", "markerfacecolor": "gold"}
        draw({"north": w[:, 0], "east": w[:, 1], "altitude": -w[:, 2]}, **marks)
        extent.append(np.array([w[:, 1], w[:, 0], -w[:, 2]]))
        handles.append(Line2D([], [], **marks, label="waypoints"))
    _set_equal_3d(ax3, np.concatenate(extent, axis=1))
    # The labels sit clear of the neighbouring views (a 3-D axes' labels are not laid out by matplotlib).
    ax3.set_xlabel("east (m)", labelpad=6)
    ax3.set_ylabel("north (m)", labelpad=6)
    ax3.set_zlabel("altitude (m)", labelpad=10)
    ax3.set_title("3-D (to scale)")
    top.set(xlabel="east (m)", ylabel="north (m)", title="top-down")
    top.set_aspect("equal", "datalim")
    side.set(xlabel="east (m)", ylabel="altitude (m)", title="side (looking north)")
    for ax in (top, side):
        ax.grid(True, alpha=0.3)
    canvas.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 6), fontsize="small")
    if title:
        canvas.suptitle(title)
    return root_figure(canvas)


def plot_limits(frame, bands: dict, *, replay=None, title: str = "", fig=None) -> Figure:
    """Each constrained variable against time with its band (cf. Figs. 11, 13, 15, 17, 19 …).

    ``bands`` maps a CV name (``airspeed``, ``flight_path_angle``,
    ``heading_rate``, ``tension1`` …) to an object with ``low`` and ``high``;
    ``replay`` (a replay frame on a fine grid) is overlaid when given.

    Parameters
    ----------
    frame : pandas.DataFrame
        The optimised trajectory table (its values at the time points).
    bands : dict
        CV name → band with ``low`` and ``high`` (e.g. ``TrackingProblem.cv_bands``).
    replay : pandas.DataFrame or None
        The replay's table, overlaid to show the values between time points.
    title : str
        Figure title (none if empty).
    fig : matplotlib.figure.Figure or SubFigure, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        One axis per CV, sharing the time axis.
    """
    canvas = _canvas(fig, (8, 1.2 + 2.0 * len(bands)))
    axes = canvas.subplots(len(bands), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, band) in zip(axes, bands.items()):
        column = cv_column(name)
        if replay is not None:
            ax.plot(replay[TIME], replay[column], color="C1", lw=0.9, label="replay (0.1 s grid)")
        ax.plot(frame[TIME], frame[column], "C0.", ms=4, label="optimised (time points)")
        shade_limits(ax, band)
        ax.set_ylabel(cv_label(name))
        ax.grid(True, alpha=0.3)
    _legend_below(canvas, axes[0])
    axes[-1].set_xlabel("time (s)")
    if title:
        canvas.suptitle(title)
    return root_figure(canvas)


def _shade_lead_in(ax, frame) -> None:
    """Grey the time before 0 (a free initial state's lead-in, not scored)."""
    start = float(frame[TIME].iloc[0])
    if start < 0:
        ax.axvspan(start, 0.0, color="0.5", alpha=0.12, lw=0, label="lead-in (not scored)")


def plot_tracking_error(frame, *, replay=None, title: str = "", ax=None) -> Figure:
    """The drogue's tracking error against time: ‖p_dr − p_dr^d‖ and its north, east and
    altitude components, RMS over t ≥ 0 in the legend.

    Parameters
    ----------
    frame : pandas.DataFrame
        The optimised trajectory table (with ``desired_*`` columns); its time points are marked.
    replay : pandas.DataFrame or None
        The replay's table: the lines are drawn from it (the flight between the time points).
    title : str
        Axes title (none if empty).
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _single(ax, (8, 3.8))
    dense = _dense(frame, replay)

    def error(f):
        return {c: coordinate(f, "drogue", c).to_numpy() - coordinate(f, "desired", c).to_numpy()
                for c in COORDINATES}

    parts = error(dense)
    norm = np.sqrt(sum(v ** 2 for v in parts.values()))
    scored = dense[TIME].to_numpy() >= 0
    rms = float(np.sqrt(np.mean(norm[scored] ** 2)))
    _shade_lead_in(ax, dense)
    for k, name in enumerate(COORDINATES):
        ax.plot(dense[TIME], parts[name], color=f"C{k}", lw=0.9, label=f"{name} error")
    ax.plot(dense[TIME], norm, color="k", lw=1.6, label=f"‖p_dr − p_dr^d‖ (RMS {rms:.3g} m over t ≥ 0)")
    nodes = np.sqrt(sum(v ** 2 for v in error(frame).values()))
    ax.plot(frame[TIME], nodes, "k.", ms=4, label="‖·‖ at the time points")
    ax.axhline(0.0, color="0.3", lw=0.6)
    if scored.any() and not scored.all():  # the scale of what is scored; a lead-in's start runs off it
        values = np.concatenate([norm[scored], *(v[scored] for v in parts.values())])
        low, high = float(values.min()), float(values.max())
        ax.set_ylim(low - 0.1 * (high - low or 1.0), high + 0.1 * (high - low or 1.0))
    ax.set(xlabel="time (s)", ylabel="drogue tracking error (m)", title=title)
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    return fig


def plot_tensions(frame, *, replay=None, bands: dict | None = None, title: str = "", ax=None) -> Figure:
    """Each link's tension T_j against time (link 1 at the mothership), with the tension band
    when the problem limits it; below zero a link pushes.

    Parameters
    ----------
    frame : pandas.DataFrame
        The optimised trajectory table; its time points are marked.
    replay : pandas.DataFrame or None
        The replay's table: the lines are drawn from it.
    bands : dict or None
        CV bands (``TrackingProblem.cv_bands``): a ``tension{j}`` entry is drawn as the band.
    title : str
        Axes title (none if empty).
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = _single(ax, (8, 3.8))
    dense = _dense(frame, replay)
    links = links_in(frame)
    _shade_lead_in(ax, dense)
    for j in range(1, links + 1):
        column = tension_column(j)
        ax.plot(dense[TIME], dense[column], color=f"C{j - 1}", lw=1.0,
                label=f"T_{j}" + (" (at the mothership)" if j == 1 else " (at the drogue)" if j == links else ""))
        ax.plot(frame[TIME], frame[column], ".", color=f"C{j - 1}", ms=4)
    ax.axhline(0.0, color="0.3", lw=0.6)
    limited = [band for name, band in (bands or {}).items() if name.startswith("tension")]
    if limited:
        shade_limits(ax, limited[0], "outside the tension limits")
    else:
        ax.plot([], [], linestyle="none", label="(no tension limit in this problem)")
    ax.set(xlabel="time (s)", ylabel="link tension (N)", title=title)
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    return fig


def plot_acceleration(frame, *, bound: float | None = None, title: str = "", ax=None) -> Figure:
    """The mothership's commanded acceleration a_m, linear between time points as GEKKO's
    MV_TYPE=1 applies it: a smooth, flyable input shows no node-to-node zig-zag.

    Parameters
    ----------
    frame : pandas.DataFrame
        An optimised trajectory table (``mothership_acc_*`` columns).
    bound : float or None
        The optimiser's bound on each component, m/s² (``MPCTuning.max_acceleration``), drawn
        as the band [-bound, bound].
    title : str
        Figure title (none if empty).
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
        a_n, a_e, a_d against time.
    """
    fig, ax = _single(ax, (8, 3.2))
    _shade_lead_in(ax, frame)
    for column, axis in zip(vector_columns("mothership_acc", "m_s2"), "NED"):
        ax.plot(frame[TIME], frame[column], ".-", ms=3, label=f"a_{axis}")
    if bound is not None:
        shade_limits(ax, Band(-bound, bound), "outside the bound on each component")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("a_m (m/s²)")
    ax.grid(True, alpha=0.3)
    _legend_right(ax)
    if title:
        ax.set_title(title)
    return fig


SOLUTION_FIGURES = ("views", "limits", "tracking", "tension", "accel")


def plot_solution(result, kind: str = "views", **keywords) -> Figure:
    """One figure of a solved trajectory, drawn from its replay where it has one (what
    :meth:`~gekko_tow.optimisation.trajectory.TrajectoryResult.plot` draws).

    Parameters
    ----------
    result : TrajectoryResult
        A solved (or loaded) trajectory.
    kind : {"views", "limits", "tracking", "tension", "accel"}
        :func:`plot_trajectory` (with the path's waypoints), :func:`plot_limits`,
        :func:`plot_tracking_error`, :func:`plot_tensions` or :func:`plot_acceleration`.
    **keywords
        Passed to that function (``title``, ``ax`` or ``fig`` …).

    Returns
    -------
    matplotlib.figure.Figure
    """
    Choice(SOLUTION_FIGURES).check("plot.kind", kind, ScenarioValueError)
    replay = None if result.replay is None else result.replay.frame
    frame, bands = result.frame, result.problem.cv_bands
    if kind == "views":
        return plot_trajectory(frame, replay=replay, waypoints=waypoints_of(result.problem.path), **keywords)
    if kind == "limits":
        return plot_limits(frame, bands, replay=replay, **keywords)
    if kind == "tracking":
        return plot_tracking_error(frame, replay=replay, **keywords)
    if kind == "tension":
        return plot_tensions(frame, replay=replay, bands=bands, **keywords)
    return plot_acceleration(frame, bound=result.tuning.max_acceleration, **keywords)


def _positions(values) -> tuple[np.ndarray, list | None]:
    """Numeric axis values as they are; anything else (a wind vector, a name) as 0, 1, … with labels."""
    try:
        return np.asarray(values, dtype=float), None
    except (TypeError, ValueError):
        labels = list(dict.fromkeys(map(str, values)))
        return np.array([labels.index(str(v)) for v in values], dtype=float), labels


# Units of the table columns' suffixes, longest first so "_m_s" is not read as "_s".
_UNITS = (("_rad_s", "rad/s"), ("_m_s2", "m/s²"), ("_m2s", "m²s"), ("_m_s", "m/s"), ("_pct", "%"), ("_rad", "rad"),
          ("_m", "m"), ("_s", "s"), ("_N", "N"))
_NAMES = {"tracking_rms": "RMS tracking error", "tracking_max": "largest tracking error",
          "tracking": "tracking integral Φ", "wall_time": "wall time", "replay_drift": "replay drift",
          "worst_excursion_replay": "worst limit excursion in the replay",
          "worst_excursion_opt": "worst limit excursion at the time points", "iterations": "IPOPT iterations"}


def column_label(column: str) -> str:
    """An axis label for a table column: words for its name, its SI unit in brackets.

    ``"wind_speed_m_s"`` → ``"wind speed (m/s)"``, ``"path.radius_m"`` → ``"path radius (m)"``,
    ``"tracking_rms_m"`` → ``"RMS tracking error (m)"``.

    Parameters
    ----------
    column : str
        A column name with its unit as the suffix (``_m``, ``_m_s``, ``_s``, ``_N``, ``_rad`` …).

    Returns
    -------
    str
    """
    stem, unit = column, ""
    for suffix, shown in _UNITS:
        if column.endswith(suffix) and len(column) > len(suffix):
            stem, unit = column[:-len(suffix)], shown
            break
    words = _NAMES.get(stem, stem.replace(".", " ").replace("_", " "))
    return f"{words} ({unit})" if unit else words


def plot_sweep_map(table, x: str, y: str, *, value: str = "tracking_rms_m", threshold: float | None = None,
                   title: str = "", ax=None) -> Figure:
    """Feasibility / RMS map of a sweep over two of its columns.

    Each (x, y) cell is coloured by the best ``value`` among its rows with status ``ok``
    (rows that differ in other axes are pooled) and labelled with it, on a log scale when the
    values span more than a decade; a cell with no ``ok`` row, or whose best value exceeds
    ``threshold``, is crossed out in red.  The axes are labelled in words with units
    (:func:`column_label`) and ticked at the swept values.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep table (:func:`gekko_tow.interface.sweep.run_sweep`).
    x, y : str
        Its axis columns.
    value : str
        The column that colours the cells (default the RMS tracking error, m).
    threshold : float, optional
        Cells above it count as infeasible.
    title : str
        Figure title.
    ax : matplotlib.axes.Axes, optional
        Where to draw (a new figure if None).

    Returns
    -------
    matplotlib.figure.Figure
    """
    cells = []
    for (xv, yv), rows in table.groupby([x, y], sort=False):
        ok = rows[rows["status"] == "ok"]
        best = float(ok[value].min()) if len(ok) else np.nan
        statuses = ", ".join(sorted(set(rows.loc[rows["status"] != "ok", "status"])))
        cells.append((xv, yv, best, statuses))
    xs, x_labels = _positions([c[0] for c in cells])
    ys, y_labels = _positions([c[1] for c in cells])
    best = np.array([c[2] for c in cells])
    fig, ax = _single(ax, (7.0, 5.0))
    good = np.isfinite(best)
    shown_label = column_label(value)
    if good.any():
        shown = best[good]
        spread = shown.min() > 0 and shown.max() > 10 * shown.min()  # e.g. RMS from mm to tens of m
        points = ax.scatter(xs[good], ys[good], c=shown, s=900, marker="s", cmap="viridis_r", edgecolors="black",
                            norm=LogNorm() if spread else None)
        fig.colorbar(points, ax=ax, label=shown_label)
    for k, (xv, yv, b, statuses) in enumerate(cells):
        bad = not np.isfinite(b) or (threshold is not None and b > threshold)
        if bad:
            ax.scatter([xs[k]], [ys[k]], s=400, marker="x", color="tab:red", linewidths=2.5, zorder=3)
        text = f"{b:.2g}" if np.isfinite(b) else statuses or "none"
        ax.annotate(text, (xs[k], ys[k]), textcoords="offset points", xytext=(0, -24), ha="center", fontsize=8)
    for positions, labels, set_ticks, set_labels in ((xs, x_labels, ax.set_xticks, ax.set_xticklabels),
                                                     (ys, y_labels, ax.set_yticks, ax.set_yticklabels)):
        if labels is not None:
            set_ticks(range(len(labels)))
            set_labels(labels)
        else:
            set_ticks(np.unique(positions))
    ax.set_xlabel(column_label(x))
    ax.set_ylabel(column_label(y))
    ax.margins(0.15)
    name, _, unit = shown_label.partition(" (")
    over = f" {unit.rstrip(')')}" if unit else ""
    limit = f"; ✕ no ok case or {name} > {threshold:g}{over}" if threshold is not None else "; ✕ no ok case"
    ax.set_title(f"{title}\nbest {name} per cell{limit}" if title else f"best {name} per cell{limit}", fontsize=10)
    return fig
