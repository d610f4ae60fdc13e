"""Prescribed mothership trajectories that drive a forward simulation.

A trajectory gives the mothership's position and *inertial* velocity at any
time (vectorised over an array of times), plus its acceleration.  The air-
relative velocity of the paper's eqs. 11-12 is ``velocity - wind``.
"""
from __future__ import annotations

import math
from bisect import bisect_left, bisect_right
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import BPoly

from ..checks import ALTITUDE, ANGLE, PLACE, RADIUS, SPEED, WIND, Choice, Flag, Real, Vector, check_fields, checked
from ..errors import ScenarioValueError
from .paths import check_wind_margin

_VECTOR = Vector(3, Real(), "(north, east, down)")

LOITER_THETA_TOLERANCE = 1e-10  # rad: the loiter's θ(t) spline against the integrated θ̇ (2e-8 m at 150 m)


def as_vector(name: str, value) -> np.ndarray:
    """``value`` as a finite 3-vector (north, east, down), or a ScenarioError naming ``name``."""
    return np.array(_VECTOR.check(name, value, ScenarioValueError))


def _array(name: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None: any length), or a ScenarioError naming ``name``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is None or arr.ndim != len(shape) or any(n is not None and n != k for n, k in zip(shape, arr.shape)):
        wanted = "1-D" if shape == (None,) else " x ".join(map(str, shape))
        raise ScenarioValueError(name, value, f"is not a {wanted} array of numbers")
    if not np.all(np.isfinite(arr)):
        raise ScenarioValueError(name, value, "is out of range: every entry must be finite")
    return arr


