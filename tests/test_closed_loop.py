"""Receding-horizon MPC on the real solver: a few steps through a known gust, forced fallbacks,
and a plant that breaks mid-flight."""
import numpy as np
import pandas as pd
import pytest

from gekko_tow.errors import ScenarioError
from gekko_tow.model.paths import ConstantGroundSpeedCircle
from gekko_tow.model.system import load_system
from gekko_tow.optimisation.closed_loop import (
    ClosedLoopSettings,
    Flight,
    Measurement,
    StepRecord,
    _guess_slice,
    _horizon_problem,
    controller_for,
    flight_start,
    fly_closed_loop,
    plant_bands,
)
from gekko_tow.optimisation.problem import MPCTuning, TrackingProblem
from gekko_tow.simulation.equilibrium import quasi_static_cable
from gekko_tow.simulation.plant import Plant
from gekko_tow.simulation.turbulence import DiscreteGust, DrydenScales, DrydenTurbulence

SYSTEM = load_system("flight_test")
WIND = (0.0, 5.0, 0.0)
PATH = ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)
STEPS = 3
PROBLEM = TrackingProblem(SYSTEM, PATH, WIND, 2.0 * STEPS)
HORIZON = 12.0  # short, to keep the test cheap; the study uses 30 s


def _gust_at_mothership(start) -> DiscreteGust:
    """A 3 m/s updraft whose front reaches the mothership 1 s into the flight."""
    pm = start.plant_state.mothership_position
    v = start.plant_state.mothership_velocity - np.array(WIND)  # the front drifts with the air
    direction = v / np.linalg.norm(v)
    return DiscreteGust((0.0, 0.0, -3.0), 25.0, tuple(direction), tuple(pm + 1.0 * v), WIND)


@pytest.fixture(scope="module")
def start():
    return flight_start(PROBLEM, Plant(SYSTEM.with_links(5), WIND), HORIZON, initial="given")  # cheap: no open loop


@pytest.mark.slow
def test_a_few_steps_through_a_known_gust(start):
    gust = _gust_at_mothership(start)
    plant = Plant(SYSTEM.with_links(5), WIND, gust)
    seen = []
    result = fly_closed_loop(PROBLEM, plant, settings=ClosedLoopSettings(horizon=HORIZON, wind="estimate"),
                             start=start, progress=seen.append)
    steps, flight = result.steps, result.flight
    assert [r.time_s for r in seen] == [0.0, 2.0, 4.0] and len(steps) == STEPS
    assert result.stopped is None and not steps["fallback"].any()
    assert steps["status"].str.contains("Optimal|Acceptable").all()
    assert (steps["iterations"] > 0).all()
    # The applied command is continuous from step to step (DMAX-limited first move from u[0]).
    ends = steps[["command_end_n_m_s2", "command_end_e_m_s2", "command_end_d_m_s2"]].to_numpy()
    starts = steps[["command_start_n_m_s2", "command_start_e_m_s2", "command_start_d_m_s2"]].to_numpy()
    assert starts[1:] == pytest.approx(ends[:-1], abs=1e-6)
    # 0.1 s grid over the whole flight, the gust flown through at the mothership.
    assert flight["time_s"].to_numpy() == pytest.approx(np.arange(0, 6.01, 0.1))
    assert flight["wind_d_m_s"].min() < -2.0 and np.isfinite(flight["tracking_error_m"]).all()
    # The estimated wind (ground minus air velocity, low-passed) followed the updraft at the mothership.
    assert steps["model_wind_d_m_s"].iloc[0] == 0.0 and steps["model_wind_d_m_s"].iloc[-1] < -0.2
    summary = result.summary()
    assert summary["fallbacks"] == 0 and summary["real_time_factor_median"] > 0
    assert set(plant_bands(PROBLEM, plant)) == {"airspeed", "flight_path_angle", "heading_rate"}


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["air_data", "true"])
def test_the_controllers_wind_at_the_mothership_and_the_drogue(start, mode):
    """air_data: the low-passed wind at each end, as the plant's air data read it; true: the
    plant's wind at t_k.  (A budget no re-solve meets keeps this cheap: the wind is still set.)"""
    field = DrydenTurbulence(DrydenScales.low_altitude(100.0, "moderate"), WIND, seed=3)
    plant = Plant(SYSTEM.with_links(5), WIND, field)
    settings = ClosedLoopSettings(horizon=HORIZON, wind=mode, wind_filter=1.0, time_budget=0.01)
    result = fly_closed_loop(PROBLEM, plant, settings=settings, start=start)
    flight, steps = result.flight, result.steps
    truth = {end: flight[[f"{prefix}_{c}_m_s" for c in "ned"]].to_numpy()
             for end, prefix in (("mothership", "wind"), ("drogue", "drogue_wind"))}
    assert np.abs(truth["mothership"] - truth["drogue"]).max() > 0.3  # the two ends see different gusts
    rows = [int(round(t / 0.1)) for t in steps["time_s"].iloc[1:]]
    for end, prefix in (("mothership", "model_wind"), ("drogue", "model_drogue_wind")):
        used = steps[[f"{prefix}_{c}_m_s" for c in "ned"]].to_numpy()[1:]
        if mode == "true":
            expected = truth[end][rows]
        else:  # the first-order low-pass, implicit Euler per 0.1 s sample, from the mean wind
            alpha, estimate, expected = 0.1 / 1.1, np.array(WIND), []
            for k, w in enumerate(truth[end][1:], start=1):
                estimate = estimate + alpha * (w - estimate)
                if k in rows:
                    expected.append(estimate)
        assert used == pytest.approx(np.array(expected), abs=1e-9)


