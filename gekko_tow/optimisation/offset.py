"""Offset-free tracking: the drogue's steady bias estimated by integral action and aimed away (issue 22).

The controller's 2-link model and the plant's cable settle their drogues in different places
for the same mothership flight, so re-initialising the model's state from the measurement each
step still leaves a steady tracking error (about 2 m RMS in calm air on the 5-link plant).  The
controller therefore carries a disturbance d, the plant's drogue minus the model's, in the
desired path's own frame (along-track, cross-track to the right, down: on a steady orbit it is
constant there, while it turns with the path in NED), and aims its model's drogue at the
desired path shifted by it, per horizon point: p_dr^d(t) − R(t) d.

d is integral action on the measured tracking error e_k = R(t_k)ᵀ (p_dr(t_k) − p_dr^d(t_k)),

    d_k = d_{k−1} + (Δ / T_i) · e_k,

T_i the integral time (``ClosedLoopSettings.offset_time``).  At rest e = 0 is the only fixed
point, so the steady bias goes whatever causes it (cable mismatch, drag, a wind the model
misses).  Integral action, not a prediction-error estimate (measured drogue minus the model's
prediction for t_k), because the state is re-initialised from the measurement: the model's
drogue starts each horizon where the plant's is and relaxes towards its own equilibrium only
over seconds, so a one-step prediction error sees only part of the bias.

Stability: the loop from the target to the plant's drogue lags by the cable's and the
controller's response (several seconds), so T_i must be slower than that; Δ/T_i ≤ ½
(:data:`MIN_OFFSET_STEPS`) is a hard floor, the default :data:`DEFAULT_OFFSET_TIME` was measured
(docs/reproduction/closed-loop.md).  Anti-windup: d is kept only when the re-solve that used
it is flown (a fallback flies the previous plan, made with the previous d, so d is held), a
non-finite measurement holds it, and each component is clipped to ±:data:`MAX_BIAS`.
"""
from __future__ import annotations

import numpy as np

from ..model.paths import DesiredPath, sample

PATH_AXES = ("along", "cross", "down")
DEFAULT_OFFSET_TIME = None
"""T_i of :attr:`~gekko_tow.optimisation.control.ClosedLoopSettings.offset_time` by default, s."""
MIN_OFFSET_STEPS = 2.0  # T_i ≥ 2 Δ: a gain Δ/T_i ≤ ½ per step, the integrator slower than the loop
MAX_BIAS = 20.0  # m, per component: twice the cable's sag-scale mismatch worth correcting; beyond it is a gust


def bias_columns() -> list[str]:
    """The steps table's columns of d, m: ``drogue_bias_along_m``, ``_cross_m``, ``_down_m``."""
    return [f"drogue_bias_{axis}_m" for axis in PATH_AXES]


def path_frame(path: DesiredPath, times) -> np.ndarray:
    """R(t): the desired path's frame at ``times``, (n, 3, 3), columns along-track, cross-track
    (to the right) and down, in NED.  Along-track is the horizontal direction of the path's
    velocity (north where the path is still in the horizontal)."""
    t = np.atleast_1d(np.asarray(times, dtype=float))
    v = np.asarray(path.velocity(t), dtype=float).reshape(3, -1)
    horizontal = np.hypot(v[0], v[1])
    still = horizontal < 1e-9
    along = np.stack([np.where(still, 1.0, v[0] / np.where(still, 1.0, horizontal)),
                      np.where(still, 0.0, v[1] / np.where(still, 1.0, horizontal)), np.zeros_like(t)], axis=1)
    down = np.broadcast_to([0.0, 0.0, 1.0], along.shape)
    cross = np.cross(down, along)  # down × along: to the right of the track
    return np.stack([along, cross, down], axis=2)


class DrogueBias:
    """d, the drogue's bias in the path frame, integrated from the measured error (module docstring).

    Parameters
    ----------
    path : DesiredPath
        The drogue's desired path (the flight's clock).
    step : float
        The control step Δ, s.
    offset_time : float or None
        T_i, s; None: d stays 0 (no offset-free tracking).
    """

    def __init__(self, path: DesiredPath, step: float, offset_time: float | None):
        self.path, self.step, self.offset_time = path, float(step), offset_time
        self.value = np.zeros(3)

    def error(self, time: float, drogue: np.ndarray) -> np.ndarray:
        """e: the measured drogue minus the desired at ``time``, in the path frame there, m."""
        desired = sample(self.path, [time])[:, 0]
        return path_frame(self.path, [time])[0].T @ (np.asarray(drogue, dtype=float) - desired)

    def proposed(self, time: float, drogue: np.ndarray) -> np.ndarray:
        """d after this step's update (not kept: :meth:`keep` it once the solve that used it flies).

        Parameters
        ----------
        time : float
            t_k, s.
        drogue : numpy.ndarray
            The measured drogue position, (3,) NED m.

        Returns
        -------
        numpy.ndarray
            (3,), m: along, cross, down; the held d when off or the measurement is not finite.
        """
        if self.offset_time is None:
            return self.value.copy()
        e = self.error(time, drogue)
        if not np.all(np.isfinite(e)):
            return self.value.copy()
        return np.clip(self.value + self.step / self.offset_time * e, -MAX_BIAS, MAX_BIAS)

    def keep(self, value: np.ndarray) -> None:
        """Adopt ``value`` as d (its re-solve is flown)."""
        self.value = np.asarray(value, dtype=float).copy()

    def target_shift(self, value: np.ndarray, times) -> np.ndarray:
        """−R(t) d at ``times``: what the desired path is shifted by, (3, n) NED m.

        Parameters
        ----------
        value : numpy.ndarray
            d, (3,).
        times : array_like
            Absolute times, s.

        Returns
        -------
        numpy.ndarray
        """
        return -np.einsum("nij,j->in", path_frame(self.path, times), np.asarray(value, dtype=float))
