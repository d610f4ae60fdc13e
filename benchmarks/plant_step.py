"""Benchmark: the closed-loop plant's integration, this tree against an older revision.

Not a test: it measures.  The plant (:class:`gekko_tow.simulation.plant.Plant`, 5 links, the
pushing spring, moderate Dryden turbulence at 100 m in a 5 m/s wind) flies a prescribed command:
the centripetal acceleration of a 100 m circle at 12 m/s ground speed, linear over each 2 s
control step as the controller commands it — the plant's share of a closed-loop flight, without
the controller.  The workloads:

* ``step``: one 2 s step from the quasi-static cable (best of three);
* ``flight``: 60 s, 30 steps in a row;
* ``closed_loop`` (``--closed-loop SECONDS``): the same plant under the GEKKO controller (20 s
  horizon, the controller's model given the plant's start), for the plant's share of a real flight.

Each revision runs in its own fresh ``nice -n 10`` process, the two alternating ``--repeat`` times
so that a change of machine load hits both; the table gives the median wall and CPU time (the
process's, all threads), the right-hand-side calls and Jacobians of the integrator, their
ratios (this / baseline), and how far apart the two revisions fly the drogue (the largest
distance over the flight's 0.1 s samples, against the baseline's own integration error at its
tolerance, as measured from a flight of this tree at rtol 1e-8).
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

BASELINE = "468227f"  # the revision before the plant's exact Jacobian
MEASURES = ("wall_s", "cpu_s", "nfev", "njev")
REFERENCE_RTOL = 1e-8  # the flight both revisions are measured from
RADIUS, GROUND_SPEED, ALTITUDE, WIND, STEP = 100.0, 12.0, 100.0, (0.0, 5.0, 0.0), 2.0
CLOSED_LOOP_HORIZON = 20.0  # s, as the README's moderate closed-loop cases


def measure(links: int, flight_s: float, rtol: float | None, closed_loop_s: float) -> dict:
    """The workloads in this process, with whatever gekko_tow it imports."""
    import numpy as np

    import gekko_tow
    import gekko_tow.simulation.plant as plant_module
    from gekko_tow.model.system import load_system
    from gekko_tow.simulation.equilibrium import quasi_static_cable
    from gekko_tow.simulation.plant import Plant

    calls = {"nfev": 0, "njev": 0}
    solve_ivp = plant_module.solve_ivp

    def counted(*args, **kwargs):
        sol = solve_ivp(*args, **kwargs)
        calls["nfev"] += int(sol.nfev)
        calls["njev"] += int(sol.njev)
        return sol
    plant_module.solve_ivp = counted

    rate = GROUND_SPEED / RADIUS

    def circle(t):  # the mothership's ground position, velocity and acceleration on the circle
        c, s = np.cos(rate * t), np.sin(rate * t)
        return (np.array([RADIUS * c, RADIUS * s, -ALTITUDE]), GROUND_SPEED * np.array([-s, c, 0.0]),
                GROUND_SPEED * rate * np.array([-c, -s, 0.0]))

    options = {} if rtol is None else {"rtol": rtol}
    plant = Plant.in_turbulence(load_system("flight_test"), WIND, "moderate", seed=1, links=links,
                                altitude=ALTITUDE, **options)
    pm, vg, acc = circle(0.0)
    start = plant.start(0.0, pm, vg, acc, quasi_static_cable(plant.system, plant.model, pm, vg, WIND))

    def fly(steps: int):
        state, drogue = start, [start.cable.positions[-1]]
        calls.update(nfev=0, njev=0)
        wall, cpu = time.perf_counter(), time.process_time()
        for k in range(steps):
            state, frame = plant.step(state, circle(STEP * k)[2], circle(STEP * (k + 1))[2], STEP)
            drogue.extend(frame[["drogue_n_m", "drogue_e_m", "drogue_d_m"]].to_numpy()[1:])
        return {"wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu, **calls,
                "drogue": np.asarray(drogue).tolist()}

    step = min((fly(1) for _ in range(3)), key=lambda r: r["wall_s"])
    result = {"package": str(Path(gekko_tow.__file__).parent), "step": step,
              "flight": fly(int(round(flight_s / STEP)))}
    if closed_loop_s > 0:
        result["closed_loop"] = closed_loop(closed_loop_s, plant, calls)
    return result


def closed_loop(seconds: float, plant, calls: dict) -> dict:
    """The plant's share of a closed-loop flight on the circle under the GEKKO controller."""
    from gekko_tow.model.paths import ConstantGroundSpeedCircle
    from gekko_tow.model.system import load_system
    from gekko_tow.optimisation.closed_loop import ClosedLoopSettings, flight_start, fly_closed_loop
    from gekko_tow.optimisation.problem import TrackingProblem
    from gekko_tow.simulation.plant import Plant

    problem = TrackingProblem(load_system("flight_test"), ConstantGroundSpeedCircle(
        radius=RADIUS, ground_speed=GROUND_SPEED, altitude=ALTITUDE), WIND, seconds)
    spent = {"wall_s": 0.0, "cpu_s": 0.0}
    step = Plant.step

    def timed(self, *args, **kwargs):
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            return step(self, *args, **kwargs)
        finally:
            spent["wall_s"] += time.perf_counter() - wall
            spent["cpu_s"] += time.process_time() - cpu
    Plant.step = timed
    start = flight_start(problem, plant, CLOSED_LOOP_HORIZON, initial="given")
    calls.update(nfev=0, njev=0)
    wall = time.perf_counter()
    flown = fly_closed_loop(problem, plant, settings=ClosedLoopSettings(horizon=CLOSED_LOOP_HORIZON, wind="mean"),
                             start=start)  # the mean wind, as the figures it reports were measured
    return {**spent, **calls, "flight_wall_s": time.perf_counter() - wall,
            "solve_s": float(flown.steps["solve_time_s"].sum()), "steps": len(flown.steps),
            "stopped": flown.stopped}