@pytest.mark.slow
def test_the_gust_forecast_decays_over_the_horizon(start):
    """gust_memory = T: the model's wind is mean + g·d(τ) with T ḋ = -d, d(0) = 1, re-started at
    every t_k; the mothership's predicted ground track moves with that wind."""
    settings = ClosedLoopSettings(horizon=HORIZON, wind="true", gust_memory=4.0)
    horizon = _horizon_problem(PROBLEM, HORIZON)
    plant = Plant(SYSTEM.with_links(5), WIND)
    with controller_for(horizon, MPCTuning(), settings, _guess_slice(start.guess, 7)) as controller:
        state, _ = plant.step(start.plant_state, *controller.command(0), 2.0)
        gust = np.array([0.0, 2.0, -1.0])
        record = controller.update(1, Measurement.of(plant, state, 2), np.array(WIND) + gust)
        assert not record.fallback
        times = horizon.solve_times
        decay = np.array(list(controller.decay.value))
        assert decay == pytest.approx(np.exp(-times / 4.0), abs=1e-4)
        ms = controller.built.mothership
        ground, air, accel = (np.array([list(x.value) for x in xs]).T
                              for xs in (ms.position, ms.air_velocity, ms.acceleration))
        # ṗ = v_a + w + g·d(τ), v̇_a = a_m linear per step: v_a is quadratic, so the corrected
        # trapezoid rule integrates it exactly; the gust part integrates to g·T(1 - e^(-t/T)).
        h = np.diff(times)[:, None]
        steps = h * (air[1:] + air[:-1]) / 2 + h ** 2 * (accel[:-1] - accel[1:]) / 12
        flown = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        expected = ground[0] + flown + np.outer(times, WIND) + np.outer(4.0 * (1 - np.exp(-times / 4.0)), gust)
        assert ground == pytest.approx(expected, abs=0.02)  # the gust alone moves it 7.6 m over the horizon


@pytest.mark.slow
def test_failed_solves_fly_the_previous_plan_shifted(start):
    """A time budget no solve can meet: every re-solve is killed, the first plan is flown on."""
    plant = Plant(SYSTEM.with_links(5), WIND)
    result = fly_closed_loop(PROBLEM, plant, settings=ClosedLoopSettings(horizon=HORIZON, time_budget=0.01),
                             start=start)
    steps = result.steps
    assert steps["fallback"].tolist() == [False, True, True]
    assert steps["status"].iloc[1].startswith("failed")
    assert result.summary()["fallbacks"] == 2 and result.stopped is None
    starts = steps[["command_start_n_m_s2", "command_start_e_m_s2", "command_start_d_m_s2"]].to_numpy()
    ends = steps[["command_end_n_m_s2", "command_end_e_m_s2", "command_end_d_m_s2"]].to_numpy()
    assert starts[1:] == pytest.approx(ends[:-1], abs=1e-9)  # the one plan, segment after segment
    assert len(result.flight) == 61


def test_a_plant_that_breaks_stops_the_flight_and_keeps_it():
    plant = Plant(SYSTEM.with_links(5), WIND, max_strain=0.03)
    pm, vg = np.array([0.0, 0.0, -150.0]), np.array([14.0, 5.0, 0.0])
    state = plant.start(0.0, pm, vg, np.zeros(3), quasi_static_cable(plant.system, plant.model, pm, vg, WIND))

    flight = Flight(plant, state, PATH, 2.0)
    for k in range(3):  # no solver: a command that overstretches the cable in the second step
        a = np.zeros(3) if k == 0 else np.array([60.0, 0.0, 0.0])
        if not flight.fly(StepRecord(flight.state.time, np.nan, None, "test", False, np.nan, a, a)):
            break
    assert k == 1
    with pytest.raises(ScenarioError, match="the flight is over"):
        flight.fly(StepRecord(flight.state.time, np.nan, None, "test", False, np.nan, a, a))
    result = flight.result("test", plant_bands(PROBLEM, plant))
    assert result.stopped is not None and "strained" in result.stopped
    assert 2.0 < result.flight["time_s"].iloc[-1] < 4.0
    assert result.summary()["flown_s"] == pytest.approx(result.flight["time_s"].iloc[-1])


