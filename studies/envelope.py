"""Beyond the paper: the wind envelope of the constant-ground-speed orbit.

For each orbit radius and ground speed, the largest wind (from the west) in which the drogue's
circle of Section V.A is still flown within RMS_LIMIT of the path with every limit respected —
solved and replayed as a sweep on dask.distributed (``gekko-tow sweep`` machinery), each from a
free initial state: the optimiser chooses the state at t = 0 among those the system reaches by
flying a lead-in (by default one lap) within its limits, so the verdict is about the orbit, not
about one particular start (from the fly-in's state, 20 s left even 5 m/s of wind 8 m RMS off).
A wind counts only if every lower wind of the grid counts too; the first wind that fails
brackets the envelope from above.

    python studies/envelope.py [--out results/envelope] [--jobs 2] [--quick | --full]
        [--radii 60,100,160] [--speeds 12] [--winds 0,4,8]

``gekko-tow reproduce`` runs the standard grid (3 radii, 12 m/s, 3 winds) or, with --quick, two
short cases; the full grid (6 radii × 3 ground speeds × 6 winds) runs on demand with --full.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
import pandas as pd

import gekko_tow as gt

TITLE = "Beyond the paper: wind envelope of the constant-ground-speed orbit"
RMS_LIMIT = 1.0  # m: "flown" means the RMS tracking error over the horizon is at most this
BASE = "sec5a_wind0_free"  # the paper's orbit: r = 100 m, v_g = 12 m/s, h = 100 m, free initial state
# lead_in None: the path's period (one lap), the library's default.  FULL is run on demand only
# (python studies/envelope.py --full: 108 cases, hours on two cores); reproduce runs STANDARD.
STANDARD = {"horizon.duration": 40.0, "lead_in": None, "radii": [60.0, 100.0, 160.0], "ground_speeds": [12.0],
            "winds": [0.0, 4.0, 8.0]}
FULL = {"horizon.duration": 40.0, "lead_in": None, "radii": [60.0, 80.0, 100.0, 120.0, 140.0, 160.0],
        "ground_speeds": [10.0, 12.0, 14.0], "winds": [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]}
QUICK = {"horizon.duration": 6.0, "lead_in": 10.0, "radii": [100.0], "ground_speeds": [12.0], "winds": [0.0, 4.0]}
RADIUS, SPEED, WIND = "path.radius_m", "path.ground_speed_m_s", "wind_speed_m_s"
BACKEND = "casadi"  # many independent solves: the compiled back end (--backend gekko for the reference)


def sweep(plan: dict, backend: str = BACKEND) -> gt.Sweep:
    """The study's sweep: every radius × ground speed × wind of ``plan``, solved by ``backend``."""
    fixed = {"horizon.duration": plan["horizon.duration"], "tuning.backend": backend}
    if plan["lead_in"] is not None:
        fixed["initial.lead_in"] = plan["lead_in"]
    return gt.sweep_from_dict({
        "title": TITLE, "base": BASE, "set": fixed,
        "grid": {"path.radius": plan["radii"], "path.ground_speed": plan["ground_speeds"],
                 "wind_speed": plan["winds"]},
        "map": {"x": "path.radius", "y": "path.ground_speed"}}, "envelope")


def flown(table: pd.DataFrame) -> pd.Series:
    """Solved, within every limit (status ``ok``) and within RMS_LIMIT of the path."""
    return (table["status"] == "ok") & (pd.to_numeric(table["tracking_rms_m"], errors="coerce") <= RMS_LIMIT)


def envelope(table: pd.DataFrame) -> pd.DataFrame:
    """Per radius and ground speed: the largest wind flown (every lower wind flown too) and the
    first wind that is not, with why."""
    rows = []
    table = table.assign(flown=flown(table))
    for (radius, speed), cases in table.groupby([RADIUS, SPEED], sort=True):
        largest, first_failed, why = np.nan, np.nan, ""
        for case in cases.sort_values(WIND).to_dict("records"):
            if not case["flown"]:
                first_failed = case[WIND]
                why = case["status"] if case["status"] != "ok" else f"RMS {case['tracking_rms_m']:.3g} m"
                break
            largest = case[WIND]
        rows.append({RADIUS: radius, SPEED: speed, "max_wind_m_s": largest,
                     "first_failed_wind_m_s": first_failed, "first_failure": why})
    return pd.DataFrame(rows)


HEADERS = {RADIUS: "radius (m)", SPEED: "ground speed (m/s)", "max_wind_m_s": "largest wind flown (m/s)",
           "first_failed_wind_m_s": "first wind not flown (m/s)", "first_failure": "why"}
