"""Offset-free tracking: the drogue bias's integral action in the path frame, its guards and its setting."""
import numpy as np
import pytest

from gekko_tow.errors import ScenarioValueError
from gekko_tow.model.paths import ConstantGroundSpeedCircle, sample
from gekko_tow.optimisation.control import ClosedLoopSettings
from gekko_tow.optimisation.offset import MAX_BIAS, DrogueBias, path_frame

PATH = ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)
STEP = 2.0


def test_the_path_frame_is_along_right_and_down():
    t = np.linspace(0.0, PATH.period, 7)
    frames = path_frame(PATH, t)
    velocity = PATH.velocity(t)
    for frame, v in zip(frames, velocity.T):
        assert frame.T @ frame == pytest.approx(np.eye(3), abs=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0)
        assert frame[:, 0] == pytest.approx(v / np.linalg.norm(v))  # the circle is level
        assert frame[:, 2] == pytest.approx([0.0, 0.0, 1.0])
    # the orbit turns one way: the right of the track is always the same side of the circle
    centre = sample(PATH, t).mean(axis=1)
    inward = [np.dot(f[:, 1], centre - p) for f, p in zip(frames, sample(PATH, t).T)]
    assert np.all(np.sign(inward) == np.sign(inward[0]))


def _fly_synthetic(bias: DrogueBias, true_bias: np.ndarray, steps: int, missed: float = 0.0) -> list:
    """A plant whose drogue is the model's plus ``true_bias`` in the path frame; the model's plan
    puts its drogue on its aim (the path shifted by −R d) but for ``missed`` m along-track, what
    the limits might cost the plan itself.  Each plan's prediction is noted n steps ahead."""
    history = []
    for k in range(1, steps + 1):
        t = k * STEP
        ahead = k + bias.prediction_steps - 1
        frame = path_frame(PATH, [ahead * STEP])[0]
        aim = sample(PATH, [ahead * STEP])[:, 0] + bias.target_shift(bias.value, [ahead * STEP])[:, 0]
        bias.expect(ahead, aim + frame @ [missed, 0.0, 0.0])
        if k in bias.expected:  # the plant flies what that plan predicted, plus the bias
            drogue = bias.expected[k] + path_frame(PATH, [t])[0] @ true_bias
            bias.keep(bias.proposed(k, t, drogue))
        history.append(bias.value.copy())
    return history


@pytest.mark.parametrize("missed", [0.0, 5.0])
def test_the_bias_converges_on_a_constant_error_in_the_path_frame(missed):
    """d → b geometrically, (1 − Δ/T_d) a step once the first prediction is old enough, whatever
    the orbit's phase and whatever the plan itself misses."""
    true_bias = np.array([1.5, -2.0, 0.7])  # m: behind/ahead, left, below, the same all round the orbit
    offset_time = 10.0
    bias = DrogueBias(PATH, STEP, offset_time)
    assert bias.prediction_steps == 3  # 6 s of 2 s steps
    history = _fly_synthetic(bias, true_bias, 40, missed)
    gap = np.array([np.linalg.norm(true_bias - d) for d in history])
    assert gap[:2] == pytest.approx([np.linalg.norm(true_bias)] * 2)  # held until a 3-step-old prediction exists
    assert gap[2:] == pytest.approx(np.linalg.norm(true_bias) * (1 - STEP / offset_time) ** np.arange(1, 39), rel=1e-9)
    assert gap[-1] < 1e-3


def test_the_bias_is_held_off_on_a_bad_measurement_and_clipped():
    here = sample(PATH, [4.0])[:, 0]
    off = DrogueBias(PATH, STEP, None)
    off.expect(2, here)
    assert off.proposed(2, 4.0, here + 1e3) == pytest.approx(np.zeros(3))
    bias = DrogueBias(PATH, STEP, 4.0)
    bias.keep(np.array([1.0, 2.0, 3.0]))
    assert bias.proposed(2, 4.0, here) == pytest.approx([1.0, 2.0, 3.0])  # no prediction noted for step 2
    bias.expect(2, here)
    assert bias.proposed(2, 4.0, np.array([np.nan, 0.0, 0.0])) == pytest.approx([1.0, 2.0, 3.0])
    bias.expect(2, here)
    far = here + path_frame(PATH, [4.0])[0] @ np.array([1e4, 0.0, 0.0])
    assert bias.proposed(2, 4.0, far)[0] == MAX_BIAS


@pytest.mark.parametrize("value, words", [
    (0.5, "ClosedLoopSettings.offset_time = 0.5 s is out of range: must be in [1, 3600] s"),
    ("fast", "ClosedLoopSettings.offset_time = 'fast' is not a number"),
    (float("inf"), "ClosedLoopSettings.offset_time = inf s is out of range: must be finite and in [1, 3600] s"),
])
def test_a_bad_offset_time_is_one_line(value, words):
    with pytest.raises(ScenarioValueError) as err:
        ClosedLoopSettings(offset_time=value)
    assert str(err.value) == words


def test_an_offset_time_shorter_than_two_steps_is_refused_before_any_work():
    with pytest.raises(ScenarioValueError) as err:
        ClosedLoopSettings(offset_time=3.0).check_step(STEP)
    assert str(err.value) == ("ClosedLoopSettings.offset_time = 3.0 s is out of range: must be >= 2 control steps "
                              "(4 s) and <= 3600 s")
    ClosedLoopSettings(offset_time=4.0).check_step(STEP)


@pytest.mark.slow
def test_offset_free_tracking_removes_a_steady_error_in_a_short_calm_flight():
    """The closed loop on the compiled back end, calm air, no wind (no limit holds the plan off the
    path), a plant whose drogue has 1.5 times the model's drag: the drogue trails steadily off
    its path (about 6 m) without offset-free tracking and within 1 m with it, d recorded per step."""
    import dataclasses

    from gekko_tow.model.system import load_system
    from gekko_tow.optimisation.closed_loop import CONTROLLER_TUNING, flight_start, fly_closed_loop
    from gekko_tow.optimisation.offset import bias_columns
    from gekko_tow.optimisation.problem import TrackingProblem
    from gekko_tow.simulation.plant import Plant

    system = load_system("flight_test")
    calm = (0.0, 0.0, 0.0)
    problem = TrackingProblem(system, PATH, calm, 30.0, STEP)
    drogue = dataclasses.replace(system.drogue, drag_coefficient=1.5 * system.drogue.drag_coefficient)
    plant = Plant(dataclasses.replace(system, drogue=drogue).with_links(2), calm)
    tuning = dataclasses.replace(CONTROLLER_TUNING, backend="casadi")
    start = flight_start(problem, plant, 10.0, initial="given")
    tails = {}
    for offset_time in (None, 4.0):
        flight = fly_closed_loop(problem, plant, tuning=tuning, start=start,
                                 settings=ClosedLoopSettings(horizon=10.0, offset_time=offset_time))
        assert not flight.steps["fallback"].any()
        tails[offset_time] = flight.steps["tracking_error_m"].iloc[-3:].to_numpy()
        bias = flight.steps[bias_columns()].to_numpy()
        assert np.isnan(bias).all() if offset_time is None else np.isfinite(bias).all()
    assert tails[None].min() > 4.0 and tails[4.0].max() < 1.0
    assert np.linalg.norm(bias[-1]) > 3.0 and flight.info["offset_time_s"] == 4.0
