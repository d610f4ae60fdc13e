"""The gekko-tow command: help, one-line input errors (exit 2), failures that do not stop the
others (exit 1), Ctrl-C (exit 130) and end-to-end runs of solve, simulate and reproduce."""
import functools
import inspect
import io
import pickle
import re
import subprocess
import sys
import types
from pathlib import Path

import pandas as pd
import pytest
from test_scenario import LOITER, SHORT

import gekko_tow as gt
from gekko_tow.errors import LimitsViolated, SolveError
from gekko_tow.interface import cli
from gekko_tow.optimisation.report import OPTIMISATION_LOG, PRESOLVE_LOG
from gekko_tow.reporting import study
from gekko_tow.reporting.study import StudyResult
from gekko_tow.simulation.replay import DRIFT_LIMIT_M


def write(tmp_path, text, name):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def one_line_error(capsys, argv, code=2):
    """Run ``main(argv)``; it must exit ``code`` with one line on stderr and no traceback."""
    assert cli.main(argv) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("argv", [["--help"], ["reproduce", "--help"], ["solve", "--help"],
                                  ["simulate", "--help"]])
def test_help(capsys, argv):
    assert cli.main(argv) == 0
    assert capsys.readouterr().out.startswith("usage: gekko-tow")


def test_solve_help_lists_the_shipped_scenarios(capsys):
    cli.main(["solve", "--help"])
    assert "sec5a_wind5_free" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    ([], "required: COMMAND"),
    (["reproduce", "--bogus"], "unrecognized arguments: --bogus"),
    (["reproduce", "--jobs", "0"], "--jobs: 0 is out of range: must be an integer in [1, 64]"),
    (["reproduce", "--only", "sec3,sec9"], "unknown study sec9; available: sec3, sec5a"),
    (["reproduce", "--only", ","], "names no study"),
    (["solve"], "required: SCENARIO"),
    (["solve", "missing.toml"], "missing.toml: no such scenario file"),
    (["solve", "nope"], "no shipped scenario named 'nope'"),
    (["solve", "sec3_loiter"], "run it with gekko-tow simulate"),
    (["simulate", "sec5a_wind0_free"], "run it with gekko-tow solve"),
])
def test_input_errors_exit_2_in_one_line(capsys, argv, message):
    assert message in one_line_error(capsys, argv)


def test_malformed_scenario_exits_2_naming_the_field(tmp_path, capsys):
    path = write(tmp_path, SHORT.replace("radius = 100.0", 'radius = "big"'), "bad.toml")
    err = one_line_error(capsys, ["solve", path])
    assert err == f"gekko-tow solve: error: {path}: path.radius = 'big' is not a number\n"
    assert cli.main(["solve", path, "--verbose"]) == 2
    assert "Traceback" in capsys.readouterr().err
    assert not (tmp_path / "results").exists()


def test_module_entry_point_exit_codes(tmp_path):
    run = lambda *argv: subprocess.run([sys.executable, "-m", "gekko_tow", *argv], cwd=tmp_path,
                                       capture_output=True, text=True, timeout=120)
    done = run("solve", "missing.toml")
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == "gekko-tow solve: error: missing.toml: no such scenario file\n"
    assert run("--help").returncode == 0


def test_solver_failure_exits_1_with_status(tmp_path, capsys, monkeypatch):
    log = f"{PRESOLVE_LOG}\npresolve output\n{OPTIMISATION_LOG}\nEXIT: Converged to a point of local infeasibility."

    def fail(problem, tuning, keep_folder):
        raise SolveError("Converged to a point of local infeasibility. Problem may be infeasible",
                         57, "/tmp/tmpabc_tow_mpc", log=log)
    monkeypatch.setattr(cli, "solve_trajectory", fail)
    out = tmp_path / "out"
    err = one_line_error(capsys, ["solve", write(tmp_path, SHORT, "short.toml"), "--out", str(out)], 1)
    assert "local infeasibility" in err and "iterations: 57" in err and "/tmp/tmpabc_tow_mpc" in err
    # The README's promise: the solver's log and the failure's summary, under _FAILED_ names; no scratch left.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "short.toml"]
    assert sorted(p.name for p in out.iterdir()) == [
        "short_FAILED_solver.log", "short_FAILED_summary.csv", "short_FAILED_summary.md"]
    assert (out / "short_FAILED_solver.log").read_text(encoding="utf-8") == log
    row = pd.read_csv(out / "short_FAILED_summary.csv").iloc[0]
    assert (row["failed_in"], row["iterations"], row["status"]) == (
        "optimisation", 57, "Converged to a point of local infeasibility. Problem may be infeasible")
    summary = (out / "short_FAILED_summary.md").read_text(encoding="utf-8")
    assert summary.count("**NOT A SOLUTION.**") == 1 and "the optimisation failed" in summary


