"""Equilibria of the cable: the states that simulations and optimisations start from.

Three solvers, one least-squares set-up.  :func:`quasi_static_cable` holds the
cable at rest behind a mothership in steady straight flight (every joint at the
mothership's velocity); :func:`steady_tow` shifts that state to put the drogue
on a target.  In still air a mothership on a level circle at constant speed
drags the cable into a relative equilibrium, every joint turning about the same
vertical axis at the same rate (:func:`turning_cable`); solving for it gives
the mothership circle that puts the drogue on a desired circle
(:func:`design_steady_orbit`), the starting point and whole-horizon guess of
the trajectory optimisation.  Every cable solve starts from the same straight
seed and runs to the same tolerances.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from ..checks import typed_arguments
from ..errors import SimulationError
from ..model.cable import joint_accelerations, joint_forces, joint_masses
from ..model.forces import CableModel
from ..model.mathns import NUMPY
from ..model.mothership import as_vector
from ..model.state import CableState, InitialState
from ..model.system import TowSystem

# One least-squares set-up for every equilibrium here.  The cable solves are driven to machine
# precision (their residuals, scaled by the cable's weight, come out near 1e-14) and accepted
# below _CABLE_RESIDUAL; the orbit design around them is a 2-unknown fit in metres whose every
# evaluation is itself a cable solve, so it stops earlier and accepts a micrometre miss.
_CABLE_TOLERANCES = {"xtol": 1e-15, "ftol": 1e-15, "gtol": 1e-15}
_CABLE_RESIDUAL = 1e-8
_ORBIT_TOLERANCES = {"xtol": 1e-12, "ftol": 1e-12, "gtol": 1e-12}
_ORBIT_MISS_M = 1e-6


def _straight_cable(system: TowSystem, top: np.ndarray, air_velocity: np.ndarray) -> np.ndarray:
    """The seed of every cable solve: straight from ``top``, trailing behind and 45° below the flow
    (straight down in calm air); joint positions of shape (N, 3)."""
    speed = np.linalg.norm(air_velocity)
    behind = -air_velocity / speed if speed > 1e-6 else np.zeros(3)
    direction = behind + np.array([0.0, 0.0, 1.0])
    direction /= np.linalg.norm(direction)
    return top + np.outer(np.arange(1, system.cable.links + 1), direction) * system.cable.link_length


def _solve_cable(system: TowSystem, net_force, seed: np.ndarray, what: str) -> np.ndarray:
    """Joint positions (N, 3) at which ``net_force`` (flat, N) vanishes, from ``seed``, the force
    scaled by the cable's weight; SimulationError naming ``what`` if there are none."""
    # the scale is the joints' weight counted once per axis (3 m g), as the solves were tuned with
    weight = max(np.repeat(joint_masses(system), 3).sum() * system.atmosphere.gravity, 1e-9)
    fit = least_squares(lambda x: net_force(x) / weight, np.asarray(seed, dtype=float).ravel(),
                        x_scale=system.cable.link_length, **_CABLE_TOLERANCES)
    worst = np.max(np.abs(fit.fun))
    if worst > _CABLE_RESIDUAL:
        raise SimulationError(f"{what} (residual {worst:.2e} of the cable's weight)")
    return fit.x.reshape(system.cable.links, 3)


def _turning_kinematics(rate: float, positions: np.ndarray):
    """Velocity Ω×p and acceleration Ω×(Ω×p) for Ω = (0, 0, θ̇) (NED, θ from North)."""
    velocity = rate * np.stack([-positions[..., 1], positions[..., 0], np.zeros(positions.shape[:-1])], -1)
    acceleration = -rate ** 2 * np.stack([positions[..., 0], positions[..., 1],
                                          np.zeros(positions.shape[:-1])], -1)
    return velocity, acceleration


