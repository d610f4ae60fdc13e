"""The trajectory model in GEKKO (IMODE 6): APM collocates it and applies its own CV dead-bands,
DCOST and DMAX, as :mod:`gekko_tow.optimisation.transcription` describes.

Two solves on one model: a COLDSTART=1 pass (MVs fixed at the guess, i.e. a simulation that
fills every collocation node, which GEKKO would otherwise start at 1.0), then the optimisation
warm-started from it.  For ``initial="periodic"`` the pass simulates one period from the guess's
start; only then are the states and MVs made periodic and their initial values freed (with MVs
fixed, v(T) = v(0) would ask ∫a_m = 0 of the guess).
"""
from __future__ import annotations

import shutil
import time
from dataclasses import dataclass

import numpy as np

from ....errors import SolveError
from ....model.table import joint_arrays, position_columns, tension_column, tension_cv, vector_columns
from ...extensions import Extension, ModelVariables
from ...guess import Guess
from ...problem import MPCTuning, TrackingProblem
from ...report import Solution, headed
from ...transcription import (
    AIRSPEED_FLOOR,
    GAMMA_BOUND,
    HEADING_RATE_EPS,
    TR_OPEN,
    counted,
    dead_bands,
    point_weight,
    tr_init_at,
)
from .builder import add_cable, add_mothership
from .mathns import GekkoMath
from .runner import guarded_model, solve


@dataclass(frozen=True)
class GekkoModel:
    m: object
    mothership: object
    cable: object
    cvs: dict
    clock: object
    inequalities: tuple = ()  # the extension's, held out of the COLDSTART pass


def build(m, problem: TrackingProblem, tuning: MPCTuning, guess: Guess, extend: Extension | None,
          joint_wind=None, backoff=None, target_shift=None, coefficients=None) -> GekkoModel:
    """The IMODE 6 model; ``joint_wind`` (the wind at joints 0 = the mothership .. N, e.g.
    GEKKO Params a controller re-estimates) replaces ``problem.wind`` in the equations, which
    the guess is still read with; ``backoff`` narrows the CVs' dead-bands (see
    :func:`~gekko_tow.optimisation.transcription.dead_bands`); ``target_shift`` (three GEKKO
    Params, north, east, down) is added to the desired path (offset-free tracking);
    ``coefficients`` (:class:`~gekko_tow.model.cable.Coefficients` of GEKKO Params) replace the
    system's drogue C_D, C_L and scale the cable's drag (a controller that adapts)."""
    system, wind = problem.system, problem.wind
    model_wind = wind if joint_wind is None else joint_wind[0]
    times = problem.solve_times
    frame = guess.frame
    m.time = times
    opts = m.options
    opts.IMODE, opts.CV_TYPE = 6, 1  # the formulation (see MPCTuning)
    opts.NODES, opts.MV_TYPE, opts.MAX_ITER = tuning.nodes, tuning.mv_type, tuning.max_iter
    opts.SOLVER, opts.MV_DCOST_SLOPE = tuning.solver, tuning.mv_dcost_slope
    m.solver_options = list(tuning.solver_options)

    # A clock state (ṫ = 1) makes the desired path exact at every collocation node.
    clock = m.Var(value=times)
    m.Equation(clock.dt() == 1)
    pm = frame[position_columns("mothership")].to_numpy().T.copy()
    vm = frame[vector_columns("mothership_vel", "m_s")].to_numpy().T - np.array(wind)[:, None]
    ms = add_mothership(m, model_wind, pm, vm, guess.accelerations)
    for a in ms.acceleration:
        a.STATUS, a.DCOST, a.DMAX = 1, tuning.dcost, tuning.max_acceleration_change
        a.LOWER, a.UPPER = -tuning.max_acceleration, tuning.max_acceleration
    positions, velocities = joint_arrays(frame, system.cable.links)
    cable = add_cable(m, system, problem.cable_model, model_wind, ms.position, ms.inertial_velocity,
                      positions, velocities, joint_wind, coefficients)

    desired = problem.path.position(GekkoMath(m), clock)
    if target_shift is not None:
        desired = tuple(x + shift for x, shift in zip(desired, target_shift))
    drogue = cable.positions[-1]
    error = sum((drogue[i] - desired[i]) ** 2 for i in range(3))
    weight = point_weight(problem, tuning)
    if problem.initial == "free":
        m.Minimize(weight * m.Param(value=counted(problem, tuning)) * error)
    else:
        m.Minimize(weight * error)

    # The limits' velocity: v_m as printed, or v_m + w under the "ground" reading.
    if problem.limits_on == "ground":
        vn, ve, vd = ms.inertial_velocity
        vm = vm + np.array(wind)[:, None]
    else:
        vn, ve, vd = ms.air_velocity
    an, ae, _ = ms.acceleration
    speed_guess = np.sqrt((vm ** 2).sum(axis=0))
    airspeed = m.CV(value=speed_guess, lb=AIRSPEED_FLOOR)
    m.Equation(airspeed ** 2 == vn ** 2 + ve ** 2 + vd ** 2)
    gamma = m.CV(value=-np.arcsin(np.clip(vm[2] / speed_guess, -1, 1)), lb=-GAMMA_BOUND, ub=GAMMA_BOUND)
    m.Equation(airspeed * m.sin(gamma) == -vd)  # γ_a = -asin(v_d/V_a), free of asin's domain
    heading_rate = m.CV(value=0.0)
    m.Equation(heading_rate * (vn ** 2 + ve ** 2 + HEADING_RATE_EPS) == ae * vn - an * ve)
    cvs = dict(zip(problem.cv_names, (airspeed, gamma, heading_rate)))
    if problem.tension_limits:
        for j in range(1, system.cable.links + 1):
            tension = m.CV(value=frame[tension_column(j)].to_numpy())
            m.Equation(tension == cable.forces.tension[j - 1])
            cvs[tension_cv(j)] = tension
    bands = dead_bands(problem, tuning, backoff)
    for name, cv in cvs.items():
        band = bands[name]
        cv.STATUS = 1
        cv.SPHI, cv.SPLO = band.high, band.low
        cv.WSPHI = cv.WSPLO = band.weight
        cv.TAU, cv.TR_OPEN = tuning.tau, TR_OPEN
        cv.TR_INIT = tr_init_at(band, float(np.ravel(np.array(cv.value))[0]), tuning)
    inequalities = ()
    if extend is not None:
        before = len(m._equations)
        extend(m, ModelVariables(problem, tuning, times, clock, ms.position, ms.air_velocity,
                                 ms.inertial_velocity, ms.acceleration, cable.positions, cable.velocities,
                                 list(cable.forces.tension), dict(cvs)))
        inequalities = tuple(e for e in m._equations[before:] if "<" in str(e) or ">" in str(e))
    return GekkoModel(m, ms, cable, cvs, clock, inequalities)


