"""solve(): verified successes, every failure mode as SolveError, and no run folder left behind."""

import concurrent.futures
import glob
import itertools
import os
import pickle
import sys
import tempfile

import numpy as np
import pytest

from gekko_tow.errors import SolveError, SolverTimeLimit
from gekko_tow.optimisation.backends.gekko.runner import SolveReport, new_model, solve

_names = itertools.count()


def unique_name(tag: str) -> str:
    """Model names unique per test, so leftover folders can be found by suffix."""
    return f"ts_{tag}_{os.getpid()}_{next(_names)}"


def leftovers(name: str) -> list[str]:
    """Run folders GEKKO made for this model name (mkdtemp(suffix=name)) that still exist."""
    return glob.glob(os.path.join(tempfile.gettempdir(), f"*{name}"))


def quadratic(name: str, a: float = 3.0):
    """min (x-a)^2 + (y+1)^2 + x*y from (0, 0): a convex quadratic with a hand-computable optimum."""
    m = new_model(name)
    x, y = m.Var(0), m.Var(0)
    m.Minimize((x - a) ** 2 + (y + 1) ** 2 + x * y)
    return m, x, y


def quadratic_optimum(a: float) -> float:
    # Stationarity: 2(x-a) + y = 0 and 2(y+1) + x = 0  =>  x = (4a+2)/3, y = 2a - 2x.
    x = (4 * a + 2) / 3
    y = 2 * a - 2 * x
    return (x - a) ** 2 + (y + 1) ** 2 + x * y


def test_feasible_solve_reports_and_removes_folder(capsys):
    name = unique_name("ok")
    m, x, y = quadratic(name)
    folder = m._path
    report = solve(m)
    assert isinstance(report, SolveReport)
    assert report.iterations > 0
    assert report.objective == pytest.approx(-22 / 3, abs=1e-6)
    assert report.objective == pytest.approx(quadratic_optimum(3.0), abs=1e-6)
    assert x.value[0] == pytest.approx(14 / 3, abs=1e-6)
    assert y.value[0] == pytest.approx(-10 / 3, abs=1e-6)
    assert report.status == "Optimal Solution Found"
    assert report.solver_time_s > 0 and report.wall_time_s >= report.solver_time_s
    assert report.run_folder is None
    assert not os.path.exists(folder)
    assert leftovers(name) == []
    assert capsys.readouterr().out == ""  # the solver log was captured, not printed


def test_apopt_iterations_come_from_options():
    # APOPT prints no IPOPT summary; the count comes from m.options.ITERATIONS instead.
    m, _, _ = quadratic(unique_name("apopt"))
    m.options.SOLVER = 1
    report = solve(m)
    assert report.iterations > 0
    assert report.status == "Successful solution"
    assert report.objective == pytest.approx(-22 / 3, abs=1e-6)


def test_keep_folder_keeps_it():
    name = unique_name("keep")
    m, _, _ = quadratic(name)
    try:
        report = solve(m, keep_folder=True)
        assert report.run_folder == m._path
        assert os.path.isfile(os.path.join(report.run_folder, "results.json"))
    finally:
        m.cleanup()
    assert leftovers(name) == []


def test_model_with_removed_folder_is_refused():
    m, _, _ = quadratic(unique_name("again"))
    solve(m)
    with pytest.raises(ValueError, match="keep_folder=True"):
        solve(m)


def assert_failed_cleanly(err: SolveError, name: str) -> None:
    assert name in err.run_folder
    assert not err.folder_kept
    assert not os.path.exists(err.run_folder)
    assert leftovers(name) == []
    assert "@error" in err.log or isinstance(err, SolverTimeLimit)
    text = str(err)
    assert "\n" not in text
    assert err.status in text and err.run_folder in text and "removed" in text


def test_infeasible_raises():
    name = unique_name("infeas")
    m = new_model(name)
    x = m.Var(0)
    m.Equation(x >= 2)
    m.Equation(x <= 1)
    with pytest.raises(SolveError) as info:
        solve(m)
    err = info.value
    assert "local infeasibility" in err.status
    assert isinstance(err.iterations, int) and err.iterations > 0
    assert f"iterations: {err.iterations}" in str(err)
    assert_failed_cleanly(err, name)


def test_apm_model_error_raises_with_reason():
    # APM rejects the model before IPOPT runs: no EXIT line, so the status is APM's reason.
    name = unique_name("apm")
    m = new_model(name)
    x = m.Var(1)
    m.Equation(x + 1)
    with pytest.raises(SolveError) as info:
        solve(m)
    err = info.value
    assert err.status == "Equation Definition: Equation without an equality (=) or inequality (>,<)"
    assert err.iterations is None and err.objective is None
    assert_failed_cleanly(err, name)


