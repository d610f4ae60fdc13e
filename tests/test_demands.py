"""What a desired path asks of the mothership, refused before any work when beyond its limits."""
import dataclasses
import math
import re

import numpy as np
import pytest

import gekko_tow as gt
from gekko_tow.checks import DEMAND_MARGIN
from gekko_tow.errors import ScenarioError
from gekko_tow.interface.scenario import TrackingScenario, available_scenarios, load_scenario
from gekko_tow.model.demands import allowed_band, path_demands
from gekko_tow.model.system import Band
from gekko_tow.optimisation import problem as problem_module

SYSTEM = gt.load_system("flight_test")
CALM = (0.0, 0.0, 0.0)


def _limits(**bands):
    return dataclasses.replace(SYSTEM, limits=dataclasses.replace(SYSTEM.limits, **{
        name: Band(*band) for name, band in bands.items()}))


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if the fly-in's steady orbit (the first work after the checks) is computed."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the steady orbit was computed before the path was refused")
    monkeypatch.setattr(problem_module, "_steady_orbit", forbidden)


def test_the_issue_s_circle_is_refused_in_one_line_before_any_work(no_work):
    # 30 m/s over the ground in still air against a 22 m/s airspeed limit (issue 19: ran 2 min 37 s, then failed).
    circle = gt.ConstantGroundSpeedCircle(100.0, 30.0, 100.0)
    with pytest.raises(ScenarioError) as caught:
        gt.TrackingProblem(_limits(airspeed=(10.0, 22.0)), circle, CALM, 70.0)
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith("TrackingProblem.path.ground_speed = 30.0 m/s asks too much of the mothership: ")
    assert "at least 30 m/s through the air at t = " in message
    assert "system.limits.airspeed = [10, 22] m/s by more than the 20 % margin" in message
    assert message.endswith("(allowed: at most 26.4 m/s)")


@pytest.mark.parametrize("path, key, limit", [
    (gt.ConstantAirspeedCircle(100.0, 25.0, 100.0, CALM), "path.airspeed = 25.0 m/s", "airspeed"),
    (gt.ConstantGroundSpeedCircle(20.0, 12.0, 100.0), "path.ground_speed = 12.0 m/s", "heading_rate"),
    (gt.Racetrack(20.0, 100.0, 12.0, 100.0), "path.ground_speed = 12.0 m/s", "heading_rate"),
    (gt.FigureEight(100.0, 50.0, 12.0, 100.0), "path.ground_speed = 12.0 m/s", "heading_rate"),
    (gt.StraightToOrbit(radius=20.0), "path.ground_speed = 12.0 m/s", "heading_rate"),
])
def test_every_path_type_gets_the_same_check(no_work, path, key, limit):
    with pytest.raises(ScenarioError, match=rf"^TrackingProblem\.{re.escape(key)} asks too much of the mothership: "
                                            rf".* beyond system\.limits\.{limit} = "):
        gt.TrackingProblem(SYSTEM, path, CALM, 40.0)


def test_a_flight_path_angle_the_wind_imposes_blames_the_wind(no_work):
    # Level at 12 m/s in a 6 m/s updraft (w_d = -6): climbing 0.46 rad through the air, beyond 1.2 x 0.35 rad.
    with pytest.raises(ScenarioError, match=r"^TrackingProblem.wind = \[0.0, 0.0, -6.0\] m/s .* a flight-path angle "
                                            r"of -?0.46\d* rad through the air .*allowed: \[-0.42, 0.42\] rad\)$"):
        gt.TrackingProblem(SYSTEM, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 0.0, -6.0), 20.0)


def test_a_flight_path_angle_within_the_margin_passes():
    gt.TrackingProblem(SYSTEM, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 0.0, -4.0), 20.0)  # 0.32 rad


def test_tension_is_checked_only_with_tension_limits(no_work):
    tight = _limits(tension=(0.0, 3.0))  # straight tow at 12 m/s pulls the drogue's link with 3.73 N
    with pytest.raises(ScenarioError, match=r"a tension of at least 3.7\d* N in the drogue's link .* "
                                            r"system.limits.tension = \[0, 3\] N .*allowed: at most 3.6 N\)$"):
        gt.TrackingProblem(tight, gt.StraightToOrbit(), CALM, 40.0, tension_limits=True)
    gt.TrackingProblem(_limits(tension=(0.0, 3.2)), gt.StraightToOrbit(), CALM, 40.0, tension_limits=True)
    gt.TrackingProblem(tight, gt.StraightToOrbit(), CALM, 40.0)  # no tension CVs: nothing to check


