"""Initial state and whole-horizon guess of a trajectory optimisation, from forward simulation.

Cold starts on this problem take hundreds of IPOPT iterations or fail, so the
optimiser starts from a physically consistent flight: :func:`fly_in` for
circular orbits (from the still-air steady orbit), :func:`fly_along` for any
other path with a velocity, such as the Section V.C transitions (from steady
straight tow, the mothership leading the desired drogue path by that tow's
offset).  :func:`initial_guess` picks the one that fits the path.  A
prescribed start (``p_m0``, ``v_m0``) and a warm start from an earlier
solution both :func:`fly_onto` a mothership track from the problem's start.

A fly-in or fly-along is a deterministic simulation of its problem, and the same problem asks for
it again and again (each start of a robust solve, the quality gate's reference orbit, every flight
of a case): the last :data:`KEPT_GUESSES` are kept, and each caller gets its own copy.  In the test
suite half the fly-ins' CPU (75 of 142 s) went on ones already flown.
"""
from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from ..checks import typed_arguments
from ..errors import ScenarioError
from ..model.mothership import LoiterCircle, PiecewiseLinearAcceleration
from ..model.paths import sample
from ..model.state import CableState, InitialState
from ..model.table import TIME, cable_bodies, position_columns, velocity_columns
from ..simulation.equilibrium import quasi_static_cable, steady_tow
from ..simulation.integrator import simulate
from .problem import CIRCLES, TrackingProblem, still_air_orbit


@dataclass(frozen=True)
class Guess:
    """Whole-horizon initial guess on the solve grid, from forward simulation.

    Because it is a simulated flight, every variable of the guess is consistent with the model's
    equations: IPOPT starts feasible in the dynamics and only has to improve the tracking.

    Parameters
    ----------
    start : InitialState
        The state at the first solve time (fixed by ``initial="given"``, a guess otherwise).
    frame : pandas.DataFrame
        The simulated trajectory table on the solve grid.
    accelerations : numpy.ndarray
        The mothership's a_m at the solve times, (3, T), m/s²: the MVs' guess.
    """

    start: InitialState
    frame: pd.DataFrame
    accelerations: np.ndarray


