"""Section V.A on the real solver: the claims our model reproduces, replay included.

The paper's claims that our model does NOT reproduce (Φ < 0.5 at 5 m/s) are
recorded in the README with the measured numbers instead of asserted here.

The suite solves the case that proves the study quickest: the free orbit in still air.  The
claims in wind need the 5 and 10 m/s solves and the wind continuation 0 → 5 → 10 m/s, and the
given start is one more solve: ``benchmarks/study_claims.py sec5a`` checks them (at 5 m/s the
mothership's orbit shifted upwind and inclined; the continuation's far better optimum at 10 m/s,
marked best; the limits binding; the given start's still-air orbit) and
``benchmarks/regenerate_golden.py --check`` their golden rows, so that the suite stays short.
"""
import pytest
from golden_table import assert_matches_golden

import gekko_tow as gt
from gekko_tow.interface.cli import load_study


@pytest.fixture(scope="module")
def solved():
    study = load_study("sec5a")
    outcomes = gt.study.run_cases(study.cases(winds=(0.0,), modes=("free",)))
    return {o.case.name: o for o in outcomes}


@pytest.mark.slow
def test_solves_stay_within_limits_and_replay(solved):
    outcome = solved["free_wind0"]
    assert outcome.ok, outcome.error
    row = gt.summarize(outcome.result)
    for source in ("opt", "replay"):
        assert row[f"worst_excursion_{source}_pct"] <= 1.0, {k: v for k, v in row.items() if "excursion" in k}
    assert row["replay_drift_m"] <= gt.DRIFT_LIMIT_M
    # The drogue path GEKKO reports is the one the integrator reproduces: tracking agrees too.
    assert row["replay_tracking_m2s"] == pytest.approx(row["tracking_m2s"], rel=0.05, abs=0.2)


@pytest.mark.slow
def test_still_air_orbit_is_tracked_closely(solved):
    row = gt.summarize(solved["free_wind0"].result)
    assert row["tracking_m2s"] < 0.5 and row["tracking_max_m"] < 0.5


@pytest.mark.slow
def test_the_still_air_case_matches_the_golden_table(solved):
    assert_matches_golden("sec5a_wind0_free", solved["free_wind0"])
