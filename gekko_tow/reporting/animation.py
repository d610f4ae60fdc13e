"""The towed system in motion: an animation (GIF, MP4) and an interactive 3-D view (HTML) of a result.

Both draw what a saved result holds, nothing recomputed: the mothership, the cable through its
joints, the drogue, the desired drogue path and the wind.  A :class:`TrajectoryResult` is shown
through its replay (the integrator's 0.1 s grid over [0, t1]; the solve grid if it has none), a
:class:`FlightResult` through the plant's flight, whose wind column at the mothership carries the
gusts.  The animation is a matplotlib animation (3-D view and plan view, equal aspect) written by
Pillow's GIF writer and, where ffmpeg is found, also as MP4; it shows at most :data:`MAX_FRAMES`
frames at :data:`FPS` frames per second, so a minute's flight takes seconds to draw.  The 3-D view
is a Plotly figure written as one self-contained HTML file (plotly.js inside, no network needed).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ScenarioError
from ..model.paths import sample
from ..model.table import TIME, links_in, position_columns, vector_columns
from ..optimisation.closed_loop import FlightResult
from ..optimisation.trajectory import TrajectoryResult

MAX_FRAMES = 150  # frames of an animation at most (a longer result is subsampled)
FPS = 12  # animation frames per second
DPI = 80  # of the animation's frames: 720 x 400 pixels
SNAPSHOTS = 8  # cable snapshots in the 3-D view
TAIL_S = 20.0  # the animation draws the last this-many seconds of each track
COLOURS = ("C0", "C1", "C2", "0.15", "0.35", "0.55", "0.72")  # mothership, drogue, wind, cable, greys


@dataclass(frozen=True)
class Motion:
    """What is drawn, in plotting axes (east, north, altitude = -down), m, at each of T times.

    Parameters
    ----------
    times : numpy.ndarray
        (T,) s.
    mothership, drogue, desired : numpy.ndarray
        (T, 3) east, north, altitude, m.
    cable : numpy.ndarray
        (T, N + 1, 3): the mothership, then joints 1..N (joint N is the drogue).
    wind : numpy.ndarray
        (T, 3) east, north, up wind at the mothership, m/s (the gusts included for a flight).
    kind : str
        ``"solved trajectory (replay)"``, ``"flight: closed loop"`` …
    """

    times: np.ndarray
    mothership: np.ndarray
    drogue: np.ndarray
    desired: np.ndarray
    cable: np.ndarray
    wind: np.ndarray
    kind: str


def _enu(frame, body: str) -> np.ndarray:
    n, e, d = (frame[c].to_numpy(dtype=float) for c in position_columns(body))
    return np.stack([e, n, -d], axis=1)


def motion(result: TrajectoryResult | FlightResult) -> Motion:
    """The positions and wind of ``result`` to draw.

    Parameters
    ----------
    result : TrajectoryResult or FlightResult
        A solved (or loaded) trajectory, or a flight.

    Returns
    -------
    Motion
        On the replay's grid over [0, t1] (a trajectory) or the flight's 0.1 s grid.

    Raises
    ------
    TypeError
        For anything else.
    ScenarioError
        For a flight of fewer than two time points (a plant that stopped at once).
    """
    if isinstance(result, TrajectoryResult):
        last = float(result.frame[TIME].max())
        frame = result.replay.frame if result.replay is not None else result.frame
        frame = frame[(frame[TIME] >= -1e-9) & (frame[TIME] <= last + 1e-9)].reset_index(drop=True)
        times = frame[TIME].to_numpy(dtype=float)
        n, e, d = sample(result.problem.path, times)
        desired = np.stack([e, n, -d], axis=1)
        wn, we, wd = result.problem.wind
        wind = np.tile([we, wn, -wd], (len(times), 1)).astype(float)
        kind = "solved trajectory" + (" (replay)" if result.replay is not None else "")
    elif isinstance(result, FlightResult):
        frame = result.flight
        if len(frame) < 2:
            raise ScenarioError(f"the {result.label} flight has {len(frame)} time points: nothing to animate")
        times = frame[TIME].to_numpy(dtype=float)
        desired = _enu(frame, "desired")
        wn, we, wd = (frame[c].to_numpy(dtype=float) for c in vector_columns("wind", "m_s"))
        wind = np.stack([we, wn, -wd], axis=1)
        kind = f"flight: {result.label}"
    else:
        raise TypeError(f"cannot animate a {type(result).__name__}: give a TrajectoryResult or a FlightResult")
    links = links_in(frame)
    cable = np.stack([_enu(frame, "mothership"), *(_enu(frame, f"joint{j}") for j in range(1, links + 1))], axis=1)
    return Motion(times, cable[:, 0], _enu(frame, "drogue"), desired, cable, wind, kind)


def _frames(count: int, most: int) -> np.ndarray:
    return np.unique(np.linspace(0, count - 1, min(count, most)).round().astype(int))


def _limits(points: np.ndarray, pad: float = 0.06) -> np.ndarray:
    """(3, 2) axis limits around ``points`` (…, 3) with one scale on every axis (equal aspect):
    the vertical span is at least a third of the horizontal one, so the box is never a sheet."""
    low, high = points.reshape(-1, 3).min(axis=0), points.reshape(-1, 3).max(axis=0)
    span = max(float((high - low)[:2].max()), 1.0) * (1 + 2 * pad)
    centre = (low + high) / 2
    spans = np.array([span, span, max(float(high[2] - low[2]) * (1 + 2 * pad), span / 3)])
    return np.stack([centre - spans / 2, centre + spans / 2], axis=1)


@dataclass
class _Scene:
    """The figure, the artists that move (drawn over a background rendered once) and how to move them."""

    figure: object
    count: int
    draw: object  # draw(k): move the artists to frame k
    moving: list


def _scene(result: TrajectoryResult | FlightResult, title: str, frames: int | None) -> _Scene:
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyArrowPatch
    from matplotlib.ticker import MaxNLocator

    m = motion(result)
    picked = _frames(len(m.times), MAX_FRAMES if frames is None else frames)
    limits = _limits(np.concatenate([m.cable.reshape(-1, 3), m.desired]))
    fig = Figure(figsize=(9.0, 5.0), dpi=DPI)
    ax3 = fig.add_axes((0.0, 0.13, 0.53, 0.76), projection="3d")
    top = fig.add_axes((0.68, 0.2, 0.30, 0.62))
    ax3.set(xlim=limits[0], ylim=limits[1], zlim=limits[2])
    ax3.set_box_aspect(tuple(limits[:, 1] - limits[:, 0]), zoom=1.1)
    for axis, label in ((ax3.xaxis, "east (m)"), (ax3.yaxis, "north (m)"), (ax3.zaxis, "altitude (m)")):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_label_text(label, fontsize=8)
        axis.labelpad = 0
    ax3.view_init(elev=24, azim=-58)
    ax3.tick_params(labelsize=7, pad=0)
    top.set(xlim=limits[0], ylim=limits[1], aspect="equal")
    top.set_xlabel("east (m)", fontsize=8)
    top.set_ylabel("north (m)", fontsize=8)
    top.tick_params(labelsize=7)
    top.set_title("seen from above", fontsize=9)

    styles = {"mothership": dict(color="C0"), "drogue": dict(color="C1"), "cable": dict(color="0.15"),
              "desired": dict(color="0.55", linestyle="--", linewidth=1.0)}
    for ax, dims in ((ax3, 3), (top, 2)):
        ax.plot(*m.desired[:, :dims].T, **styles["desired"])
    moving = []

    def line(ax, **style):
        artist = ax.plot(*([[]] * (3 if ax is ax3 else 2)), animated=True, **style)[0]
        moving.append(artist)
        return artist

    tails = {(ax, body): line(ax, **styles[body]) for ax in (ax3, top) for body in ("mothership", "drogue")}
    cables = {ax: line(ax, marker="o", markersize=2.5, linewidth=1.2, **styles["cable"]) for ax in (ax3, top)}
    marks = {}
    for ax in (ax3, top):
        marks[ax, "mothership"] = line(ax, marker="^", markersize=7, linestyle="none", color="C0")
        marks[ax, "drogue"] = line(ax, marker="o", markersize=6, linestyle="none", color="C1")
        marks[ax, "desired"] = line(ax, marker="x", markersize=7, linestyle="none", color="0.35")

    # The wind on a compass (north up, east right): the horizontal wind at the mothership, scaled to
    # the strongest of the result, over the mean wind in grey (so a gust is the difference).
    compass = fig.add_axes((0.01, 0.68, 0.15, 0.2))
    compass.set(xlim=(-1.25, 1.25), ylim=(-1.25, 1.25), aspect="equal")
    compass.axis("off")
    compass.add_patch(Circle((0, 0), 1.0, fill=False, color="0.8", linewidth=0.8))
    for text, at in (("N", (0, 1.12)), ("E", (1.14, 0))):
        compass.text(*at, text, fontsize=7, color="0.5", ha="center", va="center")
    horizontal = np.linalg.norm(m.wind[:, :2], axis=1)
    scale = 0.95 / max(float(horizontal.max()), 1e-9)
    mean = m.wind[:, :2].mean(axis=0)
    gusty = bool(np.ptp(m.wind, axis=0).max() > 1e-9)  # a flight's gusts; a trajectory's wind is constant
    arrow = dict(arrowstyle="-|>", mutation_scale=11, linewidth=1.8, shrinkA=0, shrinkB=0)
    if gusty:
        compass.add_patch(FancyArrowPatch((0, 0), tuple(scale * mean), color="0.72", **arrow))
    gust = FancyArrowPatch((0, 0), (0, 0), color="C2", animated=True, **arrow)
    compass.add_patch(gust)
    moving.append(gust)
    speed_text = compass.text(0, -1.3, "", fontsize=7, color="C2", ha="center", va="top", animated=True)
    moving.append(speed_text)

    span = m.times[picked[-1]] - m.times[picked[0]]
    speed = span / max(len(picked) - 1, 1) * FPS
    fig.suptitle(f"{title}: {m.kind}" if title else m.kind, fontsize=11, y=0.975)
    # an axes' text, not the figure's: matplotlib's own writers draw an axes' animated artists, not a figure's
    clock = top.text(0.5, 0.905, "", ha="center", fontsize=9, animated=True, transform=fig.transFigure)
    moving.append(clock)
    fig.legend(handles=[Line2D([], [], marker="^", **styles["mothership"], label="mothership"),
                        Line2D([], [], marker="o", markersize=3, **styles["cable"], label="cable (joints)"),
                        Line2D([], [], marker="o", **styles["drogue"], label="drogue"),
                        Line2D([], [], **styles["desired"], label="desired path"),
                        Line2D([], [], marker="x", linestyle="none", color="0.35", label="desired now"),
                        Line2D([], [], color="C2", linewidth=2, label="wind at mothership"),
                        *([Line2D([], [], color="0.72", linewidth=2, label="mean wind")] if gusty else [])],
               loc="lower center", ncol=7, fontsize=8, frameon=False, handlelength=1.8, columnspacing=1.2)
    error = np.linalg.norm(m.drogue - m.desired, axis=1)

    def draw(k: int) -> list:
        i = picked[k]
        first = int(np.searchsorted(m.times, m.times[i] - TAIL_S))
        for ax in (ax3, top):
            for body, track in (("mothership", m.mothership), ("drogue", m.drogue)):
                tail, mark = tails[ax, body], marks[ax, body]
                tail.set_data(track[first:i + 1, 0], track[first:i + 1, 1])
                mark.set_data(track[i:i + 1, 0], track[i:i + 1, 1])
                if ax is ax3:
                    tail.set_3d_properties(track[first:i + 1, 2])
                    mark.set_3d_properties(track[i:i + 1, 2])
            cables[ax].set_data(m.cable[i, :, 0], m.cable[i, :, 1])
            marks[ax, "desired"].set_data(m.desired[i:i + 1, 0], m.desired[i:i + 1, 1])
            if ax is ax3:
                cables[ax].set_3d_properties(m.cable[i, :, 2])
                marks[ax, "desired"].set_3d_properties(m.desired[i:i + 1, 2])
        w = m.wind[i]
        gust.set_positions((0, 0), tuple(scale * w[:2]))
        speed_text.set_text(f"wind {np.linalg.norm(w[:2]):.1f} m/s\n{w[2] + 0.0:+.1f} m/s up")  # + 0.0: no -0.0
        clock.set_text(f"t = {m.times[i]:5.1f} s    drogue tracking error {error[i]:5.2f} m    "
                       f"(×{speed:.3g} speed)")
        return moving

    return _Scene(fig, len(picked), draw, moving)


def _rendered(scene: _Scene, frames):
    """Frames ``frames`` as (H, W, 4) uint8 RGBA arrays: the still parts drawn once, the moving ones over them."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(scene.figure)
    canvas.draw()  # everything but the animated artists
    background = canvas.copy_from_bbox(scene.figure.bbox)
    for k in frames:
        canvas.restore_region(background)
        for artist in scene.draw(k):
            scene.figure.draw_artist(artist)
        yield np.asarray(canvas.buffer_rgba()).copy()


