"""Why the paper's numbers differ: its plausible readings side by side, each replayed (Tables 2-3).

Each case of the paper's Tables 2 and 3 is solved under each reading of what the paper may have
computed, every solution replayed by the integrator:

* ``printed``: the problem as printed and as the library solves it — limits on the air-relative
  velocity v_m, NODES = 4 with a_m linear in a step, the initial state chosen by the optimiser
  after a lead-in (``initial = "free"``), started from the library's fly-in;
* ``ground``: the same limits on the inertial velocity v_m + w (``limits_on = "ground"``);
* ``gekko_defaults``: GEKKO's default discretisation, NODES = 2, MV_TYPE = 0, limits at the time
  points only (:meth:`gekko_tow.MPCTuning.paper_defaults`);
* ``paper_start``: the paper's tabulated p_m^0, v_m^0 as the given start (``p_m0``, ``v_m0``);
* ``continued``: the printed problem warm-started from the calmer case's solution (Table 2:
  0 → 5 → 10 m/s; Table 3: the same path in half the wind, or none, on the case's own grid).

For each case: Φ_tracking = ∫‖p_dr − p_dr^d‖² dt over [0, t1], the limits that bind, the replay
drift and worst excursion, beside the paper's Φ and figure claims; a verdict per paper number
(which readings reproduce it within ×3 — or, for the paper's "Φ < 0.5", also below 0.5 m²s —
and whether that solution is honest: replay drift ≤ 0.5 m, every excursion ≤ 1 % of its band);
and our best honest Φ under the printed reading, with how it was found.

    python studies/paper_readings.py [--out results/paper_readings] [--jobs 2] [--quick]
"""
from __future__ import annotations

import argparse
import pickle
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

import gekko_tow as gt

TITLE = "The paper's readings side by side (Tables 2-3)"
SYSTEM = "flight_test"
RADIUS, SPEED, ALTITUDE = 100.0, 12.0, 100.0
CASES = {  # name -> (paper table, east wind m/s, horizon t1 s)
    "t2_wind0": ("table2", 0.0, 70.0), "t2_wind5": ("table2", 5.0, 70.0), "t2_wind10": ("table2", 10.0, 70.0),
    "t3_wind5": ("table3", 5.0, 70.0), "t3_wind10": ("table3", 10.0, 150.0),
}
READINGS = ("printed", "ground", "gekko_defaults", "paper_start", "continued")
# The problem as printed (the library's), from the library's own start: a case under it that does
# not solve honestly is a failure of the study.  Under another reading — another problem, or the
# printed one from another start (``continued``) — not solving (infeasible) or not honestly is a
# finding, reported in the table: Table 3's 10 m/s case continued from half its wind lands in a
# local optimum that trades the limits away (Φ 3.1-3.3·10⁵ m²s, measured at aef010a and 5cebaf2).
MUST_SOLVE = ("printed",)
QUICK = (("t2_wind0", "printed"), ("t2_wind0", "gekko_defaults"))  # --quick: the calm case, two readings
# Continuation: the case a windy case is warm-started from, or the fraction of its own wind to
# solve first on its own grid (a path that depends on the wind follows it).
CONTINUE_FROM = {"t2_wind5": "t2_wind0", "t2_wind10": "t2_wind5", "t3_wind5": 0.0, "t3_wind10": 0.5}
# What the paper's figures say about the limits (Figs. 11, 13, 15, 17); None: no claim.
FIGURE_CLAIMS = {
    "t2_wind0": (None, "Fig. 9: the drogue follows precisely"),
    "t2_wind5": ((), "Fig. 11: V_a, γ_a, ψ̇ within their limits"),
    "t2_wind10": (("airspeed", "flight_path_angle", "heading_rate"),
                  "Fig. 13: every constrained variable reaches its limits"),
    "t3_wind5": (("airspeed",), "Fig. 15: only V_a reaches its (upper) limit"),
    "t3_wind10": (("airspeed",), "Fig. 17: V_a at its upper limit part of the time, γ_a and ψ̇ inside"),
}
REACHED = 0.03    # a CV within 3 % of its band's width from a limit has reached (binds) it
FACTOR = 3.0      # a reading reproduces a paper Φ within this factor …
SMALL_PHI = 0.5   # … or, where the paper's Φ is below this (m²s: "Φ < 0.5"), by being below it too
SHORT = {"airspeed": "V_a", "flight_path_angle": "γ_a", "heading_rate": "ψ̇",
         "ground_speed": "‖v+w‖", "ground_flight_path_angle": "γ_g", "course_rate": "χ̇"}


