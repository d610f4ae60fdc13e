"""Offset-free tracking: the drogue's bias, plant minus model, estimated each step and aimed away (issue 22).

The controller's 2-link model and the plant's cable do not put the drogue in the same place for
the same mothership flight, and re-initialising the model's state from the measurement each
step does not remove that: its prediction relaxes towards its own drogue.  The controller
therefore carries an output disturbance d, the plant's drogue minus the model's, in the desired
path's own frame (along-track, cross-track to the right, down: on a steady orbit it turns with
the path in NED and stays put in that frame), and predicts the plant's drogue as the model's
plus R(t) d.  Its tracking term then aims the model's drogue at p_dr^d(t) − R(t) d, per horizon
point.

d is the standard offset-free estimator (an output disturbance, updated from the prediction
error), with gain Δ/T_d:

    d_k = d_{k−1} + (Δ / T_d) · (R(t_k)ᵀ (p_dr(t_k) − q_k) − d_{k−1}),

p_dr(t_k) the measured drogue, q_k the model's drogue at t_k as the plan flown about
:data:`PREDICTION_AGE` before predicted it (n = round(PREDICTION_AGE/Δ) steps: the plan flown at
t_{k−n+1}, made at t_{k−n} when no step fell back), T_d the estimate's time constant
(``ClosedLoopSettings.offset_time``): a first-order low-pass of the prediction error.  At its
fixed point the prediction with d is right, so a plan that puts its model drogue on its target
puts the plant's on the desired path.  An n-step prediction, not the last step's: each plan
starts from the measured cable, where the plant's drogue is, and the model's drogue relaxes to
its own place only over seconds, so a 2 s prediction error sees about a third of the bias
(measured: a calm flight without wind, 5-link plant, steady error 0.75 m; 0.50 m with the
2 s prediction, 0.07 m with the 6 s one, T_d = 4 s).  Not integral action on the tracking error
p_dr − p_dr^d: on the orbit in a wind the tracking error is largest where the limits hold the
plan itself off the path (the plan's own drogue misses by up to 5 m where V_a sits on its
floor), which no aim can remove, and an integrator winds up on it (measured: d reached 1.7 m
there and the RMS did not fall; docs/reproduction/closed-loop.md).  The prediction error sees
only what the model gets wrong.

Stability: the loop from the aim to the plant's drogue lags by the cable's and the controller's
response (seconds), so T_d must be slower than the control step; T_d ≥ :data:`MIN_OFFSET_STEPS`
steps is a hard floor.  Anti-windup: d is kept only when the re-solve that aimed with it is
flown (a fallback flies the previous plan, made with the previous d: d is held), a non-finite
measurement or prediction holds it, it is held until a prediction n steps old exists, and each
component is clipped to ±:data:`MAX_BIAS`.
"""
from __future__ import annotations

import numpy as np

from ..model.paths import DesiredPath

PATH_AXES = ("along", "cross", "down")
DEFAULT_OFFSET_TIME = None
"""T_d of :attr:`~gekko_tow.optimisation.control.ClosedLoopSettings.offset_time` by default, s."""
PREDICTION_AGE = 6.0  # s: the prediction compared is a plan's of about this long before (module docstring)
MIN_OFFSET_STEPS = 2.0  # T_d ≥ 2 Δ: a gain Δ/T_d ≤ ½ per step, the estimate slower than the loop
MAX_BIAS = 20.0  # m, per component: the mismatches measured are under 4 m; beyond 20 m d is a gust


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
    """d, the drogue's bias in the path frame, estimated from the prediction error (module docstring).

    Parameters
    ----------
    path : DesiredPath
        The drogue's desired path (the flight's clock).
    step : float
        The control step Δ, s.
    offset_time : float or None
        T_d, s; None: d stays 0 (no offset-free tracking).
    """

    def __init__(self, path: DesiredPath, step: float, offset_time: float | None):
        self.path, self.step, self.offset_time = path, float(step), offset_time
        self.value = np.zeros(3)
        self.prediction_steps = max(1, round(PREDICTION_AGE / self.step))
        self.expected = {}  # control step -> the model's drogue there, (3,) NED m, as a plan predicted it

    def expect(self, step: int, predicted: np.ndarray) -> None:
        """Note the model's drogue at control step ``step`` as the plan flown now predicts it.

        Parameters
        ----------
        step : int
        predicted : numpy.ndarray
            (3,) NED m.
        """
        self.expected[step] = np.asarray(predicted, dtype=float).copy()

    def proposed(self, step: int, time: float, drogue: np.ndarray) -> np.ndarray:
        """d after this step's update (not kept: :meth:`keep` it once the solve that used it flies).

        Parameters
        ----------
        step : int
            k.
        time : float
            t_k, s.
        drogue : numpy.ndarray
            The measured drogue position, (3,) NED m.

        Returns
        -------
        numpy.ndarray
            (3,), m: along, cross, down; the held d when off, before a prediction for this step
            was noted (:meth:`expect`), or when a position is not finite.
        """
        predicted = self.expected.pop(step, None)
        if self.offset_time is None or predicted is None:
            return self.value.copy()
        error = path_frame(self.path, [time])[0].T @ (np.asarray(drogue, dtype=float) - predicted)
        if not np.all(np.isfinite(error)):
            return self.value.copy()
        gain = self.step / self.offset_time
        return np.clip(self.value + gain * (error - self.value), -MAX_BIAS, MAX_BIAS)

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