def _rotate(phi: float, vectors: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return vectors @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


KEPT_GUESSES = 32


@typed_arguments
def fly_in(problem: TrackingProblem, correct: bool | None = None) -> Guess:
    """Fly the mothership into the orbit in forward simulation.

    The mothership loiters at constant airspeed on the still-air steady orbit
    that puts the drogue on the desired circle, phased so that the drogue
    arrives at the path's start at t = 0.  It starts one lap before the solve
    horizon from the turning relative equilibrium, so the wind's transient
    has decayed when the horizon begins.  Wind carries the drogue off the
    path, so the flight is then moved by the miss at t = 0: the wind and the
    air are uniform, so the loiter moved by it flies the same flight moved by
    it, and the drogue starts on the path without a second flight.  The state
    at the horizon's start is the fixed initial state; the rest of the run is
    the guess.

    Parameters
    ----------
    problem : TrackingProblem
        A problem whose path is a :class:`ConstantGroundSpeedCircle` or
        :class:`ConstantAirspeedCircle`.
    correct : bool or None
        Move the flight by the miss; ``None``: yes for ``initial="given"`` and ``"free"``, no for
        ``"periodic"``.  A free start moves anyway, but the corrected flight is a better start in
        wind: from the uncorrected one, the 10 m/s Table 3 case (``sec5b_wind10_free``) lands in a
        far worse local optimum with the model's faster equation form (Φ_tracking 2·10⁵ m²s
        against 251, measured).

    Returns
    -------
    Guess
        The flight, its drogue on the path's start at t = 0 when corrected.

    Raises
    ------
    ScenarioError
        If the path is not a circle.
    """
    if correct is None:  # resolved before the cache, so the default and its value share a flight
        correct = problem.initial != "periodic"
    return copy.deepcopy(_flown_in(problem, correct))


@functools.lru_cache(maxsize=KEPT_GUESSES)
def _flown_in(problem: TrackingProblem, correct: bool) -> Guess:
    path, system, model = problem.path, problem.system, problem.cable_model
    if not isinstance(path, CIRCLES):
        raise ScenarioError(f"fly_in needs a circular desired path, not {type(path).__name__}")
    orbit = still_air_orbit(problem)
    sense = 1.0 if path.clockwise else -1.0
    times = problem.solve_times
    center = np.array(path.center_ne, dtype=float)
    loiter = LoiterCircle(tuple(center), orbit.mothership_radius, orbit.mothership_altitude,
                          orbit.mothership_airspeed, np.array(problem.wind), "air", path.clockwise,
                          float(path.theta(0.0)) + sense * orbit.drogue_lag)
    settle = problem.solve_step * np.ceil(loiter.period / problem.solve_step)
    t_start = times[0] - settle
    phase = float(loiter.theta(t_start))
    cable = CableState(np.array([*center, 0.0]) + _rotate(phase, orbit.cable.positions),
                       _rotate(phase, orbit.cable.velocities))
    # A guess, not a verdict: 1e-6 keeps it quick; the state it reaches is physical at any tolerance.
    frame = simulate(system, loiter, times[-1] - t_start, model=model, initial=cable,
                     output_step=problem.solve_step, t0=t_start, rtol=1e-6, atol=1e-6).frame
    frame = frame[frame[TIME] >= times[0] - 1e-9].reset_index(drop=True)
    if correct:  # tension, gravity and eqs. 2-10 (uniform ρ and w) see relative positions only
        miss = frame[position_columns("drogue")].iloc[int(np.argmin(np.abs(times)))].to_numpy() \
            - sample(path, [0.0])[:, 0]
        for body in (*cable_bodies(system.cable.links), "drogue"):
            frame[position_columns(body)] -= miss
    frame[TIME] = times
    start = InitialState.from_frame(frame, 0, problem.wind, system.cable.links)
    return Guess(start, frame, loiter.acceleration(times))


def _ramp(x):
    """0 → 1 on x ∈ [0, 1] with zero slope and curvature at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


@typed_arguments
def fly_along(problem: TrackingProblem) -> Guess:
    """Fly the mothership ahead of the desired drogue path in forward simulation.

    The system starts in :func:`steady_tow` on the path's start at the first
    solve time.  The mothership then leads the desired drogue position by the
    steady-tow offset for the path's local velocity in the wind (in still air,
    and at constant ground speed, the start's offset turned with the heading;
    in wind the cable streams differently up- and downwind).  With t_L the
    time the mothership takes to fly its horizontal lead, the heading
    ψ = atan2(v_e, v_n) (unwrapped) and the offset seen from it are smoothed by
    a Gaussian of t_L/2 — a heading rate that jumps, as at a straight-to-circle
    join, would jump the mothership's velocity by ψ̇ × offset — and faded in
    from the start's over 2 t_L, so the mothership leaves the steady tow with
    its steady velocity even when the path starts on a curve.  The trajectory
    is the cubic spline through the solve grid clamped to that velocity: its
    second derivative is linear between nodes, so it *is* a
    :class:`PiecewiseLinearAcceleration` and passes through every node.

    Parameters
    ----------
    problem : TrackingProblem
        Any problem whose desired drogue moves at the first solve time.

    Returns
    -------
    Guess
        The simulated flight behind that mothership trajectory.

    Raises
    ------
    ScenarioError
        If the desired drogue is at rest at the start (steady tow needs a moving drogue).
    """
    return copy.deepcopy(_flown_along(problem))


@functools.lru_cache(maxsize=KEPT_GUESSES)
def _flown_along(problem: TrackingProblem) -> Guess:
    path, system, model = problem.path, problem.system, problem.cable_model
    wind = np.array(problem.wind)
    times = problem.solve_times
    t0 = times[0]
    drogue0 = sample(path, t0)
    start = steady_tow(system, model, drogue0, path.velocity(t0), wind)
    offset0 = start.mothership_position - drogue0
    speed = float(np.hypot(*path.velocity(t0)[:2]))
    if not speed > 1e-3:
        raise ScenarioError(f"fly_along: the desired path's ground speed at t = {t0} s is "
                            f"{speed:.3g} m/s; steady tow needs a moving drogue")
    lead = float(np.hypot(*offset0[:2])) / speed

    # Heading on a fine grid (its smoothing is what keeps the mothership's velocity
    # continuous); quasi-static offsets, a least-squares solve each, every half step.
    dt = min(0.05, problem.step / 10)
    pad = 2 * lead + problem.step
    fine = np.arange(t0 - pad, times[-1] + pad + dt / 2, dt)
    v = path.velocity(fine)
    heading = np.unwrap(np.arctan2(v[1], v[0]))
    turn = gaussian_filter1d(heading - np.interp(t0, fine, heading), lead / 2 / dt, mode="nearest")
    coarse = fine[::max(1, int(round(problem.step / 2 / dt)))]
    seen = []  # the offset in the frame turned with the smoothed heading
    for t, drogue in zip(coarse, sample(path, coarse).T):
        tow = steady_tow(system, model, drogue, path.velocity(t), wind)
        seen.append(_rotate(-np.interp(t, fine, turn), tow.mothership_position - drogue))
    seen = gaussian_filter1d(np.array(seen), lead / 2 / (coarse[1] - coarse[0]), axis=0, mode="nearest")

    fade = _ramp((times - t0) / (2 * lead))
    nodes = sample(path, times)
    for k, t in enumerate(times):
        local = np.array([np.interp(t, coarse, c) for c in seen.T])
        nodes[:, k] += _rotate(fade[k] * np.interp(t, fine, turn),
                                          offset0 + fade[k] * (local - offset0))
    ground0 = start.mothership_air_velocity + wind
    spline = CubicSpline(times, nodes, axis=1, bc_type=((1, ground0), "not-a-knot"))
    mothership = PiecewiseLinearAcceleration(times, spline(times, 2).T, start.mothership_position,
                                             start.mothership_air_velocity, wind)
    # A guess, not a verdict: 1e-6 keeps it quick; the state it reaches is physical at any tolerance.
    frame = simulate(system, mothership, times[-1] - t0, model=model, initial=start.cable,
                     output_step=problem.solve_step, t0=t0, rtol=1e-6, atol=1e-6).frame
    frame[TIME] = times
    return Guess(start, frame, mothership.accelerations.T)


BLEND = 20.0  # s: how long fly_onto takes to merge from its start onto the track


@typed_arguments
def fly_onto(problem: TrackingProblem, start: InitialState, track: pd.DataFrame) -> Guess:
    """Fly from ``start`` onto the mothership track of ``track`` in forward simulation.

    The mothership's position is the track's plus the start's offset in
    position and velocity, faded out over :data:`BLEND` s with zero slope, as
    the clamped cubic spline through the solve grid (so a
    :class:`PiecewiseLinearAcceleration` that leaves ``start`` with its own
    velocity); the cable is simulated from ``start``.

    Parameters
    ----------
    problem : TrackingProblem
        The problem to guess for (its solve grid, wind, system).
    start : InitialState
        The state at the first solve time.
    track : pandas.DataFrame
        A trajectory table (mothership position and velocity columns) covering
        the solve grid; it is interpolated onto it.

    Returns
    -------
    Guess
    """
    times = problem.solve_times
    track_times = track[TIME].to_numpy()
    if track_times[0] > times[0] + 1e-9 or track_times[-1] < times[-1] - 1e-9:
        raise ScenarioError(f"warm start covers t = [{track_times[0]:g}, {track_times[-1]:g}] s; "
                            f"the problem's solve horizon is [{times[0]:g}, {times[-1]:g}] s")
    column = lambda names: np.array([np.interp(times, track_times, track[c].to_numpy()) for c in names])
    wind = np.array(problem.wind)
    ground0 = start.mothership_air_velocity + wind
    position, velocity = column(position_columns("mothership")), column(velocity_columns("mothership"))
    tau = times - times[0]
    offset = ((start.mothership_position - position[:, 0])[:, None]
              + (ground0 - velocity[:, 0])[:, None] * tau) * (1 - _ramp(tau / BLEND))
    spline = CubicSpline(times, position + offset, axis=1, bc_type=((1, ground0), "not-a-knot"))
    mothership = PiecewiseLinearAcceleration(times, spline(times, 2).T, start.mothership_position,
                                             start.mothership_air_velocity, wind)
    # A guess, not a verdict: 1e-6 keeps it quick; the state it reaches is physical at any tolerance.
    frame = simulate(problem.system, mothership, times[-1] - times[0], model=problem.cable_model,
                     initial=start.cable, output_step=problem.solve_step, t0=times[0], rtol=1e-6, atol=1e-6).frame
    frame[TIME] = times
    return Guess(start, frame, mothership.accelerations.T)


def _library_guess(problem: TrackingProblem) -> Guess:
    return fly_in(problem) if isinstance(problem.path, CIRCLES) else fly_along(problem)


@typed_arguments
def prescribed_start(problem: TrackingProblem) -> InitialState:
    """The start ``p_m0``, ``v_m0`` prescribe, the cable quasi-static behind the mothership.

    Parameters
    ----------
    problem : TrackingProblem
        A problem with ``p_m0`` and ``v_m0`` set.

    Returns
    -------
    InitialState
    """
    p0, air0 = np.array(problem.p_m0), np.array(problem.v_m0)
    cable = quasi_static_cable(problem.system, problem.cable_model, p0, air0 + np.array(problem.wind),
                               problem.wind)
    return InitialState(p0, air0, cable)


@typed_arguments
def initial_guess(problem: TrackingProblem) -> Guess:
    """:func:`fly_in` for a circular orbit, :func:`fly_along` for any other path; from a
    prescribed start (:func:`prescribed_start`), :func:`fly_onto` that track.

    Parameters
    ----------
    problem : TrackingProblem
        The problem to guess for.

    Returns
    -------
    Guess
        The whole-horizon guess the optimiser starts from.
    """
    guess = _library_guess(problem)
    if problem.p_m0 is None:
        return guess
    return fly_onto(problem, prescribed_start(problem), guess.frame)


@typed_arguments
def warm_start(problem: TrackingProblem, solution: pd.DataFrame) -> Guess:
    """A guess for ``problem`` from a neighbouring problem's solution (another wind, say).

    Parameters
    ----------
    problem : TrackingProblem
        The problem to guess for; the guess starts from its own start.
    solution : pandas.DataFrame
        The solution's trajectory table, whose mothership track is flown onto.

    Returns
    -------
    Guess
    """
    start = prescribed_start(problem) if problem.p_m0 is not None else _library_guess(problem).start
    return fly_onto(problem, start, solution)
