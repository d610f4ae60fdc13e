"""Periodic steady state of the towed system on a loiter, and metrics of its orbit.

The flight-test comparison (paper Section III) is about the drogue's settled
orbit, not the transient after release, so the simulation is continued lap by
lap until the drogue retraces its own path.
"""
from __future__ import annotations

import logging
import time

import numpy as np
import pandas as pd
from scipy.optimize import least_squares

from ..checks import typed_arguments
from ..errors import ScenarioError, SimulationError
from ..model.forces import CableModel
from ..model.mothership import LoiterCircle
from ..model.system import TowSystem
from ..model.table import joint_name, links_in, position_columns, tension_column, velocity_columns
from .integrator import SimulationResult, simulate

log = logging.getLogger(__name__)


class OrbitNotPeriodic(SimulationError):
    """The drogue did not settle within ``max_laps``.

    Raised rather than returning an unsettled lap, whose metrics would look
    like a steady orbit.  ``frame`` is the last lap simulated and
    ``lap_differences_m`` the lap-to-lap difference after each lap, so the
    caller can see whether it was still converging.

    Parameters
    ----------
    tolerance : float
        The lap-to-lap difference that was asked for, m.
    lap_differences_m : list of float
        The drogue's lap-to-lap difference after each lap, m.
    frame : pandas.DataFrame
        The last lap simulated.
    """

    def __init__(self, tolerance: float, lap_differences_m: list, frame: pd.DataFrame):
        self.tolerance = tolerance
        self.lap_differences_m = lap_differences_m
        self.frame = frame
        history = ", ".join(f"{d:.3g}" for d in lap_differences_m)
        super().__init__(
            f"drogue orbit not periodic after {len(lap_differences_m) + 1} laps: lap-to-lap "
            f"difference {lap_differences_m[-1]:.3g} m > tolerance {tolerance:g} m "
            f"(after each lap: {history} m)")


@typed_arguments
def simulate_until_periodic(system: TowSystem, loiter: LoiterCircle, *,
                            model: CableModel = CableModel(), tolerance: float = 0.05,
                            max_laps: int = 8, output_step: float = 0.1,
                            rtol: float = 1e-8) -> SimulationResult:
    """Simulate whole loiter periods until the drogue's path repeats to within ``tolerance`` (m).

    Starts from the quasi-static cable of :func:`gekko_tow.simulate`;
    each lap continues from the previous lap's final state.  The output step
    is shortened so that a whole number of steps fills the period: every lap
    is then sampled at the same phases, and each lap ends exactly where the
    next begins (a lap started a few milliseconds off its predecessor's end
    jolts the stiff axial mode, which costs the integrator ~8x the work).

    Parameters
    ----------
    system : TowSystem
        The towed system.
    loiter : LoiterCircle
        The mothership's ground-fixed circle.
    model : CableModel
        The cable modelling choices.
    tolerance : float
        Largest accepted distance, m, between the drogue's positions at the same phase of two
        successive laps.
    max_laps : int
        Laps to try, ≥ 2.
    output_step : float
        Wanted output spacing, s (shortened to divide the period).
    rtol : float
        The integrator's relative tolerance.

    Returns
    -------
    SimulationResult
        The last lap (``frame``) over [t0, t0 + period) — the closing sample, which repeats the
        first, is dropped, so column means are lap averages — with ``laps``,
        ``lap_difference_m`` (max over the lap of the drogue's distance from the previous lap at
        the same phase), the total wall time and right-hand-side evaluations of all laps, and
        the cable state at the lap's start (``initial``) and end (``final``).

    Raises
    ------
    OrbitNotPeriodic
        After ``max_laps`` laps without convergence.
    ScenarioError
        For a non-positive tolerance or fewer than two laps.
    """
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ScenarioError(f"tolerance = {tolerance!r} m: must be > 0")
    if not (isinstance(max_laps, int) and max_laps >= 2):
        raise ScenarioError(f"max_laps = {max_laps!r}: must be an integer >= 2 (laps are compared)")
    period = loiter.period
    step = period / max(1, round(period / output_step))
    drogue = position_columns("drogue")
    start = time.perf_counter()
    initial, previous, differences, evaluations = None, None, [], 0
    for lap in range(max_laps):
        run = simulate(system, loiter, period, model=model, initial=initial,
                       output_step=step, t0=lap * period, rtol=rtol)
        initial, frame = run.final, run.frame
        evaluations += run.rhs_evaluations
        path = frame[drogue].to_numpy()
        if previous is not None:
            differences.append(float(np.max(np.linalg.norm(path - previous, axis=1))))
        log.info("lap %d simulated in %.1f s%s", lap + 1, run.wall_time_s,
                 f"; drogue path differs from lap {lap}'s by {differences[-1]:.3g} m"
                 if differences else "")
        if differences and differences[-1] < tolerance:
            break
        previous = path
    else:
        raise OrbitNotPeriodic(tolerance, differences, frame)
    return SimulationResult(frame.iloc[:-1].copy(), run.initial, run.final, time.perf_counter() - start,
                            evaluations, laps=lap + 1, lap_difference_m=differences[-1])


