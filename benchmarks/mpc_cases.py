"""Benchmark: solve the paper's trajectory-generation cases and print where the time goes.

Not a test: it measures.  Each case is a shipped scenario (``models/scenarios``), solved and
replayed.  Per case it prints the wall time of each phase (guess = forward-simulated fly-in,
build = GEKKO model, pre = COLDSTART pass, opt = the optimisation, replay = the independent
integrator) with IPOPT iterations; the CPU time of Python (guess, build, replay) and of APM
(both solves) and APM CPU per IPOPT iteration, which other jobs on the machine disturb far
less than wall times; wall seconds per optimisation iteration; the share of the
optimisation's solve time APM spends evaluating residuals and derivatives (its DIAGLEVEL=1
timers; the rest is IPOPT's linear algebra and bookkeeping); Φ_tracking (∫‖e‖²dt, m²s);
Φ over the reported horizon [0, t1] (the periodic lever's Φ_track covers one lap; Φ_t1 is the
optimiser's over [0, t1], for a periodic solution the lap repeated, and Φ_t1 rep the replay's);
replay drift (m, every lap of a periodic
replay), the largest lap-to-lap difference of the replayed drogue (lapdif, periodic only) and the
worst limit excursion (% of the band's width, optimiser nodes and replay).  A fast but dishonest
solution shows.  ``--backend both`` (or ``--lever casadi``) measures GEKKO and the compiled CasADi
back end side by side: CasADi's IPOPT runs inside Python, so its CPU is all in ``py cpu`` and
``apm cpu`` is 0; compare the sum.
"""
from __future__ import annotations

import argparse
import inspect
import json
import os
import platform
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from workers import run_benchmark, worker_result  # benchmarks/workers.py, beside this script

PAPER_CASES = ("sec5a_wind0_free", "sec5a_wind5_free", "sec5a_wind10_free",
               "sec5b_wind5_free", "sec5b_wind10_free",
               "sec5c_towin_wind0", "sec5c_towin_wind5", "sec5c_towin_wind10")


def _options(**options):
    """A model hook that sets APM options after the model is built."""
    def hook(m):
        for key, value in options.items():
            setattr(m.options, key, value)
    return hook


def _ipopt(*lines):
    """A tuning change: these lines as IPOPT's option file."""
    return lambda p, t: (p, _replace(t, solver_options=tuple(lines)))


# A lever: (what it changes, (problem, tuning) -> (problem, tuning) or None, model hook or None).
# Model hooks run on the GEKKO model right after it is built (a measurement harness only: a
# setting that wins becomes a tuning field or code).
LEVERS: dict = {
    "casadi": ("the compiled CasADi back end (backend = 'casadi') instead of GEKKO",
               lambda p, t: (p, _replace(t, backend="casadi")), None),
    "nodes3": ("NODES = 3 instead of the scenario's", lambda p, t: (p, _replace(t, nodes=3)), None),
    "links5": ("N = 5 cable links instead of the scenario's",
               lambda p, t: (_replace(p, system=p.system.with_links(5)), t), None),
    "tol1e-4": ("APM OTOL = RTOL = 1e-4 (default 1e-6)", None, _options(OTOL=1e-4, RTOL=1e-4)),
    "monotone": ("IPOPT mu_strategy monotone (the tuning's default: adaptive)", _ipopt("mu_strategy monotone"), None),
    "ma27": ("IPOPT linear_solver ma27 (default ma57)", _ipopt("mu_strategy adaptive", "linear_solver ma27"), None),
    "probing": ("IPOPT adaptive barrier with mu_oracle probing (default quality-function)",
                _ipopt("mu_strategy adaptive", "mu_oracle probing"), None),
    "periodic": ("initial = 'periodic' (one lap, every state and a_m periodic) instead of the scenario's "
                 "lead-in; closed paths only", lambda p, t: (_replace(p, initial="periodic", lead_in=None), t), None),
}


def _install_hook(hook) -> None:
    from gekko_tow.optimisation.backends.gekko import transcription

    build = transcription.build

    def hooked(m, *args, **kwargs):
        built = build(m, *args, **kwargs)
        hook(m)
        return built
    transcription.build = hooked

_TIMER = re.compile(r"^\s*Timer #\s*\d+\s+([\d.]+)/\s*\d+\s*=\s*[\d.]+\s+(.*?)\s*$", re.MULTILINE)


def _replace(obj, **changes):
    import dataclasses
    return dataclasses.replace(obj, **changes)


def apm_timers(log: str) -> dict:
    """APM's DIAGLEVEL=1 timer table: name -> seconds (the ``apm_node_res`` cases summed as ``eval``)."""
    timers = {name: float(seconds) for seconds, name in _TIMER.findall(log)}
    timers["eval"] = sum(v for k, v in timers.items() if "apm_node_res" in k)
    return timers


