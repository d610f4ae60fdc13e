"""The N-link lumped-mass cable with the drogue at its end (paper Section II).

Joint 0 is the mothership; joints 1..N are point masses, joint N carries the
drogue.  :func:`joint_forces` assembles Newton's second law for any math
namespace, so the GEKKO builder and the numpy integrator share it;
:func:`stacked_joint_forces` is the same two steps (each link's forces, then
their sum on the joints) with numpy on all links at once.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import List, NamedTuple, Sequence

import numpy as np

from .forces import (
    LENGTH_EPS,
    CableModel,
    drogue_aerodynamics,
    link_aerodynamics,
    link_tension,
    parallel_mach,
    tension_magnitude,
)
from .mathns import NUMPY, Vec, add, named_vec, scale, smooth_norm, sub
from .straight_line import straight_line
from .system import TowSystem


@dataclass(frozen=True)
class CableForces:
    """Net force on each joint 1..N; signed tension magnitude, length and M_p of each link."""

    joint: List[Vec]
    tension: list
    length: list
    mach_parallel: list


class Coefficients(NamedTuple):
    """Aerodynamic coefficients in place of the system's, e.g. an estimator's unknowns (numbers, or
    a back end's symbols): the drogue's C_D and C_L, and a factor on every link's drag and lift
    (eqs. 9-10), the cable drag factor."""

    drogue_drag: object
    drogue_lift: object
    cable_drag_factor: object

    @classmethod
    def of(cls, system: TowSystem) -> Coefficients:
        """The system's own: its drogue's C_D and C_L, the cable's drag unscaled."""
        return cls(system.drogue.drag_coefficient, system.drogue.lift_coefficient, 1.0)


def joint_masses(system: TowSystem) -> List[float]:
    """Mass lumped at joints 1..N: a link's mass at its lower joint, plus the drogue at N."""
    n = system.cable.links
    masses = [system.cable.link_mass] * n
    masses[-1] += system.drogue.mass
    return masses


class _Link(NamedTuple):  # a tuple: made per link per call, 3x cheaper than a frozen dataclass
    """One link's signed tension magnitude, length, M_p, tension on its lower joint, aerodynamic force."""

    magnitude: object
    length: object
    mach: object
    tension: Vec
    aero: Vec


def _link(ns, system: TowSystem, model: CableModel, upper: Vec, lower: Vec, v_upper: Vec, v_lower: Vec,
          wind: Vec, drag_factor=None) -> _Link:
    """The forces of the link from joint ``upper`` down to joint ``lower`` in its ``wind``; every
    component may be an array stacked over links (:func:`stacked_joint_forces`).  ``drag_factor``
    (None: 1) multiplies its aerodynamic force."""
    cable, atmosphere = system.cable, system.atmosphere
    rest, stiffness = cable.link_length, cable.link_stiffness  # properties: read once
    l = tuple(ns.named(c) for c in sub(upper, lower))
    length = ns.named(smooth_norm(ns, l, LENGTH_EPS))
    v_rel = sub(scale(0.5, add(v_upper, v_lower)), wind)  # link air-relative velocity
    magnitude = tension_magnitude(ns, length, rest, stiffness, model)  # in this order: GEKKO names
    mach = parallel_mach(ns, l, length, v_rel, atmosphere.speed_of_sound)  # Intermediates as made
    tension = link_tension(ns, l, length, rest, stiffness, model)
    aero = link_aerodynamics(ns, l, length, v_rel, atmosphere.air_density, cable.diameter,
                             atmosphere.speed_of_sound, model)
    if drag_factor is not None:
        aero = scale(drag_factor, aero)
    return _Link(magnitude, length, mach, tension, named_vec(ns, aero))


def _on_joints(ns, system: TowSystem, links: Sequence[_Link], v_drogue: Vec,
               coefficients: Coefficients | None = None) -> CableForces:
    """Newton's sum on joints 1..N: link j's tension pulls joint j, link j+1's holds it back, each
    link's aerodynamic force is shared by its two ends, and joint N carries the drogue."""
    atmosphere, n = system.atmosphere, len(links)
    drogue = system.drogue
    lift, drag = (drogue.lift_coefficient, drogue.drag_coefficient) if coefficients is None else \
        (coefficients.drogue_lift, coefficients.drogue_drag)
    g = atmosphere.gravity
    masses = joint_masses(system)
    forces = []
    for j in range(1, n + 1):
        f = add(links[j - 1].tension, (0.0, 0.0, masses[j - 1] * g))
        if j < n:
            f = sub(f, links[j].tension)
            f = add(f, scale(0.5, add(links[j - 1].aero, links[j].aero)))
        else:
            f = add(f, scale(0.5, links[j - 1].aero))
            f = add(f, drogue_aerodynamics(ns, v_drogue, atmosphere.air_density, lift, drag, drogue.wing_area))
        forces.append(f)
    return CableForces(joint=forces, tension=[k.magnitude for k in links], length=[k.length for k in links],
                       mach_parallel=[k.mach for k in links])


def joint_forces(ns, system: TowSystem, model: CableModel, mothership_position: Vec,
                 mothership_velocity: Vec, positions: Sequence[Vec], velocities: Sequence[Vec],
                 wind: Vec, joint_wind: Sequence[Vec] | None = None,
                 coefficients: Coefficients | None = None) -> CableForces:
    """Forces of eq. (Newton, Sec. II) on joints 1..N.

    ``mothership_velocity`` is inertial (ṗ_m = v_m + w); joint velocities are
    inertial too.  Link j joins joint j-1 to joint j.  ``wind`` is the paper's
    constant w; ``joint_wind``, if given, replaces it by the wind at each of
    joints 0 (the mothership) .. N: a link then sees the mean of its two ends'
    winds and the drogue its joint's (a gust field, :mod:`gekko_tow.simulation.plant`).
    ``coefficients``, if given, replace the system's drogue coefficients and scale the links' drag.
    """
    n = system.cable.links
    p = [tuple(mothership_position)] + [tuple(x) for x in positions]
    pdot = [tuple(mothership_velocity)] + [tuple(x) for x in velocities]
    link_wind = [wind] * (n + 1) if joint_wind is None else \
        [wind] + [scale(0.5, add(joint_wind[j - 1], joint_wind[j])) for j in range(1, n + 1)]
    drogue_wind = wind if joint_wind is None else joint_wind[n]
    factor = None if coefficients is None else coefficients.cable_drag_factor
    links = [_link(ns, system, model, p[j - 1], p[j], pdot[j - 1], pdot[j], link_wind[j], factor)
             for j in range(1, n + 1)]
    return _on_joints(ns, system, links, sub(pdot[n], drogue_wind), coefficients)


def stacked_joint_forces(system: TowSystem, model: CableModel, points: np.ndarray, velocities: np.ndarray,
                         wind: Vec, joint_wind: np.ndarray | None = None) -> CableForces:
    """:func:`joint_forces` with numpy, every link in one pass: the link forces on arrays stacked
    over links, then the same sum on the joints.

    The fast path for a batch of states (the complex-step Jacobian's): numpy's cost is per call,
    not per element.

    Parameters
    ----------
    system : TowSystem
    model : CableModel
    points, velocities : numpy.ndarray (N+1, 3, ...)
        Joints 0 (the mothership) .. N; velocities inertial.
    wind : tuple
        The constant wind, used where ``joint_wind`` is None.
    joint_wind : numpy.ndarray (N+1, 3, ...), optional
        The wind at joints 0..N.

    Returns
    -------
    CableForces
    """
    n = system.cable.links

    def ends(a):  # the links' upper and lower joints, each a Vec of arrays over links
        return tuple(a[:-1, c] for c in range(3)), tuple(a[1:, c] for c in range(3))

    upper, lower = ends(points)
    v_upper, v_lower = ends(velocities)
    link_wind = wind if joint_wind is None else scale(0.5, add(*ends(joint_wind)))
    drogue_wind = wind if joint_wind is None else tuple(joint_wind[n])
    stacked = _link(NUMPY, system, model, upper, lower, v_upper, v_lower, link_wind)
    links = [_Link(stacked.magnitude[j], stacked.length[j], stacked.mach[j],
                   tuple(c[j] for c in stacked.tension), tuple(c[j] for c in stacked.aero)) for j in range(n)]
    return _on_joints(NUMPY, system, links, sub(tuple(velocities[n]), drogue_wind))


@functools.lru_cache(maxsize=16)
def straight_line_accelerations(system: TowSystem, model: CableModel, gusty: bool, jacobian: bool = False):
    """ÿ = F/m of joints 1..N for one state, :func:`joint_forces` traced once into straight-line
    floats (:mod:`gekko_tow.model.straight_line`): ``f(y, pm, vm, wind[, joint_wind])`` with y the
    6N positions and velocities, and, when ``gusty``, the 3(N+1) winds at joints 0..N.  With
    ``jacobian``, ∂ÿ/∂y instead, its 3N rows of 6N one after the other."""
    n = system.cable.links
    masses = joint_masses(system)

    def accelerations(ns, y, pm, vm, wind, *joint_wind):
        joint = [tuple(joint_wind[0][3 * j:3 * j + 3]) for j in range(n + 1)] if gusty else None
        forces = joint_forces(ns, system, model, tuple(pm), tuple(vm), [tuple(y[3 * i:3 * i + 3]) for i in range(n)],
                              [tuple(y[3 * (n + i):3 * (n + i) + 3]) for i in range(n)], tuple(wind), joint)
        return [c / m for f, m in zip(forces.joint, masses) for c in f]
    return straight_line(accelerations, (6 * n, 3, 3, 3) + ((3 * (n + 1),) if gusty else ()),
                         f"joint_accelerations{'_jacobian' if jacobian else ''}_{n}_links", 0 if jacobian else None)


def joint_accelerations(system, model, wind, pm, vm, y, joint_wind=None):
    """ÿ = F/m of the joints for state(s) y = (positions, velocities) of shape (6N,) or (6N, k).

    ``joint_wind`` (N+1, 3), or (N+1, 3, k) with a batch, if given, is the wind at joints 0..N
    (see :func:`joint_forces`).

    A single state goes through :func:`straight_line_accelerations`, a batch through
    :func:`stacked_joint_forces`.
    """
    return bound_accelerations(system, model, joint_wind is not None)(wind, pm, vm, y, joint_wind)


def bound_accelerations(system: TowSystem, model: CableModel, gusty: bool):
    """:func:`joint_accelerations` of one system and model, ``f(wind, pm, vm, y, joint_wind)``
    (``joint_wind`` given if and only if ``gusty``): the form for a right-hand side, which calls it
    thousands of times, so that the straight line is looked up once, not per call."""
    n = system.cable.links
    single, masses = straight_line_accelerations(system, model, gusty), joint_masses(system)

    def accelerations(wind, pm, vm, y, joint_wind=None):
        if y.ndim == 1:
            winds = (np.asarray(joint_wind).ravel().tolist(),) if gusty else ()
            return np.array(single(y.tolist(), np.asarray(pm).tolist(), np.asarray(vm).tolist(),
                                   [float(w) for w in wind], *winds))
        batch = y.shape[1:]

        def joints(top, rows):  # joint 0 (the mothership, broadcast over the batch) above joints 1..N
            top = np.asarray(top)
            top = np.broadcast_to(top.reshape(1, 3, *(top.shape[1:] or (1,) * len(batch))), (1, 3, *batch))
            return np.concatenate([top, rows.reshape(n, 3, *batch)])

        forces = stacked_joint_forces(system, model, joints(pm, y[:3 * n]), joints(vm, y[3 * n:]), wind, joint_wind)
        return np.array([c / m for f, m in zip(forces.joint, masses) for c in f])  # one array, not N
    return accelerations