def _with_swatch(rgb: np.ndarray) -> np.ndarray:
    """``rgb`` over a strip of the drawing's colours and their blends into white (the anti-aliased
    edges), so a palette made from it keeps every colour however few pixels it has in the frame."""
    from matplotlib.colors import to_rgb

    shades = [(1 - a) * np.array(to_rgb(c)) + a for c in COLOURS for a in (0.0, 0.35, 0.7)]
    width = rgb.shape[1] // len(shades)
    strip = np.repeat(np.repeat(np.array([shades]) * 255, 40, axis=0), width, axis=1).round().astype(np.uint8)
    return np.concatenate([rgb[:, :strip.shape[1]], strip], axis=0)


def animation(result: TrajectoryResult | FlightResult, *, title: str = "", frames: int | None = None):
    """The animation of ``result`` to show (in a notebook, or with pyplot): a 3-D view and a plan
    view of the system, the time, the drogue's tracking error and the wind on a compass.

    Parameters
    ----------
    result : TrajectoryResult or FlightResult
        What to draw.
    title : str
        Its heading (e.g. the scenario), before what it shows.
    frames : int, optional
        At most this many frames (default :data:`MAX_FRAMES`).

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Blitted; :func:`write_animation` writes the same frames to files, faster.
    """
    from matplotlib.animation import FuncAnimation

    scene = _scene(result, title, frames)
    return FuncAnimation(scene.figure, scene.draw, frames=scene.count, interval=1000 / FPS, blit=True)


