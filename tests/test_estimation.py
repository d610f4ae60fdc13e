"""Sensors and the moving-horizon estimator (GEKKO IMODE 5, and the same problem compiled by
CasADi, cross-checked against it), alone and in the closed loop.

The estimator tests fly a 2-link plant (no turbulence) with the drogue's C_D 1.3 times the
nominal one and a wind the estimator is not told, read it with noise-free sensors, and feed the
readings to estimators with a short window: the readings are made once (the plant only), the
solves are the tests'.
"""
import dataclasses
import os

import numpy as np
import pandas as pd
import pytest
from gekko_tow.studies.estimation import circle_start, fly_readings

import gekko_tow as gt
from gekko_tow.errors import ScenarioValueError
from gekko_tow.optimisation.estimation import (
    EstimatorSettings,
    MovingHorizonEstimator,
    Prior,
    estimator_for,
    measurement_for,
)
from gekko_tow.simulation.sensors import Sensors, SensorSettings

WIND = (1.0, 4.0, 0.0)
SCALE = 1.3
WINDOW = 4
QUIET = SensorSettings(position_noise=0.0, velocity_noise=0.0, air_velocity_noise=0.0, acceleration_noise=0.0,
                       tension_noise=0.0)


@pytest.fixture(scope="module")
def system():
    return gt.load_system("flight_test").with_links(2)


@pytest.fixture(scope="module")
def plant(system):
    truth = dataclasses.replace(system, drogue=dataclasses.replace(
        system.drogue, drag_coefficient=SCALE * system.drogue.drag_coefficient))
    return gt.Plant.in_turbulence(truth, WIND, None, links=2)


@pytest.fixture(scope="module")
def flight(plant):
    return fly_readings(plant, Sensors(plant, QUIET), 2.0 * (WINDOW + 4))


# -- sensors ------------------------------------------------------------------------------------
def test_sensors_without_noise_read_the_truth(plant):
    state, _ = circle_start(plant)
    r = Sensors(plant, QUIET).step(state)
    assert np.array_equal(r.mothership_position, state.mothership_position)
    assert np.allclose(r.air_velocity, plant.air_velocity(state))
    assert np.allclose(r.wind_triangle, WIND)
    assert np.array_equal(r.drogue_position, state.cable.positions[-1])
    assert r.tension > 0 and r.glitched == ()


def test_sensor_noise_is_seeded_and_of_its_sigma(plant):
    state, _ = circle_start(plant)
    settings = SensorSettings(position_noise=0.5, seed=7)
    first = [Sensors(plant, settings).step(state) for _ in range(2)]
    assert np.array_equal(first[0].mothership_position, first[1].mothership_position)
    sensors = Sensors(plant, settings)
    errors = np.array([sensors.step(state).mothership_position - state.mothership_position for _ in range(2000)])
    assert 0.45 < errors.std() < 0.55 and abs(errors.mean()) < 0.05


def test_a_glitch_jumps_by_its_size_and_the_noise_stays_the_same(plant):
    state, _ = circle_start(plant)
    clean = Sensors(plant, SensorSettings(seed=3)).step(state)
    glitched = Sensors(plant, SensorSettings(seed=3, outlier_probability=1.0, outlier_size=20.0)).step(state)
    assert glitched.glitched == ("mothership", "drogue")
    assert np.linalg.norm(glitched.mothership_position - clean.mothership_position) == pytest.approx(20.0)
    assert np.array_equal(glitched.mothership_velocity, clean.mothership_velocity)


def test_sensor_settings_refuse_bad_values_in_one_line():
    with pytest.raises(ScenarioValueError, match=r"SensorSettings.outlier_probability = 1.5 .*\[0, 1\]"):
        SensorSettings(outlier_probability=1.5)
    with pytest.raises(ScenarioValueError, match="EstimatorSettings.estimate"):
        EstimatorSettings(estimate=("wind", "mass"))
    with pytest.raises(ScenarioValueError, match="EstimatorSettings.window_steps"):
        EstimatorSettings(window_steps=1)
    with pytest.raises(ScenarioValueError, match=r"EstimatorSettings.wmodel = 0.5 .*backend='casadi'"):
        EstimatorSettings(backend="casadi", wmodel=0.5)


