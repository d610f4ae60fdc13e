"""The paper-readings study on the real solver (--quick: the calm Table 2 case under the printed
reading and GEKKO's default discretisation), and its place in ``gekko-tow reproduce``."""
import pytest

from gekko_tow.interface import cli


def test_reproduce_finds_the_study_after_the_sections():
    studies = list(cli.available_studies())
    assert "paper_readings" in studies
    assert studies.index("paper_readings") > max(i for i, name in enumerate(studies) if name.startswith("sec"))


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
