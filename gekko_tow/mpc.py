"""Trajectory generation by nonlinear MPC in GEKKO (paper Section IV, eq. 17).

The decision variables are the mothership's accelerations a_m (MVs).  The
mothership's limits are CVs kept inside dead-bands by GEKKO's native L1 slack
penalty (CV_TYPE=1, SPHI/SPLO, WSPHI/WSPLO, TAU, TR_INIT); the drogue's
squared distance from the desired path is a lower-weight objective term
(17a).  Every solution is replayed through the stiff integrator
(:mod:`gekko_tow.replay`) before it is returned.

Initial states.  ``"given"``: the library flies the mothership into the orbit
in forward simulation and the optimisation starts from the state reached at
t = 0.  ``"free"``: the optimiser chooses the state at t = 0 itself, but only
among states it can reach by flying (within the limits, from that same kind of
fly-in) during a lead-in before t = 0 whose tracking error is not counted —
so the chosen state is one the real system can be in.
"""
from __future__ import annotations

import shutil
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .builder import add_cable, add_mothership
from .errors import ScenarioError, SolveError
from .forces import CableModel
from .frames import TIME, joint_arrays, position_columns, trajectory_frame, vector_columns
from .mathns import GekkoMath
from .guess import Guess, InitialState, initial_guess
from .mothership import flight_variables
from .paths import DesiredPath, sample
from .verification import ReplayReport, cv_column, replay, tracking_integral
from .solver import SolveReport, guarded_model, solve
from .system import Band, TowSystem

CV_NAMES = ("airspeed", "flight_path_angle", "heading_rate")
HEADING_RATE_EPS = 1e-2  # (m/s)²: keeps ψ̇'s denominator positive in vertical flight


def _whole_steps(name: str, value: float, step: float, minimum: int) -> int:
    if not (isinstance(value, (int, float)) and np.isfinite(value)):
        raise ScenarioError(f"{name} = {value!r} s: must be a finite number")
    steps = value / step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < minimum:
        raise ScenarioError(f"{name} = {value!r} s is not a whole number (>= {minimum}) of "
                            f"steps of {step!r} s")
    return int(round(steps))


@dataclass(frozen=True)
class TrackingProblem:
    """One trajectory-generation problem: which drogue path, in which wind, over which horizon.

    ``lead_in`` (free initial state only) is how long before t = 0 the
    optimiser may fly to reach its chosen initial state; by default the
    desired path's period rounded up to whole steps (a minute instead of the
    136 s period left the 10 m/s constant-airspeed orbit 38 m RMS off its path,
    against 1.3 m).
    """

    system: TowSystem
    path: DesiredPath
    wind: tuple
    duration: float
    step: float = 2.0
    initial: str = "given"
    tension_limits: bool = False
    cable_model: CableModel = CableModel(slack="tension_only")
    lead_in: float | None = None

    def __post_init__(self):
        wind = np.asarray(self.wind, dtype=float)
        if wind.shape != (3,) or not np.all(np.isfinite(wind)):
            raise ScenarioError(f"wind = {self.wind!r}: must be three finite numbers (north, east, down) m/s")
        object.__setattr__(self, "wind", tuple(float(w) for w in wind))
        if not (isinstance(self.step, (int, float)) and np.isfinite(self.step) and self.step > 0):
            raise ScenarioError(f"step = {self.step!r} s: must be a finite number > 0")
        _whole_steps("duration", self.duration, self.step, 2)
        if self.initial not in ("given", "free"):
            raise ScenarioError(f"initial = {self.initial!r}: must be 'given' or 'free'")
        if self.lead_in is None:
            lead = getattr(self.path, "period", 10 * self.step)
            object.__setattr__(self, "lead_in", float(self.step * np.ceil(lead / self.step - 1e-9)))
        _whole_steps("lead_in", self.lead_in, self.step, 1)

    @property
    def times(self) -> np.ndarray:
        """The reported horizon [0, t1]."""
        return np.linspace(0.0, self.duration, int(round(self.duration / self.step)) + 1)

    @property
    def solve_times(self) -> np.ndarray:
        """The optimised horizon: [0, t1], preceded by the lead-in for a free initial state."""
        start = -self.lead_in if self.initial == "free" else 0.0
        return np.linspace(start, self.duration, int(round((self.duration - start) / self.step)) + 1)

    @property
    def cv_bands(self) -> dict[str, Band]:
        limits = self.system.limits
        bands = {name: getattr(limits, name) for name in CV_NAMES}
        if self.tension_limits:
            bands.update({f"tension{j}": limits.tension for j in range(1, self.system.cable.links + 1)})
        return bands