def test_the_demands_of_a_still_air_circle_by_hand():
    circle = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
    demands = path_demands(SYSTEM, circle, CALM, np.linspace(0.0, 50.0, 11))
    assert demands["airspeed"] == pytest.approx(12.0, rel=1e-12)
    assert demands["heading_rate"] == pytest.approx(0.12, rel=1e-6)
    assert demands["flight_path_angle"] == pytest.approx(0.0, abs=1e-12)
    drogue, air = SYSTEM.drogue, SYSTEM.atmosphere
    q = 0.5 * air.air_density * 12.0 ** 2 * drogue.wing_area
    pull = np.array([drogue.drag_coefficient * q,                                    # drag, straight back
                     drogue.mass * 12.0 ** 2 / 100.0,                                # the turn's centripetal force
                     drogue.mass * air.gravity - drogue.lift_coefficient * q])       # weight less lift
    assert demands["tension"] == pytest.approx(np.linalg.norm(pull), rel=1e-6)


def test_in_wind_a_ground_speed_circle_asks_ground_speed_plus_wind():
    circle = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
    t = np.linspace(0.0, circle.period, 2001)
    air = path_demands(SYSTEM, circle, (0.0, 10.0, 0.0), t)
    assert air["airspeed"].max() == pytest.approx(22.0, rel=1e-5)
    assert air["airspeed"].min() == pytest.approx(2.0, abs=1e-4)
    assert air["heading_rate"] == pytest.approx(0.12, rel=1e-6)  # the ground track's turn rate, whatever the wind
    ground = path_demands(SYSTEM, circle, (0.0, 10.0, 0.0), t, limits_on="ground")
    assert ground["airspeed"] == pytest.approx(12.0, rel=1e-12)
    airspeed_circle = gt.ConstantAirspeedCircle(100.0, 12.0, 100.0, (0.0, 10.0, 0.0))
    assert path_demands(SYSTEM, airspeed_circle, (0.0, 10.0, 0.0), t)["airspeed"] == pytest.approx(12.0, rel=1e-9)


def test_the_margin_is_a_fraction_of_each_limit():
    assert allowed_band(Band(10.0, 20.0)) == pytest.approx((10.0 * (1 - DEMAND_MARGIN), 20.0 * (1 + DEMAND_MARGIN)))
    assert allowed_band(Band(-0.35, 0.35)) == pytest.approx((-0.35 * (1 + DEMAND_MARGIN), 0.35 * (1 + DEMAND_MARGIN)))


def test_the_check_is_at_its_edge_where_the_margin_says():
    edge = 20.0 * (1 + DEMAND_MARGIN)  # a still-air circle wide enough that only its speed matters
    gt.TrackingProblem(_limits(heading_rate=(-1.0, 1.0)), gt.ConstantGroundSpeedCircle(1000.0, edge - 0.01, 100.0),
                       CALM, 20.0, limits_on="ground")
    with pytest.raises(ScenarioError, match="asks too much"):
        gt.TrackingProblem(_limits(heading_rate=(-1.0, 1.0)),
                           gt.ConstantGroundSpeedCircle(1000.0, edge + 0.01, 100.0), CALM, 20.0, limits_on="ground")


@pytest.mark.parametrize("name", available_scenarios())
def test_every_shipped_scenario_asks_no_more_than_allowed(name):
    """The shipped cases load (the check passes them); the paper's 10 m/s cases ask the most airspeed."""
    scenario = load_scenario(name)
    if not isinstance(scenario, TrackingScenario):
        return  # a simulation scenario: no desired path
    problem = scenario.problem
    t = np.arange(problem.solve_times[0], problem.solve_times[-1], 0.05)
    demands = path_demands(problem.system, problem.path, problem.wind, t, problem.limits_on)
    low, high = allowed_band(problem.system.limits.airspeed)
    assert demands["airspeed"].max() <= high
    assert math.isfinite(demands["tension"].max())


def test_gekko_tow_solve_refuses_the_issue_s_circle_before_any_work(tmp_path, capsys, no_work):
    from gekko_tow.interface import cli

    scenario = tmp_path / "fast.toml"
    scenario.write_text("""wind = [0.0, 0.0, 0.0]
[system]
model = "flight_test"
[horizon]
duration = 70.0
[path]
type = "constant_ground_speed_circle"
radius = 100.0
ground_speed = 30.0
altitude = 100.0
[initial]
mode = "free"
[limits]
airspeed = [10.0, 22.0]
""", encoding="utf-8")
    assert cli.main(["solve", str(scenario), "--out", str(tmp_path / "out")]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1
    assert "path.ground_speed = 30.0 m/s asks too much of the mothership" in captured.err
    assert "(allowed: at most 26.4 m/s)" in captured.err and "solving" not in captured.out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.toml"]  # nothing written
