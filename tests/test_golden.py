"""The golden table of the paper's cases and its tolerances (the solves are compared in the
study tests, on the solutions they compute anyway)."""
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from golden_table import COLUMNS, EXCURSION_PCT, ITERATIONS, SOLVED, deviations, iteration_report, load_golden

from gekko_tow.simulation.replay import DRIFT_LIMIT_M

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def _module(name: str):
    if str(BENCHMARKS) not in sys.path:  # as when run as a script: its sibling modules (workers.py) import
        sys.path.append(str(BENCHMARKS))
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_table_holds_every_paper_case_of_the_benchmark():
    table = load_golden()
    assert list(table.index) == list(_module("mpc_cases").PAPER_CASES)
    assert list(table.columns) == list(COLUMNS[1:])
    assert (table["status"] == SOLVED).all()
    assert np.isfinite(table.drop(columns="status").to_numpy(dtype=float)).all()
    assert (table["replay_drift_m"] <= DRIFT_LIMIT_M).all() and (table[ITERATIONS] > 0).all().all()
    assert (table[["worst_excursion_opt_pct", "worst_excursion_replay_pct"]] <= EXCURSION_PCT).all().all()


@pytest.fixture
def golden():
    return load_golden().loc["sec5a_wind5_free"]  # Φ_tracking ≈ 294 m²s


def test_the_golden_row_itself_matches(golden):
    assert deviations(golden, dict(golden)) == []


@pytest.mark.parametrize("change, flagged", [
    ({"tracking_m2s": 1.04}, False), ({"tracking_m2s": 1.06}, True),
    ({"tracking_m2s": 0.5}, False),  # a better Φ is not a failure
])
def test_relative_tolerances(golden, change, flagged):
    actual = dict(golden)
    for key, factor in change.items():
        actual[key] = golden[key] * factor
    problems = deviations(golden, actual)
    assert bool(problems) == flagged, problems
    if flagged:
        assert len(problems) == 1 and "Φ_tracking" in problems[0]


@pytest.mark.parametrize("factor", [0.1, 0.5, 1.7, 10.0])
def test_iterations_are_reported_never_checked(golden, factor):
    """Issue 19: 137 iterations against a golden 80 failed a healthy machine; counts move with the CPU."""
    actual = {**golden, **{c: int(golden[c] * factor) for c in ITERATIONS}}
    assert deviations(golden, actual) == []
    report = iteration_report(golden, actual)
    assert report == (f"presolve {actual['presolve_iterations']} (golden {int(golden['presolve_iterations'])}), "
                      f"optimisation {actual['optimisation_iterations']} "
                      f"(golden {int(golden['optimisation_iterations'])})")


def test_a_failed_solve_is_flagged_by_its_status(golden):
    problems = deviations(golden, {"status": "failed", "error": "solve failed: Maximum Number of Iterations"})
    assert problems == [f"status failed (golden {SOLVED}): solve failed: Maximum Number of Iterations"]


def test_excursions_are_held_to_the_solver_s_limit(golden):
    assert deviations(golden, {**golden, "worst_excursion_replay_pct": EXCURSION_PCT}) == []
    assert deviations(golden, {**golden, "worst_excursion_replay_pct": EXCURSION_PCT + 0.01}) == [
        f"worst CV excursion in the replay {EXCURSION_PCT + 0.01:.3g} % of its band > {EXCURSION_PCT:g} %"]
    assert "at the time points" in deviations(golden, {**golden, "worst_excursion_opt_pct": 2.0})[0]


def test_a_near_zero_phi_may_grow_by_the_floor():
    calm = load_golden().loc["sec5a_wind0_free"]  # Φ_tracking ≈ 0.007 m²s
    assert deviations(calm, {**calm, "tracking_m2s": calm["tracking_m2s"] + 0.04}) == []
    assert "Φ_tracking" in deviations(calm, {**calm, "tracking_m2s": calm["tracking_m2s"] + 0.06})[0]


def test_initial_position_and_drift(golden):
    moved = {**golden, "p_m0_n_m": golden["p_m0_n_m"] + 0.6, "p_m0_e_m": golden["p_m0_e_m"] + 0.6}
    assert deviations(golden, moved) == []  # 0.85 m
    moved["p_m0_d_m"] = golden["p_m0_d_m"] - 0.6
    assert deviations(golden, moved)[0].startswith("p_m^0 moved 1.04 m > 1 m")
    drifting = {**golden, "replay_drift_m": DRIFT_LIMIT_M + 0.01}
    assert deviations(golden, drifting) == ["replay drift 0.510 m > 0.5 m"]
