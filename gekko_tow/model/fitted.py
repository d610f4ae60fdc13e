"""Desired paths from data: a periodic Fourier series for closed paths, a natural cubic spline
for open ones, and waypoint files (CSV) that become one or the other.

Both are written with arithmetic, ``sin``/``cos`` and ``sqrt`` of the clock only, so GEKKO
evaluates them as smooth expressions with no piecewise logic:

* :class:`FourierPath`: p(t) = c_0 + Σ_{k=1..K} (a_k cos kΩt + b_k sin kΩt), Ω = 2π/T, per axis.
* :class:`SplinePath`: the natural cubic spline through the knots t_i, written as
  p(t) = p_1 + v_1 (t - t_1) + Σ_i c_i ρ(t - t_i)³ with the truncated power x₊ smoothed as
  ρ(x) = ½(x + √(x² + ε²)).  Natural end conditions make Σ c_i = Σ c_i t_i = 0, so the spline
  runs on as a straight line at constant velocity before its first knot and after its last —
  a free initial state's lead-in and the guess's look-ahead use that.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from ..checks import (
    ALTITUDE,
    COORDINATE,
    FILE_BYTES,
    FIT,
    HORIZON,
    MAX_HARMONICS,
    MAX_WAYPOINTS,
    SPEED,
    WAYPOINT_SPAN,
    WAYPOINT_TIME,
    FilePath,
    Flag,
    Instance,
    OrNone,
    Real,
    Text,
    Vector,
    check_fields,
    checked,
)
from ..errors import ScenarioError, ScenarioValueError, statement
from ..files import read_text
from .mathns import Vec
from .paths import DelegatingPath, DesiredPath, documented_as, sample
from .series import half_spectrum

FIT_TOLERANCE = 0.01  # m: default largest miss of a fitted closed path at its waypoints
KNOT_SMOOTHING = 1e-3  # s: ε of the spline's smoothed truncated power (its error ≲ |c| ε² t)
COEFFICIENT_FLOOR = 1e-9  # m: Fourier coefficients below this are dropped (they would only cost GEKKO terms)
COLUMNS = ("n_m", "e_m", "d_m")
TIME_COLUMN = "time_s"


def _as_tuples(a) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in np.asarray(a, dtype=float))


@dataclass(frozen=True)
class FourierPath:
    """A closed path of period T as a truncated Fourier series per axis (north, east, down), m.

    Build one from samples with :func:`fit_fourier` (waypoints) or :func:`series_from_samples`.

    Parameters
    ----------
    period : float
        T, s, > 0.
    mean : sequence of float
        c_0 per axis, m (3 values).
    cos, sin : array_like
        (3, K) coefficients a_k and b_k, m.

    Raises
    ------
    ScenarioError
        For a period outside (0, 3600] s or a mean that is not 3 finite numbers.
    """

    period: float = checked(HORIZON)
    mean: tuple = checked(Vector(3, Real("m")))
    cos: tuple = checked(Instance(object, "(3, K) coefficients"))
    sin: tuple = checked(Instance(object, "(3, K) coefficients"))

    def __post_init__(self):
        check_fields(self)
        object.__setattr__(self, "cos", _as_tuples(self.cos))
        object.__setattr__(self, "sin", _as_tuples(self.sin))

    @property
    def harmonics(self) -> int:
        """K, the number of harmonics kept."""
        return len(self.cos[0]) if self.cos else 0

    @documented_as(DesiredPath.position)
    def position(self, ns, t) -> Vec:
        omega = 2 * np.pi / self.period
        axes = [m + 0 * t for m in self.mean]
        for k in range(1, self.harmonics + 1):
            a = [row[k - 1] for row in self.cos]
            b = [row[k - 1] for row in self.sin]
            if any(a):
                c = ns.named(ns.cos(k * omega * t))
                axes = [p + ak * c if ak else p for p, ak in zip(axes, a)]
            if any(b):
                s = ns.named(ns.sin(k * omega * t))
                axes = [p + bk * s if bk else p for p, bk in zip(axes, b)]
        return tuple(axes)

    @documented_as(DesiredPath.velocity)
    def velocity(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        omega = 2 * np.pi / self.period
        k = np.arange(1, self.harmonics + 1)
        phase = omega * np.multiply.outer(t, k)  # (..., K)
        a, b = np.array(self.cos).reshape(3, -1), np.array(self.sin).reshape(3, -1)
        cos, sin = np.cos(phase), np.sin(phase)
        return np.array([cos @ (k * omega * b[i]) - sin @ (k * omega * a[i]) for i in range(3)])


def _fourier_design(t: np.ndarray, period: float, harmonics: int) -> np.ndarray:
    phase = 2 * np.pi / period * np.multiply.outer(t, np.arange(1, harmonics + 1))
    return np.hstack([np.ones((len(t), 1)), np.cos(phase), np.sin(phase)])


def _series(coefficients: np.ndarray, period: float, harmonics: int) -> FourierPath:
    """FourierPath from least-squares coefficients (1 + 2K, 3), tiny terms dropped."""
    c = np.where(np.abs(coefficients) < COEFFICIENT_FLOOR, 0.0, coefficients)
    return FourierPath(period, c[0], c[1:harmonics + 1].T, c[harmonics + 1:].T)


def fit_fourier(times, points, period: float, tolerance: float = FIT_TOLERANCE) -> tuple[FourierPath, float]:
    """The least-squares series with the fewest harmonics that passes within ``tolerance``.

    At most N//2 harmonics, where the series interpolates the points (for even N the
    least-norm one of the series that do), and at most MAX_HARMONICS, the most APM takes.

    Parameters
    ----------
    times : array_like
        (N,) s, within one period.
    points : array_like
        (N, 3) positions, m.
    period : float
        T, s.
    tolerance : float
        Largest allowed miss at ``points``, m.

    Returns
    -------
    tuple
        The :class:`FourierPath` and its largest miss at ``points``, m (above ``tolerance``
        only when even N//2 harmonics miss, e.g. for times too unevenly spread).
    """
    t = np.asarray(times, dtype=float)
    p = np.asarray(points, dtype=float)
    most = min(len(t) // 2, MAX_HARMONICS)
    # One QR of the largest design, its columns ordered 1, cos t, sin t, cos 2t, …: the fit with K
    # harmonics is then the projection on its first 1 + 2K columns, so every K's miss costs N, not N K².
    # Where the design is rank-deficient the projection passes closer than the fit can, so each
    # candidate is confirmed by its own least-squares fit.
    order = [0, *(c for k in range(1, most + 1) for c in (k, most + k))]
    q, _ = np.linalg.qr(_fourier_design(t, period, most)[:, order])
    parts = q.T @ p
    residual = p - np.outer(q[:, 0], parts[0])
    best = None
    for harmonics in range(1, most + 1):
        for column in (2 * harmonics - 1, 2 * harmonics):
            if column < q.shape[1]:  # more columns than points (K = N/2): the rest adds nothing
                residual = residual - np.outer(q[:, column], parts[column])
        if float(np.linalg.norm(residual, axis=1).max()) > tolerance and harmonics < most:
            continue
        design = _fourier_design(t, period, harmonics)
        coefficients = np.linalg.lstsq(design, p, rcond=None)[0]
        miss = float(np.linalg.norm(design @ coefficients - p, axis=1).max())
        best = (coefficients, harmonics, miss)
        if miss <= tolerance:
            break
    coefficients, harmonics, miss = best
    return _series(coefficients, period, harmonics), miss


def series_from_samples(positions, period: float, tolerance: float) -> tuple[FourierPath, float]:
    """The shortest series within ``tolerance`` of a closed curve sampled evenly over a lap.

    Fitted (FFT) to every other sample, judged on all of them.

    Parameters
    ----------
    positions : array_like
        (3, 2M) positions, m, at times k T / (2M), k = 0 … 2M - 1.
    period : float
        T, s.
    tolerance : float
        Largest allowed distance from the samples, m.

    Returns
    -------
    tuple
        The :class:`FourierPath` and its largest distance from the samples, m.
    """
    p = np.asarray(positions, dtype=float)
    samples = p.shape[1] // 2
    mean, a, b = half_spectrum(p)
    phase = 2 * np.pi * np.arange(2 * samples) / (2 * samples)
    series = np.repeat(mean[:, None], 2 * samples, axis=1)
    for harmonics in range(a.shape[1] + 1):
        miss = float(np.linalg.norm(series - p, axis=0).max())
        if miss <= tolerance or harmonics == a.shape[1]:
            coefficients = np.vstack([mean, a[:, :harmonics].T, b[:, :harmonics].T])
            return _series(coefficients, period, harmonics), miss
        k = harmonics + 1
        series = series + np.outer(a[:, harmonics], np.cos(k * phase)) + np.outer(b[:, harmonics], np.sin(k * phase))
    raise AssertionError("unreachable: the loop returns at the last harmonic")


def _rho(ns, x):
    """Smoothed truncated power x₊ = ½(x + √(x² + ε²))."""
    return 0.5 * (x + ns.sqrt(x * x + KNOT_SMOOTHING ** 2))


@dataclass(frozen=True)
class SplinePath:
    """The natural cubic spline through waypoints; straight lines at its end velocities beyond them.

    Parameters
    ----------
    knots : array_like
        (N,) strictly increasing times t_i, s, N >= 2.
    points : array_like
        (N, 3) positions, m.
    """

    knots: tuple
    points: tuple
    start: tuple = field(init=False)
    start_velocity: tuple = field(init=False)
    jumps: tuple = field(init=False, repr=False)  # c_i (N, 3): a sixth of the jump of p''' at t_i

    def __post_init__(self):
        t = np.asarray(self.knots, dtype=float)
        p = np.asarray(self.points, dtype=float)
        spline = CubicSpline(t, p, axis=0, bc_type="natural")
        second = spline(t, 2)
        gaps = np.diff(t)[:, None]
        slopes = np.diff(second, axis=0) / gaps  # p''' on each interval
        third = np.vstack([np.zeros((1, 3)), slopes, np.zeros((1, 3))])
        object.__setattr__(self, "knots", tuple(float(x) for x in t))
        object.__setattr__(self, "points", _as_tuples(p))
        object.__setattr__(self, "start", tuple(float(x) for x in p[0]))
        object.__setattr__(self, "start_velocity", tuple(float(x) for x in spline(t[0], 1)))
        object.__setattr__(self, "jumps", _as_tuples(np.diff(third, axis=0) / 6))

    @documented_as(DesiredPath.position)
    def position(self, ns, t) -> Vec:
        t0 = self.knots[0]
        axes = [p + v * (t - t0) for p, v in zip(self.start, self.start_velocity)]
        for ti, c in zip(self.knots, self.jumps):
            if not any(c):
                continue
            r = ns.named(_rho(ns, t - ti))
            cube = ns.named(r * r * r)
            axes = [p + ck * cube if ck else p for p, ck in zip(axes, c)]
        return tuple(axes)

    @documented_as(DesiredPath.velocity)
    def velocity(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        x = np.subtract.outer(t, np.array(self.knots))  # (..., N)
        root = np.sqrt(x * x + KNOT_SMOOTHING ** 2)
        rate = 3 * (0.5 * (x + root)) ** 2 * 0.5 * (1 + x / root)
        c = np.array(self.jumps)
        return np.array([v + (rate * c[:, i]).sum(axis=-1) for i, v in enumerate(self.start_velocity)])


_RANGES = {TIME_COLUMN: WAYPOINT_TIME, "n_m": COORDINATE, "e_m": COORDINATE}


def _cell(file: str, line: int, column: str, text: str) -> float:
    unit = column.rsplit("_", 1)[-1]
    try:
        value = float(text)
    except ValueError:
        raise ScenarioError(f"{file} line {line}: {statement(column, text, f'is not a number ({unit})')}") from None
    rule = _RANGES.get(column, ALTITUDE)
    if not rule.contains(-value if column == "d_m" else value):
        allowed = rule.allowed() if math.isfinite(value) else f"finite and {rule.allowed()}"
        problem = f"is out of range: must be {allowed}" if column != "d_m" else \
            f"is out of range: the altitude -d_m must be {allowed} (down is positive: above the ground, d_m < 0)"
        raise ScenarioError(f"{file} line {line}: {statement(column, text, problem, unit)}")
    return value


def read_waypoints(file: str | Path) -> tuple[np.ndarray | None, np.ndarray, list[int]]:
    """Read a waypoint CSV with header ``[time_s,] n_m, e_m, d_m`` (NED, SI; ``#`` comments).

    The file is read as every file is (:func:`gekko_tow.files.read_text`: a regular file of at
    most FILE_BYTES, UTF-8, a spreadsheet's byte-order mark accepted), and holds at most
    MAX_WAYPOINTS rows.

    Parameters
    ----------
    file : str or Path
        The CSV file.

    Returns
    -------
    tuple
        ``time_s`` (N,) or None when the file has no such column, positions (N, 3) m, and each
        waypoint's line number in the file.

    Raises
    ------
    ScenarioError
        One line naming the file, the line, the column and the value: unreadable, too large,
        unknown or missing columns, a row of the wrong length, too many rows, a non-number or a
        value out of range (a waypoint below the ground among them).
    """
    FilePath("a waypoint file").check("read_waypoints.file", file, ScenarioValueError)
    text = read_text(file, "waypoint", FILE_BYTES, lambda detail: ScenarioError(f"{file}: {detail}"))
    rows, reader = [], csv.reader(text.splitlines())
    try:
        for row in reader:
            if row and not row[0].lstrip().startswith("#"):
                rows.append((reader.line_num, row))
                if len(rows) > MAX_WAYPOINTS + 1:
                    raise ScenarioError(f"{file} line {reader.line_num}: more than {MAX_WAYPOINTS} waypoints, "
                                        f"the most a waypoint file may hold")
    except csv.Error as err:
        raise ScenarioError(f"{file} line {reader.line_num}: not a CSV row: {err}") from None
    if not rows:
        raise ScenarioError(f"{file}: empty waypoint file; expected a header "
                            f"{TIME_COLUMN}, {', '.join(COLUMNS)} (or without {TIME_COLUMN})")
    header = [h.strip() for h in rows[0][1]]
    allowed = (TIME_COLUMN, *COLUMNS)
    unknown = [h for h in header if h not in allowed]
    missing = [c for c in COLUMNS if c not in header]
    if unknown or missing or len(set(header)) != len(header):
        problem = (f"unknown column {statement('', unknown[0], '').strip(' =')}" if unknown else
                   f"missing column {missing[0]!r}" if missing else "a column appears twice")
        raise ScenarioError(f"{file} line {rows[0][0]}: header {' '.join(', '.join(header).split())[:60]}: "
                            f"{problem}; allowed columns: {', '.join(allowed)} ({TIME_COLUMN} optional)")
    values, lines = [], []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ScenarioError(f"{file} line {line}: {len(row)} values for the {len(header)} columns "
                                f"{', '.join(header)}")
        values.append({h: _cell(str(file), line, h, text.strip()) for h, text in zip(header, row)})
        lines.append(line)
    times = np.array([v[TIME_COLUMN] for v in values]) if TIME_COLUMN in header else None
    points = np.array([[v[c] for c in COLUMNS] for v in values]).reshape(-1, 3)
    return times, points, lines


@dataclass(frozen=True)
class WaypointPath(DelegatingPath):
    """A desired path through the waypoints of a CSV file (columns ``time_s, n_m, e_m, d_m``).

    Without a ``time_s`` column, ``ground_speed`` (m/s) gives the times: the first waypoint at
    t = 0, then the straight distance to each next one over the ground speed (the smooth
    path is a little longer than the chords, so it is flown a little faster).

    Open (``closed`` false): the natural cubic spline through every waypoint
    (:class:`SplinePath`), flown straight on before the first and after the last.
    Closed: the periodic Fourier series (:class:`FourierPath`) with the fewest harmonics
    that passes within ``tolerance`` m of every waypoint; the loop returns from the last
    waypoint to the first, and with a ``time_s`` column the last row must repeat the first
    position, its time closing the lap (period = last time - first time).
    ``fit_error_m`` is the largest miss at the waypoints.

    Parameters
    ----------
    file : str
        The CSV (see :func:`read_waypoints`).
    closed : bool
        A loop (periodic) rather than an open path.
    ground_speed : float, optional
        m/s, > 0: times the waypoints when the file has no ``time_s`` column.
    tolerance : float
        Largest allowed miss of a closed path's series at the waypoints, m.

    Raises
    ------
    ScenarioError
        One line naming the file and line: anything :func:`read_waypoints` rejects, times not
        strictly increasing, repeated consecutive positions, too few rows (2 open, 4 closed),
        a loop whose last row does not return, a span beyond WAYPOINT_SPAN, a series that misses by
        more than ``tolerance`` (with at most MAX_HARMONICS harmonics).
    """

    file: str = checked(Text())
    closed: bool = checked(Flag(), False)
    ground_speed: float | None = checked(OrNone(SPEED), None)
    tolerance: float = checked(FIT, FIT_TOLERANCE)
    _curve: FourierPath | SplinePath = field(init=False, repr=False, compare=False)
    _lines: tuple = field(init=False, repr=False, compare=False)
    _times: tuple = field(init=False, repr=False, compare=False)
    _points: tuple = field(init=False, repr=False, compare=False)
    fit_error_m: float = field(init=False, compare=False)

    def __post_init__(self):
        check_fields(self)
        name = self.file
        times, points, lines = read_waypoints(self.file)
        if times is not None and self.ground_speed is not None:
            raise ScenarioValueError("WaypointPath.ground_speed", self.ground_speed,
                                     f"is not wanted: {name} has a {TIME_COLUMN} column already; give one "
                                     f"or the other", "m/s")
        if times is None and self.ground_speed is None:
            raise ScenarioValueError("WaypointPath.ground_speed", None,
                                     f"is missing: {name} has no {TIME_COLUMN} column, so a ground speed "
                                     f"must time the waypoints")
        minimum = 4 if self.closed else 2  # a closed loop's last row may only repeat its first
        if len(points) < minimum:
            raise ScenarioError(f"{name}: {len(points)} waypoints are too few for an "
                                f"{'closed' if self.closed else 'open'} path; at least {minimum} rows")
        returns = bool(np.linalg.norm(points[-1] - points[0]) <= 1e-9 * (1 + np.abs(points).max()))
        if times is None:
            chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
            for k, gap in enumerate(chords):
                if gap == 0:
                    raise ScenarioError(f"{name} line {lines[k + 1]}: waypoint repeats line {lines[k]}'s "
                                        f"position {_shown(points[k])} m; consecutive waypoints must differ")
            times = np.concatenate([[0.0], np.cumsum(chords)]) / self.ground_speed
            if self.closed and not returns:
                times = np.append(times, times[-1] + np.linalg.norm(points[0] - points[-1]) / self.ground_speed)
                points, lines = np.vstack([points, points[:1]]), [*lines, lines[0]]
        else:
            for k in range(1, len(times)):
                if not times[k] > times[k - 1]:
                    what = "repeats" if times[k] == times[k - 1] else "is before"
                    raise ScenarioError(f"{name} line {lines[k]}: {TIME_COLUMN} = {float(times[k])!r} s {what} line "
                                        f"{lines[k - 1]}'s {float(times[k - 1])!r} s; times must increase strictly")
            if self.closed and not returns:
                raise ScenarioError(f"{name} line {lines[-1]}: a closed path's last row must return to the "
                                    f"first row's position {_shown(points[0])} m (its {TIME_COLUMN} closes "
                                    f"the lap), got {_shown(points[-1])} m")
        span = float(times[-1] - times[0])
        if not WAYPOINT_SPAN.contains(span):
            raise ScenarioError(f"{name} lines {lines[0]}-{lines[-1]}: " + statement(
                "the waypoints' span", span, f"is out of range: from the first to the last must be "
                                              f"{WAYPOINT_SPAN.allowed()}", "s"))
        if self.closed:
            period = float(times[-1] - times[0])
            curve, miss = fit_fourier(times[:-1], points[:-1], period, self.tolerance)
            if miss > self.tolerance:
                raise ScenarioError(
                    f"{name}: the closed path through {len(points) - 1} waypoints misses one by {miss:.3g} m "
                    f"with {curve.harmonics} harmonics (at most N//2 for N waypoints, and {MAX_HARMONICS}); allowed: "
                    f"tolerance = {self.tolerance:g} m — add waypoints or raise the tolerance")
        else:
            curve = SplinePath(times, points)
            miss = float(np.linalg.norm(sample(curve, times) - points.T, axis=0).max())
        object.__setattr__(self, "_curve", curve)
        object.__setattr__(self, "_lines", tuple(lines))
        object.__setattr__(self, "_times", tuple(float(t) for t in times))
        object.__setattr__(self, "_points", _as_tuples(points))
        object.__setattr__(self, "fit_error_m", miss)

    @property
    def period(self) -> float | None:
        """The lap time of a closed path (s); None for an open one."""
        return self._curve.period if self.closed else None

    @property
    def harmonics(self) -> int | None:
        """Harmonics of a closed path's series; None for an open one."""
        return self._curve.harmonics if self.closed else None

    def locate(self, t: float) -> str:
        """Where the path is at ``t``: the waypoint lines it runs between, named in error messages.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        str
            E.g. ``"between lines 3-4 of track.csv"``.
        """
        k = int(np.clip(np.searchsorted(self._times, t), 1, len(self._times) - 1))
        return f"between lines {self._lines[k - 1]}-{self._lines[k]} of {self.file}"


def waypoints_of(path) -> np.ndarray | None:
    """The waypoints a desired path was drawn through, for figures to mark them.

    Parameters
    ----------
    path : DesiredPath
        Any desired path.

    Returns
    -------
    numpy.ndarray or None
        (k, 3) NED positions, m: a :class:`WaypointPath`'s rows (a loop's return included), a
        :class:`SplinePath`'s knots (what a saved waypoint path reloads as); None for other paths.
    """
    if isinstance(path, WaypointPath):
        return np.array(path._points)
    if isinstance(path, SplinePath):
        return np.array(path.points)
    return None


def _shown(point) -> tuple:
    return tuple(float(x) for x in point)