@dataclass(frozen=True)
class LoiterCircle:
    """Level circle fixed to the ground, flown at constant airspeed or ground speed.

    θ is measured from North; ``clockwise`` (seen from above) means θ grows.
    ``speed_reference="air"`` holds ‖Rθ̇ t̂ - w‖ = V: with u = w·t̂ along the
    direction of travel, R|θ̇| = u + sqrt(u² - ‖w‖² + V²) (the mothership
    analogue of eq. 22).  ``"ground"`` holds R|θ̇| = V.  The lap time is
    integrated once, on construction, and stored as ``period`` (s).

    Parameters
    ----------
    center_ne : tuple of float
        Centre (north, east), m.
    radius : float
        R, m, > 0.
    altitude : float
        Altitude (−down), m.
    speed : float
        V, m/s, > 0: the airspeed (beating the wind) or the ground speed.
    wind : array_like
        Wind (north, east, down), m/s.
    speed_reference : {"air", "ground"}
        Which speed is held constant.
    clockwise : bool
        Seen from above.
    theta0 : float
        θ at t = 0, rad.

    Raises
    ------
    ScenarioError
        For a non-positive radius or speed, or an airspeed that cannot beat the wind.
    """

    center_ne: tuple = checked(PLACE)
    radius: float = checked(RADIUS)
    altitude: float = checked(ALTITUDE)
    speed: float = checked(SPEED)
    wind: np.ndarray = checked(WIND)
    speed_reference: str = checked(Choice(("air", "ground")), "air")
    clockwise: bool = checked(Flag(), True)
    theta0: float = checked(ANGLE, 0.0)
    period: float = field(init=False)
    _theta: object = field(init=False, repr=False)

    def __post_init__(self):
        check_fields(self)
        if self.speed_reference == "air":
            check_wind_margin(self, "speed")
        object.__setattr__(self, "wind", np.array(self.wind))
        wind = self.wind
        object.__setattr__(self, "_wind_terms", (float(wind[0]), float(wind[1]), float(wind @ wind)))  # for _rate
        sense = self._sense
        hit = lambda t, th: sense * (th[0] - self.theta0) - 2 * np.pi
        hit.terminal = True
        sol = solve_ivp(lambda t, th: self._rate(th)[0], (0.0, 1e6), [self.theta0],
                        method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True, events=hit)
        period = float(sol.t_events[0][0])
        object.__setattr__(self, "period", period)
        # θ over one lap as a cubic Hermite spline through θ and the exact θ̇ (cheap to evaluate,
        # for the integrator's one-time-at-a-time calls), refined until it matches the dense output.
        for knots in 2 ** np.arange(7, 16):
            t = np.linspace(0.0, period, knots + 1)
            theta = sol.sol(t)[0]
            object.__setattr__(self, "_theta", (period / knots, theta, self._rate(theta)[0]))
            mid = (t[:-1] + t[1:]) / 2
            if np.max(np.abs(self._lap_theta(mid) - sol.sol(mid)[0])) < LOITER_THETA_TOLERANCE:
                break
        object.__setattr__(self, "_theta_lists", (self._theta[0], *(a.tolist() for a in self._theta[1:])))

    @property
    def _sense(self) -> float:
        return 1.0 if self.clockwise else -1.0

    def _rate(self, theta, m=np):
        """θ̇ and dθ̇/dθ; ``m`` is numpy for arrays, :mod:`math` for one float (the same lines, several
        times faster on a scalar: the integrator's call)."""
        sense = self._sense
        if self.speed_reference == "ground":
            rate = sense * self.speed / self.radius
            return (rate, 0.0) if m is math else (np.full_like(theta, rate), np.zeros_like(theta))
        north, east, squared = self._wind_terms
        s, c = m.sin(theta), m.cos(theta)
        u = sense * (-north * s + east * c)
        root = m.sqrt(u * u - squared + self.speed ** 2)
        du = sense * (-north * c - east * s)
        rate = sense * (u + root) / self.radius
        return rate, sense * du * (1 + u / root) / self.radius

    def _lap_theta(self, phase, m=np):
        """θ at ``phase`` ∈ [0, period] (float or array) from the Hermite spline."""
        h, theta, rate = self._theta if m is np else self._theta_lists
        k = min(int(phase / h), len(theta) - 2) if m is math else \
            np.minimum((np.asarray(phase) / h).astype(int), theta.size - 2)
        x = phase / h - k
        y = 1 - x  # y * y, not y ** 2: numpy squares an array as y * y, Python's pow may round otherwise
        return ((1 + 2 * x) * (y * y) * theta[k] + x * x * (3 - 2 * x) * theta[k + 1]
                + h * x * y * (y * rate[k] - x * rate[k + 1]))

    def theta(self, t):
        """The phase θ(t) on the circle, continued over whole laps.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        numpy.ndarray
            θ, rad, from North, of ``t``'s shape.
        """
        m = math if np.ndim(t) == 0 else np
        laps, phase = divmod(float(t), self.period) if m is math else np.divmod(t, self.period)
        return self._lap_theta(phase, m) + self._sense * 2 * np.pi * laps

    def state(self, t):
        """Position and inertial velocity on the circle.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        position, velocity : numpy.ndarray
            Position (m) and *inertial* velocity (m/s), each (3,) + ``t``'s shape, NED.
        """
        m = math if np.ndim(t) == 0 else np
        th = self.theta(t)
        rate, _ = self._rate(th, m)
        s, c = m.sin(th), m.cos(th)
        r = self.radius
        down, zero = (-self.altitude, 0.0) if m is math else (np.full_like(th, -self.altitude), np.zeros_like(th))
        position = np.array([self.center_ne[0] + r * c, self.center_ne[1] + r * s, down])
        velocity = np.array([-r * rate * s, r * rate * c, zero])
        return position, velocity

    def acceleration(self, t):
        """Inertial acceleration on the circle (centripetal plus the along-track change of speed).

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        numpy.ndarray
            a_m, (3,) + ``t``'s shape, m/s².
        """
        th = self.theta(t)
        rate, drate = self._rate(th)
        accel = drate * rate
        s, c = np.sin(th), np.cos(th)
        r = self.radius
        return np.array([-r * accel * s - r * rate ** 2 * c,
                         r * accel * c - r * rate ** 2 * s,
                         np.zeros_like(th)])


