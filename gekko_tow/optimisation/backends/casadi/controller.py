"""The receding-horizon controller on the compiled NLP: built once, re-solved each control step
from the measured state with everything that changes passed as parameters and bounds.

It does what GEKKO's controller does with GEKKO's own mechanisms, by the same rules
(:mod:`gekko_tow.optimisation.transcription`): the previous plan shifted by the steps since it
was made is the warm start, primal and dual (TIME_SHIFT); a_m(t_k) is fixed at the value being
flown, so DCOST and DMAX count the first move from it; the measured airspeed and flight-path
angle bias their CVs over the horizon by ``feedback`` × (measured − predicted) (MEAS, FSTATUS);
with TR_INIT > 0 each CV's reference trajectory starts from its biased value at t_k; the wind at
every point is the mean plus the measured gust times its forecast decay (T ḋ = −d collocated).
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ....errors import SolveError
from ...control import MEASURED_CVS, ClosedLoopSettings, Measurement, PlanFollower, StepRecord
from ...guess import Guess
from ...margins import backoff_margins
from ...problem import MPCTuning, TrackingProblem
from ...transcription import first_order, node_times
from .nlp import Structure, compiled
from .transcription import (
    coldstart,
    cvs_at,
    imajor,
    initial_point,
    run,
    solution,
    state_matrix,
)
from .transcription import parameters as parameter_vector

# A warm start from the shifted optimum, multipliers included: IPOPT starts near the central path.
WARM_START = (("warm_start_init_point", "yes"), ("warm_start_bound_push", 1e-6),
              ("warm_start_mult_bound_push", 1e-6), ("mu_init", 1e-4))


class Controller(PlanFollower):
    """The compiled horizon NLP, solved from a first guess, then re-solved each step.

    The arguments are :func:`~gekko_tow.optimisation.closed_loop.controller_for`'s; the settings'
    ``max_iter``, ``time_budget`` and ``solver_options`` hold for every solve, the first included
    (the solver is compiled once with them).
    """

    def __init__(self, problem: TrackingProblem, tuning: MPCTuning, settings: ClosedLoopSettings, guess: Guess):
        self.problem, self.tuning, self.settings = problem, tuning, settings
        self.backoff = backoff_margins(problem, settings.backoff, settings.gusts)
        self.times = problem.solve_times
        resolve = dataclasses.replace(tuning, solver_options=tuple(settings.solver_options))
        structure = Structure.of(problem, resolve, settings.max_iter, settings.time_budget)
        self.cold, self.nlp = compiled(structure), compiled(structure.with_options(WARM_START, expand=True))
        points = node_times(self.times, tuning.nodes).size
        self.decay = np.ones(points) if settings.gust_memory is None else \
            imajor(first_order(1.0, 0.0, settings.gust_memory, self.times, tuning.nodes))
        self.first = self._first_solve(guess)

    def _first_solve(self, guess: Guess) -> StepRecord:
        """The COLDSTART pass (a_m fixed at the guess) and the optimisation, as solve_trajectory."""
        nlp, problem = self.cold, self.problem
        start = time.perf_counter()
        states = state_matrix(guess.frame, problem.wind, problem.system.cable.links)
        accelerations = np.asarray(guess.accelerations, dtype=float)
        init = initial_point(nlp, self.times, states, accelerations)
        p = parameter_vector(nlp, problem, self.tuning, y0=self._cvs(states[:, 0], accelerations[:, 0], None),
                       backoff=self.backoff)
        iterations, status, fallback = 0, "", False
        try:
            start_z, pre = coldstart(nlp, init, p)
            iterations += pre.iterations
            bounds = nlp.bounds(start=states[:, 0], first_move=accelerations[:, 0], moves=None, periodic=False)
            out, report = run(nlp.solver, start_z, p, bounds)
            iterations += report.iterations
            status = report.status
            self._keep(out)
        except SolveError as err:
            status, fallback = f"failed: {err.status}", True
            iterations += err.iterations or 0
            self.plan = accelerations.copy()  # fly the guess (a flyable loiter)
            self.z = nlp.pack("x", init)
            self.lam_x, self.lam_g = np.zeros(nlp.size_x), np.zeros(nlp.size_g)
        self.plan_step = 0
        return StepRecord(0.0, time.perf_counter() - start, iterations, status, fallback, np.nan,
                          self.plan[:, 0], self.plan[:, 1], self.joint_wind(None))

    def _keep(self, out: dict) -> None:
        self.z = np.asarray(out["x"]).ravel()
        self.lam_x, self.lam_g = np.asarray(out["lam_x"]).ravel(), np.asarray(out["lam_g"]).ravel()
        self.plan = self.nlp.unpack("x", self.z, "U").copy()

    def planned_drogue(self, step: int) -> np.ndarray:
        """The model's drogue at control step ``step`` in the plan being flown (see :class:`PlanFollower`)."""
        drogue = solution(self.nlp, self.problem, self.z)["joint_positions"][-1]
        return drogue[:, min(step - self.plan_step, drogue.shape[1] - 1)]

    def _cvs(self, x0: np.ndarray, a0: np.ndarray, wind, coefficients=None) -> np.ndarray:
        """The CVs at t_k of state ``x0`` flying ``a0`` in ``wind`` (joints 0..N; None: the mean)."""
        return cvs_at(self.cold, x0, a0, self.joint_wind(wind), coefficients)

    def _point_wind(self, model_wind: np.ndarray) -> np.ndarray:
        """The wind at every point and joint, (points, N+1, 3): mean + gust × decay."""
        mean = np.asarray(self.problem.wind, dtype=float)
        gust = model_wind - mean[None, :]
        return mean[None, None, :] + self.decay[:, None, None] * gust[None, :, :]

    def update(self, step: int, measurement: Measurement, wind=None, parameters: dict | None = None) -> StepRecord:
        """Re-solve at control step ``step`` (see :meth:`PlanFollower.update`)."""
        nlp, settings = self.nlp, self.settings
        coefficients = self.coefficients(parameters)
        shift = step - self.plan_step
        model_wind = self.joint_wind(wind)
        cable = measurement.cable
        x0 = np.concatenate([measurement.mothership_position, measurement.mothership_velocity - model_wind[0],
                             cable.positions.ravel(), cable.velocities.ravel()])
        a0 = self.command(step)[0]
        predicted = self._cvs(x0, a0, model_wind, coefficients)
        measured = measurement.measured_cvs()
        bias = np.array([settings.feedback * (measured[name] - y) if name in MEASURED_CVS else 0.0
                         for name, y in zip(nlp.structure.cv_names, predicted)])
        drogue_bias, target = self.target_shift(step, measurement)
        p = parameter_vector(nlp, self.problem, self.tuning, offset=measurement.time,
                       joint_wind=self._point_wind(model_wind), y0=predicted + bias, bias=bias,
                       backoff=self.backoff, target_shift=target, coefficients=coefficients)
        z = nlp.shifted("x", self.z, shift)
        z[nlp.x_slices["x0"][0]] = x0

        def attempt():
            out, report = run(nlp.solver, z, p, nlp.bounds(start=x0, first_move=a0, moves=None, periodic=False),
                              lam_x=nlp.shifted("x", self.lam_x, shift), lam_g=nlp.shifted("g", self.lam_g, shift),
                              label=f"re-solve at {measurement.time:g} s")
            return report, lambda: self._keep(out)
        return self.resolved(step, measurement.time, model_wind, attempt, drogue_bias)
