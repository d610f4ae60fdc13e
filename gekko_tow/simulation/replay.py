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

from ..model.forces import CableModel
from ..model.mothership import PiecewiseLinearAcceleration, flight_variables
from ..model.state import CableState
from ..model.system import Band, TowSystem
from ..model.table import TIME, position_columns, vector_columns
from .integrator import simulate

CV_COLUMNS = {"airspeed": "airspeed_m_s", "flight_path_angle": "flight_path_angle_rad",
              "heading_rate": "heading_rate_rad_s"}


def cv_column(name: str) -> str:
    return CV_COLUMNS.get(name) or f"{name}_N"


def excursions(frame: pd.DataFrame, bands: dict[str, Band]) -> dict[str, float]:
    """Largest distance of each CV outside its band (0 when always inside), in its own unit."""
    out = {}
    for name, band in bands.items():
        y = frame[cv_column(name)].to_numpy()
        out[name] = float(max(0.0, np.max(y - band.high), np.max(band.low - y)))
    return out


def tracking_integral(frame: pd.DataFrame) -> float:
    """∫ ‖p_dr - p_dr^d‖² dt by the trapezoidal rule on the frame's samples (m²·s)."""
    error = frame[position_columns("drogue")].to_numpy() - frame[position_columns("desired")].to_numpy()
    return float(np.trapezoid((error ** 2).sum(axis=1), frame[TIME].to_numpy()))


@dataclass(frozen=True)
class ReplayReport:
    frame: pd.DataFrame
    drift_m: float             # max ‖drogue_replay - drogue_optimised‖ at the time points
    mothership_drift_m: float
    excursions: dict
    tracking_integral: float

    def passed(self, tolerance_m: float = 0.5) -> bool:
        return self.drift_m <= tolerance_m


def replay(system: TowSystem, model: CableModel, wind, optimised: pd.DataFrame,
           initial_cable: CableState, bands: dict[str, Band], desired, output_step: float = 0.1,
           rtol: float = 1e-8) -> ReplayReport:
    """Drive the integrator with ``optimised``'s accelerations; ``desired(t)`` gives (3, T)."""
    times = optimised[TIME].to_numpy()
    wind = np.asarray(wind, dtype=float)
    accel = optimised[vector_columns("mothership_acc", "m_s2")].to_numpy()
    air0 = optimised[vector_columns("mothership_air_vel", "m_s")].iloc[0].to_numpy()
    p0 = optimised[position_columns("mothership")].iloc[0].to_numpy()
    mothership = PiecewiseLinearAcceleration(times, accel, p0, air0, wind)
    frame = simulate(system, mothership, times[-1] - times[0], model=model, initial=initial_cable,
                     output_step=output_step, t0=times[0], rtol=rtol, atol=rtol)
    t = frame[TIME].to_numpy()
    _, velocity = mothership.state(t)
    flight = flight_variables(velocity - wind[:, None], mothership.acceleration(t), system.atmosphere.gravity)
    for key, values in flight.items():
        frame[key] = values
    for column, values in zip(position_columns("desired"), desired(t)):
        frame[column] = values
    at_nodes = np.searchsorted(t, times - 1e-9)
    replayed = frame.iloc[at_nodes]
    drift = lambda body: float(np.max(np.linalg.norm(
        replayed[position_columns(body)].to_numpy() - optimised[position_columns(body)].to_numpy(), axis=1)))
    return ReplayReport(frame, drift("drogue"), drift("mothership"), excursions(frame, bands),
                        tracking_integral(frame[frame[TIME] >= -1e-9]))
