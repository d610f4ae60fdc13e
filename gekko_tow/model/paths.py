"""Desired drogue paths: time → position, written once over a math namespace.

``position(ns, t)`` serves numpy (``t`` an array) and GEKKO (``t`` a time
state with ṫ = 1, so the reference is exact at every collocation node — a
Param would hold the previous time point's value at internal nodes).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from scipy.integrate import quad, solve_ivp

from ..checks import (
    ALTITUDE,
    ANGLE,
    HORIZON,
    PLACE,
    RADIUS,
    SPEED,
    WIND,
    WIND_MARGIN,
    Flag,
    OrNone,
    check_fields,
    checked,
    typed_arguments,
)
from ..errors import ScenarioValueError
from .mathns import NUMPY, Vec
from .series import half_spectrum

THETA_TOLERANCE = 1e-7  # rad: the Fourier series of θ(t) matches the integrated eq. 22 this closely,
SPEED_TOLERANCE = 1e-6  # m/s: and r·θ̇ of the series matches eq. 22 this closely
SWITCH_WIDTH = 1e-3     # s: width δ of the tanh switch that joins the pieces of a transition path


@runtime_checkable
class DesiredPath(Protocol):
    """What the optimiser and the guesses need of a desired drogue path; any class with these
    two methods will do (the shipped ones are the circles and transitions below, the patterns
    of :mod:`gekko_tow.model.patterns` and the waypoint paths of :mod:`gekko_tow.model.fitted`).

    ``position`` is written once over the math namespace: only arithmetic and
    ``ns.sin/cos/tanh/sqrt`` (``ns.named`` for shared sub-expressions), no ``if`` on ``t``, and
    defined for every t, before 0 too (a free initial state's lead-in).  Two optional
    attributes: ``period`` (s; None for an open path) sets the default lead-in, and ``locate(t)``
    names where the path is at t when it asks more than the limits allow
    (:mod:`gekko_tow.model.demands`).
    """

    def position(self, ns, t) -> Vec:
        """Desired drogue position at ``t``, written once for numpy and GEKKO.

        Parameters
        ----------
        ns : NumpyMath, or a back end's namespace (GekkoMath, CasadiMath)
            The math namespace (:mod:`gekko_tow.model.mathns`).
        t : float, numpy.ndarray or GEKKO variable
            Time, s; in GEKKO the clock state (ṫ = 1), so the reference is exact at every node.

        Returns
        -------
        tuple
            (north, east, down), m: floats, arrays of ``t``'s shape, or GEKKO expressions.
        """

    def velocity(self, t) -> np.ndarray:
        """Desired drogue (inertial) velocity at ``t``, the derivative of ``position`` (exactly, unless the
        class says otherwise).

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        numpy.ndarray
            (3,) + ``t``'s shape, m/s, NED.
        """


def documented_as(original):
    """Decorator giving a method the docstring of the method it implements again (one of
    :class:`DesiredPath`'s, a circle's ``theta``), so each docstring is written once.

    Parameters
    ----------
    original : function
        The method whose docstring is shared, e.g. ``DesiredPath.position``.

    Returns
    -------
    function
        The decorator: it sets the method's ``__doc__`` and returns the method.
    """
    def document(method):
        method.__doc__ = original.__doc__
        return method
    return document


class DelegatingPath:
    """A desired path flown along the curve it holds in ``_curve`` (a transition's joined pieces,
    a pattern's or a waypoint file's fitted series): position and velocity are the curve's."""

    @documented_as(DesiredPath.position)
    def position(self, ns, t) -> Vec:
        return self._curve.position(ns, t)

    @documented_as(DesiredPath.velocity)
    def velocity(self, t) -> np.ndarray:
        return self._curve.velocity(t)


def check_wind_margin(circle, speed: str) -> None:
    """A circle flown at constant airspeed (its field ``speed``) must beat ``circle.wind`` by WIND_MARGIN."""
    airspeed, magnitude = getattr(circle, speed), float(np.linalg.norm(circle.wind))
    if not magnitude <= WIND_MARGIN * airspeed:
        raise ScenarioValueError(
            f"{type(circle).__name__}.{speed}", airspeed,
            f"does not beat wind = {list(circle.wind)} m/s (|w| = {magnitude:.4g} m/s, w_d included) by the "
            f"margin a constant-airspeed circle needs: |w| must be at most {WIND_MARGIN:g} x {speed} = "
            f"{WIND_MARGIN * airspeed:.4g} m/s", "m/s")


class _Circle:
    """The circle of eqs. 18-19 about ``center_ne``, level at p_d = -h0, at the phase θ(t) of
    ``_theta(ns, t)``, travelled at the ground speed ``_speed(θ)`` = r θ̇ (m/s)."""

    _named_theta = False  # θ(t) is a GEKKO Intermediate in ``position`` (worth it for a long series)

    def theta(self, t):
        """Phase on the circle, rad from North.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        float or numpy.ndarray
            θ(t), of ``t``'s shape.
        """
        return self._theta(NUMPY, np.asarray(t, dtype=float))

    @documented_as(DesiredPath.position)
    def position(self, ns, t) -> Vec:
        theta = self._theta(ns, t)
        if self._named_theta:
            theta = ns.named(theta)
        return (self.center_ne[0] + self.radius * ns.cos(theta),  # eq. 18
                self.center_ne[1] + self.radius * ns.sin(theta),  # eq. 19
                -self.altitude + 0 * t)

    @documented_as(DesiredPath.velocity)
    def velocity(self, t) -> np.ndarray:
        theta = self.theta(t)
        v = self._speed(theta)
        return np.array([-v * np.sin(theta), v * np.cos(theta), np.zeros_like(theta)])


@dataclass(frozen=True)
class ConstantGroundSpeedCircle(_Circle):
    """Eqs. 18-20: p_n = c_n + r cos θ, p_e = c_e + r sin θ, p_d = -h0, θ = θ0 + v_g t / r.

    Clockwise seen from above (θ from North towards East) unless ``clockwise`` is False.

    Parameters
    ----------
    radius : float
        r, m, > 0.
    ground_speed : float
        v_g, m/s, > 0.
    altitude : float
        h0, m (the path is level at p_d = −h0).
    center_ne : tuple of float
        (c_n, c_e), m.
    theta0 : float
        θ at t = 0, rad.
    clockwise : bool
        Direction of travel seen from above.

    Raises
    ------
    ScenarioError
        For a non-positive radius or speed, or a non-finite altitude.
    """

    radius: float = checked(RADIUS)
    ground_speed: float = checked(SPEED)
    altitude: float = checked(ALTITUDE)
    center_ne: tuple = checked(PLACE, (0.0, 0.0))
    theta0: float = checked(ANGLE, 0.0)
    clockwise: bool = checked(Flag(), True)

    def __post_init__(self):
        check_fields(self)

    @property
    def rate(self) -> float:
        """θ̇, rad/s (negative anticlockwise)."""
        return (1.0 if self.clockwise else -1.0) * self.ground_speed / self.radius

    @property
    def period(self) -> float:
        """Time for one lap, s."""
        return 2 * np.pi * self.radius / self.ground_speed

    def _theta(self, ns, t):
        return self.theta0 + self.rate * t

    def _speed(self, theta):
        return self.radius * self.rate


@dataclass(frozen=True)
class ConstantAirspeedCircle(_Circle):
    """Eqs. 21-23: the circle of eqs. 18-19 flown at drogue airspeed v_a in a constant wind.

    θ̇(θ) of eq. 22 has no elementary inverse, yet ``position`` must be written
    with sin/cos only, so θ(t) is stored as a Fourier series fitted to eq. 22
    integrated over one period T_p (eq. 23):
    θ(t) = θ0 + σ Ω t + a_0 + Σ_k (a_k cos kΩt + b_k sin kΩt), Ω = 2π / T_p, σ = ±1
    (clockwise: +1).  The series keeps the fewest terms (``terms``) that match
    the integration to ``THETA_TOLERANCE`` in θ and ``SPEED_TOLERANCE`` in r θ̇
    everywhere, so the airspeed GEKKO sees in ``position`` is v_a too.  For
    r = 100 m, v_a = 12 m/s: 14 terms in a 5 m/s wind, 49 in 10 m/s (θ alone
    would need 12 and 41); terms grow like 1/(1 - ‖w‖/v_a).  ``period`` (T_p, s) is
    computed on construction.  ``velocity`` is r θ̇ (-sin θ, cos θ) with θ̇ of eq. 22 at the series'
    θ, so ‖ṗ - w‖ = v_a exactly (eq. 21); it differs from d/dt ``position`` by at most SPEED_TOLERANCE.

    Parameters
    ----------
    radius : float
        r, m, > 0.
    airspeed : float
        v_a, the drogue's airspeed, m/s; must exceed ‖w‖.
    altitude : float
        h0, m.
    wind : tuple of float
        w (north, east, down), m/s.
    center_ne : tuple of float
        (c_n, c_e), m.
    theta0 : float
        θ at t = 0, rad.
    clockwise : bool
        Direction of travel seen from above.

    Raises
    ------
    ScenarioError
        For bad geometry, a wind the airspeed cannot overcome, or one so close to it that θ(t)
        needs more than 16 384 harmonics.
    """

    radius: float = checked(RADIUS)
    airspeed: float = checked(SPEED)
    altitude: float = checked(ALTITUDE)
    wind: tuple = checked(WIND)
    center_ne: tuple = checked(PLACE, (0.0, 0.0))
    theta0: float = checked(ANGLE, 0.0)
    clockwise: bool = checked(Flag(), True)
    period: float = field(init=False)
    _series: tuple = field(init=False, repr=False, compare=False)
    _named_theta = True

    def __post_init__(self):
        check_fields(self)
        # With ‖w‖ >= v_a the root of eq. 22 turns negative (or θ̇ reaches 0) where the path runs
        # across or against the wind; WIND_MARGIN keeps θ(t)'s series short (checked before it is fitted).
        check_wind_margin(self, "airspeed")
        period = quad(lambda th: 1.0 / abs(self._rate(th)), 0.0, 2 * np.pi, epsabs=0.0, epsrel=1e-13,
                      limit=500)[0]  # eq. 23
        object.__setattr__(self, "period", float(period))
        object.__setattr__(self, "_series", self._fit_series())

    @property
    def _sense(self) -> float:
        return 1.0 if self.clockwise else -1.0

    def _rate(self, theta):
        """θ̇(θ), eq. 22; with σ = -1 the same root for travel direction σ(-sin θ, cos θ)."""
        wn, we, wd = self.wind
        u = self._sense * (we * np.cos(theta) - wn * np.sin(theta))  # wind along the travel direction
        return self._sense * (u + np.sqrt(u * u - (wn ** 2 + we ** 2 + wd ** 2 - self.airspeed ** 2))) / self.radius

    def _fit_series(self) -> tuple:
        """(a_0, a_k, b_k) from FFT of eq. 22 integrated by DOP853, enough samples to resolve it."""
        omega = 2 * np.pi / self.period
        samples = 256
        while True:
            t = np.arange(2 * samples) * self.period / (2 * samples)
            sol = solve_ivp(lambda _, th: self._rate(th), (0.0, self.period), [self.theta0],
                            method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
            residual = sol.y[0] - self.theta0 - self._sense * omega * t
            a0, a, b = half_spectrum(residual)  # fitted to every other point: the rest judge it
            # Resolved when the upper half of the spectrum is down at the integration's noise:
            # the harmonics beyond it, which alias into the kept ones, are smaller still.
            if np.hypot(a, b)[samples // 4:].max() < 1e-4 * THETA_TOLERANCE:
                break
            samples *= 2
        phases = omega * t
        series = np.full_like(t, a0)
        rate_error = self._sense * omega - self._rate(sol.y[0])  # d/dt of series - residual
        for terms in range(len(a) + 1):
            if (np.max(np.abs(series - residual)) <= THETA_TOLERANCE
                    and self.radius * np.max(np.abs(rate_error)) <= SPEED_TOLERANCE):
                return float(a0), a[:terms], b[:terms]
            k = terms + 1
            series += a[terms] * np.cos(k * phases) + b[terms] * np.sin(k * phases)
            rate_error += k * omega * (b[terms] * np.cos(k * phases) - a[terms] * np.sin(k * phases))
        raise AssertionError("unreachable: the resolved spectrum's tail is below the tolerance")

    @property
    def terms(self) -> int:
        """Number of harmonics kept in θ(t)."""
        return len(self._series[1])

    def _theta(self, ns, t):
        a0, a, b = self._series
        omega = 2 * np.pi / self.period
        theta = self.theta0 + a0 + self._sense * omega * t
        for k, (ak, bk) in enumerate(zip(a, b), start=1):
            theta = theta + float(ak) * ns.cos(k * omega * t) + float(bk) * ns.sin(k * omega * t)
        return theta

    def _speed(self, theta):
        """r θ̇(θ) with θ̇ of eq. 22 at the series' θ, so ‖ṗ - w‖ = v_a exactly (eq. 21)."""
        return self.radius * self._rate(theta)


def _switch(ns, t, t_switch):
    """s(t) = ½(1 + tanh((t - t_switch)/δ)): 0 before the switch, 1 after, to rounding beyond ~20δ."""
    return 0.5 * (1 + ns.tanh((t - t_switch) / SWITCH_WIDTH))


def _switch_rate(t, t_switch):
    return (1 - np.tanh((t - t_switch) / SWITCH_WIDTH) ** 2) / (2 * SWITCH_WIDTH)


@dataclass(frozen=True)
class _Joined:
    """A level straight line and a clockwise circle that touch at ``t_switch`` in position
    and velocity, flown at ground speed v_g, joined as p = p_1 + s (p_2 - p_1).

    Both pieces are smooth functions of all t, so the join is exact to rounding
    away from the switch and within ~v_g² δ² / r of either piece at it.
    """

    radius: float
    ground_speed: float
    altitude: float
    t_switch: float
    center_ne: tuple
    joint_theta: float          # θ where the pieces touch
    line_first: bool

    def theta(self, t):
        """Circle phase, from North, clockwise: θ(t_switch) = joint_theta."""
        return self.joint_theta + self.ground_speed * (t - self.t_switch) / self.radius

    def _pieces(self, ns, t):
        r, v, th = self.radius, self.ground_speed, self.theta(t)
        cn, ce = self.center_ne
        sj, cj = np.sin(self.joint_theta), np.cos(self.joint_theta)
        line = (cn + r * cj - v * sj * (t - self.t_switch), ce + r * sj + v * cj * (t - self.t_switch))
        circle = (cn + r * ns.cos(th), ce + r * ns.sin(th))
        return (line, circle) if self.line_first else (circle, line)

    def position(self, ns, t) -> Vec:
        first, second = self._pieces(ns, t)
        s = ns.named(_switch(ns, t, self.t_switch))
        return (first[0] + s * (second[0] - first[0]), first[1] + s * (second[1] - first[1]),
                -self.altitude + 0 * t)

    def velocity(self, t) -> np.ndarray:
        """Exact derivative of ``position``: v_1 + s (v_2 - v_1) + ṡ (p_2 - p_1)."""
        t = np.asarray(t, dtype=float)
        v, th, sj, cj = self.ground_speed, self.theta(t), np.sin(self.joint_theta), np.cos(self.joint_theta)
        line, circle = np.array([-v * sj, v * cj]), np.array([-v * np.sin(th), v * np.cos(th)])
        line = np.broadcast_to(line.reshape((2,) + (1,) * t.ndim), circle.shape)
        (v1, v2) = (line, circle) if self.line_first else (circle, line)
        p1, p2 = (np.array(p) for p in self._pieces(NUMPY, t))
        s = _switch(NUMPY, t, self.t_switch)
        horizontal = v1 + s * (v2 - v1) + _switch_rate(t, self.t_switch) * (p2 - p1)
        return np.concatenate([horizontal, np.zeros((1,) + t.shape)])


class _JoinedPath(DelegatingPath):
    """A transition path: a straight piece and a circle joined by :class:`_Joined` (``theta``, the
    phase on the circle, is meaningful while on it)."""

    @documented_as(_Circle.theta)
    def theta(self, t):
        return self._curve.theta(t)


@dataclass(frozen=True)
class StraightToOrbit(_JoinedPath):
    """Section V.C "tow-in": straight and level due south at v_g until t_a, then the
    clockwise circle of ``radius`` entered at its east point.

    As printed (start (0, r)): p_n = -v_g t, p_e = r for t <= t_a; then the circle
    centred at (-v_g t_a, 0) with θ(t) = π/2 + v_g (t - t_a)/r — the reading that
    joins the pieces in position and velocity (the printed θ = v_g t/r jumps).
    ``start_ne`` (default (0, radius)) moves the whole manoeuvre.

    Parameters
    ----------
    radius : float
        r, m, > 0.
    ground_speed : float
        v_g, m/s, > 0.
    altitude : float
        h0, m.
    t_a : float
        When the straight piece ends and the circle begins, s, > 0.
    start_ne : tuple of float or None
        Where the drogue starts (north, east), m; ``None`` for (0, r).
    """

    radius: float = checked(RADIUS, 100.0)
    ground_speed: float = checked(SPEED, 12.0)
    altitude: float = checked(ALTITUDE, 100.0)
    t_a: float = checked(HORIZON, 20.0)
    start_ne: tuple | None = checked(OrNone(PLACE), None)
    _curve: _Joined = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        check_fields(self)
        if self.start_ne is None:
            object.__setattr__(self, "start_ne", (0.0, self.radius))
        start = self.start_ne
        center = (start[0] - self.ground_speed * self.t_a, start[1] - self.radius)
        object.__setattr__(self, "_curve", _Joined(self.radius, self.ground_speed, self.altitude,
                                                   self.t_a, center, np.pi / 2, True))

    @property
    def center_ne(self) -> tuple:
        """Centre of the circle (north, east), m."""
        return self._curve.center_ne


@dataclass(frozen=True)
class OrbitToStraight(_JoinedPath):
    """"Tow-out", the reverse of :class:`StraightToOrbit` (mentioned in Section V.C, not shown):
    the clockwise circle at v_g until t_b, then straight and level along the tangent.

    θ(t) = exit_theta + v_g (t - t_b)/r.  The defaults mirror the paper's tow-in
    over its 80 s horizon: 60 s on the r = 100 m circle about the origin, leaving
    at the east point (exit_theta = π/2, heading due south), then 20 s straight.

    Parameters
    ----------
    radius : float
        r, m, > 0.
    ground_speed : float
        v_g, m/s, > 0.
    altitude : float
        h0, m.
    t_b : float
        When the circle is left, s, > 0.
    center_ne : tuple of float
        Centre of the circle (north, east), m.
    exit_theta : float
        θ at which the path leaves the circle, rad.
    """

    radius: float = checked(RADIUS, 100.0)
    ground_speed: float = checked(SPEED, 12.0)
    altitude: float = checked(ALTITUDE, 100.0)
    t_b: float = checked(HORIZON, 60.0)
    center_ne: tuple = checked(PLACE, (0.0, 0.0))
    exit_theta: float = checked(ANGLE, np.pi / 2)
    _curve: _Joined = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        check_fields(self)
        object.__setattr__(self, "_curve", _Joined(self.radius, self.ground_speed, self.altitude,
                                                   self.t_b, self.center_ne, self.exit_theta, False))


@typed_arguments
def sample(path: DesiredPath, t) -> np.ndarray:
    """A path's desired positions at times ``t``, evaluated with numpy.

    Parameters
    ----------
    path : DesiredPath
        Any desired path.
    t : float or array_like
        Times, s.

    Returns
    -------
    numpy.ndarray
        (3,) + ``t``'s shape, m, NED (constant components broadcast).
    """
    t = np.asarray(t, dtype=float)
    return np.array([np.broadcast_to(c, t.shape) for c in path.position(NUMPY, t)], dtype=float)
