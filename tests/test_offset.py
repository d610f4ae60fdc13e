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
    the limits might cost the plan itself."""
    history = []
    for k in range(1, steps + 1):
        t = k * STEP
        frame = path_frame(PATH, [t])[0]
        predicted = sample(PATH, [t])[:, 0] + bias.target_shift(bias.value, [t])[:, 0] + frame @ [missed, 0, 0]
        bias.keep(bias.proposed(t, predicted + frame @ true_bias, predicted))
        history.append(bias.value.copy())
    return history


@pytest.mark.parametrize("missed", [0.0, 5.0])
def test_the_bias_converges_on_a_constant_error_in_the_path_frame(missed):
    """d → b geometrically, (1 − Δ/T_d)^k, whatever the orbit's phase and whatever the plan itself misses."""
    true_bias = np.array([1.5, -2.0, 0.7])  # m: behind/ahead, left, below, the same all round the orbit
    offset_time = 10.0
    history = _fly_synthetic(DrogueBias(PATH, STEP, offset_time), true_bias, 40, missed)
    gap = [np.linalg.norm(true_bias - d) for d in history]
    assert gap == pytest.approx(np.linalg.norm(true_bias) * (1 - STEP / offset_time) ** np.arange(1, 41), rel=1e-9)
    assert gap[-1] < 1e-3


def test_the_bias_is_held_off_on_a_bad_measurement_and_clipped():
    here = sample(PATH, [4.0])[:, 0]
    off = DrogueBias(PATH, STEP, None)
    assert off.proposed(4.0, here + 1e3, here) == pytest.approx(np.zeros(3))
    bias = DrogueBias(PATH, STEP, 4.0)
    bias.keep(np.array([1.0, 2.0, 3.0]))
    assert bias.proposed(4.0, np.array([np.nan, 0.0, 0.0]), here) == pytest.approx([1.0, 2.0, 3.0])
    far = here + path_frame(PATH, [4.0])[0] @ np.array([1e4, 0.0, 0.0])
    assert bias.proposed(4.0, far, here)[0] == MAX_BIAS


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
