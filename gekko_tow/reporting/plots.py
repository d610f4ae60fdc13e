"""Figures of trajectory tables: each function takes result DataFrames and returns a Figure.

Figures are built with :class:`matplotlib.figure.Figure`, not pyplot: they
render through Agg when saved, never open a window, and are freed when no
longer referenced, so batch studies and tests can make any number of them.
Within a figure, colour identifies a label (a run) and line style a body.
"""
from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..model.table import TIME, cv_column, cv_label, joint_name, links_in, position_columns, vector_columns

LINE_STYLES = ("-", "--", ":", "-.")
COORDINATES = ("north", "east", "altitude")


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
                        styles: dict | None = None) -> Figure:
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

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (north, east, altitude) sharing the time axis.
    """
    fig = Figure(figsize=(8, 7), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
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
    return fig


def plot_orbits(frames: dict, bodies=("mothership", "drogue"), *, common_bodies=(),
                styles: dict | None = None) -> Figure:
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

    Returns
    -------
    matplotlib.figure.Figure
        Top-down and side views, legend outside on the right.
    """
    fig = Figure(figsize=(12, 5.5), layout="constrained")
    top, side = fig.subplots(1, 2)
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
    _legend(fig, label_styles, common + (_body_styles(bodies, len(common)) if several else []),
            loc="outside right upper")
    return fig


def plot_cable_snapshots(frame, times, ax, *, horizontal: str = "east",
                         vertical: str = "altitude", **line_keywords) -> None:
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
    """
    bodies = ["mothership"] + [joint_name(j) for j in range(1, links_in(frame) + 1)]
    line_keywords = {"color": "0.4", "linewidth": 0.8, "marker": ".", **line_keywords}
    for t in times:
        row = frame.iloc[[int((frame[TIME] - t).abs().to_numpy().argmin())]]
        ax.plot([coordinate(row, b, horizontal).iloc[0] for b in bodies],
                [coordinate(row, b, vertical).iloc[0] for b in bodies], **line_keywords)


def _cable_polyline(frame, row: int):
    """Mothership → joint 1 … joint N at one row: (north, east, altitude) arrays."""
    bodies = ["mothership"] + [joint_name(j) for j in range(1, links_in(frame) + 1)]
    points = np.array([[frame[c].iloc[row] for c in position_columns(b)] for b in bodies])
    return points[:, 0], points[:, 1], -points[:, 2]


def plot_trajectory(frame, *, snapshots: int = 4, title: str = "") -> Figure:
    """3-D, top-down and side views of mothership, drogue and desired drogue path, with the
    cable drawn at ``snapshots`` instants of [0, t1] (cf. Figs. 9, 10, 12); a lead-in
    before t = 0 is drawn faint.

    Parameters
    ----------
    frame : pandas.DataFrame
        An optimised (or replayed) trajectory table; ``desired_*`` columns are drawn if present.
    snapshots : int
        Number of cable snapshots, evenly spread over the horizon.
    title : str
        Figure title (none if empty).

    Returns
    -------
    matplotlib.figure.Figure
        A 3-D view, a top-down view and a side view.
    """
    fig = Figure(figsize=(14, 4.8), layout="constrained")
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    top = fig.add_subplot(1, 3, 2)
    side = fig.add_subplot(1, 3, 3)
    bodies = {"mothership": ("C0", "-"), "drogue": ("C3", "-"), "desired": ("k", ":")}
    # A free initial state's lead-in (t < 0) is drawn faint: the horizon is what was asked for.
    lead_in = frame[frame[TIME] <= 0]
    frame = frame[frame[TIME] >= 0]
    for body, (color, style) in bodies.items():
        if position_columns(body)[0] not in frame:
            continue
        for part, keywords in ((lead_in, dict(alpha=0.3, lw=0.8)), (frame, dict(label=body))):
            if len(part) < 2:
                continue
            n, e, alt = (coordinate(part, body, c) for c in COORDINATES)
            ax3.plot(e, n, alt, color=color, linestyle=style, **keywords)
            top.plot(e, n, color=color, linestyle=style, **keywords)
            side.plot(e, alt, color=color, linestyle=style, **keywords)
    rows = np.linspace(0, len(frame) - 1, snapshots).round().astype(int)
    for row in rows:
        n, e, alt = _cable_polyline(frame, row)
        ax3.plot(e, n, alt, color="grey", lw=0.8, marker=".", ms=3)
        top.plot(e, n, color="grey", lw=0.8, marker=".", ms=3)
        side.plot(e, alt, color="grey", lw=0.8, marker=".", ms=3)
    ax3.set(xlabel="east (m)", ylabel="north (m)", zlabel="altitude (m)")
    top.set(xlabel="east (m)", ylabel="north (m)", title="top-down")
    top.set_aspect("equal", "datalim")
    side.set(xlabel="east (m)", ylabel="altitude (m)", title="side (looking north)")
    top.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def plot_limits(frame, bands: dict, *, replay=None, title: str = "") -> Figure:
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

    Returns
    -------
    matplotlib.figure.Figure
        One axis per CV, sharing the time axis.
    """
    fig = Figure(figsize=(8, 2.2 * len(bands)), layout="constrained")
    axes = fig.subplots(len(bands), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, band) in zip(axes, bands.items()):
        column, label = cv_column(name), cv_label(name)
        if replay is not None:
            ax.plot(replay[TIME], replay[column], color="C1", lw=0.8, label="replay")
        ax.plot(frame[TIME], frame[column], "C0.-", ms=3, label="optimised (time points)")
        for limit in (band.low, band.high):
            ax.axhline(limit, color="k", ls="--", lw=0.8)
        ax.set_ylabel(label)
    axes[0].legend(fontsize="small")
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return fig