def turning_cable(system: TowSystem, model: CableModel, mothership_radius: float,
                  mothership_altitude: float, rate: float, guess: np.ndarray | None = None) -> CableState:
    """Relative equilibrium of the cable behind a mothership at (R, 0, -h) turning at θ̇, still air.

    Parameters
    ----------
    system : TowSystem
        The towed system (its cable's link count sets N).
    model : CableModel
        Lift and slack choices.
    mothership_radius : float
        R, m.
    mothership_altitude : float
        h, m.
    rate : float
        θ̇, rad/s (positive clockwise seen from above).
    guess : numpy.ndarray or None
        Joint positions (N, 3) to start from (a neighbouring solution); ``None`` for the straight seed.

    Returns
    -------
    CableState
        Joint positions and their velocities Ω × p in the turning frame's rigid rotation.

    Raises
    ------
    SimulationError
        If no equilibrium is found.
    """
    n = system.cable.links
    pm = np.array([mothership_radius, 0.0, -mothership_altitude])
    (vm,), _ = _turning_kinematics(rate, pm[None])
    masses = np.repeat(joint_masses(system), 3)
    if guess is None:
        guess = _straight_cable(system, pm, vm)     # still air: the flow is the mothership's velocity

    def residual(x):
        p = x.reshape(n, 3)
        v, a = _turning_kinematics(rate, p)
        f = joint_forces(NUMPY, system, model, tuple(pm), tuple(vm), [tuple(r) for r in p],
                         [tuple(r) for r in v], (0.0, 0.0, 0.0))
        return np.concatenate([np.array(fj) for fj in f.joint]) - masses * a.ravel()

    p = _solve_cable(system, residual, guess, "no turning equilibrium of the cable")
    v, _ = _turning_kinematics(rate, p)
    return CableState(p, v)


@dataclass(frozen=True)
class SteadyOrbit:
    """A still-air orbit: mothership circle, drogue circle and the cable state at θ_m = 0.

    Parameters
    ----------
    mothership_radius : float
        Radius of the mothership's circle about the common centre, m.
    mothership_altitude : float
        Its altitude, m.
    rate : float
        θ̇ shared by every joint, rad/s (positive clockwise).
    drogue_radius : float
        Radius of the drogue's circle, m.
    drogue_altitude : float
        Its altitude, m.
    drogue_lag : float
        How far the drogue's phase trails the mothership's, rad.
    cable : CableState
        The cable with the mothership at θ_m = 0, i.e. at (R, 0, −h).
    """

    mothership_radius: float
    mothership_altitude: float
    rate: float
    drogue_radius: float
    drogue_altitude: float
    drogue_lag: float        # rad: how far the drogue's phase trails the mothership's
    cable: CableState

    @property
    def mothership_airspeed(self) -> float:
        """|θ̇| R, m/s (still air: also its ground speed)."""
        return abs(self.rate) * self.mothership_radius


@typed_arguments
def design_steady_orbit(system: TowSystem, model: CableModel, drogue_radius: float,
                        drogue_altitude: float, drogue_speed: float, clockwise: bool = True) -> SteadyOrbit:
    """The mothership circle whose still-air relative equilibrium puts the drogue on
    a circle of ``drogue_radius`` at ``drogue_altitude``, flown at ``drogue_speed``.

    This is how the ``given`` initial state starts (and what the paper's tabulated p_m^0 altitude of
    157 m corresponds to for its Table 2 orbit).

    Parameters
    ----------
    system : TowSystem
        The towed system (its cable's link count sets N).
    model : CableModel
        Lift and slack choices.
    drogue_radius : float
        Desired drogue circle radius, m.
    drogue_altitude : float
        Desired drogue altitude, m.
    drogue_speed : float
        Drogue speed on that circle, m/s.
    clockwise : bool
        Direction of travel seen from above.

    Returns
    -------
    SteadyOrbit
        The mothership circle, the drogue circle achieved (to 1 µm) and the cable state.

    Raises
    ------
    SimulationError
        If no mothership circle puts the drogue there.
    """
    rate = (1.0 if clockwise else -1.0) * drogue_speed / drogue_radius
    state = {"guess": None}

    def drogue_circle(x):
        cable = turning_cable(system, model, x[0], x[1], rate, state["guess"])
        state["guess"], state["cable"] = cable.positions, cable
        d = cable.positions[-1]
        return np.array([np.hypot(d[0], d[1]) - drogue_radius, -d[2] - drogue_altitude])

    fit = least_squares(drogue_circle, [drogue_radius * 1.2, drogue_altitude + 0.6 * system.cable.length],
                        **_ORBIT_TOLERANCES)
    if np.max(np.abs(fit.fun)) > _ORBIT_MISS_M:
        raise SimulationError("no steady orbit places the drogue on the requested circle")
    cable = turning_cable(system, model, fit.x[0], fit.x[1], rate, state["guess"])
    d = cable.positions[-1]
    lag = -np.sign(rate) * np.arctan2(d[1], d[0])
    return SteadyOrbit(float(fit.x[0]), float(fit.x[1]), rate, float(np.hypot(d[0], d[1])),
                       float(-d[2]), float(lag), cable)


