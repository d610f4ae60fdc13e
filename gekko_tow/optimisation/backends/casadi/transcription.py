"""Solving one trajectory problem on the compiled NLP: the guess on the collocation points, the
COLDSTART pass (every a_m fixed at the guess: a collocated simulation, as GEKKO's), then the
optimisation warm-started from it; IPOPT's verdict becomes a :class:`SolveReport` or a
:class:`~gekko_tow.errors.SolveError`."""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from ....errors import SolveError, SolverTimeLimit
from ....model.cable import Coefficients
from ....model.paths import sample
from ....model.table import joint_arrays, position_columns, vector_columns
from ...guess import Guess
from ...problem import MPCTuning, TrackingProblem
from ...report import Solution, SolveReport, headed
from ...transcription import counted, dead_bands, node_times, param_at_nodes, point_weight, reference_trajectories
from .nlp import SUCCESS, Structure, TowNLP, compiled, point_function, step_simulator

EXTENDS = False  # the extend= hook adds GEKKO objects: solve_trajectory refuses it here before any work


def state_matrix(frame, wind, links: int) -> np.ndarray:
    """The NLP's state rows (p_m, v_m, joint positions, joint velocities) of a trajectory table, (nx, T)."""
    pm = frame[position_columns("mothership")].to_numpy().T
    vm = frame[vector_columns("mothership_vel", "m_s")].to_numpy().T - np.asarray(wind, dtype=float)[:, None]
    pos, vel = joint_arrays(frame, links)
    return np.vstack([pm, vm, pos.reshape(3 * links, -1), vel.reshape(3 * links, -1)])


def imajor(values: np.ndarray) -> np.ndarray:
    """An array over every step's points, (K, p), in the NLP's order: by place in the step, then step."""
    return np.asarray(values).T.ravel()


def initial_point(nlp: TowNLP, times: np.ndarray, states: np.ndarray, accelerations: np.ndarray) -> dict:
    """x₀, the points' states (linear between the time points) and a_m of a guess on the grid."""
    s = nlp.structure
    points = imajor(node_times(times, s.nodes))
    interpolated = np.array([np.interp(points, times, row) for row in states])
    moves = np.abs(np.diff(accelerations, axis=1))
    return {"x0": states[:, 0], "X": interpolated, "U": accelerations, "D": moves}


def collocated_flight(nlp: TowNLP, init: dict, wind: np.ndarray, coefficients) -> tuple[dict, SolveReport]:
    """The COLDSTART pass as GEKKO runs it in effect: the guess's a_m fixed, the collocation
    equations solved step by step by Newton from the guess's points (a collocated simulation), so
    the optimisation starts from a point that satisfies the transcription.  ``wind`` is the point
    wind, (3(N+1), K·p) in the NLP's order; ``coefficients`` the model's (3,), as the NLP's "C"."""
    s = nlp.structure
    k, p = s.steps, s.points
    newton = step_simulator(s)
    xs = np.array(init["X"], dtype=float).reshape(s.states, p, k)  # i-major columns: (nx, p, K)
    u = np.asarray(init["U"], dtype=float)
    w = np.asarray(wind, dtype=float).reshape(-1, p, k)
    start = time.perf_counter()
    state, iterations = np.asarray(init["x0"], dtype=float), 0
    for j in range(k):
        guess = xs[:, :, j]
        if j:  # from the state reached, moved with the guess's own change over the step
            guess = guess - xs[:, -1:, j - 1] + state[:, None]
        solved = newton(guess.ravel(order="F"), np.concatenate([state, u[:, j], u[:, j + 1],
                                                                w[:, :, j].ravel(order="F"), coefficients]))
        stats = newton.stats()
        iterations += int(stats.get("iter_count", 0))
        if not stats.get("success", False):
            raise SolveError(f"COLDSTART pass: Newton on step {j + 1} of {k}: {stats.get('return_status')}",
                             iterations, "", False, None, f"CasADi/Newton COLDSTART pass failed on step {j + 1}")
        xs[:, :, j] = np.asarray(solved).reshape(s.states, p, order="F")
        state = xs[:, -1, j]
    wall = time.perf_counter() - start
    report = SolveReport(iterations, wall, wall, 0.0, "Optimal Solution Found", None,
                         f"CasADi/Newton COLDSTART pass: {k} steps, {iterations} Newton iterations, {wall:.3f} s")
    return {**init, "X": xs.reshape(s.states, p * k)}, report


