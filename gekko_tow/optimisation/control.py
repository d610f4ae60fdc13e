"""What a receding-horizon controller is told and what it reports, whichever back end solves it.

:class:`ClosedLoopSettings` (how it runs), :class:`Measurement` (what it measures at t_k),
:class:`StepRecord` (one control step) and :class:`PlanFollower`, the plan each back end's
``Controller`` keeps and flies: the newest plan of a_m, shifted by the steps since it was made
(held at its last value beyond its horizon) when a re-solve is not used.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from ..checks import BACKOFF, OFFSET_TIME, SOLVER_OPTIONS, Flag, OrNone
from ..errors import ScenarioError, ScenarioValueError, SolveError
from ..model.cable import Coefficients
from ..model.state import CableState
from ..simulation.plant import Plant, PlantState, resample_cable
from ..simulation.turbulence import DrydenScales
from .offset import DEFAULT_OFFSET_TIME, MIN_OFFSET_STEPS, DrogueBias
from .problem import MPCTuning

WIND_MODES = ("mean", "estimate", "air_data", "true")
ADAPTED = Coefficients("drogue_cd", "drogue_cl", "cable_drag_factor")
"""The estimate's parameters an adapting controller takes on (:attr:`ClosedLoopSettings.adapt`), by
their names in an :class:`~gekko_tow.optimisation.estimators.Estimate`'s ``parameters``."""
CONTROLLER_TUNING = MPCTuning(tr_init=2, tau=5.0)
"""The controller's default tuning: the optimiser's, except that a CV measured outside its band
is led back onto it from the value measured (TR_INIT=2 with TR_OPEN=0, at that solve) with
TAU = 5 s; one inside keeps its band (:func:`~gekko_tow.optimisation.transcription.tr_init_at`).
With the full band from t_k (TR_INIT=0) a gust that takes V_a or γ_a out of its band makes the
10⁵-weighted penalty outweigh tracking, and the controller chases the gust: in moderate
turbulence it tracked no better than the open-loop plan (README, closed loop)."""
SETTLE_TIME = 20.0  # s: the start transient (a fly-in state is not on the path's velocity) is over by then
MEASURED_CVS = ("airspeed", "flight_path_angle")
DEFAULT_BACKOFF = 0.5
"""k of :attr:`ClosedLoopSettings.backoff`, measured (``benchmarks/backoff.py``, the orbit, 3 seeds):
in moderate turbulence k = 0.5 keeps the closed loop's RMS (11.7 m against 11.7 m at k = 0 and
13.2 m open loop) and cuts its time outside a limit from 14.5 % to 8.7 % (open loop 17 %); k ≥ 0.75
reaches ≤ 5 % but tracks no better than the open loop (docs/tutorials/turbulence.md)."""