@dataclass(frozen=True)
class _NodeAcceleration:
    """A mothership driven by an acceleration given at node times, as GEKKO flies an MV (eqs. 11-12).

    ``_closed_form`` integrates the steps from the start state once, on construction, into
    ``_nodes``; ``_flown`` and ``_acceleration`` give the state and acceleration ``tau`` into step k.
    Outside [times[0], times[-1]] the first or last step is extended.
    """

    times: np.ndarray
    accelerations: np.ndarray
    position0: np.ndarray
    air_velocity0: np.ndarray
    wind: np.ndarray
    _node_side: ClassVar[str]  # searchsorted side: a node time is in the step it starts ("right") or ends ("left")

    def __post_init__(self):
        cls = type(self).__name__
        t = _array(f"{cls}.times", self.times, (None,))
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise ScenarioValueError(f"{cls}.times", self.times, "is not at least two strictly increasing times")
        a = _array(f"{cls}.accelerations", self.accelerations, (t.size, 3))
        for name in ("position0", "air_velocity0", "wind"):
            object.__setattr__(self, name, as_vector(f"{cls}.{name}", getattr(self, name)))
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "accelerations", a)
        object.__setattr__(self, "_nodes", self._closed_form(t, a))
        object.__setattr__(self, "_node_times", t.tolist())

    def _segment(self, t):
        """Step k and the time tau into it; for one time (an integrator's call) in plain Python,
        several times faster than numpy's calls on a scalar."""
        if np.ndim(t) == 0:
            times = self._node_times
            k = (bisect_right if self._node_side == "right" else bisect_left)(times, t) - 1
            k = min(max(k, 0), len(times) - 2)
            return k, np.array([float(t) - times[k]])  # an array, as below: numpy's powers, not Python's
        t = np.asarray(t, dtype=float)
        k = np.clip(np.searchsorted(self.times, t, side=self._node_side) - 1, 0, self.times.size - 2)
        return k, (t - self.times[k])[..., None]

    def state(self, t):
        """Position and inertial velocity, in closed form.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        position, velocity : numpy.ndarray
            Position (m) and *inertial* velocity (m/s), each (3,) + ``t``'s shape, NED.
        """
        pos, air = self._flown(*self._segment(t))
        if pos.ndim == 1:
            return pos, air + self.wind
        return np.moveaxis(pos, -1, 0), np.moveaxis(air + self.wind, -1, 0)

    def acceleration(self, t):
        """The acceleration, linear between nodes or held at each step's end-node value (as the class says).

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        numpy.ndarray
            a_m, (3,) + ``t``'s shape, m/s².
        """
        return np.moveaxis(self._acceleration(*self._segment(t)), -1, 0)


@dataclass(frozen=True)
class PiecewiseLinearAcceleration(_NodeAcceleration):
    """Mothership driven by an acceleration linear between nodes (eqs. 11-12).

    This is how GEKKO represents an MV with ``MV_TYPE=1``, so a trajectory
    optimised in GEKKO replays exactly as the optimiser saw it: velocity is
    piecewise quadratic and position piecewise cubic, integrated in closed form.
    Outside [times[0], times[-1]] the first or last segment is extended.

    Parameters
    ----------
    times : array_like
        Node times (T,), strictly increasing, s.
    accelerations : array_like
        a_m at the nodes, (T, 3), m/s².
    position0 : array_like
        p_m(t0), m.
    air_velocity0 : array_like
        v_m(t0), relative to the air, m/s.
    wind : array_like
        Wind (north, east, down), m/s.

    Raises
    ------
    ScenarioError
        For fewer than two or non-increasing times, or mismatched shapes.
    """

    _node_side: ClassVar[str] = "right"

    def _closed_form(self, t, a):
        h = np.diff(t)[:, None]
        slope = np.diff(a, axis=0) / h
        dv = a[:-1] * h + slope * h ** 2 / 2
        v = self.air_velocity0 + np.vstack([np.zeros(3), np.cumsum(dv, axis=0)])
        dp = (v[:-1] + self.wind) * h + a[:-1] * h ** 2 / 2 + slope * h ** 3 / 6
        p = self.position0 + np.vstack([np.zeros(3), np.cumsum(dp, axis=0)])
        return v, p, slope

    def _flown(self, k, tau):
        v, p, slope = self._nodes
        a = self.accelerations[k]
        air = v[k] + a * tau + slope[k] * tau ** 2 / 2
        pos = p[k] + (v[k] + self.wind) * tau + a * tau ** 2 / 2 + slope[k] * tau ** 3 / 6
        return pos, air

    def _acceleration(self, k, tau):
        return self.accelerations[k] + self._nodes[2][k] * tau

    @classmethod
    def sampled(cls, path, times) -> PiecewiseLinearAcceleration:
        """Sample another trajectory's acceleration at ``times`` (its start state kept).

        Parameters
        ----------
        path : LoiterCircle or PiecewiseLinearAcceleration
            Any prescribed trajectory with ``state``, ``acceleration`` and ``wind``.
        times : array_like
            Node times, s.

        Returns
        -------
        PiecewiseLinearAcceleration
            Starting in ``path``'s state at ``times[0]``, accelerating as it does at the nodes.
        """
        times = np.asarray(times, dtype=float)
        p0, v0 = path.state(times[0])
        return cls(times, path.acceleration(times).T, p0, v0 - path.wind, path.wind)