def write_animation(result: TrajectoryResult | FlightResult, folder, name: str, *, title: str = "",
                    frames: int | None = None) -> list[Path]:
    """Write ``folder/<name>_animation.gif`` (Pillow) and, where ffmpeg is found, ``.mp4`` (H.264).

    The frames are rendered once (the still parts of the figure once for all of them) and
    written to both; each file goes under a temporary name and is renamed when complete, so an
    interrupted run leaves no half animation.

    Parameters
    ----------
    result : TrajectoryResult or FlightResult
        What to draw.
    folder : str or os.PathLike
        An existing folder.
    name : str
        The files' prefix.
    title : str
        The animation's heading.
    frames : int, optional
        At most this many frames (default :data:`MAX_FRAMES`).

    Returns
    -------
    list of pathlib.Path
        The files written: the GIF, then the MP4 if ffmpeg exists.
    """
    import subprocess

    import matplotlib
    from matplotlib.animation import FFMpegWriter
    from PIL import Image

    scene = _scene(result, title, frames)
    gif = Path(folder) / f"{name}_animation.gif"
    mp4 = gif.with_suffix(".mp4") if FFMpegWriter.isAvailable() else None
    partial = {path: path.with_name(f".{path.stem}-partial{path.suffix}") for path in (gif, mp4) if path}
    encoder, palette = None, None
    try:
        images = []
        # the last frame first, for the palette: its tracks are drawn in full, so every colour is in it
        for rgba in _rendered(scene, [scene.count - 1, *range(scene.count)]):
            if palette is None:
                palette = Image.fromarray(_with_swatch(rgba[..., :3])).quantize(colors=160, dither=Image.Dither.NONE)
                continue
            if mp4 is not None and encoder is None:
                height, width = rgba.shape[:2]
                encoder = subprocess.Popen(
                    [matplotlib.rcParams["animation.ffmpeg_path"], "-y", "-loglevel", "error", "-f", "rawvideo",
                     "-pix_fmt", "rgba", "-s", f"{width}x{height}", "-r", str(FPS), "-i", "-", "-vcodec", "libx264",
                     "-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-f", "mp4", str(partial[mp4])],
                    stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            if encoder is not None:
                encoder.stdin.write(rgba.tobytes())
            # one palette for every frame: quick, and no colour flicker between frames; no dithering,
            # which speckles the flat colours of a chart
            images.append(Image.fromarray(rgba[..., :3]).quantize(palette=palette, dither=Image.Dither.NONE))
        images[0].save(partial[gif], format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / FPS), loop=0, optimize=False)
        if encoder is not None:
            _, problem = encoder.communicate()
            if encoder.returncode:
                raise OSError(f"ffmpeg failed writing {mp4}: {problem.decode(errors='replace').strip()[:200]}")
        for path, temporary in partial.items():
            os.replace(temporary, path)
    finally:
        if encoder is not None and encoder.poll() is None:
            encoder.kill()
            encoder.wait()
        for temporary in partial.values():
            temporary.unlink(missing_ok=True)
    return [gif, *([mp4] if mp4 else [])]


