"""Section V.C on the real solver: tow-in with tension CVs, the claims our model reproduces.

The suite solves the tow-in in still air and at 10 m/s, the ends of the study's range; the 5 m/s
tow-in (a third of the module's solving) is checked by ``benchmarks/study_claims.py sec5c``
(within limits, tensions in [0, 10] N, the swing growing through 0, 5 and 10 m/s) and its golden
row by ``benchmarks/regenerate_golden.py --check``, so that the suite stays short."""
import pytest
from golden_table import assert_matches_golden

import gekko_tow as gt
from gekko_tow.interface.cli import load_study
from gekko_tow.model.table import tension_column


@pytest.fixture(scope="module")
def study():
    return load_study("sec5c")


@pytest.fixture(scope="module")
def solved(study):
    return {o.case.problem.wind[1]: o for o in gt.study.run_cases(study.cases(winds=(0.0, 10.0), tow_out=False))}


@pytest.mark.slow
@pytest.mark.parametrize("wind", [0.0, 10.0])
def test_tow_in_within_limits_tensions_and_replay(solved, wind):
    outcome = solved[wind]
    assert outcome.ok, outcome.error
    row = gt.summarize(outcome.result)
    assert max(row["worst_excursion_opt_pct"], row["worst_excursion_replay_pct"]) <= 1.0  # tensions included
    assert row["replay_drift_m"] <= gt.DRIFT_LIMIT_M
    replay = outcome.result.replay.frame
    for j in (1, 2):
        assert 0.0 <= replay[tension_column(j)].min() and replay[tension_column(j)].max() <= 10.0


@pytest.mark.slow
def test_tension_swing_grows_with_wind_and_strong_wind_needs_full_airspeed(study, solved):
    swing = [study.transition_metrics(solved[w].result)["tension1_oscillation_N"] for w in (0.0, 10.0)]
    assert swing[0] < swing[1]
    top = solved[10.0].result.horizon["airspeed_m_s"].max()
    assert top >= 19.7  # the band's top less its 1 % margin, reached


@pytest.mark.slow
@pytest.mark.parametrize("wind", [0, 10])
def test_tow_in_matches_the_golden_table(solved, wind):
    assert_matches_golden(f"sec5c_towin_wind{wind}", solved[float(wind)])
