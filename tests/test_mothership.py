"""The prescribed motherships: one time (the integrator's call, in plain Python) is, bit for bit,
that time's column of an array of times (numpy)."""
import numpy as np
import pytest

from gekko_tow.model.mothership import LoiterCircle, PiecewiseConstantAcceleration, PiecewiseLinearAcceleration

WIND = np.array([1.5, -4.0, 0.0])
NODES = np.arange(0.0, 12.1, 2.0)
ACCELERATIONS = np.random.default_rng(3).normal(0, 1.5, size=(NODES.size, 3))


@pytest.mark.parametrize("mothership", [
    LoiterCircle((5.0, -3.0), 90.0, 100.0, 14.0, WIND, "air", True, 0.7),
    LoiterCircle((5.0, -3.0), 90.0, 100.0, 14.0, WIND, "ground", False, 0.7),
    PiecewiseLinearAcceleration(NODES, ACCELERATIONS, np.array([0.0, 0.0, -100.0]), np.array([14.0, 0.0, 0.0]), WIND),
    PiecewiseConstantAcceleration(NODES, ACCELERATIONS, np.array([0.0, 0.0, -100.0]), np.array([14.0, 0.0, 0.0]),
                                  WIND),
], ids=["loiter-air", "loiter-ground", "linear-steps", "constant-steps"])
def test_one_time_is_its_column_of_many_bit_for_bit(mothership):
    period = getattr(mothership, "period", 12.0)
    times = np.concatenate([np.random.default_rng(0).uniform(-0.5 * period, 3.5 * period, 400),
                            NODES, [period, 2 * period, -period]])  # node times and whole laps: the edges
    positions, velocities = mothership.state(times)
    for k, t in enumerate(times):
        position, velocity = mothership.state(float(t))
        assert np.array_equal(position, positions[:, k]) and np.array_equal(velocity, velocities[:, k]), t
