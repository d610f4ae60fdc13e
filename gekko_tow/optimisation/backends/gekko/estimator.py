"""The moving-horizon estimator on GEKKO (IMODE 5): the controller's 2-link model built once over
a window of ``window_steps`` control steps and re-solved each step with GEKKO's MHE machinery (see
:mod:`gekko_tow.optimisation.estimation` for what is fitted to what).

* **Parameters** are FVs, one value over the window: the wind (three components), the drogue's
  C_D and C_L and the cable drag factor (the builders take them in place of the system's
  numbers).  ``STATUS=1`` frees those the settings estimate; ``DMAX`` bounds their change
  from one step to the next.
* **Measured variables** are CVs with ``FSTATUS=1``: ``WMEAS`` weights a residual, ``WMODEL`` the
  pull towards the previous solve's prediction, ``MEAS_GAP`` is the L1 dead-band (``EV_TYPE=1``;
  ``EV_TYPE=2`` squares the residuals).
* **The window** moves with ``TIME_SHIFT=1``: every variable starts from the previous solution one
  step on (the warm start; after a failed solve, ``TIME_SHIFT`` is the steps since the last one).
  Its grid is the readings' times t_{k-W} … t_k plus one step beyond, t_k + Δ, a one-step
  prediction: the estimate is the solution at t_k.
* **The measurement history** is the window's readings, given as the CVs' values before each
  solve, with APM's own history file (``est.meas``) removed so that it reads them.  APM's own
  way — each solve's ``MEAS`` appended to the history it keeps — fits a reading taken at t_k at the
  newest step's interior collocation nodes too (seen in ``est.meas``: with NODES=3 a GNSS
  position also at t_k − Δ/2, 14 m off at 28 m/s) and the fits degraded step by step (measured:
  objective 400 → 710 in 8 noise-free steps, then failed solves).  APM never fits the grid's last
  point (it flags it bad), hence the prediction point beyond t_k.
* **The input**, the mothership's measured acceleration (eq. 12), is an MV with STATUS 0 given the
  window's readings (linear between them, MV_TYPE=1, as the plant's command is; held beyond t_k).
* **The state at the window's start** is free (``free_initial``): the window's readings decide it.

Starting: the estimator reads ``window_steps + 1`` readings before its first estimate (returning
the prior, without a cable state, meanwhile), then runs a COLDSTART pass (every FV and initial
state fixed: a simulation driven by the measured accelerations from the first reading, the wind at
the window's mean wind triangle) before the first MHE solve.
"""
from __future__ import annotations