def cvs_at(nlp: TowNLP, x0: np.ndarray, a0: np.ndarray, joint_wind, coefficients=None) -> np.ndarray:
    """The CVs of state ``x0`` flying ``a0`` in the wind at joints 0..N, (N+1, 3), with the model's
    ``coefficients`` (default the system's): the point function at one instant (t₀, for the
    reference trajectories and the measured CVs' bias)."""
    wind = np.asarray(joint_wind, dtype=float).ravel()
    c = Coefficients.of(nlp.structure.system) if coefficients is None else coefficients
    return np.asarray(point_function(nlp.structure)(x0, a0, wind, np.asarray(c, dtype=float))[1]).ravel()


def coldstart(nlp: TowNLP, init: dict, p: np.ndarray) -> tuple[np.ndarray, SolveReport]:
    """The COLDSTART pass from the guess ``init`` (:func:`initial_point`): the collocated flight
    step by step with its slacks set, or, if Newton loses a step, the pass as one NLP with every
    a_m fixed by its bounds.  Returns the NLP vector the optimisation starts from."""
    try:
        flown, presolve = collocated_flight(nlp, init, nlp.unpack("p", p, "W"), nlp.unpack("p", p, "C").ravel())
        return with_slacks(nlp, nlp.pack("x", flown), p), presolve
    except SolveError as newton:
        presolved, presolve = run(nlp.solver, nlp.pack("x", init), p, nlp.bounds(
            start=init["x0"], first_move=None, moves=init["U"], periodic=False), label="COLDSTART pass")
        presolve = dataclasses.replace(presolve, log=f"{newton.log}; then as one NLP:\n{presolve.log}")
        return np.asarray(presolved["x"]).ravel(), presolve


