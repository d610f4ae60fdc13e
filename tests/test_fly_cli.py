"""gekko-tow fly: bad input in one line with exit code 2, before any work; the study is found by reproduce."""
import pytest

from gekko_tow.interface import cli
from gekko_tow.optimisation.closed_loop import FlightResult


@pytest.mark.parametrize("argv, message", [
    (["fly", "sec5a_wind5_given", "--seed", "-1"], "--seed: '-1' must be >= 0"),
    (["fly", "sec5a_wind5_given", "--plant-links", "0"], "--plant-links: '0' must be in [1, 50]"),
    (["fly", "sec5a_wind5_given", "--turbulence", "stormy"], "invalid choice: 'stormy'"),
    (["fly", "sec5a_wind5_given", "--duration", "5"], "--duration = 5.0 s is not a whole number"),
    (["fly", "sec5a_wind5_given", "--horizon", "13"], "--horizon = 13.0 s is not a whole number"),
    (["fly", "sec5a_wind5_given", "--duration", "nan"], "--duration: 'nan' must be in (0, 1e6) s"),
    (["fly", "sec5a_wind5_given", "--tau", "-1"], "--tau: '-1' must be 0 or in (0, 10000] s"),
    (["fly", "sec3_loiter"], "is a simulation scenario"),
    (["fly", "nope"], "no shipped scenario named 'nope'"),
])
def test_bad_fly_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path):
    assert cli.main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert list(tmp_path.iterdir()) == []


def test_reproduce_finds_the_closed_loop_study_after_the_papers():
    names = list(cli.available_studies())
    assert "closed_loop" in names
    assert names.index("closed_loop") > max(i for i, n in enumerate(names) if n.startswith("sec"))
    study = cli.load_study("closed_loop")
    assert study.TITLE and callable(study.run)


@pytest.mark.slow
def test_fly_end_to_end_prints_each_step_and_writes_the_flight(capsys, tmp_path):
    out = tmp_path / "out"
    code = cli.main(["fly", "sec5a_wind5_given", "--turbulence", "none", "--duration", "4", "--horizon", "8",
                     "--no-open-loop", "--wind", "estimate", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert printed.count(" it  error ") == 2 and "t =    2.0 s" in printed  # one progress line per step
    assert "closed_loop: RMS error" in printed and "real-time factor median" in printed
    written = {p.name for p in out.iterdir()}
    assert {"sec5a_wind5_given_fly_closed_loop", "sec5a_wind5_given_fly_summary.csv"} <= written
    assert {f"sec5a_wind5_given_fly_{kind}.png" for kind in ("paths", "error", "limits", "wind", "solve_times")} \
        == {name for name in written if name.endswith(".png")}
    flight = FlightResult.load(out / "sec5a_wind5_given_fly_closed_loop")  # a saved flight
    assert flight.label == "closed loop" and flight.flight["time_s"].iloc[-1] == pytest.approx(4.0)
    assert sorted(p.name for p in (out / "sec5a_wind5_given_fly_closed_loop").iterdir()) == [
        "flight.csv", "flight.json", "steps.csv"]
