"""Section V.A on the real solver: the claims our model reproduces, replay included.

The paper's claims that our model does NOT reproduce (Φ < 0.5 at 5 m/s) are
recorded in the README with the measured numbers instead of asserted here.
"""
import numpy as np
import pytest
from golden_table import assert_matches_golden

import gekko_tow as gt
from gekko_tow.interface.cli import load_study


@pytest.fixture(scope="module")
def solved():
    study = load_study("sec5a")
    outcomes = gt.study.run_cases(study.cases(winds=(0.0, 5.0, 10.0), modes=("free",))
                                  + study.cases(winds=(0.0,), modes=("given",)))
    outcomes += study.continued(outcomes, (0.0, 5.0, 10.0))  # what the study reports too
    return {o.case.name: o for o in outcomes}


def _best(solved, case):
    """The start of ``case`` the study's table marks best (the lower honest Φ_tracking)."""
    table = gt.study.mark_best(gt.study.outcome_table(list(solved.values())))
    return table.loc[(table["case"].map(gt.study.base_case) == case) & (table["best"] == "✓"), "case"].item()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["free_wind0", "free_wind5", "free_wind10", "given_wind0",
                                  "free_wind5_continued", "free_wind10_continued"])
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
    for name in ("free_wind0", "given_wind0"):
        row = gt.summarize(solved[name].result)
        assert row["tracking_m2s"] < 0.5 and row["tracking_max_m"] < 0.5


@pytest.mark.slow
def test_wind_continuation_finds_the_better_optimum_at_10_m_s(solved):
    """Warm-started 0 → 5 → 10 m/s the optimiser reaches a far lower Φ_tracking at 10 m/s than
    from the fly-in (measured 4203 against 14817 m²s), and the study reports that one."""
    cold, warm = (solved[n].result.objective_parts["tracking"] for n in ("free_wind10", "free_wind10_continued"))
    assert warm < 0.5 * cold
    assert _best(solved, "free_wind10") == "free_wind10_continued"


@pytest.mark.slow
def test_strong_wind_binds_the_limits(solved):
    """10 m/s: the limits stop the drogue being placed; the CVs reach but do not exceed them."""
    calm, strong = (gt.summarize(solved[_best(solved, f"free_wind{w}")].result) for w in (5, 10))
    assert strong["tracking_m2s"] > 10 * calm["tracking_m2s"]
    frame = solved["free_wind10"].result.frame
    limits = solved["free_wind10"].result.problem.cv_bands
    reached = [name for name, band in limits.items()
               if np.max(frame[gt.cv_column(name)]) >= band.high - 0.03 * (band.high - band.low)
               or np.min(frame[gt.cv_column(name)]) <= band.low + 0.03 * (band.high - band.low)]
    assert len(reached) >= 2, reached


@pytest.mark.slow
def test_windy_mothership_orbit_is_shifted_west_and_inclined(solved):
    result = solved["free_wind5"].result
    mothership = gt.orbit_metrics(result.horizon, "mothership")
    drogue = gt.orbit_metrics(result.horizon, "drogue")
    assert mothership["center_e_m"] < drogue["center_e_m"] - 5
    assert mothership["altitude_amplitude_m"] > 5


@pytest.mark.slow
@pytest.mark.parametrize("wind", [0, 5, 10])
def test_free_cases_match_the_golden_table(solved, wind):
    assert_matches_golden(f"sec5a_wind{wind}_free", solved[f"free_wind{wind}"])