def paper_row(case: str) -> dict:
    """The paper's tabulated numbers of ``case`` (wind, p_m^0, v_m^0, Φ)."""
    table, wind_e, _ = CASES[case]
    rows = gt.study.paper_results(table)
    return rows[rows["wind_e_m_s"] == wind_e].iloc[0].to_dict()


def problem(case: str, reading: str) -> gt.TrackingProblem:
    """The case's problem under ``reading`` (``continued`` and ``gekko_defaults``: as ``printed``)."""
    table, wind_e, duration = CASES[case]
    wind = (0.0, wind_e, 0.0)
    path = gt.ConstantGroundSpeedCircle(RADIUS, SPEED, ALTITUDE) if table == "table2" else \
        gt.ConstantAirspeedCircle(RADIUS, SPEED, ALTITUDE, wind)
    system = gt.load_system(SYSTEM)
    if reading == "paper_start":
        row = paper_row(case)
        return gt.TrackingProblem(system, path, wind, duration, p_m0=row["paper_p_m0_m"],
                                  v_m0=row["paper_v_m0_m_s"])
    return gt.TrackingProblem(system, path, wind, duration, initial="free",
                              limits_on="ground" if reading == "ground" else "air")


MAX_TIME = 3600.0  # s per solve: the 150 s horizon took > 600 s on the shared 2-core machine


def tuning(reading: str) -> gt.MPCTuning:
    return gt.MPCTuning.paper_defaults(max_time=MAX_TIME) if reading == "gekko_defaults" else \
        gt.MPCTuning(max_time=MAX_TIME)


@dataclass(frozen=True)
class Job:
    """One solve: ``warm`` names the job whose result is its guess (None: the library's)."""

    name: str
    problem: gt.TrackingProblem
    tuning: gt.MPCTuning
    warm: str | None = None


@dataclass(frozen=True)
class Solved:
    """A job's result (also when it breaks its limits: then ``violations`` says how) or error
    (``status``: IPOPT's or APM's reason, the ``status`` of a ``gekko_tow.SolveError``)."""

    job: Job
    result: gt.TrajectoryResult | None
    violations: str = ""
    error: str = ""
    status: str = ""


def jobs_for(pairs) -> list[Job]:
    """The solves behind (case, reading) pairs, a continuation's first step included."""
    jobs = {}
    for case, reading in pairs:
        name = f"{case}_{reading}"
        if reading != "continued":
            jobs[name] = Job(name, problem(case, reading), tuning(reading))
            continue
        source = CONTINUE_FROM[case]
        if isinstance(source, str):  # the calmer paper case, itself continued when it can be
            warm = f"{source}_continued" if source in CONTINUE_FROM else f"{source}_printed"
            jobs.update({j.name: j for j in jobs_for([(source, "continued" if source in CONTINUE_FROM
                                                               else "printed")])})
        else:
            own = problem(case, "printed")
            warm = f"{case}_step{source:g}"
            jobs[warm] = Job(warm, gt.with_wind(own, tuple(source * w for w in own.wind)), tuning("printed"))
        jobs[name] = Job(name, problem(case, "printed"), tuning("printed"), warm)
    return list(jobs.values())


def _solve(job: Job, guess: Solved | None) -> Solved:
    if guess is not None and guess.result is None:
        return Solved(job, None, error=f"its warm start {guess.job.name} failed ({guess.error})",
                      status=guess.status)
    try:
        return Solved(job, gt.solve_trajectory(job.problem, job.tuning, guess=guess and guess.result))
    except gt.LimitsViolated as err:
        return Solved(job, err.result, violations="; ".join(map(str, err.violations)))
    except gt.SolveError as err:
        return Solved(job, None, error=str(err), status=err.status)


