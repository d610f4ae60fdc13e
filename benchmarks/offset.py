"""Benchmark: offset-free tracking in calm air — what the 5-link plant costs the closed loop, and
how much of it the drogue-bias estimate removes, on the compiled (CasADi) back end.

Not a test: it measures.  The closed-loop study's cases (``studies/closed_loop.py``: the
Section V.A orbit and the V.C tow-in, 5 m/s wind) are flown in calm air closed loop on the
5-link plant once without offset-free tracking (the baseline) and once per T_d, and once on a
2-link plant (the controller's model exactly: no mismatch).  Each row gives the RMS error over
the flight and where the path is free (the samples at which the mismatch-free flight is within
``FREE`` m of the path; elsewhere the limits hold the plan itself off it), and their ratios to the
baseline of the same run.

    python benchmarks/offset.py [--cases orbit,towin] [--offset-times 4,8] [--laps 2] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
import pandas as pd
from gekko_tow.studies import closed_loop as study

import gekko_tow as gt

FREE = 0.25  # m: the mismatch-free flight this close to the path means no limit holds the plan off it
QUICK_STEPS, QUICK_HORIZON = 8, 12.0  # --quick: the orbit, eight steps, a 12 s horizon


def _fly(problem, links: int, start, settings, tuning) -> tuple:
    plant = gt.Plant.in_turbulence(problem.system, problem.wind, None, links=links)
    began = time.process_time()
    flight = gt.fly_closed_loop(problem, plant, tuning=tuning, settings=settings, start=start)
    return flight, time.process_time() - began


def run(cases, offset_times, laps: float, quick: bool) -> pd.DataFrame:
    tuning = dataclasses.replace(gt.CONTROLLER_TUNING, backend="casadi")
    plan = gt.MPCTuning(backend="casadi")
    settings = dataclasses.replace(study.SETTINGS, horizon=QUICK_HORIZON) if quick else study.SETTINGS
    rows = []
    for name, problem in study.cases(laps=laps).items():
        if name not in cases:
            continue
        if quick:
            problem = dataclasses.replace(problem, duration=study.STEP * QUICK_STEPS)
        starts = {links: gt.flight_start(problem, gt.Plant.in_turbulence(problem.system, problem.wind, None,
                                                                          links=links), settings.horizon, plan)
                  for links in (2, study.PLANT_LINKS)}
        exact, cpu = _fly(problem, 2, starts[2], settings, tuning)
        free = exact.flight["tracking_error_m"].to_numpy() < FREE
        flights = {("2-link plant (no mismatch)", None): (exact, cpu)}
        for offset_time in (None, *offset_times):
            flights[(f"{study.PLANT_LINKS}-link plant", offset_time)] = _fly(
                problem, study.PLANT_LINKS, starts[study.PLANT_LINKS],
                dataclasses.replace(settings, offset_time=offset_time), tuning)
        for (plant, offset_time), (flight, cpu) in flights.items():
            error = flight.flight["tracking_error_m"].to_numpy()
            n = min(error.size, free.size)
            rows.append({"case": name, "plant": plant, "offset_time_s": offset_time,
                         "rms_m": float(np.sqrt(np.mean(error ** 2))),
                         "rms_free_m": float(np.sqrt(np.mean(error[:n][free[:n]] ** 2))) if free.any() else np.nan,
                         "time_outside_pct": flight.time_outside_pct(), "cpu_s": cpu})
    table = pd.DataFrame(rows)
    for name, group in table.groupby("case"):
        base = group[(group["plant"] != "2-link plant (no mismatch)") & group["offset_time_s"].isna()].iloc[0]
        for column in ("rms_m", "rms_free_m"):
            table.loc[group.index, f"{column}_ratio"] = group[column] / base[column]
    return table


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="orbit,towin")
    parser.add_argument("--offset-times", default="4,8", help="comma-separated T_d, s")
    parser.add_argument("--laps", type=float, default=study.LAPS)
    parser.add_argument("--quick", action="store_true", help="the orbit, eight steps, a 12 s horizon")
    args = parser.parse_args(argv)
    cases = ("orbit",) if args.quick else tuple(args.cases.split(","))
    table = run(cases, [float(t) for t in args.offset_times.split(",")], args.laps, args.quick)
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    return 0


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))  # Ctrl-C, SIGTERM: no apm, no run folder left
