"""The closed-loop study on the real solver, in its quick form: the orbit in moderate turbulence,
one seed, four control steps, closed loop against the open-loop plan through the same gusts."""
import pandas as pd
import pytest

from gekko_tow.interface.cli import load_study


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("closed_loop") / "out"
    return load_study("closed_loop").run(out, quick=True), out


@pytest.mark.slow
def test_quick_study_flies_both_loops_and_writes_its_evidence(quick):
    result, out = quick
    assert result.ok, result.failures
    table = result.table
    assert list(table["case"]) == ["orbit"] and list(table["turbulence"]) == ["moderate"]
    row = table.iloc[0]
    assert row["closed_rms_m"] > 0 and row["open_rms_m"] > 0
    assert row["rms_ratio"] == pytest.approx(row["closed_rms_m"] / row["open_rms_m"])
    assert row["fallbacks"] == 0 and row["stopped"] == 0
    assert 0 < row["apm_median_s"] < row["solve_median_s"] <= row["solve_max_s"]  # APM inside the wall time
    assert row["rtf_median"] == pytest.approx(row["solve_median_s"] / 2.0)
    flights = pd.read_csv(out / "closed_loop_flights.csv")
    assert len(flights) == 1 and flights["closed_steps"].iloc[0] == 4
    assert flights["closed_flown_s"].iloc[0] == pytest.approx(8.0)
    text = (out / "closed_loop_table.md").read_text(encoding="utf-8")
    for words in ("closed-loop drogue RMS ≤ ½ the open-loop RMS", "median real-time factor < 1",
                  "CV reference trajectories from a measured value outside its band, TAU 5 s"):
        assert words in text
    assert all((out / name).is_file() for name in result.figures) and len(result.figures) == 5
