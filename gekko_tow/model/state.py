"""The state of the towed system at one instant: what integrators start from and optimisers fix."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .table import joint_arrays, position_columns, vector_columns


@dataclass(frozen=True)
class CableState:
    """Joint positions and inertial velocities, each of shape (N, 3)."""

    positions: np.ndarray
    velocities: np.ndarray

    def as_vector(self) -> np.ndarray:
        return np.concatenate([self.positions.ravel(), self.velocities.ravel()])

    @classmethod
    def from_vector(cls, y: np.ndarray, n: int) -> CableState:
        return cls(y[:3 * n].reshape(n, 3).copy(), y[3 * n:].reshape(n, 3).copy())


@dataclass(frozen=True)
class InitialState:
    """Mothership position, air-relative velocity and cable state at one instant."""

    mothership_position: np.ndarray
    mothership_air_velocity: np.ndarray
    cable: CableState

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, row: int, wind, links: int) -> InitialState:
        pos, vel = joint_arrays(frame.iloc[[row]], links)
        return cls(frame[position_columns("mothership")].iloc[row].to_numpy(),
                   frame[vector_columns("mothership_vel", "m_s")].iloc[row].to_numpy() - np.asarray(wind),
                   CableState(pos[:, :, 0], vel[:, :, 0]))