def tracking_over_horizon(result) -> float:
    """The optimiser's ∫‖e‖²dt over the reported horizon [0, t1]: its own Φ_tracking, or for a periodic
    solution (one lap) that of the lap repeated to t1 (trapezoid on the time points, the last
    interval cut at t1 by linear interpolation)."""
    import numpy as np

    from gekko_tow.model.table import TIME, position_columns

    problem = result.problem
    if problem.initial != "periodic":
        return result.objective_parts["tracking"]
    from gekko_tow.simulation.replay import periodic_laps  # here: a revision before it (--against) has no periodic mode

    laps = periodic_laps(result.frame, problem.laps)
    error = laps[position_columns("drogue")].to_numpy() - laps[position_columns("desired")].to_numpy()
    t, e2 = laps[TIME].to_numpy(), (error ** 2).sum(axis=1)
    keep = t < problem.duration
    t = np.append(t[keep], problem.duration)
    return float(np.trapezoid(np.append(e2[keep], np.interp(problem.duration, laps[TIME], e2)), t))


def measure(name: str, lever: str | None = None) -> dict:
    """Solve one scenario in this process and return its row."""
    import gekko_tow as gt

    scenario = gt.load_scenario(name)
    problem, tuning = scenario.problem, scenario.tuning
    if lever:
        _, change, hook = LEVERS[lever]
        if change:
            problem, tuning = change(problem, tuning)
        if hook:
            _install_hook(hook)
    start = time.perf_counter()
    guess = gt.initial_guess(problem)
    guessed = time.perf_counter()
    # An older revision (``--against``) may lack the timers.
    timers = {"timers": True} if "timers" in inspect.signature(gt.solve_trajectory).parameters else {}
    try:
        result = gt.solve_trajectory(problem, tuning, guess=guess, **timers)
    except gt.SolveError as err:
        return {"case": name, "failed": str(err)}
    wall = time.perf_counter() - start
    python_cpu = resource.getrusage(resource.RUSAGE_SELF)
    apm_cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    timings = getattr(result, "timings", None) or {}
    solves = result.presolve.wall_time_s + result.report.wall_time_s
    timers = apm_timers(getattr(result.report, "log", ""))
    total_solve = timers.get("Total solve time", 0.0)
    row = gt.summarize(result)
    return {
        "case": name, "guess_s": guessed - start, "build_s": timings.get("build", float("nan")),
        "presolve_s": result.presolve.wall_time_s, "presolve_it": result.presolve.iterations,
        "opt_s": result.report.wall_time_s, "opt_it": result.report.iterations,
        "replay_s": timings.get("replay", result.wall_time_s - solves),
        "wall_s": wall, "py_cpu_s": python_cpu.ru_utime + python_cpu.ru_stime,
        "apm_cpu_s": apm_cpu.ru_utime + apm_cpu.ru_stime,
        "cpu_per_it": (apm_cpu.ru_utime + apm_cpu.ru_stime) / max(1, result.iterations),
        "s_per_it": result.report.wall_time_s / max(1, result.report.iterations),
        "eval_pct": 100 * timers["eval"] / total_solve if total_solve else float("nan"),
        "tracking_m2s": row["tracking_m2s"], "tracking_t1_m2s": tracking_over_horizon(result),
        "replay_tracking_m2s": row.get("replay_tracking_m2s", float("nan")),
        "drift_m": row["replay_drift_m"], "lap_difference_m": row.get("replay_lap_difference_m", float("nan")),
        "worst_pct": max(v for k, v in row.items() if "_excursion_" in k),
    }


COLUMNS = (  # (key, heading, width, format) of a row; a ratio row divides the numeric keys
    ("guess_s", "guess", 6, ".1f"), ("build_s", "build", 6, ".1f"), ("presolve_s", "pre s", 7, ".1f"),
    ("presolve_it", "it", 5, "d"), ("opt_s", "opt s", 7, ".1f"), ("opt_it", "it", 5, "d"),
    ("replay_s", "replay", 7, ".1f"), ("wall_s", "wall s", 7, ".1f"), ("py_cpu_s", "py cpu", 7, ".1f"),
    ("apm_cpu_s", "apm cpu", 8, ".1f"), ("cpu_per_it", "cpu/it", 7, ".3f"), ("s_per_it", "s/it", 6, ".2f"),
    ("eval_pct", "eval%", 6, ".0f"), ("tracking_m2s", "Φ_track", 10, ".4g"),
    ("tracking_t1_m2s", "Φ_t1", 10, ".4g"), ("replay_tracking_m2s", "Φ_t1 rep", 10, ".4g"),
    ("drift_m", "drift", 7, ".3f"),
    ("lap_difference_m", "lapdif", 7, ".3f"), ("worst_pct", "worst%", 7, ".2f"),
)
HEADER = f"{'scenario':<21}{'variant':<9}" + "".join(f"{head:>{w}}" for _, head, w, _ in COLUMNS)


