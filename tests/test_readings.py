"""The paper's readings as options: held accelerations (MV_TYPE=0), ground-referenced limits,
a prescribed start and warm starts — checked without the solver."""
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

import gekko_tow as gt
from gekko_tow.errors import ScenarioError
from gekko_tow.model.mothership import ground_flight_variables
from gekko_tow.model.table import TIME, position_columns, velocity_columns
from gekko_tow.optimisation.guess import BLEND

SYSTEM = gt.load_system("flight_test")
CIRCLE = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
WIND = np.array([0.0, 5.0, 0.0])


def test_held_acceleration_flies_each_steps_end_value():
    """MV_TYPE=0: the step (t_{k-1}, t_k] flies u_k; closed form against an integration."""
    times = np.array([0.0, 2.0, 4.0, 5.0])
    accel = np.array([[9.0, 9.0, 9.0], [1.0, -2.0, 0.5], [0.0, 1.0, -1.0], [3.0, 0.0, 0.0]])
    p0, v0 = np.array([1.0, 2.0, -100.0]), np.array([10.0, -3.0, 0.0])
    ms = gt.PiecewiseConstantAcceleration(times, accel, p0, v0, WIND)
    assert ms.acceleration([0.5, 2.0, 2.5, 4.5]).T == pytest.approx(accel[[1, 1, 2, 3]])
    sol = solve_ivp(lambda t, y: np.r_[y[3:] + WIND, ms.acceleration(t)], (0.0, 5.0), np.r_[p0, v0],
                    t_eval=times, rtol=1e-12, atol=1e-12, max_step=0.01)
    position, velocity = ms.state(times)
    assert position == pytest.approx(sol.y[:3], abs=1e-8)
    assert velocity == pytest.approx(sol.y[3:] + WIND[:, None], abs=1e-8)  # inertial
    assert gt.PiecewiseLinearAcceleration(times, accel, p0, v0, WIND).state(5.0)[0] != pytest.approx(
        position[:, -1])  # the two holds are different trajectories


def test_ground_flight_variables_are_those_of_the_inertial_velocity():
    air = np.array([[-9.0], [-8.0], [1.0]])
    accel = np.array([[0.5], [-0.2], [0.0]])
    ground = ground_flight_variables(air, accel, WIND, 9.81)
    inertial = air + WIND[:, None]
    assert ground["ground_speed_m_s"] == pytest.approx(np.linalg.norm(inertial, axis=0))
    assert ground["ground_flight_path_angle_rad"] == pytest.approx(-np.arcsin(inertial[2] / np.linalg.norm(inertial)))
    course_rate = (accel[1] * inertial[0] - accel[0] * inertial[1]) / (inertial[0] ** 2 + inertial[1] ** 2)
    assert ground["course_rate_rad_s"] == pytest.approx(course_rate)


def _loiter_track(times):
    loiter = gt.LoiterCircle((0.0, 0.0), 120.0, 157.0, 12.8, WIND)
    position, velocity = loiter.state(times)
    return pd.DataFrame({TIME: times, **dict(zip(position_columns("mothership"), position)),
                         **dict(zip(velocity_columns("mothership"), velocity))})


def test_fly_onto_leaves_the_start_and_merges_onto_the_track():
    p_m0, v_m0 = (-67.0, 55.0, -157.0), (-9.4, -7.3, 2.0)  # the paper's Table 2, 5 m/s
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, tuple(WIND), 24.0, p_m0=p_m0, v_m0=v_m0)
    start = gt.prescribed_start(problem)
    assert start.mothership_position == pytest.approx(p_m0)
    assert start.mothership_air_velocity == pytest.approx(v_m0)
    track = _loiter_track(np.arange(-4.0, 30.0, 1.0))  # interpolated onto the solve grid
    guess = gt.fly_onto(problem, start, track)
    frame = guess.frame
    assert frame[TIME].to_numpy() == pytest.approx(problem.solve_times)
    assert frame[position_columns("mothership")].iloc[0].to_numpy() == pytest.approx(p_m0)
    assert frame[velocity_columns("mothership")].iloc[0].to_numpy() == pytest.approx(np.array(v_m0) + WIND)
    after = frame[TIME].to_numpy() >= BLEND
    on_track = _loiter_track(frame[TIME].to_numpy()[after])
    assert frame.loc[after, position_columns("mothership")].to_numpy() == pytest.approx(
        on_track[position_columns("mothership")].to_numpy(), abs=0.2)  # linear interpolation of the track
    with pytest.raises(ScenarioError, match="warm start covers"):
        gt.fly_onto(problem, start, track[track[TIME] <= 20.0])


def test_warm_start_flies_from_the_problems_own_start():
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, tuple(WIND), 12.0, p_m0=(-67.0, 55.0, -157.0),
                                 v_m0=(-9.4, -7.3, 2.0))
    calm = gt.with_wind(problem, (0.0, 0.0, 0.0))
    assert calm.wind == (0.0, 0.0, 0.0) and calm.solve_times == pytest.approx(problem.solve_times)
    guess = gt.warm_start(problem, _loiter_track(problem.solve_times))
    assert guess.start.mothership_position == pytest.approx(problem.p_m0)
    assert guess.start.cable.positions == pytest.approx(gt.prescribed_start(problem).cable.positions)


def test_wind_continuation_checks_its_fractions():
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, tuple(WIND), 20.0)
    for bad in ((0.5, 0.2), (1.0,), (-0.1,)):
        with pytest.raises(ScenarioError, match="fractions"):
            gt.wind_continuation(problem, fractions=bad)


def test_with_wind_moves_a_wind_dependent_path():
    path = gt.ConstantAirspeedCircle(100.0, 12.0, 100.0, (0.0, 10.0, 0.0))
    problem = gt.TrackingProblem(SYSTEM, path, (0.0, 10.0, 0.0), 150.0, initial="free")
    half = gt.with_wind(problem, (0.0, 5.0, 0.0))
    assert half.path.wind == (0.0, 5.0, 0.0) and half.path.period == pytest.approx(60.51, abs=0.01)
    assert half.lead_in == problem.lead_in  # the solve grid is kept