def solve_all(jobs: list[Job], workers: int = 1, out=sys.stdout, cache: Path | None = None) -> dict[str, Solved]:
    """Solve every job, each warm start after the job it starts from, ``workers`` at a time.

    Jobs start in list order as soon as what they start from is solved: a warm start listed
    early runs early.  With ``cache`` (a folder) each solve is kept there as it finishes and
    an interrupted run resumes from what it holds (empty it when the code or the cases change).
    """
    start, done, pending = time.perf_counter(), {}, list(jobs)
    kept = (lambda job: cache / f"{job.name}.pickle") if cache is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
        for job in [j for j in pending if kept(j).is_file()]:
            done[job.name] = pickle.loads(kept(job).read_bytes())
            pending.remove(job)

    def report(s: Solved) -> None:
        r = s.result
        status = f"FAILED — {s.error}" if r is None else \
            (f"Φ_tracking {r.objective_parts['tracking']:.4g} m²s, drift {r.replay.drift_m:.3f} m, "
             f"{r.iterations} it., {r.wall_time_s:.0f} s" + (" — limits violated" if s.violations else ""))
        print(f"[{time.perf_counter() - start:6.1f} s] {s.job.name}: {status}", file=out, flush=True)
        if kept is not None:
            kept(s.job).write_bytes(pickle.dumps(s))

    def next_ready():
        job = next((j for j in pending if j.warm is None or j.warm in done), None)
        if job is not None:
            pending.remove(job)
        return job

    if workers <= 1:
        while pending:
            job = next_ready()
            done[job.name] = _solve(job, done.get(job.warm))
            report(done[job.name])
        return done
    with gt.study.job_batch(workers) as batch:
        running = 0

        def submit_ready() -> None:  # at most `workers` at a time, so that list order decides what runs next
            nonlocal running
            while running < workers and (job := next_ready()) is not None:
                batch.submit(_solve, job, done.get(job.warm))
                running += 1

        submit_ready()
        for finished in batch:
            solved = finished.result()
            running -= 1
            done[solved.job.name] = solved
            report(solved)
            submit_ready()
    return done


def binding(frame: pd.DataFrame, bands: dict) -> list[str]:
    """The CVs that come within REACHED of a limit over [0, t1]."""
    names = []
    for name, band in bands.items():
        y = frame[gt.cv_column(name)].to_numpy()
        margin = REACHED * (band.high - band.low)
        if y.max() >= band.high - margin or y.min() <= band.low + margin:
            names.append(name)
    return names


def _printed_excursion(result: gt.TrajectoryResult) -> float:
    """Worst excursion of the limits as printed (air-relative) in the replay, % of the band."""
    limits, frame, worst = result.problem.system.limits, result.replay.frame, 0.0
    for name in ("airspeed", "flight_path_angle", "heading_rate"):
        band, y = getattr(limits, name), frame[gt.cv_column(name)].to_numpy()
        worst = max(worst, 100 * max(0.0, (y - band.high).max(), (band.low - y).max()) / (band.high - band.low))
    return float(worst)


def row(case: str, reading: str, solved: Solved) -> dict:
    paper = paper_row(case)
    out = {"case": case, "reading": reading, "wind_e_m_s": CASES[case][1], "paper_objective": paper["paper_objective"]}
    if solved is None or solved.result is None:
        error = solved.error if solved else "not run"
        status = "failed" if reading in MUST_SOLVE else gt.study.unsolved_status(solved and solved.status or error)
        return {**out, "status": status, "tracking_m2s": np.nan, "error": error}
    r = solved.result
    summary = gt.summarize(r)
    horizon = r.replay.frame[r.replay.frame[gt.TIME] >= -1e-9]
    drogue_miss = float(np.linalg.norm(r.horizon[gt.position_columns("drogue")].iloc[0].to_numpy()
                                       - r.horizon[gt.position_columns("desired")].iloc[0].to_numpy()))
    honest = summary["replay_drift_m"] <= gt.DRIFT_LIMIT_M and max(
        summary["worst_excursion_opt_pct"], summary["worst_excursion_replay_pct"]) <= 1.0
    return {**out, "status": "honest" if honest else "NOT honest",
            "verdict": verdict(summary["tracking_m2s"], paper["paper_objective"], honest),
            "tracking_m2s": summary["tracking_m2s"], "ratio": summary["tracking_m2s"] / paper["paper_objective"],
            "binds": ", ".join(SHORT[n] for n in binding(horizon, r.problem.cv_bands)) or "none",
            "replay_drift_m": summary["replay_drift_m"],
            "worst_excursion_pct": max(summary["worst_excursion_opt_pct"], summary["worst_excursion_replay_pct"]),
            "printed_excursion_pct": _printed_excursion(r), "drogue_start_miss_m": drogue_miss,
            "iterations": r.iterations, "wall_time_s": r.wall_time_s, "violations": solved.violations}


def reproduces(phi: float, paper: float) -> bool:
    """Within FACTOR of the paper's Φ, or both below SMALL_PHI (the paper's "Φ < 0.5")."""
    return (paper / FACTOR <= phi <= paper * FACTOR) or (paper < SMALL_PHI and phi < SMALL_PHI)


def verdict(phi: float, paper: float, honest: bool) -> str:
    """One solution against the paper's number: whether it reproduces it (:func:`reproduces`) and
    whether it is honest."""
    if not reproduces(phi, paper):
        return "✗ not reproduced"
    return "✓ reproduced, honest" if honest else "✓ reproduced, NOT honest"


