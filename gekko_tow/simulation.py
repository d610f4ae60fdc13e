"""High-accuracy forward simulation of the cable and drogue.

The mothership follows a prescribed trajectory (:mod:`gekko_tow.mothership`);
the joints obey :func:`gekko_tow.cable.joint_forces` evaluated with numpy and
are integrated with error control by LSODA (switching between Adams and BDF as
the cable's axial modes, periods of hundredths to tenths of a second, make the
problem stiff) or, on request, Radau IIA.  Measured on the Section III loiter
(N = 2, 60 s): rtol 1e-8 reproduces an rtol-1e-10 run to 1e-8 m, rtol 1e-6 to 1e-6 m.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp
from scipy.optimize import least_squares

from .cable import joint_forces, joint_masses
from .errors import ScenarioError
from .forces import CableModel
from .frames import trajectory_frame
from .mathns import NUMPY, SCALAR
from .system import TowSystem


@dataclass(frozen=True)
class CableState:
    """Joint positions and inertial velocities, each of shape (N, 3)."""

    positions: np.ndarray
    velocities: np.ndarray

    def as_vector(self) -> np.ndarray:
        return np.concatenate([self.positions.ravel(), self.velocities.ravel()])

    @classmethod
    def from_vector(cls, y: np.ndarray, n: int) -> "CableState":
        return cls(y[:3 * n].reshape(n, 3).copy(), y[3 * n:].reshape(n, 3).copy())


def _accelerations(system, model, wind, pm, vm, y):
    """ÿ of the joints for state(s) y of shape (6N,) or (6N, k)."""
    n = system.cable.links
    ns = NUMPY
    if y.ndim == 1:
        ns, y, pm, vm = SCALAR, y.tolist(), np.asarray(pm).tolist(), np.asarray(vm).tolist()
    pos = [tuple(y[3 * i:3 * i + 3]) for i in range(n)]
    vel = [tuple(y[3 * n + 3 * i:3 * n + 3 * i + 3]) for i in range(n)]
    forces = joint_forces(ns, system, model, tuple(pm), tuple(vm), pos, vel, wind)
    masses = joint_masses(system)
    return np.concatenate([np.array(f) / m for f, m in zip(forces.joint, masses)])


def quasi_static_cable(system: TowSystem, model: CableModel, mothership_position,
                       mothership_velocity, wind) -> CableState:
    """The cable at rest relative to a mothership in steady straight flight.

    Every joint moves with the mothership's inertial velocity, so the joint
    forces must vanish: solved by least squares from a straight cable trailing
    behind and 45° below the flow.
    """
    n = system.cable.links
    pm = np.asarray(mothership_position, dtype=float)
    vm = np.asarray(mothership_velocity, dtype=float)
    wind = np.asarray(wind, dtype=float)
    air = vm - wind
    speed = np.linalg.norm(air)
    behind = -air / speed if speed > 1e-6 else np.zeros(3)
    direction = behind + np.array([0.0, 0.0, 1.0])
    direction /= np.linalg.norm(direction)
    guess = np.array([pm + direction * system.cable.link_length * j for j in range(1, n + 1)])
    velocities = np.tile(vm, (n, 1))
    masses = np.repeat(joint_masses(system), 3)
    weight = max(masses.sum() * system.atmosphere.gravity, 1e-9)

    def residual(x):
        y = np.concatenate([x, velocities.ravel()])
        return _accelerations(system, model, tuple(wind), pm, vm, y) * masses / weight

    fit = least_squares(residual, guess.ravel(), xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        x_scale=system.cable.link_length)
    if np.max(np.abs(fit.fun)) > 1e-9:
        raise RuntimeError(f"quasi-static cable not found (residual {np.max(np.abs(fit.fun)):.2e})")
    return CableState(fit.x.reshape(n, 3), velocities)


def simulate(system: TowSystem, mothership, duration: float, *, model: CableModel = CableModel(),
             initial: CableState | None = None, output_step: float = 0.1, t0: float = 0.0,
             rtol: float = 1e-8, atol: float = 1e-8, method: str = "LSODA") -> pd.DataFrame:
    """Integrate the cable and drogue behind ``mothership`` over [t0, t0 + duration].

    Without ``initial`` the cable starts quasi-static for the mothership's
    velocity at t0.  Returns the trajectory table of :mod:`gekko_tow.frames`
    on a grid of ``output_step``; ``attrs`` holds the wall time, the number of
    right-hand-side evaluations and the initial state.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ScenarioError(f"duration = {duration!r} s: must be > 0")
    if method not in ("LSODA", "Radau", "BDF"):
        raise ScenarioError(f"method = {method!r}: must be 'LSODA', 'Radau' or 'BDF' (stiff-capable)")
    if not (np.isfinite(output_step) and 0 < output_step <= duration):
        raise ScenarioError(f"output_step = {output_step!r} s: must be in (0, duration]")
    n = system.cable.links
    wind = tuple(float(x) for x in mothership.wind)
    if initial is None:
        pm0, vm0 = mothership.state(t0)
        initial = quasi_static_cable(system, model, pm0, vm0, wind)
    if initial.positions.shape != (n, 3) or initial.velocities.shape != (n, 3):
        raise ScenarioError(f"initial cable state: shapes must be ({n}, 3) for {n} links")

    def rhs(t, y):
        pm, vm = mothership.state(t)
        if y.ndim == 2:
            pm, vm = pm[:, None], vm[:, None]
        return np.concatenate([y[3 * n:], _accelerations(system, model, wind, pm, vm, y)])

    steps = int(np.floor(duration / output_step + 1e-9))
    times = t0 + output_step * np.arange(steps + 1)
    if t0 + duration - times[-1] > 1e-9 * max(1.0, duration):
        times = np.append(times, t0 + duration)  # the run ends exactly at t0 + duration
    times[-1] = t0 + duration
    start = time.perf_counter()
    sol = solve_ivp(rhs, (t0, t0 + duration), initial.as_vector(), method=method,
                    t_eval=times, rtol=rtol, atol=atol, vectorized=method != "LSODA")
    wall = time.perf_counter() - start
    if not sol.success:
        raise RuntimeError(f"integration failed at t = {sol.t[-1]:.3f} s: {sol.message}")
    y = sol.y
    pm, vm = mothership.state(sol.t)
    frame = trajectory_frame(system, model, wind, sol.t, pm, vm,
                             y[:3 * n].reshape(n, 3, -1), y[3 * n:].reshape(n, 3, -1))
    frame.attrs.update(wall_time_s=wall, rhs_evaluations=int(sol.nfev), initial=initial,
                       final=CableState.from_vector(y[:, -1], n))
    return frame