@pytest.mark.slow
@pytest.mark.parametrize("max_iter, phase", [(3, "presolve"), (20, "optimisation")])
def test_an_iteration_limit_writes_the_solver_log(tmp_path, capsys, max_iter, phase):
    """A real solve stopped by MAX_ITER (3: in the presolve; 20: in the optimisation, after the
    presolve's 19 or so) exits 1 and leaves the whole solver log, each solve under its heading."""
    out = tmp_path / "out"
    scenario = write(tmp_path, f"{SHORT}\n[tuning]\nmax_iter = {max_iter}\n", "tiny.toml")
    err = one_line_error(capsys, ["solve", scenario, "--out", str(out)], 1)
    assert "Maximum Number of Iterations Exceeded" in err and f"iterations: {max_iter}," in err
    assert sorted(p.name for p in out.iterdir()) == [
        "tiny_FAILED_solver.log", "tiny_FAILED_summary.csv", "tiny_FAILED_summary.md"]
    log = (out / "tiny_FAILED_solver.log").read_text(encoding="utf-8")
    assert log.startswith(PRESOLVE_LOG) and (OPTIMISATION_LOG in log) == (phase == "optimisation")
    assert log.count("EXIT: Maximum Number of Iterations Exceeded.") == 1
    assert pd.read_csv(out / "tiny_FAILED_summary.csv")["failed_in"].tolist() == [phase]


def test_the_studies_follow_the_protocol():
    studies = cli.available_studies()
    assert {"sec3", "sec5a"} <= set(studies)
    for name, module_name in studies.items():
        module = __import__(module_name, fromlist=["run"])
        assert isinstance(module.TITLE, str) and module.TITLE
        params = inspect.signature(module.run).parameters
        assert params["quick"].kind is params["jobs"].kind is inspect.Parameter.KEYWORD_ONLY
        assert params["quick"].default is False and params["jobs"].default == 1


def fake_study(name, behaviour):
    """A study module whose run() succeeds with a figure, fails a case, crashes or is interrupted."""
    module = types.ModuleType(f"fake_{name}")
    module.TITLE = f"Fake study {name}"

    def run(out_dir, *, quick=False, jobs=1):
        out_dir.mkdir()
        if behaviour == "crash":
            raise RuntimeError("integrator blew up")
        if behaviour == "interrupt":
            raise KeyboardInterrupt
        (out_dir / f"{name}_fig.png").write_bytes(b"png")
        failures = ["case_b: solve failed: Maximum Number of Iterations Exceeded"] \
            if behaviour == "case fails" else []
        markdown = f"# {name} results\n\n## Claims\n\n- holds\n\n![fig]({name}_fig.png)\n"
        return StudyResult(name, pd.DataFrame({"x": [1]}), markdown, [f"{name}_fig.png"],
                           not failures, failures)

    module.run = run
    return module


@pytest.fixture
def studies(monkeypatch):
    def install(**behaviours):
        for name, behaviour in behaviours.items():
            monkeypatch.setitem(sys.modules, f"fake_{name}", fake_study(name, behaviour))
        monkeypatch.setattr(cli, "available_studies", lambda: {n: f"fake_{n}" for n in behaviours})
    return install


def links(report: Path) -> list:
    return re.findall(r"\]\(([^)]+)\)", report.read_text(encoding="utf-8"))


