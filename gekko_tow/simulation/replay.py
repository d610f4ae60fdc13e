"""Replay: is an optimised trajectory physically honest?

The optimal mothership accelerations, linear within each step exactly as
GEKKO's MV_TYPE=1 saw them, drive the stiff integrator from the same initial
state.  The replayed drogue must land where the optimiser said it would, and
the constrained variables and tensions are re-checked on a fine time grid.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..checks import typed_arguments
from ..errors import LimitViolation
from ..model.forces import CableModel
from ..model.mothership import flight_variables, ground_flight_variables, held_acceleration
from ..model.state import CableState
from ..model.system import Band, Limits, TowSystem
from ..model.table import MACH, TIME, cable_bodies, cv_column, cv_limit, position_columns, vector_columns
from .integrator import simulate

DRIFT_LIMIT_M = 0.5  # m: a replay whose drogue drifts further from the optimised one is not trusted
BAND_TOLERANCE = 0.01  # fraction of a band's width a CV may stray outside it and still be within its limits


def _outside(y: np.ndarray, band: Band) -> tuple[float, int, str]:
    """How far ``y`` goes outside ``band`` at its worst (negative: always inside), where, and on which side."""
    above, below = y - band.high, band.low - y
    i_above, i_below = int(np.argmax(above)), int(np.argmax(below))
    if above[i_above] >= below[i_below]:
        return float(above[i_above]), i_above, "above"
    return float(below[i_below]), i_below, "below"


def excursions(frame: pd.DataFrame, bands: dict[str, Band]) -> dict[str, float]:
    """Largest distance of each CV outside its band (0 when always inside), in its own unit."""
    return {name: max(0.0, _outside(frame[cv_column(name)].to_numpy(), band)[0]) for name, band in bands.items()}


def tracking_integral(frame: pd.DataFrame) -> float:
    """∫ ‖p_dr - p_dr^d‖² dt by the trapezoidal rule on the frame's samples (m²·s)."""
    error = frame[position_columns("drogue")].to_numpy() - frame[position_columns("desired")].to_numpy()
    return float(np.trapezoid((error ** 2).sum(axis=1), frame[TIME].to_numpy()))


@dataclass(frozen=True)
class ReplayReport:
    """What the independent integrator made of an optimised trajectory.

    Parameters
    ----------
    frame : pandas.DataFrame
        The replayed trajectory table on the fine grid, with the flight variables and the
        desired drogue path.
    drift_m : float
        max ‖drogue_replay − drogue_optimised‖ over the optimiser's time points, m.
    mothership_drift_m : float
        The same for the mothership, m.
    drift_time_s : float
        When the drogue's drift is largest, s.
    excursions : dict of str to float
        Each CV's largest distance outside its band on the fine grid, in its own unit.
    tracking_integral : float
        ∫ ‖p_dr − p_dr^d‖² dt over t ≥ 0 of the replay (up to ``until`` if given), m²·s.
    laps : int
        How many laps of a periodic trajectory were flown (1: the trajectory once).
    lap_drift_m : tuple of float
        ``drift_m`` within each lap (empty for 1 lap), m.
    lap_difference_m : tuple of float
        max ‖drogue(t + T) − drogue(t)‖ of the replay over the optimiser's time points, between
        each lap and the one before (``laps`` − 1 values; empty for 1 lap), m: a trajectory that
        repeats keeps them small.
    max_mach : float
        The largest link axial Mach number M_p in the replay (the model's C_f holds below
        :data:`~gekko_tow.model.forces.FRICTION_MACH_LIMIT`; the integrator refuses more);
        NaN if not recorded.
    """

    frame: pd.DataFrame
    drift_m: float
    mothership_drift_m: float
    drift_time_s: float
    excursions: dict
    tracking_integral: float
    laps: int = 1
    lap_drift_m: tuple = ()
    lap_difference_m: tuple = ()
    max_mach: float = float("nan")

    def passed(self, tolerance_m: float = DRIFT_LIMIT_M) -> bool:
        """Whether the optimiser's drogue is trusted: the replay lands within ``tolerance_m``.

        Parameters
        ----------
        tolerance_m : float
            Largest accepted drift, m.

        Returns
        -------
        bool
            ``drift_m <= tolerance_m``.
        """
        return self.drift_m <= tolerance_m


