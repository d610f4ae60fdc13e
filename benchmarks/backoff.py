"""Benchmark: margins for gusts — the closed loop's tracking against its time outside a limit, per
back-off k, on the compiled (CasADi) back end.

Not a test: it measures.  The closed-loop study's orbit (``studies/closed_loop.py``: Section V.A,
5 m/s wind, 5-link plant, the 2-link controller on the wind measured at the mothership) is flown
in light and moderate Dryden turbulence, a few seeds each, once open loop and once closed loop
per k (the controller plans against every band tightened by k·σ at each end,
:mod:`gekko_tow.optimisation.margins`).  Per turbulence and k it writes the mean RMS error, the
mean time outside any limit and the worst excursion, beside the open loop's in the same gusts;
and the spread σ the margins assume against the one measured in the plant (open loop in the gusts
minus open loop in calm air, from 20 s on).  Figure: tracking against time outside.

    python benchmarks/backoff.py [--grid light:0,0.5,1,1.5,2 moderate:0,0.5,1,1.5,2] [--seeds 3]
                                 [--laps 1] [--jobs 2] [--out results/backoff] [--quick]
    python benchmarks/backoff.py --merge DIR DIR ... --out DIR   (the runs' tables together, no flight)
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np
import pandas as pd
from gekko_tow.studies import closed_loop as study

import gekko_tow as gt
from gekko_tow.optimisation.control import SETTLE_TIME
from gekko_tow.optimisation.margins import backoff_margins, gust_spread
from gekko_tow.reporting.backoff_plots import plot_backoff_tradeoff
from gekko_tow.simulation.replay import cv_column
from gekko_tow.simulation.turbulence import W20

BACKOFFS = (0.0, 0.5, 1.0, 1.5, 2.0)
QUICK_BACKOFFS, QUICK_STEPS = (0.0, 1.0), 6  # --quick: moderate, one seed, six steps, horizon 12 s
HEADERS = {"turbulence": "turbulence", "backoff": "k", "flights": "flights",
           "closed_rms_m": "closed RMS (m)", "open_rms_m": "open RMS (m)",
           "closed_time_outside_pct": "closed time outside (%)", "open_time_outside_pct": "open time outside (%)",
           "closed_worst_excursion_pct": "closed worst (% band)", "open_worst_excursion_pct": "open worst (% band)",
           "closed_worst_limit": "closed worst limit", "fallbacks": "fallbacks", "stopped": "plant stopped",
           "rtf_median": "real-time factor median"}


def _open(job):
    """The open-loop plan through one seed's gusts (None: calm)."""
    problem, intensity, seed, start = job
    plant = study._plant(problem, intensity, seed) if intensity else \
        gt.Plant.in_turbulence(problem.system, problem.wind, None, links=study.PLANT_LINKS)
    return ("open", intensity, seed, None, gt.fly_open_loop(problem, plant, start))


def _closed(job):
    """The closed loop with back-off k through one seed's gusts."""
    problem, intensity, seed, start, settings, tuning, k = job
    plant = study._plant(problem, intensity, seed)
    began = time.perf_counter()
    flight = gt.fly_closed_loop(problem, plant, tuning=tuning, settings=dataclasses.replace(settings, backoff=k),
                                start=start)
    print(f"[{intensity} seed {seed} k={k:g}] RMS {flight.summary()['rms_error_m']:.2f} m, outside "
          f"{flight.time_outside_pct():.1f} % ({time.perf_counter() - began:.0f} s)", flush=True)
    return ("closed", intensity, seed, k, flight)


def measured_spread(calm, gusty, names) -> dict:
    """σ of (gusty − calm) of each CV on the same 0.1 s grid, from SETTLE_TIME on."""
    rows = min(len(calm.flight), len(gusty.flight))
    keep = calm.flight[gt.TIME].to_numpy()[:rows] >= SETTLE_TIME
    keep = keep if keep.sum() > 1 else np.ones(rows, bool)  # a flight shorter than the settling: all of it
    return {name: float(np.std(gusty.flight[cv_column(name)].to_numpy()[:rows][keep]
                               - calm.flight[cv_column(name)].to_numpy()[:rows][keep])) for name in names}


