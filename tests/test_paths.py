"""Desired drogue paths: the constant-airspeed circle (eqs. 21-23) and the Section V.C transitions."""

import numpy as np
import pytest
from gekko_paths import gekko_miss
from scipy.integrate import solve_ivp

from gekko_tow.errors import ScenarioError
from gekko_tow.model.paths import SWITCH_WIDTH, ConstantAirspeedCircle, OrbitToStraight, StraightToOrbit, sample


def _numeric_velocity(path, t, h=1e-6):
    return (sample(path, t + h) - sample(path, t - h)) / (2 * h)


def _airspeed_circle(wind, **kwargs):
    return ConstantAirspeedCircle(100.0, 12.0, 100.0, wind, **kwargs)


@pytest.mark.parametrize("wind_east, period, digits", [(5.0, 60.51, 2), (10.0, 135.8, 1)])
def test_constant_airspeed_period_eq_23_matches_paper(wind_east, period, digits):
    assert round(_airspeed_circle((0.0, wind_east, 0.0)).period, digits) == period


def test_still_air_constant_airspeed_circle_is_the_ground_speed_circle():
    path = _airspeed_circle((0.0, 0.0, 0.0))
    assert path.period == pytest.approx(2 * np.pi * 100 / 12, rel=1e-12)
    assert path.terms == 0


WINDS = [(0.0, 5.0, 0.0), (0.0, 10.0, 0.0), (3.0, -4.0, 1.0)]


@pytest.mark.parametrize("wind", WINDS)
@pytest.mark.parametrize("clockwise", [True, False])
def test_drogue_airspeed_is_held_eq_21(wind, clockwise):
    path = _airspeed_circle(wind, clockwise=clockwise, theta0=0.3, center_ne=(20.0, -30.0))
    t = np.linspace(-path.period, 2 * path.period, 3001)
    w = np.array(wind)[:, None]
    v = path.velocity(t)
    assert np.abs(np.linalg.norm(v - w, axis=0) - 12.0).max() < 1e-6
    # ... and so is the velocity of position() itself, which is what GEKKO sees.
    numeric = _numeric_velocity(path, t, h=1e-4)
    assert np.abs(np.linalg.norm(numeric - w, axis=0) - 12.0).max() < 2e-6
    assert np.abs(numeric - v).max() < 2e-6
    radius = np.hypot(*(sample(path, t)[:2] - np.array([[20.0], [-30.0]])))
    assert np.abs(radius - 100.0).max() < 1e-9
    assert np.all(sample(path, t)[2] == -100.0)


@pytest.mark.parametrize("wind", WINDS)
def test_position_matches_an_independent_integration(wind):
    """θ from |r θ̇ t̂ - w| = v_a solved as a quadratic, integrated by LSODA over two laps."""
    path = _airspeed_circle(wind, theta0=1.0)
    w = np.array(wind)

    def rate(_, theta):
        tangent = np.array([-np.sin(theta[0]), np.cos(theta[0]), 0.0])
        b = -2 * 100.0 * tangent @ w
        c = w @ w - 12.0 ** 2
        return [(-b + np.sqrt(b * b - 4 * 100.0 ** 2 * c)) / (2 * 100.0 ** 2)]

    t = np.linspace(0.0, 2 * path.period, 2001)
    sol = solve_ivp(rate, (0.0, t[-1]), [1.0], method="LSODA", rtol=1e-12, atol=1e-12, t_eval=t)
    assert np.abs(path.theta(t) - sol.y[0]).max() < 1.5e-7
    expected = 100.0 * np.array([np.cos(sol.y[0]), np.sin(sol.y[0])])
    assert np.abs(sample(path, t)[:2] - expected).max() < 1.5e-5
    assert sol.y[0][-1] - 1.0 == pytest.approx(4 * np.pi, abs=1e-9)  # two laps in two periods


def test_counter_clockwise_is_the_mirror_image():
    cw = _airspeed_circle((0.0, 5.0, 0.0))
    ccw = _airspeed_circle((0.0, -5.0, 0.0), clockwise=False)
    t = np.linspace(0.0, 70.0, 141)
    assert ccw.period == pytest.approx(cw.period, rel=1e-12)
    assert sample(ccw, t) == pytest.approx(sample(cw, t) * np.array([[1.0], [-1.0], [1.0]]), abs=1e-7)


@pytest.mark.parametrize("wind", [(0.0, 12.0, 0.0), (0.0, 20.0, 0.0), (0.0, 9.0, 8.0), (0.0, 11.99, 0.0),
                                  (0.0, 10.81, 0.0)])
def test_wind_the_airspeed_cannot_overcome_by_the_margin_is_rejected_at_once(wind, monkeypatch):
    """Before the period (eq. 23) is integrated and θ(t)'s series fitted: at 11.99 m/s that took 82 s."""
    import gekko_tow.model.paths as paths

    def not_reached(*args, **kwargs):
        raise AssertionError("the period or the series was computed before the wind was refused")
    monkeypatch.setattr(paths, "quad", not_reached)
    monkeypatch.setattr(ConstantAirspeedCircle, "_fit_series", not_reached)
    with pytest.raises(ScenarioError) as caught:
        _airspeed_circle(wind)
    message = str(caught.value)
    assert str(list(wind)) in message and "airspeed = 12.0 m/s" in message
    assert "at most 0.9 x airspeed = 10.8 m/s" in message


def test_wind_within_the_margin_keeps_the_series_short():
    assert _airspeed_circle((0.0, 10.8, 0.0)).terms < 94  # 94 terms still build in APM, 180 do not


