"""The two back ends solve one problem: the CasADi namespace gives the shared forces' values, the
transcription is GEKKO's, a short case agrees in Φ and trajectory, and failures are the same
typed errors."""
import casadi as ca
import numpy as np
import pytest

import gekko_tow as gt
from gekko_tow.model.cable import joint_forces
from gekko_tow.model.mathns import NUMPY
from gekko_tow.model.table import position_columns
from gekko_tow.optimisation.backends.casadi.mathns import CASADI
from gekko_tow.optimisation.transcription import collocation_matrix, first_order, lobatto, mv_weights, param_at_nodes

SYSTEM = gt.load_system("flight_test")
CIRCLE = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
WIND = (0.0, 5.0, 0.0)


@pytest.mark.parametrize("links", [2, 5])
def test_the_casadi_namespace_gives_the_shared_forces(links):
    """joint_forces through CasADi symbols, evaluated, equals joint_forces through numpy (1e-12)."""
    system, model = SYSTEM.with_links(links), gt.CableModel(slack="tension_only")
    rng = np.random.default_rng(links)
    pm, vm = np.array([0.0, 0.0, -160.0]), np.array([12.0, -3.0, 1.0])
    pos = pm + np.cumsum(rng.normal([-10, 2, 20], 2.0, (links, 3)), axis=0)
    vel = vm + rng.normal(0, 1.0, (links, 3))
    winds = rng.normal(0, 3.0, (links + 1, 3))
    x = ca.SX.sym("x", 6 + 6 * links)
    w = ca.SX.sym("w", 3 * (links + 1))
    split = lambda v, k, at: [tuple(v[at + 3 * j + i] for i in range(3)) for j in range(k)]
    jw = split(w, links + 1, 0)
    forces = joint_forces(CASADI, system, model, tuple(x[i] for i in range(3)), tuple(x[3 + i] for i in range(3)),
                          split(x, links, 6), split(x, links, 6 + 3 * links), jw[0], jw)
    f = ca.Function("f", [x, w], [ca.vertcat(*[c for j in forces.joint for c in j], *forces.tension)])
    got = np.asarray(f(np.concatenate([pm, vm, pos.ravel(), vel.ravel()]), winds.ravel())).ravel()
    ref = joint_forces(NUMPY, system, model, tuple(pm), tuple(vm), [tuple(p) for p in pos], [tuple(v) for v in vel],
                       tuple(winds[0]), [tuple(v) for v in winds])
    expected = np.concatenate([np.ravel(ref.joint), np.ravel(ref.tension)])
    assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_the_transcription_is_gekkos_collocation():
    """Lobatto points and X − x₀ = h M Ẋ exact for polynomials up to degree NODES − 1; the
    reference trajectory reproduces APM's implicit-Euler values (TAU = 4, Δt = 2: 2, 3.333)."""
    assert lobatto(4)[1:3] == pytest.approx([0.2763932, 0.7236068])
    for nodes in (2, 3, 4, 5):
        tau = lobatto(nodes)[1:]
        m = collocation_matrix(nodes)
        for degree in range(1, nodes):
            assert m @ (degree * tau ** (degree - 1)) == pytest.approx(tau ** degree)
    assert first_order(0.0, 6.0, 4.0, np.array([0.0, 2.0, 4.0]), 2).ravel() == pytest.approx([2.0, 10 / 3])
    assert mv_weights(4, 1)[:, 1] == pytest.approx(lobatto(4)[1:])
    assert param_at_nodes(np.array([0.1, 1.0, 1.0]), 3).tolist() == [[0.1, 1.0], [1.0, 1.0]]


def test_extend_is_refused_on_casadi_before_any_work():
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, (0.0, 0.0, 0.0), 4.0)
    with pytest.raises(gt.ScenarioError, match="backend = 'casadi'"):
        gt.solve_trajectory(problem, gt.MPCTuning(backend="casadi"), extend=gt.altitude_floor(50.0))
    with pytest.raises(gt.ScenarioError, match="MPCTuning.solver = 1"):
        gt.MPCTuning(backend="casadi", solver=1)


