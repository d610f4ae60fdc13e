"""The golden table of the paper's cases: what a solve is compared against, and how loosely.

``tests/golden/paper_cases.csv`` holds, per scenario of ``benchmarks/mpc_cases.py``, the status,
the tracking part of Φ, the mothership's position at t = 0, the replay drift and the worst CV
excursions (over [0, t1]) of a solve that was checked by hand, and the IPOPT iterations of its
presolve and its optimisation.  What defines the result is checked; the iterations are only
reported beside the golden ones: they move with the CPU and its BLAS kernels (issue 19: 137
against a golden 80), and a healthy machine must pass.  It is a regression net, not a truth: a
change that moves these numbers on purpose (a new formulation) regenerates it with
``python benchmarks/regenerate_golden.py`` and says so in its commit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

import gekko_tow as gt
from gekko_tow.simulation.replay import BAND_TOLERANCE, DRIFT_LIMIT_M

GOLDEN = Path(__file__).resolve().parent / "golden" / "paper_cases.csv"
EXCURSIONS = ["worst_excursion_opt_pct", "worst_excursion_replay_pct"]
P_M0 = ["p_m0_n_m", "p_m0_e_m", "p_m0_d_m"]
ITERATIONS = ["presolve_iterations", "optimisation_iterations"]  # reported, never checked
COLUMNS = ("scenario", "status", "tracking_m2s", *P_M0, "replay_drift_m", *EXCURSIONS, *ITERATIONS)
SOLVED = "ok"               # the status of a solved case (gekko_tow.study.outcome_table's)

TRACKING_REL = 0.05        # Φ_tracking may grow by 5 % (a smaller Φ is not a failure) ...
TRACKING_FLOOR_M2S = 0.05  # ... or by this much: below it the drogue is within ~3 cm RMS of its path
P_M0_M = 1.0               # ‖p_m^0 - golden‖ (m)
EXCURSION_PCT = 100 * BAND_TOLERANCE  # a CV's worst excursion, % of its band: the solver's own limit


def golden_row(scenario: str, result: gt.TrajectoryResult) -> dict:
    """The golden-table row of one solved scenario."""
    row = gt.summarize(result)
    return {"scenario": scenario, "status": SOLVED, **{c: row[c] for c in COLUMNS[2:]}}


def load_golden() -> pd.DataFrame:
    return pd.read_csv(GOLDEN).set_index("scenario")


def deviations(expected: pd.Series | dict, actual: dict) -> list[str]:
    """What in ``actual`` is outside the tolerances around ``expected`` (empty: it matches).

    The status must be the golden one; Φ_tracking may not grow beyond its tolerance; p_m^0 must
    stay within P_M0_M.  The replay drift and the CV excursions are held to the solver's own limits
    (:data:`gekko_tow.simulation.replay.DRIFT_LIMIT_M`, :data:`EXCURSION_PCT`), not to the golden
    values.  The iterations are not checked (:func:`iteration_report` shows them).
    """
    if actual["status"] != expected["status"]:
        return [f"status {actual['status']} (golden {expected['status']}): {actual.get('error', '')}".rstrip(": ")]
    out = []
    allowed = max(expected["tracking_m2s"] * (1 + TRACKING_REL), expected["tracking_m2s"] + TRACKING_FLOOR_M2S)
    if actual["tracking_m2s"] > allowed:
        out.append(f"Φ_tracking {actual['tracking_m2s']:.6g} m²s > {allowed:.6g} "
                   f"(golden {expected['tracking_m2s']:.6g} + {TRACKING_REL:.0%})")
    shift = float(np.linalg.norm([actual[c] - expected[c] for c in P_M0]))
    if shift > P_M0_M:
        out.append(f"p_m^0 moved {shift:.3g} m > {P_M0_M:g} m from the golden "
                   f"({', '.join(f'{expected[c]:.2f}' for c in P_M0)})")
    if actual["replay_drift_m"] > DRIFT_LIMIT_M:
        out.append(f"replay drift {actual['replay_drift_m']:.3f} m > {DRIFT_LIMIT_M:g} m")
    for column in EXCURSIONS:
        if actual[column] > EXCURSION_PCT:
            where = "at the time points" if column.endswith("opt_pct") else "in the replay"
            out.append(f"worst CV excursion {where} {actual[column]:.3g} % of its band > {EXCURSION_PCT:g} %")
    return out


def iteration_report(expected: pd.Series | dict, actual: dict) -> str:
    """The IPOPT iterations of each solve beside the golden ones (information, never a failure)."""
    return ", ".join(f"{c.split('_')[0]} {actual[c]} (golden {int(expected[c])})" for c in ITERATIONS)


def assert_matches_golden(scenario: str, outcome: gt.study.Outcome) -> None:
    """The study test's solve of ``scenario`` is within the tolerances of its golden row; its
    iterations are printed beside the golden ones (``pytest -rP`` shows them)."""
    expected = load_golden().loc[scenario]
    actual = golden_row(scenario, outcome.result) if outcome.ok else {"status": "failed", "error": outcome.error}
    problems = deviations(expected, actual)
    assert not problems, (f"{scenario} moved from tests/golden/paper_cases.csv: {'; '.join(problems)} "
                          f"(if on purpose, run benchmarks/regenerate_golden.py)")
    print(f"{scenario}: IPOPT iterations {iteration_report(expected, actual)}")
