"""High-accuracy forward simulation of the cable and drogue.

The mothership follows a prescribed trajectory (:mod:`gekko_tow.model.mothership`);
the joints obey :func:`gekko_tow.model.cable.joint_forces` evaluated with numpy and
are integrated with error control by LSODA (switching between Adams and BDF as
the cable's axial modes, periods of hundredths to tenths of a second, make the
problem stiff) or, on request, Radau IIA.  Measured on the Section III loiter
(N = 2, 60 s): rtol 1e-8 reproduces an rtol-1e-10 run to 1e-8 m, rtol 1e-6 to 1e-6 m.

The stiff methods' Jacobian is the exact one, by complex step: every column in one
vectorised numpy call of the same physics, instead of one finite-difference call per
state (half of LSODA's right-hand-side calls were its Jacobian's).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from ..checks import typed_arguments
from ..errors import ScenarioError, SimulationError
from ..model.cable import bound_accelerations, straight_line_accelerations
from ..model.forces import FRICTION_MACH_LIMIT, CableModel
from ..model.state import CableState
from ..model.system import TowSystem
from ..model.table import MACH, TIME, trajectory_frame
from .equilibrium import quasi_static_cable

COMPLEX_STEP = 1e-30  # the imaginary step of the Jacobian; any tiny value is exact (no cancellation)


@dataclass(frozen=True)
class SimulationResult:
    """A forward simulation: the trajectory table and how it was obtained.

    Attributes
    ----------
    frame : pandas.DataFrame
        The trajectory table (:mod:`gekko_tow.model.table`) on the output grid.
    initial, final : CableState
        The cable at the start and at the end of the simulated run; ``final``
        is what a continuation starts from.
    wall_time_s : float
        Wall-clock time of the integration (all laps for a periodic run).
    rhs_evaluations : int
        Right-hand-side evaluations the integrator needed (all laps).
    laps, lap_difference_m : int or None, float or None
        Set by :func:`gekko_tow.simulate_until_periodic` only: the laps flown
        and the drogue's last lap-to-lap difference (m).
    """

    frame: pd.DataFrame
    initial: CableState
    final: CableState
    wall_time_s: float
    rhs_evaluations: int
    laps: int | None = None
    lap_difference_m: float | None = None

    def to_pandas(self) -> pd.DataFrame:
        """The trajectory table (the same object as ``frame``).

        Returns
        -------
        pandas.DataFrame
            ``frame``, for code that expects pandas' spelling.
        """
        return self.frame


def complex_step_jacobian(rhs):
    """The exact Jacobian of ``rhs(t, y)`` for the stiff methods, by complex step.

    ∂f/∂y = Im f(y + ih e_k) / h for all k at once, in one call on the batch (S, S) of complex
    states: exact to rounding for an analytic f (no difference is taken, so no cancellation),
    and one vectorised evaluation instead of one finite-difference call per state.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, y)`` for a state (S,) and for a complex batch (S, k), column by column.

    Returns
    -------
    callable
        ``jacobian(t, y)`` → (S, S).
    """
    def jacobian(t, y):
        return rhs(t, y[:, None] + 1j * COMPLEX_STEP * np.eye(y.size)).imag / COMPLEX_STEP
    return jacobian


@typed_arguments
def simulate(system: TowSystem, mothership, duration: float, *, model: CableModel = CableModel(),
             initial: CableState | None = None, output_step: float = 0.1, t0: float = 0.0,
             rtol: float = 1e-8, atol: float = 1e-8, method: str = "LSODA") -> SimulationResult:
    """Integrate the cable and drogue behind ``mothership`` over [t0, t0 + duration].

    Parameters
    ----------
    system : TowSystem
        The towed system.
    mothership : object
        A prescribed mothership: ``state(t)`` gives inertial position and
        velocity (3,) or (3, T), ``wind`` the constant wind (m/s).
    duration : float
        Simulated time (s), > 0.
    model : CableModel
        The cable modelling choices.
    initial : CableState, optional
        The cable at t0; by default quasi-static for the mothership's velocity at t0.
    output_step : float
        Spacing of the output grid (s), in (0, duration]; the last row is t0 + duration.
    t0 : float
        Start time (s).
    rtol, atol : float
        Integrator tolerances.
    method : str
        ``"LSODA"``, ``"Radau"`` or ``"BDF"``.

    Returns
    -------
    SimulationResult
        The trajectory table (``.frame``) with the initial and final cable
        state, the wall time and the right-hand-side evaluations.

    Raises
    ------
    SimulationError
        If the integration fails, or a link's axial Mach number reaches
        :data:`~gekko_tow.model.forces.FRICTION_MACH_LIMIT`, where the model's
        friction coefficient (eq. 5's low-Mach branch) stops being valid.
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

    accelerations = bound_accelerations(system, model, gusty=False)
    slopes = straight_line_accelerations(system, model, gusty=False, jacobian=True)
    velocity_rows = np.eye(3 * n, 6 * n, 3 * n)  # ∂ẏ/∂y of the positions' rows: ṗ = v

    def rhs(t, y):
        pm, vm = mothership.state(t)
        return np.concatenate([y[3 * n:], accelerations(wind, pm, vm, y)])

    def jacobian(t, y):
        """∂ẏ/∂y, exact to rounding, from the cable's forward derivatives: a third of the complex step's
        time with 2 links, two thirds with 5 (measured, one state)."""
        pm, vm = mothership.state(t)
        acceleration_rows = np.array(slopes(y.tolist(), pm.tolist(), vm.tolist(), list(wind))).reshape(3 * n, 6 * n)
        return np.vstack([velocity_rows, acceleration_rows])

    steps = int(np.floor(duration / output_step + 1e-9))
    times = t0 + output_step * np.arange(steps + 1)
    if t0 + duration - times[-1] > 1e-9 * max(1.0, duration):
        times = np.append(times, t0 + duration)  # the run ends exactly at t0 + duration
    times[-1] = t0 + duration
    start = time.perf_counter()
    sol = solve_ivp(rhs, (t0, t0 + duration), initial.as_vector(), method=method,
                    t_eval=times, rtol=rtol, atol=atol, jac=jacobian)
    wall = time.perf_counter() - start
    if not sol.success:
        raise SimulationError(f"integration failed at t = {sol.t[-1]:.3f} s: {sol.message}")
    y = sol.y
    pm, vm = mothership.state(sol.t)
    frame = trajectory_frame(system, model, wind, sol.t, pm, vm,
                             y[:3 * n].reshape(n, 3, -1), y[3 * n:].reshape(n, 3, -1))
    if frame[MACH].max() >= FRICTION_MACH_LIMIT:
        at = frame[TIME].iloc[int(np.argmax(frame[MACH].to_numpy()))]
        raise SimulationError(f"link Mach number M_p = {frame[MACH].max():.3f} at t = {at:.2f} s reaches "
                              f"{FRICTION_MACH_LIMIT}: the friction coefficient (eq. 5, low-Mach branch) "
                              "is not valid there")
    return SimulationResult(frame, initial, CableState.from_vector(y[:, -1], n), wall, int(sol.nfev))
