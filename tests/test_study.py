"""A study's outputs, end to end on one short real solve: table, claims, trajectories, figures."""
import pandas as pd
import pytest

import gekko_tow as gt


@pytest.mark.slow
def test_write_study_on_a_short_solve(tmp_path):
    system = gt.load_system("flight_test")
    path = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
    case = gt.study.Case("given_wind0", gt.TrackingProblem(system, path, (0.0, 0.0, 0.0), 12.0))
    broken = gt.study.Case("starved", gt.TrackingProblem(system, path, (0.0, 5.0, 0.0), 12.0),
                           gt.MPCTuning(max_iter=2))
    outcomes = gt.study.run_cases([case, broken])
    assert outcomes[0].ok and not outcomes[1].ok and "Maximum Number of Iterations" in outcomes[1].error
    table = gt.study.comparison_table(outcomes, "table2")
    assert list(table["status"]) == ["ok", "failed"]
    assert table.loc[0, "paper_objective"] == 0.1 and table.loc[1, "paper_objective"] == 0.2
    result = gt.study.write_study("secx", "A test study", outcomes, table, gt.study.TABLE_HEADERS,
                                  gt.study.honesty_claims(table), tmp_path / "out", "test")
    assert not result.ok and result.failures[0].startswith("starved")
    files = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"secx_table.csv", "secx_table.md", "secx_given_wind0.csv", "secx_given_wind0_replay.csv",
            "secx_given_wind0_views.png", "secx_given_wind0_limits.png",
            "secx_given_wind0_accel.png"} <= files
    text = (tmp_path / "out" / "secx_table.md").read_text()
    assert "✅ holds: given_wind0: replay reproduces the drogue path within 0.5 m" in text
    assert "| starved | failed |" in text
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no scratch folder left behind


def test_the_honesty_claims_cover_a_free_lead_in_reported_apart():
    """The summary reports [0, t1] and the lead-in apart; the limits hold over both, so the claims read both."""
    row = {"case": "free", "status": "ok", "worst_excursion_opt_pct": 0.1, "worst_excursion_replay_pct": 0.2,
           "replay_drift_m": 0.05}
    given = {**row, "case": "given"}
    lead_in = {"lead_in_worst_excursion_opt_pct": 0.3, "lead_in_worst_excursion_replay_pct": 4.0,
               "lead_in_replay_drift_m": 0.7}
    claims = gt.study.honesty_claims(pd.DataFrame([{**row, **lead_in}, given]))
    assert claims[0].startswith("- ❌") and "worst 0.30 % at nodes, 4.00 % in replay" in claims[0]
    assert claims[1].startswith("- ❌") and "drift 0.700 m" in claims[1]
    assert all(c.startswith("- ✅") for c in claims[2:]) and "worst 0.10 % at nodes, 0.20 % in replay" in claims[2]