def test_reproduce_assembles_the_report(tmp_path, capsys, studies):
    studies(sec3="ok", sec5a="ok")
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--out", str(out)]) == 0
    report = out / "report.md"
    text = report.read_text(encoding="utf-8")
    assert text.startswith("# Reproducing Sun, Hedengren & Beard")
    assert "## sec3 results" in text and "### Claims" in text  # each study one level down
    assert text.index("## sec3 results") < text.index("## sec5a results")
    assert "![fig](sec5a/sec5a_fig.png)" in text
    assert all((out / link).exists() for link in links(report))
    assert "== sec5a: passed" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]  # no scratch directory left


def test_a_failing_study_does_not_stop_the_others(tmp_path, capsys, studies):
    studies(sec3="crash", sec5a="case fails", sec5b="ok")
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--out", str(out), "--only", "sec5b,sec3,sec5a"]) == 1
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "sec3: RuntimeError: integrator blew up" in text
    assert "sec5a: case_b: solve failed: Maximum Number of Iterations Exceeded" in text
    assert "## sec5b results" in text and (out / "sec5b" / "sec5b_fig.png").exists()
    assert not (out / "sec3").exists()
    printed = capsys.readouterr().out
    assert "== sec3: FAILED" in printed and "1 of 3 studies passed" in printed


