"""Initial state and whole-horizon guess: steady tow and fly_along for open paths, fly_in for circles."""
import numpy as np
import pytest

from gekko_tow.model.cable import joint_forces
from gekko_tow.model.forces import CableModel
from gekko_tow.model.mathns import NUMPY
from gekko_tow.model.mothership import LoiterCircle
from gekko_tow.model.paths import ConstantGroundSpeedCircle, OrbitToStraight, StraightToOrbit, sample
from gekko_tow.model.system import load_system
from gekko_tow.model.table import TIME, cable_bodies, position_columns, stretch_column, velocity_columns
from gekko_tow.optimisation.guess import fly_along, fly_in
from gekko_tow.optimisation.problem import TrackingProblem
from gekko_tow.simulation.equilibrium import steady_tow
from gekko_tow.simulation.integrator import simulate

SYSTEM = load_system("flight_test")
MODEL = CableModel(slack="tension_only")


@pytest.mark.parametrize("velocity, wind", [((-12.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
                                            ((-12.0, 0.0, 0.0), (0.0, 5.0, 0.0)),
                                            ((6.0, 9.0, 0.0), (1.0, -3.0, 0.0))])
def test_steady_tow_puts_the_drogue_on_target_in_equilibrium(velocity, wind):
    target = np.array([-30.0, 100.0, -100.0])
    state = steady_tow(SYSTEM, MODEL, target, velocity, wind)
    assert np.abs(state.cable.positions[-1] - target).max() < 1e-9
    assert state.mothership_air_velocity == pytest.approx(np.array(velocity) - np.array(wind))
    assert np.all(state.cable.velocities == np.array(velocity))
    assert state.mothership_position[2] < target[2] - 30.0  # the mothership flies well above
    forces = joint_forces(NUMPY, SYSTEM, MODEL, tuple(state.mothership_position), tuple(velocity),
                          [tuple(p) for p in state.cable.positions],
                          [tuple(v) for v in state.cable.velocities], tuple(wind))
    weight = (SYSTEM.cable.mass + SYSTEM.drogue.mass) * SYSTEM.atmosphere.gravity
    assert np.abs(np.array(forces.joint)).max() < 1e-9 * weight  # unaccelerated: forces balance


def _check_guess(problem, max_error):
    guess = fly_along(problem)
    times = problem.solve_times
    frame = guess.frame
    assert len(frame) == len(times) and guess.accelerations.shape == (3, len(times))
    assert np.all(frame[TIME].to_numpy() == times)
    drogue = frame[position_columns("drogue")].to_numpy()
    assert np.abs(drogue[0] - sample(problem.path, times[0])).max() < 1e-9
    assert np.abs(guess.start.cable.positions[-1] - drogue[0]).max() < 1e-9
    assert frame[position_columns("mothership")].to_numpy()[0] == pytest.approx(guess.start.mothership_position)
    assert frame[velocity_columns("mothership")].to_numpy()[0] == pytest.approx(
        problem.path.velocity(times[0]))  # steady tow: the mothership flies the drogue's velocity
    for j in range(1, SYSTEM.cable.links + 1):  # a taut, physical cable all along
        assert np.abs(frame[stretch_column(j)].to_numpy()).max() < 0.05 * SYSTEM.cable.link_length
    error = np.linalg.norm(drogue - sample(problem.path, times).T, axis=1)
    assert error.max() < max_error
    return guess


def test_fly_along_tow_in_without_wind():
    # Measured: the drogue stays within 14.2 m of the path; the offset that leads it straight
    # is too wide on the circle, where the steady orbit has the mothership nearer the drogue's.
    guess = _check_guess(TrackingProblem(SYSTEM, StraightToOrbit(), (0.0, 0.0, 0.0), 80.0,
                                         cable_model=MODEL), 16.0)
    assert np.abs(guess.accelerations).max() < 3.0  # smooth: the heading's kink is not flown


def test_fly_along_tow_out_in_wind_with_a_lead_in():
    # Measured 23.7 m (the system leaves a straight tow while the drogue is already turning).
    problem = TrackingProblem(SYSTEM, OrbitToStraight(), (0.0, 5.0, 0.0), 80.0, cable_model=MODEL,
                              initial="free", lead_in=10.0)
    guess = _check_guess(problem, 30.0)
    assert guess.frame[TIME].iloc[0] == -10.0


def test_a_problem_flown_again_gets_the_kept_flight_as_its_own_copy():
    """The second fly-along of one problem is the first's, not flown again, and a caller's changes
    to it reach no other caller."""
    from gekko_tow.optimisation import guess

    problem = TrackingProblem(SYSTEM, StraightToOrbit(), (0.0, 2.0, 0.0), 20.0, cable_model=MODEL)
    first = fly_along(problem)
    kept = guess._flown_along.cache_info()
    again = fly_along(problem)
    assert guess._flown_along.cache_info().hits == kept.hits + 1  # kept, not flown again
    assert again.frame.equals(first.frame) and np.array_equal(again.accelerations, first.accelerations)
    first.frame.iloc[:, 1] = np.nan
    first.accelerations[:] = np.nan
    third = fly_along(problem)
    assert third.frame.equals(again.frame) and np.isfinite(third.accelerations).all()


def test_a_loiter_moved_in_wind_flies_the_same_flight_moved():
    """What fly_in's correction stands on: in a uniform wind and air, moving the loiter and the cable
    by d moves the whole flight by d (measured: 7·10⁻⁸ m apart at rtol 10⁻⁸ over 30 s)."""
    wind, shift = np.array([0.0, 5.0, 0.0]), np.array([30.0, -20.0, 10.0])

    def flown(offset):
        loiter = LoiterCircle((offset[0], offset[1]), 60.0, 160.0 - offset[2], 15.0, wind)
        frame = simulate(SYSTEM, loiter, 30.0, model=MODEL, output_step=1.0).frame  # from the quasi-static cable
        return np.hstack([frame[position_columns(b)].to_numpy() for b in cable_bodies(SYSTEM.cable.links)])

    here, moved = flown(np.zeros(3)), flown(shift)
    assert np.abs(moved - (here + np.tile(shift, SYSTEM.cable.links + 1))).max() < 1e-5


def test_the_fly_in_puts_the_drogue_on_the_path_in_wind():
    circle = ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
    problem = TrackingProblem(SYSTEM, circle, (0.0, 5.0, 0.0), 12.0)
    guess, uncorrected = fly_in(problem), fly_in(problem, correct=False)
    zero = int(np.argmin(np.abs(problem.solve_times)))
    at_zero = guess.frame[position_columns("drogue")].to_numpy()[zero]
    assert at_zero == pytest.approx(sample(circle, [0.0])[:, 0], abs=1e-9)
    miss = uncorrected.frame[position_columns("drogue")].to_numpy()[zero] - at_zero
    assert np.linalg.norm(miss) > 1.0  # the wind carried the uncorrected drogue off its start
    assert np.array_equal(guess.accelerations, uncorrected.accelerations)
    assert guess.start.mothership_position == pytest.approx(uncorrected.start.mothership_position - miss)
