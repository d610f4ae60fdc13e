"""Section V.C: from straight and level flight into the orbit, with tension limits (Table 4, Figs. 18-26).

The drogue flies due south at 12 m/s until t_a = 20 s, then enters the
clockwise 100 m circle at its east point (the reading of §V.C that joins the
pieces in position and velocity), t1 = 80 s, in winds of 0, 5 and 10 m/s from
the west.  The link tensions are CVs kept in [0, 10] N by the same L1
dead-band as the mothership's limits.  The system starts in steady straight
and level tow at the start of the path (found by the library).  The reverse
manoeuvre (orbit → straight, "tow-out"), which the paper mentions but does not
show, is solved too.  The windy tow-ins are solved twice: from the library's
guess and by wind continuation (0 → 5 → 10 m/s, each warm-started from the
calmer tow-in's continued solution); the table marks each case's lower honest
Φ_tracking as ``best``, the claims use it, and the best honest Φ per paper
number follows the table.

    python studies/sec5c_transition.py [--out results/sec5c] [--winds 0,5,10] [--jobs 2] [--quick]
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

import gekko_tow as gt
from gekko_tow.reporting.study import StudyResult

TITLE = "Section V.C: straight-to-orbit transition with tension limits (Table 4)"
DURATION = 80.0
WINDS = (0.0, 5.0, 10.0)
QUICK_WINDS = (0.0,)
TOW_IN = gt.StraightToOrbit(radius=100.0, ground_speed=12.0, altitude=100.0, t_a=20.0)
TOW_OUT = gt.OrbitToStraight(radius=100.0, ground_speed=12.0, altitude=100.0, t_b=60.0)


def cases(winds=WINDS, tow_out: bool = True) -> list:
    system = gt.load_system("flight_test")
    out = [gt.study.Case(f"towin_wind{w:g}", gt.TrackingProblem(system, TOW_IN, (0.0, w, 0.0), DURATION,
                                                                tension_limits=True))
           for w in winds]
    if tow_out:
        out.append(gt.study.Case("towout_wind0", gt.TrackingProblem(system, TOW_OUT, (0.0, 0.0, 0.0), DURATION,
                                                               tension_limits=True)))
    return out


def continued(outcomes, winds) -> list:
    """The windy tow-ins again by wind continuation, 0 → 5 → 10 m/s (:func:`gekko_tow.study.continue_in_wind`)."""
    names = {o.case.name for o in outcomes}
    order = [f"towin_wind{w:g}" for w in sorted(winds)]
    return gt.study.continue_in_wind(outcomes, {windy: calm for calm, windy in zip(order, order[1:])
                                                if {calm, windy} <= names})


def transition_metrics(result) -> dict:
    """Mothership altitude oscillation and tension oscillation after t_a, and how far along
    the circle the mothership's turn has settled: from then on its heading rate stays within
    25 % of its mean over the last 20 s (meaningful in still air, where the orbit is steady)."""
    f = result.horizon
    t = f[gt.TIME].to_numpy()
    after = t >= TOW_IN.t_a
    altitude = -f["mothership_d_m"].to_numpy()[after]
    out = {"mothership_altitude_oscillation_m": float((altitude.max() - altitude.min()) / 2)}
    for j in range(1, result.problem.system.cable.links + 1):
        tension = f[gt.tension_column(j)].to_numpy()[after]
        out[f"tension{j}_oscillation_N"] = float((tension.max() - tension.min()) / 2)
    rate = f["heading_rate_rad_s"].to_numpy()
    orbit = rate[t >= t[-1] - 20].mean()
    off = np.nonzero(after & (np.abs(rate - orbit) > 0.25 * abs(orbit)))[0]
    settled = t[off[-1] + 1] if off.size and off[-1] + 1 < t.size else TOW_IN.t_a
    out["turn_settled_deg"] = float(np.degrees(TOW_IN.ground_speed * (settled - TOW_IN.t_a) / TOW_IN.radius))
    return out


def claims(table, outcomes) -> list[str]:
    lines = gt.study.honesty_claims(table)
    chosen = set(table.loc[table["best"] == "✓", "case"])
    tow_in = {o.case.problem.wind[1]: (o, transition_metrics(o.result))
              for o in outcomes if o.ok and o.case.problem.path is TOW_IN and o.case.name in chosen}
    for w, (o, m) in sorted(tow_in.items()):
        if w == 0.0:
            lines.append(gt.study.claim(f"{o.case.name}: the mothership takes about a quarter circle to transition",
                                        45 <= m["turn_settled_deg"] <= 135,
                                        f"its turn rate settles {m['turn_settled_deg']:.0f}° into the circle"))
        replay = o.result.replay.frame
        low = min(replay[gt.tension_column(j)].min() for j in (1, 2))
        high = max(replay[gt.tension_column(j)].max() for j in (1, 2))
        lines.append(gt.study.claim(f"{o.case.name}: tensions stay within [0, 10] N (replay)",
                                    low >= 0 and high <= 10, f"replayed tensions {low:.2f}–{high:.2f} N"))
    winds = sorted(tow_in)
    if len(winds) > 1:
        amplitude = [tow_in[w][1]["mothership_altitude_oscillation_m"] for w in winds]
        lines.append(gt.study.claim("mothership altitude oscillation decreases with wind (paper ≈ 20, 15, 10 m)",
                                    all(a > b for a, b in zip(amplitude, amplitude[1:])),
                                    ", ".join(f"{a:.1f} m at {w:g} m/s" for a, w in zip(amplitude, winds))))
        swing = [max(tow_in[w][1][f"tension{j}_oscillation_N"] for j in (1, 2)) for w in winds]
        lines.append(gt.study.claim("tension oscillation grows with wind (paper ≈ 1, 2, 3 N)",
                                    all(a < b for a, b in zip(swing, swing[1:])),
                                    ", ".join(f"{s:.2f} N at {w:g} m/s" for s, w in zip(swing, winds))))
    if 10.0 in tow_in:
        o = tow_in[10.0][0]
        top = o.result.horizon["airspeed_m_s"].max()
        lines.append(gt.study.claim("at 10 m/s V_a reaches its upper bound",
                                    top >= o.result.problem.cv_bands["airspeed"].high - 0.3, f"max V_a {top:.2f} m/s"))
    return lines


def run(out_dir="results/sec5c", *, quick: bool = False, jobs: int = 1, winds=None) -> StudyResult:
    winds = winds if winds is not None else QUICK_WINDS if quick else WINDS
    outcomes = gt.study.run_cases(cases(winds, tow_out=not quick), jobs=jobs)
    outcomes += continued(outcomes, winds)
    table = gt.study.comparison_table(outcomes, "table4")
    for o, index in zip(outcomes, table.index):
        if o.ok:
            for key, value in transition_metrics(o.result).items():
                table.loc[index, key] = value
    table.loc[table["case"].str.startswith("towout"), ["paper_p_m0_m", "paper_solve_time_s",
                                                       "paper_objective"]] = np.nan
    table = gt.study.mark_best(table)
    headers = dict(gt.study.TABLE_HEADERS)
    headers.update({f"tension{j}_{end}_N": f"T{j} {end} (N)" for j in (1, 2) for end in ("min", "max")})
    headers["mothership_altitude_oscillation_m"] = "mothership alt. osc. (m)"
    return gt.study.write_study("sec5c", TITLE, outcomes, table, headers, claims(table, outcomes), out_dir,
                                "V.C transition", notes=("Tensions are from the replay. The tow-out case has "
                                                         "no counterpart in the paper.", "",
                                                         *gt.study.best_section(table, "table4")))


def _floats(text: str) -> tuple:
    return tuple(float(v) for v in text.split(","))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/sec5c")
    parser.add_argument("--winds", type=_floats, help="east wind speeds, e.g. 0,5,10")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="the calm tow-in only")
    args = parser.parse_args(argv)
    result = run(args.out, quick=args.quick, jobs=args.jobs, winds=args.winds)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