def verdicts(table: pd.DataFrame) -> list[str]:
    """Per paper number: the readings that reproduce it, and whether each is honest."""
    lines = []
    for case in dict.fromkeys(table["case"]):
        rows = table[(table["case"] == case) & table["tracking_m2s"].notna()]
        paper = float(table[table["case"] == case]["paper_objective"].iloc[0])
        table_name, wind_e, _ = CASES[case]
        label = f"Table {table_name[-1]}, {wind_e:g} m/s (paper Φ = {paper:g})"
        hits = [r for r in rows.itertuples() if reproduces(r.tracking_m2s, paper)]
        if not hits:
            closest = min(rows.itertuples(), key=lambda r: abs(np.log(max(r.tracking_m2s, 1e-12) / paper)),
                          default=None)
            near = f"; closest: {closest.reading} ({closest.tracking_m2s:.3g}, {closest.status})" if closest else ""
            lines.append(f"- **{label}**: no reading reproduces it within ×{FACTOR:g}{near}"
                         f"{unsolved(table[table['case'] == case])}.")
            continue
        said = ", ".join(f"{r.reading} (Φ {r.tracking_m2s:.3g}, {r.status}"
                         + (f": drift {r.replay_drift_m:.2g} m, excursion {r.worst_excursion_pct:.2g} %"
                            if r.status != "honest" else "") + ")" for r in hits)
        lines.append(f"- **{label}**: reproduced by {said}{unsolved(table[table['case'] == case])}.")
    return lines


def unsolved(rows: pd.DataFrame) -> str:
    """"; not solved: reading (status), …" for the rows without a solution, if any."""
    missing = rows[rows["tracking_m2s"].isna()]
    return "; not solved: " + ", ".join(f"{r.reading} ({r.status})" for r in missing.itertuples()) \
        if len(missing) else ""


def failures_and_findings(table: pd.DataFrame) -> tuple[list[str], list[str]]:
    """The study's failures — a case under a :data:`MUST_SOLVE` reading that did not solve, or not
    honestly — and its findings: a case under another reading that did not (reported in the
    table, the study still succeeds)."""
    failures, findings = [], []
    for r in table[table["status"] != "honest"].itertuples():
        why = r.status if r.status != "failed" else r.error
        if r.status == "NOT honest" and getattr(r, "violations", ""):
            why += f": {r.violations}"
        (failures if r.reading in MUST_SOLVE else findings).append(f"{r.case} {r.reading}: {why}")
    return failures, findings


def figure_claims(table: pd.DataFrame) -> list[str]:
    """The paper's figure claims about the limits, against each honest solution of the case."""
    lines = []
    for case, (claimed, text) in FIGURE_CLAIMS.items():
        rows = table[(table["case"] == case) & (table["status"] == "honest")]
        if claimed is None or rows.empty:
            continue
        want = ", ".join(SHORT[n] for n in claimed) or "none"
        held = [r.reading for r in rows.itertuples() if r.binds.replace("‖v+w‖", "V_a").replace(
            "γ_g", "γ_a").replace("χ̇", "ψ̇") == want]
        lines.append(gt.study.claim(f"{case}: {text} (binding: {want})", bool(held),
                                    f"honest readings that match: {', '.join(held) or 'none'}; "
                                    + "; ".join(f"{r.reading} binds {r.binds}" for r in rows.itertuples())))
    return lines


def best_honest(table: pd.DataFrame) -> pd.DataFrame:
    """Per case, the lowest Φ_tracking among the honest solutions under the printed reading."""
    rows = []
    for case in dict.fromkeys(table["case"]):
        candidates = table[(table["case"] == case) & table["reading"].isin(["printed", "continued"])
                           & (table["status"] == "honest")]
        if candidates.empty:
            rows.append({"case": case, "best_how": "no honest solution"})
            continue
        best = candidates.loc[candidates["tracking_m2s"].idxmin()]
        source = CONTINUE_FROM.get(case)
        how = "cold start (library fly-in)" if best["reading"] == "printed" else \
            f"continuation from {source}" if isinstance(source, str) else \
            f"continuation from its own path in {source:g} × the wind"
        others = ", ".join(f"{r.reading} {r.tracking_m2s:.4g}" for r in candidates.itertuples())
        rows.append({"case": case, "paper_objective": best["paper_objective"],
                     "best_tracking_m2s": best["tracking_m2s"], "best_how": how, "candidates": others})
    return pd.DataFrame(rows)


