"""The plant a controller flies: deliberately *not* the controller's model.

* **Cable**: the stiff integrator's lumped-mass cable (:func:`gekko_tow.model.cable.joint_accelerations`)
  with the paper's linear spring, which pushes when a link is shorter than ℓ0
  (``CableModel(slack="linear")``), and more links (default 5; the controller has 2).
* **Wind**: mean wind plus a frozen Dryden gust field
  (:class:`~gekko_tow.simulation.turbulence.DrydenTurbulence`, or one known
  :class:`~gekko_tow.simulation.turbulence.DiscreteGust`) read at the mothership and at
  every joint at every integrator step; a link sees the mean of its two ends' winds.
* **Mothership**: a point mass whose *inertial* acceleration follows the commanded a_m,
  directly or through a first-order autopilot lag τ (τ ȧ = a_cmd - a).  Its ground velocity
  is continuous; its airspeed is ground velocity minus the local wind, so a gust changes the
  airspeed at once — as for an aircraft, whose inertia, not its airspeed, is continuous.
  (The controller's model, eqs. 11-12, has ṗ = v_m + w, v̇_m = a_m in a constant wind, where
  both readings agree.)  The constrained variables are evaluated from the true air velocity
  and the actual acceleration (ψ̇ = (a_e v_n - a_n v_e) / (v_n² + v_e²): the turn the bank
  angle must produce).

The command over one control interval is linear from its value at the start to its value
at the end (GEKKO's MV_TYPE=1, as the controller planned it).  :meth:`Plant.step` flies one
interval; a plant that goes non-physical — a NaN, a link strained by more than
``max_strain``, the integrator giving up — raises :class:`~gekko_tow.errors.NonPhysicalPlant`
carrying the samples flown up to then.

LSODA integrates it with the exact Jacobian — by complex step through the numpy path of the
same forces, with the gust field's own gradient — instead of a finite difference per state,
which cuts its right-hand-side calls to a third (``benchmarks/plant_step.py``).  Its steps stay
near 4 ms at the default tolerance: the cable's axial modes (up to ~130 rad/s for 5 links of
the flight-test cable) are all but undamped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from ..checks import ALTITUDE, PLANT_LINKS, WIND, typed_arguments
from ..errors import NonPhysicalPlant, ScenarioError, ScenarioValueError
from ..model.cable import bound_accelerations
from ..model.forces import CableModel
from ..model.mothership import flight_variables
from ..model.state import CableState
from ..model.system import TowSystem
from ..model.table import position_columns, trajectory_frame, vector_columns
from .integrator import complex_step_jacobian
from .turbulence import DiscreteGust, DrydenScales, DrydenTurbulence

MAX_LINK_STRAIN = 0.10  # a link stretched 10 % (tension 10 % of E·A, 32 N here, 3 × the V.C limit) is broken
OUTPUT_STEP = 0.1       # s: the plant's sample grid


@dataclass(frozen=True)
class PlantState:
    """The plant at one instant.

    Parameters
    ----------
    time : float
        s.
    mothership_position, mothership_velocity, mothership_acceleration : numpy.ndarray (3,)
        NED; velocity and acceleration inertial (the acceleration is the actual one).
    cable : CableState
        The plant's joints.
    """

    time: float
    mothership_position: np.ndarray
    mothership_velocity: np.ndarray
    mothership_acceleration: np.ndarray
    cable: CableState


@typed_arguments
def resample_cable(mothership_position, mothership_velocity, cable: CableState, links: int) -> CableState:
    """The cable's points at the joints of a ``links``-link cable: joint j at link index
    j·N/links of the N-link cable (0 = the mothership), interpolated linearly between its
    joints — positions and velocities alike.  For N a multiple of ``links`` these are joints.

    Parameters
    ----------
    mothership_position, mothership_velocity : array_like (3,)
        Joint 0 (inertial velocity).
    cable : CableState
        Joints 1..N.
    links : int
        Links of the resampled cable.

    Returns
    -------
    CableState
        Joints 1..links.
    """
    n = cable.positions.shape[0]
    if not (isinstance(links, int) and links >= 1):
        raise ScenarioError(f"links = {links!r}: must be an integer >= 1")
    positions = np.vstack([np.asarray(mothership_position, float), cable.positions])
    velocities = np.vstack([np.asarray(mothership_velocity, float), cable.velocities])
    index = np.arange(1, links + 1) * n / links
    low = np.minimum(np.floor(index + 1e-9).astype(int), n - 1)
    frac = (index - low)[:, None]
    return CableState(positions[low] + frac * (positions[low + 1] - positions[low]),
                      velocities[low] + frac * (velocities[low + 1] - velocities[low]))


@dataclass(frozen=True)
class Plant:
    """The towed system as flown: ``system``'s cable with ``system.cable.links`` links.

    Parameters
    ----------
    system : TowSystem
        The physical system, with the plant's number of links.
    mean_wind : tuple
        NED, m/s.
    turbulence : DrydenTurbulence, DiscreteGust or None
        Gust field; its mean wind must be ``mean_wind``.
    model : CableModel
        Default: the paper's pushing spring.
    autopilot_lag : float
        τ of the mothership's acceleration response, s (0: none).
    rtol : float
        Integrator tolerance (relative and absolute).
    max_strain : float
        Link strain beyond which the plant is non-physical.
    """

    system: TowSystem
    mean_wind: tuple
    turbulence: DrydenTurbulence | DiscreteGust | None = None
    model: CableModel = CableModel(slack="linear")
    autopilot_lag: float = 0.0
    rtol: float = 1e-4  # measured: drogue within 3e-5 m of rtol 1e-6 over 8 s of moderate gusts, 1/3 faster
    max_strain: float = MAX_LINK_STRAIN

    def __post_init__(self):
        if not isinstance(self.system, TowSystem):
            raise ScenarioValueError("Plant.system", self.system, "is not a TowSystem")
        object.__setattr__(self, "mean_wind", WIND.check("Plant.mean_wind", self.mean_wind, ScenarioValueError))
        if self.turbulence is not None and not isinstance(self.turbulence, (DrydenTurbulence, DiscreteGust)):
            raise ScenarioError(f"plant turbulence = {self.turbulence!r}: must be a DrydenTurbulence or DiscreteGust")
        if self.turbulence is not None and not np.allclose(self.turbulence.mean_wind, self.mean_wind):
            raise ScenarioError(f"turbulence mean_wind = {self.turbulence.mean_wind}: must be the plant's "
                                f"mean wind {self.mean_wind} (the field is advected by it)")
        for name, low, high in (("autopilot_lag", 0.0, 10.0), ("rtol", 1e-12, 1e-3), ("max_strain", 1e-3, 1.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
                raise ScenarioError(f"plant {name} = {value!r}: must be in [{low:g}, {high:g}]")

    @classmethod
    def in_turbulence(cls, system: TowSystem, mean_wind, intensity: str | None, *, seed: int = 0,
                      links: int = 5, altitude: float = 100.0, **options) -> Plant:
        """``system`` with ``links`` links flown in ``mean_wind`` plus Dryden turbulence of
        ``intensity`` (None: calm) at the scales of ``altitude`` (m), field ``seed``.

        Parameters
        ----------
        system : TowSystem
        mean_wind : tuple
        intensity : {"light", "moderate", "severe"} or None
        seed : int
        links : int
        altitude : float
        **options
            Further :class:`Plant` fields (``autopilot_lag``, ``rtol`` …).

        Returns
        -------
        Plant
        """
        PLANT_LINKS.check("Plant.in_turbulence.links", links, ScenarioValueError)
        mean_wind = WIND.check("Plant.in_turbulence.mean_wind", mean_wind, ScenarioValueError)
        ALTITUDE.check("Plant.in_turbulence.altitude", altitude, ScenarioValueError)
        field = None if intensity is None else DrydenTurbulence(
            DrydenScales.low_altitude(altitude, intensity), tuple(mean_wind), seed=seed)
        return cls(system.with_links(links), tuple(mean_wind), field, **options)

    @property
    def links(self) -> int:
        """Links of the plant's cable."""
        return self.system.cable.links

    def wind_at(self, points, t) -> np.ndarray:
        """Wind (mean + gust) at ``points`` at time ``t``.

        Parameters
        ----------
        points : array_like (..., 3)
            NED positions, m.
        t : float or array_like
            s.

        Returns
        -------
        numpy.ndarray (..., 3)
        """
        if self.turbulence is None:
            return np.broadcast_to(np.asarray(self.mean_wind), np.shape(points)).copy()
        return self.turbulence.wind(points, t)

    def air_velocity(self, state: PlantState) -> np.ndarray:
        """The mothership's true air-relative velocity (what its air data measure).

        Parameters
        ----------
        state : PlantState

        Returns
        -------
        numpy.ndarray (3,)
            m/s.
        """
        return state.mothership_velocity - self.wind_at(state.mothership_position, state.time)

    def start(self, time: float, mothership_position, mothership_velocity, mothership_acceleration,
              cable: CableState) -> PlantState:
        """A state of this plant, checked for shape and finiteness.

        Parameters
        ----------
        time : float
        mothership_position, mothership_velocity, mothership_acceleration : array_like (3,)
            Velocity inertial.
        cable : CableState

        Returns
        -------
        PlantState
        """
        arrays = [np.array(x, dtype=float) for x in (mothership_position, mothership_velocity,
                                                       mothership_acceleration)]
        if any(a.shape != (3,) for a in arrays) or cable.positions.shape != (self.links, 3):
            raise ScenarioError(f"plant state: mothership vectors must be 3-vectors and the cable "
                                f"{self.links} joints")
        state = PlantState(float(time), *arrays, cable)
        if not all(np.all(np.isfinite(a)) for a in (*arrays, cable.as_vector())):
            raise NonPhysicalPlant(float(time), "initial state is not finite")
        return state

    def _vector(self, state: PlantState) -> np.ndarray:
        lag = [state.mothership_acceleration] if self.autopilot_lag > 0 else []
        return np.concatenate([state.mothership_position, state.mothership_velocity, *lag,
                               state.cable.as_vector()])

    def step(self, state: PlantState, command_start, command_end, duration: float
             ) -> tuple[PlantState, pd.DataFrame]:
        """Fly ``duration`` seconds with a_cmd linear from ``command_start`` to ``command_end``.

        Parameters
        ----------
        state : PlantState
        command_start, command_end : array_like (3,)
            Commanded acceleration at the interval's ends, m/s².
        duration : float
            s; a whole number of :data:`OUTPUT_STEP`.

        Returns
        -------
        (PlantState, pandas.DataFrame)
            The state at the end and the samples on the 0.1 s grid, both ends included.

        Raises
        ------
        NonPhysicalPlant
            With the samples flown until then.
        """
        a0, a1 = (np.asarray(a, dtype=float) for a in (command_start, command_end))
        if a0.shape != (3,) or a1.shape != (3,) or not (np.all(np.isfinite(a0)) and np.all(np.isfinite(a1))):
            raise ScenarioError(f"commanded acceleration {a0} → {a1}: must be finite 3-vectors")
        samples = int(round(duration / OUTPUT_STEP))
        if not (np.isfinite(duration) and samples >= 1 and abs(samples * OUTPUT_STEP - duration) < 1e-9):
            raise ScenarioError(f"plant step duration = {duration!r} s: must be a whole number of "
                                f"{OUTPUT_STEP} s")
        t0, n, lag = state.time, self.links, self.autopilot_lag
        offset = 9 if lag > 0 else 6

        def command(t):
            return a0 + (a1 - a0) * ((t - t0) / duration)

        accelerations = bound_accelerations(self.system, self.model, gusty=self.turbulence is not None)

        def rhs(t, y):
            """ẏ of a state (S,) or of the Jacobian's complex-step batch (S, k)."""
            batch = y.shape[1:]
            commanded = command(t) if not batch else np.outer(command(t), np.ones(batch))
            pm, vg = y[:3], y[3:6]
            accel = y[6:9] if lag > 0 else commanded
            joints = y[offset:]
            winds = None if self.turbulence is None else \
                self._joint_winds(np.concatenate([pm[None], joints[:3 * n].reshape(n, 3, *batch)]), t)
            ddot = accelerations(self.mean_wind, pm, vg, joints, winds)
            lagged = [(commanded - accel) / lag] if lag > 0 else []
            return np.concatenate([vg, accel, *lagged, joints[3 * n:], ddot])

        times = t0 + OUTPUT_STEP * np.arange(samples + 1)
        times[-1] = t0 + duration
        sol = solve_ivp(rhs, (t0, times[-1]), self._vector(state), method="LSODA", t_eval=times,
                        rtol=self.rtol, atol=self.rtol, jac=complex_step_jacobian(rhs))
        y, t = sol.y, sol.t
        acceleration = y[6:9] if lag > 0 else np.array([command(ti) for ti in t]).T
        frame = self._frame(t, y[:3], y[3:6], acceleration, y[offset:], np.array([command(ti) for ti in t]).T)
        bad = self._first_bad(frame, y)
        if bad is not None:
            row, reason = bad
            raise NonPhysicalPlant(float(t[row]), reason, frame.iloc[:row].reset_index(drop=True))
        if not sol.success:
            raise NonPhysicalPlant(float(t[-1]) if t.size else t0, f"integrator failed: {sol.message}", frame)
        end = y[:, -1]
        cable = CableState.from_vector(end[offset:], n)
        return PlantState(float(t[-1]), end[:3].copy(), end[3:6].copy(), acceleration[:, -1].copy(), cable), frame

    def _joint_winds(self, points: np.ndarray, t: float) -> np.ndarray:
        """The wind at joints 0..N, ``points`` (N+1, 3); or, for the Jacobian's complex-step batch
        (N+1, 3, k), whose columns share one real state, w(Re p) + i (∂w/∂p) Im p: the field's
        complex step, exact to rounding for so small an Im p, without reading it at complex points."""
        if points.ndim == 2:
            return self.turbulence.wind(points, t)
        base = points[:, :, 0].real
        return self.turbulence.wind(base, t)[:, :, None] + 1j * (self.turbulence.wind_gradient(base, t) @ points.imag)

    def _first_bad(self, frame: pd.DataFrame, y: np.ndarray):
        finite = np.all(np.isfinite(y), axis=0)
        link = self.system.cable.link_length
        strain = np.array([frame[f"stretch{j}_m"].to_numpy() for j in range(1, self.links + 1)]) / link
        over = np.any(strain > self.max_strain, axis=0)
        for row in range(y.shape[1]):
            if not finite[row]:
                return row, "the state is not finite (NaN or inf)"
            if over[row]:
                j = int(np.argmax(strain[:, row])) + 1
                return row, (f"link {j} strained {100 * strain[j - 1, row]:.1f} % > the limit "
                             f"{100 * self.max_strain:.0f} %")
        return None

    def _frame(self, t, pm, vg, acceleration, joints, command) -> pd.DataFrame:
        n = self.links
        pos = joints[:3 * n].reshape(n, 3, -1)
        vel = joints[3 * n:].reshape(n, 3, -1)
        with np.errstate(all="ignore"):
            frame = trajectory_frame(self.system, self.model, self.mean_wind, t, pm, vg, pos, vel)
            wind_m = self.wind_at(pm.T, t)
            air = vg - wind_m.T
            wind_d = self.wind_at(pos[-1].T, t).T
            drogue_air = vel[-1] - wind_d
            extra = dict(zip(vector_columns("mothership_air_vel", "m_s"), air))
            extra.update(zip(vector_columns("mothership_acc", "m_s2"), acceleration))
            extra.update(zip(vector_columns("command_acc", "m_s2"), command))
            extra.update(zip(vector_columns("wind", "m_s"), wind_m.T))
            extra.update(zip(vector_columns("drogue_wind", "m_s"), wind_d))
            extra.update(flight_variables(air, acceleration, self.system.atmosphere.gravity))
            frame["drogue_airspeed_m_s"] = np.sqrt((drogue_air ** 2).sum(axis=0))
        return pd.concat([frame, pd.DataFrame(extra)], axis=1)


def drogue_error(frame: pd.DataFrame) -> np.ndarray:
    """‖p_dr - p_dr^d‖ per row of a frame with ``desired_*`` columns, m."""
    return np.linalg.norm(frame[position_columns("drogue")].to_numpy()
                          - frame[position_columns("desired")].to_numpy(), axis=1)

