"""Section V.B: the constant-airspeed drogue orbit (Table 3, Figs. 14-17).

The drogue is to fly a clockwise circle of radius 100 m at 100 m altitude with
its *airspeed* held at 12 m/s (θ̇ of eq. 22, period of eq. 23) in winds of 5 m/s
(70 s) and 10 m/s (150 s) from the west.  Solved with the library's given and
free initial states, replayed, and compared with the paper's Table 3 and with
the constant-ground-speed orbit of Section V.A in the same wind.  The free cases
are solved twice: from the library's fly-in and by wind continuation (the same
path first in a fraction of the wind, on the case's own grid: CONTINUE_FROM);
a case on a knife edge (FRAGILE) is solved robustly instead, from several starts
(``gekko_tow.robust_solve``, that continuation among them), its spread in the
``started from`` column.  The table marks each case's lower honest Φ_tracking as
``best``, the claims use it, and the best honest Φ per paper number follows the table.

    python studies/sec5b_constant_airspeed.py [--out results/sec5b] [--initial given,free]
        [--jobs 2] [--quick]
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

import gekko_tow as gt
from gekko_tow.reporting.study import StudyResult

TITLE = "Section V.B: constant-airspeed orbit (Table 3)"
RADIUS, AIRSPEED, ALTITUDE = 100.0, 12.0, 100.0
HORIZONS = {5.0: 70.0, 10.0: 150.0}   # wind east (m/s) -> t1 (s), as in the paper
MODES = ("given", "free")
QUICK_WINDS, QUICK_MODES = (5.0,), ("free",)
CV_REACHED = 0.03  # a CV within 3 % of the band's width from a limit has reached it
# Wind continuation: the fraction of its own wind a free case is first solved in (its path
# depends on the wind, and 70 s and 150 s horizons differ, so not the other paper case).
CONTINUE_FROM = {5.0: 0.0, 10.0: 0.5}
# On a knife edge, solved from several starts (gekko_tow.robust_solve, a continuation from half
# the wind among them): from the same fly-in, another BLAS kernel gave Φ_tracking 2.2e5 m²s, not 251.
FRAGILE = {"free_wind10"}


def case_name(wind_e: float, mode: str) -> str:
    return f"{mode}_wind{wind_e:g}"


def cases(winds=tuple(HORIZONS), modes=MODES) -> list:
    system = gt.load_system("flight_test")
    out = []
    for mode in modes:
        for w in winds:
            wind = (0.0, w, 0.0)
            path = gt.ConstantAirspeedCircle(RADIUS, AIRSPEED, ALTITUDE, wind)
            name = case_name(w, mode)
            out.append(gt.study.Case(name, gt.TrackingProblem(system, path, wind, HORIZONS[w], initial=mode),
                                     robust=name in FRAGILE))
    return out


def _reached(frame, bands) -> list[str]:
    """The CVs that come within CV_REACHED of a limit over [0, t1]."""
    names = []
    for name, band in bands.items():
        y = frame[gt.cv_column(name)].to_numpy()
        margin = CV_REACHED * (band.high - band.low)
        if y.max() >= band.high - margin or y.min() <= band.low + margin:
            names.append(name)
    return names


def continued(outcomes) -> list:
    """The free cases again by wind continuation from CONTINUE_FROM's fraction of their wind
    (:func:`gekko_tow.study.continue_in_wind`); a robust case's starts include that continuation."""
    names = {o.case.name for o in outcomes} - FRAGILE
    return gt.study.continue_in_wind(outcomes, {case_name(w, "free"): f for w, f in CONTINUE_FROM.items()
                                                if case_name(w, "free") in names})


def claims(table, outcomes) -> list[str]:
    """The paper's Section V.B claims, each checked against our numbers (each case's best start)."""
    lines = gt.study.honesty_claims(table)
    chosen = set(table.loc[table["best"] == "✓", "case"])
    # Eq. 23 periods (the paper: 60.51 s and 135.8 s).
    for w, expected, decimals in ((5.0, 60.51, 2), (10.0, 135.8, 1)):
        period = gt.ConstantAirspeedCircle(RADIUS, AIRSPEED, ALTITUDE, (0.0, w, 0.0)).period
        lines.append(gt.study.claim(f"orbital period at {w:g} m/s is {expected} s (eq. 23, to the printed digits)",
                                    round(period, decimals) == expected, f"{period:.3f} s"))
    for o in outcomes:
        if not o.ok or o.case.name not in chosen:
            continue
        r, w = o.result, o.case.problem.wind[1]
        horizon = r.horizon
        reached = _reached(horizon, r.problem.cv_bands)
        mothership = gt.orbit_metrics(horizon, "mothership")
        if w == 5.0:
            lines.append(gt.study.claim(f"{o.case.name}: only the airspeed reaches its limit",
                                        reached == ["airspeed"], f"reaching a limit: {reached or 'none'}"))
            lines.append(gt.study.claim(f"{o.case.name}: mothership altitude amplitude ≈ 10 m (paper; V.A: ≈ 40 m)",
                                        mothership["altitude_amplitude_m"] < 20,
                                        f"{mothership['altitude_amplitude_m']:.1f} m"))
        if w == 10.0:
            frac = float(np.mean(horizon["airspeed_m_s"] >= r.problem.cv_bands["airspeed"].high
                                 - CV_REACHED * 10))
            lines.append(gt.study.claim(f"{o.case.name}: airspeed on its upper limit for part of the horizon, "
                                        f"γ_a and ψ̇ inside",
                                        0 < frac < 1 and not {"flight_path_angle", "heading_rate"} & set(reached),
                                        f"V_a at its limit {100 * frac:.0f} % of the time points; reaching a limit: "
                                        f"{reached or 'none'}"))
        # Waypoints crowd upwind (flying west, slow over ground) and thin downwind.
        desired = horizon[gt.position_columns("desired")].to_numpy()
        spacing = np.linalg.norm(np.diff(desired, axis=0), axis=1)
        heading_west = np.diff(desired[:, 1]) < 0
        lines.append(gt.study.claim(f"{o.case.name}: desired waypoints dense upwind, sparse downwind",
                                    spacing[heading_west].mean() < spacing[~heading_west].mean(),
                                    f"mean spacing {spacing[heading_west].mean():.1f} m flying west, "
                                    f"{spacing[~heading_west].mean():.1f} m flying east"))
    return lines


def run(out_dir="results/sec5b", *, quick: bool = False, jobs: int = 1, winds=None,
        modes=None) -> StudyResult:
    winds = winds if winds is not None else QUICK_WINDS if quick else tuple(HORIZONS)
    modes = modes if modes is not None else QUICK_MODES if quick else MODES
    outcomes = gt.study.run_cases(cases(winds, modes), jobs=jobs)
    if not quick:
        outcomes += continued(outcomes)
    table = gt.study.mark_best(gt.study.comparison_table(outcomes, "table3"))
    return gt.study.write_study("sec5b", TITLE, outcomes, table, gt.study.TABLE_HEADERS, claims(table, outcomes),
                                out_dir, "V.B constant airspeed", notes=gt.study.best_section(table, "table3"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/sec5b")
    parser.add_argument("--initial", help="given,free")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="the 5 m/s free case only")
    args = parser.parse_args(argv)
    modes = tuple(args.initial.split(",")) if args.initial else None
    result = run(args.out, quick=args.quick, jobs=args.jobs, modes=modes)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
