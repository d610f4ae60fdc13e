"""Dryden turbulence: scales of MIL-F-8785C, the frozen field against the spectrum, reproducibility."""
import numpy as np
import pytest
from scipy.integrate import quad

from gekko_tow.errors import ScenarioError
from gekko_tow.simulation.turbulence import (
    FOOT,
    KNOT,
    DiscreteGust,
    DrydenScales,
    DrydenTurbulence,
    _random_modes,
    dryden_correlation,
    dryden_spectrum,
    kept_fraction,
)

SCALES = DrydenScales.low_altitude(100.0, "moderate")
SEEDS = range(12)  # one realisation's ρ(L) scatters by ~0.05; the mean of 12 by ~0.015
STEP = 10.0      # m between samples along the line
SAMPLES = 12000  # 120 km: ~460 L_u, 1200 L_w


def test_low_altitude_scales_follow_mil_f_8785c():
    h = 100.0 / FOOT
    assert SCALES.sigma_w == pytest.approx(0.1 * 30 * KNOT)
    assert SCALES.sigma_u == pytest.approx(SCALES.sigma_w / (0.177 + 0.000823 * h) ** 0.4)
    assert SCALES.sigma_v == SCALES.sigma_u
    assert SCALES.length_w == pytest.approx(100.0)
    assert SCALES.length_u == pytest.approx(h / (0.177 + 0.000823 * h) ** 1.2 * FOOT)
    light, severe = (DrydenScales.low_altitude(100.0, k) for k in ("light", "severe"))
    assert light.sigma_u == pytest.approx(SCALES.sigma_u / 2)
    assert severe.sigma_w == pytest.approx(1.5 * SCALES.sigma_w)


@pytest.mark.parametrize("component", ["u", "v", "w"])
def test_spectrum_integrates_to_variance_and_matches_correlation(component):
    omega = np.linspace(0, 50, 2_000_001)
    phi = dryden_spectrum(SCALES, component, omega)
    tail = 2 * SCALES.sigma(component) ** 2 / (np.pi * SCALES.length(component) * omega[-1])
    assert np.trapezoid(phi, omega) + tail == pytest.approx(SCALES.sigma(component) ** 2, rel=1e-3)
    # R(r) = ∫ Φ cos(Ω r) dΩ (Wiener–Khinchin)
    r = SCALES.length(component)
    assert np.trapezoid(phi * np.cos(omega * r), omega) == pytest.approx(
        dryden_correlation(SCALES, component, r), rel=2e-2)


def _line_samples(seed: int) -> dict:
    """u (along the mean wind, east), v (across, north), w (down) along a straight east-going line."""
    field = DrydenTurbulence(SCALES, (0.0, 5.0, 0.0), seed=seed)
    points = np.arange(SAMPLES)[:, None] * STEP * np.array([0.0, 1.0, 0.0])
    g = field.gust(points, 0.0)
    return {"u": g[:, 1], "v": g[:, 0], "w": g[:, 2]}


def _autocorrelation(y: np.ndarray) -> np.ndarray:
    y = y - y.mean()
    spectrum = np.fft.rfft(y, 2 * y.size)
    return np.fft.irfft(spectrum * np.conj(spectrum))[:y.size] / np.arange(y.size, 0, -1)


@pytest.fixture(scope="module")
def line_statistics():
    stats = {c: [] for c in "uvw"}
    for seed in SEEDS:
        for c, y in _line_samples(seed).items():
            stats[c].append(_autocorrelation(y))
    return {c: np.mean(v, axis=0) for c, v in stats.items()}


@pytest.mark.parametrize("length, min_wavelength", [(100.0, 5.0), (260.0, 5.0), (100.0, 50.0), (30.0, 100.0)])
def test_the_kept_share_of_variance_is_the_energy_spectrum_s_integral(length, min_wavelength):
    """The field's level: the closed-form CDF against the energy spectrum E(k) integrated numerically."""
    energy = lambda k: (k * length) ** 4 / (1 + (k * length) ** 2) ** 3
    k_max = 2 * np.pi / min_wavelength
    kept = quad(energy, 0, k_max, limit=200)[0] / quad(energy, 0, np.inf, limit=200)[0]
    assert kept_fraction(length, min_wavelength) == pytest.approx(kept, rel=1e-9)
    if (length, min_wavelength) == (100.0, 5.0):
        assert 1 - kept == pytest.approx(0.014, abs=5e-4)  # the module docstring's 1.4 %


VARIANCE_SEEDS = 400  # realisations of the unscaled generator


@pytest.mark.parametrize("modes", [16, 256])
def test_the_unscaled_generator_has_the_dryden_variance_over_many_seeds(modes):
    """Each realisation is scaled to σ² exactly, so its variance proves nothing; what the scaling
    corrects must average to nothing.  Unscaled, amplitudes σ √(6 kept / M) along the polarisations
    give a component the variance σ² kept (3/M) Σ p_i² in one realisation: over many seeds its mean
    must be σ² kept within the sample's own standard error (4 of them), for every component, and the
    polarisations must be ⊥ the waves (divergence-free)."""
    length, sigma2 = SCALES.length_u, SCALES.sigma_u ** 2
    kept = kept_fraction(length, 5.0)
    variances = []
    for seed in range(VARIANCE_SEEDS):
        waves, polar, _ = _random_modes(np.random.default_rng(seed), modes, length, 5.0)
        assert np.abs((waves * polar).sum(axis=1)).max() <= 1e-12 * np.abs(waves).max()
        variances.append(sigma2 * kept * 3 / modes * (polar ** 2).sum(axis=0))
    variances = np.array(variances)  # (seeds, 3)
    error = variances.std(axis=0, ddof=1) / np.sqrt(VARIANCE_SEEDS)
    assert np.all(np.abs(variances.mean(axis=0) - sigma2 * kept) <= 4 * error), (variances.mean(axis=0), error)
    assert np.all(error < 0.05 * sigma2)  # enough seeds for the check to mean something