def tables(flown: list, problem, settings) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The trade-off per turbulence and k, and the spread assumed against the one measured."""
    opened = {(i, s): f for kind, i, s, _, f in flown if kind == "open"}
    closed = [(i, s, k, f) for kind, i, s, k, f in flown if kind == "closed"]
    rows = []
    for (intensity, k), group in pd.DataFrame(closed, columns=["i", "s", "k", "f"]).groupby(["i", "k"], sort=False):
        c = [f.summary() for f in group["f"]]
        o = [opened[(intensity, s)].summary() for s in group["s"]]
        worst = max(c, key=lambda r: r["worst_excursion_pct"])
        rows.append({"turbulence": intensity, "backoff": k, "flights": len(c),
                     "closed_rms_m": np.mean([r["rms_error_m"] for r in c]),
                     "open_rms_m": np.mean([r["rms_error_m"] for r in o]),
                     "closed_time_outside_pct": np.mean([r["time_outside_limits_pct"] for r in c]),
                     "open_time_outside_pct": np.mean([r["time_outside_limits_pct"] for r in o]),
                     "closed_worst_excursion_pct": worst["worst_excursion_pct"],
                     "open_worst_excursion_pct": max(r["worst_excursion_pct"] for r in o),
                     "closed_worst_limit": worst["worst_limit"],
                     "fallbacks": sum(r["fallbacks"] for r in c),
                     "stopped": sum(bool(r["stopped"]) for r in c),
                     "rtf_median": float(np.median([r["real_time_factor_median"] for r in c]))})
    trade = _sorted(pd.DataFrame(rows))
    calm = opened.get((None, 0))
    spread = []
    names = list(problem.cv_bands)
    for intensity in dict.fromkeys(i for i, _ in opened if i):
        scales = gt.DrydenScales.low_altitude(float(-gt.sample(problem.path, [0.0])[2, 0]), intensity)
        assumed = gust_spread(problem, scales)
        measured = [measured_spread(calm, f, names) for (i, _), f in opened.items() if i == intensity]
        for name in names:
            spread.append({"turbulence": intensity, "limit": name, "sigma_assumed": assumed[name],
                           "sigma_measured_open_loop": float(np.mean([m[name] for m in measured]))})
    return trade, pd.DataFrame(spread)


def _sorted(trade: pd.DataFrame) -> pd.DataFrame:
    order = {name: n for n, name in enumerate(W20)}
    return trade.iloc[np.lexsort((trade["backoff"], trade["turbulence"].map(order)))].reset_index(drop=True)


def run(out_dir: str, grid: dict, seeds: int, laps: float, jobs: int, quick: bool) -> pd.DataFrame:
    """Fly every (turbulence, k) of ``grid`` (turbulence → ks) and seed; write the table and figure."""
    settings, tuning = study.SETTINGS, study.TUNING
    problem = study.cases(laps=laps)["orbit"]
    if quick:
        problem = dataclasses.replace(problem, duration=study.STEP * QUICK_STEPS)
        settings = dataclasses.replace(settings, horizon=study.QUICK_HORIZON)
    for intensity, backoffs in grid.items():  # every k against its turbulence's bands, before any work
        for k in backoffs:
            gt.ClosedLoopSettings(backoff=k)
            backoff_margins(problem, k, gt.DrydenScales.low_altitude(100.0, intensity))
    calm = gt.Plant.in_turbulence(problem.system, problem.wind, None, links=study.PLANT_LINKS)
    print(f"open-loop plan and start ({problem.duration:g} s, free initial state)", flush=True)
    start = gt.flight_start(problem, calm, settings.horizon, gt.MPCTuning(backend=tuning.backend))
    work = [(_open, (problem, None, 0, start))]
    work += [(_open, (problem, i, s, start)) for i in grid for s in range(seeds)]
    work += [(_closed, (problem, i, s, start, settings, tuning, k)) for i, backoffs in grid.items()
             for k in backoffs for s in range(seeds)]
    began = time.perf_counter()
    if jobs <= 1:
        flown = [function(job) for function, job in work]
    else:
        with gt.study.job_batch(jobs) as batch:
            for function, job in work:
                batch.submit(function, job)
            flown = [finished.result() for finished in batch]
    trade, spread = tables(flown, problem, settings)
    load = os.getloadavg()
    note = (f"Orbit of the closed-loop study ({problem.duration:g} s, step {study.STEP:g} s), controller on the "
            f"{tuning.backend} back end, horizon {settings.horizon:g} s, wind '{settings.wind}' "
            f"({settings.wind_filter:g} s filter), TR_INIT {tuning.tr_init}, TAU {tuning.tau:g} s; {seeds} seed(s) "
            f"per turbulence; means over seeds, worst excursions the worst.  {len(work)} flights in "
            f"{time.perf_counter() - began:.0f} s wall with {jobs} job(s); load average at the end "
            f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores.")
    with gt.study.staged_output(out_dir) as scratch:
        trade.to_csv(scratch / "backoff_table.csv", index=False)
        spread.to_csv(scratch / "backoff_spread.csv", index=False)
        fig = plot_backoff_tradeoff(trade, title=f"margins for gusts: orbit, {seeds} seed(s), {tuning.backend}")
        fig.savefig(scratch / "backoff_tradeoff.png", dpi=110)
        text = "\n".join(["# Margins for gusts: tracking against time outside a limit", "",
                          gt.study.markdown_table(trade, HEADERS), "", note, "",
                          "## The spread the margins assume against the plant's (open loop)", "",
                          gt.study.markdown_table(spread), "", "![trade-off](backoff_tradeoff.png)", ""])
        (scratch / "backoff.md").write_text(text, encoding="utf-8")
    print(text)
    return trade


def merged(out_dir: str, dirs) -> pd.DataFrame:
    """Only the table and figure of earlier runs' tables together (no flight)."""
    trade = _sorted(pd.concat([pd.read_csv(f"{d}/backoff_table.csv") for d in dirs],
                              ignore_index=True).fillna({"closed_worst_limit": ""}))
    with gt.study.staged_output(out_dir) as scratch:
        trade.to_csv(scratch / "backoff_table.csv", index=False)
        plot_backoff_tradeoff(trade, title="margins for gusts: orbit, casadi").savefig(
            scratch / "backoff_tradeoff.png", dpi=110)
        text = "\n".join(["# Margins for gusts (merged runs)", "", gt.study.markdown_table(trade, HEADERS), "",
                          f"Rows from {', '.join(dirs)}.", "", "![trade-off](backoff_tradeoff.png)", ""])
        (scratch / "backoff.md").write_text(text, encoding="utf-8")
    print(text)
    return trade


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", nargs="+", metavar="TURBULENCE:K,K",
                        default=[f"{i}:{','.join(f'{k:g}' for k in BACKOFFS)}" for i in ("light", "moderate")])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--laps", type=float, default=1.0)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="results/backoff")
    parser.add_argument("--quick", action="store_true", help="moderate, one seed, six steps, k = 0 and 1")
    parser.add_argument("--merge", nargs="+", default=(), metavar="DIR",
                        help="only write the table and figure of these earlier runs' output folders together")
    args = parser.parse_args(argv)
    if args.merge:
        merged(args.out, args.merge)
        return 0
    try:
        grid = {"moderate": QUICK_BACKOFFS} if args.quick else {
            item.partition(":")[0]: tuple(float(k) for k in item.partition(":")[2].split(",")) for item in args.grid}
    except ValueError:
        parser.error(f"--grid {' '.join(args.grid)}: each TURBULENCE:K,K,... with numbers K")
    if not set(grid) <= set(W20):
        parser.error(f"--grid: turbulence must be one of {', '.join(W20)}")
    seeds = 1 if args.quick else args.seeds
    try:
        run(args.out, grid, seeds, args.laps, args.jobs, args.quick)
    except gt.ScenarioError as err:
        parser.error(str(err))
    return 0


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
