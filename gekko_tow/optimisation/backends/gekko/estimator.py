"""The moving-horizon estimator on GEKKO (IMODE 5): the controller's 2-link model built once over
a window of ``window_steps`` control steps and re-solved each step with GEKKO's MHE machinery (see
:mod:`gekko_tow.optimisation.estimation` for what is fitted to what).

* **Parameters** are FVs, one value over the window: the wind (three components), the drogue's
  C_D and C_L and the cable drag factor (the builders take them in place of the system's
  numbers).  ``STATUS=1`` frees those the settings estimate; ``DMAX`` bounds their change
  from one step to the next, and an objective term, their arrival cost, weighs it (FVs have no
  DCOST).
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

import numpy as np

from ....model.cable import Coefficients
from ....model.state import CableState
from ....simulation.sensors import Readings
from ...estimation import PARAMETER_BOUNDS, MovingHorizonEstimate
from ...window import WindowEstimator
from .builder import add_cable, add_mothership
from .runner import new_model, solve


def _values(var) -> np.ndarray:
    return np.array(list(var.value), dtype=float)


class Estimator(WindowEstimator):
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

    def __init__(self, system, model, settings, prior):
        super().__init__(system, model, settings, prior)
        self.points = settings.window_steps + 2  # the readings' times and a prediction step
        self.m = new_model("tow_mhe")
        self.started = False
        self.centres: list = []  # (FV, Param of its last estimate) of the arrival cost

    # -- the model -------------------------------------------------------------------------
    def _fv(self, value: float, name: str):
        """An FV of parameter ``name``; an estimated one gets its arrival cost about the last
        solution's value (a Param that :meth:`_solve` sets to the FV's value before each solve)."""
        s, m = self.settings, self.m
        fv = m.FV(value=value, lb=PARAMETER_BOUNDS[name][0], ub=PARAMETER_BOUNDS[name][1])
        fv.STATUS = int(name in s.estimate)
        fv.FSTATUS, fv.DMAX = 0, s.dmax(name)
        if fv.STATUS and s.change_cost > 0:
            # GEKKO's FVs have no DCOST; APM sums an objective over every node after the first, so
            # the term is divided by their count to weigh change_cost · (Δθ / DMAX)² once.
            last = m.Param(value=value)
            nodes = (self.points - 1) * (s.nodes - 1)
            m.Minimize(s.change_cost / (nodes * s.dmax(name) ** 2) * (fv - last) ** 2)
            self.centres.append((fv, last))
        return fv

    def _measured(self, expression, name: str):
        s, m = self.settings, self.m
        cv = m.CV(value=0.0)
        m.Equation(cv == expression)
        weight = s.weights[name]
        cv.FSTATUS, cv.WMEAS, cv.WMODEL = 0, weight, s.wmodel * weight
        if s.ev_type == 1:
            cv.MEAS_GAP = s.gap_sigmas * s.sigmas[name]
        return cv

    def _start(self, first: Readings) -> None:
        """The model, its measured variables those the first reading carries."""
        m, s, system = self.m, self.settings, self.system
        size, links = self.points, system.cable.links
        m.time = np.arange(size) * s.step
        opts = m.options
        opts.IMODE, opts.EV_TYPE, opts.NODES, opts.MV_TYPE = 5, s.ev_type, s.nodes, 1
        opts.MAX_ITER, opts.SOLVER = s.max_iter, 3
        m.solver_options = ["mu_strategy adaptive"]
        prior, last = self.prior, self.last
        self.wind = tuple(self._fv(w, "wind") for w in prior.wind)
        self.cd = self._fv(last.drogue_cd, "drogue_cd")
        self.cl = self._fv(last.drogue_cl, "drogue_cl")
        self.factor = self._fv(last.cable_drag_factor, "cable_drag_factor")
        zeros = np.zeros((3, size))
        self.ms = add_mothership(m, self.wind, zeros, zeros, zeros)
        joints = np.zeros((links, 3, size))
        self.cable = add_cable(m, system, self.model, self.wind, self.ms.position, self.ms.inertial_velocity,
                               joints, joints, None, Coefficients(self.cd, self.cl, self.factor))
        expressions = {"position": self.ms.position, "velocity": self.ms.inertial_velocity,
                       "air_velocity": self.ms.air_velocity, "drogue_position": self.cable.positions[-1],
                       "tension": [self.cable.forces.tension[0]]}
        self.cvs = {name: [self._measured(x, name) for x in expressions[name]] for name in self.measured}
        self.states = [*self.ms.position, *self.ms.air_velocity,
                       *(x for joint in (*self.cable.positions, *self.cable.velocities) for x in joint)]

    def _initialise(self, history: list) -> None:
        """The first window's values (:meth:`WindowEstimator.first_guess`) as measurement history
        and as the states' and FVs' guess."""
        wind, positions, air_velocities, cables = self.first_guess(history)
        positions, air_velocities = (np.column_stack([x, x[:, -1]]) for x in (positions, air_velocities))
        cables = [*cables, cables[-1]]  # the prediction point's guess: the last reading's
        if "wind" in self.settings.estimate:
            for fv, w in zip(self.wind, wind):
                fv.value = float(w)
        self._history(history)
        for var, values in zip(self.ms.position, positions):
            var.value = values
        for var, values in zip(self.ms.air_velocity, air_velocities):
            var.value = values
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
            series = self.series(window, name)
            for cv, values in zip(cvs, series):
                cv.value = np.append(values, values[-1])
                cv.MEAS = float(values[-1])

    def _drive(self, window: list) -> None:
        """The measured accelerations over the window drive the mothership (eq. 12), the newest
        held over the prediction step."""
        measured = self.accelerations(window)
        accelerations = np.column_stack([measured, measured[:, -1]])
        for a, values in zip(self.ms.acceleration, accelerations):
            a.value = values

    # -- one step ----------------------------------------------------------------------------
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
        for fv, last in self.centres:  # the last solution's (or the first guess's) parameters
            last.value = float(_values(fv)[-1])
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

    def close(self) -> None:
        """Remove the GEKKO run folder."""
        shutil.rmtree(self.m._path, ignore_errors=True)