@dataclass(frozen=True)
class MPCTuning:
    """How the optimal-control problem is discretised and weighted.

    nodes: collocation points per step; 4 with MV_TYPE=1 (a_m linear within a
        step) survives replay — 2 (implicit Euler) damps the cable's fast
        modes and the optimiser exploits it.
    cv_weight: WSPHI = WSPLO of every CV, per unit of excess relative to the
        band's width: large enough for the L1 penalty to be exact.
    band_margin: the optimiser's bands are narrowed by this fraction of their
        width, so that the CVs between collocation nodes stay inside the true
        limits.
    tracking_weight: weight of ∫‖p_dr - p_dr^d‖² dt (each node weighted by
        step/(nodes-1) so the sum approximates the integral).
    lead_in_weight: fraction of the tracking weight applied during a free
        initial state's lead-in; a little keeps the lead-in from wandering.
    dcost: move suppression of a_m (GEKKO DCOST: L1 on the change per step).
    max_acceleration: hard bound on each component of a_m (m/s²).
    max_acceleration_change: hard bound on each component's change per step
        (GEKKO DMAX, m/s² per step): with dcost it keeps the path flyable —
        without it the optimiser zig-zags a_m from node to node.
    """

    nodes: int = 4
    cv_weight: float = 1e5
    band_margin: float = 0.01
    tracking_weight: float = 1.0
    lead_in_weight: float = 0.1
    tau: float = 1.0
    tr_init: int = 0
    dcost: float = 0.05
    max_acceleration: float = 8.0
    max_acceleration_change: float = 2.0
    max_iter: int = 1000
    max_time: float = 600.0

    def __post_init__(self):
        if not (isinstance(self.nodes, int) and 3 <= self.nodes <= 6):
            raise ScenarioError(f"nodes = {self.nodes!r}: must be an integer in [3, 6]")
        for name in ("cv_weight", "tracking_weight", "tau", "max_acceleration",
                     "max_acceleration_change", "max_time"):
            if not getattr(self, name) > 0:
                raise ScenarioError(f"{name} = {getattr(self, name)!r}: must be > 0")
        if not self.dcost >= 0:
            raise ScenarioError(f"dcost = {self.dcost!r}: must be >= 0")
        if not 0 <= self.lead_in_weight <= 1:
            raise ScenarioError(f"lead_in_weight = {self.lead_in_weight!r}: must be in [0, 1]")
        if not 0 <= self.band_margin < 0.5:
            raise ScenarioError(f"band_margin = {self.band_margin!r}: must be in [0, 0.5)")
        if self.tr_init not in (0, 1, 2):
            raise ScenarioError(f"tr_init = {self.tr_init!r}: must be 0, 1 or 2")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ScenarioError(f"max_iter = {self.max_iter!r}: must be an integer >= 1")


@dataclass(frozen=True)
class _Model:
    m: object
    mothership: object
    cable: object
    cvs: dict


