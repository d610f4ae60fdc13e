"""The plant: the 5-link pushing-spring cable of the integrator, gusts at every joint, typed failure."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gekko_tow.simulation.plant as plant_module
from gekko_tow.errors import NonPhysicalPlant, ScenarioError
from gekko_tow.model.cable import joint_accelerations
from gekko_tow.model.forces import CableModel
from gekko_tow.model.mothership import PiecewiseLinearAcceleration
from gekko_tow.model.state import CableState
from gekko_tow.model.system import load_system
from gekko_tow.model.table import position_columns, velocity_columns
from gekko_tow.simulation.equilibrium import quasi_static_cable
from gekko_tow.simulation.integrator import simulate
from gekko_tow.simulation.plant import Plant, resample_cable
from gekko_tow.simulation.turbulence import DiscreteGust, DrydenScales, DrydenTurbulence

SYSTEM5 = load_system("flight_test").with_links(5)
WIND = (0.0, 5.0, 0.0)
PUSHING = CableModel(slack="linear")
PM0 = np.array([0.0, 0.0, -150.0])
VG0 = np.array([14.0, 5.0, 0.0])  # 14 m/s north through the air


@pytest.fixture(scope="module")
def towed():
    return quasi_static_cable(SYSTEM5, PUSHING, PM0, VG0, WIND)


@pytest.mark.slow
def test_calm_plant_is_the_five_link_pushing_spring_integrator(towed):
    plant = Plant(SYSTEM5, WIND)
    assert plant.model.slack == "linear" and plant.links == 5
    a0, a1 = np.array([0.0, 1.0, 0.2]), np.array([-0.5, 0.3, 0.0])
    state = plant.start(0.0, PM0, VG0, a0, towed)
    end, frame = plant.step(state, a0, a1, 2.0)
    reference = simulate(SYSTEM5, PiecewiseLinearAcceleration(np.array([0.0, 2.0]), np.array([a0, a1]), PM0,
                                                              VG0 - WIND, np.array(WIND)),
                         2.0, model=PUSHING, initial=towed, rtol=1e-9, atol=1e-9).frame
    for body in ("mothership", "joint3", "drogue"):
        assert frame[position_columns(body)].to_numpy() == pytest.approx(
            reference[position_columns(body)].to_numpy(), abs=1e-3)
    assert end.time == 2.0 and len(frame) == 21
    assert frame["mothership_acc_e_m_s2"].iloc[10] == pytest.approx(0.65)  # linear in between


def test_the_plant_spring_pushes(towed):
    """A compressed link carries negative tension in the plant (the paper's spring)."""
    bunched = CableState(PM0 + 0.9 * (towed.positions - PM0), towed.velocities)
    plant = Plant(SYSTEM5, WIND)
    _, frame = plant.step(plant.start(0.0, PM0, VG0, np.zeros(3), bunched), np.zeros(3), np.zeros(3), 0.1)
    assert frame["tension1_N"].iloc[0] < -10.0


@pytest.mark.slow
def test_gusts_are_read_at_the_mothership_and_every_joint(towed):
    field = DrydenTurbulence(DrydenScales.low_altitude(120.0, "moderate"), WIND, seed=2)
    calm, gusty = Plant(SYSTEM5, WIND), Plant(SYSTEM5, WIND, field)
    state = calm.start(0.0, PM0, VG0, np.zeros(3), towed)
    _, f_calm = calm.step(state, np.zeros(3), np.zeros(3), 1.0)
    _, f_gust = gusty.step(state, np.zeros(3), np.zeros(3), 1.0)
    pm = f_gust[position_columns("mothership")].to_numpy()
    t = f_gust["time_s"].to_numpy()
    assert f_gust[["wind_n_m_s", "wind_e_m_s", "wind_d_m_s"]].to_numpy() == pytest.approx(field.wind(pm, t))
    drogue = f_gust[position_columns("drogue")].to_numpy()
    wind_d = f_gust[["drogue_wind_n_m_s", "drogue_wind_e_m_s", "drogue_wind_d_m_s"]].to_numpy()
    assert wind_d == pytest.approx(field.wind(drogue, t))  # what air data on the drogue would read
    assert np.abs(wind_d - f_gust[["wind_n_m_s", "wind_e_m_s", "wind_d_m_s"]].to_numpy()).max() > 0.1
    air = f_gust[["mothership_air_vel_n_m_s", "mothership_air_vel_e_m_s", "mothership_air_vel_d_m_s"]].to_numpy()
    assert np.linalg.norm(air, axis=1) == pytest.approx(f_gust["airspeed_m_s"].to_numpy())
    moved = np.linalg.norm(f_gust[position_columns("joint2")].to_numpy()
                           - f_calm[position_columns("joint2")].to_numpy(), axis=1)
    assert moved[-1] > 1e-3  # the gust at the joints moved the cable


@pytest.mark.slow
def test_autopilot_lag_delays_the_acceleration(towed):
    plant = Plant(SYSTEM5, WIND, autopilot_lag=1.0)
    _, frame = plant.step(plant.start(0.0, PM0, VG0, np.zeros(3), towed), [0, 2, 0], [0, 2, 0], 1.0)
    assert frame["mothership_acc_e_m_s2"].iloc[-1] == pytest.approx(2 * (1 - np.exp(-1.0)), rel=1e-4)


@pytest.mark.slow
def test_overstretched_cable_stops_with_the_flight_so_far(towed):
    plant = Plant(SYSTEM5, WIND, max_strain=0.02)  # the towed cable sits at ~1.3 %
    state = plant.start(0.0, PM0, VG0, np.zeros(3), towed)
    with pytest.raises(NonPhysicalPlant, match="strained") as caught:
        plant.step(state, [40.0, 0, 0], [40.0, 0, 0], 2.0)
    err = caught.value
    assert 0 < err.time < 2.0
    assert len(err.frame) >= 1 and err.frame["time_s"].iloc[-1] < err.time


def test_resample_cable_at_the_controllers_joints(towed):
    four = CableState(towed.positions[1:], towed.velocities[1:])  # any 4-joint polyline
    two = resample_cable(PM0, VG0, four, 2)
    assert two.positions == pytest.approx(four.positions[[1, 3]])
    half = resample_cable(PM0, VG0, towed, 2)  # 5 → 2: between joints 2 and 3, then joint 5
    assert half.positions[0] == pytest.approx((towed.positions[1] + towed.positions[2]) / 2)
    assert half.velocities[1] == pytest.approx(towed.velocities[4])


@pytest.mark.parametrize("kwargs, field", [
    (dict(autopilot_lag=-1.0), "autopilot_lag"), (dict(mean_wind=(0, 1)), "mean_wind"),
    (dict(turbulence=DrydenTurbulence(DrydenScales.low_altitude(100.0, "light"), (0, 0, 0))), "mean wind"),
])
def test_bad_plants_are_rejected(kwargs, field):
    args = dict(system=SYSTEM5, mean_wind=WIND)
    args.update(kwargs)
    with pytest.raises(ScenarioError, match=field):
        Plant(**args)


@pytest.mark.slow
def test_plant_is_not_the_controllers_model(towed):
    """The same flight through the 2-link, tension-only model (the controller's) ends elsewhere."""
    a = np.array([0.0, 1.5, 0.0])
    plant = Plant(SYSTEM5, WIND)
    _, frame = plant.step(plant.start(0.0, PM0, VG0, a, towed), a, a, 4.0)
    two = load_system("flight_test").with_links(2)
    model = simulate(two, PiecewiseLinearAcceleration(np.array([0.0, 4.0]), np.array([a, a]), PM0, VG0 - WIND,
                                                      np.array(WIND)),
                     4.0, model=CableModel(slack="tension_only"), initial=resample_cable(PM0, VG0, towed, 2),
                     rtol=1e-7, atol=1e-7).frame
    gap = np.linalg.norm(frame[position_columns("drogue")].to_numpy()[-1]
                         - model[position_columns("drogue")].to_numpy()[-1])
    assert 0.01 < gap < 5.0


def _scalar_path(plant, state, a0, a1, duration):
    """The plant's equations through the scalar right-hand side (plain floats, one state) with
    LSODA's own finite-difference Jacobian, as the plant integrated before its exact Jacobian."""
    n, t0 = plant.links, state.time

    def rhs(t, y):
        pm, vg, joints = y[:3], y[3:6], y[6:]
        winds = plant.turbulence.wind(np.vstack([pm, joints[:3 * n].reshape(n, 3)]), t)
        ddot = joint_accelerations(plant.system, plant.model, plant.mean_wind, pm, vg, joints, winds)
        return np.concatenate([vg, a0 + (a1 - a0) * (t - t0) / duration, joints[3 * n:], ddot])

    y0 = np.concatenate([state.mothership_position, state.mothership_velocity, state.cable.as_vector()])
    times = t0 + np.linspace(0.0, duration, int(round(duration / 0.1)) + 1)
    return solve_ivp(rhs, (t0, t0 + duration), y0, method="LSODA", t_eval=times, rtol=plant.rtol,
                     atol=plant.rtol).y


GUSTY = DrydenTurbulence(DrydenScales.low_altitude(120.0, "moderate"), WIND, seed=2)


def test_a_step_flies_as_the_scalar_path(towed):
    """At tight tolerance the plant (exact Jacobian, batched) and the scalar path fly the same."""
    plant = Plant(SYSTEM5, WIND, GUSTY, rtol=1e-10)
    a0, a1 = np.array([0.0, 1.0, 0.2]), np.array([-0.5, 0.3, 0.0])
    state = plant.start(0.0, PM0, VG0, a0, towed)
    _, frame = plant.step(state, a0, a1, 0.5)
    scalar = _scalar_path(plant, state, a0, a1, 0.5)
    for body, rows in (("mothership", scalar[:3]), ("joint3", scalar[12:15]), ("drogue", scalar[18:21])):
        flown = frame[position_columns(body)].to_numpy().T
        assert flown == pytest.approx(rows, rel=1e-8, abs=1e-6)
    joint3_velocity = frame[velocity_columns("joint3")].to_numpy().T
    assert joint3_velocity == pytest.approx(scalar[27:30], rel=1e-7, abs=1e-6)


@pytest.mark.parametrize("field, lag", [(GUSTY, 0.0), (GUSTY, 0.8), (None, 0.0),
                                        (DiscreteGust((1.0, 0.5, -3.0), 15.0, (1.0, 0.0, 0.0), tuple(PM0 - [10, 0, 0]),
                                                      WIND), 0.0)],
                         ids=["dryden", "dryden_lagged", "calm", "discrete"])
def test_the_plant_jacobian_is_exact(towed, monkeypatch, field, lag):
    """The Jacobian LSODA is given is the right-hand side's, to finite-difference accuracy."""
    caught = {}

    def catch(rhs, span, y0, **options):
        caught.update(rhs=rhs, jac=options["jac"], y0=y0, t=span[0])
        return solve_ivp(rhs, span, y0, **options)
    monkeypatch.setattr(plant_module, "solve_ivp", catch)
    plant = Plant(SYSTEM5, WIND, field, autopilot_lag=lag)
    plant.step(plant.start(0.0, PM0, VG0, np.array([0.1, 0.2, 0.0]), towed), [0.0, 1.0, 0.0], [0.5, 0.0, 0.0], 0.1)
    rhs, y0, t = caught["rhs"], caught["y0"] + 0.01 * np.sin(np.arange(caught["y0"].size)), 0.03
    jacobian = caught["jac"](t, y0)
    scale = np.maximum(1.0, np.abs(y0))
    central = np.column_stack([(rhs(t, y0 + 1e-6 * s * e) - rhs(t, y0 - 1e-6 * s * e)) / (2e-6 * s)
                               for s, e in zip(scale, np.eye(y0.size))])
    assert jacobian == pytest.approx(central, rel=1e-5, abs=1e-7 * np.abs(central).max())
    assert rhs(t, y0[:, None] + 0j * np.ones((1, 3))).real == pytest.approx(np.repeat(rhs(t, y0)[:, None], 3, 1),
                                                                           rel=1e-13, abs=1e-13)
