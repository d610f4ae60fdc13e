"""Study tables without a solve: counts stay integers beside a failed case, missing cells print as —."""
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.reporting import study


def test_markdown_prints_counts_as_integers_and_missing_cells_as_a_dash():
    table = gt.study.integer_counts(pd.DataFrame([{"case": "a", "iterations": 49, "wall_time_s": 22.0},
                                                  {"case": "b", "wall_time_s": float("nan")}]))
    assert str(table["iterations"].dtype) == "Int64"
    text = gt.study.markdown_table(table, {"case": "case", "iterations": "IPOPT it.", "wall_time_s": "wall (s)"})
    assert text.splitlines()[2:] == ["| a | 49 | 22.00 |", "| b | — | — |"]
    # An all-numeric table: a row read across the columns would have turned 49 into 49.0.
    assert gt.study.markdown_table(pd.DataFrame({"x": [1.5], "n": [49]})).splitlines()[2] == "| 1.50 | 49 |"


def test_outcome_table_keeps_iterations_integer_beside_a_failed_case(monkeypatch):
    system = gt.load_system("flight_test")
    problem = gt.TrackingProblem(system, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 5.0, 0.0), 12.0)
    monkeypatch.setattr(study, "summarize", lambda result: {"wind_e_m_s": 5.0, "iterations": 57,
                                                            "tracking_m2s": 294.3})
    table = gt.study.outcome_table([gt.study.Outcome(gt.study.Case("solved", problem), result=object()),
                                    gt.study.Outcome(gt.study.Case("starved", problem), None,
                                                     "solve failed: max iterations")])
    assert list(table["iterations"].astype(object)) == [57, pd.NA]
    assert "| solved | 57 |" in gt.study.markdown_table(table, {"case": "case", "iterations": "IPOPT it."})


def test_unsolved_status_names_infeasibility():
    assert gt.study.unsolved_status("Converged to a point of local infeasibility. Problem may be infeasible") == \
        "infeasible (IPOPT: Converged to a point of local infeasibility. Problem may be infeasible)"
    assert gt.study.unsolved_status("time limit") == "not solved (time limit)"


def _table(rows):
    return pd.DataFrame([dict(zip(("case", "status", "wind_e_m_s", "initial", "started_from", "tracking_m2s",
                                   "paper_objective"), r)) for r in rows])


def test_the_best_honest_phi_per_case_and_per_paper_number():
    table = gt.study.mark_best(_table([
        ("given_wind10", "ok", 10.0, "given", "fly-in", 22854.0, 7965.1),
        ("free_wind10", "ok", 10.0, "free", "fly-in", 14817.0, 7965.1),
        ("free_wind10_continued", "ok", 10.0, "free", "wind continuation from free_wind5_continued", 4203.0, 7965.1),
        ("free_wind5", "ok", 5.0, "free", "fly-in", 294.3, 0.2),
        ("free_wind5_continued", "failed", 5.0, "free", "wind continuation from free_wind0", None, 0.2),
        ("towout_wind0", "ok", 0.0, "given", "fly-in", 2915.0, None)]))
    assert list(table["best"]) == ["✓", "", "✓", "✓", "", "✓"]  # per case, over its starts
    best = gt.study.best_honest(table, "table2").set_index("paper_case")
    assert list(best.index) == ["Table 2, 5 m/s", "Table 2, 10 m/s"]  # no paper number: left out
    row = best.loc["Table 2, 10 m/s"]
    assert row["best_tracking_m2s"] == 4203.0 and row["best_case"] == "free_wind10_continued"
    assert row["found_by"] == "free initial state, wind continuation from free_wind5_continued"
    assert row["ratio"] == 4203.0 / 7965.1 and row["paper_objective"] == 7965.1
    assert best.loc["Table 2, 5 m/s", "candidates"] == "free_wind5: 294.3"  # the failed start is not honest
    section = "\n".join(gt.study.best_section(table, "table2"))
    assert "| Table 2, 10 m/s | 7965 | 4203 | 0.5277 | free_wind10_continued |" in section


def test_wind_continuation_chains_cases_and_fails_when_its_start_did(monkeypatch):
    system = gt.load_system("flight_test")
    path = gt.ConstantAirspeedCircle(100.0, 12.0, 100.0, (0.0, 10.0, 0.0))
    problem = gt.TrackingProblem(system, path, (0.0, 10.0, 0.0), 12.0)
    solved = []

    def run_cases(cases, jobs=1, out=None):
        solved.extend((c.name, c.problem.wind[1], c.problem.path.wind[1], c.guess) for c in cases)
        return [gt.study.Outcome(c, f"result of {c.name}" if "w10" not in c.name else None,
                                 None if "w10" not in c.name else "no convergence") for c in cases]
    monkeypatch.setattr(study, "run_cases", run_cases)
    calm = gt.with_wind(problem, (0.0, 5.0, 0.0))
    outcomes = [gt.study.Outcome(gt.study.Case("w5", calm), "fly-in result"),
                gt.study.Outcome(gt.study.Case("w10", problem), None, "x")]
    by_step = gt.study.continue_in_wind(outcomes, {"w5": 0.0})
    # Its own path in no wind first (the path follows the wind), then the case warm from it.
    assert solved == [("w5_step0", 0.0, 0.0, None), ("w5_continued", 5.0, 5.0, "result of w5_step0")]
    assert by_step[0].case.started_from == "wind continuation from its path in 0 × its wind"
    solved.clear()
    chained = gt.study.continue_in_wind(outcomes, {"w5": 0.0, "w10": "w5"})
    assert solved[-1] == ("w10_continued", 10.0, 10.0, "result of w5_continued")
    assert chained[1].case.started_from == "wind continuation from w5_continued"
    failed = gt.study.continue_in_wind([outcomes[1], gt.study.Outcome(gt.study.Case("w15", problem), "r")],
                                       {"w15": "w10"})
    assert not failed[0].ok and failed[0].error == "its warm start w10 did not solve: x"
    with pytest.raises(gt.ScenarioError, match="sources: w20 not among the cases"):
        gt.study.continue_in_wind(outcomes, {"w5": "w20"})
