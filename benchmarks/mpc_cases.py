"""Benchmark: solve the paper's trajectory-generation cases and print time, iterations and Φ.

Not a test: it measures.  Every case is replayed (the replay's time is part
of the wall time) and its drift printed, so a fast but dishonest solution
shows.  Usage:

    python benchmarks/mpc_cases.py [--initial free,given] [--winds 0,5,10]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import gekko_tow as gt

PATH = gt.ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--initial", default="free,given")
    parser.add_argument("--winds", default="0,5,10")
    args = parser.parse_args(argv)
    system = gt.load_system("flight_test")
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, "
          f"Python {platform.python_version()}")
    print(f"{'case':<28}{'wall s':>8}{'solve s':>9}{'iter':>6}{'objective':>13}{'∫e²dt':>11}"
          f"{'drift m':>9}")
    failed = 0
    for mode in args.initial.split(","):
        for wind in (float(w) for w in args.winds.split(",")):
            name = f"V.A {mode} wind {wind:g}"
            problem = gt.TrackingProblem(system, PATH, (0.0, wind, 0.0), 70.0, initial=mode)
            start = time.perf_counter()
            try:
                result = gt.solve_trajectory(problem)
            except gt.SolveError as err:
                print(f"{name:<28}FAILED after {time.perf_counter() - start:.1f} s: {err}")
                failed += 1
                continue
            solve = result.presolve.wall_time_s + result.report.wall_time_s
            print(f"{name:<28}{result.wall_time_s:>8.1f}{solve:>9.1f}{result.iterations:>6d}"
                  f"{result.objective:>13.5g}{result.objective_parts['tracking']:>11.4g}"
                  f"{result.replay.drift_m:>9.3f}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
