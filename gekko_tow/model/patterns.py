"""Shipped closed patterns beyond the paper's circles, flown level at constant ground speed:
a racetrack and a figure-eight.

Each is built exactly (the racetrack from its curvature along the arc length, the
figure-eight from a lemniscate of Gerono re-timed to constant speed), sampled over one lap,
and stored as the shortest :class:`~gekko_tow.model.fitted.FourierPath` within
``PATTERN_TOLERANCE`` of it — smooth, periodic and free of piecewise logic for GEKKO.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import quad, solve_ivp

from ..checks import ALTITUDE, ANGLE, PLACE, RADIUS, SIZE, SPEED, STRAIGHT, Flag, OrNone, check_fields, checked
from ..errors import ScenarioValueError
from .fitted import FourierPath, series_from_samples
from .paths import DelegatingPath

PATTERN_TOLERANCE = 1e-3  # m: largest distance of a pattern's series from the exact pattern
_SAMPLES = 4096           # per lap: the series is fitted to half of them and judged on all


def _smoothstep(u):
    """0 → 1 on u ∈ [0, 1] with zero slope and curvature at both ends (quintic)."""
    return u ** 3 * (10 - 15 * u + 6 * u ** 2)


def _placed(local: np.ndarray, heading: float, center: tuple, altitude: float, mirror: bool) -> np.ndarray:
    """Local (x, y) (2, M) → NED positions (3, M), level at ``altitude``: x along ``heading``
    (rad from north), y 90° clockwise of it seen from above — so a curve turning from x towards
    y turns clockwise — or anticlockwise when ``mirror``; the origin on ``center``."""
    x, y = local[0], -local[1] if mirror else local[1]
    c, s = math.cos(heading), math.sin(heading)
    north = center[0] + c * x - s * y
    east = center[1] + s * x + c * y
    return np.vstack([north, east, np.full_like(north, -altitude)])


class _Pattern(DelegatingPath):
    """A pattern flown along the shortest series within PATTERN_TOLERANCE of its exact shape."""

    @property
    def harmonics(self) -> int:
        """Number of harmonics of the fitted series."""
        return self._curve.harmonics

    def _fit(self, positions: np.ndarray, period: float) -> None:
        """Fit the series to one lap's ``positions`` (3, 2M), sampled evenly over ``period`` (s)."""
        series, miss = series_from_samples(positions, period, PATTERN_TOLERANCE)
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "_curve", series)
        object.__setattr__(self, "fit_error_m", miss)


@dataclass(frozen=True)
class Racetrack(_Pattern):
    """Two straights of ``straight_length`` joined by two turns, flown at ``ground_speed``.

    The turns are half circles of ``radius`` eased in and out: over ``transition_length`` of
    arc at each end of a turn the curvature rises from 0 to 1/radius along a quintic
    smoothstep, so curvature and its rate are continuous (a plain straight-to-half-circle
    join would jump the curvature, and the required bank, at once).  Each turn still turns
    by exactly π, so the straights are parallel; they are ``width`` apart (2 radius with no
    transition, a little more with one).  ``transition_length = 0`` gives the plain half
    circles with their curvature jump.  ``heading`` is the direction of the first straight
    (rad from north); t = 0 is the middle of that straight; ``clockwise`` as seen from above.

    Parameters
    ----------
    radius : float
        Radius of the turns' circular arcs, m, > 0.
    straight_length : float
        m, >= 0.
    ground_speed : float
        m/s, > 0.
    altitude : float
        m (level at down = -altitude).
    transition_length : float, optional
        Arc length of each easing, m, in [0, π radius]; default π radius / 4.
    center_ne : tuple of float
        Centre (north, east), m.
    heading : float
        Direction of the first straight, rad from north.
    clockwise : bool
        Direction of travel seen from above.

    Raises
    ------
    ScenarioError
        For any value outside its range (:mod:`gekko_tow.checks`); transition_length at most
        π radius.
    """

    radius: float = checked(RADIUS)
    straight_length: float = checked(STRAIGHT)
    ground_speed: float = checked(SPEED)
    altitude: float = checked(ALTITUDE)
    transition_length: float | None = checked(OrNone(STRAIGHT), None)
    center_ne: tuple = checked(PLACE, (0.0, 0.0))
    heading: float = checked(ANGLE, 0.0)
    clockwise: bool = checked(Flag(), True)
    period: float = field(init=False)
    width: float = field(init=False)
    fit_error_m: float = field(init=False, compare=False)
    _curve: FourierPath = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        check_fields(self)
        r, speed = self.radius, self.ground_speed
        ease = r * math.pi / 4 if self.transition_length is None else self.transition_length
        if not ease <= math.pi * r:
            raise ScenarioValueError("Racetrack.transition_length", ease,
                                     f"is out of range: must be at most π × radius = {math.pi * r:.6g} m "
                                     f"(radius = {r:g} m)", "m")
        object.__setattr__(self, "transition_length", float(ease))
        arc = math.pi * r - ease  # each easing turns by ease/(2r): 2·ease/(2r) + arc/r = π
        half = self.straight_length / 2
        # curvature pieces along the arc length, (length, κ(u) for u ∈ [0, 1])
        turn = [(ease, lambda u: _smoothstep(u) / r), (arc, lambda u: 1 / r + 0 * u),
                (ease, lambda u: _smoothstep(1 - u) / r)]
        straight = lambda length: [(length, lambda u: 0 * u)]
        pieces = [p for p in straight(half) + turn + straight(2 * half) + turn + straight(half) if p[0] > 0]
        lap = sum(length for length, _ in pieces)
        s = np.arange(2 * _SAMPLES) * lap / (2 * _SAMPLES)
        local = _integrate_curvature(pieces, s)
        width = float(local[1, np.argmin(np.abs(s - lap / 2))])  # across from t = 0, half a lap on
        local[1] -= width / 2
        object.__setattr__(self, "width", width)
        self._fit(_placed(local, self.heading, self.center_ne, self.altitude, not self.clockwise), lap / speed)


