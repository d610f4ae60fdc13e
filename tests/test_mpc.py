"""Trajectory-generation problem: input checks before any solve, and typed solver failures."""
import os
import tempfile

import numpy as np
import pytest

from gekko_tow.errors import ScenarioError, SolveError
from gekko_tow.model.mathns import NUMPY
from gekko_tow.model.paths import ConstantGroundSpeedCircle, sample
from gekko_tow.model.system import load_system
from gekko_tow.optimisation.problem import MPCTuning, TrackingProblem
from gekko_tow.optimisation.trajectory import solve_trajectory

SYSTEM = load_system("flight_test")
CIRCLE = ConstantGroundSpeedCircle(100.0, 12.0, 100.0)


@pytest.fixture
def run_root(tmp_path, monkeypatch):
    """A private temp root, so GEKKO run folders of other processes cannot confuse the check."""
    root = tmp_path / "gekko_runs"
    root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(root))
    return root


def test_constant_ground_speed_circle_eqs_18_to_20():
    assert CIRCLE.period == pytest.approx(2 * np.pi * 100 / 12)
    p = sample(CIRCLE, [0.0, CIRCLE.period / 4])
    assert p[:, 0] == pytest.approx([100.0, 0.0, -100.0])
    assert p[:, 1] == pytest.approx([0.0, 100.0, -100.0], abs=1e-9)  # clockwise: North → East
    v = CIRCLE.velocity(0.0)
    assert v == pytest.approx([0.0, 12.0, 0.0])
    # velocity() is the derivative of position()
    h = 1e-6
    numeric = (np.array(CIRCLE.position(NUMPY, 3.0 + h)) - np.array(CIRCLE.position(NUMPY, 3.0 - h))) / (2 * h)
    assert numeric == pytest.approx(CIRCLE.velocity(3.0), abs=1e-6)


@pytest.mark.parametrize("kwargs, field", [
    (dict(duration=69.0), "duration"),
    (dict(duration=-70.0), "duration"),
    (dict(duration=2.0), "duration"),
    (dict(step=0.0), "step"),
    (dict(wind=(0.0, float("nan"), 0.0)), "wind"),
    (dict(wind=(0.0, 5.0)), "wind"),
    (dict(initial="guessed"), "initial"),
    (dict(initial="free", lead_in=3.0), "lead_in"),
    (dict(limits_on="wind"), "limits_on"),
    (dict(p_m0=(-79.0, 90.0, -157.0)), "v_m0"),
    (dict(p_m0=(-79.0, 90.0, -157.0), v_m0=(-10.0, -8.0, 0.0), initial="free"), "p_m0"),
    (dict(p_m0=(-79.0, 90.0), v_m0=(-10.0, -8.0, 0.0)), "p_m0"),
    (dict(p_m0=(-79.0, 90.0, -157.0), v_m0=(0.0, 0.0, 0.0)), "v_m0"),
])
def test_bad_problems_are_rejected_before_any_solve(kwargs, field, run_root):
    args = dict(system=SYSTEM, path=CIRCLE, wind=(0.0, 0.0, 0.0), duration=70.0)
    args.update(kwargs)
    with pytest.raises(ScenarioError, match=field):
        TrackingProblem(**args)
    assert list(run_root.iterdir()) == []


@pytest.mark.parametrize("kwargs, field", [
    (dict(nodes=1), "nodes"), (dict(mv_type=2), "mv_type"), (dict(cv_weight=0.0), "cv_weight"),
    (dict(dcost=-1.0), "dcost"),
    (dict(band_margin=0.6), "band_margin"), (dict(tr_init=3), "tr_init"), (dict(max_iter=0), "max_iter"),
    (dict(solver=2), "solver"), (dict(solver_options="mu_strategy adaptive"), "solver_options"),
    (dict(solver_options=("mu_strategy",)), "solver_options"), (dict(mv_dcost_slope=-0.1), "mv_dcost_slope"),
])
def test_bad_tuning_is_rejected(kwargs, field):
    with pytest.raises(ScenarioError, match=field):
        MPCTuning(**kwargs)


def test_paper_defaults_are_gekkos_discretisation():
    tuning = MPCTuning.paper_defaults()
    assert (tuning.nodes, tuning.mv_type, tuning.band_margin) == (2, 0, 0.0)
    assert MPCTuning.paper_defaults(dcost=0.0).dcost == 0.0


def test_ground_reading_limits_the_inertial_velocity_with_the_same_bands():
    air = TrackingProblem(SYSTEM, CIRCLE, (0.0, 5.0, 0.0), 70.0)
    ground = TrackingProblem(SYSTEM, CIRCLE, (0.0, 5.0, 0.0), 70.0, limits_on="ground")
    assert list(ground.cv_bands) == ["ground_speed", "ground_flight_path_angle", "course_rate"]
    assert list(ground.cv_bands.values()) == list(air.cv_bands.values())


def test_bad_paths_are_rejected():
    with pytest.raises(ScenarioError, match="radius"):
        ConstantGroundSpeedCircle(-100.0, 12.0, 100.0)
    with pytest.raises(ScenarioError, match="ground_speed"):
        ConstantGroundSpeedCircle(100.0, 0.0, 100.0)


@pytest.mark.slow
def test_iteration_starved_solve_raises_typed_error_and_cleans_up(run_root):
    problem = TrackingProblem(SYSTEM, CIRCLE, (0.0, 5.0, 0.0), 20.0)
    with pytest.raises(SolveError) as caught:
        solve_trajectory(problem, MPCTuning(max_iter=3))
    err = caught.value
    assert "Maximum Number of Iterations" in err.status
    assert err.iterations is not None and err.iterations >= 3
    assert err.run_folder.startswith(str(run_root)) and not os.path.exists(err.run_folder)
    assert list(run_root.iterdir()) == []


@pytest.mark.slow
def test_interrupted_or_broken_builds_leave_no_run_folder(run_root, monkeypatch):
    """A GEKKO model creates its folder when constructed: Ctrl-C during the kept presolve, or a
    guess that cannot be loaded, must still leave nothing behind."""
    import gekko_tow.optimisation.backends.gekko.transcription as mpc
    from gekko_tow.optimisation.guess import Guess, initial_guess

    problem = TrackingProblem(SYSTEM, CIRCLE, (0.0, 0.0, 0.0), 12.0)
    guess = initial_guess(problem)

    def interrupted(m, **kwargs):
        raise KeyboardInterrupt
    with monkeypatch.context() as patch:
        patch.setattr(mpc, "solve", interrupted)
        with pytest.raises(KeyboardInterrupt):
            solve_trajectory(problem, guess=guess)
    assert list(run_root.iterdir()) == []
    broken = Guess(guess.start, guess.frame, guess.accelerations[:, :3])
    with pytest.raises(Exception):
        solve_trajectory(problem, guess=broken)
    assert list(run_root.iterdir()) == []