# -- the estimator ------------------------------------------------------------------------------
def _run(system, readings, prior=Prior(), **changes):
    changes.setdefault("time_budget", 300.0)  # what is tested is the fit, not this (shared) machine's speed
    settings = EstimatorSettings(window_steps=WINDOW, **changes)
    with estimator_for(system, settings=settings, prior=prior) as estimator:
        estimates = [estimator.step(r) for r in readings]
        folder = getattr(estimator, "m", None) and estimator.m._path  # GEKKO's run folder; CasADi has none
    assert not folder or not os.path.exists(folder)  # close() removed the run folder
    return estimates


BACKENDS = [pytest.param("gekko", marks=pytest.mark.slow), "casadi"]


@pytest.fixture(scope="module")
def noise_free_estimates(system, flight):
    """Each back end's estimates of the noise-free flight (no dead-band to leave the optimum flat)."""
    kept = {}

    def of(backend):
        if backend not in kept:
            kept[backend] = _run(system, flight[0], gap_sigmas=0.0, backend=backend)
        return kept[backend]
    return of


@pytest.mark.parametrize("backend", BACKENDS)
def test_mhe_recovers_the_drogue_drag_and_the_wind(system, plant, flight, noise_free_estimates, backend):
    readings, states = flight
    estimates = noise_free_estimates(backend)
    assert [e.ready for e in estimates] == [False] * WINDOW + [True] * (len(readings) - WINDOW)
    last = estimates[-1]
    assert not any(e.fallback for e in estimates)
    assert last.drogue_cd == pytest.approx(plant.system.drogue.drag_coefficient, rel=0.03)
    assert np.linalg.norm(last.wind - WIND) < 0.15
    assert np.linalg.norm(last.cable.positions[-1] - states[-1].cable.positions[-1]) < 1.0
    measured = measurement_for(readings[-1], last)
    assert np.allclose(measured.mothership_position, readings[-1].mothership_position, atol=0.5)


@pytest.mark.slow
def test_the_compiled_estimator_agrees_with_gekko(noise_free_estimates):
    """The same problem on both back ends: the same estimates at every step after the first two
    (measured: C_D within 0.3 %, wind within 0.03 m/s, the drogue within 0.1 m)."""
    pairs = list(zip(noise_free_estimates("gekko"), noise_free_estimates("casadi")))[WINDOW + 2:]
    assert pairs and all(g.ready and c.ready and not g.fallback and not c.fallback for g, c in pairs)
    for g, c in pairs:
        assert c.drogue_cd == pytest.approx(g.drogue_cd, rel=0.01)
        assert np.linalg.norm(c.wind - g.wind) < 0.1
        assert np.linalg.norm(c.cable.positions[-1] - g.cable.positions[-1]) < 0.5


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_failed_solve_returns_the_last_estimate_counted(system, flight, backend):
    readings, _ = flight
    estimates = _run(system, readings[:WINDOW + 2], max_iter=1, backend=backend)
    failed = estimates[WINDOW:]
    assert all(e.fallback and e.status.startswith("failed") for e in failed)
    assert [e.fallbacks for e in failed] == [1, 2]
    prior_cd = system.drogue.drag_coefficient
    assert all(e.drogue_cd == prior_cd and np.array_equal(e.wind, np.zeros(3)) for e in failed)


@pytest.fixture(scope="module")
def truth(plant):
    """A prior at the plant's own wind and C_D: the parameters known."""
    return Prior(wind=WIND, drogue_cd=plant.system.drogue.drag_coefficient)


def _moved(readings, **offsets):
    """``readings`` with the newest one's ``offsets`` (field: NED m) added."""
    last = readings[-1]
    moved = {k: getattr(last, k) + np.asarray(v) for k, v in offsets.items()}
    return [*readings[:-1], dataclasses.replace(last, **moved)]