@pytest.fixture(scope="module")
def short_pair():
    """A 12 s orbit in 5 m/s wind from the library's fly-in, on both back ends."""
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, WIND, 12.0)
    guess = gt.initial_guess(problem)
    return {name: gt.solve_trajectory(problem, gt.MPCTuning(backend=name), guess=guess)
            for name in ("gekko", "casadi")}


@pytest.mark.slow
def test_a_short_case_agrees_on_both_back_ends(short_pair):
    gekko, casadi = short_pair["gekko"], short_pair["casadi"]
    assert casadi.objective_parts["tracking"] == pytest.approx(gekko.objective_parts["tracking"], rel=1e-2)
    assert casadi.objective == pytest.approx(gekko.objective, rel=1e-2)
    drogue = position_columns("drogue")
    gap = np.linalg.norm(casadi.frame[drogue].to_numpy() - gekko.frame[drogue].to_numpy(), axis=1)
    assert gap.max() < 0.1  # m, on every time point
    assert casadi.replay.drift_m < gt.DRIFT_LIMIT_M and casadi.report.status == "Optimal Solution Found"
    assert casadi.tuning.backend == "casadi" and casadi.report.run_folder is None


@pytest.mark.slow
def test_a_forced_failure_on_casadi_is_a_solve_error():
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, WIND, 12.0)
    with pytest.raises(gt.SolveError) as caught:
        gt.solve_trajectory(problem, gt.MPCTuning(backend="casadi", max_iter=2))
    assert "Maximum_Iterations_Exceeded" in caught.value.status and caught.value.iterations == 2
    assert "CasADi/IPOPT" in caught.value.log


@pytest.mark.slow
@pytest.mark.parametrize("name", ["gekko", "casadi"])
def test_a_limit_breaking_optimum_is_limits_violated_on_both(name):
    """With the dead-bands' weight cut to 1e-2 the optimiser trades V_a for tracking."""
    problem = gt.TrackingProblem(SYSTEM, CIRCLE, WIND, 12.0)
    with pytest.raises(gt.LimitsViolated) as caught:
        gt.solve_trajectory(problem, gt.MPCTuning(backend=name, cv_weight=1e-2))
    assert any(v.quantity == "airspeed" for v in caught.value.violations)
    assert caught.value.result.tuning.backend == name


@pytest.mark.parametrize("command", ["solve", "fly", "sweep"])
def test_an_unknown_back_end_is_refused_in_one_line(capsys, command):
    from gekko_tow.interface import cli

    target = "sweep.toml" if command == "sweep" else "sec5a_wind0_free"
    assert cli.main([command, target, "--backend", "apm"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "--backend" in err and "casadi" in err


def _shipped(*parts):
    from importlib import resources
    return resources.files("gekko_tow.models").joinpath(*parts)


def test_a_sweep_on_the_compiled_back_end_is_another_sweep():
    sweep = gt.load_sweep(_shipped("sweeps", "wind_radius.toml"))
    casadi = sweep.on_backend("casadi")
    assert casadi.definition != sweep.definition
    assert all(c.scenario.tuning.backend == "casadi" for c in casadi.cases if c.scenario is not None)
    assert all(c.scenario.tuning.backend == "gekko" for c in sweep.cases if c.scenario is not None)


def test_a_scenario_file_names_its_back_end(tmp_path):
    text = _shipped("scenarios", "sec5a_wind0_free.toml").read_text(encoding="utf-8")
    assert "[tuning]" not in text
    (tmp_path / "case.toml").write_text(text + '\n[tuning]\nbackend = "casadi"\n', encoding="utf-8")
    assert gt.load_scenario(str(tmp_path / "case.toml")).tuning.backend == "casadi"
    (tmp_path / "bad.toml").write_text(text + '\n[tuning]\nbackend = "apm"\n', encoding="utf-8")
    with pytest.raises(gt.ScenarioError, match="tuning.backend"):
        gt.load_scenario(str(tmp_path / "bad.toml"))