def periodic_laps(frame: pd.DataFrame, laps: int) -> pd.DataFrame:
    """A periodic trajectory's table over ``laps`` laps: one lap (its last row equal to its
    first, times [t0, t0 + T]) repeated, each repeat shifted by the period T.

    Parameters
    ----------
    frame : pandas.DataFrame
        One lap of a trajectory table.
    laps : int
        How many laps, >= 1.

    Returns
    -------
    pandas.DataFrame
        ``laps`` × (rows − 1) + 1 rows, times [t0, t0 + laps T].
    """
    t = frame[TIME].to_numpy()
    period = t[-1] - t[0]
    repeats = [frame.iloc[1:].assign(**{TIME: t[1:] + k * period}) for k in range(1, laps)]
    return pd.concat([frame, *repeats], ignore_index=True)


def flown_mothership(optimised: pd.DataFrame, wind, mv_type: int = 1):
    """The mothership the replay flies: ``optimised``'s accelerations, applied as GEKKO's MV_TYPE
    applies them, from its first position and air velocity (eqs. 11-12 in closed form).

    Parameters
    ----------
    optimised : pandas.DataFrame
        A trajectory table with the ``mothership_acc_*``, ``mothership_air_vel_*`` and mothership
        position columns.
    wind : array_like
        w, (3,), m/s.
    mv_type : int
        1: a_m linear within a step; 0: held at the step's end value.

    Returns
    -------
    PiecewiseLinearAcceleration or PiecewiseConstantAcceleration
        The prescribed trajectory (``state``, ``acceleration``, ``wind``).
    """
    accel = optimised[vector_columns("mothership_acc", "m_s2")].to_numpy()
    air0 = optimised[vector_columns("mothership_air_vel", "m_s")].iloc[0].to_numpy()
    p0 = optimised[position_columns("mothership")].iloc[0].to_numpy()
    return held_acceleration(mv_type)(optimised[TIME].to_numpy(), accel, p0, air0, np.asarray(wind, dtype=float))


@typed_arguments
def replay(system: TowSystem, model: CableModel, wind, optimised: pd.DataFrame,
           initial_cable: CableState, bands: dict[str, Band], desired, output_step: float = 0.1,
           rtol: float = 1e-8, mv_type: int = 1, laps: int = 1, until: float | None = None,
           mothership=None) -> ReplayReport:
    """Drive the integrator with ``optimised``'s accelerations and compare.

    The replay carries the air-relative flight variables and their
    ground-referenced counterparts (:func:`ground_flight_variables`), whichever
    of them ``bands`` limits.  With ``laps`` > 1, ``optimised`` is one lap of a
    periodic trajectory: the replay flies it ``laps`` times (:func:`periodic_laps`)
    from the one initial state and compares every lap with it and with the lap before.

    Parameters
    ----------
    system : TowSystem
        The towed system.
    model : CableModel
        The cable model the optimiser used.
    wind : array_like
        w, (3,), m/s.
    optimised : pandas.DataFrame
        The optimised trajectory table (time points, ``mothership_acc_*`` and
        ``mothership_air_vel_*`` columns).
    initial_cable : CableState
        The cable at the first time point, as the optimiser had it.
    bands : dict of str to Band
        The CVs' true limits (not the optimiser's narrowed ones).
    desired : callable
        ``desired(t)`` → the desired drogue positions (3, T), m.
    output_step : float
        Largest spacing of the fine grid, s (it is made to divide the first step).
    rtol : float
        The integrator's relative (and absolute) tolerance.
    mv_type : int
        How the optimiser applied a_m within a step (GEKKO MV_TYPE): 1 linear,
        0 held at the step's end value.
    laps : int
        Laps of a periodic ``optimised`` to fly (1: fly it once).
    until : float or None
        End of the span the tracking integral covers, s (None: the whole replay).
    mothership : object or None
        A prescribed mothership (``state``, ``acceleration``, ``wind``) to fly instead of
        ``optimised``'s accelerations, e.g. exported setpoints read back
        (:func:`gekko_tow.reporting.export.check_setpoints`); drifts are still measured against
        ``optimised``.  None: ``optimised``'s accelerations as ``mv_type`` applies them.

    Returns
    -------
    ReplayReport
        The replayed table, drifts, CV excursions and tracking integral.
    """
    lap_nodes = len(optimised) - 1
    if laps > 1:
        optimised = periodic_laps(optimised, laps)
    times = optimised[TIME].to_numpy()
    wind = np.asarray(wind, dtype=float)
    if mothership is None:
        mothership = flown_mothership(optimised, wind, mv_type)
    # The fine grid divides the first step, so that it holds every time point of a uniform grid
    # (a periodic lap's step, the period's whole division, is no multiple of 0.1 s).
    grid = (times[1] - times[0]) / np.ceil((times[1] - times[0]) / output_step - 1e-9)
    frame = simulate(system, mothership, times[-1] - times[0], model=model, initial=initial_cable,
                     output_step=grid, t0=times[0], rtol=rtol, atol=rtol).frame
    t = frame[TIME].to_numpy()
    _, velocity = mothership.state(t)
    accel_t, gravity = mothership.acceleration(t), system.atmosphere.gravity
    flight = flight_variables(velocity - wind[:, None], accel_t, gravity)
    flight.update(ground_flight_variables(velocity - wind[:, None], accel_t, wind, gravity))
    for key, values in flight.items():
        frame[key] = values
    for column, values in zip(position_columns("desired"), desired(t)):
        frame[column] = values
    at_nodes = np.searchsorted(t, times - 1e-9)
    replayed = frame.iloc[at_nodes]
    drift = {body: np.linalg.norm(replayed[position_columns(body)].to_numpy()
                                  - optimised[position_columns(body)].to_numpy(), axis=1)
             for body in ("drogue", "mothership")}
    span = (t >= -1e-9) & (t <= (np.inf if until is None else until + 1e-9))
    lap_drift, lap_difference = (), ()
    if laps > 1:
        drogue = replayed[position_columns("drogue")].to_numpy()
        lap_drift = tuple(float(drift["drogue"][k * lap_nodes:(k + 1) * lap_nodes + 1].max()) for k in range(laps))
        change = np.linalg.norm(drogue[lap_nodes:] - drogue[:-lap_nodes], axis=1)
        lap_difference = tuple(float(change[k * lap_nodes:(k + 1) * lap_nodes + 1].max()) for k in range(laps - 1))
    return ReplayReport(frame, float(drift["drogue"].max()), float(drift["mothership"].max()),
                        float(times[np.argmax(drift["drogue"])]), excursions(frame, bands),
                        tracking_integral(frame[span]), laps, lap_drift, lap_difference,
                        float(frame[MACH].max()))