def _apart(a, b) -> float:
    """How far apart two estimates are: |ΔC_D / C_D| + |Δwind| (m/s)."""
    return abs(a.drogue_cd / b.drogue_cd - 1) + float(np.linalg.norm(a.wind - b.wind))


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_dead_band_ignores_a_reading_moved_inside_it(system, truth, flight, backend):
    """The parameters known (the prior is the truth) and an arrival cost: the drogue's newest
    reading moved 0.4 MEAS_GAP leaves the L1 estimate where it was, 5 MEAS_GAP moves it (measured
    on both back ends: 1e-8, and 0.49-0.51)."""
    readings = flight[0][:WINDOW + 2]
    settings = dict(change_cost=1.0, backend=backend)
    gap = EstimatorSettings().gap_sigmas * EstimatorSettings().position_noise
    base, inside, outside = (_run(system, r, truth, **settings)[-1] for r in (
        readings, *(_moved(readings, drogue_position=(share * gap, 0, 0)) for share in (0.4, 5.0))))
    assert not any(e.fallback for e in (base, inside, outside))
    assert _apart(inside, base) < 1e-4
    assert _apart(outside, base) > 0.1


def test_a_gnss_glitch_moves_the_l1_estimate_less_than_the_l2_one(system, truth, flight):
    """A 20 m glitch in both GNSS positions of the newest reading: the L1 estimate moves less than
    the squared-error one (measured: 0.65 against 1.38).  Compiled only, and without the load
    cell: with its σ of 0.05 N the squared-error solves run past 200 iterations on both back ends
    (GEKKO's also without it), so there is no L2 estimate to compare."""
    readings = [dataclasses.replace(r, tension=None) for r in flight[0][:WINDOW + 2]]
    glitched = _moved(readings, drogue_position=(0, 20.0, 0), mothership_position=(20.0, 0, 0))
    moves = {}
    for ev_type in (1, 2):
        clean, dirty = (_run(system, r, truth, change_cost=1.0, backend="casadi", ev_type=ev_type)[-1]
                        for r in (readings, glitched))
        assert not clean.fallback and not dirty.fallback
        moves[ev_type] = _apart(dirty, clean)
    assert moves[1] < moves[2]


def test_the_study_fails_on_a_fallback_of_the_loops_estimator_only():
    """GEKKO's overruns (a loaded machine's) and the L2 fit's failures are findings the table counts."""
    from gekko_tow.studies.estimation import Estimation, case_row, failures_and_findings

    estimations = [Estimation(1.3, "L1 dead-band", False, "gekko"), Estimation(1.3, "L2", False, "casadi"),
                   Estimation(0.7, "L1 dead-band", True, "casadi"), Estimation(0.7, "L1 dead-band", False, "casadi")]
    frame = pd.DataFrame({"time_s": [0.0, 2.0], "ready": [True, True], "fallback": [False, False],
                          "cd_error_pct": [0.0, 0.0], "wind_error_m_s": [0.0, 0.0], "solve_time_s": [0.1, 0.1],
                          "iterations": [5, 5]})
    table = pd.DataFrame([case_row(e, frame, 0.0) for e in estimations]).assign(fallbacks=[17, 8, 2, 0])
    failures, findings = failures_and_findings(table)
    assert failures == ["C_D x0.7, L1 dead-band, GNSS glitches on casadi: 2 fallback(s)"]
    assert findings == ["C_D x1.3, L1 dead-band on gekko: 17 fallback(s)", "C_D x1.3, L2 on casadi: 8 fallback(s)"]


def test_readings_must_come_one_step_apart(system, flight):
    readings, _ = flight
    with estimator_for(system, settings=EstimatorSettings(window_steps=WINDOW)) as estimator:
        estimator.step(readings[0])
        with pytest.raises(gt.ScenarioError, match="must be one step"):
            estimator.step(readings[2])


