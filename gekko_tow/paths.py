"""Desired drogue paths: time → position, written once over a math namespace.

``position(ns, t)`` serves numpy (``t`` an array) and GEKKO (``t`` a time
state with ṫ = 1, so the reference is exact at every collocation node — a
Param would hold the previous time point's value at internal nodes).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .errors import ScenarioError
from .mathns import NUMPY, Vec


class DesiredPath(Protocol):
    def position(self, ns, t) -> Vec: ...

    def velocity(self, t) -> np.ndarray: ...


def _positive(name: str, value: float, unit: str) -> None:
    if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
        raise ScenarioError(f"{name} = {value!r} {unit}: must be a finite number > 0")


@dataclass(frozen=True)
class ConstantGroundSpeedCircle:
    """Eqs. 18-20: p_n = c_n + r cos θ, p_e = c_e + r sin θ, p_d = -h0, θ = θ0 + v_g t / r.

    Clockwise seen from above (θ from North towards East) unless ``clockwise`` is False.
    """

    radius: float
    ground_speed: float
    altitude: float
    center_ne: tuple = (0.0, 0.0)
    theta0: float = 0.0
    clockwise: bool = True

    def __post_init__(self):
        _positive("path radius", self.radius, "m")
        _positive("path ground_speed", self.ground_speed, "m/s")
        if not np.isfinite(self.altitude):
            raise ScenarioError(f"path altitude = {self.altitude!r} m: must be finite")

    @property
    def rate(self) -> float:
        return (1.0 if self.clockwise else -1.0) * self.ground_speed / self.radius

    @property
    def period(self) -> float:
        return 2 * np.pi * self.radius / self.ground_speed

    def theta(self, t):
        return self.theta0 + self.rate * t

    def position(self, ns, t) -> Vec:
        theta = self.theta(t)
        return (self.center_ne[0] + self.radius * ns.cos(theta),
                self.center_ne[1] + self.radius * ns.sin(theta),
                -self.altitude + 0 * t)

    def velocity(self, t) -> np.ndarray:
        theta = self.theta(np.asarray(t, dtype=float))
        v = self.radius * self.rate
        return np.array([-v * np.sin(theta), v * np.cos(theta), np.zeros_like(theta)])


def sample(path: DesiredPath, t) -> np.ndarray:
    """Desired positions (3, T) at times ``t`` (numpy)."""
    t = np.asarray(t, dtype=float)
    return np.array([np.broadcast_to(c, t.shape) for c in path.position(NUMPY, t)], dtype=float)
