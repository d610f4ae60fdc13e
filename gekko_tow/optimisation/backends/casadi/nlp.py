"""The trajectory NLP compiled by CasADi: GEKKO's transcription
(:mod:`gekko_tow.optimisation.transcription`), built once per problem structure and solved by
IPOPT with exact second derivatives.

Decision variables, in the order of ``z``: the state x₀ at the first time point (fixed by its
bounds unless periodic), the states at every step's collocation points after the first, a_m at the
K+1 time points (a_m(t₀) fixed unless periodic, as GEKKO's u[0]), the L1 slacks of every CV's
dead-band at every point (e_hi, e_lo ≥ 0) and of every move of a_m (d ≥ |Δa_m|, DCOST).  What
changes between solves of one structure is a parameter or a bound: the start state, the desired
path and the wind at every point, the tracking weights, the reference trajectories and the CV
biases.  So a receding-horizon loop, a wind continuation or a sweep re-uses one compiled solver,
and the COLDSTART pass is the same NLP with every a_m fixed (a collocated simulation of the guess).
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ....model.cable import Coefficients, joint_forces, joint_masses
from ....model.forces import CableModel
from ....model.system import TowSystem
from ...problem import MPCTuning, TrackingProblem
from ...transcription import (
    AIRSPEED_FLOOR,
    GAMMA_BOUND,
    HEADING_RATE_EPS,
    collocation_matrix,
    dead_bands,
    mv_weights,
)
from .mathns import CASADI

SUCCESS = {"Solve_Succeeded": "Optimal Solution Found",  # CasADi's status: IPOPT's EXIT line, as GEKKO reports
           "Solved_To_Acceptable_Level": "Solved To Acceptable Level"}
# IPOPT's own options first, the tuning's lines after (they override): IPOPT's gradient-based
# scaling of the 10⁴-weighted dead-band rows took sec5a_wind0_free 797 iterations, none 16
# (GEKKO's APM scales the variables itself, SCALING = 1).  MUMPS is the wheel's linear solver.
DEFAULT_OPTIONS = (("nlp_scaling_method", "none"), ("linear_solver", "mumps"))


@dataclass(frozen=True)
class Structure:
    """Everything that shapes the NLP (the rest are parameters and bounds): its cache key."""

    system: TowSystem
    cable_model: CableModel
    steps: int
    step: float
    nodes: int
    mv_type: int
    cv_names: tuple
    ground: bool
    tension_limits: bool
    cv_weights: tuple
    dcost: float
    dcost_slope: float
    max_acceleration: float
    max_acceleration_change: float
    options: tuple
    expand: bool = False

    @classmethod
    def of(cls, problem: TrackingProblem, tuning: MPCTuning, max_iter: int | None = None,
           max_time: float | None = None) -> Structure:
        bands = dead_bands(problem, tuning)
        options = (*DEFAULT_OPTIONS, *_ipopt_options(tuning.solver_options),
                   ("max_iter", tuning.max_iter if max_iter is None else max_iter),
                   ("max_wall_time", float(tuning.max_time if max_time is None else max_time)))
        return cls(problem.system, problem.cable_model, len(problem.solve_times) - 1, problem.solve_step,
                   tuning.nodes, tuning.mv_type, tuple(bands), problem.limits_on == "ground",
                   problem.tension_limits, tuple(b.weight for b in bands.values()), tuning.dcost,
                   tuning.mv_dcost_slope, tuning.max_acceleration, tuning.max_acceleration_change, options)

    def with_options(self, extra: tuple, expand: bool | None = None) -> Structure:
        """The same NLP with more IPOPT options (later ones win), expanded to SX or not (None: as is)."""
        return dataclasses.replace(self, options=self.options + tuple(extra),
                                   expand=self.expand if expand is None else expand)

    @property
    def links(self) -> int:
        return self.system.cable.links

    @property
    def states(self) -> int:
        return 6 + 6 * self.links

    @property
    def points(self) -> int:
        """Collocation points per step after the first."""
        return self.nodes - 1


def _ipopt_options(lines) -> tuple:
    """GEKKO-style option lines ("name value") as IPOPT options with typed values."""
    out = []
    for line in lines:
        name, _, text = line.strip().partition(" ")
        text = text.strip()
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                continue
        else:
            value = text
        out.append((name, value))
    return tuple(out)


@functools.lru_cache(maxsize=8)
def point_function(structure: Structure) -> ca.Function:
    """(x, a_m, wind at joints 0..N, coefficients) → (rhs, the CVs, the drogue's position) at one
    point; the coefficients are the drogue's C_D, C_L and the cable drag factor
    (:class:`~gekko_tow.model.cable.Coefficients`), a parameter so that a controller can adapt them.

    The dynamics are in GEKKO's form: ṗ_m = v_m + w (11), v̇_m = a_m (12), ṗ_j = v_j and
    m_j v̇_j = F_j, F_j from the shared :func:`~gekko_tow.model.cable.joint_forces`.
    """
    n, system = structure.links, structure.system
    x = ca.SX.sym("x", structure.states)
    a = ca.SX.sym("a", 3)
    w = ca.SX.sym("w", 3 * (n + 1))
    c = ca.SX.sym("c", 3)
    pm, vm = [x[i] for i in range(3)], [x[3 + i] for i in range(3)]
    pos = [tuple(x[6 + 3 * j + i] for i in range(3)) for j in range(n)]
    vel = [tuple(x[6 + 3 * n + 3 * j + i] for i in range(3)) for j in range(n)]
    winds = [tuple(w[3 * j + i] for i in range(3)) for j in range(n + 1)]
    inertial = tuple(v + wi for v, wi in zip(vm, winds[0]))
    forces = joint_forces(CASADI, system, structure.cable_model, tuple(pm), inertial, pos, vel, winds[0], winds,
                          Coefficients(c[0], c[1], c[2]))
    rhs = [*inertial, *[a[i] for i in range(3)], *[c for v in vel for c in v],
           *[c for f in forces.joint for c in f]]
    vn, ve, vd = inertial if structure.ground else vm
    speed = ca.sqrt(vn ** 2 + ve ** 2 + vd ** 2)
    gamma = ca.atan2(-vd, ca.sqrt(vn ** 2 + ve ** 2))  # V sin γ = -v_d, |γ| < π/2
    heading_rate = (a[1] * vn - a[0] * ve) / (vn ** 2 + ve ** 2 + HEADING_RATE_EPS)
    cvs = [speed, gamma, heading_rate] + (list(forces.tension) if structure.tension_limits else [])
    return ca.Function("point", [x, a, w, c], [ca.vertcat(*rhs), ca.vertcat(*cvs), ca.vertcat(*pos[-1])])


def collocation_residuals(structure: Structure, starts, points: list, rhs: list) -> list:
    """The collocation equations of steps: for each point i after the first, m_j-scaled
    Ẋ_i − rhs_i, with Ẋ from X − x₀ = h M Ẋ.  ``starts`` is the state at each step's first point,
    ``points[i]`` and ``rhs[i]`` the states and right-hand sides at point i of every step (columns
    = steps; SX or MX alike)."""
    s, n = structure, structure.links
    inverse = np.linalg.inv(collocation_matrix(s.nodes))
    scale = ca.diag(ca.DM(np.concatenate([np.ones(6 + 3 * n), np.repeat(joint_masses(s.system), 3)])))
    return [scale @ (sum(inverse[i, j] * (points[j] - starts) for j in range(s.points)) / s.step) - rhs[i]
            for i in range(s.points)]


@functools.lru_cache(maxsize=8)
def step_simulator(structure: Structure) -> ca.Function:
    """Newton on one step's collocation equations: (X guess, [x₀, a_m at both ends, wind at the
    points, coefficients]) → X, the states at the step's points (the COLDSTART pass, step by step)."""
    s, n, p = structure, structure.links, structure.points
    x0, xs = ca.SX.sym("x0", s.states), ca.SX.sym("X", s.states, p)
    ua, ub, w = ca.SX.sym("ua", 3), ca.SX.sym("ub", 3), ca.SX.sym("w", 3 * (n + 1), p)
    c = ca.SX.sym("c", 3)
    weights = mv_weights(s.nodes, s.mv_type)
    f = point_function(s)
    rhs = [f(xs[:, i], weights[i, 0] * ua + weights[i, 1] * ub, w[:, i], c)[0] for i in range(p)]
    residuals = collocation_residuals(s, x0, [xs[:, i] for i in range(p)], rhs)
    g = ca.Function("step", [ca.vec(xs), ca.vertcat(x0, ua, ub, ca.vec(w), c)], [ca.vertcat(*residuals)])
    return ca.rootfinder("step_newton", "newton", g, {"abstol": 1e-9, "max_iter": 60, "error_on_fail": False})


