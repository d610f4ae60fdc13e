"""Margins for gusts: the controller's bands backed off by k·σ on both back ends, k = 0 the
controller as before, a bad k refused in one line; the reference trajectories open only for a
CV outside its band."""
import dataclasses
import shutil

import numpy as np
import pytest

from gekko_tow.errors import ScenarioValueError
from gekko_tow.model.paths import ConstantGroundSpeedCircle
from gekko_tow.model.system import load_system
from gekko_tow.optimisation.closed_loop import (
    CONTROLLER_TUNING,
    ClosedLoopSettings,
    _guess_slice,
    _horizon_problem,
    controller_for,
    flight_start,
    fly_closed_loop,
)
from gekko_tow.optimisation.guess import initial_guess
from gekko_tow.optimisation.margins import backoff_margins, gust_spread, sized_for
from gekko_tow.optimisation.problem import TrackingProblem
from gekko_tow.optimisation.transcription import dead_bands, first_order, reference_trajectories, tr_init_at
from gekko_tow.simulation.plant import Plant
from gekko_tow.simulation.turbulence import DrydenScales

SYSTEM = load_system("flight_test")
WIND = (0.0, 5.0, 0.0)
PATH = ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)
HORIZON = 8.0
PROBLEM = TrackingProblem(SYSTEM, PATH, WIND, HORIZON)
MODERATE = DrydenScales.low_altitude(100.0, "moderate")
CASADI = dataclasses.replace(CONTROLLER_TUNING, backend="casadi")


def test_the_spread_follows_the_dryden_intensities():
    sigma = gust_spread(PROBLEM, MODERATE)
    assert sigma["airspeed"] == pytest.approx(MODERATE.sigma_u)  # σ_Va = σ_u
    assert sigma["flight_path_angle"] == pytest.approx(MODERATE.sigma_w / 15.0)  # σ_w / V_a, band centre
    assert sigma["heading_rate"] == pytest.approx(0.35 * MODERATE.sigma_u / 15.0)
    assert gust_spread(PROBLEM, None) == {name: 0.0 for name in PROBLEM.cv_bands}
    towin = dataclasses.replace(PROBLEM, tension_limits=True)
    assert gust_spread(towin, MODERATE)["tension2"] == pytest.approx(2 * 5.0 * MODERATE.sigma_u / 15.0)


def test_the_shared_bands_are_backed_off_by_k_sigma():
    k = 1.5
    margins = backoff_margins(PROBLEM, k, MODERATE)
    true, tight = dead_bands(PROBLEM, CONTROLLER_TUNING), dead_bands(PROBLEM, CONTROLLER_TUNING, margins)
    for name, sigma in gust_spread(PROBLEM, MODERATE).items():
        assert tight[name].low == pytest.approx(true[name].low + k * sigma)
        assert tight[name].high == pytest.approx(true[name].high - k * sigma)
        assert tight[name].weight == true[name].weight
    assert dead_bands(PROBLEM, CONTROLLER_TUNING, backoff_margins(PROBLEM, 0.0, MODERATE)) == true


@pytest.mark.parametrize("value", [-0.5, 5.5, float("nan"), "1", True])
def test_a_bad_backoff_is_refused_in_one_line(value):
    with pytest.raises(ScenarioValueError, match=r"ClosedLoopSettings\.backoff") as err:
        ClosedLoopSettings(backoff=value)
    assert "\n" not in str(err.value)


def test_a_backoff_that_closes_a_band_is_refused_before_any_work():
    plant = Plant.in_turbulence(SYSTEM, WIND, "moderate", seed=0)
    settings = ClosedLoopSettings(horizon=HORIZON, backoff=2.5)
    with pytest.raises(ScenarioValueError, match=r"backoff = 2\.5 is too large.*airspeed.*must be <= 2\.1") as err:
        fly_closed_loop(PROBLEM, plant, settings=settings)  # refused before the open-loop plan
    assert "\n" not in str(err.value)
    assert sized_for(ClosedLoopSettings(backoff=2.5), PROBLEM, Plant(SYSTEM.with_links(5), WIND)).gusts is None
    assert sized_for(ClosedLoopSettings(backoff=1.0), PROBLEM, plant).gusts == plant.turbulence.scales
    with pytest.raises(ScenarioValueError, match="gusts"):
        ClosedLoopSettings(gusts="moderate")