def view_3d(result: TrajectoryResult | FlightResult, *, title: str = ""):
    """An interactive 3-D Plotly figure of ``result``: the mothership's, drogue's and desired paths,
    :data:`SNAPSHOTS` cable snapshots and (for a flight) the wind at the mothership, equal aspect.

    Parameters
    ----------
    result : TrajectoryResult or FlightResult
        What to draw.
    title : str
        Its heading.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    import plotly.graph_objects as go

    m = motion(result)
    fig = go.Figure()
    hover = "t = %{customdata:.1f} s<br>east %{x:.1f} m<br>north %{y:.1f} m<br>altitude %{z:.1f} m"
    for name, track, line in (("desired path", m.desired, dict(color="grey", dash="dash", width=3)),
                              ("mothership", m.mothership, dict(color="#1f77b4", width=4)),
                              ("drogue", m.drogue, dict(color="#ff7f0e", width=4))):
        fig.add_trace(go.Scatter3d(x=track[:, 0], y=track[:, 1], z=track[:, 2], mode="lines", name=name, line=line,
                                   customdata=m.times, hovertemplate=hover + f"<extra>{name}</extra>"))
    for k, i in enumerate(_frames(len(m.times), SNAPSHOTS)):
        points = m.cable[i]
        fig.add_trace(go.Scatter3d(x=points[:, 0], y=points[:, 1], z=points[:, 2], mode="lines+markers",
                                   name=f"cable every {(m.times[-1] - m.times[0]) / max(SNAPSHOTS - 1, 1):.3g} s",
                                   legendgroup="cable", showlegend=k == 0, line=dict(color="black", width=3),
                                   marker=dict(size=3, color="black"), customdata=np.full(len(points), m.times[i]),
                                   hovertemplate=hover + "<extra>cable</extra>"))
    if isinstance(result, FlightResult):  # the gusts: the wind at the mothership, every few seconds
        at = _frames(len(m.times), 24)
        fig.add_trace(go.Cone(x=m.mothership[at, 0], y=m.mothership[at, 1], z=m.mothership[at, 2] + 8.0,
                              u=m.wind[at, 0], v=m.wind[at, 1], w=m.wind[at, 2], name="wind at mothership",
                              showlegend=True, showscale=False, colorscale=[[0, "#2ca02c"], [1, "#2ca02c"]],
                              sizemode="scaled", sizeref=0.6,  # the strongest about half the cones' spacing
                              anchor="tail", customdata=m.times[at],
                              hovertemplate="wind at t = %{customdata:.1f} s<br>%{u:.1f}, %{v:.1f}, %{w:.1f} m/s "
                                            "(east, north, up)<extra></extra>"))
    wind = m.wind.mean(axis=0)
    heading = f"{title}: {m.kind}" if title else m.kind
    fig.update_layout(
        title=dict(text=f"{heading}<br><sup>mean wind {np.linalg.norm(wind[:2]):.1f} m/s towards "
                        f"{np.degrees(np.arctan2(wind[0], wind[1])) % 360:.0f}° (east of north)</sup>"),
        scene=dict(xaxis_title="east (m)", yaxis_title="north (m)", zaxis_title="altitude (m)", aspectmode="data"),
        legend=dict(itemsizing="constant"), margin=dict(l=0, r=0, t=60, b=0))
    return fig


def write_view(result: TrajectoryResult | FlightResult, path, *, title: str = "") -> Path:
    """Write :func:`view_3d` as one self-contained HTML file (plotly.js inside; opens offline).

    Parameters
    ----------
    result : TrajectoryResult or FlightResult
        What to draw.
    path : str or os.PathLike
        The ``.html`` file (written under a temporary name and renamed).
    title : str
        Its heading.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    partial = path.with_name(f".{path.name}.partial")
    try:
        view_3d(result, title=title).write_html(partial, include_plotlyjs=True, full_html=True,
                                                config={"displaylogo": False})
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)
    return path
