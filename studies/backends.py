"""Cross-check: every paper case solved by both back ends, GEKKO (the reference) and CasADi.

Each of the paper's eight free-start cases (``benchmarks/mpc_cases.py``'s) is solved from the
library's fly-in by GEKKO's APM and by the compiled CasADi NLP of the same transcription, and
replayed.  Where the two optima differ by more than AGREEMENT in Φ_tracking, each back end is
warm-started from the other's optimum: if it then reaches the other's Φ the two landed in
different basins of one problem; if not, the transcriptions differ, and the table says so.

    python studies/backends.py [--out results/backends] [--cases sec5a_wind0_free,…] [--jobs 2] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
import pandas as pd

import gekko_tow as gt
from gekko_tow.reporting.study import StudyResult

TITLE = "Back ends: GEKKO and CasADi on every paper case"
CASES = ("sec5a_wind0_free", "sec5a_wind5_free", "sec5a_wind10_free", "sec5b_wind5_free", "sec5b_wind10_free",
         "sec5c_towin_wind0", "sec5c_towin_wind5", "sec5c_towin_wind10")
QUICK_CASES = ("sec5a_wind0_free",)
BACKENDS = ("gekko", "casadi")
AGREEMENT = 0.01  # relative Φ_tracking difference within which two optima are the same
PHASES = ("guess", "build", "presolve", "optimisation", "replay")
CROSSED = "_from_"  # a case warm-started from the other back end's optimum: <scenario>_<backend>_from_<other>


def cases(names) -> list:
    out = []
    for name in names:
        scenario = gt.load_scenario(name)
        out += [gt.study.Case(f"{name}_{b}", scenario.problem, dataclasses.replace(scenario.tuning, backend=b))
                for b in BACKENDS]
    return out


def _phi(outcome) -> float:
    return outcome.result.objective_parts["tracking"] if outcome is not None and outcome.ok else np.nan


def _disagree(a, b) -> bool:
    return abs(a - b) > AGREEMENT * max(abs(a), abs(b), 1e-12)


def crossed(outcomes, names, jobs: int) -> list:
    """Where the optima differ, each back end warm-started from the other's optimum; where one back
    end did not solve from the fly-in, it warm-started from the other's."""
    by = {o.case.name: o for o in outcomes}
    todo = []
    for name in names:
        pair = [by.get(f"{name}_{b}") for b in BACKENDS]
        if any(o is None for o in pair) or not any(o.ok for o in pair):
            continue
        both = all(o.ok for o in pair)
        if both and not _disagree(*map(_phi, pair)):
            continue
        for mine, other in (pair, pair[::-1]):
            if other.ok and (both or not mine.ok):
                todo.append(dataclasses.replace(mine.case, name=f"{mine.case.name}{CROSSED}{other.case.tuning.backend}",
                                                guess=other.result,
                                                started_from=f"{other.case.tuning.backend}'s optimum"))
    return gt.study.run_cases(todo, jobs=jobs) if todo else []


def _verdict(phi: dict, cross: dict) -> str:
    if any(np.isnan(phi[b]) for b in BACKENDS):
        failed = [b for b in BACKENDS if np.isnan(phi[b])]
        rescued = [f"{b} reached Φ {cross[b]:.5g} warm-started from the other's optimum" for b in failed
                   if not np.isnan(cross.get(b, np.nan))]
        return f"{' and '.join(failed)} did not solve from the fly-in" + (f"; {'; '.join(rescued)}" if rescued else "")
    difference = (phi["casadi"] - phi["gekko"]) / max(phi["gekko"], 1e-12)
    if not _disagree(phi["gekko"], phi["casadi"]):
        return f"same optimum (ΔΦ {100 * difference:+.2f} %)"
    reached = [b for b, other in (("gekko", "casadi"), ("casadi", "gekko"))
               if not np.isnan(cross.get(b, np.nan)) and not _disagree(cross[b], phi[other])]
    if reached:
        return (f"different basins (ΔΦ {100 * difference:+.1f} %): warm-started from the other's optimum, "
                f"{' and '.join(reached)} reached it")
    return (f"transcription difference (ΔΦ {100 * difference:+.1f} %): warm-started from each other's optimum, "
            f"neither reaches the other's Φ")


def comparison(outcomes, names) -> pd.DataFrame:
    """One row per case: each back end's Φ_tracking, iterations, s per iteration, wall time per
    phase, drift and worst excursion, their ratio, and the verdict."""
    by = {o.case.name: o for o in outcomes}
    rows = []
    for name in names:
        row = {"case": name}
        phi, cross = {}, {}
        for b in BACKENDS:
            o = by.get(f"{name}_{b}")
            phi[b] = _phi(o)
            other = "casadi" if b == "gekko" else "gekko"
            cross[b] = _phi(by.get(f"{name}_{b}{CROSSED}{other}"))
            row[f"{b}_tracking_m2s"] = phi[b]
            row[f"{b}_from_other_tracking_m2s"] = cross[b]
            if o is None or not o.ok:
                row[f"{b}_status"] = "failed" if o is not None else "not run"
                continue
            r, summary = o.result, gt.summarize(o.result)
            row.update({f"{b}_status": "ok", f"{b}_presolve_it": r.presolve.iterations,
                        f"{b}_optimisation_it": r.report.iterations,
                        f"{b}_s_per_it": r.report.wall_time_s / max(1, r.report.iterations),
                        f"{b}_wall_s": r.wall_time_s,
                        **{f"{b}_{p}_s": r.timings.get(p, np.nan) for p in PHASES},
                        f"{b}_drift_m": summary["replay_drift_m"],
                        f"{b}_worst_pct": max(summary["worst_excursion_opt_pct"],
                                              summary["worst_excursion_replay_pct"])})
        row["casadi_over_gekko_wall"] = row.get("casadi_wall_s", np.nan) / row.get("gekko_wall_s", np.nan)
        row["casadi_over_gekko_optimisation"] = (row.get("casadi_optimisation_s", np.nan)
                                                 / row.get("gekko_optimisation_s", np.nan))
        row["verdict"] = _verdict(phi, cross)
        rows.append(row)
    return gt.study.integer_counts(pd.DataFrame(rows))


