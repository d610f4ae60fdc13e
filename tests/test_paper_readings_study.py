"""The paper-readings study on the real solver (--quick: the calm Table 2 case under the printed
reading and GEKKO's default discretisation), and its place in ``gekko-tow reproduce``."""
import pandas as pd
import pytest

from gekko_tow.interface import cli


def test_reproduce_finds_the_study_after_the_sections():
    studies = list(cli.available_studies())
    assert "paper_readings" in studies
    assert studies.index("paper_readings") > max(i for i, name in enumerate(studies) if name.startswith("sec"))


def test_a_failed_warm_start_fails_its_continuation_and_solves_resume_from_the_cache(tmp_path, monkeypatch):
    study = cli.load_study("paper_readings")
    problem = study.problem("t2_wind5", "printed")
    first = study.Job("first", problem, study.tuning("printed"))
    second = study.Job("second", problem, study.tuning("printed"), warm="first")
    calls = []

    def failing(job, guess):
        calls.append(job.name)
        return study.Solved(job, None, error="no convergence") if job.name == "first" else real(job, guess)
    real = study._solve
    monkeypatch.setattr(study, "_solve", failing)
    done = study.solve_all([first, second], cache=tmp_path / "cache", out=open(tmp_path / "log", "w"))
    assert calls == ["first", "second"]
    assert done["second"].result is None and done["second"].error == "its warm start first failed (no convergence)"

    def unexpected(job, guess):
        raise AssertionError(f"{job.name} solved again")
    monkeypatch.setattr(study, "_solve", unexpected)
    again = study.solve_all([first, second], cache=tmp_path / "cache", out=open(tmp_path / "log", "w"))
    assert again["second"].error == done["second"].error


@pytest.mark.slow
def test_quick_study_tells_the_honest_reading_from_the_dishonest_one(tmp_path):
    study = cli.load_study("paper_readings")
    result = study.run(tmp_path / "readings", quick=True)
    assert result.ok, result.failures
    rows = result.table.set_index("reading")
    # Both put the calm drogue on its orbit (paper Φ = 0.1: "Φ < 0.5") ...
    assert rows.loc["printed", "tracking_m2s"] < 0.5 and rows.loc["gekko_defaults", "tracking_m2s"] < 0.5
    # ... but only the printed one survives the replay (measured 0.05 m against 28 m).
    assert rows.loc["printed", "status"] == "honest" and rows.loc["printed", "replay_drift_m"] <= 0.5
    assert rows.loc["gekko_defaults", "status"] == "NOT honest" and rows.loc["gekko_defaults", "replay_drift_m"] > 5
    assert "reproduced by printed" in result.markdown
    assert (tmp_path / "readings" / "paper_readings_table.md").is_file()


def _unsolved(study, status):
    def solve(job, guess):
        return study.Solved(job, None, error=f"solve failed: {status} (iterations: 40)", status=status)
    return solve


def test_an_infeasible_reading_is_a_finding_and_a_printed_failure_fails_the_study(tmp_path, monkeypatch):
    """The paper's tabulated start may be infeasible: the table says so and the study succeeds;
    the printed problem must solve, and the study fails when it does not."""
    study = cli.load_study("paper_readings")
    infeasible = "Converged to a point of local infeasibility. Problem may be infeasible"
    monkeypatch.setattr(study, "_solve", _unsolved(study, infeasible))
    result = study.run(tmp_path / "a", pairs=[("t3_wind5", "paper_start")])
    assert result.ok and not result.failures, result.failures
    assert result.findings == [f"t3_wind5 paper_start: infeasible (IPOPT: {infeasible})"]
    assert result.table.loc[0, "status"] == f"infeasible (IPOPT: {infeasible})"
    assert "| t3_wind5 | paper_start | 17.900 | — |" in result.markdown
    assert f"not solved: paper_start (infeasible (IPOPT: {infeasible}))" in result.markdown

    result = study.run(tmp_path / "b", pairs=[("t3_wind5", "printed")])
    assert not result.ok and result.failures[0].startswith("t3_wind5 printed: solve failed: " + infeasible)
    assert result.table.loc[0, "status"] == "failed"


def test_only_the_printed_reading_from_the_librarys_start_fails_the_study():
    """A continuation that lands outside the limits (Table 3 at 10 m/s from half its wind, measured)
    is a finding; the printed problem not solving honestly is a failure."""
    study = cli.load_study("paper_readings")
    table = pd.DataFrame([
        {"case": "t3_wind10", "reading": "continued", "status": "NOT honest", "error": "",
         "violations": "airspeed 4.451 m/s below its band"},
        {"case": "t3_wind10", "reading": "printed", "status": "honest", "error": "", "violations": ""},
        {"case": "t2_wind5", "reading": "printed", "status": "failed", "error": "solve failed: x", "violations": ""}])
    failures, findings = study.failures_and_findings(table)
    assert failures == ["t2_wind5 printed: solve failed: x"]
    assert findings == ["t3_wind10 continued: NOT honest: airspeed 4.451 m/s below its band"]


def test_the_verdict_per_paper_number_says_which_reading_reproduces_it_and_whether_honestly():
    study = cli.load_study("paper_readings")
    assert study.verdict(0.02, 0.2, True) == "✓ reproduced, honest"          # the paper's "Φ < 0.5"
    assert study.verdict(4203.0, 7965.1, True) == "✓ reproduced, honest"     # within ×3
    assert study.verdict(1.0e4, 7965.1, False) == "✓ reproduced, NOT honest"
    assert study.verdict(294.3, 0.2, True) == "✗ not reproduced"
    assert study.verdict(2000.0, 7965.1, True) == "✗ not reproduced"         # below a third
    table = pd.DataFrame([
        {"case": "t2_wind10", "reading": "printed", "paper_objective": 7965.1, "status": "honest",
         "tracking_m2s": 14817.0, "replay_drift_m": 0.05, "worst_excursion_pct": 0.0},
        {"case": "t2_wind10", "reading": "gekko_defaults", "paper_objective": 7965.1, "status": "NOT honest",
         "tracking_m2s": 1.0e4, "replay_drift_m": 27.0, "worst_excursion_pct": 0.5},
        {"case": "t2_wind10", "reading": "paper_start", "paper_objective": 7965.1, "status": "infeasible (IPOPT: x)",
         "tracking_m2s": float("nan")},
        {"case": "t2_wind5", "reading": "printed", "paper_objective": 0.2, "status": "honest",
         "tracking_m2s": 294.3, "replay_drift_m": 0.07, "worst_excursion_pct": 0.0}])
    assert study.verdicts(table) == [
        "- **Table 2, 10 m/s (paper Φ = 7965.1)**: reproduced by printed (Φ 1.48e+04, honest), gekko_defaults "
        "(Φ 1e+04, NOT honest: drift 27 m, excursion 0.5 %); not solved: paper_start (infeasible (IPOPT: x)).",
        "- **Table 2, 5 m/s (paper Φ = 0.2)**: no reading reproduces it within ×3; closest: printed (294, honest)."]