@dataclass(frozen=True)
class PiecewiseConstantAcceleration(_NodeAcceleration):
    """Mothership driven by an acceleration held constant within each step (eqs. 11-12).

    This is GEKKO's ``MV_TYPE=0``: the step (t_{k-1}, t_k] flies a_m = u_k, the
    value at its end node (u_0 drives nothing).  Velocity is piecewise linear,
    position piecewise quadratic, both in closed form.

    Parameters
    ----------
    times : array_like
        Node times (T,), strictly increasing, s.
    accelerations : array_like
        a_m at the nodes, (T, 3), m/s²; row k is flown over (t_{k-1}, t_k].
    position0 : array_like
        p_m(t0), m.
    air_velocity0 : array_like
        v_m(t0), relative to the air, m/s.
    wind : array_like
        Wind (north, east, down), m/s.

    Raises
    ------
    ScenarioError
        For fewer than two or non-increasing times, or mismatched shapes.
    """

    _node_side: ClassVar[str] = "left"

    def _closed_form(self, t, a):
        h = np.diff(t)[:, None]
        held = a[1:]
        v = self.air_velocity0 + np.vstack([np.zeros(3), np.cumsum(held * h, axis=0)])
        dp = (v[:-1] + self.wind) * h + held * h ** 2 / 2
        p = self.position0 + np.vstack([np.zeros(3), np.cumsum(dp, axis=0)])
        return v, p

    def _flown(self, k, tau):
        v, p = self._nodes
        a = self.accelerations[k + 1]
        air = v[k] + a * tau
        pos = p[k] + (v[k] + self.wind) * tau + a * tau ** 2 / 2
        return pos, air

    def _acceleration(self, k, tau):
        return self.accelerations[k + 1]


def held_acceleration(mv_type: int):
    """The trajectory class that flies GEKKO's MV_TYPE (0 held, 1 linear within a step)."""
    return PiecewiseConstantAcceleration if mv_type == 0 else PiecewiseLinearAcceleration