# -- in the closed loop ---------------------------------------------------------------------------
def test_the_loop_estimator_counts_a_failed_solve_and_tells_the_last_estimate(system, flight):
    readings, _ = flight
    problem = dataclasses.replace(gt.load_scenario("sec5a_wind5_given").problem, system=system)
    settings = EstimatorSettings(window_steps=WINDOW, max_iter=1)
    with MovingHorizonEstimator(problem, settings, Prior(wind=WIND)) as estimator:
        told = [estimator.step(r) for r in readings[:WINDOW + 2]]
        folder = estimator.mhe.m._path
    assert not os.path.exists(folder)
    assert [t.parameters["fallback"] for t in told] == [0.0] * WINDOW + [1.0, 1.0] and estimator.fallbacks == 2
    for t, r in zip(told, readings):  # no estimate yet: the readings, the cable quasi-static, the prior's wind
        assert np.array_equal(t.measurement.mothership_position, r.mothership_position)
        assert np.array_equal(t.wind, WIND) and t.measurement.cable.positions.shape == (2, 3)
    with pytest.raises(ScenarioValueError, match="EstimatorSettings.step = 1.0 .*control step, 2 s"):
        MovingHorizonEstimator(problem, EstimatorSettings(step=1.0))


@pytest.mark.slow
def test_after_a_failed_solve_the_loop_is_told_the_state_as_read_and_the_last_wind(system, flight, monkeypatch):
    """Not the last solved step's state, which is a step (28 m at 14 m/s) or more behind."""
    from gekko_tow.errors import SolveError

    readings, _ = flight
    problem = dataclasses.replace(gt.load_scenario("sec5a_wind5_given").problem, system=system)
    settings = EstimatorSettings(window_steps=WINDOW, time_budget=300.0)
    with MovingHorizonEstimator(problem, settings, Prior()) as estimator:
        told = [estimator.step(r) for r in readings[:WINDOW + 1]]

        def fail():
            raise SolveError("forced", 0)
        monkeypatch.setattr(estimator.mhe, "_solve", fail)
        after = estimator.step(readings[WINDOW + 1])
    solved = told[-1]
    assert solved.parameters["fallback"] == 0.0 and after.parameters["fallback"] == 1.0
    assert np.array_equal(after.measurement.mothership_position, readings[WINDOW + 1].mothership_position)
    assert np.array_equal(after.wind, solved.wind) and not np.array_equal(after.wind, np.zeros(3))
    assert after.parameters["drogue_cd"] == solved.parameters["drogue_cd"]


@pytest.mark.slow
def test_fly_with_the_mhe_end_to_end(monkeypatch, capsys, tmp_path):
    from gekko_tow.interface import cli

    monkeypatch.setattr(cli, "_mhe_settings", lambda problem, backend: EstimatorSettings(
        step=problem.step, window_steps=2, backend=backend))
    out = tmp_path / "out"
    code = cli.main(["fly", "sec5a_wind5_given", "--backend", "casadi", "--duration", "6", "--horizon", "4",
                     "--plant-links", "2", "--no-open-loop", "--turbulence", "light", "--estimator", "mhe",
                     "--out", str(out)])
    printed = capsys.readouterr().out
    assert code in (0, 1), printed  # the flight's limits are not what is tested
    assert "closed_loop: RMS error" in printed and "real-time factor median" in printed
    assert "estimator: final C_D error" in printed and "wind error" in printed
    assert "the MHE's state, wind and drag (casadi," in printed  # the estimator on the controller's back end
    steps = gt.FlightResult.load(out / "sec5a_wind5_given_fly_closed_loop").steps
    assert {"estimate_drogue_cd", "estimate_wind_n_m_s", "estimate_fallback"} <= set(steps.columns)
    assert len(steps) == 3 and np.isfinite(steps["estimate_drogue_cd"]).all()  # the third step's solve ran
    assert not [p for p in out.parent.iterdir() if p.name != "out"]  # nothing else left beside the output
