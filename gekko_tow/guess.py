"""Initial state and whole-horizon guess for any desired path, from forward simulation.

:func:`gekko_tow.mpc.fly_in` needs a circle (it starts from a steady orbit);
these work for any path with a velocity, such as the Section V.C transitions:
the system starts in steady straight tow with the drogue on the path, and the
mothership then leads the desired drogue path by that steady tow's offset.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from .errors import ScenarioError
from .forces import CableModel
from .frames import TIME
from .mothership import PiecewiseLinearAcceleration
from .mpc import Guess, InitialState, TrackingProblem
from .paths import sample
from .simulation import CableState, quasi_static_cable, simulate
from .system import TowSystem


def _vector(name: str, value) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ScenarioError(f"{name} = {value!r}: must be three finite numbers (north, east, down)")
    return arr


def steady_tow(system: TowSystem, model: CableModel, drogue_position, drogue_ground_velocity,
               wind) -> InitialState:
    """The system in steady straight flight with the drogue at ``drogue_position``.

    Mothership and every joint move at ``drogue_ground_velocity`` (level flight
    when it is horizontal); the cable is quasi-static for it.  The forces do not
    depend on where the system is (constant atmosphere), so the quasi-static
    cable is solved behind a mothership at the target and the whole system is
    then shifted to put the drogue exactly on it.
    """
    target = _vector("drogue_position", drogue_position)
    velocity = _vector("drogue_ground_velocity", drogue_ground_velocity)
    wind = _vector("wind", wind)
    cable = quasi_static_cable(system, model, target, velocity, wind)
    shift = target - cable.positions[-1]
    return InitialState(target + shift, velocity - wind, CableState(cable.positions + shift, cable.velocities))


def _rotate_horizontal(angle: float, vector: np.ndarray) -> np.ndarray:
    """``vector`` (3,) turned by ``angle`` about the down axis (clockwise seen from above)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1], vector[2]])


def _ramp(x):
    """0 → 1 on x ∈ [0, 1] with zero slope and curvature at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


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
    """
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
        seen.append(_rotate_horizontal(-np.interp(t, fine, turn), tow.mothership_position - drogue))
    seen = gaussian_filter1d(np.array(seen), lead / 2 / (coarse[1] - coarse[0]), axis=0, mode="nearest")

    fade = _ramp((times - t0) / (2 * lead))
    nodes = sample(path, times)
    for k, t in enumerate(times):
        local = np.array([np.interp(t, coarse, c) for c in seen.T])
        nodes[:, k] += _rotate_horizontal(fade[k] * np.interp(t, fine, turn),
                                          offset0 + fade[k] * (local - offset0))
    ground0 = start.mothership_air_velocity + wind
    spline = CubicSpline(times, nodes, axis=1, bc_type=((1, ground0), "not-a-knot"))
    mothership = PiecewiseLinearAcceleration(times, spline(times, 2).T, start.mothership_position,
                                             start.mothership_air_velocity, wind)
    # A guess, not a verdict: 1e-6 keeps it quick; the state it reaches is physical at any tolerance.
    frame = simulate(system, mothership, times[-1] - t0, model=model, initial=start.cable,
                     output_step=problem.step, t0=t0, rtol=1e-6, atol=1e-6)
    frame[TIME] = times
    return Guess(start, frame, mothership.accelerations.T)