@dataclass(frozen=True)
class ClosedLoopSettings:
    """How the receding-horizon controller runs.

    Parameters
    ----------
    horizon : float
        Prediction horizon, s (a whole number of control steps ≥ 2).
    wind : {"mean", "estimate", "air_data", "true"}
        What the controller's model takes as the wind (see the module docstring).
    wind_filter : float
        Time constant of the wind estimate's low-pass, s.
    time_budget : float
        Wall time a re-solve may take, s; beyond it the previous plan is flown.
    max_iter : int
        IPOPT iterations per re-solve.
    feedback : float
        FSTATUS of the measured CVs (0: no bias feedback, 1: full).
    gust_memory : float or None
        Time constant, s, over which the model expects the measured gust to die out over the
        horizon; None holds it (see the module docstring).
    solver_options : tuple of str
        IPOPT options of the re-solves (the first solve keeps the optimiser's).
    backoff : float
        k: the controller plans against every band tightened by k·σ at each end, σ the spread
        gusts give that variable (:mod:`~gekko_tow.optimisation.margins`); 0: the true bands
        (default :data:`~gekko_tow.optimisation.control.DEFAULT_BACKOFF`).
    gusts : DrydenScales or None
        The turbulence σ is sized for; None: calm (no back-off), except that
        :func:`~gekko_tow.optimisation.closed_loop.fly_closed_loop` takes the plant's.
    offset_time : float or None
        T_d, s: offset-free tracking, the drogue's bias (the plant's minus the model's
        prediction) low-passed with this time constant and aimed away
        (:mod:`~gekko_tow.optimisation.offset`; at least two control steps); None: none
        (default :data:`~gekko_tow.optimisation.offset.DEFAULT_OFFSET_TIME`).
    adapt : bool
        The controller's model takes the estimator's drogue C_D, C_L and cable drag factor
        (:data:`ADAPTED`, whichever the estimate gives) at every re-solve, in place of the
        system's; False: the system's always.
    """

    horizon: float = 30.0
    wind: str = "estimate"  # the README's closed-loop tables: the mothership's wind, 5 s low-pass
    wind_filter: float = 5.0
    time_budget: float = 60.0
    max_iter: int = 200
    feedback: float = 1.0
    gust_memory: float | None = None
    solver_options: tuple = ("mu_strategy adaptive",)
    backoff: float = DEFAULT_BACKOFF
    gusts: DrydenScales | None = None
    offset_time: float | None = DEFAULT_OFFSET_TIME
    adapt: bool = False

    def __post_init__(self):
        if self.wind not in WIND_MODES:
            raise ScenarioError(f"closed-loop wind = {self.wind!r}: must be one of {', '.join(WIND_MODES)}")
        for name in ("horizon", "wind_filter", "time_budget"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (np.isfinite(value)
                                                                                      and value > 0):
                raise ScenarioError(f"closed-loop {name} = {value!r} s: must be a finite number > 0")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ScenarioError(f"closed-loop max_iter = {self.max_iter!r}: must be an integer >= 1")
        if isinstance(self.feedback, bool) or not isinstance(self.feedback, (int, float)) \
                or not 0 <= self.feedback <= 1:
            raise ScenarioError(f"closed-loop feedback = {self.feedback!r}: must be in [0, 1]")
        memory = self.gust_memory
        if memory is not None and (isinstance(memory, bool) or not isinstance(memory, (int, float))
                                   or not (np.isfinite(memory) and memory > 0)):
            raise ScenarioError(f"closed-loop gust_memory = {memory!r} s: must be None (hold the gust) "
                                f"or a finite number > 0")
        object.__setattr__(self, "solver_options", SOLVER_OPTIONS.check(
            "ClosedLoopSettings.solver_options", self.solver_options, ScenarioValueError))
        object.__setattr__(self, "backoff", BACKOFF.check("ClosedLoopSettings.backoff", self.backoff,
                                                          ScenarioValueError))
        if self.gusts is not None and not isinstance(self.gusts, DrydenScales):
            raise ScenarioValueError("ClosedLoopSettings.gusts", self.gusts, "is not DrydenScales or None")
        object.__setattr__(self, "offset_time", OrNone(OFFSET_TIME).check(
            "ClosedLoopSettings.offset_time", self.offset_time, ScenarioValueError))
        object.__setattr__(self, "adapt", Flag().check("ClosedLoopSettings.adapt", self.adapt, ScenarioValueError))

    def check_step(self, step: float) -> None:
        """Refuse an ``offset_time`` shorter than :data:`~gekko_tow.optimisation.offset.MIN_OFFSET_STEPS`
        control steps of ``step`` s, in one line (the estimate must be slower than the loop).

        Parameters
        ----------
        step : float
            The control step Δ, s.

        Raises
        ------
        ScenarioValueError
            If ``offset_time`` is too short for ``step``.
        """
        if self.offset_time is not None and self.offset_time < MIN_OFFSET_STEPS * step - 1e-12:
            raise ScenarioValueError("ClosedLoopSettings.offset_time", self.offset_time,
                                     f"is out of range: must be >= {MIN_OFFSET_STEPS:g} control steps "
                                     f"({MIN_OFFSET_STEPS * step:g} s) and <= {OFFSET_TIME.high:g} s", "s")


@dataclass(frozen=True)
class Measurement:
    """What the controller measures at t_k: the mothership by GPS/INS and air data, the cable
    resampled to the controller's joints.  Velocities are inertial except ``air_velocity``."""

    time: float
    mothership_position: np.ndarray
    mothership_velocity: np.ndarray
    air_velocity: np.ndarray
    cable: CableState

    def measured_cvs(self) -> dict:
        """The CVs air data measure: V_a and γ_a of ``air_velocity``."""
        speed = float(np.linalg.norm(self.air_velocity))
        return {"airspeed": speed, "flight_path_angle": float(-np.arcsin(self.air_velocity[2] / speed))}

    @classmethod
    def of(cls, plant: Plant, state: PlantState, links: int) -> Measurement:
        return cls(state.time, state.mothership_position, state.mothership_velocity,
                   plant.air_velocity(state),
                   resample_cable(state.mothership_position, state.mothership_velocity, state.cable, links))


@dataclass(frozen=True)
class StepRecord:
    """One control step: when, how the solve went, what was flown."""

    time_s: float
    solve_time_s: float
    iterations: int | None
    status: str
    fallback: bool
    tracking_error_m: float
    command_start: np.ndarray
    command_end: np.ndarray
    wind: np.ndarray | None = None  # the wind the controller's model used at its joints 0..N, (N+1, 3) NED m/s
    solver_time_s: float = np.nan  # of solve_time_s, the solver's own (APM's SOLVETIME, IPOPT's t_wall)
    drogue_bias: np.ndarray | None = None  # d of the plan flown, (along, cross, down) m; None: no offset-free tracking


class PlanFollower:
    """The plan of a_m a controller flies: ``plan`` (3, T) on the horizon's time points, made at
    control step ``plan_step``; ``problem`` is the horizon problem."""

    @staticmethod
    def shifted(values: np.ndarray, shift: int) -> np.ndarray:
        """``values`` moved ``shift`` points earlier, the last one held."""
        tail = values[min(shift, values.size - 1):]
        return np.concatenate([tail, np.full(values.size - tail.size, values[-1])])

    def command(self, step: int) -> tuple[np.ndarray, np.ndarray]:
        """a_m at the start and end of control step ``step`` from the newest plan (shifted).

        Parameters
        ----------
        step : int

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            m/s², each (3,).
        """
        shift = step - self.plan_step
        plan = np.array([self.shifted(a, shift) for a in self.plan])
        return plan[:, 0], plan[:, 1]

    def joint_wind(self, wind) -> np.ndarray:
        """The wind at the controller's joints 0..N, (N+1, 3): ``wind`` (one vector or one per
        joint), or the problem's mean wind for None."""
        joints = self.problem.system.cable.links + 1
        return np.broadcast_to(np.asarray(self.problem.wind if wind is None else wind, dtype=float),
                               (joints, 3)).copy()

    def coefficients(self, parameters: dict | None = None) -> Coefficients:
        """The drogue's C_D, C_L and the cable drag factor the model flies with: the system's, each
        replaced by a finite estimate in ``parameters`` (named as :data:`ADAPTED`) when the
        settings adapt."""
        values = Coefficients.of(self.problem.system)
        if not self.settings.adapt or not parameters:
            return values
        return Coefficients(*(float(parameters[name]) if np.isfinite(parameters.get(name, np.nan)) else value
                              for name, value in zip(ADAPTED, values)))

    def step(self, step: int, measurement: Measurement, wind=None, parameters: dict | None = None) -> StepRecord:
        """The command for control step ``step``: at step 0 the first solve's (made when the
        controller was built, from its guess), after it :meth:`update`'s.

        Parameters
        ----------
        step : int
        measurement : Measurement
        wind : array_like (3,) or (N+1, 3), optional
            As :meth:`update` takes it.
        parameters : dict, optional
            The estimate's parameters, as :meth:`update` takes them.

        Returns
        -------
        StepRecord
        """
        if step:
            return self.update(step, measurement, wind, parameters)
        return self.first if self.settings.offset_time is None else \
            dataclasses.replace(self.first, drogue_bias=self.bias.value.copy())

    def update(self, step: int, measurement: Measurement, wind=None, parameters: dict | None = None) -> StepRecord:
        """Re-solve at control step ``step`` (t_k = ``measurement.time``) from ``measurement``.

        Parameters
        ----------
        step : int
        measurement : Measurement
        wind : array_like (3,) or (N+1, 3), optional
            The wind at the controller's joints 0..N (one vector: the same at all), when the
            settings ask for one; else the problem's wind.
        parameters : dict, optional
            The estimate's parameters: with ``settings.adapt`` the model takes those of
            :data:`ADAPTED` (:meth:`coefficients`).

        Returns
        -------
        StepRecord
            The command to fly (from this plan, or the previous one shifted on a fallback).
        """
        raise NotImplementedError  # each back end's Controller solves it its own way

    @cached_property
    def bias(self) -> DrogueBias:
        """d, the drogue's bias offset-free tracking removes (:mod:`~gekko_tow.optimisation.offset`)."""
        return DrogueBias(self.problem.path, self.problem.step, self.settings.offset_time)

    def target_shift(self, step: int, measurement: Measurement) -> tuple[np.ndarray | None, np.ndarray | None]:
        """d updated at control step ``step`` from ``measurement``'s drogue and the one predicted
        for it by the plan flown n steps before (:data:`~gekko_tow.optimisation.offset.PREDICTION_AGE`),
        and the desired path's shift −R(t) d at the horizon's time points t_k + τ, (3, T) NED m;
        (None, None) without offset-free tracking, which then costs a re-solve nothing."""
        if self.settings.offset_time is None:
            return None, None
        ahead = step + self.bias.prediction_steps - 1  # the plan being flown predicts it n steps ahead of its own
        self.bias.expect(ahead, self.planned_drogue(ahead))
        d = self.bias.proposed(step, measurement.time, measurement.cable.positions[-1])
        return d, self.bias.target_shift(d, measurement.time + self.problem.solve_times)

    def planned_drogue(self, step: int) -> np.ndarray:
        """The model's drogue at control step ``step`` in the plan being flown, (3,) NED m."""
        raise NotImplementedError  # each back end's Controller keeps its plan its own way

    def resolved(self, step: int, time_s: float, model_wind: np.ndarray, attempt: Callable,
                 bias: np.ndarray | None = None) -> StepRecord:
        """Run one re-solve, ``attempt() -> (SolveReport, adopt)``, and keep its plan (``adopt()``)
        unless it failed or overran the settings' time budget: then the previous plan flies on.
        ``bias``, the d the re-solve aimed with, is kept with its plan (held on a fallback)."""
        budget = self.settings.time_budget
        start = time.perf_counter()
        try:
            report, adopt = attempt()
            elapsed = time.perf_counter() - start
            iterations, status, solver_time = report.iterations, report.status, report.solver_time_s
            fallback = elapsed > budget
            if fallback:
                status = f"overran the {budget:g} s budget"
            else:
                adopt()
                self.plan_step = step
                if bias is not None:
                    self.bias.keep(bias)
        except SolveError as err:
            elapsed = time.perf_counter() - start
            iterations, status, fallback, solver_time = err.iterations, f"failed: {err.status}", True, np.nan
        a_start, a_end = self.command(step)
        return StepRecord(time_s, elapsed, iterations, status, fallback, np.nan, a_start, a_end, model_wind,
                          solver_time, None if self.settings.offset_time is None else self.bias.value.copy())

    def close(self) -> None:
        """Release what the solver holds (GEKKO: its run folder)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
