"""The lumped-mass cable: statics with known answers, and GEKKO ≡ numpy forces."""
import numpy as np
import pytest

from gekko_tow.errors import SimulationError
from gekko_tow.model.cable import (
    joint_accelerations,
    joint_forces,
    joint_masses,
    stacked_joint_forces,
    straight_line_accelerations,
)
from gekko_tow.model.forces import CableModel
from gekko_tow.model.mathns import SCALAR
from gekko_tow.model.mothership import PiecewiseLinearAcceleration
from gekko_tow.model.system import load_system
from gekko_tow.model.table import MACH
from gekko_tow.optimisation.backends.gekko.mathns import GekkoMath
from gekko_tow.optimisation.backends.gekko.runner import new_model, solve
from gekko_tow.simulation.equilibrium import quasi_static_cable
from gekko_tow.simulation.integrator import simulate


@pytest.mark.parametrize("links", [1, 2, 5])
def test_hanging_cable_stretches_by_the_weight_below(links):
    """No wind, no motion: joints straight below, link j stretched by W_below / (EA/ℓ0)."""
    system = load_system("flight_test").with_links(links)
    top = np.array([3.0, -2.0, -150.0])
    state = quasi_static_cable(system, CableModel(), top, (0, 0, 0), (0, 0, 0))
    masses = joint_masses(system)
    g, k, rest = system.atmosphere.gravity, system.cable.link_stiffness, system.cable.link_length
    depth = 0.0
    for j in range(links):
        depth += rest + sum(masses[j:]) * g / k
        assert state.positions[j] == pytest.approx(top + [0, 0, depth], abs=1e-9)
    y = np.concatenate([state.positions.ravel(), state.velocities.ravel()])
    assert np.abs(joint_accelerations(system, CableModel(), (0, 0, 0), top, np.zeros(3), y)).max() < 1e-9


def test_steady_tow_trails_behind_and_below():
    system = load_system("flight_test")
    state = quasi_static_cable(system, CableModel(), (0, 0, -100), (14, 0, 0), (0, 0, 0))
    drogue = state.positions[-1]
    assert drogue[0] < -20 and drogue[2] > -100 and abs(drogue[1]) < 1e-9


def _random_state(rng, links):
    positions = np.cumsum(rng.normal([-25, 5, 25], 8, size=(links, 3)), axis=0) / links * 2
    velocities = rng.normal([12, 3, 0], 3, size=(links, 3))
    return positions, velocities


@pytest.mark.parametrize("lift", ["crossflow", "printed"])
@pytest.mark.parametrize("slack", ["linear", "tension_only"])
def test_gekko_and_numpy_accelerations_agree(lift, slack):
    """The same force source, evaluated by numpy and by APM, at random states.

    One link is deliberately slack to exercise the spring law on both sides.
    """
    rng = np.random.default_rng(7)
    system = load_system("flight_test").with_links(3)
    model = CableModel(lift=lift, slack=slack)
    wind = (0.4, -3.0, 0.2)
    pm, vm = np.array([0.0, 0.0, -120.0]), np.array([13.0, -2.0, 0.5])
    for trial in range(3):
        positions, velocities = _random_state(rng, 3)
        positions[1] = positions[0] + 0.6 * (positions[1] - positions[0]) * (
            system.cable.link_length / np.linalg.norm(positions[1] - positions[0]))
        m = new_model("accel_check")
        m.options.IMODE = 1
        p = [tuple(m.Param(value=x) for x in row) for row in positions]
        v = [tuple(m.Param(value=x) for x in row) for row in velocities]
        forces = joint_forces(GekkoMath(m), system, model, tuple(m.Param(value=x) for x in pm),
                              tuple(m.Param(value=x) for x in vm), p, v, wind)
        acc = [[m.Var(value=0.0) for _ in range(3)] for _ in range(3)]
        for j, mass in enumerate(joint_masses(system)):
            for i in range(3):
                m.Equation(mass * acc[j][i] == forces.joint[j][i])
        m.options.OTOL = m.options.RTOL = 1e-10
        solve(m)
        gekko = np.array([[a.value[0] for a in row] for row in acc]).ravel()
        y = np.concatenate([positions.ravel(), velocities.ravel()])
        expected = joint_accelerations(system, model, wind, pm, vm, y)
        assert gekko == pytest.approx(expected, rel=1e-7, abs=1e-7)


