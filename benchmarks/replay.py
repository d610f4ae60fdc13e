"""Benchmark: the integrator's replays and fly-in guesses, this tree against an older revision.

Not a test: it measures.  Two workloads, each in a fresh ``nice -n 10`` process per revision, the
revisions alternating ``--repeat`` times so that a change of machine load hits both:

* ``replay``: a 60 s flight of the 5-link cable behind a mothership driven by a piecewise-linear
  acceleration (a weave about 14 m/s in a 3 m/s cross wind), at the replays' tolerance (1e-8);
* ``fly_in``: the fly-in guesses of the three free sec5a cases (0, 5 and 10 m/s; 2 links; one
  flight each, moved by its miss in wind, where revisions before 2026-12-21 flew up to three),
  which every solve from the library's guess starts with.

The table gives the median wall and CPU time, their ratios (this / baseline), and how far apart
the two revisions put the drogue (the largest distance over the replay's 0.1 s samples, and over
the fly-ins' node samples).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

from revisions import alternating_runs, check_revision  # benchmarks/revisions.py
from workers import apart_m, revision_result, run_benchmark  # benchmarks/workers.py, beside this script

BASELINE = "1fcc31d"  # the revision before the straight-line accelerations and Jacobian
WORKLOADS = ("replay", "fly_in")
DROGUE = ["drogue_n_m", "drogue_e_m", "drogue_d_m"]


def measure() -> dict:
    """Both workloads in this process, with whatever gekko_tow it imports."""
    import numpy as np

    import gekko_tow
    from gekko_tow.interface.cli import load_study
    from gekko_tow.model.mothership import PiecewiseLinearAcceleration
    from gekko_tow.model.system import load_system
    from gekko_tow.optimisation import guess
    from gekko_tow.simulation.integrator import simulate

    def timed(work):
        wall, cpu = time.perf_counter(), time.process_time()
        drogue = work()
        return {"wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu, "drogue": drogue}

    nodes = np.linspace(0.0, 60.0, 31)
    weave = np.column_stack([np.sin(nodes / 5) * 2, np.cos(nodes / 5) * 2, 0 * nodes])
    mothership = PiecewiseLinearAcceleration(nodes, weave, np.array([0.0, 0.0, -100.0]), np.array([14.0, 0.0, 0.0]),
                                             np.array([0.0, 3.0, 0.0]))
    system = load_system("flight_test").with_links(5)
    cases = load_study("sec5a").cases(winds=(0.0, 5.0, 10.0), modes=("free",))
    return {"package": str(Path(gekko_tow.__file__).parent),
            "replay": timed(lambda: simulate(system, mothership, 60.0, rtol=1e-8, atol=1e-8).frame[DROGUE]
                            .to_numpy().tolist()),
            "fly_in": timed(lambda: [row for case in cases
                                     for row in guess.fly_in(case.problem).frame[DROGUE].to_numpy().tolist()])}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="REV", default=BASELINE,
                        help=f"the baseline revision (default {BASELINE})")
    parser.add_argument("--repeat", type=int, default=2, help="runs of each revision, alternating (default 2)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if not 1 <= args.repeat <= 20:
        parser.error(f"--repeat = {args.repeat}: must be an integer in [1, 20]")
    if args.worker:
        print("RESULT " + json.dumps(measure()), flush=True)
        return 0
    check_revision(parser, args.against)
    runs = alternating_runs(args.against, args.repeat, lambda path: revision_result(__file__, [], path))
    labels = {"base": args.against[:8], "this": "this"}
    print(f"load average {os.getloadavg()[0]:.1f} (end)")
    print(f"{'workload':<10}{'revision':<10}{'wall s':>8}{'cpu s':>8}")
    for workload in WORKLOADS:
        median = {k: {key: statistics.median(r[workload][key] for r in v) for key in ("wall_s", "cpu_s")}
                  for k, v in runs.items()}
        for k in ("base", "this"):
            print(f"{workload:<10}{labels[k]:<10}{median[k]['wall_s']:>8.2f}{median[k]['cpu_s']:>8.2f}")
        print(f"{workload:<10}{'ratio':<10}{median['this']['wall_s'] / median['base']['wall_s']:>8.2f}"
              f"{median['this']['cpu_s'] / median['base']['cpu_s']:>8.2f}")
        apart = apart_m(runs["base"][0][workload]["drogue"], runs["this"][0][workload]["drogue"])
        print(f"{workload:<10}the revisions' drogues {apart:.2e} m apart at most")
    return 0


if __name__ == "__main__":
    run_benchmark(main, "replay")