def fit_circle(north, east, *, refine: bool = True) -> tuple[float, float, float]:
    """Centre (north, east) and radius of the circle best fitting the points.

    The algebraic (Kåsa) fit solves x² + y² = 2ax + 2by + c linearly; it is
    slightly biased towards small radii for noisy or partial arcs, so by
    default it seeds a geometric fit minimising the points' radial distances.

    Parameters
    ----------
    north, east : array_like
        The points' coordinates, m.
    refine : bool
        Follow the algebraic fit with the geometric one.

    Returns
    -------
    center_n, center_e, radius : float
        The circle, m.
    """
    x, y = np.asarray(north, dtype=float), np.asarray(east, dtype=float)
    x0, y0 = x.mean(), y.mean()  # centred for conditioning: orbits lie ~100 m from the origin
    u, v = x - x0, y - y0
    (a, b, c), *_ = np.linalg.lstsq(np.column_stack([2 * u, 2 * v, np.ones_like(u)]),
                                    u * u + v * v, rcond=None)
    circle = np.array([a, b, np.sqrt(c + a * a + b * b)])
    if refine:
        circle = least_squares(lambda p: np.hypot(u - p[0], v - p[1]) - p[2], circle,
                               x_scale=circle[2]).x
    return float(circle[0] + x0), float(circle[1] + y0), float(abs(circle[2]))


@typed_arguments
def orbit_metrics(frame: pd.DataFrame, body: str = "drogue") -> dict:
    """Shape of ``body``'s orbit and the link tensions over the frame.

    Keys: ``radius_m``, ``center_n_m``, ``center_e_m`` (circle fit in the N-E
    plane); ``mean_altitude_m`` and ``altitude_amplitude_m`` = (max - min)/2
    of the altitude -p_d; ``ground_speed_min_m_s``/``_max_m_s`` of the
    horizontal inertial speed; ``tension{j}_mean_N``/``_max_N`` per link
    (signed: negative is a pushing link).  Means are sample means, so pass
    uniformly sampled whole laps.

    Parameters
    ----------
    frame : pandas.DataFrame
        A trajectory table, e.g. a periodic lap from :func:`simulate_until_periodic`.
    body : str
        ``"drogue"``, ``"mothership"`` or ``"joint{j}"``.

    Returns
    -------
    dict of str to float
        The metrics above.
    """
    north, east, down = (frame[c].to_numpy() for c in position_columns(body))
    center_n, center_e, radius = fit_circle(north, east)
    altitude = -down
    # The drogue is joint N; the table carries its velocity under that name.
    moving = joint_name(links_in(frame)) if body == "drogue" else body
    vn, ve, _ = (frame[c].to_numpy() for c in velocity_columns(moving))
    ground_speed = np.hypot(vn, ve)
    metrics = {
        "radius_m": radius, "center_n_m": center_n, "center_e_m": center_e,
        "mean_altitude_m": float(altitude.mean()),
        "altitude_amplitude_m": float((altitude.max() - altitude.min()) / 2),
        "ground_speed_min_m_s": float(ground_speed.min()),
        "ground_speed_max_m_s": float(ground_speed.max()),
    }
    for j in range(1, links_in(frame) + 1):
        tension = frame[tension_column(j)].to_numpy()
        metrics[f"tension{j}_mean_N"] = float(tension.mean())
        metrics[f"tension{j}_max_N"] = float(tension.max())
    return metrics
