"""The receding-horizon controller on GEKKO: the IMODE 6 model built once and re-solved each step
with GEKKO's own MPC machinery (TIME_SHIFT, MEAS/FSTATUS bias, TR_INIT reference trajectories);
see :mod:`gekko_tow.optimisation.closed_loop`."""
from __future__ import annotations

import shutil
import time

import numpy as np

from ....errors import SolveError
from ....model.cable import Coefficients
from ...control import MEASURED_CVS, ClosedLoopSettings, Measurement, PlanFollower, StepRecord
from ...guess import Guess
from ...margins import backoff_margins
from ...problem import MPCTuning, TrackingProblem
from ...transcription import dead_bands, tr_init_at
from .runner import new_model, solve
from .transcription import build


class Controller(PlanFollower):
    """The IMODE 6 model built once, solved from a first guess, then re-solved each step.

    The arguments are :func:`~gekko_tow.optimisation.closed_loop.controller_for`'s; :meth:`close`
    (or the context manager) removes its run folder.
    """

    def __init__(self, problem: TrackingProblem, tuning: MPCTuning, settings: ClosedLoopSettings, guess: Guess):
        self.problem, self.tuning, self.settings = problem, tuning, settings
        self.backoff = backoff_margins(problem, settings.backoff, settings.gusts)
        self.times = problem.solve_times
        self.m = new_model("tow_closed_loop")
        try:
            m = self.m
            self.gusts, self.decay, joint_wind = None, None, None
            if settings.wind != "mean":
                self.gusts = [tuple(m.Param(value=0.0) for _ in range(3))
                              for _ in range(problem.system.cable.links + 1)]
                if settings.gust_memory is not None:
                    self.decay = m.Var(value=self._decay_profile())
                    m.Equation(settings.gust_memory * self.decay.dt() == -self.decay)
                decay = 1.0 if self.decay is None else self.decay
                joint_wind = [tuple(m.Intermediate(w + g * decay) for w, g in zip(problem.wind, gust))
                              for gust in self.gusts]
            self.targets = None if settings.offset_time is None else \
                tuple(m.Param(value=np.zeros(self.times.size)) for _ in range(3))  # −R(t) d, offset-free tracking
            # an adapting model's drogue C_D, C_L and cable drag factor: Params set each re-solve
            self.adapted = Coefficients(*(m.Param(value=v) for v in self.coefficients())) if settings.adapt else None
            self.built = build(m, problem, tuning, guess, None, joint_wind, self.backoff, self.targets, self.adapted)
            self.bands = dead_bands(problem, tuning, self.backoff)
            for name in MEASURED_CVS:
                self.built.cvs[name].FSTATUS = 0  # no measurement before the first re-solve
            self._states = self._state_vars()
            self.first = self._first_solve(guess)
        except BaseException:
            self.close()
            raise

    # -- the model's variables ------------------------------------------------------------
    def _state_vars(self) -> dict:
        ms, cable = self.built.mothership, self.built.cable
        out = {f"p{i}": v for i, v in enumerate(ms.position)}
        out.update({f"v{i}": v for i, v in enumerate(ms.air_velocity)})
        for j, (pos, vel) in enumerate(zip(cable.positions, cable.velocities)):
            out.update({f"j{j}p{i}": v for i, v in enumerate(pos)})
            out.update({f"j{j}v{i}": v for i, v in enumerate(vel)})
        return out

    def _snapshot(self) -> None:
        self.plan = np.array([np.array(list(a.value), dtype=float) for a in self.built.mothership.acceleration])
        self._last = {key: np.array(list(var.value), dtype=float) for key, var in self._states.items()}

    def _first_solve(self, guess: Guess) -> StepRecord:
        """COLDSTART pass (MVs fixed at the guess) and the optimisation, as solve_trajectory."""
        m, budget = self.m, max(self.settings.time_budget, self.tuning.max_time)
        start = time.perf_counter()
        iterations, status, fallback = 0, "", False
        try:
            m.options.COLDSTART = 1
            iterations += solve(m, keep_folder=True, max_time=budget).iterations
            for a, values in zip(self.built.mothership.acceleration, guess.accelerations):
                a.value = values  # a solve leaves u[0] at 1.0 otherwise
            m.options.COLDSTART, m.options.TIME_SHIFT = 0, 0
            report = solve(m, keep_folder=True, max_time=budget)
            iterations += report.iterations
            status = report.status
            self._snapshot()
        except SolveError as err:
            m.options.COLDSTART = 0
            status, fallback = f"failed: {err.status}", True
            iterations += err.iterations or 0
            self.plan = np.array(guess.accelerations, dtype=float)  # fly the guess (a flyable loiter)
            self._last = {key: np.array(list(var.value), dtype=float) for key, var in self._states.items()}
        m.options.TIME_SHIFT = 1
        m.solver_options = list(self.settings.solver_options)
        self.plan_step = 0
        return StepRecord(0.0, time.perf_counter() - start, iterations, status, fallback, np.nan,
                          self.plan[:, 0], self.plan[:, 1], self.joint_wind(None))

    # -- one control step -------------------------------------------------------------------
    def planned_drogue(self, step: int) -> np.ndarray:
        """The model's drogue at control step ``step`` in the plan being flown (see :class:`PlanFollower`)."""
        drogue = len(self.built.cable.positions) - 1
        return np.array([self.shifted(self._last[f"j{drogue}p{i}"], step - self.plan_step)[0] for i in range(3)])

    def _decay_profile(self) -> np.ndarray:
        return np.exp(-self.times / self.settings.gust_memory)

    def update(self, step: int, measurement: Measurement, wind=None, parameters: dict | None = None) -> StepRecord:
        """Re-solve at control step ``step`` (see :meth:`PlanFollower.update`)."""
        m, settings = self.m, self.settings
        if self.adapted is not None:
            for param, value in zip(self.adapted, self.coefficients(parameters)):
                param.value = value
        shift = step - self.plan_step
        model_wind = self.joint_wind(wind)
        if self.gusts is not None:
            for params, joint in zip(self.gusts, model_wind - np.asarray(self.problem.wind)):
                for param, g in zip(params, joint):
                    param.value = float(g)
        if self.decay is not None:
            self.decay.value = self._decay_profile()  # d(0) = 1 at every t_k (TIME_SHIFT moved it)
        first = {f"p{i}": measurement.mothership_position[i] for i in range(3)}
        air_model = measurement.mothership_velocity - model_wind[0]
        first.update({f"v{i}": air_model[i] for i in range(3)})
        for j in range(measurement.cable.positions.shape[0]):
            first.update({f"j{j}p{i}": measurement.cable.positions[j, i] for i in range(3)})
            first.update({f"j{j}v{i}": measurement.cable.velocities[j, i] for i in range(3)})
        for key, var in self._states.items():
            values = self.shifted(self._last[key], shift)
            values[0] = first[key]
            var.value = values
        for a, plan in zip(self.built.mothership.acceleration, self.plan):
            a.value = self.shifted(plan, shift)
        self.built.clock.value = measurement.time + self.times
        drogue_bias, target = self.target_shift(step, measurement)
        if self.targets is not None:
            for param, values in zip(self.targets, target):
                param.value = values
        cvs = self.built.cvs
        measured = measurement.measured_cvs()
        for name, value in measured.items():
            cvs[name].MEAS = value
            cvs[name].FSTATUS = settings.feedback
        for name, cv in cvs.items():  # the reference trajectory opens only for a CV outside its band
            y0 = self.shifted(np.array(list(cv.value), dtype=float), shift)[0]
            y0 += settings.feedback * (measured[name] - y0) if name in measured else 0.0
            cv.TR_INIT = tr_init_at(self.bands[name], y0, self.tuning)

        def attempt():
            report = solve(m, keep_folder=True, max_time=settings.time_budget, max_iter=settings.max_iter)
            return report, self._snapshot
        return self.resolved(step, measurement.time, model_wind, attempt, drogue_bias)

    def close(self) -> None:
        """Remove the GEKKO run folder."""
        shutil.rmtree(self.m._path, ignore_errors=True)
