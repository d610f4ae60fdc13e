"""Check the paper studies' claims that need the long solves the test suite leaves out.

The suite (``python -m pytest``) proves each study on the cases that solve quickly: V.A's free
orbit in still air, V.B at 5 m/s, V.C's tow-in at 10 m/s.  What needs
the windiest or the warm-started solves is checked here, on the real solver, with the same
assertions the study tests made (~10 min of CPU on a quiet 2-core machine; the golden rows of the
same cases: ``benchmarks/regenerate_golden.py --check``).  Run both before a release:

* ``sec5a``: at 5 m/s the mothership's orbit is shifted upwind (west) of the drogue's by more than
  5 m and inclined (altitude swing over 5 m); wind continuation 0 → 5 → 10 m/s reaches a far
  lower Φ_tracking at 10 m/s than the fly-in (measured 4203 against 14817 m²s), and the study's
  table marks it best; at 10 m/s the
  limits stop the drogue being placed (Φ_tracking > 10 × the 5 m/s one, at least two CVs reach
  their band); the given start's still-air orbit tracked within 0.5 m; every solve within its
  limits and replayed;
* ``sec5c``: the tow-in's tension swing grows with the wind through 0, 5 and 10 m/s, and the
  tow-ins at 0 and 5 m/s keep their tensions within [0, 10] N and replay.

    nice -n 5 python benchmarks/study_claims.py [sec5a] [sec5c]   # default: both; exit 1 if a claim fails
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

import gekko_tow as gt
from gekko_tow.interface.cli import load_study
from gekko_tow.model.table import tension_column

EXCURSION_PCT = 1.0  # a CV's worst excursion, % of its band (the study tests' bound)


def _honest(name: str, outcome) -> list[str]:
    """What is wrong with one solve: failed, outside its limits, or not replayed."""
    if not outcome.ok:
        return [f"{name}: {outcome.error}"]
    row = gt.summarize(outcome.result)
    out = []
    if max(row["worst_excursion_opt_pct"], row["worst_excursion_replay_pct"]) > EXCURSION_PCT:
        out.append(f"{name}: a CV {max(row['worst_excursion_opt_pct'], row['worst_excursion_replay_pct']):.3g} % "
                   f"outside its band")
    if row["replay_drift_m"] > gt.DRIFT_LIMIT_M:
        out.append(f"{name}: replay drift {row['replay_drift_m']:.3g} m > {gt.DRIFT_LIMIT_M:g} m")
    return out


def sec5a() -> list[str]:
    """V.A in wind: the 5 m/s orbit shifted and inclined, the continuation's better optimum at 10 m/s
    and the limits binding; the given start in still air."""
    study = load_study("sec5a")
    outcomes = gt.study.run_cases(study.cases(winds=(0.0, 5.0, 10.0), modes=("free",)))
    outcomes += study.continued(outcomes, (0.0, 5.0, 10.0))
    outcomes += gt.study.run_cases(study.cases(winds=(0.0,), modes=("given",)))
    solved = {o.case.name: o for o in outcomes}
    failed = [p for name, o in solved.items() for p in _honest(name, o)]
    if failed:
        return failed
    table = gt.study.mark_best(gt.study.outcome_table(outcomes))
    best = {case: table.loc[(table["case"].map(gt.study.base_case) == case) & (table["best"] == "✓"), "case"].item()
            for case in ("free_wind5", "free_wind10")}
    cold, warm = (solved[n].result.objective_parts["tracking"] for n in ("free_wind10", "free_wind10_continued"))
    if not warm < 0.5 * cold:
        failed.append(f"sec5a: continued Φ_tracking at 10 m/s {warm:.4g} not below half the fly-in's {cold:.4g}")
    if best["free_wind10"] != "free_wind10_continued":
        failed.append(f"sec5a: the table marks {best['free_wind10']} best at 10 m/s, not the continuation")
    calm, strong = (gt.summarize(solved[best[c]].result)["tracking_m2s"] for c in ("free_wind5", "free_wind10"))
    if not strong > 10 * calm:
        failed.append(f"sec5a: Φ_tracking at 10 m/s {strong:.4g} not above 10 × the 5 m/s {calm:.4g}")
    windy = solved["free_wind5"].result
    mothership, drogue = (gt.orbit_metrics(windy.horizon, body) for body in ("mothership", "drogue"))
    if not (mothership["center_e_m"] < drogue["center_e_m"] - 5 and mothership["altitude_amplitude_m"] > 5):
        failed.append(f"sec5a: at 5 m/s the mothership's orbit centre east {mothership['center_e_m']:.3g} m "
                      f"(drogue's {drogue['center_e_m']:.3g} m), altitude swing "
                      f"{mothership['altitude_amplitude_m']:.3g} m: not shifted west and inclined")
    given = gt.summarize(solved["given_wind0"].result)
    if not (given["tracking_m2s"] < 0.5 and given["tracking_max_m"] < 0.5):
        failed.append(f"sec5a: the given start's still-air orbit: Φ_tracking {given['tracking_m2s']:.3g} m²s, "
                      f"worst {given['tracking_max_m']:.3g} m (both should be < 0.5)")
    result = solved["free_wind10"].result
    frame, bands = result.frame, result.problem.cv_bands
    reached = [name for name, band in bands.items()
               if np.max(frame[gt.cv_column(name)]) >= band.high - 0.03 * (band.high - band.low)
               or np.min(frame[gt.cv_column(name)]) <= band.low + 0.03 * (band.high - band.low)]
    if len(reached) < 2:
        failed.append(f"sec5a: at 10 m/s only {reached} reach their band (at least two should)")
    return failed


def sec5c() -> list[str]:
    """V.C: the tension swing grows with the wind, 0 < 5 < 10 m/s; the 5 m/s tow-in is honest."""
    study = load_study("sec5c")
    solved = {o.case.problem.wind[1]: o for o in gt.study.run_cases(study.cases(tow_out=False))}
    failed = [p for wind, o in solved.items() for p in _honest(f"towin_wind{wind:g}", o)]
    if failed:
        return failed
    for wind in (0.0, 5.0):
        replay = solved[wind].result.replay.frame
        for j in (1, 2):
            if not (0.0 <= replay[tension_column(j)].min() and replay[tension_column(j)].max() <= 10.0):
                failed.append(f"sec5c: towin_wind{wind:g}'s T{j} leaves [0, 10] N in the replay")
    swing = [study.transition_metrics(solved[w].result)["tension1_oscillation_N"] for w in (0.0, 5.0, 10.0)]
    if not swing[0] < swing[1] < swing[2]:
        shown = ", ".join(f"{s:.3g}" for s in swing)
        failed.append(f"sec5c: the tension swing does not grow with the wind ({shown} N at 0, 5, 10 m/s)")
    return failed


CHECKS = {"sec5a": sec5a, "sec5c": sec5c}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("studies", nargs="*", metavar="STUDY", help="sec5a, sec5c (default: both)")
    args = parser.parse_args(argv)
    unknown = [n for n in args.studies if n not in CHECKS]
    if unknown:
        parser.error(f"not a study checked here: {', '.join(unknown)}; choose from {', '.join(CHECKS)}")
    failed = []
    for name in args.studies or CHECKS:
        problems = CHECKS[name]()
        print(f"{name}: {'; '.join(problems) or 'every claim holds'}", flush=True)
        failed += problems
    return int(bool(failed))


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))  # Ctrl-C, SIGTERM: no apm, no run folder left