def _build(m, problem: TrackingProblem, tuning: MPCTuning, guess: Guess) -> _Model:
    system, wind = problem.system, problem.wind
    times = problem.solve_times
    frame = guess.frame
    m.time = times
    opts = m.options
    opts.IMODE, opts.NODES, opts.MV_TYPE, opts.CV_TYPE = 6, tuning.nodes, 1, 1
    opts.SOLVER, opts.MV_DCOST_SLOPE, opts.MAX_ITER = 3, 0, tuning.max_iter
    m.solver_options = ["mu_strategy adaptive"]

    # A clock state (ṫ = 1) makes the desired path exact at every collocation node.
    clock = m.Var(value=times)
    m.Equation(clock.dt() == 1)
    pm = frame[position_columns("mothership")].to_numpy().T.copy()
    vm = frame[vector_columns("mothership_vel", "m_s")].to_numpy().T - np.array(wind)[:, None]
    ms = add_mothership(m, wind, pm, vm, guess.accelerations)
    for a in ms.acceleration:
        a.STATUS, a.DCOST, a.DMAX = 1, tuning.dcost, tuning.max_acceleration_change
        a.LOWER, a.UPPER = -tuning.max_acceleration, tuning.max_acceleration
    positions, velocities = joint_arrays(frame, system.cable.links)
    cable = add_cable(m, system, problem.cable_model, wind, ms.position, ms.inertial_velocity,
                      positions, velocities)

    desired = problem.path.position(GekkoMath(m), clock)
    drogue = cable.positions[-1]
    weight = tuning.tracking_weight * problem.step / (tuning.nodes - 1)
    error = sum((drogue[i] - desired[i]) ** 2 for i in range(3))
    if problem.initial == "free":
        # A Param holds the previous time point's value at internal nodes, so
        # full weight from the t = 0 point on covers exactly (0, t1].
        counted = m.Param(value=np.where(times >= -1e-9, 1.0, tuning.lead_in_weight))
        m.Minimize(weight * counted * error)
    else:
        m.Minimize(weight * error)

    vn, ve, vd = ms.air_velocity
    an, ae, _ = ms.acceleration
    speed_guess = np.sqrt((vm ** 2).sum(axis=0))
    airspeed = m.CV(value=speed_guess, lb=1.0)
    m.Equation(airspeed ** 2 == vn ** 2 + ve ** 2 + vd ** 2)
    gamma = m.CV(value=-np.arcsin(np.clip(vm[2] / speed_guess, -1, 1)), lb=-1.4, ub=1.4)
    m.Equation(airspeed * m.sin(gamma) == -vd)  # γ_a = -asin(v_d/V_a), free of asin's domain
    heading_rate = m.CV(value=0.0)
    m.Equation(heading_rate * (vn ** 2 + ve ** 2 + HEADING_RATE_EPS) == ae * vn - an * ve)
    cvs = {"airspeed": airspeed, "flight_path_angle": gamma, "heading_rate": heading_rate}
    if problem.tension_limits:
        for j in range(1, system.cable.links + 1):
            tension = m.CV(value=frame[f"tension{j}_N"].to_numpy())
            m.Equation(tension == cable.forces.tension[j - 1])
            cvs[f"tension{j}"] = tension
    for name, cv in cvs.items():
        band = problem.cv_bands[name]
        width = band.high - band.low
        cv.STATUS = 1
        cv.SPHI, cv.SPLO = band.high - tuning.band_margin * width, band.low + tuning.band_margin * width
        cv.WSPHI = cv.WSPLO = tuning.cv_weight / width
        cv.TAU, cv.TR_INIT = tuning.tau, tuning.tr_init
    return _Model(m, ms, cable, cvs)


@dataclass(frozen=True)
class TrajectoryResult:
    """An optimised trajectory and everything needed to judge it.

    ``frame`` covers the solved horizon (a free initial state's lead-in has
    negative times); ``initial`` is the state at t = 0.  ``objective`` is
    GEKKO's OBJFCNVAL — the sum APM minimised, internal collocation nodes
    included.  ``objective_parts`` evaluates each term on the time points
    from t = 0: ``tracking`` = ∫‖p_dr - p_dr^d‖² dt (trapezoid, m²s), one
    penalty per CV (Σ W·excess over the true limits, initial node excluded
    as in APM) and ``moves`` (Σ DCOST·|Δa_m|).
    """

    problem: TrackingProblem
    tuning: MPCTuning
    frame: pd.DataFrame
    initial: InitialState
    objective: float
    objective_parts: dict
    presolve: SolveReport
    report: SolveReport
    wall_time_s: float
    replay: ReplayReport | None = None

    @property
    def iterations(self) -> int:
        return self.presolve.iterations + self.report.iterations

    @property
    def horizon(self) -> pd.DataFrame:
        """The rows of [0, t1]."""
        return self.frame[self.frame[TIME] >= -1e-9]

    @property
    def tracking_errors(self) -> np.ndarray:
        f = self.horizon
        return np.linalg.norm(f[position_columns("drogue")].to_numpy()
                              - f[position_columns("desired")].to_numpy(), axis=1)


