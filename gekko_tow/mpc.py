"""Trajectory generation by nonlinear MPC in GEKKO (paper Section IV, eq. 17).

The decision variables are the mothership's accelerations a_m (MVs).  The
mothership's limits are CVs kept inside dead-bands by GEKKO's native L1 slack
penalty (CV_TYPE=1, SPHI/SPLO, WSPHI/WSPLO, TAU, TR_INIT); the drogue's
squared distance from the desired path is a lower-weight objective term
(17a).  Every solution is replayed through the stiff integrator
(:mod:`gekko_tow.replay`) before it is called a result.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from .builder import add_cable, add_mothership
from .errors import ScenarioError, SolveError
from .forces import CableModel
from .frames import TIME, position_columns, trajectory_frame, vector_columns
from .mathns import GekkoMath
from .mothership import LoiterCircle, flight_variables
from .paths import DesiredPath, sample
from .replay import ReplayReport, cv_column, excursions, replay, tracking_integral
from .simulate import CableState, simulate
from .solver import SolveReport, new_model, solve
from .steady import design_steady_orbit
from .system import Band, TowSystem

CV_NAMES = ("airspeed", "flight_path_angle", "heading_rate")
HEADING_RATE_EPS = 1e-2  # (m/s)²: keeps ψ̇'s denominator positive in vertical flight


@dataclass(frozen=True)
class TrackingProblem:
    """One trajectory-generation problem: which drogue path, in which wind, over which horizon.

    ``initial`` is ``"given"`` (the library flies the mothership into the orbit
    in forward simulation and starts from the state it reaches) or ``"free"``
    (the optimiser also chooses the initial mothership state).
    """

    system: TowSystem
    path: DesiredPath
    wind: tuple
    duration: float
    step: float = 2.0
    initial: str = "given"
    tension_limits: bool = False
    cable_model: CableModel = CableModel(slack="tension_only")

    def __post_init__(self):
        wind = np.asarray(self.wind, dtype=float)
        if wind.shape != (3,) or not np.all(np.isfinite(wind)):
            raise ScenarioError(f"wind = {self.wind!r}: must be three finite numbers (north, east, down) m/s")
        object.__setattr__(self, "wind", tuple(float(w) for w in wind))
        for name in ("duration", "step"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ScenarioError(f"{name} = {value!r} s: must be a finite number > 0")
        steps = self.duration / self.step
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 2:
            raise ScenarioError(
                f"duration = {self.duration!r} s is not a whole number (>= 2) of steps of "
                f"{self.step!r} s")
        if self.initial not in ("given", "free"):
            raise ScenarioError(f"initial = {self.initial!r}: must be 'given' or 'free'")

    @property
    def times(self) -> np.ndarray:
        return np.linspace(0.0, self.duration, int(round(self.duration / self.step)) + 1)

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

    nodes: collocation points per step; 4 with MV_TYPE=1 (linear a_m within a
        step) is what survives replay — 2 (implicit Euler) damps the cable's
        fast modes and the optimiser exploits it.
    cv_weight: WSPHI = WSPLO for every CV, per unit of excess *relative to the
        band's width*; large enough that the exact-penalty property holds.
    tracking_weight: weight of ∫‖p_dr - p_dr^d‖² dt (each node weighted by
        step/(nodes-1) so the sum approximates the integral).
    dcost: move suppression of a_m (L1, per m/s² of change per step).
    max_acceleration: hard bound on each component of a_m (m/s²).
    """

    nodes: int = 4
    cv_weight: float = 1e4
    tracking_weight: float = 1.0
    tau: float = 1.0
    tr_init: int = 0
    dcost: float = 0.5
    max_acceleration: float = 8.0
    max_iter: int = 1000
    max_time: float = 600.0

    def __post_init__(self):
        if not (isinstance(self.nodes, int) and 3 <= self.nodes <= 6):
            raise ScenarioError(f"nodes = {self.nodes!r}: must be an integer in [3, 6]")
        for name in ("cv_weight", "tracking_weight", "tau", "max_acceleration", "max_time"):
            if not getattr(self, name) > 0:
                raise ScenarioError(f"{name} = {getattr(self, name)!r}: must be > 0")
        if not self.dcost >= 0:
            raise ScenarioError(f"dcost = {self.dcost!r}: must be >= 0")
        if self.tr_init not in (0, 1, 2):
            raise ScenarioError(f"tr_init = {self.tr_init!r}: must be 0, 1 or 2")