@pytest.mark.parametrize("links", [1, 3, 14])
@pytest.mark.parametrize("slack", ["linear", "tension_only"])
def test_stacked_links_are_the_loop_over_links(links, slack):
    """Every link in one numpy pass gives the plain-float loop's forces, tensions, lengths and M_p,
    in a gust (a wind per joint) and in the constant wind; and the accelerations of a batch are
    its columns'."""
    rng = np.random.default_rng(links)
    system = load_system("flight_test").with_links(links)
    model = CableModel(slack=slack)
    wind = (0.4, -3.0, 0.2)
    pm, vm = np.array([0.0, 0.0, -120.0]), np.array([13.0, -2.0, 0.5])
    positions, velocities = _random_state(rng, links)
    gusts = np.array(wind) + rng.normal(0, 2, size=(links + 1, 3))
    for joint_wind in (None, gusts):
        loop = joint_forces(SCALAR, system, model, tuple(pm), tuple(vm), [tuple(r) for r in positions.tolist()],
                            [tuple(r) for r in velocities.tolist()], wind,
                            None if joint_wind is None else [tuple(w) for w in joint_wind.tolist()])
        stacked = stacked_joint_forces(system, model, np.vstack([pm, positions]), np.vstack([vm, velocities]),
                                       wind, joint_wind)
        for name in ("joint", "tension", "length", "mach_parallel"):
            assert np.array(getattr(stacked, name), dtype=float) == pytest.approx(
                np.array(getattr(loop, name)), rel=1e-12, abs=1e-12)
    y = np.concatenate([positions.ravel(), velocities.ravel()])
    batch = y[:, None] + rng.normal(0, 0.5, size=(y.size, 4))
    winds = gusts[:, :, None] + rng.normal(0, 0.5, size=(links + 1, 3, 4))
    columns = [joint_accelerations(system, model, wind, pm, vm, batch[:, k], winds[:, :, k]) for k in range(4)]
    assert joint_accelerations(system, model, wind, pm, vm, batch, winds) == pytest.approx(
        np.column_stack(columns), rel=1e-12, abs=1e-12)


def test_simulation_refuses_mach_numbers_beyond_the_friction_model():
    """C_f is eq. 5's low-Mach branch: a flight that reaches M_p = 0.4 is an error, not a result."""
    system = load_system("flight_test").with_links(1)
    fast = PiecewiseLinearAcceleration(np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([0.0, 0.0, -100.0]),
                                       np.array([150.0, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(SimulationError, match="Mach"):
        simulate(system, fast, 0.2, model=CableModel(slack="tension_only"), output_step=0.1)
    slow = PiecewiseLinearAcceleration(np.array([0.0, 1.0]), np.zeros((2, 3)), np.array([0.0, 0.0, -100.0]),
                                       np.array([12.0, 0.0, 0.0]), np.zeros(3))
    frame = simulate(system, slow, 0.2, model=CableModel(slack="tension_only"), output_step=0.1).frame
    assert 0.02 < frame[MACH].max() < 0.04  # M_p ≈ 12 m/s / 340 m/s along a trailing cable


@pytest.mark.parametrize("links", [1, 3, 20])
@pytest.mark.parametrize("model", [CableModel(), CableModel(lift="printed", slack="tension_only")],
                         ids=["linear", "printed-tension-only"])
def test_the_straight_line_is_the_plain_float_loop_bit_for_bit(links, model):
    """The traced accelerations of one state are the force functions' on plain floats, to the last
    bit, in the constant wind and in a gust: the same operations in the same order."""
    rng = np.random.default_rng(links)
    system = load_system("flight_test").with_links(links)
    wind = (0.4, -3.0, 0.2)
    pm, vm = np.array([0.0, 0.0, -120.0]), np.array([13.0, -2.0, 0.5])
    positions, velocities = _random_state(rng, links)
    y = np.concatenate([positions.ravel(), velocities.ravel()])
    masses = np.repeat(joint_masses(system), 3)
    for joint_wind in (None, np.array(wind) + rng.normal(0, 2, size=(links + 1, 3))):
        loop = joint_forces(SCALAR, system, model, tuple(pm), tuple(vm), [tuple(r) for r in positions.tolist()],
                            [tuple(r) for r in velocities.tolist()], wind,
                            None if joint_wind is None else [tuple(w) for w in joint_wind.tolist()])
        expected = np.array([c for f in loop.joint for c in f]) / masses
        assert np.array_equal(joint_accelerations(system, model, wind, pm, vm, y, joint_wind), expected)


@pytest.mark.parametrize("links", [1, 2, 5])
def test_the_straight_line_jacobian_is_the_complex_step(links):
    """The integrator's ∂ÿ/∂y, from the traced forces' forward derivatives, is the complex step's
    through the numpy forces, to rounding."""
    rng = np.random.default_rng(links)
    system = load_system("flight_test").with_links(links)
    model = CableModel(slack="tension_only")
    wind = (0.4, -3.0, 0.2)
    pm, vm = np.array([0.0, 0.0, -120.0]), np.array([13.0, -2.0, 0.5])
    positions, velocities = _random_state(rng, links)
    y = np.concatenate([positions.ravel(), velocities.ravel()])
    slopes = straight_line_accelerations(system, model, False, jacobian=True)
    analytic = np.array(slopes(y.tolist(), pm.tolist(), vm.tolist(), list(wind))).reshape(3 * links, 6 * links)
    step = 1e-20
    complex_step = joint_accelerations(system, model, wind, pm[:, None], vm[:, None],
                                       y[:, None] + 1j * step * np.eye(y.size)).imag / step
    assert analytic == pytest.approx(complex_step, rel=1e-12, abs=1e-12 * np.abs(complex_step).max())