def limit_violations(frame: pd.DataFrame, bands: dict[str, Band], links: int,
                     replayed: ReplayReport | None = None) -> list[LimitViolation]:
    """Every limit an optimised trajectory breaks, each at its worst (empty: none).

    Checked on ``frame`` (the time points, lead-in included) and on the replay's grid: each
    CV may leave its band by at most :data:`BAND_TOLERANCE` of the band's width; the
    mothership and every cable joint must stay at or above the ground (altitude ≥ 0); the
    replayed drogue must stay within :data:`DRIFT_LIMIT_M` of the optimised one, on every lap
    of a periodic replay, and each lap within :data:`DRIFT_LIMIT_M` of the lap before.
    """
    found = []
    sources = [("nodes", frame)] + ([("replay", replayed.frame)] if replayed is not None else [])
    for where, table in sources:
        t = table[TIME].to_numpy()
        for name, band in bands.items():
            excess, i, side = _outside(table[cv_column(name)].to_numpy(), band)
            width = band.high - band.low
            if excess > BAND_TOLERANCE * width:
                unit = Limits.unit(cv_limit(name))
                found.append(LimitViolation(name, float(excess), unit, f"{side} its band [{band.low:g}, "
                                            f"{band.high:g}] {unit}", float(t[i]), where,
                                            float(100 * excess / width)))
        for body in cable_bodies(links):
            depth = table[f"{body}_d_m"].to_numpy()  # NED: altitude = -d
            i = int(np.argmax(depth))
            if depth[i] > 0:
                found.append(LimitViolation(f"{body} altitude", float(depth[i]), "m", "below the ground",
                                            float(t[i]), where))
    if replayed is not None and replayed.drift_m > DRIFT_LIMIT_M:
        found.append(LimitViolation("drogue replay drift", replayed.drift_m - DRIFT_LIMIT_M, "m",
                                    f"over its {DRIFT_LIMIT_M:g} m limit", replayed.drift_time_s, "replay"))
    if replayed is not None and replayed.lap_difference_m and max(replayed.lap_difference_m) > DRIFT_LIMIT_M:
        k = int(np.argmax(replayed.lap_difference_m))
        t = replayed.frame[TIME].to_numpy()
        lap_end = t[0] + (k + 2) * (t[-1] - t[0]) / replayed.laps
        found.append(LimitViolation("drogue lap-to-lap difference", replayed.lap_difference_m[k] - DRIFT_LIMIT_M,
                                    "m", f"over its {DRIFT_LIMIT_M:g} m limit: the periodic trajectory does not "
                                    f"repeat (lap {k + 2} against lap {k + 1})",
                                    float(lap_end), "replay"))
    return found