@pytest.mark.slow
@pytest.mark.parametrize("component", ["u", "v", "w"])
def test_frozen_field_has_the_dryden_correlation(component, line_statistics):
    ac = line_statistics[component]
    sigma2, length = SCALES.sigma(component) ** 2, SCALES.length(component)
    lags = np.arange(ac.size) * STEP
    for multiple in (0.5, 1.0, 2.0):
        k = int(round(multiple * length / STEP))
        assert ac[k] / ac[0] == pytest.approx(dryden_correlation(SCALES, component, lags[k]) / sigma2, abs=0.05)
    # Correlation length: the Dryden form fitted (least squares over lags ≤ 3 L) to the sample.
    window = lags <= 3 * length
    trial = np.linspace(0.5, 1.5, 201) * length
    residual = [np.sum((ac[window] / ac[0] - dryden_correlation(
        DrydenScales(1, 1, 1, L, L, L), component, lags[window])) ** 2) for L in trial]
    assert trial[int(np.argmin(residual))] == pytest.approx(length, rel=0.15)


def test_field_is_seeded_frozen_and_advected_by_the_mean_wind():
    wind = np.array([1.0, 5.0, 0.0])
    a = DrydenTurbulence(SCALES, tuple(wind), seed=3)
    b = DrydenTurbulence(SCALES, tuple(wind), seed=3)
    c = DrydenTurbulence(SCALES, tuple(wind), seed=4)
    p = np.array([[10.0, -40.0, -100.0], [50.0, 20.0, -150.0]])
    assert np.array_equal(a.gust(p, 7.0), b.gust(p, 7.0))
    assert not np.allclose(a.gust(p, 7.0), c.gust(p, 7.0))
    # Taylor: the air mass carries the gust with it.
    assert a.gust(p + 12.0 * wind, 19.0) == pytest.approx(a.gust(p, 7.0), abs=1e-9)
    assert a.wind(p, 0.0) == pytest.approx(wind + a.gust(p, 0.0))


@pytest.mark.parametrize("kwargs, field", [
    (dict(altitude=500.0, intensity="moderate"), "altitude"),
    (dict(altitude=100.0, intensity="stormy"), "intensity"),
    (dict(altitude=100.0, intensity=-1.0), "W20"),
])
def test_bad_scales_are_rejected(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        DrydenScales.low_altitude(**kwargs)


@pytest.mark.parametrize("kwargs, field", [
    (dict(seed=-1), "seed"), (dict(modes=3), "modes"), (dict(mean_wind=(0, 5)), "mean_wind"),
    (dict(min_wavelength=0.0), "min_wavelength"),
])
def test_bad_fields_are_rejected(kwargs, field):
    args = dict(scales=SCALES, mean_wind=(0.0, 5.0, 0.0))
    args.update(kwargs)
    with pytest.raises(ScenarioError, match=field):
        DrydenTurbulence(**args)


def test_discrete_gust_is_one_minus_cosine_and_frozen():
    from gekko_tow.simulation.turbulence import DiscreteGust

    gust = DiscreteGust((0.0, 0.0, -3.0), 20.0, (1.0, 0.0, 0.0), (50.0, 0.0, 0.0), (0.0, 5.0, 0.0))
    x = np.array([[40.0, 0, 0], [50.0, 0, 0], [60.0, 0, 0], [70.0, 0, 0], [95.0, 0, 0]])
    assert gust.gust(x, 0.0)[:, 2] == pytest.approx([0.0, 0.0, -1.5, -3.0, 0.0])
    assert gust.gust(x + [0.0, 10.0, 0.0], 2.0) == pytest.approx(gust.gust(x, 0.0))
    with pytest.raises(ScenarioError, match="direction"):
        DiscreteGust((0, 0, 1), 20.0, (0, 0, 0), (0, 0, 0), (0, 0, 0))



@pytest.mark.parametrize("field", [
    DrydenTurbulence(SCALES, (0.0, 5.0, 0.0), seed=1),
    DiscreteGust((1.0, 0.5, -3.0), 20.0, (1.0, 0.3, 0.2), (50.0, 0.0, -100.0), (0.0, 5.0, 0.0)),
], ids=["dryden", "discrete"])
def test_the_wind_gradient_is_the_fields(field):
    """∂w/∂p, what the plant's exact Jacobian reads, against central differences of the wind."""
    p = np.array([[62.0, 3.0, -101.0], [20.0, -40.0, -120.0]])  # inside the discrete gust, and outside
    step = 1e-4
    central = np.stack([(field.wind(p + step * e, 4.0) - field.wind(p - step * e, 4.0)) / (2 * step)
                        for e in np.eye(3)], axis=-1)
    assert field.wind_gradient(p, 4.0) == pytest.approx(central, rel=1e-6, abs=1e-9)
    assert np.abs(central[0]).max() > 1e-3  # the test sees a gradient
