"""The quality gate: an optimum clearly worse than a trajectory the solve already had is refused.

IPOPT finds *a* local optimum.  Converged, within the limits and replayed is necessary but not
enough: on the knife-edge Table 3 case at 10 m/s (``sec5b_wind10_free``) a change of the model's
coefficients in their 13th digit (another BLAS kernel) moved the optimum from Φ_tracking 251 to
2.2·10⁵ m²s, and nothing else objected.  So every optimum's tracking term of eq. 17a,
Φ = ∫‖p_dr − p_dr^d‖² dt over the reported horizon, is compared with named :class:`Reference`
trajectories of the same problem: its own initial guess (a forward-simulated flight: the fly-in,
or a warm-started neighbour flown in this problem), the still-air steady orbit where the path
is a circle (flown onto from the solve's start: a reference starts where the solve does), and
any solution of the same problem the caller holds (another start, another back end).  A
reference counts only if it is within the limits: one that breaks them may track better than
any honest trajectory can.

The threshold, :func:`allowance`, is defined once: an optimum is poor if its Φ exceeds
POOR_RATIO × the reference's *and* the reference's plus a floor of DRIFT_LIMIT_M² × the
horizon.  A local optimum started from a reference may trade a little tracking for the
objective's other terms (move suppression, the lead-in's reduced weight), never twice the
tracking; and the optimiser's trajectory is trusted only to DRIFT_LIMIT_M (its replay), so
differences within that RMS error over the horizon are not differences.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import pandas as pd

from ..errors import PoorLocalOptimum, ScenarioError
from ..model.mothership import flight_variables, ground_flight_variables
from ..model.paths import sample
from ..model.state import InitialState
from ..model.table import TIME, position_columns, vector_columns
from ..simulation.replay import DRIFT_LIMIT_M, limit_violations, tracking_integral
from .guess import Guess, fly_in, fly_onto
from .problem import CIRCLES, TrackingProblem

POOR_RATIO = 2.0  # an optimum with more than twice a reference's Φ_tracking (and more than the floor) is poor


@dataclass(frozen=True)
class Reference:
    """A trajectory of the same problem an optimum is compared with.

    Parameters
    ----------
    name : str
        What it is, for the error message (``"its initial guess (fly-in)"``).
    tracking_m2s : float
        Its Φ_tracking over the reported horizon, m²s.
    within_limits : bool
        Whether it keeps the problem's limits (only then is it a rival).
    start : Guess, TrajectoryResult or None
        What a retry would start from (``solve_trajectory``'s ``guess``); None if the solve
        already started there.
    """

    name: str
    tracking_m2s: float
    within_limits: bool
    start: Any = None


def horizon_span(problem: TrackingProblem) -> float:
    """Length of the reported horizon the tracking is counted over, s ([0, t1], a periodic lap [0, T])."""
    times = problem.solve_times
    return float(times[-1] - max(times[0], 0.0))


def allowance(reference_tracking: float, span: float) -> float:
    """The most Φ_tracking (m²s) an optimum may have against a reference of ``reference_tracking``
    over a horizon of ``span`` s (the module's rule, defined here once)."""
    return max(POOR_RATIO * reference_tracking, reference_tracking + DRIFT_LIMIT_M ** 2 * span)


def flown_frame(problem: TrackingProblem, guess: Guess) -> pd.DataFrame:
    """The guess's table with what a solution's has too: the desired path and the CVs' columns."""
    frame = guess.frame
    wind = np.array(problem.wind, dtype=float)
    air = frame[vector_columns("mothership_vel", "m_s")].to_numpy().T - wind[:, None]
    gravity = problem.system.atmosphere.gravity
    extra = {**flight_variables(air, guess.accelerations, gravity),
             **ground_flight_variables(air, guess.accelerations, wind, gravity)}
    extra.update(zip(position_columns("desired"), sample(problem.path, frame[TIME].to_numpy())))
    return pd.concat([frame, pd.DataFrame(extra, index=frame.index)], axis=1)


def guess_reference(problem: TrackingProblem, guess: Guess, name: str, start: Any = None) -> Reference:
    """A forward-simulated guess as a reference: its Φ over the horizon and whether it keeps the limits.

    Parameters
    ----------
    problem : TrackingProblem
        The problem the guess is for.
    guess : Guess
        The flight.
    name : str
        What it is.
    start : Guess, TrajectoryResult or None
        What a retry would start from; None if the solve started from ``guess`` itself.

    Returns
    -------
    Reference
    """
    frame = flown_frame(problem, guess)
    ok = not limit_violations(frame, problem.cv_bands, problem.system.cable.links)
    return Reference(name, tracking_integral(frame[frame[TIME] >= -1e-9]), ok, start)


def result_reference(problem: TrackingProblem, result: Any, name: str) -> Reference:
    """Another solution of ``problem`` (a solved ``TrajectoryResult``) as a reference to retry from.

    Parameters
    ----------
    problem : TrackingProblem
        The problem being solved; ``result`` must solve the same one.
    result : TrajectoryResult
        The other solution.
    name : str
        What it is.

    Returns
    -------
    Reference

    Raises
    ------
    ScenarioError
        If ``result`` solves another problem (its Φ would not be comparable).
    """
    if result.problem != problem:
        raise ScenarioError(f"references: {name} solves another problem; a reference must solve the same one "
                            f"(a neighbouring problem's solution is a warm start: guess=)")
    return Reference(name, float(result.objective_parts["tracking"]), True, result)


def steady_orbit_reference(problem: TrackingProblem, start: InitialState) -> Reference | None:
    """The still-air steady orbit that puts the drogue on a circular path, flown onto from
    ``start`` (the solve's own: a reference must start where the solve does): in still air, from
    a start on the orbit, its Φ is ~0.  None for other paths or in wind (there the fly-in guess
    is that orbit corrected for the wind, a reference already).

    Parameters
    ----------
    problem : TrackingProblem
        The problem.
    start : InitialState
        The state at the first solve time the solve started from.

    Returns
    -------
    Reference or None
    """
    if not isinstance(problem.path, CIRCLES) or any(problem.wind):
        return None
    orbit = fly_onto(problem, start, fly_in(problem, correct=False).frame)
    return guess_reference(problem, orbit, "the still-air steady orbit, flown onto from its start", orbit)


def references_for(result: Any, guess: Guess, name: str, own_guess: bool,
                   others: Sequence[Reference] = ()) -> list[Reference]:
    """The references a solve already has: its guess, ``others``, and the still-air steady orbit
    when the guess was not the library's own (that flight is the orbit) — flown only if the
    optimum's Φ is above the floor, so the gate costs nothing on a good still-air solution.

    Parameters
    ----------
    result : TrajectoryResult
        The optimum.
    guess : Guess
        The flight the solve started from.
    name : str
        What that flight is.
    own_guess : bool
        Whether it is the library's :func:`~gekko_tow.optimisation.guess.initial_guess`.
    others : sequence of Reference
        The caller's.

    Returns
    -------
    list of Reference
    """
    problem = result.problem
    references = [guess_reference(problem, guess, name), *others]
    if not own_guess and float(result.objective_parts["tracking"]) > allowance(0.0, horizon_span(problem)):
        references += filter(None, [steady_orbit_reference(problem, guess.start)])
    return references


def rival(result: Any, references: Sequence[Reference]) -> Reference | None:
    """The best reference within the limits that ``result`` is clearly worse than (:func:`allowance`),
    or None if ``result`` is as good as each of them.

    Parameters
    ----------
    result : TrajectoryResult
        A solved trajectory (any object with ``problem`` and ``objective_parts["tracking"]``).
    references : sequence of Reference
        Trajectories of the same problem.

    Returns
    -------
    Reference or None
    """
    tracking = float(result.objective_parts["tracking"])
    span = horizon_span(result.problem)
    beaten = [r for r in references if r.within_limits and tracking > allowance(r.tracking_m2s, span)]
    return min(beaten, key=lambda r: r.tracking_m2s) if beaten else None


def gated(result: Any, references: Sequence[Reference], retry: Callable[[Reference], Any] | None = None) -> Any:
    """``result`` if no reference beats it clearly; otherwise ``retry(best reference)`` when that
    reference has a start to retry from and ``retry`` is given, else :class:`PoorLocalOptimum`.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory.
    references : sequence of Reference
        Trajectories of the same problem to compare with.
    retry : callable or None
        Solves the problem again from a reference's ``start`` (gated itself, without retry).

    Returns
    -------
    TrajectoryResult
        ``result``, or the retry's.

    Raises
    ------
    PoorLocalOptimum
        Naming the reference and both Φ values.
    """
    better = rival(result, references)
    if better is None:
        return result
    if retry is not None and better.start is not None:
        return retry(better)
    tracking = float(result.objective_parts["tracking"])
    raise PoorLocalOptimum(result, better.name, better.tracking_m2s, tracking,
                           allowance(better.tracking_m2s, horizon_span(result.problem)))
