"""Benchmark: what a local cluster of the job engine costs to start, forked against spawned workers.

Not a test: it measures.  Each round starts, in a fresh ``nice -n 10`` process for each start
method, a driver that has imported the solver stack (as ``gekko-tow reproduce`` has), then a
:class:`~gekko_tow.reporting.jobs.JobEngine` of ``--workers`` local workers, and gives every worker
one call that imports what a solve needs (:mod:`gekko_tow.optimisation.trajectory`) and returns its
pid.  The table gives the median, over ``--repeat`` rounds, of the wall time from the engine's
start to the last worker's answer and the CPU time of the driver and its workers over the same span,
and their ratio against spawn, dask's default (which :data:`~gekko_tow.reporting.jobs.START_METHOD`
replaces by fork on Linux).

    python benchmarks/engine_start.py [--workers 2] [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import platform
import resource
import statistics
import sys
import time

from workers import revision_result, run_benchmark  # benchmarks/workers.py, beside this script

METHODS = ("spawn", "fork")  # the baseline first


def _solver_stack() -> int:
    import importlib
    import os

    importlib.import_module("gekko_tow.optimisation.trajectory")
    return os.getpid()


def _cpu_s() -> float:
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def measure(method: str, workers: int) -> dict:
    """One engine of ``workers`` workers started by ``method``, in this process."""
    import gekko_tow.optimisation.trajectory  # noqa: F401  (the driver's stack, imported before the clock)
    from gekko_tow.reporting import jobs

    jobs.START_METHOD = method
    cpu, wall = _cpu_s(), time.perf_counter()
    with jobs.JobEngine(workers) as engine:
        pids = engine.start().client.run(_solver_stack)  # on every worker
        answered = time.perf_counter() - wall
    return {"wall_s": answered, "cpu_s": _cpu_s() - cpu, "workers": len(set(pids.values()))}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--worker", metavar="METHOD", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print("RESULT " + json.dumps(measure(args.worker, args.workers)), flush=True)
        return 0
    rows = {method: [] for method in METHODS}
    for round_ in range(args.repeat):
        for method in METHODS:
            rows[method].append(revision_result(__file__, [method, "--workers", str(args.workers)], None))
            print(f"round {round_ + 1}/{args.repeat} {method}: {rows[method][-1]}", flush=True)
    median = {m: {k: statistics.median(r[k] for r in rs) for k in ("wall_s", "cpu_s")} for m, rs in rows.items()}
    print(f"\n{args.workers} local workers, one call each; median of {args.repeat} rounds "
          f"({platform.machine()}, {platform.python_version()}, {sys.platform})")
    print("| start method | wall to the last answer (s) | CPU (s) | wall ratio | CPU ratio |")
    print("|---|---|---|---|---|")
    base = median[METHODS[0]]
    for method, m in median.items():
        print(f"| {method} | {m['wall_s']:.2f} | {m['cpu_s']:.2f} | {m['wall_s'] / base['wall_s']:.2f} "
              f"| {m['cpu_s'] / base['cpu_s']:.2f} |")
    return 0


if __name__ == "__main__":
    run_benchmark(main, "engine_start")