@typed_arguments
def quasi_static_cable(system: TowSystem, model: CableModel, mothership_position,
                       mothership_velocity, wind) -> CableState:
    """The cable at rest relative to a mothership in steady straight flight.

    Every joint moves with the mothership's inertial velocity, so the joint
    forces must vanish: solved by least squares from the straight seed every
    cable solve here starts from.

    Parameters
    ----------
    system : TowSystem
        The towed system (its cable's link count sets N).
    model : CableModel
        Lift and slack choices.
    mothership_position : array_like
        p_m, (3,), m.
    mothership_velocity : array_like
        The mothership's *inertial* velocity, (3,), m/s.
    wind : array_like
        w, (3,), m/s.

    Returns
    -------
    CableState
        Joint positions, and velocities all equal to the mothership's.

    Raises
    ------
    SimulationError
        If no equilibrium is found.
    """
    n = system.cable.links
    pm = np.asarray(mothership_position, dtype=float)
    vm = np.asarray(mothership_velocity, dtype=float)
    wind = np.asarray(wind, dtype=float)
    velocities = np.tile(vm, (n, 1))
    masses = np.repeat(joint_masses(system), 3)

    def residual(x):
        y = np.concatenate([x, velocities.ravel()])
        return joint_accelerations(system, model, tuple(wind), pm, vm, y) * masses

    positions = _solve_cable(system, residual, _straight_cable(system, pm, vm - wind), "quasi-static cable not found")
    return CableState(positions, velocities)


@typed_arguments
def steady_tow(system: TowSystem, model: CableModel, drogue_position, drogue_ground_velocity,
               wind) -> InitialState:
    """The system in steady straight flight with the drogue at ``drogue_position``.

    Mothership and every joint move at ``drogue_ground_velocity`` (level flight
    when it is horizontal); the cable is quasi-static for it.  The forces do not
    depend on where the system is (constant atmosphere), so the quasi-static
    cable is solved behind a mothership at the target and the whole system is
    then shifted to put the drogue exactly on it.

    Parameters
    ----------
    system : TowSystem
        The towed system (its cable's link count sets N).
    model : CableModel
        Lift and slack choices.
    drogue_position : array_like
        Where the drogue is to be, (3,), m.
    drogue_ground_velocity : array_like
        The whole system's inertial velocity, (3,), m/s.
    wind : array_like
        w, (3,), m/s.

    Returns
    -------
    InitialState
        Mothership position and air-relative velocity, and the cable, with the drogue on target.

    Raises
    ------
    ScenarioError
        If a vector is not three finite numbers.
    SimulationError
        If no equilibrium is found.
    """
    target = as_vector("drogue_position", drogue_position)
    velocity = as_vector("drogue_ground_velocity", drogue_ground_velocity)
    wind = as_vector("wind", wind)
    cable = quasi_static_cable(system, model, target, velocity, wind)
    shift = target - cable.positions[-1]
    return InitialState(target + shift, velocity - wind, CableState(cable.positions + shift, cable.velocities))
