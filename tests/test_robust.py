"""Robust solves: several starts, the best honest optimum kept, the spread reported."""
import numpy as np
import pandas as pd
import pytest
from test_scenario import SHORT

import gekko_tow as gt
from gekko_tow.interface import cli
from gekko_tow.interface.scenario import scenarios_dir
from gekko_tow.optimisation.robust import AGREEMENT, ROBUST_PERTURBATION, perturbed

SYSTEM = gt.load_system("flight_test").with_links(2)
CIRCLE = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
WINDY = gt.TrackingProblem(SYSTEM, CIRCLE, (0.0, 3.0, 0.0), 12.0)


def test_the_scenario_key_is_initial_robust(tmp_path):
    base = (scenarios_dir() / "sec5a_wind0_free.toml").read_text(encoding="utf-8")
    path = tmp_path / "x.toml"
    assert not gt.load_scenario(str(path.write_text(base) and path)).robust
    path.write_text(base.replace('mode = "free"', 'mode = "free"\nrobust = true'))
    assert gt.load_scenario(str(path)).robust
    path.write_text(base.replace('mode = "free"', 'mode = "free"\nrobust = "yes"'))
    with pytest.raises(gt.ScenarioError, match="initial.robust = 'yes' is not true or false"):
        gt.load_scenario(str(path))


def test_the_perturbed_guess_keeps_its_start_and_moves_every_later_value_by_at_most_its_size():
    guess = gt.initial_guess(WINDY)
    moved = perturbed(guess)
    before, after = guess.frame.to_numpy(), moved.frame.to_numpy()
    assert moved.start is guess.start and np.array_equal(before[0], after[0])
    change = np.abs(after[1:] - before[1:])
    assert np.all(change <= 1.01 * ROBUST_PERTURBATION * np.abs(before[1:]))
    assert np.count_nonzero(change) > change.size / 2  # not a no-op
    assert np.array_equal(perturbed(guess).frame.to_numpy(), after)  # seeded: reproducible


@pytest.mark.slow
def test_gekko_tow_solve_of_a_robust_scenario_keeps_the_best_honest_start_and_writes_the_spread(tmp_path, capsys):
    path = tmp_path / "windy.toml"
    path.write_text(SHORT.replace("wind = [0.0, 0.0, 0.0]", "wind = [0.0, 3.0, 0.0]")
                    .replace("duration = 12.0", "duration = 8.0")
                    .replace('model = "flight_test"', 'model = "flight_test"\nlinks = 2')
                    .replace('mode = "given"', 'mode = "given"\nrobust = true'), encoding="utf-8")
    assert cli.main(["solve", str(path), "--out", str(tmp_path / "out")]) == 0
    starts = pd.read_csv(tmp_path / "out" / "windy_starts.csv")
    assert list(starts["start"]) == ["initial guess", f"initial guess perturbed by {ROBUST_PERTURBATION:g}",
                                     "fly-in without wind correction", "wind continuation from 0.5 x its wind"]
    honest = starts[starts["status"] == "ok"]
    best = honest["tracking_m2s"].min()
    summary = pd.read_csv(tmp_path / "out" / "windy_summary.csv")
    assert summary["tracking_m2s"][0] == pytest.approx(best, rel=1e-12)
    assert list(starts["at_best"]) == list((starts["status"] == "ok")
                                           & ((starts["tracking_m2s"] - best).abs() <= AGREEMENT * best))
    assert f"robust: best of {len(starts)} starts" in capsys.readouterr().out


def test_the_spread_names_the_kept_start_and_counts_the_honest_ones_at_its_optimum():
    starts = pd.DataFrame({"start": ["a", "b", "c"], "status": ["ok", "ok", "limits violated"],
                           "tracking_m2s": [2.0, 1.9995, 0.5], "at_best": [True, True, False]})
    solved = gt.RobustSolve(None, starts)
    assert solved.best_start == "b"  # the lowest honest Φ; c tracks better but breaks its limits
    assert solved.describe() == "robust: best of 3 starts (b); 2 of 3 within 0.1% of its Φ_tracking"


def test_a_robust_study_case_is_solved_robustly_and_keeps_its_spread(monkeypatch):
    from types import SimpleNamespace

    from gekko_tow.reporting import study

    starts = pd.DataFrame({"start": ["a", "b"], "status": ["ok", "ok"], "tracking_m2s": [1.0, 9.0],
                           "at_best": [True, False]})
    result = SimpleNamespace(wall_time_s=1.0, iterations=3, objective=1.0, replay=None,
                             presolve=SimpleNamespace(iterations=1), report=SimpleNamespace(iterations=2))
    asked = []
    monkeypatch.setattr(study, "robust_solve", lambda p, t: asked.append(p) or gt.RobustSolve(result, starts))
    case = gt.study.Case("fragile", WINDY, robust=True)
    [outcome] = gt.study.run_cases([case])
    assert asked == [WINDY] and outcome.case is case and outcome.result is result
    assert outcome.spread == "robust: best of 2 starts (a); 1 of 2 within 0.1% of its Φ_tracking"