def test_reference_trajectories_open_only_outside_the_band():
    band = dead_bands(PROBLEM, CONTROLLER_TUNING)["airspeed"]
    times = PROBLEM.solve_times
    inside = reference_trajectories(band, band.low + 1e-3, times, CONTROLLER_TUNING)
    assert tr_init_at(band, band.low + 1e-3, CONTROLLER_TUNING) == 0
    assert np.all(inside[0] == band.low) and np.all(inside[1] == band.high)
    below = band.low - 0.5
    outside = reference_trajectories(band, below, times, CONTROLLER_TUNING)
    assert tr_init_at(band, below, CONTROLLER_TUNING) == CONTROLLER_TUNING.tr_init
    assert below < outside[0, 0, 0] < outside[0, -1, -1] < band.low  # led back from y(0) with TAU
    # TR_OPEN = 0: both ends start at y(0) and close onto the band with TAU
    for side, target in enumerate((band.low, band.high)):
        assert outside[side] == pytest.approx(first_order(below, target, CONTROLLER_TUNING.tau, times,
                                                          CONTROLLER_TUNING.nodes))


def test_the_gekko_model_plans_against_the_backed_off_bands():
    from gekko_tow.optimisation.backends.gekko.runner import new_model
    from gekko_tow.optimisation.backends.gekko.transcription import build

    horizon = _horizon_problem(PROBLEM, HORIZON)
    margins = backoff_margins(horizon, 1.0, MODERATE)
    m = new_model("test_backoff")
    try:
        built = build(m, horizon, CONTROLLER_TUNING, initial_guess(horizon), None, None, margins)
        for name, band in dead_bands(horizon, CONTROLLER_TUNING).items():
            cv = built.cvs[name]
            assert cv.SPLO == pytest.approx(band.low + margins[name])
            assert cv.SPHI == pytest.approx(band.high - margins[name])
    finally:
        shutil.rmtree(m._path, ignore_errors=True)


def test_a_few_casadi_steps_plan_inside_the_backed_off_bands():
    """The compiled controller: k = 0 flies a few steps in moderate gusts and its parameters are
    those of the dead-bands without a back-off; with k = 1 its reference trajectories are the
    bands k·σ inside the true ones."""
    from gekko_tow.optimisation.backends.casadi.transcription import parameters

    problem = TrackingProblem(SYSTEM, PATH, WIND, 4.0)
    start = flight_start(problem, Plant(SYSTEM.with_links(5), WIND), HORIZON, initial="given")
    plant = Plant.in_turbulence(SYSTEM, WIND, "moderate", seed=1)
    base = ClosedLoopSettings(horizon=HORIZON, backoff=0.0)
    zero = fly_closed_loop(problem, plant, tuning=CASADI, settings=base, start=start)
    assert zero.stopped is None and len(zero.steps) == 2 and not zero.steps["fallback"].any()

    horizon = _horizon_problem(problem, HORIZON)
    guess = _guess_slice(start.guess, len(horizon.solve_times))
    settings = dataclasses.replace(base, backoff=1.0, gusts=MODERATE)
    with controller_for(horizon, CASADI, settings, guess) as controller:
        nlp, margins = controller.nlp, backoff_margins(horizon, 1.0, MODERATE)
        assert controller.backoff == margins and controller.first.status == "Optimal Solution Found"
        bands = dead_bands(horizon, CASADI, margins)
        y0 = np.array([(b.low + b.high) / 2 for b in bands.values()])
        lows, highs = np.split(np.asarray(nlp.unpack("p", parameters(nlp, horizon, CASADI, y0=y0, backoff=margins),
                                                     "R")), 2)
        for row, (name, band) in enumerate(bands.items()):
            assert np.allclose(lows[row], band.low) and np.allclose(highs[row], band.high)
            true = dead_bands(horizon, CASADI)[name]
            assert band.low - true.low == pytest.approx(margins[name]) and margins[name] > 0
        without = parameters(nlp, horizon, CASADI, y0=y0)
        assert np.array_equal(without, parameters(nlp, horizon, CASADI, y0=y0,
                                                  backoff=backoff_margins(horizon, 0.0, MODERATE)))


@pytest.mark.parametrize("argv, message", [
    (["--backoff", "-1"], "--backoff: '-1' must be in [0, 5]"),
    (["--backoff", "3"], "--backoff = 3.0 is too large: it leaves the airspeed band [10, 20] less than 10 %"),
])
def test_fly_refuses_a_bad_backoff_in_one_line_before_any_work(argv, message, capsys, tmp_path):
    from gekko_tow.interface import cli

    assert cli.main(["fly", "sec5a_wind5_given", *argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert list(tmp_path.iterdir()) == []
