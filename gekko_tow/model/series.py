"""Fourier series of a periodic signal sampled evenly over one period, fitted by FFT.

Shared by the constant-airspeed circle's θ(t) (:mod:`gekko_tow.model.paths`, eq. 22 integrated over
T_p) and the closed patterns' and waypoint loops' positions (:mod:`gekko_tow.model.fitted`): both fit
to every other of 2M samples and judge the truncated series on all of them.
"""
from __future__ import annotations

import numpy as np


def half_spectrum(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients of f(t) = c_0 + Σ_k (a_k cos kΩt + b_k sin kΩt) fitted (FFT) to every other sample.

    Parameters
    ----------
    values : numpy.ndarray
        (..., 2M) samples at t = j T / (2M), j = 0 … 2M - 1.

    Returns
    -------
    tuple of numpy.ndarray
        c_0 (...), a_k and b_k (..., M/2 - 1) for k = 1 … M/2 - 1.
    """
    samples = values.shape[-1] // 2
    c = np.fft.rfft(values[..., ::2], axis=-1) / samples
    return c.real[..., 0], 2 * c.real[..., 1:samples // 2], -2 * c.imag[..., 1:samples // 2]
