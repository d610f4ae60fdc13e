"""GEKKO builders: the mothership (eqs. 11-12) and the N-link cable with drogue.

Both emit Vars and Equations in open-equation form into an existing model, so
the simulation (IMODE 4/7) and the trajectory optimiser (IMODE 6) are built
from the same pieces.  Forces come from :func:`gekko_tow.model.cable.joint_forces`
through :class:`~gekko_tow.optimisation.backends.gekko.mathns.GekkoMath` — the numpy integrator uses the
very same function.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import List

import numpy as np

from ....model.cable import CableForces, Coefficients, joint_forces, joint_masses
from ....model.forces import CableModel
from ....model.mathns import Vec
from ....model.system import TowSystem
from .mathns import GekkoMath


@dataclass(frozen=True)
class MothershipVars:
    position: Vec
    air_velocity: Vec
    acceleration: Vec
    wind: tuple

    @property
    def inertial_velocity(self) -> Vec:
        return tuple(v + w for v, w in zip(self.air_velocity, self.wind))


@dataclass(frozen=True)
class CableVars:
    positions: List[Vec]
    velocities: List[Vec]
    forces: CableForces


def _constant(w):
    """A wind component: a number becomes a float, a GEKKO Param stays itself."""
    return float(w) if isinstance(w, numbers.Real) else w


def _series(value, size: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    return np.full(size, float(arr)) if arr.ndim == 0 else arr


def add_mothership(m, wind, position, air_velocity, acceleration) -> MothershipVars:
    """Mothership point mass: ṗ_m = v_m + w (11), v̇_m = a_m (12).

    ``position``, ``air_velocity`` are (3, T) guesses whose first column is
    the initial state; ``acceleration`` (3, T) initialises the MVs ``a_m``.
    MVs are returned with STATUS off: the caller decides whether they are free.
    ``wind`` holds numbers or GEKKO Params (a wind the controller re-estimates).
    """
    size = len(m.time)
    wind = tuple(_constant(w) for w in wind)
    p = tuple(m.Var(value=_series(position[i], size)) for i in range(3))
    v = tuple(m.Var(value=_series(air_velocity[i], size)) for i in range(3))
    a = tuple(m.MV(value=_series(acceleration[i], size)) for i in range(3))
    for i in range(3):
        m.Equation(p[i].dt() == v[i] + wind[i])
        m.Equation(v[i].dt() == a[i])
    return MothershipVars(p, v, a, wind)


def add_cable(m, system: TowSystem, model: CableModel, wind, mothership_position: Vec,
              mothership_velocity: Vec, positions, velocities, joint_wind=None,
              coefficients: Coefficients | None = None) -> CableVars:
    """Joints 1..N as states with ṗ_j = v_j and m_j v̇_j = F_j.

    ``positions`` and ``velocities`` are (N, 3, T) guesses (first column: the
    initial state); ``mothership_velocity`` is the inertial velocity expression.
    ``joint_wind``, if given, is the wind at joints 0..N (numbers or GEKKO Params)
    in place of the one ``wind``; ``coefficients``, if given, the drogue's C_D, C_L and the cable
    drag factor (numbers or GEKKO FVs an estimator fits) in place of the system's.
    """
    size = len(m.time)
    n = system.cable.links
    p = [tuple(m.Var(value=_series(positions[j][i], size)) for i in range(3)) for j in range(n)]
    v = [tuple(m.Var(value=_series(velocities[j][i], size)) for i in range(3)) for j in range(n)]
    forces = joint_forces(GekkoMath(m), system, model, mothership_position, mothership_velocity,
                          p, v, tuple(_constant(w) for w in wind),
                          None if joint_wind is None else [tuple(_constant(w) for w in jw) for jw in joint_wind],
                          coefficients)
    for j, mass in enumerate(joint_masses(system)):
        for i in range(3):
            m.Equation(p[j][i].dt() == v[j][i])
            m.Equation(mass * v[j][i].dt() == forces.joint[j][i])
    return CableVars(p, v, forces)
