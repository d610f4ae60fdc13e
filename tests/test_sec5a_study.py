"""Section V.A on the real solver: the claims our model reproduces, replay included.

The paper's claims that our model does NOT reproduce (Φ < 0.5 at 5 m/s) are
recorded in the README with the measured numbers instead of asserted here.

The suite solves the cases that prove the study quickly: the free orbit in still air and at 5 m/s.
The 10 m/s claims need the windiest solve and the wind continuation 0 → 5 → 10 m/s (three more
solves, more than half of the module's solving), the given-start case is one more:
``benchmarks/study_claims.py sec5a`` checks them (the continuation's far better optimum at 10 m/s,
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
    outcomes = gt.study.run_cases(study.cases(winds=(0.0, 5.0), modes=("free",)))
    return {o.case.name: o for o in outcomes}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["free_wind0", "free_wind5"])
def test_solves_stay_within_limits_and_replay(solved, name):
    outcome = solved[name]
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
def test_windy_mothership_orbit_is_shifted_west_and_inclined(solved):
    result = solved["free_wind5"].result
    mothership = gt.orbit_metrics(result.horizon, "mothership")
    drogue = gt.orbit_metrics(result.horizon, "drogue")
    assert mothership["center_e_m"] < drogue["center_e_m"] - 5
    assert mothership["altitude_amplitude_m"] > 5


@pytest.mark.slow
@pytest.mark.parametrize("wind", [0, 5])
def test_free_cases_match_the_golden_table(solved, wind):
    assert_matches_golden(f"sec5a_wind{wind}_free", solved[f"free_wind{wind}"])
