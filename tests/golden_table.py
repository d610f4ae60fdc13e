"""The golden table of the paper's cases: what a solve is compared against, and how loosely.

``tests/golden/paper_cases.csv`` holds, per scenario of ``benchmarks/mpc_cases.py``, the
tracking part of Φ, the IPOPT iterations, the mothership's position at t = 0 and the replay
drift of a solve that was checked by hand.  It is a regression net, not a truth: a change that
moves these numbers on purpose (a new formulation, a faster solve with other iterations)
regenerates it with ``python benchmarks/regenerate_golden.py`` and says so in its commit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

import gekko_tow as gt
from gekko_tow.simulation.replay import DRIFT_LIMIT_M

GOLDEN = Path(__file__).resolve().parent / "golden" / "paper_cases.csv"
COLUMNS = ("scenario", "tracking_m2s", "iterations", "p_m0_n_m", "p_m0_e_m", "p_m0_d_m", "replay_drift_m")
P_M0 = ["p_m0_n_m", "p_m0_e_m", "p_m0_d_m"]

TRACKING_REL = 0.05        # Φ_tracking may grow by 5 % (a smaller Φ is not a failure) ...
TRACKING_FLOOR_M2S = 0.05  # ... or by this much: below it the drogue is within ~3 cm RMS of its path
ITERATIONS_REL = 0.5       # IPOPT iterations within ±50 %
P_M0_M = 1.0               # ‖p_m^0 - golden‖ (m)


def golden_row(scenario: str, result: gt.TrajectoryResult) -> dict:
    """The golden-table row of one solved scenario."""
    row = gt.summarize(result)
    return {"scenario": scenario, **{c: row[c] for c in COLUMNS[1:]}}


def load_golden() -> pd.DataFrame:
    return pd.read_csv(GOLDEN).set_index("scenario")


def deviations(expected: pd.Series | dict, actual: dict) -> list[str]:
    """What in ``actual`` is outside the tolerances around ``expected`` (empty: it matches).

    The replay drift is held to the solver's own limit
    (:data:`gekko_tow.simulation.replay.DRIFT_LIMIT_M`), not to the golden value.
    """
    out = []
    allowed = max(expected["tracking_m2s"] * (1 + TRACKING_REL), expected["tracking_m2s"] + TRACKING_FLOOR_M2S)
    if actual["tracking_m2s"] > allowed:
        out.append(f"Φ_tracking {actual['tracking_m2s']:.6g} m²s > {allowed:.6g} "
                   f"(golden {expected['tracking_m2s']:.6g} + {TRACKING_REL:.0%})")
    low, high = expected["iterations"] * (1 - ITERATIONS_REL), expected["iterations"] * (1 + ITERATIONS_REL)
    if not low <= actual["iterations"] <= high:
        out.append(f"iterations {actual['iterations']} outside [{low:g}, {high:g}] "
                   f"(golden {expected['iterations']:g} ± {ITERATIONS_REL:.0%})")
    shift = float(np.linalg.norm([actual[c] - expected[c] for c in P_M0]))
    if shift > P_M0_M:
        out.append(f"p_m^0 moved {shift:.3g} m > {P_M0_M:g} m from the golden "
                   f"({', '.join(f'{expected[c]:.2f}' for c in P_M0)})")
    if actual["replay_drift_m"] > DRIFT_LIMIT_M:
        out.append(f"replay drift {actual['replay_drift_m']:.3f} m > {DRIFT_LIMIT_M:g} m")
    return out


def assert_matches_golden(scenario: str, outcome: gt.Outcome) -> None:
    """The study test's solve of ``scenario`` is within the tolerances of its golden row."""
    assert outcome.ok, outcome.error
    problems = deviations(load_golden().loc[scenario], golden_row(scenario, outcome.result))
    assert not problems, (f"{scenario} moved from tests/golden/paper_cases.csv: {'; '.join(problems)} "
                          f"(if on purpose, run benchmarks/regenerate_golden.py)")