def plot_acceleration(frame, *, title: str = "") -> Figure:
    """The mothership's commanded acceleration a_m, linear between time points as GEKKO's
    MV_TYPE=1 applies it: a smooth, flyable input shows no node-to-node zig-zag.

    Parameters
    ----------
    frame : pandas.DataFrame
        An optimised trajectory table (``mothership_acc_*`` columns).
    title : str
        Figure title (none if empty).

    Returns
    -------
    matplotlib.figure.Figure
        a_n, a_e, a_d against time.
    """
    fig = Figure(figsize=(8, 3.2), layout="constrained")
    ax = fig.subplots()
    for column, axis in zip(vector_columns("mothership_acc", "m_s2"), "NED"):
        ax.plot(frame[TIME], frame[column], ".-", ms=3, label=f"a_{axis}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("a_m (m/s²)")
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def _positions(values) -> tuple[np.ndarray, list | None]:
    """Numeric axis values as they are; anything else (a wind vector, a name) as 0, 1, … with labels."""
    try:
        return np.asarray(values, dtype=float), None
    except (TypeError, ValueError):
        labels = list(dict.fromkeys(map(str, values)))
        return np.array([labels.index(str(v)) for v in values], dtype=float), labels


def plot_sweep_map(table, x: str, y: str, *, value: str = "tracking_rms_m", threshold: float | None = None,
                   title: str = "") -> Figure:
    """Feasibility / RMS map of a sweep over two of its columns.

    Each (x, y) cell is coloured by the best ``value`` among its rows with status ``ok``
    (rows that differ in other axes are pooled) and labelled with it, on a log scale when the
    values span more than a decade; a cell with no ``ok`` row, or whose best value exceeds
    ``threshold``, is crossed out in red.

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
    fig = Figure(figsize=(7.0, 5.0), layout="constrained")
    ax = fig.subplots()
    good = np.isfinite(best)
    if good.any():
        shown = best[good]
        spread = shown.min() > 0 and shown.max() > 10 * shown.min()  # e.g. RMS from mm to tens of m
        points = ax.scatter(xs[good], ys[good], c=shown, s=900, marker="s", cmap="viridis_r", edgecolors="black",
                            norm=LogNorm() if spread else None)
        fig.colorbar(points, ax=ax, label=value)
    for k, (xv, yv, b, statuses) in enumerate(cells):
        bad = not np.isfinite(b) or (threshold is not None and b > threshold)
        if bad:
            ax.scatter([xs[k]], [ys[k]], s=400, marker="x", color="tab:red", linewidths=2.5, zorder=3)
        text = f"{b:.2g}" if np.isfinite(b) else statuses or "none"
        ax.annotate(text, (xs[k], ys[k]), textcoords="offset points", xytext=(0, -24), ha="center", fontsize=8)
    for labels, set_ticks, set_labels in ((x_labels, ax.set_xticks, ax.set_xticklabels),
                                          (y_labels, ax.set_yticks, ax.set_yticklabels)):
        if labels is not None:
            set_ticks(range(len(labels)))
            set_labels(labels)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.margins(0.15)
    limit = f"; ✕ no ok case or {value} > {threshold:g}" if threshold is not None else "; ✕ no ok case"
    ax.set_title(f"{title}\nbest {value} per cell{limit}" if title else f"best {value} per cell{limit}", fontsize=10)
    return fig