@pytest.mark.parametrize("kwargs, field", [
    (dict(radius=0.0), "radius"), (dict(airspeed=-12.0), "airspeed"),
    (dict(altitude=float("nan")), "altitude"), (dict(wind=(0.0, 5.0)), "wind"),
    (dict(center_ne=(0.0,)), "center_ne"), (dict(theta0=float("inf")), "theta0"),
])
def test_bad_constant_airspeed_circles_are_rejected(kwargs, field):
    args = dict(radius=100.0, airspeed=12.0, altitude=100.0, wind=(0.0, 5.0, 0.0))
    args.update(kwargs)
    with pytest.raises(ScenarioError, match=field):
        ConstantAirspeedCircle(**args)


def test_straight_to_orbit_is_the_paper_path():
    path = StraightToOrbit()
    quarter = np.pi / 2 * 100 / 12
    t = np.array([0.0, 10.0, 20.0, 20.0 + quarter, 20.0 + 2 * quarter])
    expected = np.array([[0.0, 100.0], [-120.0, 100.0], [-240.0, 100.0],  # straight, due south
                         [-340.0, 0.0], [-240.0, -100.0]])                  # circle about (-240, 0)
    p = sample(path, t)
    assert p[:2].T == pytest.approx(expected, abs=1e-9)
    assert np.all(p[2] == -100.0)
    assert path.velocity(t).T == pytest.approx(np.array([[-12, 0, 0], [-12, 0, 0], [-12, 0, 0],
                                                         [0, -12, 0], [12, 0, 0]]), abs=1e-9)
    assert path.center_ne == (-240.0, 0.0)
    after = np.linspace(20.1, 80.0, 300)
    assert np.hypot(*(sample(path, after)[:2] - np.array([[-240.0], [0.0]]))) == pytest.approx(100.0, abs=1e-9)


def test_straight_to_orbit_start_moves_the_whole_manoeuvre():
    t = np.linspace(-10.0, 80.0, 181)
    moved = StraightToOrbit(start_ne=(50.0, -20.0))
    assert sample(moved, t) == pytest.approx(sample(StraightToOrbit(), t) + np.array([[50.0], [-120.0], [0.0]]),
                                             abs=1e-9)


def test_orbit_to_straight_leaves_on_the_tangent():
    path = OrbitToStraight()
    before = np.linspace(-30.0, 59.9, 300)
    assert np.hypot(*sample(path, before)[:2]) == pytest.approx(100.0, abs=1e-9)
    assert path.theta(0.0) == pytest.approx(np.pi / 2 - 12 * 60 / 100)
    t = np.array([60.0, 70.0, 80.0])
    assert sample(path, t)[:2].T == pytest.approx(np.array([[0.0, 100.0], [-120.0, 100.0], [-240.0, 100.0]]),
                                                  abs=1e-9)
    assert path.velocity(t).T == pytest.approx(np.array([[-12, 0, 0]] * 3), abs=1e-9)


@pytest.mark.parametrize("path, t_switch", [(StraightToOrbit(), 20.0), (OrbitToStraight(), 60.0),
                                            (StraightToOrbit(radius=50.0, ground_speed=15.0, t_a=7.0), 7.0)])
def test_transition_pieces_join_in_position_and_velocity(path, t_switch):
    # Across the whole switch the path moves at ground speed, and its velocity is continuous.
    t = t_switch + SWITCH_WIDTH * np.linspace(-30.0, 30.0, 6001)
    v = path.velocity(t)
    assert np.abs(np.linalg.norm(v, axis=0) - path.ground_speed).max() < 1e-3
    assert np.abs(np.diff(v, axis=1)).max() < 1e-3
    assert np.abs(np.diff(sample(path, t), axis=1)).max() < path.ground_speed * SWITCH_WIDTH * 0.011
    # Away from the switch each piece holds to rounding; velocity() is position's derivative.
    wide = np.linspace(t_switch - 40.0, t_switch + 40.0, 4001)
    assert np.abs(np.linalg.norm(path.velocity(wide), axis=0) - path.ground_speed).max() < 1e-9
    everywhere = np.concatenate([wide, t])
    assert np.abs(_numeric_velocity(path, everywhere) - path.velocity(everywhere)).max() < 1e-6


@pytest.mark.parametrize("cls, kwargs, field", [
    (StraightToOrbit, dict(radius=-1.0), "radius"), (StraightToOrbit, dict(ground_speed=0.0), "ground_speed"),
    (StraightToOrbit, dict(t_a=0.0), "t_a"), (StraightToOrbit, dict(altitude=float("inf")), "altitude"),
    (StraightToOrbit, dict(start_ne=(0.0, 1.0, 2.0)), "start_ne"),
    (OrbitToStraight, dict(t_b=-5.0), "t_b"), (OrbitToStraight, dict(radius=float("nan")), "radius"),
    (OrbitToStraight, dict(exit_theta=float("nan")), "exit_theta"),
    (OrbitToStraight, dict(center_ne="north"), "center_ne"),
])
def test_bad_transitions_are_rejected(cls, kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        cls(**kwargs)


@pytest.mark.slow
@pytest.mark.parametrize("path", [_airspeed_circle((0.0, 10.0, 0.0)), StraightToOrbit(), OrbitToStraight()])
def test_gekko_evaluates_the_same_path(path):
    """APM sees the 49-term series and the tanh switch (arguments up to 6e4) as numpy does."""
    assert gekko_miss(path, np.linspace(0.0, 80.0, 41), "path_check") < 1e-6