def run_isolated(pythonpath: str | None, links: int, flight_s: float, rtol: float | None,
                 closed_loop_s: float = 0.0) -> dict:
    """:func:`measure` in a fresh process importing ``pythonpath`` first (None: this tree)."""
    return revision_result(__file__, ["--links", str(links), "--duration", str(flight_s), "--closed-loop",
                                      str(closed_loop_s)] + ([] if rtol is None else ["--rtol", str(rtol)]), pythonpath)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", metavar="REV", default=BASELINE,
                        help=f"the baseline revision (default {BASELINE}, before the plant's exact Jacobian)")
    parser.add_argument("--repeat", type=int, default=2, help="runs of each revision, alternating (default 2)")
    parser.add_argument("--links", type=int, default=5, help="plant links (default 5)")
    parser.add_argument("--duration", type=float, default=60.0, help="flight, s (default 60)")
    parser.add_argument("--closed-loop", type=float, default=0.0, metavar="SECONDS",
                        help="also fly SECONDS closed loop under the GEKKO controller (default 0: not)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--rtol", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    for name, value, low, high in (("--repeat", args.repeat, 1, 20), ("--links", args.links, 1, 20)):
        if not low <= value <= high:
            parser.error(f"{name} = {value}: must be an integer in [{low}, {high}]")
    for name, value, least in (("--duration", args.duration, STEP), ("--closed-loop", args.closed_loop, 0.0)):
        if not (value >= least and abs(value / STEP - round(value / STEP)) < 1e-9):
            parser.error(f"{name} = {value:g} s: must be a whole number (>= {least / STEP:.0f}) of {STEP:g} s steps")
    if args.worker:
        print("RESULT " + json.dumps(measure(args.links, args.duration, args.rtol, args.closed_loop)), flush=True)
        return 0
    check_revision(parser, args.against)
    runs = alternating_runs(args.against, args.repeat,
                            lambda path: run_isolated(path, args.links, args.duration, None, args.closed_loop))
    reference = run_isolated(None, args.links, args.duration, REFERENCE_RTOL)["flight"]["drogue"]
    labels = {"base": args.against[:8], "this": "this"}
    print(f"load average {os.getloadavg()[0]:.1f} (end); packages: "
          + ", ".join(f"{labels[k]} = {v[0]['package']}" for k, v in runs.items()))
    print(f"{'workload':<13}{'revision':<10}{'wall s':>8}{'cpu s':>8}{'rhs':>8}{'jac':>6}")
    for workload in ("step", "flight", "closed_loop")[:3 if args.closed_loop > 0 else 2]:
        median = {k: {key: statistics.median(r[workload][key] for r in v) for key in MEASURES}
                  for k, v in runs.items()}
        for k in ("base", "this"):
            m = median[k]
            print(f"{workload:<13}{labels[k]:<10}{m['wall_s']:>8.3f}{m['cpu_s']:>8.3f}{m['nfev']:>8.0f}{m['njev']:>6.0f}")
        ratio = {key: median["this"][key] / median["base"][key] if median["base"][key] else float("nan")
                 for key in median["this"]}
        print(f"{workload:<13}{'ratio':<10}{ratio['wall_s']:>8.2f}{ratio['cpu_s']:>8.2f}{ratio['nfev']:>8.2f}"
              f"{ratio['njev']:>6.2f}")
    for k, v in runs.items():
        if args.closed_loop > 0:
            last = v[-1]["closed_loop"]
            print(f"{labels[k]}: closed loop {last['steps']} steps ({last['stopped'] or 'flown'}) in "
                  f"{last['flight_wall_s']:.1f} s wall: controller solves {last['solve_s']:.1f} s, plant "
                  f"{last['wall_s']:.1f} s ({100 * last['wall_s'] / last['flight_wall_s']:.0f} %)")
    base, this = runs["base"][0]["flight"]["drogue"], runs["this"][0]["flight"]["drogue"]
    print(f"drogue over the {args.duration:g} s flight: the revisions {apart_m(base, this):.2e} m apart; "
          f"each from an rtol-{REFERENCE_RTOL:g} flight: {labels['base']} {apart_m(base, reference):.2e} m, "
          f"this {apart_m(this, reference):.2e} m")
    return 0


if __name__ == "__main__":
    run_benchmark(main, "plant_step.py")
