"""gekko-tow fly: bad input in one line with exit code 2, before any work; the exit code says whether the
flight was completed inside its hard limits (and, with --strict, every band); the scenario's start is
flown as it says; the study is found by reproduce."""
import importlib.resources

import pandas as pd
import pytest

from gekko_tow.interface import cli
from gekko_tow.optimisation import closed_loop
from gekko_tow.optimisation.closed_loop import FlightResult

SHIPPED = importlib.resources.files("gekko_tow.models") / "scenarios" / "sec5a_wind5_given.toml"
# The paper's start (Table 2, 5 m/s): a prescribed start needs no fly-in simulation, so a flight of two
# steps on the compiled back end costs about 3 s of CPU.  The cable is quasi-static behind it.
PRESCRIBED = 'mode = "given"\np_m0 = [-67.0, 55.0, -157.0]\nv_m0 = [-9.4, -7.3, 2.0]\n'
QUICK = ["--backend", "casadi", "--duration", "4", "--horizon", "4", "--plant-links", "2", "--no-open-loop",
         "--turbulence", "none"]


def _scenario(tmp_path, name: str, initial: str = PRESCRIBED, limits: str = "") -> str:
    text = SHIPPED.read_text(encoding="utf-8")
    text = text.replace('mode = "given"', initial.strip(), 1)
    path = tmp_path / f"{name}.toml"
    path.write_text(text + (f"\n[limits]\n{limits}\n" if limits else ""), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("argv, message", [
    (["fly", "sec5a_wind5_given", "--seed", "-1"], "--seed: '-1' must be >= 0"),
    (["fly", "sec5a_wind5_given", "--plant-links", "0"], "--plant-links: '0' must be in [1, 50]"),
    (["fly", "sec5a_wind5_given", "--turbulence", "stormy"], "invalid choice: 'stormy'"),
    (["fly", "sec5a_wind5_given", "--duration", "5"], "--duration = 5.0 s is not a whole number"),
    (["fly", "sec5a_wind5_given", "--horizon", "13"], "--horizon = 13.0 s is not a whole number"),
    (["fly", "sec5a_wind5_given", "--duration", "nan"], "--duration: 'nan' must be in (0, 1e6) s"),
    (["fly", "sec5a_wind5_given", "--tau", "-1"], "--tau: '-1' must be 0 or in (0, 10000] s"),
    (["fly", "sec5a_wind5_given", "--offset-time", "0.5"],
     "--offset-time: '0.5' must be 0 or in [1, 3600] s, and at least two control steps"),
    (["fly", "sec5a_wind5_given", "--offset-time", "3"],
     "--offset-time = 3.0 s is out of range: must be >= 2 control steps (4 s) and <= 3600 s"),
    (["fly", "sec3_loiter"], "is a simulation scenario"),
    (["fly", "sec5a_wind5_periodic"], "initial.mode = 'periodic' is not flown by gekko-tow fly"),
    (["fly", "sec5a_wind5_given", "--estimator", "kalman"], "invalid choice: 'kalman'"),
    (["fly", "sec5a_wind5_given", "--plant-drogue-cd-scale", "0"], "--plant-drogue-cd-scale: '0' must be in [0.25, 4]"),
    (["fly", "sec5a_wind5_given", "--plant-drogue-cd-scale", "x"], "--plant-drogue-cd-scale: 'x' is not a number"),
    (["fly", "sec5a_wind5_given", "--plant-wind", "1,2"], "--plant-wind: '1,2' is not three numbers N,E,D"),
    (["fly", "sec5a_wind5_given", "--plant-wind", "0,nan,0"], "each component must be finite"),
    (["fly", "sec5a_wind5_given", "--plant-wind", "0,60,0"], "its magnitude 60 m/s must be in [0, 50] m/s"),
    (["fly", "sec5a_wind5_given", "--plant-wind", "0,46,0"],
     "--plant-wind = [0.0, 46.0, 0.0] makes the plant's wind [0.0, 51.0, 0.0] m/s, whose magnitude must be in [0, 50]"),
    (["fly", "nope"], "no shipped scenario named 'nope'"),
])
def test_bad_fly_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path):
    assert cli.main([*argv, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert list(tmp_path.iterdir()) == []


def test_fly_help_names_the_options_and_the_exit_codes(capsys):
    assert cli.main(["fly", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for option in ("--estimator {none,mhe}", "--plant-drogue-cd-scale X", "--plant-wind N,E,D", "--strict",
                   "(default: estimate)", "more than 1 % of its band"):
        assert option in text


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


def test_a_band_left_is_stated_and_fails_only_with_strict(capsys, tmp_path):
    """From the paper's start, in a 2 m/s updraft the controller is not told, the mothership climbs out of
    its flight-path-angle band (a soft limit): exit code 0, the excursion stated (worst, when, where, time
    outside); --strict makes it 1."""
    scenario = _scenario(tmp_path, "soft")
    updraft = ["--plant-wind", "0,0,-2"]
    assert cli.main(["fly", scenario, *QUICK, *updraft, "--out", str(tmp_path / "a")]) == 0
    printed = capsys.readouterr().out
    assert "closed_loop: RMS error" in printed and "real-time factor median" in printed
    line = next(x for x in printed.splitlines() if x.strip().startswith("flight_path_angle:"))
    assert "% of its band) outside at t = " in line and "the mothership at N " in line and "longest " in line
    table = pd.read_csv(tmp_path / "a" / "soft_fly_closed_loop_excursions.csv").set_index("limit")
    assert table.loc["flight_path_angle", "broken"] and not table.loc["flight_path_angle", "hard"]
    assert table.loc["flight_path_angle", "time_outside_s"] > 0 and not table["broken"].drop("flight_path_angle").any()
    assert "flight_path_angle" in (tmp_path / "a" / "soft_fly_summary.md").read_text(encoding="utf-8")
    assert cli.main(["fly", scenario, *QUICK, *updraft, "--strict", "--out", str(tmp_path / "b")]) == 1
    err = capsys.readouterr().err.strip()
    assert "--strict: the closed loop left a limit by more than 1 % of its band (flight_path_angle)" in err


def test_a_hard_limit_broken_fails(capsys, tmp_path):
    """Tension limits the plan keeps, and a plant whose drogue has three times the drag the controller
    knows: the cable's tension band (hard) is broken, exit code 1, without --strict."""
    scenario = _scenario(tmp_path, "hard", limits="tension = [0.0, 4.5]\ntension_limits = true")
    assert cli.main(["fly", scenario, *QUICK, "--plant-drogue-cd-scale", "3", "--out", str(tmp_path / "c")]) == 1
    captured = capsys.readouterr()
    assert "drogue C_D x3" in captured.out and "tension1 (hard): worst " in captured.out
    assert "broke a hard limit (tension1, tension2)" in captured.err


class _Started(Exception):
    """Raised by the stand-in flight_start: the test has what fly asked for."""


@pytest.mark.parametrize("initial, argv, expected", [
    ('mode = "free"\nlead_in = 20.0', [], ("free", True, 20.0)),
    ('mode = "free"\nlead_in = 20.0', ["--no-open-loop"], ("free", False, 20.0)),
    (PRESCRIBED, [], ("given", True, (-67.0, 55.0, -157.0))),
])
def test_the_scenarios_initial_state_and_lead_in_are_flown(monkeypatch, tmp_path, initial, argv, expected):
    """fly starts as the scenario's [initial] says: a free start with its own lead_in (the open loop is
    solved for it even without the comparison), a given one from its p_m0."""
    seen = {}

    def start(problem, plant, horizon, tuning, mode, open_loop=False):
        opening = closed_loop.start_problem(problem, horizon, mode)
        seen.update(mode=mode, open_loop=open_loop, lead_in=opening.lead_in, p_m0=opening.p_m0)
        raise _Started

    monkeypatch.setattr(closed_loop, "flight_start", start)
    with pytest.raises(_Started):
        cli.main(["fly", _scenario(tmp_path, "start", initial), *QUICK[:6], *argv, "--out", str(tmp_path / "o")])
    mode, open_loop, where = expected
    assert (seen["mode"], seen["open_loop"]) == (mode, open_loop)
    assert (seen["lead_in"] if mode == "free" else seen["p_m0"]) == where
