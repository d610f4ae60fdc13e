"""Study tables without a solve: counts stay integers beside a failed case, missing cells print as —."""
import pandas as pd

import gekko_tow as gt
from gekko_tow.reporting import study


def test_markdown_prints_counts_as_integers_and_missing_cells_as_a_dash():
    table = gt.integer_counts(pd.DataFrame([{"case": "a", "iterations": 49, "wall_time_s": 22.0},
                                            {"case": "b", "wall_time_s": float("nan")}]))
    assert str(table["iterations"].dtype) == "Int64"
    text = gt.markdown_table(table, {"case": "case", "iterations": "IPOPT it.", "wall_time_s": "wall (s)"})
    assert text.splitlines()[2:] == ["| a | 49 | 22.00 |", "| b | — | — |"]
    # An all-numeric table: a row read across the columns would have turned 49 into 49.0.
    assert gt.markdown_table(pd.DataFrame({"x": [1.5], "n": [49]})).splitlines()[2] == "| 1.50 | 49 |"


def test_outcome_table_keeps_iterations_integer_beside_a_failed_case(monkeypatch):
    system = gt.load_system("flight_test")
    problem = gt.TrackingProblem(system, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 5.0, 0.0), 12.0)
    monkeypatch.setattr(study, "summarize", lambda result: {"wind_e_m_s": 5.0, "iterations": 57,
                                                            "tracking_m2s": 294.3})
    table = gt.outcome_table([gt.Outcome(gt.Case("solved", problem), result=object()),
                              gt.Outcome(gt.Case("starved", problem), None, "solve failed: max iterations")])
    assert list(table["iterations"].astype(object)) == [57, pd.NA]
    assert "| solved | 57 |" in gt.markdown_table(table, {"case": "case", "iterations": "IPOPT it."})


def test_unsolved_status_names_infeasibility():
    assert gt.unsolved_status("Converged to a point of local infeasibility. Problem may be infeasible") == \
        "infeasible (IPOPT: Converged to a point of local infeasibility. Problem may be infeasible)"
    assert gt.unsolved_status("time limit") == "not solved (time limit)"