def with_slacks(nlp: TowNLP, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``z`` with every dead-band slack at its least value for its states (e = max(0, excess))."""
    cvs = np.asarray(nlp.evaluate(z, p))
    ncv = cvs.shape[0]
    refs, bias = nlp.unpack("p", p, "R"), nlp.unpack("p", p, "B")
    biased = cvs + bias.reshape(-1, 1)
    slacks = np.vstack([np.maximum(0.0, biased - refs[ncv:]), np.maximum(0.0, refs[:ncv] - biased)])
    z = z.copy()
    z[nlp.x_slices["E"][0]] = slacks.ravel(order="F")
    return z


def parameters(nlp: TowNLP, problem: TrackingProblem, tuning: MPCTuning, *, offset: float = 0.0,
               joint_wind=None, y0=None, bias=None, backoff=None, target_shift=None,
               coefficients=None) -> np.ndarray:
    """The parameter vector: the wind at every point (the problem's, or ``joint_wind`` (K, p, N+1, 3)),
    the desired path at ``offset`` + the points' times (plus ``target_shift`` (3, K+1), given at the
    time points and held over each step as a GEKKO Param is), the tracking weights, the reference
    trajectories (from the CVs' values ``y0`` at t₀ when TR_INIT > 0) onto the dead-bands (backed
    off by ``backoff``, see :func:`~gekko_tow.optimisation.transcription.dead_bands`), the CV biases
    and the model's coefficients (default the system's, :class:`~gekko_tow.model.cable.Coefficients`)."""
    s = nlp.structure
    times = problem.solve_times
    points = imajor(node_times(times, s.nodes))
    total = points.size
    wind = np.tile(np.asarray(problem.wind, dtype=float), s.links + 1)[:, None] if joint_wind is None \
        else np.asarray(joint_wind, dtype=float).reshape(total, -1).T
    desired = np.asarray(sample(problem.path, offset + points), dtype=float)
    if target_shift is not None:
        desired = desired + np.array([imajor(param_at_nodes(row, s.nodes)) for row in target_shift])
    weight = point_weight(problem, tuning) * imajor(param_at_nodes(counted(problem, tuning), s.nodes))[None, :]
    bands = dead_bands(problem, tuning, backoff)
    start = np.zeros(len(bands)) if y0 is None else np.asarray(y0, dtype=float)
    refs = np.array([[imajor(side) for side in reference_trajectories(b, y, times, tuning)]
                     for b, y in zip(bands.values(), start)])
    refs = np.vstack([refs[:, 0, :], refs[:, 1, :]])  # rows: tr_lo of every CV, then tr_hi
    return nlp.pack("p", {"W": wind, "P": desired, "Q": weight, "R": refs,
                          "B": np.zeros(len(bands)) if bias is None else bias,
                          "C": Coefficients.of(s.system) if coefficients is None else coefficients})


def run(solver, x_init: np.ndarray, p: np.ndarray, bounds: tuple, *, lam_x=None, lam_g=None,
        label: str = "optimisation") -> tuple[dict, SolveReport]:
    """One IPOPT solve of a compiled ``solver`` (``casadi.nlpsol``); a failure raises SolveError
    (SolverTimeLimit at the wall-time limit)."""
    lbx, ubx, lbg, ubg = bounds
    x_init = np.clip(x_init, lbx, ubx)
    args = {"x0": x_init, "p": p, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
    if lam_x is not None:
        args.update(lam_x0=lam_x, lam_g0=lam_g)
    start = time.perf_counter()
    out = solver(**args)
    wall = time.perf_counter() - start
    stats = solver.stats()
    status = stats.get("return_status", "unknown")
    iterations = int(stats.get("iter_count", 0))
    objective = float(out["f"])
    log = _log(label, stats, objective)
    if status not in SUCCESS:
        error = SolverTimeLimit if status == "Maximum_WallTime_Exceeded" else SolveError
        raise error(status, iterations, "", False, objective, log)
    solver_time = float(stats.get("t_wall_total", wall))
    return out, SolveReport(iterations, wall, solver_time, objective, SUCCESS[status], None, log)


def _log(label: str, stats: dict, objective: float) -> str:
    """A short IPOPT history (the wheel's IPOPT prints to the C stream, which Python cannot capture)."""
    history = stats.get("iterations", {})
    lines = [f"CasADi/IPOPT {label}: {stats.get('return_status')} after {stats.get('iter_count')} iterations, "
             f"objective {objective:.10g}, {stats.get('t_wall_total', float('nan')):.3f} s"]
    for i, (obj, pr, du) in enumerate(zip(history.get("obj", []), history.get("inf_pr", []),
                                          history.get("inf_du", []))):
        lines.append(f"{i:4d} {obj: .8e} {pr: .2e} {du: .2e}")
    return "\n".join(lines)


def solution(nlp: TowNLP, problem: TrackingProblem, z: np.ndarray) -> dict:
    """The time-point arrays of an NLP vector (x₀ and every step's last point)."""
    s = nlp.structure
    x0 = nlp.unpack("x", z, "x0")
    points = nlp.unpack("x", z, "X")
    states = np.column_stack([x0, points[:, (s.points - 1) * s.steps:]])  # the time points: the last p-th
    n = s.links
    return {"mothership_position": states[0:3], "mothership_air_velocity": states[3:6],
            "acceleration": nlp.unpack("x", z, "U"),
            "joint_positions": states[6:6 + 3 * n].reshape(n, 3, -1),
            "joint_velocities": states[6 + 3 * n:].reshape(n, 3, -1)}


def solve_problem(problem: TrackingProblem, tuning: MPCTuning, guess: Guess, *, keep_folder: bool = False,
                  extend=None, timers: bool = False) -> Solution:
    """Compile (or re-use) the NLP, run the COLDSTART pass and the optimisation; raise SolveError on failure.

    ``keep_folder`` and ``timers`` are GEKKO's and have no meaning here (no run folder; IPOPT's
    own timings are in the reports).
    """
    built_at = time.perf_counter()
    nlp = compiled(Structure.of(problem, tuning))
    timings = {"build": time.perf_counter() - built_at}
    times = problem.solve_times
    states = state_matrix(guess.frame, problem.wind, problem.system.cable.links)
    accelerations = np.asarray(guess.accelerations, dtype=float)
    init = initial_point(nlp, times, states, accelerations)
    wind = np.tile(np.asarray(problem.wind, dtype=float), (problem.system.cable.links + 1, 1))
    y0 = None if tuning.tr_init == 0 else cvs_at(nlp, states[:, 0], accelerations[:, 0], wind)
    p = parameters(nlp, problem, tuning, y0=y0)
    try:
        start, presolve = coldstart(nlp, init, p)
    except SolveError as err:
        raise headed(err) from None
    periodic = problem.initial == "periodic"
    bounds = nlp.bounds(start=None if periodic else states[:, 0], first_move=None if periodic else accelerations[:, 0],
                        moves=None, periodic=periodic)
    try:
        optimised, report = run(nlp.solver, start, p, bounds)
    except SolveError as err:
        raise headed(err, presolve) from None
    timings.update(presolve=presolve.wall_time_s, optimisation=report.wall_time_s)
    arrays = solution(nlp, problem, np.asarray(optimised["x"]).ravel())
    return Solution(times, objective=report.objective, presolve=presolve, report=report, timings=timings, **arrays)

