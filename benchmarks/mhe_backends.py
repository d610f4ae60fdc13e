"""Benchmark: the moving-horizon estimator on GEKKO and on CasADi, the same readings through both.

The setting is the estimation study's part (a) without turbulence: a 2-link plant, the drogue's
C_D 1.3 times the nominal one, a wind the estimator is not told (prior: calm), the study's noisy
sensors (seeded).  For each fit (L1 dead-band, L2) and seed it prints, per back end, the median
and largest solve time, the median iterations and the fallbacks, the GEKKO/CasADi ratio of the
median solve time (measured in this run), and how far apart the two back ends' estimates are
at the steps both solved.

    nice -n 5 python benchmarks/mhe_backends.py [--window 10] [--steps 30] [--seeds 1 2]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
import pandas as pd
from gekko_tow.studies.estimation import WIND, fly_readings

import gekko_tow as gt
from gekko_tow.optimisation.estimation import EstimatorSettings, estimator_for
from gekko_tow.simulation.sensors import Sensors, SensorSettings

BACKENDS = ("gekko", "casadi")
FITS = {"L1 dead-band": 1, "L2": 2}


def estimates(system, readings, backend: str, ev_type: int, window: int) -> tuple[list, float]:
    settings = EstimatorSettings(window_steps=window, ev_type=ev_type, backend=backend, time_budget=300.0)
    began = time.perf_counter()
    with estimator_for(system, settings=settings) as estimator:
        out = [estimator.step(r) for r in readings][window:]
    return out, time.perf_counter() - began


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--window", type=int, default=EstimatorSettings().window_steps)
    parser.add_argument("--steps", type=int, default=30, help="readings per flight (one per 2 s)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args(argv)
    system = gt.load_system("flight_test").with_links(2)
    truth = dataclasses.replace(system, drogue=dataclasses.replace(
        system.drogue, drag_coefficient=1.3 * system.drogue.drag_coefficient))
    plant = gt.Plant.in_turbulence(truth, WIND, None, links=2)
    rows = []
    for seed in args.seeds:
        readings, _ = fly_readings(plant, Sensors(plant, SensorSettings(seed=seed)), 2.0 * (args.steps - 1))
        for fit, ev_type in FITS.items():
            runs = {b: estimates(system, readings, b, ev_type, args.window) for b in BACKENDS}
            row = {"fit": fit, "seed": seed}
            for b, (found, wall) in runs.items():
                solved = [e for e in found if not e.fallback]
                row.update({f"{b}_wall_s": wall, f"{b}_fallbacks": len(found) - len(solved),
                            f"{b}_solve_median_s": np.median([e.solve_time_s for e in solved]) if solved else np.nan,
                            f"{b}_solve_max_s": max((e.solve_time_s for e in solved), default=np.nan),
                            f"{b}_iterations_median": np.median([e.iterations for e in solved]) if solved else np.nan,
                            f"{b}_final_cd_error_pct": 100 * (found[-1].drogue_cd / truth.drogue.drag_coefficient - 1),
                            f"{b}_final_wind_error_m_s": float(np.linalg.norm(found[-1].wind - np.asarray(WIND)))})
            both = [(g, c) for g, c in zip(runs["gekko"][0], runs["casadi"][0]) if not g.fallback and not c.fallback]
            cd = np.array([100 * abs(c.drogue_cd / g.drogue_cd - 1) for g, c in both])
            wind = np.array([np.linalg.norm(c.wind - g.wind) for g, c in both])
            row.update({"steps_both_solved": len(both), "solve_ratio_gekko_over_casadi":
                        row["gekko_solve_median_s"] / row["casadi_solve_median_s"],
                        "cd_apart_median_pct": np.median(cd) if both else np.nan,
                        "cd_apart_max_pct": cd.max() if both else np.nan,
                        "wind_apart_median_m_s": np.median(wind) if both else np.nan,
                        "wind_apart_max_m_s": wind.max() if both else np.nan})
            rows.append(row)
            print(pd.Series(row).to_string(), "\n", flush=True)
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 200, "display.max_columns", 40):
        print(table.round(3).T.to_string())
    return 0


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))  # Ctrl-C, SIGTERM: no apm, no run folder left