HEADERS = {"case": "case", "reading": "reading", "paper_objective": "paper Φ", "tracking_m2s": "Φ_tracking (m²s)",
           "ratio": "÷ paper", "binds": "limits that bind", "replay_drift_m": "replay drift (m)",
           "worst_excursion_pct": "worst excursion (%)", "printed_excursion_pct": "printed-limit excursion (%)",
           "drogue_start_miss_m": "drogue off path at t=0 (m)", "status": "status",
           "verdict": f"paper Φ within ×{FACTOR:g}?", "iterations": "IPOPT it.",
           "wall_time_s": "wall (s)"}
BEST_HEADERS = {"case": "case", "paper_objective": "paper Φ", "best_tracking_m2s": "best honest Φ_tracking (m²s)",
                "best_how": "found by", "candidates": "honest printed-reading solutions"}


def run(out_dir="results/paper_readings", *, quick: bool = False, jobs: int = 1, pairs=None,
        cache=None) -> gt.study.StudyResult:
    """Solve every (case, reading) pair (``quick``: the calm case, printed and GEKKO's defaults),
    write the table, verdicts and best honest Φ into ``out_dir``, and return the study's result
    (``cache``: a folder to keep solves in and resume from, see :func:`solve_all`)."""
    pairs = list(pairs) if pairs is not None else list(QUICK) if quick else \
        [(case, reading) for case in CASES for reading in READINGS if reading != "continued" or case in CONTINUE_FROM
         if not (reading == "ground" and CASES[case][1] == 0.0)]  # in still air, ground is printed
    # Cheapest horizons first, the continuations (each a chain of solves) after the readings.
    order = sorted(pairs, key=lambda p: (CASES[p[0]][2], p[1] == "continued"))
    solved = solve_all(jobs_for(order), jobs, cache=Path(cache) if cache is not None else None)
    table = gt.study.integer_counts(pd.DataFrame([row(case, reading, solved.get(f"{case}_{reading}"))
                                                  for case, reading in pairs]))
    best = best_honest(table)
    notes = ["Φ_tracking is ∫‖p_dr − p_dr^d‖² dt over [0, t1] from GEKKO's solution; every solution is "
             "replayed by the integrator (a_m flown as the optimiser applied it: linear in a step, or held for "
             "MV_TYPE = 0). *Honest*: replay drift ≤ 0.5 m and every CV within 1 % of its band at the nodes and "
             "in the replay, on the reading's own limits; *printed-limit excursion* re-checks the replay against "
             "the limits as printed (air-relative). *Binds*: a CV within 3 % of its band's width from a limit "
             "over [0, t1] in the replay. Machine: 2-core shared VM.", "",
             "## Verdict per paper number", "", *verdicts(table), "",
             "## Best honest Φ under the printed reading", "", gt.study.markdown_table(best, {
                 k: v for k, v in BEST_HEADERS.items() if k in best.columns}, digits=3), ""]
    failures, findings = failures_and_findings(table)
    headers = {k: v for k, v in HEADERS.items() if k in table.columns}
    text = "\n".join([f"# {TITLE}", "", gt.study.markdown_table(table, headers, digits=3), "", *notes,
                      "## The paper's figure claims", "", *figure_claims(table), ""])
    with gt.study.staged_output(out_dir) as scratch:
        table.to_csv(scratch / "paper_readings_table.csv", index=False)
        best.to_csv(scratch / "paper_readings_best.csv", index=False)
        for name, s in solved.items():
            if s.result is not None:
                s.result.frame.to_csv(scratch / f"paper_readings_{name}.csv", index=False)
        (scratch / "paper_readings_table.md").write_text(text, encoding="utf-8")
    return gt.study.StudyResult("paper_readings", table, text, [], not failures, failures, findings)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/paper_readings")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="the calm Table 2 case, printed and GEKKO's defaults")
    parser.add_argument("--cases", help="comma-separated cases, e.g. t2_wind5,t3_wind10 (default: all)")
    parser.add_argument("--readings", help=f"comma-separated readings of {', '.join(READINGS)} (default: all)")
    parser.add_argument("--cache", help="folder that keeps each solve, to resume an interrupted run")
    args = parser.parse_args(argv)
    pairs = None
    if args.cases or args.readings:
        cases = args.cases.split(",") if args.cases else list(CASES)
        readings = args.readings.split(",") if args.readings else list(READINGS)
        pairs = [(c, r) for c in cases for r in readings if r != "continued" or c in CONTINUE_FROM]
    result = run(args.out, quick=args.quick, jobs=args.jobs, pairs=pairs, cache=args.cache)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
