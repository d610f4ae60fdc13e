"""Section V.B on the real solver (free initial state): the claims our model reproduces."""
import numpy as np
import pytest
from golden_table import assert_matches_golden

import gekko_tow as gt
from gekko_tow.interface.cli import load_study


@pytest.fixture(scope="module")
def solved():
    study = load_study("sec5b")
    return {o.case.name: o for o in gt.study.run_cases(study.cases(winds=(5.0, 10.0), modes=("free",)))}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["free_wind5", "free_wind10"])
def test_within_limits_and_replayed(solved, name):
    outcome = solved[name]
    assert outcome.ok, outcome.error
    row = gt.summarize(outcome.result)
    assert max(row["worst_excursion_opt_pct"], row["worst_excursion_replay_pct"]) <= 1.0
    assert row["replay_drift_m"] <= gt.DRIFT_LIMIT_M
    assert row["tracking_rms_m"] < 5.0  # measured 0.02 m (5 m/s) and 1.3 m (10 m/s)


@pytest.mark.slow
def test_constant_airspeed_orbit_is_easier_than_constant_ground_speed(solved):
    """At 5 m/s the drogue holds its airspeed orbit to centimetres (V.A at 5 m/s: metres)."""
    row = gt.summarize(solved["free_wind5"].result)
    assert row["tracking_rms_m"] < 0.1
    mothership = gt.orbit_metrics(solved["free_wind5"].result.horizon, "mothership")
    assert mothership["altitude_amplitude_m"] < 10  # paper: ≈ 10 m; V.A at 5 m/s: ≈ 40 m


@pytest.mark.slow
def test_drogue_airspeed_is_held_and_waypoints_crowd_upwind(solved):
    result = solved["free_wind10"].result
    horizon = result.horizon
    desired = horizon[gt.position_columns("desired")].to_numpy()
    spacing = np.linalg.norm(np.diff(desired, axis=0), axis=1)
    west = np.diff(desired[:, 1]) < 0
    assert spacing[west].mean() < 0.5 * spacing[~west].mean()
    # The desired path's own airspeed is v_a = 12 m/s (eq. 21).
    v = result.problem.path.velocity(horizon[gt.TIME].to_numpy()) - np.array(result.problem.wind)[:, None]
    assert np.linalg.norm(v, axis=0) == pytest.approx(12.0, abs=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("wind", [5, 10])
def test_free_cases_match_the_golden_table(solved, wind):
    assert_matches_golden(f"sec5b_wind{wind}_free", solved[f"free_wind{wind}"])
