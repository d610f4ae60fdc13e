"""The state of the towed system at one instant: what integrators start from and optimisers fix."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .table import joint_arrays, position_columns, vector_columns


@dataclass(frozen=True)
class CableState:
    """The cable at one instant: where its joints are and how fast they move.

    Parameters
    ----------
    positions : numpy.ndarray
        Joint positions p_1 … p_N (the drogue is joint N), shape (N, 3), m, NED.
    velocities : numpy.ndarray
        Inertial joint velocities, shape (N, 3), m/s.
    """

    positions: np.ndarray
    velocities: np.ndarray

    def as_vector(self) -> np.ndarray:
        """The integrator's state vector.

        Returns
        -------
        numpy.ndarray
            All positions, then all velocities, shape (6N,).
        """
        return np.concatenate([self.positions.ravel(), self.velocities.ravel()])

    @classmethod
    def from_vector(cls, y: np.ndarray, n: int) -> CableState:
        """Inverse of :meth:`as_vector`.

        Parameters
        ----------
        y : numpy.ndarray
            State vector of shape (6n,).
        n : int
            Number of links.

        Returns
        -------
        CableState
            Copies of the positions and velocities, each (n, 3).
        """
        return cls(y[:3 * n].reshape(n, 3).copy(), y[3 * n:].reshape(n, 3).copy())


@dataclass(frozen=True)
class InitialState:
    """Where a simulation or an optimisation starts: mothership and cable at one instant.

    Parameters
    ----------
    mothership_position : numpy.ndarray
        p_m, shape (3,), m, NED.
    mothership_air_velocity : numpy.ndarray
        v_m, the velocity relative to the air (eq. 11), shape (3,), m/s.
    cable : CableState
        The joints' positions and inertial velocities.
    """

    mothership_position: np.ndarray
    mothership_air_velocity: np.ndarray
    cable: CableState

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, row: int, wind, links: int) -> InitialState:
        """The state in one row of a trajectory table, e.g. to continue a simulation from it.

        Parameters
        ----------
        frame : pandas.DataFrame
            A trajectory table (:mod:`gekko_tow.model.table` columns).
        row : int
            Positional index of the row.
        wind : array_like
            Wind (3,), m/s, subtracted from the table's inertial mothership velocity.
        links : int
            Number of cable links in the table.

        Returns
        -------
        InitialState
            Mothership position, air-relative velocity and cable state at that row.
        """
        pos, vel = joint_arrays(frame.iloc[[row]], links)
        return cls(frame[position_columns("mothership")].iloc[row].to_numpy(),
                   frame[vector_columns("mothership_vel", "m_s")].iloc[row].to_numpy() - np.asarray(wind),
                   CableState(pos[:, :, 0], vel[:, :, 0]))
