"""Beyond the paper: receding-horizon MPC flying a mismatched plant through Dryden turbulence.

Two cases in a 5 m/s wind from the west — the Section V.A constant-ground-speed orbit and the
Section V.C tow-in (with tension limits) — each flown for two laps of the orbit, in light and
moderate MIL-F-8785C turbulence, several seeds each.  The plant has a 5-link cable with the
paper's pushing spring and gusts at every joint; the controller is the paper's 2-link model,
re-solved every 2 s over a short horizon.  Every flight is compared with the open-loop
trajectory (one solve over the whole flight, free initial state) flown through the *same*
gusts and the same plant from the same state.

    python studies/closed_loop.py [--out results/closed_loop] [--seeds 5] [--jobs 2] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
import pandas as pd

import gekko_tow as gt

TITLE = "Beyond the paper: closed-loop MPC in turbulence on a 5-link plant"

WIND = (0.0, 5.0, 0.0)
ORBIT = gt.ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)
TOW_IN = gt.StraightToOrbit(radius=100.0, ground_speed=12.0, altitude=100.0, t_a=20.0)
STEP = 2.0
LAPS = 2
INTENSITIES = ("light", "moderate")
SEEDS = 5
PLANT_LINKS = 5
# 30 s horizon; the wind the mothership measures, low-passed over 5 s, held over the horizon; the
# library's controller tuning (CV reference trajectories from a V_a, γ_a measured outside its band, TAU = 5 s).
SETTINGS = gt.ClosedLoopSettings(wind="estimate", wind_filter=5.0)
# The compiled back end: a re-solve every control step is where speed is the point (GEKKO's took
# 3.8 s a 2 s step); --backend gekko flies the reference controller.
BACKEND = "casadi"
TUNING = dataclasses.replace(gt.CONTROLLER_TUNING, backend=BACKEND)
QUICK_STEPS, QUICK_HORIZON = 4, 12.0  # --quick: the orbit, moderate, one seed, four steps

HEADERS = {
    "case": "case", "turbulence": "turbulence", "flights": "flights",
    "closed_rms_m": "closed RMS (m)", "open_rms_m": "open RMS (m)", "rms_ratio": "closed/open RMS",
    "closed_rms_settled_m": "closed RMS from 20 s (m)", "open_rms_settled_m": "open RMS from 20 s (m)",
    "closed_max_m": "closed max (m)", "open_max_m": "open max (m)",
    "closed_worst_excursion_pct": "closed worst excursion (% band)",
    "open_worst_excursion_pct": "open worst excursion (% band)",
    "closed_time_outside_pct": "closed time outside a limit (%)",
    "open_time_outside_pct": "open time outside a limit (%)",
    "solve_median_s": "solve median (s)", "solve_max_s": "solve max (s)",
    "apm_median_s": "of which the solver, median (s)",
    "iterations_median": "it./step median",
    "rtf_median": "real-time factor median", "rtf_max": "real-time factor max", "fallbacks": "fallbacks",
    "stopped": "plant stopped",
}


def _laps_duration(path, laps: float = LAPS) -> float:
    """``laps`` laps of the orbit (after the straight for the tow-in), whole control steps."""
    laps = laps * 2 * np.pi * ORBIT.radius / ORBIT.ground_speed
    lead = getattr(path, "t_a", 0.0)
    return STEP * np.ceil((lead + laps) / STEP - 1e-9)


def _controller_note(settings, tuning) -> str:
    """What the controller knows of the wind and how it treats its limits, in words."""
    wind = {"mean": "the mean wind",
            "estimate": f"the wind measured at the mothership ({settings.wind_filter:g} s low-pass)",
            "air_data": f"the wind measured at the mothership and the drogue ({settings.wind_filter:g} s "
                        f"low-pass), blended along the cable",
            "true": "the plant's true wind at its joints (a bound, not a measurement)"}[settings.wind]
    if settings.wind != "mean":
        wind += (", held over the horizon" if settings.gust_memory is None
                 else f", its gust forecast to decay over {settings.gust_memory:g} s")
    limits = (f"CV reference trajectories from a measured value outside its band, TAU {tuning.tau:g} s"
              if tuning.tr_init
              else "the full dead-band from t_k")
    margins = f"; bands backed off by {settings.backoff:g}·σ of the gusts" if settings.backoff else ""
    return f"{wind}; FSTATUS {settings.feedback:g} on V_a and γ_a; {limits}{margins}"


def cases(quick: bool = False, laps: float = LAPS) -> dict:
    system = gt.load_system("flight_test")
    if quick:
        return {"orbit": gt.TrackingProblem(system, ORBIT, WIND, STEP * QUICK_STEPS, STEP)}
    return {"orbit": gt.TrackingProblem(system, ORBIT, WIND, _laps_duration(ORBIT, laps), STEP),
            "towin": gt.TrackingProblem(system, TOW_IN, WIND, _laps_duration(TOW_IN, laps), STEP,
                                        tension_limits=True)}


def _plant(problem, intensity: str, seed: int):
    altitude = float(-gt.sample(problem.path, [0.0])[2, 0])
    return gt.Plant.in_turbulence(problem.system, problem.wind, intensity, seed=seed, links=PLANT_LINKS,
                                  altitude=altitude)


def _fly(job):
    """One (case, intensity, seed): the closed loop and the open-loop plan through the same gusts."""
    name, problem, intensity, seed, start, settings, tuning = job
    plant = _plant(problem, intensity, seed)
    began = time.perf_counter()
    closed = gt.fly_closed_loop(problem, plant, tuning=tuning, settings=settings, start=start)
    opened = gt.fly_open_loop(problem, plant, start) if start.plan is not None else None
    return name, intensity, seed, closed, opened, time.perf_counter() - began


def _rows(flown) -> pd.DataFrame:
    rows = []
    for name, intensity, seed, closed, opened, wall in flown:
        row = {"case": name, "turbulence": intensity, "seed": seed, "wall_time_s": wall}
        row.update({f"closed_{k}": v for k, v in closed.summary().items()})
        if opened is not None:
            row.update({f"open_{k}": v for k, v in opened.summary().items()})
        rows.append(row)
    return pd.DataFrame(rows)


def summary_table(flights: pd.DataFrame) -> pd.DataFrame:
    """Per case and intensity: mean RMS over seeds (and their ratio), worst of the rest."""
    out = []
    for (case, intensity), g in flights.groupby(["case", "turbulence"], sort=False):
        has_open = "open_rms_error_m" in g and g["open_rms_error_m"].notna().all()
        row = {"case": case, "turbulence": intensity, "flights": len(g),
               "closed_rms_m": g["closed_rms_error_m"].mean(),
               "closed_rms_settled_m": g["closed_rms_error_settled_m"].mean(),
               "closed_max_m": g["closed_max_error_m"].max(),
               "closed_worst_excursion_pct": g["closed_worst_excursion_pct"].max(),
               "closed_time_outside_pct": g["closed_time_outside_limits_pct"].mean(),
               "solve_median_s": g["closed_solve_time_median_s"].median(),
               "solve_max_s": g["closed_solve_time_max_s"].max(),
               "apm_median_s": g["closed_solver_time_median_s"].median(),
               "iterations_median": g["closed_iterations_median"].median(),
               "rtf_median": g["closed_real_time_factor_median"].median(),
               "rtf_max": g["closed_real_time_factor_max"].max(),
               "fallbacks": int(g["closed_fallbacks"].sum()),
               "stopped": int((g["closed_stopped"] != "").sum())}
        if has_open:
            row.update(open_rms_m=g["open_rms_error_m"].mean(), open_rms_settled_m=g["open_rms_error_settled_m"].mean(),
                       open_max_m=g["open_max_error_m"].max(),
                       open_worst_excursion_pct=g["open_worst_excursion_pct"].max(),
                       open_time_outside_pct=g["open_time_outside_limits_pct"].mean())
            row["rms_ratio"] = row["closed_rms_m"] / row["open_rms_m"]
        out.append(row)
    return pd.DataFrame(out)


def claims(table: pd.DataFrame) -> list[str]:
    """The issue's targets, each checked against the measured table."""
    lines = []
    moderate = table[table["turbulence"] == "moderate"]
    if "rms_ratio" in table:
        for row in moderate.itertuples():
            lines.append(gt.study.claim(f"{row.case}, moderate turbulence: closed-loop drogue RMS ≤ ½ the open-loop "
                                        f"RMS on the same gusts", row.rms_ratio <= 0.5,
                                        f"{row.closed_rms_m:.2f} m vs {row.open_rms_m:.2f} m "
                                        f"(ratio {row.rms_ratio:.2f})"))
    for row in table.itertuples():
        lines.append(gt.study.claim(f"{row.case}, {row.turbulence}: median real-time factor < 1 (each re-solve "
                                    f"faster than the {STEP:g} s step)", row.rtf_median < 1,
                                    f"median {row.rtf_median:.2f}, max {row.rtf_max:.2f} "
                                    f"(solve median {row.solve_median_s:.2f} s, max {row.solve_max_s:.2f} s)"))
        lines.append(gt.study.claim(f"{row.case}, {row.turbulence}: no limit exceeded by more than 1 % of its band "
                                    f"in the plant (closed loop, 0.1 s grid)", row.closed_worst_excursion_pct <= 1.0,
                                    f"worst {row.closed_worst_excursion_pct:.2f} %, outside a limit "
                                    f"{row.closed_time_outside_pct:.1f} % of the time"
                                    + (f"; open loop {row.open_worst_excursion_pct:.2f} %, "
                                       f"{row.open_time_outside_pct:.1f} % of the time"
                                       if "open_worst_excursion_pct" in table else "")))
    return lines


