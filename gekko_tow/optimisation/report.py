"""What one solver run reports, whichever back end ran it."""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import SolveError

PRESOLVE_LOG = "=== presolve (COLDSTART=1: a_m fixed at the guess) ==="  # headings of the two solves' logs
OPTIMISATION_LOG = "=== optimisation ==="


def solve_logs(presolve: str, optimisation: str | None = None) -> str:
    """The solver's output of the presolve and (if it ran) the optimisation, each under its heading."""
    head = f"{PRESOLVE_LOG}\n{presolve}"
    return head if optimisation is None else f"{head}\n{OPTIMISATION_LOG}\n{optimisation}"


def headed(err: SolveError, presolve: SolveReport | None = None, *, folder_kept: bool | None = None) -> SolveError:
    """``err`` with its log headed: a failed presolve's alone, or a failed optimisation's after the
    presolve's (the whole solver log a failed solve leaves)."""
    log = solve_logs(err.log) if presolve is None else solve_logs(presolve.log, err.log)
    return type(err)(err.status, err.iterations, err.run_folder,
                     err.folder_kept if folder_kept is None else folder_kept, err.objective, log)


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
