"""The moving-horizon estimator on GEKKO (IMODE 5): the controller's 2-link model built once over
a window of ``window_steps`` control steps and re-solved each step (see
:mod:`gekko_tow.optimisation.estimation` for what is fitted to what).

* **Parameters** are FVs, one value over the window: the wind (three components), the drogue's
  C_D and C_L and the cable drag factor (the builders take them in place of the system's
  numbers).  ``STATUS=1`` frees those the settings estimate; ``DMAX`` bounds their change
  from one step to the next, and bounds keep them physical.
* **Readings** are Params, one per measured quantity, and the objective is written out: each
  residual over its σ, squared, through the pseudo-Huber loss, or as a slack over its L1
  dead-band (:meth:`Estimator._measured`), times a mask that is 1 only where a reading was
  taken.  APM's own MHE objects (CVs with FSTATUS, WMEAS, WMODEL, MEAS_GAP) were measured
  first: each warm start began 10⁶-10⁷ off (its zero-cost model-change slacks grow from solve
  to solve) and steps took 80-200 IPOPT iterations, many failing; written out, a warm step
  takes 5-40.
* **The grid** is each reading's time t_i and t_i + ε (:attr:`Estimator.times`), then t_k + Δ:
  APM hands a Param's value at t_i to the interior nodes of the interval after it, which the
  short interval keeps at the reading's own time; the estimate is the solution at t_k.
* **The window** moves with ``TIME_SHIFT`` (two grid points a step; after a failed solve, two
  for every step since the last solution): every variable starts from the previous solution.
* **The input**, the mothership's measured acceleration (eq. 12), is an MV with STATUS 0 given the
  window's readings (linear between them, MV_TYPE=1, as the plant's command is; held beyond t_k).
* **The state at the window's start** is free (``free_initial``): the window's readings decide it.

Starting: the estimator reads ``window_steps + 1`` readings before its first estimate (returning
the prior, without a cable state, meanwhile), then a first pass with every FV and initial state
fixed (the model driven by the measured accelerations from the guessed state, the wind at the
window's mean wind triangle; a COLDSTART would refuse the L1 form's slacks) before the first MHE
solve.
"""
from __future__ import annotations

import shutil
import time
from collections import deque

import numpy as np

from ....errors import ScenarioError, ScenarioValueError, SolveError
from ....model.cable import Coefficients
from ....model.forces import CableModel
from ....model.state import CableState
from ....model.system import TowSystem
from ....simulation.equilibrium import quasi_static_cable
from ....simulation.sensors import Readings
from ...estimation import EstimatorSettings, MovingHorizonEstimate, Prior
from .builder import add_cable, add_mothership
from .runner import new_model, solve

_TIME_TOLERANCE = 1e-6  # s: readings one control step apart
WIND_BOUND = 30.0  # m/s: each wind FV's bound (far beyond a towing flight's wind)
SHORT = 0.01  # the interval after each reading, in control steps (see Estimator.times)
COEFFICIENT_BOUNDS = (0.2, 5.0)  # C_D and the drag factor within these multiples of the prior


def _values(var) -> np.ndarray:
    return np.array(list(var.value), dtype=float)


