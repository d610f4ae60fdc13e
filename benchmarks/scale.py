"""Benchmark: how the cost of a solve grows with the cable's links and the horizon, on both back ends.

Not a test: it measures.  The calm 100 m orbit from the library's fly-in (``sec5a_wind0_given``) is
solved with N = 2, 5, 10 links over 70 s (35 steps), and with N = 2 over 35, 70 and 140 steps, each
in a fresh process, by each back end.  Per run it prints the wall time of each phase, the
iterations, the CPU time of the whole solve (Python, APM and IPOPT: the figure a loaded machine
disturbs least), the optimisation's CPU seconds per iteration, Φ_tracking and the replay drift;
then, per back end, the ratio of every run to its smallest one and the growth exponent b of
optimisation CPU per iteration ∝ size^b (least squares in log-log).

    python benchmarks/scale.py [--backends gekko,casadi] [--links 2,5,10] [--steps 35,70,140]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time

import numpy as np
from workers import run_benchmark, worker_result  # benchmarks/workers.py, beside this script

SCENARIO = "sec5a_wind0_given"


def measure(backend: str, links: int, steps: int) -> dict:
    """Solve one size in this process and return its row."""
    import dataclasses

    import gekko_tow as gt

    scenario = gt.load_scenario(SCENARIO)
    problem = dataclasses.replace(scenario.problem, system=scenario.problem.system.with_links(links),
                                  duration=steps * scenario.problem.step)
    tuning = dataclasses.replace(scenario.tuning, backend=backend)
    start = time.perf_counter()
    cpu = time.process_time()
    try:
        result = gt.solve_trajectory(problem, tuning)
    except gt.SolveError as err:
        return {"backend": backend, "links": links, "steps": steps, "failed": str(err)}
    own = time.process_time() - cpu
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    apm = children.ru_utime + children.ru_stime
    t = result.timings
    return {"backend": backend, "links": links, "steps": steps, "wall_s": time.perf_counter() - start,
            "cpu_s": own + apm, **{f"{k}_s": v for k, v in t.items()},
            "presolve_it": result.presolve.iterations, "opt_it": result.report.iterations,
            "opt_s_per_it": result.report.wall_time_s / max(1, result.report.iterations),
            "tracking_m2s": result.objective_parts["tracking"], "drift_m": result.replay.drift_m}


def run_isolated(backend: str, links: int, steps: int) -> dict:
    command = ["nice", "-n", "5", sys.executable, __file__, "--worker", backend, str(links), str(steps)]
    result, why = worker_result(command)
    return result if result is not None else {"backend": backend, "links": links, "steps": steps, "failed": why}


COLUMNS = (("guess_s", "guess", ".1f"), ("build_s", "build", ".1f"), ("presolve_s", "pre s", ".1f"),
           ("presolve_it", "it", "d"), ("optimisation_s", "opt s", ".1f"), ("opt_it", "it", "d"),
           ("replay_s", "replay", ".1f"), ("wall_s", "wall", ".1f"), ("cpu_s", "cpu", ".1f"),
           ("opt_s_per_it", "s/it", ".3f"), ("tracking_m2s", "Φ_track", ".4g"), ("drift_m", "drift", ".3f"))


def _line(row: dict) -> str:
    head = f"{row['backend']:<8}{row['links']:>4}{row['steps']:>6}"
    if "failed" in row:
        return f"{head}  FAILED: {row['failed']}"
    return head + "".join(f"{row[k]:>10{f}}" for k, _, f in COLUMNS)


def exponent(sizes, costs) -> float:
    """b of cost ∝ size^b, least squares in log-log."""
    return float(np.polyfit(np.log(sizes), np.log(costs), 1)[0])


def _ints(text: str) -> tuple:
    return tuple(int(v) for v in text.split(","))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backends", default="gekko,casadi")
    parser.add_argument("--links", type=_ints, default=(2, 5, 10))
    parser.add_argument("--steps", type=_ints, default=(35, 70, 140))
    parser.add_argument("--worker", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        backend, links, steps = args.worker
        print("RESULT " + json.dumps(measure(backend, int(links), int(steps))), flush=True)
        return 0
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
          f"load average {os.getloadavg()[0]:.1f}; each run in its own nice -n 5 process", flush=True)
    print(f"{'backend':<8}{'N':>4}{'steps':>6}" + "".join(f"{h:>10}" for _, h, _ in COLUMNS), flush=True)
    base_steps = 35
    for backend in args.backends.split(","):
        runs = [(n, base_steps) for n in args.links] + [(2, s) for s in args.steps if s != base_steps]
        rows = []
        for links, steps in runs:
            rows.append(run_isolated(backend, links, steps))
            print(_line(rows[-1]), flush=True)
        ok = [r for r in rows if "failed" not in r]
        by_links = [r for r in ok if r["steps"] == base_steps]
        by_steps = [r for r in ok if r["links"] == 2]
        for label, group, key in (("links", by_links, "links"), ("steps", by_steps, "steps")):
            if len(group) < 2:
                continue
            group = sorted(group, key=lambda r: r[key])
            first = group[0]
            ratios = ", ".join(f"{key} {r[key]}: cpu {r['cpu_s'] / first['cpu_s']:.2f}x, s/it "
                               f"{r['opt_s_per_it'] / first['opt_s_per_it']:.2f}x" for r in group[1:])
            b = exponent([r[key] for r in group], [r["opt_s_per_it"] for r in group])
            print(f"{backend}: against {key} {first[key]}: {ratios}; s/it ∝ {label}^{b:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    run_benchmark(main, "scale.py")
