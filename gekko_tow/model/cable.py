"""The N-link lumped-mass cable with the drogue at its end (paper Section II).

Joint 0 is the mothership; joints 1..N are point masses, joint N carries the
drogue.  :func:`joint_forces` assembles Newton's second law for any math
namespace, so the GEKKO builder and the numpy integrator share it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Sequence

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
from .mathns import NUMPY, SCALAR, Vec, add, named_vec, scale, smooth_norm, sub
from .system import TowSystem


@dataclass(frozen=True)
class CableForces:
    """Net force on each joint 1..N; signed tension magnitude, length and M_p of each link."""

    joint: List[Vec]
    tension: list
    length: list
    mach_parallel: list


def joint_masses(system: TowSystem) -> List[float]:
    """Mass lumped at joints 1..N: a link's mass at its lower joint, plus the drogue at N."""
    n = system.cable.links
    masses = [system.cable.link_mass] * n
    masses[-1] += system.drogue.mass
    return masses


def joint_forces(ns, system: TowSystem, model: CableModel, mothership_position: Vec,
                 mothership_velocity: Vec, positions: Sequence[Vec], velocities: Sequence[Vec],
                 wind: Vec, joint_wind: Sequence[Vec] | None = None) -> CableForces:
    """Forces of eq. (Newton, Sec. II) on joints 1..N.

    ``mothership_velocity`` is inertial (ṗ_m = v_m + w); joint velocities are
    inertial too.  Link j joins joint j-1 to joint j.  ``wind`` is the paper's
    constant w; ``joint_wind``, if given, replaces it by the wind at each of
    joints 0 (the mothership) .. N: a link then sees the mean of its two ends'
    winds and the drogue its joint's (a gust field, :mod:`gekko_tow.simulation.plant`).
    """
    cable, atmosphere = system.cable, system.atmosphere
    n = cable.links
    p = [tuple(mothership_position)] + [tuple(x) for x in positions]
    pdot = [tuple(mothership_velocity)] + [tuple(x) for x in velocities]
    link_wind = [wind] * (n + 1) if joint_wind is None else \
        [wind] + [scale(0.5, add(joint_wind[j - 1], joint_wind[j])) for j in range(1, n + 1)]
    drogue_wind = wind if joint_wind is None else joint_wind[n]
    tensions, aero, magnitudes, lengths, machs = [], [], [], [], []
    rest, stiffness = cable.link_length, cable.link_stiffness  # properties: read once, not per link
    for j in range(1, n + 1):
        l = tuple(ns.named(c) for c in sub(p[j - 1], p[j]))
        length = ns.named(smooth_norm(ns, l, LENGTH_EPS))
        v_rel = sub(scale(0.5, add(pdot[j - 1], pdot[j])), link_wind[j])  # link air-relative velocity
        magnitudes.append(tension_magnitude(ns, length, rest, stiffness, model))
        lengths.append(length)
        machs.append(parallel_mach(ns, l, length, v_rel, atmosphere.speed_of_sound))
        tensions.append(link_tension(ns, l, length, rest, stiffness, model))
        aero.append(named_vec(ns, link_aerodynamics(ns, l, length, v_rel, atmosphere.air_density,
                                                    cable.diameter, atmosphere.speed_of_sound, model)))
    g = atmosphere.gravity
    masses = joint_masses(system)
    forces = []
    for j in range(1, n + 1):
        f = add(tensions[j - 1], (0.0, 0.0, masses[j - 1] * g))
        if j < n:
            f = sub(f, tensions[j])
            f = add(f, scale(0.5, add(aero[j - 1], aero[j])))
        else:
            f = add(f, scale(0.5, aero[j - 1]))
            v_drogue = sub(pdot[n], drogue_wind)
            f = add(f, drogue_aerodynamics(ns, v_drogue, atmosphere.air_density,
                                           system.drogue.lift_coefficient,
                                           system.drogue.drag_coefficient,
                                           system.drogue.wing_area))
        forces.append(f)
    return CableForces(joint=forces, tension=magnitudes, length=lengths, mach_parallel=machs)


def joint_accelerations(system, model, wind, pm, vm, y, joint_wind=None):
    """ÿ = F/m of the joints for state(s) y = (positions, velocities) of shape (6N,) or (6N, k).

    ``joint_wind`` (N+1, 3), or (N+1, 3, k) with a batch, if given, is the wind at joints 0..N
    (see :func:`joint_forces`).

    A single state goes through plain floats (:data:`SCALAR`), which is several times faster
    than numpy on 3-vectors; a batch goes through numpy.
    """
    n = system.cable.links
    ns = NUMPY
    if y.ndim == 1:
        ns, y, pm, vm = SCALAR, y.tolist(), np.asarray(pm).tolist(), np.asarray(vm).tolist()
        if joint_wind is not None:
            joint_wind = [tuple(w) for w in np.asarray(joint_wind).tolist()]
    pos = [tuple(y[3 * i:3 * i + 3]) for i in range(n)]
    vel = [tuple(y[3 * n + 3 * i:3 * n + 3 * i + 3]) for i in range(n)]
    forces = joint_forces(ns, system, model, tuple(pm), tuple(vm), pos, vel, wind, joint_wind)
    masses = joint_masses(system)
    return np.array([c / m for f, m in zip(forces.joint, masses) for c in f])  # one array, not N: 5x faster
