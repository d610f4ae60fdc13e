"""Orbit metrics on synthetic orbits; lap-by-lap simulation to the periodic orbit."""
import numpy as np
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.model.table import TIME, joint_name, position_columns, tension_column, velocity_columns
from gekko_tow.simulation.orbit import fit_circle


def noisy_circle(center, radius, arc, sigma, count=400, seed=1):
    rng = np.random.default_rng(seed)
    theta = np.linspace(0.0, arc, count)
    north = center[0] + radius * np.cos(theta) + rng.normal(0, sigma, count)
    east = center[1] + radius * np.sin(theta) + rng.normal(0, sigma, count)
    return north, east


def test_fit_circle_recovers_noisy_circle():
    north, east = noisy_circle((5.0, -20.0), 90.0, 2 * np.pi, sigma=0.5)
    for refine in (False, True):
        cn, ce, r = fit_circle(north, east, refine=refine)
        assert (cn, ce, r) == pytest.approx((5.0, -20.0, 90.0), abs=0.15)


def test_geometric_refinement_removes_algebraic_bias_on_short_arc():
    north, east = noisy_circle((300.0, 400.0), 90.0, np.pi / 3, sigma=2.0)
    algebraic = fit_circle(north, east, refine=False)[2]
    geometric = fit_circle(north, east)[2]
    assert abs(geometric - 90.0) < abs(algebraic - 90.0)
    assert geometric == pytest.approx(90.0, rel=0.05)


def synthetic_lap(samples=400):
    """One lap, closing sample excluded: circle r = 80 about (3, -15), altitude 70 + 4 sin 2θ."""
    t = np.arange(samples) * 50.0 / samples
    theta = 2 * np.pi * t / 50.0
    r, rate = 80.0, 2 * np.pi / 50.0
    north, east = 3.0 + r * np.cos(theta), -15.0 + r * np.sin(theta)
    surge = 1 + 0.25 * np.sin(theta)  # ground speed r·rate·(1 ± 0.25)
    data = {TIME: t}
    for body in ("drogue", joint_name(1)):
        data.update(zip(position_columns(body), (north, east, -(70.0 + 4.0 * np.sin(2 * theta)))))
    data.update(zip(velocity_columns(joint_name(1)),
                    (-r * rate * surge * np.sin(theta), r * rate * surge * np.cos(theta), 0 * t)))
    data.update(zip(position_columns("mothership"), (100 * np.cos(theta), 100 * np.sin(theta),
                                                     np.full_like(t, -125.0))))
    data.update(zip(velocity_columns("mothership"),
                    (-100 * rate * np.sin(theta), 100 * rate * np.cos(theta), 0 * t)))
    data[tension_column(1)] = 4.0 + 0.5 * np.cos(theta)
    return pd.DataFrame(data), r * rate


def test_orbit_metrics_of_synthetic_lap():
    frame, speed = synthetic_lap()
    m = gt.orbit_metrics(frame)
    assert (m["center_n_m"], m["center_e_m"], m["radius_m"]) == pytest.approx((3.0, -15.0, 80.0))
    assert m["mean_altitude_m"] == pytest.approx(70.0, abs=1e-9)
    assert m["altitude_amplitude_m"] == pytest.approx(4.0, abs=1e-3)  # half of max - min
    assert m["ground_speed_min_m_s"] == pytest.approx(0.75 * speed, rel=1e-4)
    assert m["ground_speed_max_m_s"] == pytest.approx(1.25 * speed, rel=1e-4)
    assert m["tension1_mean_N"] == pytest.approx(4.0, abs=1e-9)
    assert m["tension1_max_N"] == pytest.approx(4.5)
    assert "tension2_mean_N" not in m


def test_orbit_metrics_of_mothership():
    frame, _ = synthetic_lap()
    m = gt.orbit_metrics(frame, body="mothership")
    assert (m["center_n_m"], m["center_e_m"], m["radius_m"]) == pytest.approx((0.0, 0.0, 100.0),
                                                                               abs=1e-9)
    assert m["mean_altitude_m"] == pytest.approx(125.0)
    assert m["altitude_amplitude_m"] == pytest.approx(0.0)
    assert m["ground_speed_min_m_s"] == pytest.approx(m["ground_speed_max_m_s"])


LOITER = gt.LoiterCircle(center_ne=(0.0, 0.0), radius=100.0, altitude=125.0, speed=14.0,
                         wind=(0.5, -4.0, 0.0))
ONE_LINK = gt.load_system("flight_test").with_links(1)


@pytest.mark.parametrize("kwargs", [dict(tolerance=0.0), dict(tolerance=float("nan")),
                                    dict(max_laps=1), dict(max_laps=3.0)])
def test_simulate_until_periodic_rejects_bad_settings(kwargs):
    with pytest.raises(gt.ScenarioError):
        gt.simulate_until_periodic(ONE_LINK, LOITER, **kwargs)


def test_one_link_orbit_becomes_periodic():
    run = gt.simulate_until_periodic(ONE_LINK, LOITER, tolerance=0.05, output_step=0.5,
                                     rtol=1e-6)
    frame, laps, period = run.frame, run.laps, LOITER.period
    assert 2 <= laps <= 8
    assert run.lap_difference_m < 0.05
    assert run.wall_time_s > 0 and run.rhs_evaluations > 0
    # The lap starts where the frame does and, being periodic, ends (one sample past the frame) there too.
    drogue0 = frame[position_columns("drogue")].iloc[0].to_numpy()
    assert run.initial.positions[-1] == pytest.approx(drogue0, abs=1e-12)
    assert np.linalg.norm(run.final.positions[-1] - drogue0) < 0.05
    # One whole lap at uniform phases, the closing sample dropped; time continues over the laps.
    step = np.diff(frame[TIME])
    assert step == pytest.approx(np.full(step.size, step[0]))
    assert frame[TIME].iloc[0] == pytest.approx((laps - 1) * period)
    assert frame[TIME].iloc[-1] + step[0] == pytest.approx(laps * period)
    m = gt.orbit_metrics(frame)
    assert 50 < m["radius_m"] < 120
    assert m["center_e_m"] < 0  # blown west by the (0.5, -4) m/s wind


def test_unsettled_orbit_raises_with_its_history():
    with pytest.raises(gt.OrbitNotPeriodic, match="not periodic after 2 laps") as err:
        gt.simulate_until_periodic(ONE_LINK, LOITER, tolerance=1e-3, max_laps=2,
                                   output_step=1.0, rtol=1e-6)
    assert len(err.value.lap_differences_m) == 1 and err.value.lap_differences_m[0] > 1.0
    assert position_columns("drogue")[0] in err.value.frame
