"""Extending the trajectory model without editing the library.

``solve_trajectory(problem, tuning, extend=fn)`` calls ``fn(m, variables)``
once the model is built and before it is solved: ``m`` is the GEKKO model,
``variables`` a :class:`ModelVariables` naming its parts.  ``fn`` may add
Vars, Equations, inequalities, CVs with their dead-bands, and objective terms
(``m.Minimize``) — anything GEKKO allows — but must not change the time grid
or the global options, which the formulation owns.  Terms added here are in
GEKKO's objective (``TrajectoryResult.objective``) but not in
``objective_parts``, which lists the built-in terms only.  The inequalities
``fn`` adds join after the COLDSTART pass: that pass simulates with every MV
fixed, so it must have no degree of freedom, and an inequality's slack is one.

An extension that sets a limit says how to check it: if ``fn`` has a method
``violations(frame, where)`` returning :class:`~gekko_tow.errors.LimitViolation`
objects, ``solve_trajectory`` calls it on the time points (``where="nodes"``)
and on the replay (``"replay"``), and a trajectory that breaks it raises
:class:`~gekko_tow.errors.LimitsViolated` like one that breaks a built-in limit.

:func:`altitude_floor` is the shipped example: a minimum altitude for the
mothership as a one-sided CV dead-band (CV_TYPE=1, SPLO).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import numpy as np
import pandas as pd

from ..checks import ALTITUDE, ALTITUDE_MARGIN, WEIGHT, check_fields, checked
from ..errors import LimitViolation
from ..model.mathns import Vec
from ..model.table import TIME, position_columns

if TYPE_CHECKING:
    from .problem import MPCTuning, TrackingProblem

CEILING_M = 1e5  # m: the floor's dead-band needs a finite top (a CV with SPHI = 1e20 is not optimised)


@dataclass(frozen=True)
class ModelVariables:
    """The named parts of a trajectory model, as handed to an ``extend`` function.

    Attributes
    ----------
    problem, tuning : TrackingProblem, MPCTuning
        What is being solved and how (e.g. to scale a new CV's weight like the built-in ones).
    times : numpy.ndarray
        The solve grid (s); a free initial state's lead-in has negative times.
    clock : GEKKO Var
        The time t itself (ṫ = 1), exact at every collocation node.
    mothership_position, mothership_air_velocity, mothership_velocity : tuple of 3
        p_m (NED, m), its air-relative velocity v_m and inertial velocity v_m + w
        (m/s), as GEKKO Vars or expressions.
    mothership_acceleration : tuple of 3 GEKKO MVs
        a_m (m/s²), the decision variables.
    joint_positions, joint_velocities : list of tuple of 3
        Joints 1..N (the drogue is joint N), inertial.
    tensions : list
        Signed tension of each link 1..N (N), GEKKO expressions.
    cvs : dict
        The built-in CVs by name (``airspeed``, ``flight_path_angle``,
        ``heading_rate``, ``tension{j}`` when limited).
    """

    problem: TrackingProblem
    tuning: MPCTuning
    times: np.ndarray
    clock: Any
    mothership_position: Vec
    mothership_air_velocity: Vec
    mothership_velocity: Vec
    mothership_acceleration: Vec
    joint_positions: list
    joint_velocities: list
    tensions: list
    cvs: dict


Extension = Callable[[Any, ModelVariables], None]


@dataclass(frozen=True)
class AltitudeFloor:
    """An ``extend`` function keeping the mothership at or above ``min_altitude_m``.

    The altitude h = -p_d is a CV whose dead-band is [min_altitude_m + margin_m,
    CEILING_M]: below it GEKKO's CV_TYPE=1 slack adds ``weight`` per metre per
    node to the objective (an exact L1 penalty for a weight above the floor's
    multiplier, like the built-in limits).  ``margin_m`` keeps the altitude
    between the time points above the floor itself.

    Parameters
    ----------
    min_altitude_m : float
        The floor (m above the ground, altitude = -p_d).
    margin_m : float
        How far above the floor the optimiser's band starts (m), >= 0.
    weight : float
        WSPLO of the CV: objective cost per metre below the band, per node, > 0.
    """

    min_altitude_m: float = checked(ALTITUDE)
    margin_m: float = checked(ALTITUDE_MARGIN, 0.5)
    weight: float = checked(WEIGHT, 1e4)

    def __post_init__(self):
        check_fields(self)

    def __call__(self, m, variables: ModelVariables) -> None:
        down = variables.mothership_position[2]
        altitude = m.CV(value=-np.array(list(down.value), dtype=float))
        m.Equation(altitude == -down)
        altitude.STATUS = 1
        altitude.SPLO, altitude.SPHI = self.min_altitude_m + self.margin_m, CEILING_M
        altitude.WSPLO, altitude.WSPHI = self.weight, self.weight
        altitude.TAU, altitude.TR_INIT = variables.tuning.tau, variables.tuning.tr_init

    def shortfall_m(self, frame: pd.DataFrame) -> float:
        """How far the mothership dips below the floor in a trajectory table (0: never).

        Parameters
        ----------
        frame : pandas.DataFrame
            A trajectory table, e.g. the replay's (values between the time points included).

        Returns
        -------
        float
            The largest shortfall, m.
        """
        lowest = float((-frame[position_columns("mothership")[2]]).min())
        return max(0.0, self.min_altitude_m - lowest)

    def violations(self, frame: pd.DataFrame, where: str) -> list[LimitViolation]:
        """The floor broken in ``frame`` (at its lowest point), or nothing.

        Parameters
        ----------
        frame : pandas.DataFrame
            A trajectory table.
        where : {"nodes", "replay"}
            Which table it is.

        Returns
        -------
        list of LimitViolation
            Empty when the mothership never goes below ``min_altitude_m``.
        """
        shortfall = self.shortfall_m(frame)
        if shortfall == 0.0:
            return []
        lowest = int(np.argmax(frame[position_columns("mothership")[2]].to_numpy()))
        return [LimitViolation("mothership altitude", shortfall, "m", f"below the floor {self.min_altitude_m:g} m",
                               float(frame[TIME].iloc[lowest]), where)]


def extension_violations(extend, frame: pd.DataFrame, replayed) -> list[LimitViolation]:
    """The limits an ``extend`` function sets (if it has ``violations``) broken at the nodes or in the replay.

    Parameters
    ----------
    extend : callable or None
        The extension passed to ``solve_trajectory``.
    frame : pandas.DataFrame
        The optimised trajectory.
    replayed : ReplayReport or None
        Its replay.

    Returns
    -------
    list of LimitViolation
        Empty for no extension, one without ``violations``, or none broken.
    """
    check = getattr(extend, "violations", None)
    if check is None:
        return []
    tables = [("nodes", frame)] + ([("replay", replayed.frame)] if replayed is not None else [])
    return [v for where, table in tables for v in check(table, where)]


def altitude_floor(min_altitude_m: float, *, margin_m: float = 0.5, weight: float = 1e4) -> AltitudeFloor:
    """An ``extend`` function that keeps the mothership at or above ``min_altitude_m``.

    Parameters
    ----------
    min_altitude_m : float
        The floor (m, altitude = -p_d).
    margin_m : float
        The optimiser's band starts this far above the floor (m).
    weight : float
        Objective cost per metre below the band, per node (GEKKO WSPLO).

    Returns
    -------
    AltitudeFloor
        Callable as ``fn(m, variables)``; pass it as ``solve_trajectory(..., extend=fn)``.
        Its ``shortfall_m(frame)`` checks a trajectory (e.g. the replay) against the floor.
    """
    return AltitudeFloor(min_altitude_m, margin_m, weight)