import contextlib
import os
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
        self.points = settings.window_steps + 2  # the readings' times and a prediction step
        self.readings: deque = deque(maxlen=self.points - 1)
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
        s, m = self.settings, self.m
        cv = m.CV(value=0.0)
        m.Equation(cv == expression)
        weight = 1.0 / sigma if s.ev_type == 1 else 1.0 / sigma ** 2
        cv.FSTATUS, cv.WMEAS, cv.WMODEL = 0, weight, s.wmodel * weight
        if s.ev_type == 1:
            cv.MEAS_GAP = s.gap_sigmas * sigma
        return cv

    def _build(self, first: Readings) -> None:
        """The model, its measured variables those the first reading carries."""
        m, s, system = self.m, self.settings, self.system
        size, links = self.points, system.cable.links
        m.time = np.arange(size) * s.step
        opts = m.options
        opts.IMODE, opts.EV_TYPE, opts.NODES, opts.MV_TYPE = 5, s.ev_type, s.nodes, 1
        opts.MAX_ITER, opts.SOLVER = s.max_iter, 3
        m.solver_options = ["mu_strategy adaptive"]
        prior, last = self.prior, self.last
        self.wind = tuple(self._fv(w, -50.0, 50.0, "wind", s.wind_dmax) for w in prior.wind)
        self.cd = self._fv(last.drogue_cd, 1e-3, 10.0, "drogue_cd", s.coefficient_dmax)
        self.cl = self._fv(last.drogue_cl, -10.0, 10.0, "drogue_cl", s.coefficient_dmax)
        self.factor = self._fv(last.cable_drag_factor, 0.05, 10.0, "cable_drag_factor", s.coefficient_dmax)
        zeros = np.zeros((3, size))
        self.ms = add_mothership(m, self.wind, zeros, zeros, zeros)
        joints = np.zeros((links, 3, size))
        self.cable = add_cable(m, system, self.model, self.wind, self.ms.position, self.ms.inertial_velocity,
                               joints, joints, None, Coefficients(self.cd, self.cl, self.factor))
        self.cvs = {"position": [self._measured(p, s.position_noise) for p in self.ms.position],
                    "velocity": [self._measured(v, s.velocity_noise) for v in self.ms.inertial_velocity],
                    "air_velocity": [self._measured(v, s.air_velocity_noise) for v in self.ms.air_velocity]}
        if first.drogue_position is not None:
            self.cvs["drogue_position"] = [self._measured(p, s.position_noise) for p in self.cable.positions[-1]]
        if first.tension is not None:
            self.cvs["tension"] = [self._measured(self.cable.forces.tension[0], s.tension_noise)]
        self.states = [*self.ms.position, *self.ms.air_velocity,
                       *(x for joint in (*self.cable.positions, *self.cable.velocities) for x in joint)]
        self.built = True

    @staticmethod
    def _read(readings: Readings, name: str) -> np.ndarray:
        value = {"position": readings.mothership_position, "velocity": readings.mothership_velocity,
                 "air_velocity": readings.air_velocity, "drogue_position": readings.drogue_position,
                 "tension": None if readings.tension is None else [readings.tension]}[name]
        if value is None:
            raise ScenarioError(f"readings at t = {readings.time:g} s lack the {name.replace('_', ' ')} the "
                                f"estimator was started with")
        return np.asarray(value, dtype=float)

    def _initialise(self, history: list) -> None:
        """The first window's values: the readings as measurement history and as the states' guess,
        the wind FVs at the window's mean wind triangle (ground minus air velocity) for the wind
        estimated (else the prior's), the cable quasi-static behind the mothership in that wind."""
        wind = np.array(self.prior.wind, dtype=float)
        if "wind" in self.settings.estimate:
            wind = np.mean([r.wind_triangle for r in history], axis=0)
            for fv, w in zip(self.wind, wind):
                fv.value = float(w)
        self._history(history)
        history = [*history, history[-1]]  # the prediction point's guess
        positions = np.array([r.mothership_position for r in history]).T
        velocities = np.array([r.mothership_velocity for r in history]).T
        for var, values in zip(self.ms.position, positions):
            var.value = values
        for var, values in zip(self.ms.air_velocity, velocities - wind[:, None]):
            var.value = values
        cables = [quasi_static_cable(self.system, self.model, r.mothership_position, r.mothership_velocity, wind)
                  for r in history]
        for j, (pos, vel) in enumerate(zip(self.cable.positions, self.cable.velocities)):
            for i in range(3):
                pos[i].value = np.array([c.positions[j, i] for c in cables])
                vel[i].value = np.array([c.velocities[j, i] for c in cables])

    def _history(self, window: list) -> None:
        """The window's readings as the measured variables' history, for APM to read afresh (its
        own file removed); the prediction point's value is not fitted (APM flags it bad)."""
        with contextlib.suppress(FileNotFoundError):
            os.remove(os.path.join(self.m._path, "est.meas"))
        for name, cvs in self.cvs.items():
            series = np.array([self._read(r, name) for r in window]).T
            for cv, values in zip(cvs, series):
                cv.value = np.append(values, values[-1])
                cv.MEAS = float(values[-1])

    def _drive(self, window: list) -> None:
        """The measured accelerations over the window drive the mothership (eq. 12), the newest
        held over the prediction step."""
        accelerations = np.array([r.mothership_acceleration for r in [*window, window[-1]]]).T
        for a, values in zip(self.ms.acceleration, accelerations):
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
        """One step's solve (after a COLDSTART pass the first time); its iterations."""
        m, s, window = self.m, self.settings, list(self.readings)
        iterations, budget = 0, s.time_budget
        if not self.started:
            budget = max(budget, s.first_time_budget)
            self._initialise(window)
            self._drive(window)
            m.options.COLDSTART, m.options.TIME_SHIFT = 1, 0
            iterations += solve(m, keep_folder=True, max_time=budget).iterations or 0
            m.options.COLDSTART, self.since = 0, 0  # the pass's solution is on this window
            for x in self.states:
                m.free_initial(x)
            for cvs in self.cvs.values():
                for cv in cvs:
                    cv.FSTATUS = 1
            self.started = True
        else:  # the window moves on by the steps since the last solution (more than one after a failure)
            m.options.TIME_SHIFT = self.since
        self._history(window)
        self._drive(window)
        report = solve(m, keep_folder=True, max_time=budget)
        self.solves, self.since = self.solves + 1, 0
        return iterations + (report.iterations or 0)

    def _estimate(self, readings: Readings, elapsed: float, iterations) -> MovingHorizonEstimate:
        ms, cable = self.ms, self.cable
        now = -2  # t_k: the grid's last point is the prediction step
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