@dataclass(frozen=True)
class InitialState:
    """Mothership position, air-relative velocity and cable state at t = 0."""

    mothership_position: np.ndarray
    mothership_air_velocity: np.ndarray
    cable: CableState


@dataclass(frozen=True)
class Guess:
    """Whole-horizon initial guess on the problem's time grid (from forward simulation)."""

    initial: InitialState
    frame: pd.DataFrame
    accelerations: np.ndarray  # (3, T)


def _rotate(phi: float, vectors: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return vectors @ rz.T


def fly_in(problem: TrackingProblem, lead_in: float | None = None) -> Guess:
    """Fly the mothership into the orbit in forward simulation; the state it reaches at
    t = 0 is the *given* initial state and its continuation the guess.

    The mothership loiters at constant airspeed on the still-air steady orbit
    that puts the drogue on the desired circle (phase-shifted so the drogue
    arrives at the path's start), starting one lap earlier from the turning
    relative equilibrium; the wind's transient decays during that lap.
    """
    path, system, model = problem.path, problem.system, problem.cable_model
    radius = getattr(path, "radius", None)
    if radius is None:
        raise ScenarioError("fly_in needs a circular desired path (with radius, altitude, ground_speed)")
    orbit = design_steady_orbit(system, model, path.radius, path.altitude, path.ground_speed,
                                path.clockwise)
    sense = 1.0 if path.clockwise else -1.0
    start = float(path.theta(0.0)) + sense * orbit.drogue_lag
    loiter = LoiterCircle(path.center_ne, orbit.mothership_radius, orbit.mothership_altitude,
                          orbit.mothership_airspeed, np.array(problem.wind), "air", path.clockwise, start)
    if lead_in is None:
        lead_in = problem.step * np.ceil(loiter.period / problem.step)
    phase = float(loiter.theta(-lead_in))
    offset = np.array([*path.center_ne, 0.0])
    cable = CableState(offset + _rotate(phase, orbit.cable.positions), _rotate(phase, orbit.cable.velocities))
    frame = simulate(system, loiter, lead_in + problem.duration, model=model, initial=cable,
                     output_step=problem.step, t0=-lead_in)
    frame = frame[frame[TIME] >= -1e-9].reset_index(drop=True)
    frame[TIME] = problem.times
    pm = frame[position_columns("mothership")].iloc[0].to_numpy()
    vm = frame[vector_columns("mothership_vel", "m_s")].iloc[0].to_numpy()
    n = system.cable.links
    joints = CableState(
        np.array([frame[position_columns(f"joint{j}")].iloc[0].to_numpy() for j in range(1, n + 1)]),
        np.array([frame[vector_columns(f"joint{j}_vel", "m_s")].iloc[0].to_numpy() for j in range(1, n + 1)]))
    initial = InitialState(pm, vm - np.array(problem.wind), joints)
    return Guess(initial, frame, loiter.acceleration(problem.times))


@dataclass(frozen=True)
class _Model:
    m: object
    mothership: object
    cable: object
    desired: tuple
    cvs: dict
    time: object


def _build(problem: TrackingProblem, tuning: MPCTuning, guess: Guess) -> _Model:
    system, wind = problem.system, problem.wind
    times = problem.times
    frame = guess.frame
    n = system.cable.links
    m = new_model("tow_mpc")
    m.time = times
    opts = m.options
    opts.IMODE, opts.NODES, opts.MV_TYPE, opts.CV_TYPE = 6, tuning.nodes, 1, 1
    opts.SOLVER, opts.MV_DCOST_SLOPE, opts.MAX_ITER = 3, 0, tuning.max_iter
    m.solver_options = ["mu_strategy adaptive"]

    clock = m.Var(value=times)
    m.Equation(clock.dt() == 1)
    pm = frame[position_columns("mothership")].to_numpy().T.copy()
    vm = frame[vector_columns("mothership_vel", "m_s")].to_numpy().T - np.array(wind)[:, None]
    pm[:, 0] = guess.initial.mothership_position
    vm[:, 0] = guess.initial.mothership_air_velocity
    ms = add_mothership(m, wind, pm, vm, guess.accelerations)
    for a in ms.acceleration:
        a.STATUS, a.DCOST = 1, tuning.dcost
        a.LOWER, a.UPPER = -tuning.max_acceleration, tuning.max_acceleration
    if problem.initial == "free":
        for var in (*ms.position, *ms.air_velocity):
            m.free_initial(var)
    positions = np.array([frame[position_columns(f"joint{j}")].to_numpy().T for j in range(1, n + 1)])
    velocities = np.array([frame[vector_columns(f"joint{j}_vel", "m_s")].to_numpy().T for j in range(1, n + 1)])
    positions[:, :, 0] = guess.initial.cable.positions
    velocities[:, :, 0] = guess.initial.cable.velocities
    cable = add_cable(m, system, problem.cable_model, wind, ms.position, ms.inertial_velocity,
                      positions, velocities)

    desired = tuple(m.Intermediate(c) for c in problem.path.position(GekkoMath(m), clock))
    drogue = cable.positions[-1]
    quadrature = tuning.tracking_weight * problem.step / (tuning.nodes - 1)
    m.Minimize(quadrature * sum((drogue[i] - desired[i]) ** 2 for i in range(3)))

    vn, ve, vd = ms.air_velocity
    an, ae, _ = ms.acceleration
    speed_guess = np.sqrt((vm ** 2).sum(axis=0))
    airspeed = m.CV(value=speed_guess, lb=1.0)
    m.Equation(airspeed ** 2 == vn ** 2 + ve ** 2 + vd ** 2)
    gamma = m.CV(value=-np.arcsin(np.clip(vm[2] / speed_guess, -1, 1)), lb=-1.4, ub=1.4)
    m.Equation(airspeed * m.sin(gamma) == -vd)  # γ_a = -asin(v_d/V_a) without asin's domain
    heading_rate = m.CV(value=0.0)
    m.Equation(heading_rate * (vn ** 2 + ve ** 2 + HEADING_RATE_EPS) == ae * vn - an * ve)
    cvs = {"airspeed": airspeed, "flight_path_angle": gamma, "heading_rate": heading_rate}
    if problem.tension_limits:
        for j in range(1, n + 1):
            tension = m.CV(value=5.0)
            m.Equation(tension == cable.forces.tension[j - 1])
            cvs[f"tension{j}"] = tension
    for name, cv in cvs.items():
        band = problem.cv_bands[name]
        cv.STATUS, cv.SPHI, cv.SPLO = 1, band.high, band.low
        weight = tuning.cv_weight / (band.high - band.low)
        cv.WSPHI = cv.WSPLO = weight
        cv.TAU, cv.TR_INIT = tuning.tau, tuning.tr_init
    return _Model(m, ms, cable, desired, cvs, clock)


@dataclass(frozen=True)
class TrajectoryResult:
    """An optimised trajectory and everything needed to judge it.

    ``frame`` holds the time points (see README for columns); ``objective`` is
    GEKKO's OBJFCNVAL (the sum APM minimised, internal collocation nodes
    included); ``objective_parts`` evaluates each term on the time points:
    ``tracking`` = ∫‖p_dr - p_dr^d‖² dt (trapezoid, m²s), one penalty per CV
    (Σ_{k≥1} W·excess, the initial node excluded as in APM) and ``moves``
    (Σ DCOST·|Δa_m|).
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
    replay: object = None

    @property
    def iterations(self) -> int:
        return self.presolve.iterations + self.report.iterations

    @property
    def tracking_errors(self) -> np.ndarray:
        f = self.frame
        return np.linalg.norm(f[position_columns("drogue")].to_numpy()
                              - f[position_columns("desired")].to_numpy(), axis=1)


def _values(var) -> np.ndarray:
    return np.array(list(var.value), dtype=float)


def _result_frame(problem: TrackingProblem, built: _Model) -> pd.DataFrame:
    system, wind = problem.system, np.array(problem.wind)
    ms, cable = built.mothership, built.cable
    air = np.array([_values(v) for v in ms.air_velocity])
    accel = np.array([_values(a) for a in ms.acceleration])
    frame = trajectory_frame(system, problem.cable_model, wind, problem.times,
                             np.array([_values(p) for p in ms.position]), air + wind[:, None],
                             np.array([[_values(x) for x in joint] for joint in cable.positions]),
                             np.array([[_values(v) for v in joint] for joint in cable.velocities]))
    extra = dict(zip(vector_columns("mothership_air_vel", "m_s"), air))
    extra.update(zip(vector_columns("mothership_acc", "m_s2"), accel))
    extra.update(zip(position_columns("desired"), sample(problem.path, problem.times)))
    extra.update(flight_variables(air, accel, system.atmosphere.gravity))
    return pd.concat([frame, pd.DataFrame(extra)], axis=1)


def _objective_parts(problem: TrackingProblem, tuning: MPCTuning, frame: pd.DataFrame) -> dict:
    parts = {"tracking": tracking_integral(frame)}
    for name, band in problem.cv_bands.items():
        y = frame[cv_column(name)].to_numpy()[1:]
        weight = tuning.cv_weight / (band.high - band.low)
        parts[name] = float(weight * (np.maximum(0, y - band.high) + np.maximum(0, band.low - y)).sum())
    accel = frame[vector_columns("mothership_acc", "m_s2")].to_numpy()
    parts["moves"] = float(tuning.dcost * np.abs(np.diff(accel, axis=0)).sum())
    return parts


def _released(err: SolveError, keep_folder: bool) -> SolveError:
    """A presolve keeps its folder for the warm start; on failure honour the caller's wish."""
    if keep_folder:
        return err
    import shutil
    shutil.rmtree(err.run_folder, ignore_errors=True)
    return type(err)(err.status, err.iterations, err.run_folder, False, err.objective, err.log)


def solve_trajectory(problem: TrackingProblem, tuning: MPCTuning = MPCTuning(), *,
                     guess: Guess | None = None, keep_folder: bool = False,
                     check_replay: bool = True) -> TrajectoryResult:
    """Optimise the mothership trajectory; raise :class:`SolveError` if IPOPT fails.

    Two solves on one model: a COLDSTART=1 pass (MVs fixed at the guess: a
    simulation that fills every collocation node, which GEKKO would otherwise
    start at 1.0), then the optimisation warm-started from it.
    """
    start = time.perf_counter()
    if guess is None:
        guess = fly_in(problem)
    built = _build(problem, tuning, guess)
    m = built.m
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
    n = problem.system.cable.links
    initial = InitialState(
        frame[position_columns("mothership")].iloc[0].to_numpy(),
        frame[vector_columns("mothership_air_vel", "m_s")].iloc[0].to_numpy(),
        CableState(np.array([frame[position_columns(f"joint{j}")].iloc[0].to_numpy() for j in range(1, n + 1)]),
                   np.array([frame[vector_columns(f"joint{j}_vel", "m_s")].iloc[0].to_numpy()
                             for j in range(1, n + 1)])))
    replayed = None
    if check_replay:
        replayed = replay(problem.system, problem.cable_model, problem.wind, frame, initial.cable,
                          problem.cv_bands, lambda t: sample(problem.path, t))
    return TrajectoryResult(problem, tuning, frame, initial, report.objective,
                            _objective_parts(problem, tuning, frame), presolve, report,
                            time.perf_counter() - start, replayed)