class TowNLP:
    """The compiled NLP of one :class:`Structure` with its index maps (see the module docstring)."""

    def __init__(self, structure: Structure):
        s = structure
        self.structure = s
        nx, n, k, p = s.states, s.links, s.steps, s.points
        total = k * p
        ncv = len(s.cv_names)
        # MX over whole arrays, the point function mapped over every point: the graph is a few dozen
        # operations whatever the horizon, and its derivatives are the point function's (SX) mapped.
        # Points are ordered by their place in the step, then by step ("i-major"): the last p-th of
        # every array is the time points.
        sym = ca.MX.sym
        x0, xs = sym("x0", nx), sym("X", nx, total)
        u, e, d = sym("U", 3, k + 1), sym("E", 2 * ncv, total), sym("D", 3, k)
        wind, desired = sym("W", 3 * (n + 1), total), sym("P", 3, total)
        weight, refs, bias = sym("Q", 1, total), sym("R", 2 * ncv, total), sym("B", ncv)
        coefficients = sym("C", 3)

        at = [slice(i * k, (i + 1) * k) for i in range(p)]  # point i of every step
        weights = mv_weights(s.nodes, s.mv_type)  # (p, 2)
        u_points = ca.horzcat(*[weights[i, 0] * u[:, :-1] + weights[i, 1] * u[:, 1:] for i in range(p)])
        rhs, cvs, drogue = point_function(s).map(total)(xs, u_points, wind, ca.repmat(coefficients, 1, total))

        starts = ca.horzcat(x0, xs[:, at[-1]][:, :-1])  # the state at every step's first point
        residuals = [ca.vec(r) for r in collocation_residuals(s, starts, [xs[:, a] for a in at],
                                                             [rhs[:, a] for a in at])]
        biased = cvs + ca.repmat(bias, 1, total)
        hi, lo = e[:ncv, :], e[ncv:, :]
        move = u[:, 1:] - u[:, :-1]
        blocks = {
            "collocation": ca.vertcat(*residuals),
            "band_high": ca.vec(biased - hi - refs[ncv:, :]),  # y + b − e_hi ≤ tr_hi
            "band_low": ca.vec(biased + lo - refs[:ncv, :]),  # y + b + e_lo ≥ tr_lo
            "floor": ca.vec(cvs[0, :]),  # V ≥ AIRSPEED_FLOOR
            "gamma": ca.vec(cvs[1, :]),  # |γ| ≤ GAMMA_BOUND
            "move": ca.vec(move),  # |Δa_m| ≤ DMAX
            "move_high": ca.vec(move - d),
            "move_low": ca.vec(move + d),
            "periodic": ca.vertcat(xs[:, -1] - x0, u[:, -1] - u[:, 0]),
        }
        self.g_slices, offset = {}, 0
        for name, expr in blocks.items():
            self.g_slices[name] = slice(offset, offset + expr.numel())
            offset += expr.numel()
        # How each block's entries run in time, for a receding-horizon shift: (rows, steps, groups),
        # the vec'd block reshaped column-major, steps along the middle axis.  None: not shifted.
        self.g_time = {"collocation": (nx, k, p), "band_high": (ncv, k, p), "band_low": (ncv, k, p),
                       "floor": (1, k, p), "gamma": (1, k, p), "move": (3, k, 1), "move_high": (3, k, 1),
                       "move_low": (3, k, 1), "periodic": None}
        self.x_time = {"x0": None, "X": (nx, k, p), "U": (3, k + 1, 1), "E": (2 * ncv, k, p), "D": (3, k, 1)}
        tracking = ca.sum2(weight * ca.sum1((drogue - desired) ** 2))
        penalty = sum(s.cv_weights[c] * ca.sum2(hi[c, :] + lo[c, :]) for c in range(ncv))
        slope = np.array([1 + s.dcost_slope * j for j in range(k)])[None, :]
        moves = s.dcost * ca.sum2(ca.sum1(d) * slope)
        parts = {"x0": x0, "X": xs, "U": u, "E": e, "D": d}
        self.x_slices, offset = {}, 0
        for name, var in parts.items():
            self.x_slices[name] = (slice(offset, offset + var.numel()), var.shape)
            offset += var.numel()
        params = {"W": wind, "P": desired, "Q": weight, "R": refs, "B": bias, "C": coefficients}
        self.p_slices, offset = {}, 0
        for name, var in params.items():
            self.p_slices[name] = (slice(offset, offset + var.numel()), var.shape)
            offset += var.numel()
        z = ca.vertcat(*[ca.vec(v) for v in parts.values()])
        pv = ca.vertcat(*[ca.vec(v) for v in params.values()])
        g = ca.vertcat(*blocks.values())
        self.size_x, self.size_g, self.size_p = z.numel(), g.numel(), pv.numel()
        # expand: the whole graph as SX before its derivatives are made.  Measured on sec5a_wind0_free
        # (186 points, load 7): MX builds in 3.3 s and takes 210 ms per Hessian; SX in 24 s and 64 ms.
        # So a single solve stays MX, and a controller, built once and re-solved every step, expands.
        options = {"print_time": False, "expand": s.expand,
                   "ipopt": {"print_level": 0, "sb": "yes", **dict(s.options)}}
        self.solver = ca.nlpsol("tow", "ipopt", {"x": z, "p": pv, "f": tracking + penalty + moves, "g": g}, options)
        self.evaluate = ca.Function("cvs", [z, pv], [cvs])

    # -- packing --------------------------------------------------------------------------
    def pack(self, kind: str, values: dict) -> np.ndarray:
        """A flat x or p vector from named blocks (column-major, as CasADi's vec)."""
        slices, size = (self.x_slices, self.size_x) if kind == "x" else (self.p_slices, self.size_p)
        out = np.zeros(size)
        for name, array in values.items():
            where, shape = slices[name]
            array = np.asarray(array, dtype=float)
            array = array.reshape(shape, order="F") if array.size == np.prod(shape) else np.broadcast_to(array, shape)
            out[where] = array.ravel(order="F")
        return out

    def unpack(self, kind: str, vector, name: str) -> np.ndarray:
        where, shape = (self.x_slices if kind == "x" else self.p_slices)[name]
        return np.asarray(vector, dtype=float).ravel()[where].reshape(shape, order="F")

    def shifted(self, kind: str, vector, steps: int) -> np.ndarray:
        """``vector`` (x or g sized: a solution or its multipliers) moved ``steps`` control steps
        earlier in time, each block's last column held: the warm start of the next re-solve."""
        vector = np.asarray(vector, dtype=float).ravel().copy()
        layout = self.x_time if kind == "x" else self.g_time
        slices = {name: (self.x_slices[name][0] if kind == "x" else self.g_slices[name]) for name in layout}
        for name, timing in layout.items():
            if timing is None or steps <= 0:
                continue
            block = vector[slices[name]].reshape(timing, order="F")
            moved = min(steps, timing[1] - 1)
            block = np.concatenate([block[:, moved:], np.repeat(block[:, -1:], moved, axis=1)], axis=1)
            vector[slices[name]] = block.ravel(order="F")
        return vector

    def bounds(self, *, start: np.ndarray | None, first_move: np.ndarray | None, moves: np.ndarray | None,
               periodic: bool) -> tuple:
        """(lbx, ubx, lbg, ubg): x₀ fixed at ``start`` (None: free), a_m(t₀) at ``first_move`` (None:
        free), every a_m at ``moves`` (the COLDSTART pass; None: free within its bounds)."""
        s, inf = self.structure, np.inf
        lbx, ubx = np.full(self.size_x, -inf), np.full(self.size_x, inf)
        where = self.x_slices
        if start is not None:
            lbx[where["x0"][0]] = ubx[where["x0"][0]] = start
        u_where, u_shape = where["U"]
        u_lo = np.full(u_shape, -s.max_acceleration)
        u_hi = np.full(u_shape, s.max_acceleration)
        if first_move is not None:
            u_lo[:, 0] = u_hi[:, 0] = first_move
        if moves is not None:
            u_lo, u_hi = moves, moves
        lbx[u_where], ubx[u_where] = u_lo.ravel(order="F"), u_hi.ravel(order="F")
        # The COLDSTART pass (every a_m fixed) is a simulation: GEKKO turns the CVs' STATUS off
        # (no dead-band, slacks at 0) and DMAX does not apply.
        coldstart = moves is not None
        for name in ("E", "D"):
            lbx[where[name][0]] = 0.0
        if coldstart:
            ubx[where["E"][0]] = 0.0
        lbg, ubg = np.zeros(self.size_g), np.zeros(self.size_g)
        g = self.g_slices
        lbg[g["band_high"]], ubg[g["band_high"]] = -inf, inf if coldstart else 0.0
        lbg[g["band_low"]], ubg[g["band_low"]] = -inf if coldstart else 0.0, inf
        lbg[g["floor"]], ubg[g["floor"]] = AIRSPEED_FLOOR, inf
        lbg[g["gamma"]], ubg[g["gamma"]] = -GAMMA_BOUND, GAMMA_BOUND
        change = inf if coldstart else s.max_acceleration_change
        lbg[g["move"]], ubg[g["move"]] = -change, change
        lbg[g["move_high"]], ubg[g["move_high"]] = -inf, 0.0
        lbg[g["move_low"]], ubg[g["move_low"]] = 0.0, inf
        if not periodic:
            lbg[g["periodic"]], ubg[g["periodic"]] = -inf, inf
        return lbx, ubx, lbg, ubg


@functools.lru_cache(maxsize=8)
def compiled(structure: Structure) -> TowNLP:
    """The NLP of ``structure``, built once per process (building takes seconds, a solve less)."""
    return TowNLP(structure)