CASE_HEADERS = {RADIUS: "radius (m)", SPEED: "v_g (m/s)", WIND: "wind (m/s)", "status": "status",
                "tracking_rms_m": "RMS err (m)", "tracking_max_m": "max err (m)", "binding_limits": "binding",
                "worst_excursion_replay_pct": "worst excursion, replay (%)", "replay_drift_m": "drift (m)",
                "iterations": "IPOPT it.", "wall_time_s": "wall (s)"}


def run(out_dir="results/envelope", *, quick: bool = False, jobs: int = 1, full: bool = False, radii=None,
        ground_speeds=None, winds=None, backend: str = BACKEND) -> gt.study.StudyResult:
    """Run the sweep (resuming a table already in ``out_dir``/sweep), then write the envelope.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Output folder; the sweep's own table goes into its ``sweep`` subfolder as cases finish.
    quick : bool
        Two short cases (100 m, 12 m/s, calm and 4 m/s; 6 s after a 10 s lead-in): a smoke test.
    jobs : int
        Local dask workers.
    full : bool
        The whole grid (6 radii × 3 ground speeds × 6 winds) instead of the standard 3 × 1 × 3.
    radii, ground_speeds, winds : sequence of float, optional
        A subset of the grid (m, m/s, m/s) instead of the full (or quick) one's.
    backend : {"casadi", "gekko"}
        The back end of every solve.

    Returns
    -------
    gekko_tow.study.StudyResult
        The envelope table and its Markdown; ``ok`` False if a case met an engine error.
    """
    from pathlib import Path

    plan = dict(QUICK if quick else FULL if full else STANDARD)
    for key, values in (("radii", radii), ("ground_speeds", ground_speeds), ("winds", winds)):
        if values is not None:
            plan[key] = [float(v) for v in values]
    out_dir = Path(out_dir)
    cases = gt.run_sweep(sweep(plan, backend), out_dir / "sweep", workers=jobs)
    table = envelope(cases)
    figure = "envelope_map.png"
    failures = [f"{row.case}: {row.status}: {row.error}" for row in cases.itertuples()
                if row.status in ("error", "worker_died")]
    with gt.study.staged_output(out_dir) as scratch:
        table.to_csv(scratch / "envelope_table.csv", index=False)
        gt.plots.plot_sweep_map(table.assign(status=np.where(table["max_wind_m_s"].notna(), "ok", "none")),
                                RADIUS, SPEED, value="max_wind_m_s",
                                title="largest wind flown within 1 m RMS and all limits (m/s)").savefig(
            scratch / figure, dpi=110)
        text = "\n".join([
            f"# {TITLE}", "",
            f"The Section V.A orbit (altitude 100 m, clockwise), from a free initial state after a lead-in "
            f"of {'one lap' if plan['lead_in'] is None else str(plan['lead_in']) + ' s'}, over "
            f"{plan['horizon.duration']:g} s; wind from the west; solved on the {backend} back end.  "
            f"*Flown*: solved, every limit kept at the "
            f"nodes and in the replay, replay within {gt.DRIFT_LIMIT_M:g} m, RMS tracking error ≤ "
            f"{RMS_LIMIT:g} m.  Winds tried: {', '.join(f'{w:g}' for w in plan['winds'])} m/s.", "",
            gt.study.markdown_table(table, HEADERS), "",
            "## Every case", "", gt.study.markdown_table(cases, CASE_HEADERS), "",
            f"![{figure}]({figure})", ""])
        (scratch / "envelope.md").write_text(text, encoding="utf-8")
    return gt.study.StudyResult("envelope", table, text, [figure], not failures, failures)


def _floats(text: str) -> list:
    return [float(v) for v in text.split(",")]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/envelope")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="two short cases")
    parser.add_argument("--full", action="store_true", help="the whole 108-case grid (hours)")
    parser.add_argument("--radii", type=_floats, help="orbit radii, m, e.g. 60,100,160")
    parser.add_argument("--speeds", type=_floats, help="ground speeds, m/s, e.g. 12")
    parser.add_argument("--winds", type=_floats, help="wind speeds from the west, m/s, e.g. 0,4,8")
    parser.add_argument("--backend", choices=("casadi", "gekko"), default=BACKEND,
                        help="the back end of every solve (default: %(default)s)")
    args = parser.parse_args(argv)
    result = run(args.out, quick=args.quick, jobs=args.jobs, full=args.full, radii=args.radii,
                 ground_speeds=args.speeds, winds=args.winds, backend=args.backend)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
