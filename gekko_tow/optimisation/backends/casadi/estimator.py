"""The moving-horizon estimator compiled by CasADi: the GEKKO estimator's problem (the same 2-link
model through the shared point function, the same collocation, the same L1 dead-band or squared
fit, the same DMAX on the parameters), built once per window shape and solved by IPOPT with exact
second derivatives (see :mod:`gekko_tow.optimisation.estimation` for what is fitted to what).

Decision variables: the state at the window's first reading (free, as GEKKO's ``free_initial``),
the states at every step's collocation points, the six parameters (wind, C_D, C_L, drag factor;
those not estimated fixed by their bounds, the others within DMAX of the previous estimate) and,
for the L1 fit, the slacks e⁺, e⁻ ≥ 0 of every residual outside its dead-band.  Parameters of the
NLP: the measured accelerations at the readings' times (linear between them, MV_TYPE = 1), the
readings themselves, and the last estimate (the centre of DMAX and of the arrival cost).

Where it differs from the GEKKO estimator, and why it does not change the optimum:

* GEKKO's grid has one step beyond the newest reading, which APM does not fit: a free stretch of
  trajectory without cost.  Here the window ends at the newest reading.
* WMODEL (a pull to the previous solve's prediction) is GEKKO's alone: the settings refuse a
  non-zero ``wmodel`` here.

GEKKO's MEAS_GAP is the dead-band's whole width (a residual within ±MEAS_GAP/2 costs nothing):
on the same noisy readings the estimates of the two back ends agree to a median 0.24–0.36 % in C_D
and 0.07 m/s in wind with a band of ±MEAS_GAP/2 here, and to 1.2 % and 0.15–0.16 m/s with
±MEAS_GAP (``benchmarks/mhe_backends.py``).

Warm start: the previous solution moved on by the steps since it, the new steps simulated from its
end by Newton on the collocation equations; the first window, and a window whose warm start did
not solve, try three starts from the readings and a quasi-static cable in turn
(:meth:`Estimator._cold_starts`).
"""
from __future__ import annotations

import functools
import itertools

import casadi as ca
import numpy as np

from ....errors import SolveError
from ....model.forces import CableModel
from ....model.state import CableState
from ....model.system import TowSystem
from ....simulation.sensors import Readings
from ...estimation import PARAMETER_BOUNDS, PARAMETERS, EstimatorSettings, MovingHorizonEstimate
from ...transcription import lobatto, mv_weights
from ...window import WindowEstimator
from .nlp import Structure, collocation_residuals, point_function, step_simulator
from .transcription import run

# The six parameters in the NLP's order, and the entry of PARAMETERS each belongs to.
THETA = ("wind", "wind", "wind", "drogue_cd", "drogue_cl", "cable_drag_factor")
assert set(THETA) == set(PARAMETERS)
TENSION_ROW = 3  # the point function's CVs: V_a, γ_a, ψ̇, then the links' tensions (the first: at the mothership)


def structure_of(system: TowSystem, model: CableModel, settings: EstimatorSettings) -> Structure:
    """The point function's and the collocation's structure for the estimator's window: no CV
    limits, no moves; the tensions among the CVs (the load cell's)."""
    return Structure(system=system, cable_model=model, steps=settings.window_steps, step=settings.step,
                     nodes=settings.nodes, mv_type=1, cv_names=(), ground=False, tension_limits=True, cv_weights=(),
                     dcost=0.0, dcost_slope=0.0, max_acceleration=np.inf, max_acceleration_change=np.inf, options=())