def test_iteration_limit_raises():
    name = unique_name("iter")
    m = new_model(name)
    x, y = m.Var(-1.2), m.Var(1.0)
    m.Minimize(100 * (y - x**2) ** 2 + (1 - x) ** 2)  # Rosenbrock: ~20 iterations needed
    with pytest.raises(SolveError) as info:
        solve(m, max_iter=1)
    err = info.value
    assert err.status == "Maximum Number of Iterations Exceeded"
    assert err.iterations == 1
    assert err.objective is not None and err.objective > 0
    assert_failed_cleanly(err, name)


@pytest.mark.parametrize("kind", ["reciprocal", "sqrt"])
def test_invalid_number_raises(kind):
    name = unique_name(kind)
    m = new_model(name)
    if kind == "reciprocal":
        x = m.Var(0)
        m.Minimize(1 / x + x)
    else:
        x = m.Var(-1)
        m.Minimize(m.sqrt(x) + x**2)
    with pytest.raises(SolveError) as info:
        solve(m)
    err = info.value
    assert err.status == "Invalid number in NLP function or derivative detected"
    assert err.iterations == 0
    assert_failed_cleanly(err, name)


def test_time_limit_raises():
    # This problem needs ~150 IPOPT iterations (seconds); APM is killed at 0.3 s.
    name = unique_name("time")
    m = new_model(name)
    m.time = np.linspace(0, 10, 200)
    xs = [m.Var(1) for _ in range(5)]
    u = m.MV(0, lb=-1, ub=1)
    u.STATUS = 1
    for i, x in enumerate(xs):
        m.Equation(x.dt() == -x * (i + 1) * 0.1 + u * m.sin(x) + xs[i - 1] ** 2 * 0.01)
    m.Minimize(sum((x - 0.5) ** 2 for x in xs))
    m.options.IMODE = 6
    with pytest.raises(SolverTimeLimit) as info:
        solve(m, max_time=0.3)
    err = info.value
    assert "time limit" in err.status and "0.3" in err.status
    if "stopped by APM" not in err.status:  # GEKKO killed APM at 0.3 s and discarded its output
        assert err.iterations is None and err.objective is None
    # else APM's own MAX_TIME check won the race (seen on a slow host) and its output is the log's
    assert np.all(np.asarray(xs[0].value.value) == 1)  # still the guess: no partial iterate loaded
    assert_failed_cleanly(err, name)


def test_solve_error_pickles():
    err = SolverTimeLimit("time limit (1 s)", None, "/tmp/x", False, None, "log")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is SolverTimeLimit
    assert (back.status, back.run_folder, back.log, str(back)) == (err.status, "/tmp/x", "log", str(err))


def solve_quadratic(a: float) -> tuple[float, int, str]:
    m, _, _ = quadratic(unique_name("pool"), a)
    report = solve(m)
    return report.objective, report.iterations, m._path


def solve_infeasible(_: int) -> None:
    m = new_model(unique_name("poolfail"))
    x = m.Var(0)
    m.Equation(x >= 2)
    m.Equation(x <= 1)
    solve(m)


def test_concurrent_process_solves():
    params = [1.0, 2.0, 3.0, 4.0]
    with concurrent.futures.ProcessPoolExecutor(2) as pool:
        results = list(pool.map(solve_quadratic, params))
        with pytest.raises(SolveError) as info:
            pool.submit(solve_infeasible, 0).result()
    assert "local infeasibility" in info.value.status
    assert not os.path.exists(info.value.run_folder)
    folders = [folder for _, _, folder in results]
    assert len(set(folders)) == len(folders)
    for a, (objective, _, folder) in zip(params, results):
        assert objective == pytest.approx(quadratic_optimum(a), abs=1e-6)
        assert not os.path.exists(folder)


def rosenbrock(name: str, start: float, offset: float):
    """Rosenbrock plus a constant: optimum ``offset`` at (1, 1), iteration count set by ``start``."""
    m = new_model(name)
    x, y = m.Var(start), m.Var(1.0)
    m.Minimize(100 * (y - x**2) ** 2 + (1 - x) ** 2 + offset)
    return m


def test_concurrent_thread_solves_keep_logs_apart(capsys):
    # Models are built serially (GEKKO's expression counter is not thread-safe) and solved
    # in threads.  Mixed-up logs would change the parsed iteration counts (which differ by
    # start point) or leak output to the real stdout.
    cases = [(-1.2, 1.0), (-1.5, 2.0), (0.5, 3.0), (2.0, 4.0)]
    serial = [solve(rosenbrock(unique_name("serial"), *case)).iterations for case in cases]
    assert len(set(serial)) > 1
    stdout = sys.stdout
    models = [rosenbrock(unique_name("thread"), *case) for case in cases * 3]
    with concurrent.futures.ThreadPoolExecutor(2) as pool:
        threaded = list(pool.map(solve, models))
    assert sys.stdout is stdout
    assert capsys.readouterr().out == ""
    for i, report in enumerate(threaded):
        (_, offset), iterations = cases[i % 4], serial[i % 4]
        assert report.objective == pytest.approx(offset, abs=1e-6)
        assert report.iterations == iterations
    assert all(not os.path.exists(m._path) for m in models)