def make_periodic(m, built: GekkoModel) -> None:
    """Every state of the mothership and the cable, and every a_m, ends the horizon (one period)
    where it starts, and that start is the optimiser's: ``m.periodic`` alone keeps x(0) fixed."""
    ms, cable = built.mothership, built.cable
    joints = [x for joint in (*cable.positions, *cable.velocities) for x in joint]
    for x in (*ms.position, *ms.air_velocity, *joints, *ms.acceleration):
        m.free_initial(x)
        m.periodic(x)


def _values(var) -> np.ndarray:
    return np.array(list(var.value), dtype=float)


def solution(problem: TrackingProblem, built: GekkoModel, objective: float, presolve, report,
             timings: dict) -> Solution:
    """The solved model's values at the time points."""
    ms, cable = built.mothership, built.cable
    return Solution(problem.solve_times, np.array([_values(p) for p in ms.position]),
                    np.array([_values(v) for v in ms.air_velocity]),
                    np.array([_values(a) for a in ms.acceleration]),
                    np.array([[_values(x) for x in joint] for joint in cable.positions]),
                    np.array([[_values(v) for v in joint] for joint in cable.velocities]),
                    objective, presolve, report, timings)


def _released(err: SolveError, keep_folder: bool) -> SolveError:
    """The presolve keeps its folder for the warm start; on failure honour the caller's wish."""
    if not keep_folder:
        shutil.rmtree(err.run_folder, ignore_errors=True)
    return headed(err, folder_kept=keep_folder)


def solve_problem(problem: TrackingProblem, tuning: MPCTuning, guess: Guess, *, keep_folder: bool = False,
                  extend: Extension | None = None, timers: bool = False) -> Solution:
    """Build the model, run the COLDSTART pass and the optimisation; raise SolveError on failure."""
    with guarded_model("tow_mpc", keep_folder) as m:
        built_at = time.perf_counter()
        built = build(m, problem, tuning, guess, extend)
        timings = {"build": time.perf_counter() - built_at}
        m.options.COLDSTART, m.options.DIAGLEVEL = 1, int(timers)
        # The pass simulates (every MV fixed: no degree of freedom), and an inequality's slack is one.
        m._equations[:] = [e for e in m._equations if e not in built.inequalities]
        try:
            presolve = solve(m, keep_folder=True, max_time=tuning.max_time)
        except SolveError as err:
            raise _released(err, keep_folder) from None
        m._equations.extend(built.inequalities)
        for a, values in zip(built.mothership.acceleration, guess.accelerations):
            a.value = values  # after a solve u[0] would otherwise silently become 1.0
        m.options.COLDSTART, m.options.TIME_SHIFT = 0, 0
        if problem.initial == "periodic":
            make_periodic(m, built)
        try:
            report = solve(m, keep_folder=keep_folder, max_time=tuning.max_time)
        except SolveError as err:
            raise headed(err, presolve) from None
    timings.update(presolve=presolve.wall_time_s, optimisation=report.wall_time_s)
    return solution(problem, built, report.objective, presolve, report, timings)