class EstimatorNLP:
    """The compiled MHE of one window shape and measured set, with its index maps."""

    def __init__(self, system: TowSystem, model: CableModel, settings: EstimatorSettings, measured: tuple):
        s = self.structure = structure_of(system, model, settings)
        nx, n, k, p = s.states, s.links, s.steps, s.points
        sym = ca.MX.sym
        x0, xs, theta = sym("x0", nx), sym("X", nx, k * p), sym("theta", len(THETA))
        accelerations = sym("A", 3, k + 1)
        sizes = {"position": 3, "velocity": 3, "air_velocity": 3, "drogue_position": 3, "tension": 1}
        rows = sum(sizes[name] for name in measured)
        readings = sym("Y", rows, k + 1)
        wind, coefficients = theta[0:3], theta[3:6]
        joint_wind = ca.repmat(wind, n + 1, 1)
        f = point_function(s)

        at = [slice(i * k, (i + 1) * k) for i in range(p)]  # point i of every step (i-major, as the trajectory NLP)
        weights = mv_weights(s.nodes, 1)
        u_points = ca.horzcat(*[weights[i, 0] * accelerations[:, :-1] + weights[i, 1] * accelerations[:, 1:]
                                for i in range(p)])
        rhs, _, _ = f.map(k * p)(xs, u_points, ca.repmat(joint_wind, 1, k * p), ca.repmat(coefficients, 1, k * p))
        starts = ca.horzcat(x0, xs[:, at[-1]][:, :-1])
        collocation = ca.vertcat(*[ca.vec(r) for r in collocation_residuals(s, starts, [xs[:, a] for a in at],
                                                                            [rhs[:, a] for a in at])])
        # What the sensors would read of the model at the readings' times t_{k-W} … t_k.
        states = ca.horzcat(x0, xs[:, at[-1]])
        _, cvs, drogue = f.map(k + 1)(states, accelerations, ca.repmat(joint_wind, 1, k + 1),
                                      ca.repmat(coefficients, 1, k + 1))
        expressions = {"position": states[0:3, :], "velocity": states[3:6, :] + ca.repmat(wind, 1, k + 1),
                       "air_velocity": states[3:6, :], "drogue_position": drogue, "tension": cvs[TENSION_ROW, :]}
        model_readings = ca.vertcat(*[expressions[name] for name in measured])
        residual = model_readings - readings
        weight = np.concatenate([np.full(sizes[name], settings.weights[name]) for name in measured])[:, None]
        self.gap = np.concatenate([np.full(sizes[name], 0.5 * settings.gap_sigmas * settings.sigmas[name])
                                   for name in measured])  # MEAS_GAP is the band's width: ±half of it
        parts = [x0, xs, theta]
        constraints = [collocation]
        if settings.ev_type == 1:  # L1 outside the dead-band: e⁺ ≥ r − gap/2, e⁻ ≥ −r − gap/2, e ≥ 0
            slack = sym("E", 2 * rows, k + 1)
            parts.append(slack)
            constraints += [ca.vec(residual - slack[:rows, :]), ca.vec(-residual - slack[rows:, :])]
            objective = ca.sum1(ca.sum2(ca.repmat(weight, 2, 1) * slack))
        else:
            objective = ca.sum1(ca.sum2(weight * residual ** 2))
        # The parameters' arrival cost about the last estimate (EstimatorSettings.change_cost).
        last = sym("theta_last", len(THETA))
        scale = np.array([float(name in settings.estimate) / settings.dmax(name) ** 2 for name in THETA])
        objective += settings.change_cost * ca.dot(scale, (theta - last) ** 2)
        z = ca.vertcat(*[ca.vec(v) for v in parts])
        pv = ca.vertcat(ca.vec(accelerations), ca.vec(readings), last)
        g = ca.vertcat(*constraints)
        self.sizes = {"x0": nx, "X": nx * k * p, "E": z.numel() - nx * (k * p + 1) - len(THETA)}
        self.size_x, self.size_g = z.numel(), g.numel()
        self.lbg = np.zeros(self.size_g)
        self.ubg = np.zeros(self.size_g)
        if settings.ev_type == 1:  # the band rows, column by column (a reading time each)
            self.lbg[collocation.numel():] = -np.inf
            self.ubg[collocation.numel():] = np.tile(self.gap, 2 * (k + 1))
        problem = {"x": z, "p": pv, "f": objective, "g": g}
        self.solvers = {budget: ca.nlpsol("tow_mhe", "ipopt", problem, _options(settings, budget))
                        for budget in {settings.time_budget, max(settings.time_budget, settings.first_time_budget)}}
        self.residual = ca.Function("residual", [z, pv], [residual])

    def pack(self, x0, xs, theta, slack=None) -> np.ndarray:
        """z from its blocks (``xs`` (nx, K·p) i-major; ``slack`` (2·rows, K+1), zeros if None)."""
        blocks = [np.asarray(x0, dtype=float).ravel(), np.asarray(xs, dtype=float).ravel(order="F"),
                  np.asarray(theta, dtype=float).ravel()]
        if self.sizes["E"]:
            blocks.append(np.zeros(self.sizes["E"]) if slack is None
                          else np.asarray(slack, dtype=float).ravel(order="F"))
        return np.concatenate(blocks)

    def unpack(self, z) -> tuple:
        """(x0, X (nx, K·p), theta) of z."""
        s, z = self.structure, np.asarray(z, dtype=float).ravel()
        nx, total = s.states, s.steps * s.points
        x0 = z[:nx]
        xs = z[nx:nx * (total + 1)].reshape((nx, total), order="F")
        return x0, xs, z[nx * (total + 1):nx * (total + 1) + len(THETA)]

    def with_slacks(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``z`` with every slack at its least value for its states (e = max(0, |r| − gap/2))."""
        if not self.sizes["E"]:
            return z
        r = np.asarray(self.residual(z, p))
        gap = self.gap[:, None]
        slack = np.vstack([np.maximum(0.0, r - gap), np.maximum(0.0, -r - gap)])
        return np.concatenate([z[:z.size - self.sizes["E"]], slack.ravel(order="F")])


def _options(settings: EstimatorSettings, budget: float) -> dict:
    # IPOPT's monotone barrier, not the adaptive one GEKKO's estimator asks APM for: on the estimator
    # tests' flights (4- and 6-step windows, noise-free and noisy) adaptive ran 1-4 of 9 solves to the
    # 200-iteration limit, monotone none (median 34 iterations).
    return {"print_time": False, "expand": True,
            "ipopt": {"print_level": 0, "sb": "yes", "linear_solver": "mumps", "mu_strategy": "monotone",
                      "max_iter": settings.max_iter, "max_wall_time": float(budget)}}


@functools.lru_cache(maxsize=4)
def compiled(system: TowSystem, model: CableModel, settings: EstimatorSettings, measured: tuple) -> EstimatorNLP:
    """The MHE of a window shape, built once per process (a loop and its repeated flights share it)."""
    return EstimatorNLP(system, model, settings, measured)


class Estimator(WindowEstimator):
    """The compiled MHE, built at the first reading and re-solved at every later one.

    Parameters
    ----------
    system : TowSystem
        The estimator's model (the controller's: 2 links).
    model : CableModel
        Its cable model.
    settings : EstimatorSettings
    prior : Prior
        Where the parameters start.
    """

    def _start(self, first: Readings) -> None:
        self.nlp = compiled(self.system, self.model, self.settings, self.measured)
        self.newton = step_simulator(self.nlp.structure)
        last = self.last
        self.theta = np.array([*last.wind, last.drogue_cd, last.drogue_cl, last.cable_drag_factor], dtype=float)
        self.z = None  # the last solution

    # -- the window's numbers ----------------------------------------------------------------
    def _parameters(self, window: list) -> np.ndarray:
        accelerations = self.accelerations(window)
        readings = np.vstack([self.series(window, name) for name in self.measured])
        return np.concatenate([accelerations.ravel(order="F"), readings.ravel(order="F"), self.theta])

    def _flown(self, x0: np.ndarray, guesses: np.ndarray, accelerations: np.ndarray, theta: np.ndarray) -> tuple:
        """The steps simulated from ``x0`` by Newton on their collocation equations, driven by
        ``accelerations`` (3, steps+1); ``guesses`` (nx, p, steps) start each step's Newton (moved
        to where the state is).  Returns (points (nx, p, steps), Newton iterations)."""
        s = self.nlp.structure
        wind = np.tile(np.tile(theta[:3], s.links + 1), s.points)
        state, out, iterations = np.asarray(x0, dtype=float), [], 0
        for j in range(guesses.shape[2]):
            guess = guesses[:, :, j] - guesses[:, -1:, j - 1] + state[:, None] if j else guesses[:, :, j]
            solved = np.asarray(self.newton(guess.ravel(order="F"), np.concatenate(
                [state, accelerations[:, j], accelerations[:, j + 1], wind, theta[3:]])))
            solved = solved.reshape(guess.shape, order="F")
            stats = self.newton.stats()
            iterations += int(stats.get("iter_count", 0))
            points = solved if stats.get("success", False) else guess
            out.append(points)
            state = points[:, -1]
        return np.stack(out, axis=2), iterations

    def _cold_starts(self, window: list, first: bool):
        """Starting points from the readings, tried in turn until one solves: the readings with a
        quasi-static cable, linear between them; each step simulated by Newton from them; the
        window simulated from its first reading (GEKKO's COLDSTART pass).  In the ``first``
        window the wind starts at the window's mean wind triangle; later (after a warm start
        failed) the parameters stay the last estimate's.  Measured on the estimator benchmark's
        flights (3 seeds, 6- and 10-step windows): no single start solved every first window (the
        GEKKO-like pass lost 3-5 steps to the iteration limit on a 10-step window, the readings
        alone one on a 6-step one).  Yields (x0, points (nx, p, K), Newton iterations)."""
        s = self.nlp.structure
        wind, positions, air_velocities, cables = self.first_guess(window)
        if first:
            self.theta[:3] = wind
        states = np.vstack([positions, air_velocities, np.array([c.positions.ravel() for c in cables]).T,
                            np.array([c.velocities.ravel() for c in cables]).T])
        fractions = lobatto(s.nodes)[1:]
        guesses = np.stack([states[:, j, None] + (states[:, j + 1] - states[:, j])[:, None] * fractions[None, :]
                            for j in range(s.steps)], axis=2)
        accelerations = self.accelerations(window)
        yield states[:, 0], guesses, 0
        flown = [self._flown(states[:, j], guesses[:, :, j:j + 1], accelerations[:, j:j + 2], self.theta)
                 for j in range(s.steps)]
        yield states[:, 0], np.concatenate([f[0] for f in flown], axis=2), sum(f[1] for f in flown)
        yield (states[:, 0], *self._flown(states[:, 0], guesses, accelerations, self.theta))

    def _moved_on(self, window: list) -> tuple:
        """The last solution moved on by the steps since it, the new steps flown from its end."""
        s, steps = self.nlp.structure, self.since
        x0, xs, _ = self.nlp.unpack(self.z)
        points = xs.reshape(s.states, s.points, s.steps)  # i-major columns: [:, i, j] is point i of step j
        moved = min(steps, s.steps)
        kept = points[:, :, moved:]
        start = (points[:, -1, moved - 1] if moved else x0)
        end = kept[:, -1, -1] if kept.shape[2] else start
        accelerations = self.accelerations(window)
        fresh, iterations = self._flown(end, np.repeat(points[:, :, -1:] - points[:, -1:, -1:] + end[:, None, None],
                                                       moved, axis=2), accelerations[:, s.steps - moved:], self.theta)
        return start, np.concatenate([kept, fresh], axis=2), iterations

    def _bounds(self) -> tuple:
        s = self.settings
        lbx, ubx = np.full(self.nlp.size_x, -np.inf), np.full(self.nlp.size_x, np.inf)
        first = self.nlp.sizes["x0"] + self.nlp.sizes["X"]
        for i, (name, value) in enumerate(zip(THETA, self.theta)):
            low, high = PARAMETER_BOUNDS[name]
            dmax = s.dmax(name)
            lo, hi = (max(low, value - dmax), min(high, value + dmax)) if name in s.estimate else (value, value)
            lbx[first + i], ubx[first + i] = lo, hi
        lbx[first + len(THETA):] = 0.0  # the slacks
        return lbx, ubx, self.nlp.lbg, self.nlp.ubg

    # -- one step ------------------------------------------------------------------------------
    def _solve(self) -> int:
        window, s = list(self.readings), self.settings
        if self.z is None:
            starts, budget = self._cold_starts(window, True), max(s.time_budget, s.first_time_budget)
        else:  # the last solution moved on; if that fails, the readings' starts
            starts, budget = itertools.chain([self._moved_on(window)], self._cold_starts(window, False)), s.time_budget
        structure, iterations = self.nlp.structure, 0
        for x0, points, newton in starts:
            iterations += newton
            p = self._parameters(window)  # after the start: the first window's sets the wind's centre
            xs = points.reshape(structure.states, structure.points * structure.steps)
            z = self.nlp.with_slacks(self.nlp.pack(x0, xs, self.theta), p)
            try:
                out, report = run(self.nlp.solvers[budget], z, p, self._bounds(), label="moving-horizon estimate")
                break
            except SolveError as err:
                iterations += err.iterations or 0
                failure = err
        else:
            failure.iterations = iterations  # every start's count, Newton's included
            raise failure
        self.z = np.asarray(out["x"]).ravel()
        self.theta = self.nlp.unpack(self.z)[2].copy()
        self.solves, self.since = self.solves + 1, 0
        return iterations + report.iterations

    def _estimate(self, readings: Readings, elapsed: float, iterations) -> MovingHorizonEstimate:
        _, xs, theta = self.nlp.unpack(self.z)
        end = xs[:, -1]  # the last point of the last step: t_k
        n = self.nlp.structure.links
        positions = end[6:6 + 3 * n].reshape(n, 3)
        velocities = end[6 + 3 * n:].reshape(n, 3)
        wind = theta[:3].copy()
        return MovingHorizonEstimate(readings.time, wind, float(theta[3]), float(theta[4]), float(theta[5]),
                                     end[0:3].copy(), end[3:6] + wind, CableState(positions, velocities), elapsed,
                                     iterations, "Optimal Solution Found", False, self.fallbacks)

    def close(self) -> None:
        """Nothing to remove: the compiled solver stays for the next estimator of this shape."""
