"""The summary's scope: its columns cover [0, t1], a free lead-in is reported apart, and
``moves_penalty`` is the move term OBJFCNVAL holds."""
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.model.paths import sample
from gekko_tow.model.table import TIME, cv_column, position_columns, tension_column, vector_columns
from gekko_tow.reporting.summary import excursions_pct

SYSTEM = gt.load_system("flight_test")
# 12 s on the calm circle after a 10 s lead-in.  cv_weight 1 (the limits do not bind here) keeps
# IPOPT's relaxed dead-band slacks (1e-8 below zero, times the weight) out of OBJFCNVAL; the slope
# makes the move term's step weighting count.
PROBLEM = gt.TrackingProblem(SYSTEM, gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0), (0.0, 0.0, 0.0), 12.0,
                             initial="free", lead_in=10.0)
TUNING = gt.MPCTuning(cv_weight=1.0, mv_dcost_slope=0.1)


@pytest.fixture(scope="module")
def solved():
    """The solve, and every collocation node's values (GEKKO's results_all.csv, CSV_WRITE = 2)."""
    seen = {}

    def all_nodes(m, variables):
        m.options.CSV_WRITE = 2
        seen["variables"] = variables
    result = gt.solve_trajectory(PROBLEM, TUNING, keep_folder=True, extend=all_nodes)
    folder = Path(result.report.run_folder)
    try:
        raw = pd.read_csv(folder / "results_all.csv", header=None, index_col=0)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    raw.index = [str(name).strip().lower() for name in raw.index]
    nodes = {name: raw.loc[name].to_numpy(dtype=float) for name in raw.index}
    return result, nodes, seen["variables"]


@pytest.mark.slow
def test_moves_penalty_is_the_move_term_inside_objfcnval(solved):
    result, nodes, variables = solved
    t = nodes[variables.clock.name.lower()]  # the clock state (ṫ = 1): the file's own times start at 0
    drogue = np.array([nodes[x.name.lower()] for x in variables.joint_positions[-1]])
    error = ((drogue - sample(PROBLEM.path, t)) ** 2).sum(axis=0)
    # The lead-in's weight is a Param: at a step's internal nodes it holds the step's first time point's value.
    points = PROBLEM.solve_times
    starts = points[np.searchsorted(points, t - 1e-9, side="left").clip(1) - 1]
    at_point = np.isclose(t[:, None], points[None, :], atol=1e-9).any(axis=1)
    counted = np.where(np.where(at_point, t, starts) >= -1e-9, 1.0, TUNING.lead_in_weight)
    tracking_term = (TUNING.tracking_weight * PROBLEM.solve_step / (TUNING.nodes - 1) * counted * error)[1:].sum()
    assert result.objective_parts["moves"] > 0.01  # a term worth checking: most of the objective
    # Measured: 0.31488 = 0.00665 tracking + 0.30813 moves, 1e-4 left (the CVs' dead-band terms at cv_weight 1).
    assert result.objective == pytest.approx(tracking_term + gt.summarize(result)["moves_penalty"], abs=1e-3)
    accelerations = result.frame[vector_columns("mothership_acc", "m_s2")].to_numpy()
    unweighted = TUNING.dcost * np.abs(np.diff(accelerations, axis=0)).sum()
    assert abs(result.objective - tracking_term - unweighted) > 0.05  # the slope weighting is what matches (0.09)


@pytest.mark.slow
def test_the_columns_cover_the_reported_horizon_and_the_lead_in_apart(solved):
    result = solved[0]
    row = gt.summarize(result)
    replayed = result.replay.frame
    after = replayed[replayed[TIME] >= -1e-9]
    assert row["iterations"] == row["presolve_iterations"] + row["optimisation_iterations"]
    assert row["tension1_max_N"] == pytest.approx(after[tension_column(1)].max())
    assert row["lead_in_s"] == 10.0 and row["lead_in_tracking_m2s"] > 0
    assert max(row["replay_drift_m"], row["lead_in_replay_drift_m"]) == pytest.approx(result.replay.drift_m)

    # An airspeed excursion put into the lead-in only shows in the lead-in's column, not in the answer's.
    frame = result.frame.copy()
    frame.loc[frame[TIME] < -1.0, cv_column("airspeed")] = 25.0
    moved = gt.summarize(dataclasses.replace(result, frame=frame))
    assert moved["worst_excursion_opt_pct"] == row["worst_excursion_opt_pct"]
    assert moved["lead_in_worst_excursion_opt_pct"] == pytest.approx(50.0)  # 5 m/s over a 10 m/s band
    assert row["airspeed_excursion_opt_pct"] == excursions_pct(frame[frame[TIME] >= 0], PROBLEM.cv_bands)["airspeed"]
    # The drift over [0, t1] is over the time points from t = 0.
    shifted = result.frame.copy()
    shifted.loc[shifted[TIME] < -1.0, position_columns("drogue")[0]] += 3.0
    assert gt.summarize(dataclasses.replace(result, frame=shifted))["replay_drift_m"] == row["replay_drift_m"]
