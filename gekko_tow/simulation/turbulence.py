"""Dryden turbulence at low altitude (MIL-F-8785C / MIL-HDBK-1797), as one frozen field in space.

Intensities and length scales (MIL-F-8785C, altitude h < 1000 ft, h and L in feet)::

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2
    σ_w = 0.1 W20,   σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4

with W20 the wind speed 20 ft above the ground: 15 kt (light), 30 kt (moderate) or 45 kt
(severe).  The spectra along a line (spatial frequency Ω, rad/m; one-sided, ∫₀^∞ Φ dΩ = σ²)::

    Φ_u(Ω) = σ_u² (2 L_u / π) / (1 + (L_u Ω)²)
    Φ_v(Ω) = σ_v² (L_v / π) (1 + 3 (L_v Ω)²) / (1 + (L_v Ω)²)²      (likewise w)

i.e. the correlations σ_u² exp(-r/L_u) and σ_v² (1 - r/2L_v) exp(-r/L_v).

How the field is sampled.  The mothership and the cable joints are tens of metres apart,
less than one length scale (L_u ≈ 260 m, L_w = 100 m at 100 m altitude), so their gusts are
strongly but not fully correlated; independent shaped-filter series per body would lose
that, one series for all would ignore it.  Instead the gust is **one realisation in space,
frozen in the air mass and advected by the mean wind** (Taylor's hypothesis)::

    g(p, t) = G(p - W t)

and every body (mothership, each joint) reads G at its own position at every integrator
step, so the spatial lag between bodies and the frequency each body sees (Ω times its
airspeed) both follow from where it flies.  G is a sum of random Fourier modes of an
*isotropic, divergence-free* field whose energy spectrum E(k) ∝ k⁴ / (1 + (kL)²)³ is the
one whose longitudinal and transverse correlations are exactly the Dryden forms above
(checked in tests/test_turbulence.py), so the spectra hold along *any* horizontal flight
direction, not only along the wind.  Low-altitude turbulence is not isotropic (σ_w < σ_u,
L_w < L_u), so two such fields are drawn: one with (σ_u, L_u) gives the horizontal gust
components (u along the wind, v across it — both horizontal components of an isotropic
field), one with (σ_w, L_w) gives the vertical one.  The field is homogeneous: its scales
are those of one reference altitude.  Wavelengths shorter than ``min_wavelength`` are left
out (a lumped joint cannot resolve them; with 5 m and L = 100 m that removes 1.4 % of σ²).
Each realisation's amplitudes are scaled per component so that its variance along a long
line is exactly σ² (less that cut), leaving only its spectrum's shape random.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ScenarioError

KNOT = 1852.0 / 3600.0  # m/s
FOOT = 0.3048           # m
W20 = {"light": 15 * KNOT, "moderate": 30 * KNOT, "severe": 45 * KNOT}  # m/s, MIL-F-8785C
LOW_ALTITUDE_MAX = 1000 * FOOT  # m: the low-altitude forms hold below 1000 ft
LOW_ALTITUDE_MIN = 10 * FOOT    # m: and above 10 ft
COMPONENTS = ("u", "v", "w")


def _finite(name: str, value, unit: str, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not np.isfinite(value) or (positive and not value > 0):
        rule = "a finite number > 0" if positive else "a finite number"
        raise ScenarioError(f"{name} = {value!r} {unit}: must be {rule}")
    return float(value)


@dataclass(frozen=True)
class DrydenScales:
    """Standard deviations (m/s) and length scales (m) of the u, v, w gust components.

    Parameters
    ----------
    sigma_u, sigma_v, sigma_w : float
        m/s.
    length_u, length_v, length_w : float
        m.
    """

    sigma_u: float
    sigma_v: float
    sigma_w: float
    length_u: float
    length_v: float
    length_w: float

    def __post_init__(self):
        for name in ("sigma_u", "sigma_v", "sigma_w"):
            _finite(name, getattr(self, name), "m/s", positive=False)
            if getattr(self, name) < 0:
                raise ScenarioError(f"{name} = {getattr(self, name)!r} m/s: must be >= 0")
        for name in ("length_u", "length_v", "length_w"):
            _finite(name, getattr(self, name), "m")

    @classmethod
    def low_altitude(cls, altitude: float, intensity: str | float) -> DrydenScales:
        """MIL-F-8785C low-altitude scales at ``altitude`` (m, 3–305 m) for an intensity
        (``"light"``, ``"moderate"``, ``"severe"``) or a 20 ft wind speed W20 in m/s.

        Parameters
        ----------
        altitude : float
            Height above the ground, m.
        intensity : str or float
            A key of :data:`W20` or W20 itself (m/s, ≥ 0).

        Returns
        -------
        DrydenScales
        """
        h_m = _finite("turbulence altitude", altitude, "m")
        if not LOW_ALTITUDE_MIN <= h_m <= LOW_ALTITUDE_MAX:
            raise ScenarioError(f"turbulence altitude = {altitude!r} m: the low-altitude Dryden "
                                f"forms hold in [{LOW_ALTITUDE_MIN:.2f}, {LOW_ALTITUDE_MAX:.1f}] m")
        if isinstance(intensity, str):
            if intensity not in W20:
                raise ScenarioError(f"turbulence intensity = {intensity!r}: must be one of "
                                    f"{', '.join(W20)} (or W20 in m/s)")
            w20 = W20[intensity]
        else:
            w20 = _finite("turbulence W20", intensity, "m/s", positive=False)
            if w20 < 0:
                raise ScenarioError(f"turbulence W20 = {intensity!r} m/s: must be >= 0")
        h = h_m / FOOT
        base = 0.177 + 0.000823 * h
        sigma_w = 0.1 * w20
        sigma_u = sigma_w / base ** 0.4
        length_u = h / base ** 1.2 * FOOT
        return cls(sigma_u, sigma_u, sigma_w, length_u, length_u, h_m)

    def sigma(self, component: str) -> float:
        """σ of ``component``.

        Parameters
        ----------
        component : {"u", "v", "w"}

        Returns
        -------
        float
            m/s.
        """
        return getattr(self, f"sigma_{_component(component)}")

    def length(self, component: str) -> float:
        """L of ``component``.

        Parameters
        ----------
        component : {"u", "v", "w"}

        Returns
        -------
        float
            m.
        """
        return getattr(self, f"length_{_component(component)}")


def _component(name: str) -> str:
    if name not in COMPONENTS:
        raise ScenarioError(f"gust component = {name!r}: must be one of {', '.join(COMPONENTS)}")
    return name


def dryden_spectrum(scales: DrydenScales, component: str, omega) -> np.ndarray:
    """One-sided Dryden spectrum Φ(Ω) of ``component`` (m²/s² per rad/m) at spatial frequency Ω (rad/m).

    Parameters
    ----------
    scales : DrydenScales
    component : {"u", "v", "w"}
    omega : array_like
        Spatial frequency along the line of flight, rad/m.

    Returns
    -------
    numpy.ndarray
    """
    sigma, length = scales.sigma(component), scales.length(component)
    x = length * np.asarray(omega, dtype=float)
    if component == "u":
        return sigma ** 2 * 2 * length / np.pi / (1 + x ** 2)
    return sigma ** 2 * length / np.pi * (1 + 3 * x ** 2) / (1 + x ** 2) ** 2


def dryden_correlation(scales: DrydenScales, component: str, lag) -> np.ndarray:
    """Autocorrelation R(r) (m²/s²) of ``component`` along the line of flight at separation r (m).

    Parameters
    ----------
    scales : DrydenScales
    component : {"u", "v", "w"}
    lag : array_like
        Separation, m.

    Returns
    -------
    numpy.ndarray
    """
    sigma, length = scales.sigma(component), scales.length(component)
    r = np.abs(np.asarray(lag, dtype=float)) / length
    shape = np.exp(-r) if component == "u" else (1 - r / 2) * np.exp(-r)
    return sigma ** 2 * shape


def _energy_cdf(theta):
    """∫₀^θ sin⁴: the CDF of θ = atan(kL) when |k| has density ∝ (kL)⁴ / (1 + (kL)²)³."""
    return 3 * theta / 8 - np.sin(2 * theta) / 4 + np.sin(4 * theta) / 32


def kept_fraction(length: float, min_wavelength: float) -> float:
    """The share of σ² the field keeps when wavelengths below ``min_wavelength`` are left out:
    ∫₀^k_max E(k) dk / ∫₀^∞ E(k) dk, k_max = 2π / ``min_wavelength``, for E ∝ (kL)⁴ / (1 + (kL)²)³.

    Parameters
    ----------
    length : float
        L, m.
    min_wavelength : float
        Shortest wavelength kept, m.

    Returns
    -------
    float
        In (0, 1]: 0.986 for L = 100 m and 5 m.
    """
    return float(_energy_cdf(np.arctan(2 * np.pi / min_wavelength * length)) / _energy_cdf(np.pi / 2))


def _random_modes(rng: np.random.Generator, modes: int, length: float, min_wavelength: float):
    """Wave vectors (M, 3), unit polarisations (M, 3) ⊥ the waves and phases (M,) of one
    isotropic divergence-free field with the Dryden energy spectrum; |k| stratified over its
    distribution.  Unscaled: with amplitudes σ √(6 kept / M) each component's variance is
    σ² kept in expectation over realisations (a polarisation's component squared averages 1/3)."""
    theta_max = np.arctan(2 * np.pi / min_wavelength * length)
    grid = np.linspace(0.0, theta_max, 4097)
    cdf = _energy_cdf(grid) / _energy_cdf(theta_max)
    quantiles = (np.arange(modes) + rng.random(modes)) / modes
    k = np.tan(np.interp(quantiles, cdf, grid)) / length
    direction = rng.normal(size=(modes, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    polar = rng.normal(size=(modes, 3))
    polar -= (polar * direction).sum(axis=1, keepdims=True) * direction
    polar /= np.linalg.norm(polar, axis=1, keepdims=True)
    phases = rng.uniform(0, 2 * np.pi, modes)
    return k[:, None] * direction, polar, phases


def _isotropic_modes(rng: np.random.Generator, modes: int, sigma: float, length: float,
                     min_wavelength: float):
    """:func:`_random_modes` with amplitude vectors scaled per component so that this
    realisation's variance along any long line, Σ a_i² / 2, is σ² · kept exactly."""
    waves, polar, phases = _random_modes(rng, modes, length, min_wavelength)
    kept = kept_fraction(length, min_wavelength)  # the spectrum's level is kept, not σ²
    amplitude = polar * sigma * np.sqrt(2 * kept / (polar ** 2).sum(axis=0))
    return waves, amplitude, phases


class FrozenGust:
    """A gust pattern G frozen in the air mass and advected by ``mean_wind`` W (Taylor's
    hypothesis): the gust at p and t is g(p, t) = G(p - W t), G given by ``_gust_in_air`` and
    its gradient by ``_gradient_in_air``."""

    def gust(self, points, t) -> np.ndarray:
        """The gust (N, E, D, m/s) at ``points`` at time ``t``.

        Parameters
        ----------
        points : array_like (..., 3)
            NED positions, m.
        t : float or array_like (...)
            Time, s.

        Returns
        -------
        numpy.ndarray (..., 3)
        """
        return self._gust_in_air(self._in_air(points, t))

    def wind(self, points, t) -> np.ndarray:
        """Mean wind plus gust, W + g(p, t), at ``points`` at time ``t``.

        Parameters
        ----------
        points, t : array_like
            As for :meth:`gust`.

        Returns
        -------
        numpy.ndarray (..., 3)
            N, E, D, m/s.
        """
        return np.asarray(self.mean_wind) + self.gust(points, t)

    def wind_gradient(self, points, t) -> np.ndarray:
        """∂w_a/∂p_b, the gust's spatial gradient (the mean wind is uniform), at ``points`` at
        time ``t``: what an exact Jacobian of bodies flying through the field needs.

        Parameters
        ----------
        points, t : array_like
            As for :meth:`gust`.

        Returns
        -------
        numpy.ndarray (..., 3, 3)
            1/s; ``[..., a, b]`` is the derivative of component a along coordinate b.
        """
        return self._gradient_in_air(self._in_air(points, t))

    def _in_air(self, points, t) -> np.ndarray:
        """p - W t: where in the frozen pattern ``points`` are at ``t``."""
        return np.asarray(points, dtype=float) - np.asarray(t, dtype=float)[..., None] * np.asarray(self.mean_wind)


@dataclass(frozen=True)
class DrydenTurbulence(FrozenGust):
    """A seeded Dryden gust field frozen in the air mass and advected by ``mean_wind``.

    ``gust(points, t)`` is G(p - W t) (see the module docstring); the same seed gives the same
    field.  ``modes`` Fourier modes per field (horizontal and vertical) set the cost of one
    evaluation and how closely one realisation follows the spectrum.

    Parameters
    ----------
    scales : DrydenScales
    mean_wind : tuple
        W, NED, m/s.
    seed : int
    modes : int
    min_wavelength : float
        Shortest wavelength kept, m.
    """

    scales: DrydenScales
    mean_wind: tuple
    seed: int = 0
    modes: int = 256
    min_wavelength: float = 5.0
    _fields: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.scales, DrydenScales):
            raise ScenarioError(f"turbulence scales = {self.scales!r}: must be DrydenScales")
        wind = np.asarray(self.mean_wind, dtype=float)
        if wind.shape != (3,) or not np.all(np.isfinite(wind)):
            raise ScenarioError(f"mean_wind = {self.mean_wind!r}: must be three finite numbers (N, E, D) m/s")
        object.__setattr__(self, "mean_wind", tuple(float(w) for w in wind))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ScenarioError(f"turbulence seed = {self.seed!r}: must be an integer >= 0")
        if isinstance(self.modes, bool) or not isinstance(self.modes, (int, np.integer)) \
                or not 16 <= self.modes <= 100_000:
            raise ScenarioError(f"turbulence modes = {self.modes!r}: must be an integer in [16, 100000]")
        _finite("turbulence min_wavelength", self.min_wavelength, "m")
        rng = np.random.default_rng(self.seed)
        s = self.scales
        horizontal = _isotropic_modes(rng, self.modes, s.sigma_u, s.length_u, self.min_wavelength)
        vertical = _isotropic_modes(rng, self.modes, s.sigma_w, s.length_w, self.min_wavelength)
        # Horizontal gust from the first field's N, E components; vertical from the second's D.
        waves = np.concatenate([horizontal[0], vertical[0]])
        amplitudes = np.zeros((2 * self.modes, 3))
        amplitudes[:self.modes, :2] = horizontal[1][:, :2]
        amplitudes[self.modes:, 2] = vertical[1][:, 2]
        object.__setattr__(self, "_fields", (waves, amplitudes, np.concatenate([horizontal[2], vertical[2]])))

    def _gust_in_air(self, x: np.ndarray) -> np.ndarray:
        waves, amplitudes, phases = self._fields
        return np.cos(x @ waves.T + phases) @ amplitudes

    def _gradient_in_air(self, x: np.ndarray) -> np.ndarray:
        waves, amplitudes, phases = self._fields
        rate = -np.sin(x @ waves.T + phases)  # d cos(k·x + φ) / d(k·x), per mode
        return (amplitudes.T * rate[..., None, :]) @ waves


@dataclass(frozen=True)
class DiscreteGust(FrozenGust):
    """The MIL-F-8785C discrete gust, 1 - cos shaped, frozen in the air mass like the Dryden field.

    A front normal to ``direction`` (horizontal or not) sits at ``start`` (NED, m) at t = 0 and
    drifts with ``mean_wind``; a point a distance x past it, measured in the air mass, sees
    ``amplitude`` · ½ (1 - cos(π x / length)) for 0 ≤ x ≤ 2 ``length``, nothing outside.
    Known and deterministic: for tests and for a single gust encounter.

    Parameters
    ----------
    amplitude : tuple
        Peak gust vector, NED m/s.
    length : float
        Distance to the peak d_m, m.
    direction : tuple
        Normal of the gust front (normalised here).
    start : tuple
        A point of the front at t = 0, m.
    mean_wind : tuple
        NED, m/s.
    """

    amplitude: tuple
    length: float
    direction: tuple
    start: tuple
    mean_wind: tuple

    def __post_init__(self):
        for name in ("amplitude", "direction", "start", "mean_wind"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ScenarioError(f"discrete gust {name} = {getattr(self, name)!r}: must be three finite numbers")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        _finite("discrete gust length", self.length, "m")
        norm = float(np.linalg.norm(self.direction))
        if not norm > 0:
            raise ScenarioError(f"discrete gust direction = {self.direction!r}: must not be zero")
        object.__setattr__(self, "direction", tuple(d / norm for d in self.direction))

    def _past(self, x: np.ndarray):
        """The distance past the front and whether that is inside the gust."""
        past = (x - np.asarray(self.start)) @ np.asarray(self.direction)
        return past, (past >= 0) & (past <= 2 * self.length)

    def _gust_in_air(self, x: np.ndarray) -> np.ndarray:
        past, inside = self._past(x)
        shape = np.where(inside, 0.5 * (1 - np.cos(np.pi * past / self.length)), 0.0)
        return shape[..., None] * np.asarray(self.amplitude)

    def _gradient_in_air(self, x: np.ndarray) -> np.ndarray:
        past, inside = self._past(x)
        slope = np.where(inside, 0.5 * np.pi / self.length * np.sin(np.pi * past / self.length), 0.0)
        return slope[..., None, None] * np.outer(self.amplitude, self.direction)