def run(out_dir="results/closed_loop", *, quick: bool = False, jobs: int = 1, seeds: int | None = None,
        intensities=None, names=None, laps: float = LAPS, first_seed: int = 0, settings=None,
        tuning=None) -> gt.study.StudyResult:
    """Fly every case, intensity and seed closed and open loop; write the tables and figures.

    ``quick``: the orbit in moderate turbulence, one seed, four steps with a 12 s horizon.
    ``seeds``, ``intensities``, ``names`` (cases) and ``laps`` narrow the full study; the seeds are
    ``first_seed`` … ``first_seed + seeds - 1``.  ``settings`` and ``tuning`` replace the
    controller's (:data:`SETTINGS`, :data:`TUNING`), e.g. to compare what it knows of the wind.
    """
    seeds = (1 if quick else SEEDS) if seeds is None else seeds
    intensities = (("moderate",) if quick else INTENSITIES) if intensities is None else tuple(intensities)
    settings = SETTINGS if settings is None else settings
    tuning = TUNING if tuning is None else tuning
    settings = dataclasses.replace(settings, horizon=QUICK_HORIZON) if quick else settings
    plan_tuning = gt.MPCTuning(backend=tuning.backend)  # the open-loop plan on the controller's back end
    failures, jobs_list, starts = [], [], {}
    for name, problem in cases(quick, laps).items():
        if names is not None and name not in names:
            continue
        calm = gt.Plant.in_turbulence(problem.system, problem.wind, None, links=PLANT_LINKS)
        print(f"[{name}] open-loop plan and start ({problem.duration:g} s, free initial state)", flush=True)
        try:
            starts[name] = gt.flight_start(problem, calm, settings.horizon, plan_tuning)
        except gt.SolveError as err:
            failures.append(f"{name}: open-loop solve failed ({err}); flown from the fly-in, closed loop only")
            starts[name] = gt.flight_start(problem, calm, settings.horizon, plan_tuning, initial="given")
        if starts[name].plan_note:
            failures.append(f"{name}: {starts[name].plan_note}")
        jobs_list += [(name, problem, intensity, seed, starts[name], settings, tuning)
                      for intensity in intensities
                      for seed in range(first_seed, first_seed + seeds)]
    flown = []

    def done(item) -> None:
        name, intensity, seed, closed, opened, wall = item
        flown.append(item)
        s = closed.summary()
        other = f", open-loop RMS {opened.summary()['rms_error_m']:.2f} m" if opened is not None else ""
        print(f"[{name} {intensity} seed {seed}] closed-loop RMS {s['rms_error_m']:.2f} m{other}, solve median "
              f"{s['solve_time_median_s']:.2f} s, fallbacks {s['fallbacks']} ({wall:.0f} s)", flush=True)

    gt.study.each(_fly, jobs_list, jobs, done)
    flown.sort(key=lambda item: (item[0], item[1], item[2]))
    flights = _rows(flown)
    table = summary_table(flights)
    for item in flown:
        if item[3].stopped:
            failures.append(f"{item[0]} {item[1]} seed {item[2]}: plant stopped: {item[3].stopped}")
    lines = claims(table)
    with gt.study.staged_output(out_dir) as scratch:
        flights.to_csv(scratch / "closed_loop_flights.csv", index=False)
        table.to_csv(scratch / "closed_loop_table.csv", index=False)
        figures = []
        for name, intensity, seed, closed, opened, _ in flown:
            if seed != first_seed:
                continue
            shown = {"closed_loop": closed, **({"open_loop": opened} if opened is not None else {})}
            figures += gt.study.write_flights(shown, scratch, f"closed_loop_{name}_{intensity}",
                                              f"{name}, {intensity} turbulence, seed {seed}")
        notes = [f"Plant: {PLANT_LINKS}-link cable, pushing spring, Dryden gusts at every joint (frozen field, "
                 f"MIL-F-8785C scales at the drogue's altitude); controller and open-loop plan on the "
                 f"{tuning.backend} back end, 2 links, horizon "
                 f"{settings.horizon:g} s, step {STEP:g} s, {_controller_note(settings, tuning)}; "
                 f"{seeds} seed(s) per intensity "
                 f"(from {first_seed}), "
                 f"{'a few steps' if quick else f'{laps:g} lap(s)'}.  RMS "
                 f"errors are means over the seeds, maxima and excursions the worst; 'from 20 s' leaves out "
                 f"the start transient.  Solve times are wall times of each re-solve on this machine (shared).",
                 ""]
        text = "\n".join([f"# {TITLE}", "", gt.study.markdown_table(table, {k: v for k, v in HEADERS.items()
                                                                    if k in table.columns}), "", *notes,
                          "## Targets", "", *lines, "", "## Figures", "", *[f"![{n}]({n})" for n in figures], ""])
        (scratch / "closed_loop_table.md").write_text(text, encoding="utf-8")
    return gt.study.StudyResult("closed_loop", table, text, figures, not failures, failures)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/closed_loop")
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--turbulence", help="comma-separated intensities, e.g. light,moderate")
    parser.add_argument("--cases", help="comma-separated: orbit,towin")
    parser.add_argument("--laps", type=float, default=LAPS)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="one case, one seed, four steps")
    parser.add_argument("--wind", choices=gt.CLOSED_LOOP_WIND_MODES, default=SETTINGS.wind,
                        help="what the controller knows of the wind (default: %(default)s)")
    parser.add_argument("--gust-memory", type=float, default=SETTINGS.gust_memory,
                        help="s over which the model expects a measured gust to die out (default: %(default)s)")
    parser.add_argument("--feedback", type=float, default=SETTINGS.feedback,
                        help="FSTATUS of the measured airspeed and flight-path angle (default: %(default)s)")
    parser.add_argument("--horizon", type=float, default=SETTINGS.horizon,
                        help="the controller's prediction horizon, s (default: %(default)s)")
    parser.add_argument("--backend", choices=("gekko", "casadi"), default=BACKEND,
                        help="the controller's and the open-loop plan's back end (default: %(default)s)")
    parser.add_argument("--tau", type=float, default=TUNING.tau if TUNING.tr_init else None,
                        help="TAU of the CVs' reference trajectory, re-centred on the measurement at every "
                             "solve (TR_INIT=2); omitted: the full band from t_k (TR_INIT=0)")
    args = parser.parse_args(argv)
    try:
        settings = dataclasses.replace(SETTINGS, wind=args.wind, gust_memory=args.gust_memory,
                                       feedback=args.feedback, horizon=args.horizon)
        tuning = dataclasses.replace(TUNING, tr_init=0 if args.tau is None else 2,
                                     tau=TUNING.tau if args.tau is None else args.tau, backend=args.backend)
    except gt.ScenarioError as err:
        parser.error(str(err))
    try:  # the horizon problem's own check: whole control steps, at least two
        dataclasses.replace(cases(quick=True)["orbit"], duration=args.horizon)
    except gt.ScenarioError as err:
        parser.error(f"--horizon: {err}")
    intensities = args.turbulence.split(",") if args.turbulence else None
    names = args.cases.split(",") if args.cases else None
    result = run(args.out, quick=args.quick, jobs=args.jobs, seeds=args.seeds, intensities=intensities,
                 names=names, laps=args.laps, first_seed=args.first_seed, settings=settings, tuning=tuning)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
