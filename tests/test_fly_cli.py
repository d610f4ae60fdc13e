"""gekko-tow fly: bad input in one line with exit code 2, before any work; the study is found by reproduce."""
import pytest

from gekko_tow.interface import cli


@pytest.mark.parametrize("argv, message", [
    (["fly", "sec5a_wind5_given", "--seed", "-1"], "--seed: '-1' must be >= 0"),
    (["fly", "sec5a_wind5_given", "--plant-links", "0"], "--plant-links: '0' must be in [1, 50]"),
    (["fly", "sec5a_wind5_given", "--turbulence", "stormy"], "invalid choice: 'stormy'"),
    (["fly", "sec5a_wind5_given", "--duration", "5"], "--duration: "),
    (["fly", "sec5a_wind5_given", "--horizon", "13"], "--horizon: "),
    (["fly", "sec5a_wind5_given", "--duration", "nan"], "--duration: 'nan' must be in (0, 1e6) s"),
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