def format_row(row: dict, variant: str) -> str:
    if "failed" in row:
        return f"{row['case']:<21}{variant:<9}FAILED: {row['failed']}"
    return f"{row['case']:<21}{variant:<9}" + "".join(f"{row[k]:>{w}{f}}" for k, _, w, f in COLUMNS)


def format_ratio(new: dict, old: dict, variant: str) -> str:
    if "failed" in new or "failed" in old:
        return f"{new['case']:<21}{variant:<9}(no ratio: a variant failed)"
    cells = []
    for key, _, width, _ in COLUMNS:
        ratio = new[key] / old[key] if key not in ("eval_pct", "drift_m", "lap_difference_m", "worst_pct") \
            and old.get(key) and new.get(key) == new.get(key) else None
        cells.append(f"{ratio:>{width}.2f}" if ratio is not None else " " * width)
    return f"{new['case']:<21}{variant:<9}" + "".join(cells)


def run_isolated(name: str, lever: str | None = None, pythonpath: str | None = None) -> dict:
    """:func:`measure` in a fresh ``nice -n 5`` process (optionally importing another checkout)."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    command = ["nice", "-n", "5", sys.executable, __file__, "--worker", name]
    if lever:
        command += ["--lever", lever]
    result, why = worker_result(command, env)
    return result if result is not None else {"case": name, "failed": why}


def checkout(revision: str, into: str) -> str:
    """The package of ``revision`` laid out as installed (models/ and studies/ inside gekko_tow/)."""
    repo = Path(__file__).resolve().parent.parent
    os.makedirs(into)
    archive = subprocess.run(["git", "-C", str(repo), "archive", revision, "gekko_tow", "models", "studies"],
                             capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", into], input=archive, check=True)
    for sub in ("models", "studies"):
        shutil.move(os.path.join(into, sub), os.path.join(into, "gekko_tow", sub))
    return into


def summary(rows: list[dict], variant: str) -> str:
    ok = [r for r in rows if "failed" not in r]
    if not ok:
        return f"{variant}: every case failed"
    walls = [r["wall_s"] for r in ok]
    cpus = [r["py_cpu_s"] + r["apm_cpu_s"] for r in ok]
    return (f"{variant}: {len(ok)}/{len(rows)} solved, wall median {statistics.median(walls):.1f} s, "
            f"worst {max(walls):.1f} s, total {sum(walls):.0f} s; CPU median {statistics.median(cpus):.1f} s, "
            f"worst {max(cpus):.1f} s; worst drift {max(r['drift_m'] for r in ok):.3f} m, "
            f"worst excursion {max(r['worst_pct'] for r in ok):.2f} %")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=PAPER_CASES)
    parser.add_argument("--lever", choices=sorted(LEVERS), help="run the baseline and this lever")
    parser.add_argument("--against", metavar="REV", help="run git revision REV as the baseline")
    parser.add_argument("--this", metavar="REV", help="with --against: run revision REV instead of this tree")
    parser.add_argument("--backend", choices=("gekko", "casadi", "both"), default="gekko",
                        help="the back end to measure; both: GEKKO and CasADi side by side with their ratio "
                             "(the same as --lever casadi) (default: %(default)s)")
    parser.add_argument("--list", action="store_true", help="list the levers")
    parser.add_argument("--worker", metavar="SCENARIO", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print("RESULT " + json.dumps(measure(args.worker, args.lever)), flush=True)
        return 0
    if args.list:
        for name, (what, _, _) in sorted(LEVERS.items()):
            print(f"{name:<12}{what}")
        return 0
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, "
          f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.1f}")
    print(HEADER, flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        if args.against:
            this = (args.this[:8], None, checkout(args.this, os.path.join(tmp, "this"))) if args.this else \
                ("this", None, None)
            variants = [(args.against[:8], None, checkout(args.against, os.path.join(tmp, "base"))), this]
        elif args.lever:
            variants = [("base", None, None), (args.lever[:8], args.lever, None)]
        elif args.backend == "both":
            variants = [("gekko", None, None), ("casadi", "casadi", None)]
        elif args.backend == "casadi":
            variants = [("casadi", "casadi", None)]
        else:
            variants = [("this", None, None)]
        rows: dict = {v[0]: [] for v in variants}
        for name in args.scenarios:
            for label, lever, path in variants:
                row = run_isolated(name, lever, path)
                rows[label].append(row)
                print(format_row(row, label), flush=True)
            if len(variants) == 2:
                print(format_ratio(rows[variants[1][0]][-1], rows[variants[0][0]][-1], "ratio"), flush=True)
    for label, _, _ in variants:
        print(summary(rows[label], label))
    return 1 if any("failed" in r for v in rows.values() for r in v) else 0



if __name__ == "__main__":
    run_benchmark(main, "mpc_cases.py")