@pytest.mark.parametrize("kwargs, field", [
    (dict(wind="guess"), "wind"), (dict(horizon=0.0), "horizon"), (dict(feedback=2.0), "feedback"),
    (dict(max_iter=0), "max_iter"), (dict(time_budget=float("nan")), "time_budget"), (dict(adapt=1), "adapt"),
])
def test_bad_settings_are_rejected(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        ClosedLoopSettings(**kwargs)


def test_horizon_must_be_whole_steps():
    plant = Plant(SYSTEM.with_links(5), WIND)
    with pytest.raises(ScenarioError, match="horizon"):
        fly_closed_loop(PROBLEM, plant, settings=ClosedLoopSettings(horizon=13.0))  # before any solve


def test_time_outside_counts_samples_beyond_the_tolerance_of_any_band():
    from gekko_tow.model.system import Band
    from gekko_tow.optimisation.closed_loop import FlightResult

    frame = pd.DataFrame({"time_s": np.arange(10) * 0.1,
                          "airspeed_m_s": [15, 15, 20.05, 20.2, 15, 15, 9.5, 15, 15, 15],
                          "heading_rate_rad_s": [0, 0, 0, 0, 0, 0.5, 0, 0, 0, 0]})
    bands = {"airspeed": Band(10.0, 20.0), "heading_rate": Band(-0.35, 0.35)}
    result = FlightResult("test", frame, pd.DataFrame(), bands, 2.0)
    # 20.05 is within 1 % of the width (0.1 m/s); 20.2, 0.5 rad/s and 9.5 are not
    assert result.time_outside_pct() == pytest.approx(30.0)
    assert result.excursions_pct()["airspeed"] == pytest.approx(5.0)


@pytest.mark.slow
def test_a_few_steps_on_the_compiled_back_end(start):
    """The CasADi controller flies the same loop: every re-solve optimal and warm-started (few
    iterations), the command continuous, the gust's wind estimate fed to its model."""
    import dataclasses

    from gekko_tow.optimisation.closed_loop import CONTROLLER_TUNING

    gust = _gust_at_mothership(start)
    plant = Plant(SYSTEM.with_links(5), WIND, gust)
    tuning = dataclasses.replace(CONTROLLER_TUNING, backend="casadi")
    settings = ClosedLoopSettings(horizon=HORIZON, wind="estimate")
    result = fly_closed_loop(PROBLEM, plant, tuning=tuning, settings=settings, start=start)
    steps = result.steps
    assert result.stopped is None and not steps["fallback"].any() and len(steps) == STEPS
    assert steps["status"].eq("Optimal Solution Found").all()
    assert (steps["iterations"].iloc[1:] < steps["iterations"].iloc[0]).all()  # the shifted plan warm-starts
    ends = steps[["command_end_n_m_s2", "command_end_e_m_s2", "command_end_d_m_s2"]].to_numpy()
    starts = steps[["command_start_n_m_s2", "command_start_e_m_s2", "command_start_d_m_s2"]].to_numpy()
    assert starts[1:] == pytest.approx(ends[:-1], abs=1e-6)
    assert steps["model_wind_d_m_s"].iloc[-1] < -0.2
    assert np.isfinite(result.flight["tracking_error_m"]).all() and result.summary()["fallbacks"] == 0


def test_the_loop_from_its_parts_is_fly_closed_loop():
    """The documented loop — sensors, estimator, controller, plant, each a step — flies the same flight
    as fly_closed_loop, to the bit; an estimator's parameters go into the step table."""
    import dataclasses

    import gekko_tow as gt
    from gekko_tow.optimisation.closed_loop import CONTROLLER_TUNING
    from gekko_tow.optimisation.margins import sized_for

    problem = TrackingProblem(SYSTEM, PATH, WIND, 6.0, p_m0=(-67.0, 55.0, -157.0), v_m0=(-9.4, -7.3, 2.0))
    field = DrydenTurbulence(DrydenScales.low_altitude(100.0, "moderate"), WIND, seed=1)
    plant = Plant(SYSTEM.with_links(2), WIND, field)
    tuning = dataclasses.replace(CONTROLLER_TUNING, backend="casadi")
    settings = ClosedLoopSettings(horizon=4.0)  # the default wind: the mothership's estimate, 5 s low-pass
    start = flight_start(problem, plant, settings.horizon, initial="given")
    whole = fly_closed_loop(problem, plant, tuning=tuning, settings=settings, start=start)

    class Labelled:  # any object with step(readings, flown) -> Estimate plugs in
        label = "labelled"

        def __init__(self):
            self.inner = gt.WindEstimator(settings, problem, plant)

        def step(self, readings, flown):
            return dataclasses.replace(self.inner.step(readings, flown), parameters={"drogue_cd": 0.42})

    settings = sized_for(settings, problem, plant)  # the back-off's σ, as fly_closed_loop sizes it
    sensors, estimator = gt.ExactSensors(plant, problem.system.cable.links), Labelled()
    flight = gt.Flight(plant, start.plant_state, problem.path, problem.step)
    with start.controller(problem, tuning, settings) as controller:
        for k in range(3):
            estimate = estimator.step(sensors.step(flight.state), flight.flown)
            record = controller.step(k, estimate.measurement, estimate.wind, estimate.parameters)
            if not flight.fly(record, estimate):
                break
    parts = flight.result("closed loop", gt.plant_bands(problem, plant))
    pd.testing.assert_frame_equal(parts.flight, whole.flight, check_exact=True)
    timing = ["solve_time_s", "solver_time_s"]
    pd.testing.assert_frame_equal(parts.steps.drop(columns=[*timing, "estimate_drogue_cd"]),
                                  whole.steps.drop(columns=timing), check_exact=True)
    assert parts.steps["estimate_drogue_cd"].tolist() == [0.42] * 3
    assert whole.steps["model_wind_d_m_s"].iloc[-1] != WIND[2] and whole.info["wind_model"] == "estimate"
    flown = fly_closed_loop(problem, plant, tuning=tuning, settings=settings, start=start, estimator=Labelled())
    assert flown.info["wind_model"] == "labelled" and "estimate_drogue_cd" in flown.steps


@pytest.mark.parametrize("backend", ["casadi", "gekko"])
def test_an_adapting_controller_plans_with_the_estimated_drag(backend):
    """With ``adapt`` the controller's model takes the estimate's drogue C_D: from one measured state
    its re-solve predicts the drogue a controller built for that C_D predicts, not the one a
    controller with the system's C_D does.  (Not to the centimetre: each flies on from its own first
    plan's a_m, which the DMAX-limited first move keeps.)"""
    import dataclasses

    from gekko_tow.optimisation.closed_loop import CONTROLLER_TUNING

    problem = TrackingProblem(SYSTEM, PATH, WIND, 4.0, p_m0=(-67.0, 55.0, -157.0), v_m0=(-9.4, -7.3, 2.0))
    cd = 1.3 * SYSTEM.drogue.drag_coefficient
    draggy = dataclasses.replace(problem, system=dataclasses.replace(
        SYSTEM, drogue=dataclasses.replace(SYSTEM.drogue, drag_coefficient=cd)))
    plant = Plant(SYSTEM.with_links(2), WIND)
    tuning = dataclasses.replace(CONTROLLER_TUNING, backend=backend)
    start = flight_start(problem, plant, 4.0, initial="given")
    measurement = Measurement.of(plant, start.plant_state, 2)
    drogue = {}
    for name, horizon, adapt in (("adapted", problem, True), ("built for it", draggy, False),
                                 ("nominal", problem, False)):
        with start.controller(horizon, tuning, ClosedLoopSettings(horizon=4.0, adapt=adapt)) as controller:
            controller.step(1, measurement, None, {"drogue_cd": cd})
            drogue[name] = controller.planned_drogue(3)  # at the horizon's end
    apart = np.linalg.norm(drogue["nominal"] - drogue["built for it"])
    assert apart > 1.0  # 30 % more drag trails the drogue metres further
    assert np.linalg.norm(drogue["adapted"] - drogue["built for it"]) < 0.25 * apart


def test_the_wind_estimator_low_passes_what_was_flown():
    """WindEstimator: the mean wind until a step is flown, then the implicit-Euler low-pass of the
    winds read at the mothership and the drogue, blended along the cable for air_data."""
    import gekko_tow as gt

    plant = Plant(SYSTEM.with_links(5), WIND)
    state = plant.start(0.0, [0.0, 0.0, -150.0], [14.0, 5.0, 0.0], np.zeros(3),
                        quasi_static_cable(plant.system, plant.model, np.array([0.0, 0.0, -150.0]),
                                           np.array([14.0, 5.0, 0.0]), WIND))
    measurement = gt.ExactSensors(plant, 2).step(state)
    flown = pd.DataFrame({f"{end}_{c}_m_s": [0.0, 1.0, 2.0] for end in ("wind", "drogue_wind") for c in "ned"})
    flown[["drogue_wind_n_m_s", "drogue_wind_e_m_s", "drogue_wind_d_m_s"]] = 0.0
    alpha = 0.1 / (2.0 + 0.1)
    expected = np.array(WIND, float)
    for w in (1.0, 2.0):  # the first row is the step's start, read at the end of the step before
        expected = expected + alpha * (w - expected)
    for mode in ("mean", "estimate", "air_data"):
        estimator = gt.WindEstimator(ClosedLoopSettings(wind=mode, wind_filter=2.0), PROBLEM, plant)
        first = estimator.step(measurement, None)
        assert first.measurement is measurement and not first.parameters
        if mode != "mean":
            assert np.array_equal(np.broadcast_to(first.wind, (3, 3)), np.tile(WIND, (3, 1)))
        wind = estimator.step(measurement, flown).wind
        if mode == "mean":
            assert wind is None and first.wind is None
        elif mode == "estimate":
            assert wind == pytest.approx(expected, abs=1e-12)
        else:
            drogue = np.array(WIND, float) * (1 - alpha) ** 2
            assert wind == pytest.approx(np.array([expected, (expected + drogue) / 2, drogue]), abs=1e-12)
    with pytest.raises(ScenarioError, match="WindEstimator.plant = None is not a Plant"):
        gt.WindEstimator(ClosedLoopSettings(), PROBLEM, None)


def test_every_excursion_is_told_how_far_how_long_when_and_where():
    """limit_excursions: per band the worst excess (unit and % of the width) with its time and the
    mothership's position, the time outside beyond the 1 % tolerance in spells (first, longest);
    the ground per lowest joint; tension and the ground are the hard limits."""
    from gekko_tow.model.system import Band
    from gekko_tow.simulation.excursions import excursion_lines, is_hard, limit_excursions

    t = np.arange(12) * 0.1
    frame = pd.DataFrame({"time_s": t,
                          "airspeed_m_s": [15, 20.05, 20.5, 15, 9.0, 8.0, 7.5, 15, 15, 15, 15, 15],
                          "tension1_N": [5.0] * 12})
    for body, down in (("mothership", -100.0), ("joint1", -50.0)):
        for axis, value in zip("ned", (3.0 * np.arange(12), np.full(12, 7.0), np.full(12, down))):
            frame[f"{body}_{axis}_m"] = value
    frame.loc[[9, 10], "joint1_d_m"] = [0.4, 0.2]
    table = limit_excursions(frame, {"airspeed": Band(10.0, 20.0), "tension1": Band(0.0, 10.0)}).set_index("limit")
    air = table.loc["airspeed"]
    assert air["worst_excess"] == pytest.approx(2.5) and air["worst_pct"] == pytest.approx(25.0)
    assert (air["worst_time_s"], air["worst_n_m"], air["worst_e_m"], air["worst_altitude_m"]) == \
        pytest.approx((0.6, 18.0, 7.0, 100.0))
    # 20.05 is within 1 % of the width: outside at 0.2 s, then 0.4-0.6 s
    assert air["intervals"] == 2 and air["time_outside_s"] == pytest.approx(0.4)
    assert (air["first_start_s"], air["first_end_s"]) == pytest.approx((0.2, 0.2))
    assert (air["longest_start_s"], air["longest_end_s"]) == pytest.approx((0.4, 0.6))
    assert air["broken"] and not air["hard"]
    assert not table.loc["tension1", "broken"] and table.loc["tension1", "hard"]
    ground = table.loc["ground"]
    assert ground["hard"] and ground["broken"] and ground["worst_excess"] == pytest.approx(0.4)
    assert (ground["worst_time_s"], ground["worst_n_m"], ground["worst_altitude_m"]) == pytest.approx((0.9, 27.0, -0.4))
    assert is_hard("tension12") and is_hard("ground") and not is_hard("heading_rate")
    lines = excursion_lines(table.reset_index())
    assert len(lines) == 2 and lines[0].startswith("airspeed: worst 2.5 m/s (25.0 % of its band) outside at t = 0.6 s")
    assert "2 spells, first 0.2-0.2 s, longest 0.4-0.6 s" in lines[0] and lines[1].startswith("ground (hard): ")
