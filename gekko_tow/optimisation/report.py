"""What one solver run reports, whichever back end ran it."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SolveReport:
    """Outcome of a successful solve; run_folder is None once the folder has been removed.

    ``log`` is the solver's printed output (GEKKO: APM's and IPOPT's, ending with APM's
    timer table under ``DIAGLEVEL >= 1``; CasADi: IPOPT's).
    """

    iterations: int
    wall_time_s: float
    solver_time_s: float
    objective: float
    status: str
    run_folder: str | None
    log: str = ""


@dataclass(frozen=True)
class Solution:
    """A back end's optimum at the time points, before the shared result table is made of it.

    Parameters
    ----------
    times : numpy.ndarray
        The solve grid (T,), s.
    mothership_position, mothership_air_velocity, acceleration : numpy.ndarray
        p_m, v_m and a_m, each (3, T).
    joint_positions, joint_velocities : numpy.ndarray
        Joints 1..N, (N, 3, T), inertial.
    objective : float
        The objective the solver minimised (GEKKO's OBJFCNVAL; CasADi's f, the same sum).
    presolve, report : SolveReport
        The initialisation pass and the optimisation.
    timings : dict of str to float
        Wall time of ``build``, ``presolve`` and ``optimisation``, s.
    """

    times: object
    mothership_position: object
    mothership_air_velocity: object
    acceleration: object
    joint_positions: object
    joint_velocities: object
    objective: float
    presolve: SolveReport
    report: SolveReport
    timings: dict
