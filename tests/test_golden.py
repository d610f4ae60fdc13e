"""The golden table of the paper's cases and its tolerances (the solves are compared in the
study tests, on the solutions they compute anyway)."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest
from golden_table import COLUMNS, deviations, load_golden

from gekko_tow.simulation.replay import DRIFT_LIMIT_M

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_table_holds_every_paper_case_of_the_benchmark():
    table = load_golden()
    assert list(table.index) == list(_module("mpc_cases").PAPER_CASES)
    assert list(table.columns) == list(COLUMNS[1:])
    assert np.isfinite(table.to_numpy(dtype=float)).all()
    assert (table["replay_drift_m"] <= DRIFT_LIMIT_M).all() and (table["iterations"] > 0).all()


@pytest.fixture
def golden():
    return load_golden().loc["sec5a_wind5_free"]  # Φ_tracking ≈ 294 m²s, 96 iterations


def test_the_golden_row_itself_matches(golden):
    assert deviations(golden, dict(golden)) == []


@pytest.mark.parametrize("change, flagged", [
    ({"tracking_m2s": 1.04}, False), ({"tracking_m2s": 1.06}, True),
    ({"tracking_m2s": 0.5}, False),  # a better Φ is not a failure
    ({"iterations": 1.45}, False), ({"iterations": 1.55}, True), ({"iterations": 0.45}, True),
])
def test_relative_tolerances(golden, change, flagged):
    actual = dict(golden)
    for key, factor in change.items():
        actual[key] = golden[key] * factor
    problems = deviations(golden, actual)
    assert bool(problems) == flagged, problems
    if flagged:
        assert len(problems) == 1 and ("Φ_tracking" in problems[0] or "iterations" in problems[0])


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

