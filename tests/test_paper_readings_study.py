"""The paper-readings study on the real solver (--quick: the calm Table 2 case under the printed
reading and GEKKO's default discretisation), and its place in ``gekko-tow reproduce``."""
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
    assert done["second"].result is None and done["second"].error == "its warm start first failed"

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