class Estimator:
    """The IMODE 5 model, built at the first reading and re-solved at every later one.

    Parameters
    ----------
    system : TowSystem
        The estimator's model (the controller's: 2 links).
    model : CableModel
        Its cable model.
    settings : EstimatorSettings
    prior : Prior
        Where the FVs start.
    """

    def __init__(self, system: TowSystem, model: CableModel, settings: EstimatorSettings, prior: Prior):
        self.system, self.model, self.settings, self.prior = system, model, settings, prior
        self.readings: deque = deque(maxlen=settings.window_steps + 1)
        self.now = 2 * settings.window_steps  # t_k's grid index: two points a reading, one step predicted
        self.size = self.now + 3
        self.fallbacks, self.solves, self.since = 0, 0, 0  # since: steps since the last solution
        self.m = new_model("tow_mhe")
        self.built, self.started = False, False
        cd, cl, factor = prior.coefficients(system)
        self.last = MovingHorizonEstimate(np.nan, np.array(prior.wind, dtype=float), cd, cl, factor, np.full(3, np.nan),
                             np.full(3, np.nan), None, 0.0, None, "no reading yet", False, 0)

    # -- the model -------------------------------------------------------------------------
    def _fv(self, value: float, low: float, high: float, name: str, dmax: float):
        fv = self.m.FV(value=value, lb=low, ub=high)
        fv.STATUS = int(name in self.settings.estimate)
        fv.FSTATUS, fv.DMAX = 0, dmax
        return fv

    def _measured(self, expression, sigma: float):
        """A measured quantity's term in the objective, its reading a Param: ``e/σ`` with e >= 0 a
        slack over the residual's excess beyond the dead-band, ``e >= q·(±(y − z) − gap)``
        (``ev_type=1``: the L1 norm as IPOPT likes it, linear in e), or ``q·((y − z)/σ)²``
        (``ev_type=2``); q is the fitted points' mask.  The reading Param is returned."""
        s, m = self.settings, self.m
        reading = m.Param(value=0.0)
        if s.ev_type == 1:
            gap = s.gap_sigmas * sigma
            excess = m.Var(value=0.0, lb=0.0)
            m.Equation(excess >= self.mask * (expression - reading - gap))
            m.Equation(excess >= self.mask * (reading - expression - gap))
            m.Minimize(excess / sigma)
        elif s.ev_type == 3:
            width = s.gap_sigmas * sigma  # the pseudo-Huber loss's corner
            m.Minimize(self.mask * 2 * (width / sigma) ** 2 * (m.sqrt(1 + ((expression - reading) / width) ** 2) - 1))
        else:
            m.Minimize(self.mask * ((expression - reading) / sigma) ** 2)
        return reading

    def _build(self, first: Readings) -> None:
        """The model, its measured variables those the first reading carries."""
        m, s, system = self.m, self.settings, self.system
        links = system.cable.links
        m.time = self.times
        opts = m.options
        opts.IMODE, opts.NODES, opts.MV_TYPE = 5, s.nodes, 1
        opts.MAX_ITER, opts.SOLVER = s.max_iter, 3
        m.solver_options = ["mu_strategy adaptive", "acceptable_tol 1e-3", "acceptable_iter 3",
                            "acceptable_constr_viol_tol 1e-4"]
        prior, last = self.prior, self.last
        self.wind = tuple(self._fv(w, -WIND_BOUND, WIND_BOUND, "wind", s.wind_dmax) for w in prior.wind)
        self.cd = self._fv(last.drogue_cd, COEFFICIENT_BOUNDS[0] * last.drogue_cd,
                           COEFFICIENT_BOUNDS[1] * last.drogue_cd, "drogue_cd", s.coefficient_dmax)
        self.cl = self._fv(last.drogue_cl, -10.0, 10.0, "drogue_cl", s.coefficient_dmax)
        self.factor = self._fv(last.cable_drag_factor, COEFFICIENT_BOUNDS[0] * last.cable_drag_factor,
                               COEFFICIENT_BOUNDS[1] * last.cable_drag_factor, "cable_drag_factor",
                               s.coefficient_dmax)
        self.mask = m.Param(value=self._mask())
        zeros = np.zeros((3, self.size))
        self.ms = add_mothership(m, self.wind, zeros, zeros, zeros)
        joints = np.zeros((links, 3, self.size))
        self.cable = add_cable(m, system, self.model, self.wind, self.ms.position, self.ms.inertial_velocity,
                               joints, joints, None, Coefficients(self.cd, self.cl, self.factor))
        self.measured = {"position": [self._measured(p, s.position_noise) for p in self.ms.position],
                         "velocity": [self._measured(v, s.velocity_noise) for v in self.ms.inertial_velocity],
                         "air_velocity": [self._measured(v, s.air_velocity_noise) for v in self.ms.air_velocity]}
        if first.drogue_position is not None:
            self.measured["drogue_position"] = [self._measured(p, s.position_noise)
                                                for p in self.cable.positions[-1]]
        if first.tension is not None:
            self.measured["tension"] = [self._measured(self.cable.forces.tension[0], s.tension_noise)]
        self.states = [*self.ms.position, *self.ms.air_velocity,
                       *(x for joint in (*self.cable.positions, *self.cable.velocities) for x in joint)]
        self.built = True

    @property
    def times(self) -> np.ndarray:
        """The grid from the window's start: each reading's time t_i and t_i + ε, then t_k + Δ.

        APM gives a Param's value at t_i to the interior nodes of the interval that starts at
        t_i (measured: it holds it), and to the last node of the one ending there.  The short
        interval [t_i, t_i + ε] makes those nodes the reading's own time, so a reading is fitted
        where it was taken, and nowhere between readings (the mask is 0 at t_i + ε)."""
        step = self.settings.step
        readings = np.arange(self.settings.window_steps + 1) * step
        return np.append(np.ravel(np.column_stack([readings, readings + SHORT * step])),
                         (self.settings.window_steps + 1) * step)

    def _mask(self) -> np.ndarray:
        """1 at the readings t_{k−W+1} … t_k, else 0: the window's first point (its state is free)
        and the prediction step are not fitted."""
        q = np.zeros(self.size)
        q[2:self.now + 1:2] = 1.0
        return q

    @staticmethod
    def _read(readings: Readings, name: str) -> np.ndarray:
        value = {"position": readings.mothership_position, "velocity": readings.mothership_velocity,
                 "air_velocity": readings.air_velocity, "drogue_position": readings.drogue_position,
                 "tension": None if readings.tension is None else [readings.tension]}[name]
        if value is None:
            raise ScenarioError(f"readings at t = {readings.time:g} s lack the {name.replace('_', ' ')} the "
                                f"estimator was started with")
        return np.asarray(value, dtype=float)

    def _grid(self, values: list) -> np.ndarray:
        """Values at the W+1 readings onto the grid: linear between readings, the newest held over
        the prediction step; (components, grid points)."""
        values = np.asarray([*values, values[-1]], dtype=float)
        at = np.arange(len(values)) * self.settings.step
        return np.array([np.interp(self.times, at, column) for column in values.reshape(len(values), -1).T])

    def _initialise(self, history: list) -> None:
        """The first window's guess: the mothership as read, the wind FVs at the window's mean wind
        triangle (ground minus air velocity) for the wind estimated (else the prior's), the cable
        quasi-static behind the mothership in that wind."""
        wind = np.array(self.prior.wind, dtype=float)
        if "wind" in self.settings.estimate:
            wind = np.mean([r.wind_triangle for r in history], axis=0)
            for fv, w in zip(self.wind, wind):
                fv.value = float(w)
        positions = self._grid([r.mothership_position for r in history])
        velocities = self._grid([r.mothership_velocity for r in history])
        for var, values in zip(self.ms.position, positions):
            var.value = values
        for var, values in zip(self.ms.air_velocity, velocities - wind[:, None]):
            var.value = values
        cables = [quasi_static_cable(self.system, self.model, r.mothership_position, r.mothership_velocity, wind)
                  for r in history]
        joints = self._grid([np.concatenate([c.positions.ravel(), c.velocities.ravel()]) for c in cables])
        links = self.system.cable.links
        for j, (pos, vel) in enumerate(zip(self.cable.positions, self.cable.velocities)):
            for i in range(3):
                pos[i].value = joints[3 * j + i]
                vel[i].value = joints[3 * (links + j) + i]

    def _give(self, window: list) -> None:
        """The window's readings to their Params, and the measured accelerations, linear between
        readings as the plant's command is, to the mothership's input (eq. 12); the mask anew
        (TIME_SHIFT shifts every Param's values with the rest)."""
        self.mask.value = self._mask()
        for name, params in self.measured.items():
            for param, values in zip(params, self._grid([self._read(r, name) for r in window])):
                param.value = values
        for a, values in zip(self.ms.acceleration, self._grid([r.mothership_acceleration for r in window])):
            a.value = values

    # -- one step ----------------------------------------------------------------------------
    def step(self, readings: Readings) -> MovingHorizonEstimate:
        """Take the newest readings (one control step after the previous) and estimate.

        Parameters
        ----------
        readings : Readings

        Returns
        -------
        MovingHorizonEstimate
            The prior (no cable state) while the window fills; the previous estimate with
            ``fallback=True`` if the solve fails or overruns its budget.
        """
        if not isinstance(readings, Readings):
            raise ScenarioValueError("Estimator.step.readings", readings, "is not a Readings")
        if self.readings:
            gap = readings.time - self.readings[-1].time
            if abs(gap - self.settings.step) > _TIME_TOLERANCE:
                raise ScenarioError(f"readings at t = {readings.time:g} s: {gap:g} s after the previous, "
                                    f"must be one step ({self.settings.step:g} s)")
        self.readings.append(readings)
        self.since += 1
        if not self.built:
            self._build(readings)
        if len(self.readings) < self.readings.maxlen:
            return self._filling(readings)
        start = time.perf_counter()
        try:
            iterations = self._solve()
        except SolveError as err:
            self.fallbacks += 1
            return self._fallback(readings, f"failed: {err.status}", err.iterations, time.perf_counter() - start)
        elapsed = time.perf_counter() - start
        if elapsed > self.settings.time_budget and self.solves > 1:
            self.fallbacks += 1
            return self._fallback(readings, f"overran the {self.settings.time_budget:g} s budget", iterations,
                                  elapsed)
        self.last = self._estimate(readings, elapsed, iterations)
        return self.last

    def _solve(self) -> int:
        """One step's solve (after the first pass the first time); its iterations."""
        m, s, window = self.m, self.settings, list(self.readings)
        iterations, budget = 0, s.time_budget
        if not self.started:
            budget = max(budget, s.first_time_budget)
            self._initialise(window)
            self._give(window)
            m.options.TIME_SHIFT = 0
            fitted = [fv for fv in (*self.wind, self.cd, self.cl, self.factor) if fv.STATUS]
            for fv in fitted:  # the first pass: the model flown from the guessed state, nothing fitted
                fv.STATUS = 0
            iterations += solve(m, keep_folder=True, max_time=budget).iterations or 0
            for fv in fitted:
                fv.STATUS = 1
            self.since = 0  # the pass's solution is on this window
            for x in self.states:
                m.free_initial(x)
            self.started = True
        else:  # the window moves on by the steps since the last solution (more than one after a failure)
            m.options.TIME_SHIFT = 2 * self.since
        self._give(window)
        report = solve(m, keep_folder=True, max_time=budget)
        self.solves, self.since = self.solves + 1, 0
        return iterations + (report.iterations or 0)

    def _estimate(self, readings: Readings, elapsed: float, iterations) -> MovingHorizonEstimate:
        ms, cable = self.ms, self.cable
        now = self.now
        end = [float(_values(x)[now]) for x in (*ms.position, *ms.air_velocity)]
        wind = np.array([float(_values(w)[-1]) for w in self.wind])
        positions = np.array([[_values(x)[now] for x in joint] for joint in cable.positions])
        velocities = np.array([[_values(v)[now] for v in joint] for joint in cable.velocities])
        return MovingHorizonEstimate(readings.time, wind, float(_values(self.cd)[-1]), float(_values(self.cl)[-1]),
                        float(_values(self.factor)[-1]), np.array(end[:3]), np.array(end[3:]) + wind,
                        CableState(positions, velocities), elapsed, iterations, "Optimal Solution Found",
                        False, self.fallbacks)

    def _filling(self, readings: Readings) -> MovingHorizonEstimate:
        last = self.last
        return MovingHorizonEstimate(readings.time, last.wind, last.drogue_cd, last.drogue_cl, last.cable_drag_factor,
                        np.array(readings.mothership_position, dtype=float),
                        np.array(readings.mothership_velocity, dtype=float), None, 0.0, None,
                        f"filling the window ({len(self.readings)}/{self.readings.maxlen} readings)", False,
                        self.fallbacks)

    def _fallback(self, readings: Readings, status: str, iterations, elapsed: float) -> MovingHorizonEstimate:
        """The previous estimate, at this step's time (its state as the previous step left it)."""
        last = self.last
        position = last.mothership_position if last.ready else np.array(readings.mothership_position, dtype=float)
        velocity = last.mothership_velocity if last.ready else np.array(readings.mothership_velocity, dtype=float)
        return MovingHorizonEstimate(readings.time, last.wind, last.drogue_cd, last.drogue_cl, last.cable_drag_factor,
                        position, velocity, last.cable, elapsed, iterations, status, True, self.fallbacks)

    def close(self) -> None:
        """Remove the GEKKO run folder."""
        shutil.rmtree(self.m._path, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