def test_interrupt_leaves_the_output_directory_as_it_was(tmp_path, capsys, studies):
    studies(sec3="ok", sec5a="interrupt")
    out = tmp_path / "results"
    out.mkdir()
    (out / "report.md").write_text("previous run", encoding="utf-8")
    assert cli.main(["reproduce", "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "interrupted" in err
    assert [p.name for p in tmp_path.iterdir()] == ["results"]
    assert [p.name for p in out.iterdir()] == ["report.md"]
    assert (out / "report.md").read_text(encoding="utf-8") == "previous run"


def test_simulate_writes_trajectory_metrics_and_figures(tmp_path, capsys):
    periodic = LOITER.replace("duration = 4.0\noutput_step = 0.5",
                              "until_periodic = true\ntolerance = 0.5\noutput_step = 0.5")
    out = tmp_path / "out"
    assert cli.main(["simulate", write(tmp_path, periodic, "lap.toml"), "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "lap_orbit.csv", "lap_orbit.md", "lap_orbits.png", "lap_time_histories.png",
        "lap_trajectory.csv"]
    metrics = pd.read_csv(out / "lap_orbit.csv").set_index("body")
    assert metrics.loc["mothership", "radius_m"] == pytest.approx(100.0)
    assert 50 < metrics.loc["drogue", "radius_m"] < 120 and metrics.loc["drogue", "laps"] >= 2
    assert all((out / link).exists() for link in links(out / "lap_orbit.md"))
    printed = capsys.readouterr().out
    assert "drogue orbit: radius" in printed and "periodic after" in printed


@pytest.mark.slow
def test_solve_end_to_end(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["solve", write(tmp_path, SHORT, "short.toml"), "--out", str(out)]) == 0
    names = ["result.json", "short_accel.png", "short_limits.png", "short_replay.csv", "short_summary.csv",
             "short_summary.md", "short_tension.png", "short_tracking.png", "short_trajectory.csv", "short_views.png"]
    assert sorted(p.name for p in out.iterdir()) == names
    assert gt.TrajectoryResult.load(out).frame["time_s"].iloc[-1] == 12.0  # the folder is a saved result
    summary = pd.read_csv(out / "short_summary.csv")
    assert len(summary) == 1 and summary["scenario"][0] == "short"
    assert summary["replay_drift_m"][0] <= DRIFT_LIMIT_M
    trajectory = pd.read_csv(out / "short_trajectory.csv")
    assert trajectory["time_s"].iloc[0] == 0.0 and trajectory["time_s"].iloc[-1] == 12.0
    assert all((out / link).exists() for link in links(out / "short_summary.md"))
    printed = capsys.readouterr().out
    assert "iterations (COLDSTART pass + optimisation)" in printed and "replay drift" in printed


# A drogue circle at 23 m/s over ground in still air passes the pre-check (at most 24 m/s, 20 % over the
# 20 m/s limit: the mothership flies at least the drogue's airspeed) but needs V_a ≈ 27 m/s on its wider circle.
TOO_FAST = SHORT.replace("ground_speed = 12.0", "ground_speed = 23.0").replace("duration = 12.0",
                                                                                 "duration = 4.0")


@pytest.mark.slow
def test_a_trajectory_that_breaks_its_limits_is_a_failure(tmp_path, capsys, monkeypatch):
    """IPOPT converges, but V_a leaves its band: exit 1, one line saying which limit, by how
    much and when; the files are written for diagnosis under _FAILED_ names only."""
    raised = []
    real = cli.solve_trajectory

    def solve_and_keep(*args, **kwargs):
        try:
            return real(*args, **kwargs)
        except LimitsViolated as err:
            raised.append(err)
            raise
    monkeypatch.setattr(cli, "solve_trajectory", solve_and_keep)
    out = tmp_path / "out"
    err = one_line_error(capsys, ["solve", write(tmp_path, TOO_FAST, "fast.toml"), "--out", str(out)], 1)
    assert re.match(r"gekko-tow solve: error: limits violated: airspeed [\d.]+ m/s above its band "
                    r"\[10, 20\] m/s \([\d.]+ % of its width\) at t = [\d.]+ s at the nodes", err), err
    assert "in the replay" in err and "not a solution" in err
    assert sorted(p.name for p in out.iterdir()) == [
        "fast_FAILED_accel.png", "fast_FAILED_limits.png", "fast_FAILED_replay.csv",
        "fast_FAILED_solver.log", "fast_FAILED_summary.csv", "fast_FAILED_summary.md",
        "fast_FAILED_tension.png", "fast_FAILED_tracking.png", "fast_FAILED_trajectory.csv", "fast_FAILED_views.png"]
    assert (out / "fast_FAILED_summary.md").read_text(encoding="utf-8").count("**NOT A SOLUTION.**") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast.toml", "out"]  # no scratch left

    (error,) = raised
    assert isinstance(error.result, gt.TrajectoryResult) and error.iterations == error.result.iterations
    worst = {(v.quantity, v.where): v for v in error.violations}
    airspeed = worst["airspeed", "nodes"]
    top = error.result.frame["airspeed_m_s"].max()
    assert airspeed.excess == pytest.approx(top - 20.0) and airspeed.band_pct == pytest.approx(10 * (top - 20))
    assert airspeed.band_pct > 50 and airspeed.unit == "m/s"  # 27 m/s: 73 % of the band's width over
    assert error.result.frame["time_s"][error.result.frame["airspeed_m_s"].idxmax()] == airspeed.time_s
    assert pickle.loads(pickle.dumps(error)).violations == error.violations  # survives a worker process

    # Every consumer of solve_trajectory sees the same failure: run_cases reports it, with the reason.
    monkeypatch.setattr(study, "solve_trajectory", lambda *a, **k: (_ for _ in ()).throw(error))
    (outcome,) = gt.study.run_cases([gt.study.Case("fast", error.result.problem)], out=io.StringIO())
    assert not outcome.ok and outcome.error.startswith("limits violated: airspeed")
    assert gt.study.outcome_table([outcome])["status"].tolist() == ["failed"]


@pytest.mark.slow
def test_reproduce_quick_sec3_end_to_end(tmp_path, capsys, monkeypatch):
    # What reproduce does with a study, on its N = 1 and 2 quick simulations: N = 5's took 3/4 of
    # this test, and the N trends are checked on two N as on three (test_sec3_study.py runs the
    # study's script the same way; reproduce's full run simulates N = 5).
    sec3 = cli.load_study("sec3")
    monkeypatch.setattr(sec3, "run", functools.partial(sec3.run, links=(1, 2)))
    out = tmp_path / "results"
    assert cli.main(["reproduce", "--only", "sec3", "--quick", "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "sec3"]
    assert {"sec3_validation.csv", "sec3_validation.md", "sec3_orbits.png",
            "sec3_time_histories.png"} <= {p.name for p in (out / "sec3").iterdir()}
    report = out / "report.md"
    text = report.read_text(encoding="utf-8")
    assert "**Quick run**" in text and "✅ passed" in text
    assert "## Section III model validation" in text and "radius grows with N: " in text
    assert "![sec3_orbits.png](sec3/sec3_orbits.png)" in text
    assert all((out / link).exists() for link in links(report))
    assert "lap 2 simulated" in capsys.readouterr().out  # progress reached the terminal
