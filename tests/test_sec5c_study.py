"""Section V.C on the real solver: tow-in with tension CVs, the claims our model reproduces.

The suite solves the tow-in at 10 m/s, the study's hardest case (its tension CVs and the airspeed
band's top reached); the tow-ins in still air and at 5 m/s are checked by
``benchmarks/study_claims.py sec5c`` (within limits, tensions in [0, 10] N, the swing growing
through 0, 5 and 10 m/s) and their golden rows by ``benchmarks/regenerate_golden.py --check``, so
that the suite stays short."""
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
    return {o.case.problem.wind[1]: o for o in gt.study.run_cases(study.cases(winds=(10.0,), tow_out=False))}


@pytest.mark.slow
def test_tow_in_within_limits_tensions_and_replay(solved):
    outcome = solved[10.0]
    assert outcome.ok, outcome.error
    row = gt.summarize(outcome.result)
    assert max(row["worst_excursion_opt_pct"], row["worst_excursion_replay_pct"]) <= 1.0  # tensions included
    assert row["replay_drift_m"] <= gt.DRIFT_LIMIT_M
    replay = outcome.result.replay.frame
    for j in (1, 2):
        assert 0.0 <= replay[tension_column(j)].min() and replay[tension_column(j)].max() <= 10.0


@pytest.mark.slow
def test_strong_wind_needs_full_airspeed_and_swings_the_tension(study, solved):
    result = solved[10.0].result
    assert result.horizon["airspeed_m_s"].max() >= 19.7  # the band's top less its 1 % margin, reached
    assert study.transition_metrics(result)["tension1_oscillation_N"] > 1.5  # 2.28 N; 0.07 N calm, 1.06 N at 5 m/s


@pytest.mark.slow
def test_tow_in_matches_the_golden_table(solved):
    assert_matches_golden("sec5c_towin_wind10", solved[10.0])