HEADERS = {
    "case": "case", "gekko_tracking_m2s": "Φ GEKKO (m²s)", "casadi_tracking_m2s": "Φ CasADi (m²s)",
    "gekko_presolve_it": "GEKKO it. pre", "gekko_optimisation_it": "GEKKO it. opt",
    "casadi_presolve_it": "CasADi it. pre", "casadi_optimisation_it": "CasADi it. opt",
    "gekko_s_per_it": "GEKKO s/it", "casadi_s_per_it": "CasADi s/it",
    **{f"{b}_{p}_s": f"{'GEKKO' if b == 'gekko' else 'CasADi'} {p} (s)" for b in BACKENDS for p in PHASES},
    "gekko_wall_s": "GEKKO wall (s)", "casadi_wall_s": "CasADi wall (s)",
    "casadi_over_gekko_wall": "wall CasADi/GEKKO", "casadi_over_gekko_optimisation": "optimisation CasADi/GEKKO",
    "gekko_drift_m": "GEKKO drift (m)", "casadi_drift_m": "CasADi drift (m)",
    "gekko_worst_pct": "GEKKO worst exc. (%)", "casadi_worst_pct": "CasADi worst exc. (%)",
    "gekko_from_other_tracking_m2s": "Φ GEKKO from CasADi's", "casadi_from_other_tracking_m2s": "Φ CasADi from GEKKO's",
    "verdict": "verdict",
}


def claims(table: pd.DataFrame) -> list:
    lines = []
    solved = table[(table["gekko_status"] == "ok") & (table["casadi_status"] == "ok")]
    same = solved["verdict"].str.startswith("same optimum")
    basins = solved["verdict"].str.startswith("different basins")
    needed = min(6, len(table)) if len(table) >= 8 else len(table)
    lines.append(gt.study.claim(f"Φ_tracking within {100 * AGREEMENT:g} % of GEKKO's where both reach the same basin, "
                                f"in at least {needed} of {len(table)} cases", int(same.sum()) >= needed,
                                f"{int(same.sum())} same optimum, {int(basins.sum())} different basins, "
                                f"{len(solved) - int(same.sum()) - int(basins.sum())} transcription differences, "
                                f"{len(table) - len(solved)} not solved by both"))
    casadi = table[table["casadi_status"] == "ok"]
    if len(casadi):
        honest = (casadi["casadi_drift_m"] <= 0.5).all() and (casadi["casadi_worst_pct"] <= 1).all()
        lines.append(gt.study.claim("every CasADi solution replays within 0.5 m and its limits within 1 %",
                                    bool(honest),
                                    f"worst drift {casadi['casadi_drift_m'].max():.3f} m, worst excursion "
                                    f"{casadi['casadi_worst_pct'].max():.2f} %"))
        ratio = solved["casadi_over_gekko_optimisation"]
        lines.append(gt.study.claim("the compiled back end's optimisation is faster than GEKKO's in every case",
                                    bool(len(ratio) and (ratio < 1).all()),
                                    f"optimisation wall time CasADi/GEKKO {ratio.min():.2f}–{ratio.max():.2f}"
                                    if len(ratio) else "no case solved by both"))
    return lines


def run(out_dir="results/backends", *, quick: bool = False, jobs: int = 1, names=None) -> StudyResult:
    """Solve every case on both back ends (``quick``: the calm free orbit only), cross-warm-start
    where they differ, and write the comparison."""
    names = tuple(names) if names else QUICK_CASES if quick else CASES
    outcomes = gt.study.run_cases(cases(names), jobs=jobs)
    outcomes += crossed(outcomes, names, jobs)
    table = comparison(outcomes, names)
    notes = ("Both back ends start from the same fly-in and run a COLDSTART pass (a_m fixed) before the "
             "optimisation; GEKKO's times include APM's files and start-up, CasADi's build is its NLP's "
             "compilation (once per problem structure and process).",)
    result = gt.study.write_study("backends", TITLE, outcomes, table, HEADERS, claims(table), out_dir,
                                  "GEKKO vs CasADi", notes=notes)
    # A case one back end cannot solve is a finding of the comparison, not a failure of the study.
    return dataclasses.replace(result, ok=True, failures=[], findings=result.failures)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/backends")
    parser.add_argument("--cases", help="comma-separated scenario names (default: the eight paper cases)")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="the calm free orbit only")
    args = parser.parse_args(argv)
    result = run(args.out, quick=args.quick, jobs=args.jobs,
                 names=args.cases.split(",") if args.cases else None)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
