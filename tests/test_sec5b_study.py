"""Section V.B on the real solver (free initial state): the claims our model reproduces.

The 10 m/s free case sits on a knife edge and is solved robustly, from four starts (~9 min of
CPU): its golden row is checked by ``benchmarks/regenerate_golden.py --check``, not here, so
that the suite stays short; its desired path's claims need no solve and are tested here."""
import numpy as np
import pytest
from golden_table import assert_matches_golden

import gekko_tow as gt
from gekko_tow.interface.cli import load_study
from gekko_tow.model.paths import sample


@pytest.fixture(scope="module")
def solved():
    study = load_study("sec5b")
    return {o.case.name: o for o in gt.study.run_cases(study.cases(winds=(5.0,), modes=("free",)))}


@pytest.mark.slow
def test_within_limits_and_replayed(solved):
    outcome = solved["free_wind5"]
    assert outcome.ok, outcome.error
    row = gt.summarize(outcome.result)
    assert max(row["worst_excursion_opt_pct"], row["worst_excursion_replay_pct"]) <= 1.0
    assert row["replay_drift_m"] <= gt.DRIFT_LIMIT_M
    assert row["tracking_rms_m"] < 0.5  # measured 0.02 m


@pytest.mark.slow
def test_constant_airspeed_orbit_is_easier_than_constant_ground_speed(solved):
    """At 5 m/s the drogue holds its airspeed orbit to centimetres (V.A at 5 m/s: metres)."""
    row = gt.summarize(solved["free_wind5"].result)
    assert row["tracking_rms_m"] < 0.1
    mothership = gt.orbit_metrics(solved["free_wind5"].result.horizon, "mothership")
    assert mothership["altitude_amplitude_m"] < 10  # paper: ≈ 10 m; V.A at 5 m/s: ≈ 40 m


def test_drogue_airspeed_is_held_and_waypoints_crowd_upwind():
    """At 10 m/s the desired drogue's nodes crowd on the upwind (westward) half of the orbit."""
    [case] = load_study("sec5b").cases(winds=(10.0,), modes=("free",))
    problem = case.problem
    times = problem.solve_times[problem.solve_times >= 0]  # the scored horizon, as the study's table
    desired = sample(problem.path, times).T
    spacing = np.linalg.norm(np.diff(desired, axis=0), axis=1)
    west = np.diff(desired[:, 1]) < 0
    assert spacing[west].mean() < 0.5 * spacing[~west].mean()
    # The desired path's own airspeed is v_a = 12 m/s (eq. 21).
    v = problem.path.velocity(times) - np.array(problem.wind)[:, None]
    assert np.linalg.norm(v, axis=0) == pytest.approx(12.0, abs=1e-5)


@pytest.mark.slow
def test_the_5_m_s_free_case_matches_the_golden_table(solved):
    assert_matches_golden("sec5b_wind5_free", solved["free_wind5"])
