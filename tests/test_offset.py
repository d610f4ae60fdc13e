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


def _fly_synthetic(bias: DrogueBias, true_bias: np.ndarray, steps: int) -> list:
    """A plant whose drogue lands at the aimed-at path point plus ``true_bias`` in the path frame:
    the controller's shift −R d is flown exactly, so the error is R(b − d)."""
    history = []
    for k in range(1, steps + 1):
        t = k * STEP
        aimed = sample(PATH, [t])[:, 0] + bias.target_shift(bias.value, [t])[:, 0]
        drogue = aimed + path_frame(PATH, [t])[0] @ true_bias
        bias.keep(bias.proposed(t, drogue))
        history.append(bias.value.copy())
    return history


def test_the_bias_converges_on_a_constant_error_in_the_path_frame():
    true_bias = np.array([1.5, -2.0, 0.7])  # m: behind/ahead, left, below, the same all round the orbit
    offset_time = 10.0
    history = _fly_synthetic(DrogueBias(PATH, STEP, offset_time), true_bias, 40)
    gap = [np.linalg.norm(true_bias - d) for d in history]
    # d_k − b = (1 − Δ/T_i)^k (d_0 − b): geometric, exactly, whatever the orbit's phase
    assert gap == pytest.approx(np.linalg.norm(true_bias) * (1 - STEP / offset_time) ** np.arange(1, 41), rel=1e-9)
    assert gap[-1] < 1e-3


def test_the_bias_is_held_off_on_a_bad_measurement_and_clipped():
    off = DrogueBias(PATH, STEP, None)
    assert off.proposed(4.0, np.array([1e3, 0.0, 0.0])) == pytest.approx(np.zeros(3))
    bias = DrogueBias(PATH, STEP, 4.0)
    bias.keep(np.array([1.0, 2.0, 3.0]))
    assert bias.proposed(4.0, np.array([np.nan, 0.0, 0.0])) == pytest.approx([1.0, 2.0, 3.0])
    far = sample(PATH, [4.0])[:, 0] + path_frame(PATH, [4.0])[0] @ np.array([1e4, 0.0, 0.0])
    assert bias.proposed(4.0, far)[0] == MAX_BIAS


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