def _values(var) -> np.ndarray:
    return np.array(list(var.value), dtype=float)


def _result_frame(problem: TrackingProblem, built: _Model) -> pd.DataFrame:
    system, wind = problem.system, np.array(problem.wind)
    ms, cable = built.mothership, built.cable
    times = problem.solve_times
    air = np.array([_values(v) for v in ms.air_velocity])
    accel = np.array([_values(a) for a in ms.acceleration])
    frame = trajectory_frame(system, problem.cable_model, wind, times,
                             np.array([_values(p) for p in ms.position]), air + wind[:, None],
                             np.array([[_values(x) for x in joint] for joint in cable.positions]),
                             np.array([[_values(v) for v in joint] for joint in cable.velocities]))
    extra = dict(zip(vector_columns("mothership_air_vel", "m_s"), air))
    extra.update(zip(vector_columns("mothership_acc", "m_s2"), accel))
    extra.update(zip(position_columns("desired"), sample(problem.path, times)))
    extra.update(flight_variables(air, accel, system.atmosphere.gravity))
    return pd.concat([frame, pd.DataFrame(extra)], axis=1)


def _objective_parts(problem: TrackingProblem, tuning: MPCTuning, frame: pd.DataFrame) -> dict:
    horizon = frame[frame[TIME] >= -1e-9]
    parts = {"tracking": tracking_integral(horizon)}
    for name, band in problem.cv_bands.items():
        y = frame[cv_column(name)].to_numpy()[1:]
        weight = tuning.cv_weight / (band.high - band.low)
        parts[name] = float(weight * (np.maximum(0, y - band.high) + np.maximum(0, band.low - y)).sum())
    accel = frame[vector_columns("mothership_acc", "m_s2")].to_numpy()
    parts["moves"] = float(tuning.dcost * np.abs(np.diff(accel, axis=0)).sum())
    return parts


def _released(err: SolveError, keep_folder: bool) -> SolveError:
    """The presolve keeps its folder for the warm start; on failure honour the caller's wish."""
    if keep_folder:
        return err
    shutil.rmtree(err.run_folder, ignore_errors=True)
    return type(err)(err.status, err.iterations, err.run_folder, False, err.objective, err.log)


def solve_trajectory(problem: TrackingProblem, tuning: MPCTuning = MPCTuning(), *,
                     guess: Guess | None = None, keep_folder: bool = False,
                     check_replay: bool = True) -> TrajectoryResult:
    """Optimise the mothership trajectory; raise :class:`SolveError` if IPOPT fails.

    Two solves on one model: a COLDSTART=1 pass (MVs fixed at the guess, i.e.
    a simulation that fills every collocation node, which GEKKO would
    otherwise start at 1.0), then the optimisation warm-started from it.
    """
    start = time.perf_counter()
    if guess is None:
        guess = initial_guess(problem)
    with guarded_model("tow_mpc", keep_folder) as m:
        built = _build(m, problem, tuning, guess)
        m.options.COLDSTART = 1
        try:
            presolve = solve(m, keep_folder=True, max_time=tuning.max_time)
        except SolveError as err:
            raise _released(err, keep_folder) from None
        for a, values in zip(built.mothership.acceleration, guess.accelerations):
            a.value = values  # after a solve u[0] would otherwise silently become 1.0
        m.options.COLDSTART, m.options.TIME_SHIFT = 0, 0
        report = solve(m, keep_folder=keep_folder, max_time=tuning.max_time)
    frame = _result_frame(problem, built)
    links = problem.system.cable.links
    zero = int(np.argmin(np.abs(frame[TIME].to_numpy())))
    replayed = None
    if check_replay:
        replayed = replay(problem.system, problem.cable_model, problem.wind, frame,
                          guess.start.cable, problem.cv_bands, lambda t: sample(problem.path, t))
    return TrajectoryResult(problem, tuning, frame, InitialState.from_frame(frame, zero, problem.wind, links),
                            report.objective, _objective_parts(problem, tuning, frame), presolve, report,
                            time.perf_counter() - start, replayed)
