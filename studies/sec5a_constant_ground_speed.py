"""Section V.A: the constant-ground-speed drogue orbit (Table 2, Figs. 9-13).

The drogue is to fly a clockwise circle of radius 100 m at 100 m altitude and
12 m/s ground speed (eqs. 18-20) for 70 s, in winds of 0, 5 and 10 m/s from
the west.  Each wind is solved with the library's given initial state (the
mothership flown into the orbit in forward simulation) and with a free one
(chosen by the optimiser after a lead-in), replayed through the integrator,
and compared with the paper's Table 2.  The windy free cases are solved twice:
from the library's fly-in and by wind continuation (warm-started from the continued
free solution of the calmer wind); the table marks the lower honest Φ_tracking
of each case as ``best``, the claims use it, and the best honest Φ per paper
number follows the table.

    python studies/sec5a_constant_ground_speed.py [--out results/sec5a] [--winds 0,5,10]
        [--initial given,free] [--jobs 2] [--quick]
"""
from __future__ import annotations

import argparse
import sys

import pandas as pd

import gekko_tow as gt
from gekko_tow.reporting.study import StudyResult

TITLE = "Section V.A: constant-ground-speed orbit (Table 2)"

PATH = gt.ConstantGroundSpeedCircle(radius=100.0, ground_speed=12.0, altitude=100.0)
DURATION = 70.0
WINDS = (0.0, 5.0, 10.0)
MODES = ("given", "free")
QUICK_WINDS, QUICK_MODES = (0.0,), ("free",)  # --quick: one case, calm, optimiser-chosen start


def case_name(wind_e: float, mode: str) -> str:
    return f"{mode}_wind{wind_e:g}"


def cases(winds=WINDS, modes=MODES) -> list:
    system = gt.load_system("flight_test")
    return [gt.study.Case(case_name(w, mode), gt.TrackingProblem(system, PATH, (0.0, w, 0.0), DURATION,
                                                                 initial=mode))
            for mode in modes for w in winds]


def continued(outcomes, winds) -> list:
    """The free windy cases again by continuation in the wind (0 → 5 → 10 m/s): each
    warm-started from the continued solution of the wind before it in ``winds``, the first from
    the calmest wind's own free solution (:func:`gekko_tow.study.continue_in_wind`)."""
    names = {o.case.name for o in outcomes}
    order = [case_name(w, "free") for w in sorted(winds)]
    return gt.study.continue_in_wind(outcomes, {windy: calm for calm, windy in zip(order, order[1:])
                                                if {calm, windy} <= names})


def claims(table: pd.DataFrame, outcomes) -> list:
    """The paper's Section V.A claims, each checked against our numbers (the best per wind)."""
    lines = gt.study.honesty_claims(table)
    ok = table[(table["status"] == "ok") & (table["best"] == "✓")]

    def claim(text: str, holds: bool, evidence: str) -> None:
        lines.append(gt.study.claim(text, holds, evidence))

    for mode in MODES:
        rows = ok[ok["initial"] == mode].set_index("wind_e_m_s")
        calm = [w for w in (0.0, 5.0) if w in rows.index]
        if calm:
            values = ", ".join(f"{rows.loc[w, 'tracking_m2s']:.3g} at {w:g} m/s" for w in calm)
            claim(f"{mode}: Φ_tracking < 0.5 for wind ≤ 5 m/s (paper: 0.1, 0.2)",
                  all(rows.loc[w, "tracking_m2s"] < 0.5 for w in calm), values)
        if 10.0 in rows.index and 5.0 in rows.index:
            ratio = rows.loc[10.0, "tracking_m2s"] / max(rows.loc[5.0, "tracking_m2s"], 1e-12)
            claim(f"{mode}: at 10 m/s the limits stop the drogue being placed (Φ far larger: paper 7965)",
                  ratio > 10, f"Φ_tracking {rows.loc[10.0, 'tracking_m2s']:.4g} = {ratio:.3g} × the 5 m/s value")
    chosen = set(ok["case"])
    for o in outcomes:
        if not o.ok or o.case.problem.wind[1] != 5.0 or o.case.name not in chosen:
            continue
        orbit = gt.orbit_metrics(o.result.horizon, "mothership")
        drogue = gt.orbit_metrics(o.result.horizon, "drogue")
        shift = orbit["center_e_m"] - drogue["center_e_m"]
        claim(f"{o.case.name}: mothership orbit shifted west of the drogue's",
              shift < 0, f"mothership centre {shift:+.1f} m east of the drogue's")
        claim(f"{o.case.name}: mothership orbit inclined, altitude amplitude ≈ 40 m (paper)",
              orbit["altitude_amplitude_m"] > 5,
              f"mothership altitude amplitude {orbit['altitude_amplitude_m']:.1f} m")
    return lines


def run(out_dir="results/sec5a", *, quick: bool = False, jobs: int = 1, winds=None,
        modes=None) -> StudyResult:
    """Solve, verify and write every case (by default all winds and modes; ``quick``: the
    calm free case only)."""
    winds = winds if winds is not None else QUICK_WINDS if quick else WINDS
    modes = modes if modes is not None else QUICK_MODES if quick else MODES
    outcomes = gt.study.run_cases(cases(winds, modes), jobs=jobs)
    if "free" in modes:
        outcomes += continued(outcomes, winds)
    table = gt.study.mark_best(gt.study.comparison_table(outcomes, "table2"))
    return gt.study.write_study("sec5a", TITLE, outcomes, table, gt.study.TABLE_HEADERS, claims(table, outcomes),
                                out_dir, "V.A constant ground speed", notes=gt.study.best_section(table, "table2"))


def _floats(text: str) -> tuple:
    return tuple(float(v) for v in text.split(","))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/sec5a")
    parser.add_argument("--winds", type=_floats, help="east wind speeds, e.g. 0,5,10")
    parser.add_argument("--initial", help="given,free")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="the calm free case only")
    args = parser.parse_args(argv)
    modes = tuple(args.initial.split(",")) if args.initial else None
    result = run(args.out, quick=args.quick, jobs=args.jobs, winds=args.winds, modes=modes)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
