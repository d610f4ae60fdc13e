"""The Section III validation study: claim checks computed from the table, and an end-to-end run."""
import numpy as np
import pandas as pd
import pytest

from gekko_tow.interface.cli import load_study
from gekko_tow.model.table import position_columns


@pytest.fixture(scope="module")
def study():
    return load_study("sec3")


def table(radii, amplitudes, east, lift="crossflow", links=(1, 2, 5)):
    rows = [dict(lift=lift, links=n, radius_m=r, center_north_m=5.0, center_east_m=e,
                 mean_altitude_m=70.0, altitude_amplitude_m=a, ground_speed_min_m_s=9.0,
                 ground_speed_max_m_s=17.0, tension1_mean_N=4.0)
            for n, r, a, e in zip(links, radii, amplitudes, east)]
    return pd.DataFrame(rows)


def test_claims_are_computed_from_the_numbers(study):
    lines = "\n".join(study.claim_checks(table([87.1, 88.0, 88.4], [21.0, 20.0, 19.5],
                                                [-10.0, -11.0, -12.0])))
    assert "radius grows with N: yes (87.1 < 88.0 < 88.4 m)" in lines
    assert "radius approaches the flight's ≈ 90 m as N grows: yes" in lines
    assert "altitude amplitude shrinks (slightly) with N: yes (21.0, 20.0, 19.5 m; -7 %" in lines
    assert "centre shifted west: yes" in lines
    assert "radius within 15% of the flight's ≈ 90 m: all N" in lines
    assert "differ little (every spread < 5 m): yes" in lines


def test_claims_that_fail_say_no(study):
    lines = "\n".join(study.claim_checks(table([95.4, 92.7, 91.0], [3.1, 3.9, 4.0],
                                                [-19.7, 2.0, -19.0])))
    assert "radius grows with N: no (95.4, 92.7, 91.0 m)" in lines
    assert "altitude amplitude shrinks (slightly) with N: no" in lines
    assert "centre shifted west: no" in lines
    assert "altitude amplitude within 15% of the flight's ≈ 20 m: N = none" in lines


def test_one_link_count_skips_trends(study):
    lines = "\n".join(study.claim_checks(table([90.0], [20.0], [-5.0], links=(2,))))
    assert "not checked (one N only)" in lines and "grows" not in lines


def test_lift_effect_is_printed_minus_crossflow(study):
    both = pd.concat([table([95.0], [3.0], [-19.0], links=(1,)),
                      table([97.0], [1.0], [-17.0], lift="printed", links=(1,))])
    both.loc[both["lift"] == "printed", "mean_altitude_m"] = 60.0
    (line,) = study.lift_effect(both)
    assert "mean altitude -10.0 m, radius +2.0 m, amplitude -2.0 m" in line
    assert study.lift_effect(both[both["lift"] == "printed"]) == [
        "- not computed (only one lift direction simulated)"]


def test_compass(study):
    assert study.compass(0.0, -20.0) == "west"
    assert study.compass(5.0, -20.0) == "west"
    assert study.compass(15.0, -15.0) == "north-west"
    assert study.compass(-1.0, 0.0) == "south"


def test_failed_run_leaves_nothing_behind(study, tmp_path, monkeypatch):
    def fail(*args):
        raise RuntimeError("interrupted")
    monkeypatch.setattr(study, "simulate_case", fail)
    with pytest.raises(RuntimeError, match="interrupted"):
        study.run(tmp_path / "sec3", links=(1,), quick=True)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_quick_study_end_to_end(study, tmp_path):
    out = tmp_path / "sec3"
    assert study.main(["--quick", "--links", "1,2", "--out", str(out)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["sec3"]  # the scratch directory is gone
    expected = {"sec3_validation.csv", "sec3_validation.md", "sec3_time_histories.png",
                "sec3_orbits.png"} | {f"sec3_{lift}_N{n}.csv" for lift in ("crossflow", "printed")
                                      for n in (1, 2)}
    assert {p.name for p in out.iterdir()} == expected
    result = pd.read_csv(out / "sec3_validation.csv")
    assert list(result.columns) == list(study.COLUMNS)
    assert sorted(zip(result["lift"], result["links"])) == [
        ("crossflow", 1), ("crossflow", 2), ("printed", 1), ("printed", 2)]
    numbers = result.drop(columns=["lift", "center_shift"]).to_numpy(dtype=float)
    assert np.all(np.isfinite(numbers))
    assert result["radius_m"].between(50, 120).all()
    assert (result["mean_altitude_m"] < 125).all()
    assert (result["laps"] >= 2).all()
    for lift in ("crossflow", "printed"):
        for n in (1, 2):
            lap = pd.read_csv(out / f"sec3_{lift}_N{n}.csv")
            down = position_columns("drogue")[2], position_columns("mothership")[2]
            assert (lap[down[0]] > lap[down[1]]).all()  # drogue below the mothership
    report = (out / "sec3_validation.md").read_text(encoding="utf-8")
    assert report.count("\n| crossflow |") == 2 and report.count("\n| printed |") == 2
    assert "radius grows with N: " in report and "quick run" in report
