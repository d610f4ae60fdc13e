"""Benchmark: solve the paper's trajectory-generation cases and print time, iterations and Φ.

Not a test: it measures.  Each case is a shipped scenario (``models/scenarios``);
every one is replayed (the replay's time is part of the wall time) and its
drift printed, so a fast but dishonest solution shows.  Usage:

    python benchmarks/mpc_cases.py [SCENARIO ...]     # default: the paper's eight cases
"""
from __future__ import annotations

import argparse
import os
import platform
import sys

import gekko_tow as gt

PAPER_CASES = ("sec5a_wind0_free", "sec5a_wind5_free", "sec5a_wind10_free",
               "sec5b_wind5_free", "sec5b_wind10_free",
               "sec5c_towin_wind0", "sec5c_towin_wind5", "sec5c_towin_wind10")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=PAPER_CASES)
    args = parser.parse_args(argv)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, "
          f"Python {platform.python_version()}")
    print(f"{'scenario':<22}{'wall s':>8}{'solve s':>9}{'iter':>6}{'objective':>13}{'∫e²dt':>11}"
          f"{'drift m':>9}{'worst CV %':>11}")
    failed = 0
    for name in args.scenarios:
        scenario = gt.load_scenario(name)
        try:
            result = gt.solve_trajectory(scenario.problem, scenario.tuning)
        except gt.SolveError as err:
            print(f"{name:<22}FAILED: {err}", flush=True)
            failed += 1
            continue
        row = gt.summarize(result)
        worst = max(row["worst_excursion_opt_pct"], row["worst_excursion_replay_pct"])
        print(f"{name:<22}{row['wall_time_s']:>8.1f}{row['solve_time_s']:>9.1f}{row['iterations']:>6d}"
              f"{row['objective']:>13.5g}{row['tracking_m2s']:>11.4g}{row['replay_drift_m']:>9.3f}"
              f"{worst:>11.2f}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