def flight_variables(air_velocity, acceleration, gravity: float) -> dict:
    """The mothership's constrained variables from v_m (3, T) and a_m (3, T) (Sec. IV).

    V_a = ‖v_m‖, ψ = atan2(v_e, v_n), γ_a = -asin(v_d / V_a),
    ψ̇ = (a_e v_n - a_n v_e) / (v_n² + v_e²) (exact derivative of atan2),
    φ = atan(V_a ψ̇ / g) (coordinated turn, eq. 16).

    Parameters
    ----------
    air_velocity : array_like
        v_m, (3, T), m/s.
    acceleration : array_like
        a_m, (3, T), m/s².
    gravity : float
        g, m/s².

    Returns
    -------
    dict of str to numpy.ndarray
        ``airspeed_m_s``, ``flight_path_angle_rad``, ``heading_rad``, ``heading_rate_rad_s``,
        ``bank_angle_rad``, each (T,).
    """
    v = np.asarray(air_velocity, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    airspeed = np.sqrt((v ** 2).sum(axis=0))
    horizontal = v[0] ** 2 + v[1] ** 2
    heading_rate = (a[1] * v[0] - a[0] * v[1]) / np.maximum(horizontal, 1e-12)
    return {
        "airspeed_m_s": airspeed,
        "flight_path_angle_rad": -np.arcsin(np.clip(v[2] / np.maximum(airspeed, 1e-12), -1, 1)),
        "heading_rad": np.arctan2(v[1], v[0]),
        "heading_rate_rad_s": heading_rate,
        "bank_angle_rad": np.arctan(airspeed * heading_rate / gravity),
    }


# flight_variables of the inertial velocity v_m + w, named for what they then are.
GROUND_VARIABLES = {"airspeed_m_s": "ground_speed_m_s",
                    "flight_path_angle_rad": "ground_flight_path_angle_rad",
                    "heading_rate_rad_s": "course_rate_rad_s"}


def ground_flight_variables(air_velocity, acceleration, wind, gravity: float) -> dict:
    """Ground speed ‖v_m + w‖, its flight-path angle and the course rate (the "ground"
    reading of the limits, :attr:`TrackingProblem.limits_on`), from v_m (3, T), a_m (3, T).

    Parameters
    ----------
    air_velocity : array_like
        v_m, (3, T), m/s.
    acceleration : array_like
        a_m, (3, T), m/s².
    wind : array_like
        w, (3,), m/s.
    gravity : float
        g, m/s².

    Returns
    -------
    dict of str to numpy.ndarray
        ``ground_speed_m_s``, ``ground_flight_path_angle_rad``, ``course_rate_rad_s``, each (T,).
    """
    inertial = np.asarray(air_velocity, dtype=float) + np.asarray(wind, dtype=float).reshape(3, 1)
    flight = flight_variables(inertial, acceleration, gravity)
    return {new: flight[old] for old, new in GROUND_VARIABLES.items()}


@dataclass(frozen=True)
class SampledSetpoints:
    """A mothership that flies through time-stamped position, velocity and acceleration setpoints.

    Between two samples it flies the quintic that matches all three at both ends: what an
    autopilot handed the setpoints is asked to fly, with nothing made up between them.  A motion
    whose position is a polynomial of degree <= 5 between samples is reproduced exactly, so GEKKO's
    MV_TYPE=1 trajectory (piecewise cubic) sampled on a grid that holds its nodes flies as solved.
    Outside [times[0], times[-1]] the first or last quintic is extended.

    Parameters
    ----------
    times : array_like
        Sample times (T,), strictly increasing, s.
    positions, velocities, accelerations : array_like
        p_m, inertial v_m + w and a_m at the samples, (T, 3) each, NED, m, m/s, m/s².
    wind : array_like
        Wind (north, east, down), m/s.

    Raises
    ------
    ScenarioError
        For fewer than two or non-increasing times, or mismatched shapes.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    wind: np.ndarray

    def __post_init__(self):
        cls = type(self).__name__
        t = _array(f"{cls}.times", self.times, (None,))
        if t.size < 2 or np.any(np.diff(t) <= 0):
            raise ScenarioValueError(f"{cls}.times", self.times, "is not at least two strictly increasing times")
        samples = [_array(f"{cls}.{name}", getattr(self, name), (t.size, 3))
                   for name in ("positions", "velocities", "accelerations")]
        object.__setattr__(self, "times", t)
        for name, values in zip(("positions", "velocities", "accelerations"), samples):
            object.__setattr__(self, name, values)
        object.__setattr__(self, "wind", as_vector(f"{cls}.wind", self.wind))
        # BPoly.from_derivatives: yi[i] = [p, v, a] at times[i], each (3,): a quintic per interval
        object.__setattr__(self, "_position", BPoly.from_derivatives(t, np.stack(samples, axis=1)))
        object.__setattr__(self, "_velocity", self._position.derivative())
        object.__setattr__(self, "_acceleration", self._position.derivative(2))

    def state(self, t):
        """Position and inertial velocity on the quintics.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        position, velocity : numpy.ndarray
            Position (m) and *inertial* velocity (m/s), each (3,) + ``t``'s shape, NED.
        """
        return np.moveaxis(self._position(t), -1, 0), np.moveaxis(self._velocity(t), -1, 0)

    def acceleration(self, t):
        """The acceleration on the quintics.

        Parameters
        ----------
        t : float or numpy.ndarray
            Time(s), s.

        Returns
        -------
        numpy.ndarray
            a_m, (3,) + ``t``'s shape, m/s².
        """
        return np.moveaxis(self._acceleration(t), -1, 0)
