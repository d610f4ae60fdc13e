"""Receding-horizon MPC: the trajectory optimiser re-solved every control step, flying a plant.

The controller is the trajectory-generation model of :mod:`gekko_tow.optimisation.trajectory`
(2 links, one-sided spring, the paper's CV dead-bands with DCOST/DMAX on a_m) over a short
horizon, **built once**
in GEKKO (IMODE 6) and re-solved every control step Δ (the horizon's step) with GEKKO's own
MPC machinery:

* ``TIME_SHIFT=1``: every variable GEKKO keeps (the CVs, their reference trajectories and
  slacks, the MVs) starts from the previous solution shifted by one step.  The clock state
  (ṫ = 1) that drives the desired path shifts with it, so the path keeps its clock; it is
  nevertheless re-assigned t_k + τ every step, which stays right after a failed solve.
* **State re-initialisation from the measurement**: the first point of every state (the
  mothership's position and air velocity, the joints' positions and velocities) is set to
  the measured value, the rest of its horizon to the previous plan shifted (the warm start).
  The plant's cable has more links: the controller's joint j is the plant's cable at link
  index j·N_plant/N_controller, interpolated between joints (:func:`resample_cable`).  The
  mothership's air velocity is its measured ground velocity minus the controller's wind.
* **Measured CVs**: airspeed and air-mass flight-path angle, which the mothership's air data
  measure, get ``MEAS`` with ``FSTATUS`` (default 1): APM then adds BIAS = MEAS - model to
  their prediction over the horizon, so the dead-band holds the *measured* value — a gust
  that lasts (L_u / V_a ≈ 20 s at 100 m) is accounted for.  The heading rate is computed
  from the commanded a_m, there is nothing independent to measure, so its FSTATUS is 0.
* The first move of a_m from the value being flown is limited by DMAX, so the applied
  command is continuous; it is linear over each step (MV_TYPE=1).
* The CVs' dead-bands are approached, not imposed (:data:`CONTROLLER_TUNING`): at a solve
  where a CV's measured (biased) value is outside its band, its reference trajectory starts
  from that value and closes onto the band with time constant TAU (GEKKO's TR_INIT=2,
  TR_OPEN=0); inside, the band holds from t_k.  A gust takes V_a or γ_a out of its band
  at once and no command can undo that within a step; with the band imposed from t_k the
  10⁵-weighted excess outweighs tracking and the controller chases the gust.

What the controller knows of the wind (``ClosedLoopSettings.wind``):

* ``"mean"``: the mean wind of the scenario.
* ``"estimate"`` (default): the mothership's ground velocity minus its air velocity (the true wind at
  the mothership) through a first-order low-pass of time constant ``wind_filter``, sampled
  every 0.1 s, taken as the wind all along the cable.
* ``"air_data"``: the same at the mothership and, from air data on the drogue (its ground
  velocity minus its air-relative velocity), at the drogue; the joints between take the
  blend of the two by their place along the cable.
* ``"true"``: the plant's true wind at each of the controller's joints at t_k, unfiltered.
  No vehicle measures this; it is the bound on what knowing the present wind can give.

Except for ``"mean"`` the wind at joint j (0 = the mothership, eq. 11 and the cable's drag) is
the mean wind plus the measured gust g_j (three GEKKO Params per joint, set before each solve)
times a decay d(τ) over the horizon: d = 1 holds the gust (``gust_memory=None``), or
T ḋ = -d, d(0) = 1 (``gust_memory=T``) forecasts it as a Gauss–Markov gust's expected value,
which falls off over the time the vehicle takes to cross the gust's scale (Dryden:
L/V ≈ 7 s vertically and 19 s along track for 14 m/s at 100 m).

Faults: a solve that fails, or takes longer than ``time_budget`` (GEKKO's MAX_TIME kills it,
or it returns late), is not used: the previous plan is flown on, shifted by the steps since
it was made (held at its last value beyond its horizon), and the step is counted as a
fallback.  The loop never stops on a solver failure; it stops only when the plant goes
non-physical (:class:`~gekko_tow.errors.NonPhysicalPlant`), keeping the flight so far.

The solve is instantaneous in simulated time (the state measured at t_k is flown from t_k):
whether it could run in real time is what the real-time factor, solve time / Δ, says.

The loop is parts a user can swap (:mod:`gekko_tow.optimisation.estimators`): sensors, an
estimator, the controller and the plant, each with a ``step``.  :func:`fly_closed_loop` is::

    flight = Flight(plant, start.plant_state, problem.path, problem.step)
    with start.controller(problem, tuning, settings) as controller:
        for k in range(steps):
            estimate = estimator.step(sensors.step(flight.state), flight.flown)
            record = controller.step(k, estimate.measurement, estimate.wind, estimate.parameters)
            if not flight.fly(record, estimate):  # the plant went non-physical
                break
    result = flight.result("closed loop", plant_bands(problem, plant))
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from ..checks import HORIZON, STEP, Flag, Instance, typed_arguments
from ..errors import LimitsViolated, NonPhysicalPlant, ScenarioError, ScenarioValueError
from ..model.paths import DesiredPath, sample
from ..model.state import InitialState
from ..model.system import Band
from ..model.table import TIME, position_columns, vector_columns
from ..simulation.excursions import limit_excursions
from ..simulation.plant import Plant, PlantState, drogue_error, resample_cable
from ..simulation.replay import BAND_TOLERANCE, cv_column
from . import archive
from .backends import backend
from .control import (
    CONTROLLER_TUNING,
    MEASURED_CVS,
    SETTLE_TIME,
    WIND_MODES,
    ClosedLoopSettings,
    Measurement,
    PlanFollower,
    StepRecord,
)
from .estimators import Estimate, Estimator, ExactSensors, Sensing, WindEstimator
from .guess import Guess, initial_guess
from .margins import sized_for
from .offset import bias_columns
from .problem import MPCTuning, TrackingProblem
from .trajectory import TrajectoryResult, solve_trajectory

__all__ = ["CONTROLLER_TUNING", "MEASURED_CVS", "SETTLE_TIME", "WIND_MODES", "ClosedLoopSettings", "Flight",
           "FlightResult", "FlightStart", "Measurement", "StepRecord", "controller_for", "flight_start",
           "fly_closed_loop", "fly_open_loop", "plant_bands"]


@typed_arguments
def controller_for(problem: TrackingProblem, tuning: MPCTuning, settings: ClosedLoopSettings,
                   guess: Guess) -> PlanFollower:
    """The receding-horizon controller of ``tuning.backend``, built and solved once from ``guess``.

    Use it as a context manager (or call its ``close()``) to release what its solver holds.

    Parameters
    ----------
    problem : TrackingProblem
        The horizon problem (``duration`` = the horizon, starting at t = 0, ``initial="given"``).
    tuning : MPCTuning
        Its ``backend`` names the solver.
    settings : ClosedLoopSettings
    guess : Guess
        Whole-horizon guess whose first row is the measured state at t = 0.

    Returns
    -------
    PlanFollower
        The back end's ``Controller``: ``first`` (the first solve's record), ``command(step)``,
        ``update(step, measurement, wind, parameters)``; a context manager that releases the solver.
    """
    if problem.initial != "given":
        raise ScenarioError("closed loop: the horizon problem must have initial = 'given' (it is measured)")
    check_closed_loop(problem)
    settings.check_step(problem.step)
    return backend(tuning.backend).Controller(problem, tuning, settings, guess)

# -- the flight -----------------------------------------------------------------------------
START_MODES = ("free", "given")


@dataclass(frozen=True)
class FlightStart:
    """Where every flight of a case starts.

    Parameters
    ----------
    plant_state : PlantState
        The plant at t = 0.
    guess : Guess
        The controller's guess, its first row the state as the controller measures it.
    plan : TrajectoryResult or None
        For a ``"free"`` start, the open-loop plan over the whole flight the start was taken from.
    plan_note : str
        Says if that plan breaks a limit in its own calm replay (it is still the best plan
        open loop has, and is flown as such).
    """

    plant_state: PlantState
    guess: Guess
    plan: TrajectoryResult | None = None
    plan_note: str = ""

    def controller(self, problem: TrackingProblem, tuning: MPCTuning, settings: ClosedLoopSettings) -> PlanFollower:
        """The controller of a flight of ``problem`` from this start: :func:`controller_for` over
        ``settings.horizon``, its first solve from this start's guess.

        Parameters
        ----------
        problem : TrackingProblem
            The flight's (``duration`` = the flight).
        tuning : MPCTuning
        settings : ClosedLoopSettings

        Returns
        -------
        PlanFollower
            A context manager that releases the solver.
        """
        horizon = _horizon_problem(problem, settings.horizon)
        return controller_for(horizon, tuning, settings, _guess_slice(self.guess, len(horizon.solve_times)))


def _guess_slice(guess: Guess, rows: int) -> Guess:
    return Guess(guess.start, guess.frame.iloc[:rows].reset_index(drop=True), guess.accelerations[:, :rows])


def _plant_state(plant: Plant, problem: TrackingProblem, initial: InitialState, acceleration) -> PlantState:
    velocity = initial.mothership_air_velocity + np.asarray(problem.wind)
    cable = resample_cable(initial.mothership_position, velocity, initial.cable, plant.links)
    return plant.start(0.0, initial.mothership_position, velocity, acceleration, cable)


def _measured_guess(guess: Guess, problem: TrackingProblem, state: PlantState) -> Guess:
    """``guess`` with its first row replaced by ``state`` as the controller measures it."""
    links = problem.system.cable.links
    measured = resample_cable(state.mothership_position, state.mothership_velocity, state.cable, links)
    frame = guess.frame.copy()
    for j in range(links):
        frame.loc[0, position_columns(f"joint{j + 1}")] = measured.positions[j]
        frame.loc[0, vector_columns(f"joint{j + 1}_vel", "m_s")] = measured.velocities[j]
    frame.loc[0, position_columns("drogue")] = measured.positions[-1]
    start = InitialState(state.mothership_position, state.mothership_velocity - np.asarray(problem.wind), measured)
    return Guess(start, frame, guess.accelerations)


@typed_arguments
def flight_start(problem: TrackingProblem, plant: Plant, horizon: float, tuning: MPCTuning = MPCTuning(),
                 initial: str = "free", open_loop: bool = False) -> FlightStart:
    """The state every flight of a case starts from, and the controller's first guess.

    ``"free"`` (default): the open-loop trajectory over the whole flight is solved with the
    optimiser's free initial state (:func:`solve_trajectory`, reached by flying a lead-in),
    so the drogue starts on its path at the path's speed; the flight starts from its state at
    t = 0 and the controller's first guess is its first horizon.  ``"given"``: the library's
    fly-in (or fly-along, or the problem's ``p_m0``/``v_m0``) in the mean wind — cheaper, no
    open-loop plan unless ``open_loop`` asks for one from that state, but the drogue is on the
    path without its velocity, so the first seconds are a transient.  A ``"free"`` start's
    lead-in is the problem's ``lead_in`` when the problem is free, else the default.  Either way the
    plant's cable is the controller's resampled onto the plant's joints along its straight
    links; it then sags and bows between them (a short transient, the same for every flight
    of the case).

    Parameters
    ----------
    problem : TrackingProblem
        The controller's problem (path, mean wind, step, links; ``duration`` = the flight).
    plant : Plant
    horizon : float
        The controller's horizon, s: the guess covers at least that.
    tuning : MPCTuning
        Of the open-loop solve.
    initial : {"free", "given"}
    open_loop : bool
        For a ``"given"`` start, also solve the open-loop plan over the flight from it (a
        ``"free"`` start always has one: it is taken from it).

    Returns
    -------
    FlightStart

    Raises
    ------
    SolveError
        If the open-loop trajectory of a ``"free"`` start (or one ``open_loop`` asks for)
        cannot be solved.
    """
    open_loop = Flag().check("flight_start.open_loop", open_loop, ScenarioValueError)
    opening = start_problem(problem, horizon, initial)
    if initial == "given" and not open_loop:
        guess = initial_guess(opening)
        state = _plant_state(plant, problem, guess.start, guess.accelerations[:, 0])
        return FlightStart(state, _measured_guess(guess, problem, state))
    note = ""
    try:
        plan = solve_trajectory(opening, tuning)
    except LimitsViolated as err:
        plan, note = err.result, f"open-loop plan breaks its limits in its own calm replay: {err}"
    horizon_rows = plan.horizon.reset_index(drop=True)
    accelerations = horizon_rows[vector_columns("mothership_acc", "m_s2")].to_numpy().T
    state = _plant_state(plant, problem, plan.initial, accelerations[:, 0])
    guess = Guess(plan.initial, horizon_rows, accelerations)
    return FlightStart(state, _measured_guess(guess, problem, state), plan, note)


@typed_arguments
def check_closed_loop(problem: TrackingProblem) -> None:
    """Refuse, before any work, a problem the closed loop cannot fly.

    Parameters
    ----------
    problem : TrackingProblem
        The controller's problem.

    Raises
    ------
    ScenarioValueError
        For ``limits_on`` other than ``"air"``: the measured airspeed and flight-path angle feed back.
    """
    if problem.limits_on != "air":
        raise ScenarioValueError("TrackingProblem.limits_on", problem.limits_on, "is not supported in closed loop: "
                                 "only 'air' (the measured airspeed and flight-path angle feed back)")


@typed_arguments
def start_problem(problem: TrackingProblem, horizon: float, initial: str = "free") -> TrackingProblem:
    """The problem :func:`flight_start` solves (``"free"``: the open loop, with its lead-in — the
    problem's own when it is free) or guesses (``"given"``) over the flight and at least one
    horizon: building it checks its size before any work.

    Parameters
    ----------
    problem : TrackingProblem
        The controller's problem (``duration`` = the flight).
    horizon : float
        The controller's horizon, s.
    initial : {"free", "given"}
        How the flights start.

    Returns
    -------
    TrackingProblem
        Over ``max(horizon, duration)`` in whole steps.

    Raises
    ------
    ScenarioError
        For a bad ``horizon`` or ``initial``, a problem the closed loop cannot fly, or one whose
        open loop (the lead-in included) has more steps than MAX_STEPS.
    """
    HORIZON.check("flight_start.horizon", horizon, ScenarioValueError)
    if initial not in START_MODES:
        raise ScenarioValueError("flight_start.initial", initial, f"is not one of {', '.join(map(repr, START_MODES))}")
    check_closed_loop(problem)
    span = problem.step * max(2, int(np.ceil(max(horizon, problem.duration) / problem.step - 1e-9)))
    if initial == "given":
        return _horizon_problem(problem, span)
    lead_in = problem.lead_in if problem.initial == "free" else None  # None: the default lead-in
    return dataclasses.replace(problem, duration=span, initial="free", lead_in=lead_in)


def _horizon_problem(problem: TrackingProblem, horizon: float) -> TrackingProblem:
    return dataclasses.replace(problem, duration=horizon, initial="given", lead_in=None)


@typed_arguments
def plant_bands(problem: TrackingProblem, plant: Plant) -> dict[str, Band]:
    """The limits checked in the plant: the mothership's CVs and, with tension limits, every
    one of the plant's links.

    Parameters
    ----------
    problem : TrackingProblem
        The controller's (its bands).
    plant : Plant

    Returns
    -------
    dict
        Limit name (``airspeed``, ``tension3`` …) → Band.
    """
    bands = {name: band for name, band in problem.cv_bands.items() if not name.startswith("tension")}
    if problem.tension_limits:
        bands.update({f"tension{j}": problem.system.limits.tension for j in range(1, plant.links + 1)})
    return bands


@dataclass(frozen=True)
class FlightResult:
    """A flight through the plant (closed or open loop) and how it went.

    Parameters
    ----------
    label : str
        ``"closed loop"`` or ``"open loop"``.
    flight : pandas.DataFrame
        The plant on a 0.1 s grid: SI columns of the trajectory table plus the desired drogue
        position and ``tracking_error_m``.
    steps : pandas.DataFrame
        One row per control step: ``time_s``, ``solve_time_s`` (wall) and ``solver_time_s``
        (APM's own), ``iterations``, ``status``,
        ``fallback``, ``tracking_error_m`` at t_k, the command flown, the wind the
        controller's model used at the mothership (``model_wind_*``) and the drogue
        (``model_drogue_wind_*``), and with offset-free tracking the drogue bias d aimed away
        (``drogue_bias_along_m``, ``_cross_m``, ``_down_m``; :mod:`~gekko_tow.optimisation.offset`).
    bands : dict
        The limits checked in the plant.
    step : float
        Control step, s.
    stopped : str or None
        Why the plant went non-physical; None if it flew the whole duration.
    info : dict
        Settings and first-solve figures, copied into :meth:`summary`.
    """

    label: str
    flight: pd.DataFrame
    steps: pd.DataFrame
    bands: dict
    step: float
    stopped: str | None = None
    info: dict = field(default_factory=dict)

    @property
    def errors(self) -> np.ndarray:
        """‖p_dr - p_dr^d‖ on the 0.1 s grid, m."""
        return self.flight["tracking_error_m"].to_numpy()

    def plot(self, kind: str = "paths", **keywords):
        """A figure of the flight.

        Parameters
        ----------
        kind : {"paths", "error", "limits", "wind", "solve_times"}
            Which figure (:func:`~gekko_tow.reporting.flight_plots.plot_flight`).
        **keywords
            Passed to the plot function: ``title``, ``ax`` (or ``fig``) …

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ..reporting.flight_plots import plot_flight  # reporting sits above optimisation: imported at call time

        return plot_flight(self, kind, **keywords)

    def save(self, directory) -> Path:
        """Write the flight as ``flight.csv``, ``steps.csv`` and ``flight.json``
        (:func:`~gekko_tow.optimisation.archive.save_flight`).

        Parameters
        ----------
        directory : str or os.PathLike
            Where (created if needed).

        Returns
        -------
        pathlib.Path
            The directory.
        """
        return archive.save_flight(self, directory)

    @classmethod
    def load(cls, directory) -> FlightResult:
        """The flight :meth:`save` wrote, every table and value checked
        (:func:`~gekko_tow.optimisation.archive.load_flight`); a ResultFileError in one line if not.

        Parameters
        ----------
        directory : str or os.PathLike
            The folder :meth:`save` wrote.

        Returns
        -------
        FlightResult
        """
        return cls(**archive.load_flight(directory))

    def excursions_pct(self) -> dict[str, float]:
        """Largest excursion of each limit outside its band on the 0.1 s grid.

        Returns
        -------
        dict
            Limit name → % of its band's width (0 when inside).
        """
        out = {}
        for name, band in self.bands.items():
            y = self.flight[cv_column(name)].to_numpy()
            excess = max(0.0, float(np.max(y - band.high)), float(np.max(band.low - y)))
            out[name] = 100 * excess / (band.high - band.low)
        return out

    def excursions(self) -> pd.DataFrame:
        """Every limit's worst excursion, time outside, when and where
        (:func:`~gekko_tow.simulation.excursions.limit_excursions`; the ground included).

        Returns
        -------
        pandas.DataFrame
        """
        return limit_excursions(self.flight, self.bands) if len(self.flight) else pd.DataFrame()

    def time_outside_pct(self) -> float:
        """Share of the 0.1 s samples at which some limit is outside its band by more than
        :data:`~gekko_tow.simulation.replay.BAND_TOLERANCE` of its width, %.

        Returns
        -------
        float
        """
        if not len(self.flight) or not self.bands:
            return 0.0
        outside = np.zeros(len(self.flight), dtype=bool)
        for name, band in self.bands.items():
            y = self.flight[cv_column(name)].to_numpy()
            margin = BAND_TOLERANCE * (band.high - band.low)
            outside |= (y > band.high + margin) | (y < band.low - margin)
        return 100 * float(outside.mean())

    def summary(self) -> dict:
        """The flight in one row.

        Returns
        -------
        dict
            RMS/max error (and RMS from :data:`SETTLE_TIME` on), worst limit excursion and the
            share of the flight spent outside a limit, solve
            times, iterations per re-solve, real-time factor (solve time / control step),
            fallbacks (and the estimator's, if its steps are in the table), and ``info``.
        """
        errors = self.errors
        settled = errors[self.flight[TIME].to_numpy() >= SETTLE_TIME] if errors.size else errors
        excursions = self.excursions_pct()
        worst = max(excursions, key=excursions.get) if excursions else ""
        solved = self.steps[self.steps["time_s"] > 0] if len(self.steps) > 1 else self.steps
        times = solved["solve_time_s"].to_numpy(dtype=float)
        times = times[np.isfinite(times)]
        iterations = solved["iterations"].to_numpy(dtype=float)
        iterations = iterations[np.isfinite(iterations)]
        solver = solved["solver_time_s"].to_numpy(dtype=float)
        solver = solver[np.isfinite(solver)]
        row = {
            "controller": self.label,
            "flown_s": float(self.flight[TIME].iloc[-1] - self.flight[TIME].iloc[0]) if len(self.flight) else 0.0,
            "stopped": self.stopped or "",
            "rms_error_m": float(np.sqrt(np.mean(errors ** 2))) if errors.size else np.nan,
            "rms_error_settled_m": float(np.sqrt(np.mean(settled ** 2))) if settled.size else np.nan,
            "max_error_m": float(errors.max()) if errors.size else np.nan,
            "worst_excursion_pct": excursions.get(worst, 0.0),
            "worst_limit": worst if excursions.get(worst, 0.0) > 0 else "",
            "limits_held": all(v <= 100 * BAND_TOLERANCE for v in excursions.values()),
            "time_outside_limits_pct": self.time_outside_pct(),
            "solve_time_median_s": float(np.nanmedian(times)) if times.size else np.nan,
            "solve_time_max_s": float(np.nanmax(times)) if times.size else np.nan,
            "solver_time_median_s": float(np.median(solver)) if solver.size else np.nan,
            "iterations_median": float(np.nanmedian(iterations)) if iterations.size else np.nan,
            "real_time_factor_median": float(np.nanmedian(times)) / self.step if times.size else np.nan,
            "real_time_factor_max": float(np.nanmax(times)) / self.step if times.size else np.nan,
            "fallbacks": int(self.steps["fallback"].sum()) if len(self.steps) else 0,
            "steps": len(self.steps),
        }
        if "estimate_fallback" in self.steps:  # an estimator that falls back (the MHE) counts its own
            row["estimator_fallbacks"] = int(self.steps["estimate_fallback"].sum())
        row.update({f"{k}_excursion_pct": v for k, v in excursions.items()})
        row.update(self.info)
        return row


def _with_desired(frame: pd.DataFrame, path) -> pd.DataFrame:
    frame = frame.copy()
    for column, values in zip(position_columns("desired"), sample(path, frame[TIME].to_numpy())):
        frame[column] = values
    frame["tracking_error_m"] = drogue_error(frame)
    return frame


class Flight:
    """A flight through ``plant`` as it goes: the simulator's side of the loop, and its log.

    :meth:`fly` flies one control step's command from ``state`` and keeps what was flown;
    :meth:`result` makes the :class:`FlightResult`.

    Parameters
    ----------
    plant : Plant
    state : PlantState
        Where the flight starts.
    path : DesiredPath
        The drogue's desired path (the tracking error is measured against it).
    step : float
        The control step Δ, s.
    progress : callable, optional
        Called with each step's :class:`StepRecord`, its tracking error filled in, before it is flown.

    Attributes
    ----------
    state : PlantState
        The plant now.
    flown : pandas.DataFrame or None
        The plant's samples over the last step flown (both ends); None before the first.
    stopped : str or None
        Why the plant went non-physical.
    """

    def __init__(self, plant: Plant, state: PlantState, path: DesiredPath, step: float,
                 progress: Callable[[StepRecord], None] | None = None):
        for name, value, kind in (("plant", plant, Plant), ("state", state, PlantState), ("path", path, DesiredPath)):
            Instance(kind, f"a {kind.__name__}").check(f"Flight.{name}", value, ScenarioValueError)
        step = STEP.check("Flight.step", step, ScenarioValueError)
        self.plant, self.state, self.path, self.step, self.progress = plant, state, path, step, progress
        self.flown, self.stopped = None, None
        self._chunks, self._rows = [], []

    def fly(self, record: StepRecord, estimate: Estimate | None = None) -> bool:
        """Fly ``record``'s command (linear from ``command_start`` to ``command_end``) for one step.

        Parameters
        ----------
        record : StepRecord
            Its tracking error is filled in from ``state``.
        estimate : Estimate, optional
            Its ``parameters`` go into the step's row.

        Returns
        -------
        bool
            False if the plant went non-physical (the samples up to then are kept): the flight is over.
        """
        if self.stopped is not None:
            raise ScenarioError(f"Flight.fly: the flight is over, the plant went non-physical ({self.stopped})")
        desired = sample(self.path, [self.state.time])[:, 0]
        record = dataclasses.replace(record, tracking_error_m=float(
            np.linalg.norm(self.state.cable.positions[-1] - desired)))
        self._rows.append(_step_row(record, {} if estimate is None else estimate.parameters))
        if self.progress is not None:
            self.progress(record)
        try:
            self.state, self.flown = self.plant.step(self.state, record.command_start, record.command_end, self.step)
        except NonPhysicalPlant as err:
            self.stopped, self.flown = str(err), None
            if err.frame is not None and len(err.frame):
                self._chunks.append(err.frame if not self._chunks else err.frame.iloc[1:])
            return False
        self._chunks.append(self.flown if not self._chunks else self.flown.iloc[1:])
        return True

    def result(self, label: str, bands: dict, info: dict | None = None) -> FlightResult:
        """The flight so far.

        Parameters
        ----------
        label : str
        bands : dict
            The limits to check (:func:`plant_bands`).
        info : dict, optional

        Returns
        -------
        FlightResult
        """
        flight = pd.concat(self._chunks, ignore_index=True) if self._chunks else pd.DataFrame()
        if len(flight):
            flight = _with_desired(flight, self.path)
        return FlightResult(label, flight, pd.DataFrame(self._rows), bands, self.step, self.stopped, dict(info or {}))


def _step_row(r: StepRecord, parameters: dict) -> dict:
    return {
        "time_s": r.time_s, "solve_time_s": r.solve_time_s, "solver_time_s": r.solver_time_s,
        "iterations": r.iterations, "status": r.status,
        "fallback": r.fallback, "tracking_error_m": r.tracking_error_m,
        **dict(zip(vector_columns("command_start", "m_s2"), r.command_start)),
        **dict(zip(vector_columns("command_end", "m_s2"), r.command_end)),
        **dict(zip(vector_columns("model_wind", "m_s"), r.wind[0] if r.wind is not None else [np.nan] * 3)),
        **dict(zip(vector_columns("model_drogue_wind", "m_s"),
                   r.wind[-1] if r.wind is not None else [np.nan] * 3)),
        **{f"estimate_{name}": float(value) for name, value in parameters.items()},
        **dict(zip(bias_columns(), r.drogue_bias if r.drogue_bias is not None else [np.nan] * 3)),
    }


@typed_arguments
def fly_closed_loop(problem: TrackingProblem, plant: Plant, *, tuning: MPCTuning = CONTROLLER_TUNING,
                    settings: ClosedLoopSettings = ClosedLoopSettings(), start: FlightStart | None = None,
                    progress: Callable[[StepRecord], None] | None = None, sensors: Sensing | None = None,
                    estimator: Estimator | None = None) -> FlightResult:
    """Fly ``problem.duration`` seconds of ``problem.path`` through ``plant`` under MPC.

    Parameters
    ----------
    problem : TrackingProblem
        The controller's problem: system (its links), path, mean wind, control step, limits,
        cable model; ``duration`` is how long to fly.
    plant : Plant
    tuning : MPCTuning
        The controller's (default :data:`CONTROLLER_TUNING`).
    settings : ClosedLoopSettings
    start : FlightStart, optional
        From :func:`flight_start` (computed if not given, with the optimiser's default tuning;
        share it between flights of a case).
    progress : callable, optional
        Called with each step's :class:`StepRecord` before it is flown.
    sensors : Sensing, optional
        What reads the plant at t_k (default :class:`ExactSensors`: the state exactly).
    estimator : Estimator, optional
        What the controller is told (default :class:`WindEstimator` of ``settings``).  Built
        for this flight: it keeps state from step to step.

    Returns
    -------
    FlightResult
    """
    steps = _whole_steps(problem.duration, problem.step, "duration")
    _whole_steps(settings.horizon, problem.step, "horizon")
    settings.check_step(problem.step)
    settings = sized_for(settings, problem, plant)  # the back-off's σ: the plant's turbulence unless stated
    links = problem.system.cable.links
    sensors = ExactSensors(plant, links) if sensors is None else sensors
    estimator = WindEstimator(settings, problem, plant) if estimator is None else estimator
    if start is None:
        start = flight_start(problem, plant, settings.horizon)  # the optimiser's own tuning
    flight = Flight(plant, start.plant_state, problem.path, problem.step, progress)
    with start.controller(problem, tuning, settings) as controller:
        for k in range(steps):
            estimate = estimator.step(sensors.step(flight.state), flight.flown)
            record = controller.step(k, estimate.measurement, estimate.wind, estimate.parameters)
            if not flight.fly(record, estimate):
                break
    first = controller.first
    return flight.result("closed loop", plant_bands(problem, plant), {
        "horizon_s": settings.horizon, "wind_model": getattr(estimator, "label", type(estimator).__name__),
        "offset_time_s": settings.offset_time, "adapted_coefficients": settings.adapt,
        "plant_links": plant.links, "controller_links": links, "first_solve_time_s": first.solve_time_s,
        "first_solve_status": first.status})


def _whole_steps(value: float, step: float, name: str) -> int:
    steps = int(round(value / step))
    if not (np.isfinite(value) and steps >= 1 and abs(steps * step - value) < 1e-9 * max(1.0, value)):
        raise ScenarioError(f"{name} = {value!r} s: must be a whole number (>= 1) of control steps of {step:g} s")
    return steps


@typed_arguments
def fly_open_loop(problem: TrackingProblem, plant: Plant, start: FlightStart,
                  progress: Callable[[StepRecord], None] | None = None) -> FlightResult:
    """Fly the open-loop plan of a ``"free"`` :class:`FlightStart` — its a_m, linear between
    its nodes, from t = 0 — through ``plant``.

    Parameters
    ----------
    problem : TrackingProblem
    plant : Plant
    start : FlightStart
    progress : callable, optional

    Returns
    -------
    FlightResult
    """
    steps = _whole_steps(problem.duration, problem.step, "duration")
    plan = start.plan
    if plan is None:
        raise ScenarioError("fly_open_loop: the flight start has no open-loop plan (use initial='free', "
                            "or open_loop=True)")
    accel = plan.horizon[vector_columns("mothership_acc", "m_s2")].to_numpy()
    if accel.shape[0] < steps + 1:
        raise ScenarioError(f"open-loop plan covers {accel.shape[0] - 1} steps; the flight needs {steps}")

    flight = Flight(plant, start.plant_state, problem.path, problem.step, progress)
    for k in range(steps):
        if not flight.fly(StepRecord(flight.state.time, np.nan, None, "open loop", False, np.nan, accel[k],
                                     accel[k + 1])):
            break
    return flight.result("open loop", plant_bands(problem, plant), {
        "plant_links": plant.links, "plan_note": start.plan_note, "plan_solve_time_s": plan.wall_time_s,
        "plan_iterations": plan.iterations})