def _integrate_curvature(pieces: list, s: np.ndarray) -> np.ndarray:
    """(x, y) (2, M) at arc lengths ``s`` of the curve from the origin heading along +x whose
    curvature (positive: turning towards +y) is given piece by piece."""
    out = np.empty((2, len(s)))
    state, start = np.zeros(3), 0.0  # x, y, heading
    for length, kappa in pieces:
        end = start + length
        inside = (s >= start) & (s < end)
        sol = solve_ivp(lambda a, z, start=start, length=length, kappa=kappa:
                        [math.cos(z[2]), math.sin(z[2]), kappa((a - start) / length)],
                        (start, end), state, method="DOP853", rtol=1e-12, atol=1e-12,
                        t_eval=np.append(s[inside], end), max_step=length / 8)
        out[:, inside] = sol.y[:2, :-1]
        state, start = sol.y[:, -1], end
    return out


@dataclass(frozen=True)
class FigureEight(_Pattern):
    """A figure-eight ``length`` m tip to tip and ``width`` m across its lobes, flown at
    ``ground_speed``: the lemniscate of Gerono x = (length/2) sin φ, y = (width/2) sin 2φ,
    re-timed so the drogue moves at constant speed (an analytic curve: no curvature jumps).

    The long axis points ``heading`` rad from north; t = 0 is at the crossing, heading into
    the lobe ahead along that axis, which is flown clockwise seen from above (the other
    anticlockwise) — or the mirror image when ``clockwise`` is false.  The tightest turn,
    ``min_turn_radius``, is on the lobes' sides, not at the tips: 42 m for 400 × 200 m,
    97 m for 800 × 300 m (the tips alone would give 2 width² / length).

    Parameters
    ----------
    length, width : float
        m, > 0.
    ground_speed : float
        m/s, > 0.
    altitude : float
        m (level at down = -altitude).
    center_ne : tuple of float
        The crossing (north, east), m.
    heading : float
        Direction of the long axis, rad from north.
    clockwise : bool
        Sense of the first lobe seen from above.

    Raises
    ------
    ScenarioError
        For any value outside its range.
    """

    length: float = checked(SIZE)
    width: float = checked(SIZE)
    ground_speed: float = checked(SPEED)
    altitude: float = checked(ALTITUDE)
    center_ne: tuple = checked(PLACE, (0.0, 0.0))
    heading: float = checked(ANGLE, 0.0)
    clockwise: bool = checked(Flag(), True)
    period: float = field(init=False)
    min_turn_radius: float = field(init=False)
    fit_error_m: float = field(init=False, compare=False)
    _curve: FourierPath = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        check_fields(self)
        a, b, speed = self.length / 2, self.width / 2, self.ground_speed
        rate = lambda phi: math.hypot(a * math.cos(phi), 2 * b * math.cos(2 * phi))  # |dr/dφ|
        lap = quad(rate, 0.0, 2 * math.pi, epsabs=0.0, epsrel=1e-13, limit=500)[0]
        period = lap / speed
        t = np.arange(2 * _SAMPLES) * period / (2 * _SAMPLES)
        phi = solve_ivp(lambda _, p: [speed / rate(p[0])], (0.0, period), [0.0], method="DOP853",
                        rtol=1e-12, atol=1e-12, t_eval=t).y[0]
        local = np.vstack([a * np.sin(phi), b * np.sin(2 * phi)])
        x1, y1, x2, y2 = a * np.cos(phi), 2 * b * np.cos(2 * phi), -a * np.sin(phi), -4 * b * np.sin(2 * phi)
        curvature = np.abs(x1 * y2 - y1 * x2) / np.hypot(x1, y1) ** 3
        object.__setattr__(self, "min_turn_radius", float(1 / curvature.max()))
        # Gerono's first lobe (x > 0) turns from y towards -x: anticlockwise unless mirrored.
        self._fit(_placed(local, self.heading, self.center_ne, self.altitude, self.clockwise), period)
