"""Benchmark: two properties the issue asks of the moving-horizon estimator, measured on the real
solver, that do not hold yet.

Not in the suite: each is a known shortfall (an expected failure would spend the suite's time
proving that it still fails).  The setting is the estimator tests' (``tests/test_estimation.py``):
a 2-link plant without turbulence, the drogue's C_D 1.3 times the nominal one, a wind the
estimator is not told, noise-free readings and a 4-step window; each property is read off the
second solve.

* **dead-band**: a drogue reading moved 0.4 MEAS_GAP (inside the dead-band) should leave the L1
  estimate where it was, one moved 5 MEAS_GAP should move it.  Measured (2026-12-21, this
  project's 2-core VM): the inside move still moves C_D + wind by 0.079 (the outside one by
  0.98), because noise-free readings inside the dead-band leave the L1 optimum flat and IPOPT
  stops elsewhere on it (GEKKO's FVs have no DCOST to pin it).
* **outlier**: a 20 m GNSS glitch should move the L1 estimate less than the L2 one.  Measured: the
  glitched window's L1 solve and both L2 solves (clean and glitched) ran to the 200-iteration
  limit, so there is no pair of estimates to compare.

The compiled estimator (``--backend casadi``, measured 2026-12-21 on the same VM) shows the same:
the inside move changes C_D + wind by 0.054 (the outside one by 0.93); the glitch moves the L1
estimate by 0.675, and the glitched L2 solve runs to the iteration limit.

    nice -n 5 python benchmarks/mhe_properties.py [--backend casadi]   # the figures; exit 1 while one fails
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
from gekko_tow.studies.estimation import fly_readings

import gekko_tow as gt
from gekko_tow.optimisation.estimation import EstimatorSettings, Prior, estimator_for
from gekko_tow.simulation.sensors import Sensors, SensorSettings

WIND, SCALE, WINDOW = (1.0, 4.0, 0.0), 1.3, 4
QUIET = SensorSettings(position_noise=0.0, velocity_noise=0.0, air_velocity_noise=0.0, acceleration_noise=0.0,
                       tension_noise=0.0)
MOVED = 1e-4  # a change of C_D + Σ|wind| above this is a move


def _estimate(system, readings, backend: str, **changes):
    settings = EstimatorSettings(window_steps=WINDOW, time_budget=300.0, backend=backend, **changes)
    with estimator_for(system, settings=settings, prior=Prior()) as estimator:
        return [estimator.step(r) for r in readings][-1]


def _shifted(readings, **offsets):
    return dataclasses.replace(readings, **{k: getattr(readings, k) + np.asarray(v) for k, v in offsets.items()})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", choices=("gekko", "casadi"), default="gekko", help="the estimator's back end")
    backend = parser.parse_args(argv).backend
    system = gt.load_system("flight_test").with_links(2)
    truth = dataclasses.replace(system, drogue=dataclasses.replace(
        system.drogue, drag_coefficient=SCALE * system.drogue.drag_coefficient))
    plant = gt.Plant.in_turbulence(truth, WIND, None, links=2)
    readings = fly_readings(plant, Sensors(plant, QUIET), 2.0 * (WINDOW + 4))[0][:WINDOW + 2]
    failed = []

    gap = EstimatorSettings().gap_sigmas * EstimatorSettings().position_noise
    base = _estimate(system, readings, backend)
    for share, should_move in ((0.4, False), (5.0, True)):
        other = _estimate(system, [*readings[:-1], _shifted(readings[-1], drogue_position=(share * gap, 0.0, 0.0))],
                          backend)
        change = abs(other.drogue_cd - base.drogue_cd) + np.abs(other.wind - base.wind).sum()
        moved = bool(change > MOVED and not other.fallback)
        print(f"dead-band: drogue reading moved {share:g} MEAS_GAP: C_D + wind change {change:.3g} "
              f"({other.iterations} iterations){'' if moved == should_move else '  <- fails'}", flush=True)
        if moved != should_move:
            failed.append(f"dead-band at {share:g} MEAS_GAP")

    glitched = [*readings[:-1], _shifted(readings[-1], drogue_position=(0.0, 20.0, 0.0),
                                         mothership_position=(20.0, 0.0, 0.0))]
    moves = {}
    for ev_type in (1, 2):
        clean, dirty = (_estimate(system, r, backend, ev_type=ev_type) for r in (readings, glitched))
        label = {1: "L1 dead-band", 2: "L2"}[ev_type]
        if clean.fallback or dirty.fallback:
            print(f"outlier: {label}: no estimate ({clean.status}; {dirty.status})", flush=True)
            continue
        moves[ev_type] = abs(dirty.drogue_cd / clean.drogue_cd - 1) + np.linalg.norm(dirty.wind - clean.wind)
        print(f"outlier: {label}: a 20 m GNSS glitch moves |ΔC_D/C_D| + |Δwind| by {moves[ev_type]:.3g} "
              f"({dirty.iterations} iterations)", flush=True)
    if not (len(moves) == 2 and moves[1] < moves[2]):
        failed.append("outlier: L1 not shown to move less than L2")
    print("; ".join(failed) + ": fails" if failed else "both properties hold", flush=True)
    return int(bool(failed))


if __name__ == "__main__":
    sys.exit(main())
