"""Section III validation: the drogue's periodic orbit behind a loitering mothership, N = 1, 2, 5.

The paper forced its simulated mothership along the flight-test trajectory,
a commanded 100 m loiter at 125 m and 14 m/s in a (0.5, -4) m/s wind, and
compared the drogue's orbit with the flight's.  The flight data are not
published, so the mothership here flies the commanded circle exactly and the
drogue's settled orbit is compared with the numbers the paper reports; the
paper's claims about the effect of N are checked against our numbers, for
both readings of the cable-lift direction (eq. 8).

    python studies/sec3_model_validation.py [--out results/sec3] [--links 1,2,5] [--quick]
"""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd

import gekko_tow as gt
from gekko_tow.reporting.study import StudyResult

TITLE = "Section III: model validation against the flight test"

CENTER_NE = (0.0, 0.0)
LOITER = dict(center_ne=CENTER_NE, radius=100.0, altitude=125.0, speed=14.0,
              speed_reference="air", wind=(0.5, -4.0, 0.0))
LIFTS = ("crossflow", "printed")
# Periodicity and integration settings; --quick trades accuracy for a fast smoke test.
FULL = dict(tolerance=0.05, max_laps=8, output_step=0.1, rtol=1e-8)
QUICK = dict(tolerance=0.5, max_laps=4, output_step=0.5, rtol=1e-6)
# Flight test as reported in Section III.B (read off the paper's figures).
FLIGHT_RADIUS = 90.0         # m
FLIGHT_AMPLITUDE = 20.0      # m
FLIGHT_GROUND_SPEED = (8.0, 20.0)  # m/s
CLOSE = 0.15                 # relative error counted as "matches" a flight value read off a plot
SMALL_SPREAD = 5.0           # m: spread across N counted as "differ little"

COLUMNS = {  # table column -> Markdown header
    "lift": "lift", "links": "N", "radius_m": "radius (m)",
    "center_north_m": "centre north (m)", "center_east_m": "centre east (m)",
    "center_shift": "shift", "mean_altitude_m": "mean alt. (m)",
    "altitude_amplitude_m": "alt. amplitude (m)", "ground_speed_min_m_s": "ground speed min (m/s)",
    "ground_speed_max_m_s": "ground speed max (m/s)", "tension1_mean_N": "T1 mean (N)",
    "tension1_max_N": "T1 max (N)", "laps": "laps to periodic", "wall_time_s": "wall time (s)",
}


def compass(north: float, east: float) -> str:
    """Eight-point compass direction of an offset (west = negative east)."""
    points = ("north", "north-east", "east", "south-east", "south", "south-west", "west",
              "north-west")
    return points[int(np.round(np.degrees(np.arctan2(east, north)) / 45.0)) % 8]


def simulate_case(lift: str, links: int, settings: dict):
    """The periodic lap for one (lift, N) and its row of the table."""
    system = gt.load_system("flight_test").with_links(links)
    loiter = gt.LoiterCircle(**LOITER)
    run = gt.simulate_until_periodic(system, loiter, model=gt.CableModel(lift=lift), **settings)
    frame = run.frame
    m = gt.orbit_metrics(frame, "drogue")
    north, east = m["center_n_m"] - CENTER_NE[0], m["center_e_m"] - CENTER_NE[1]
    row = {"lift": lift, "links": links, "radius_m": m["radius_m"], "center_north_m": north,
           "center_east_m": east, "center_shift": compass(north, east),
           "mean_altitude_m": m["mean_altitude_m"],
           "altitude_amplitude_m": m["altitude_amplitude_m"],
           "ground_speed_min_m_s": m["ground_speed_min_m_s"],
           "ground_speed_max_m_s": m["ground_speed_max_m_s"],
           "tension1_mean_N": m["tension1_mean_N"], "tension1_max_N": m["tension1_max_N"],
           "laps": run.laps, "wall_time_s": run.wall_time_s}
    print(f"{lift:>9} N={links}: periodic after {row['laps']} laps (lap-to-lap "
          f"{run.lap_difference_m:.2g} m), wall time {row['wall_time_s']:.1f} s",
          flush=True)
    return frame, row


def _values(series) -> str:
    return ", ".join(f"{v:.1f}" for v in series)


def _trend(series, increasing: bool) -> bool:
    steps = np.diff(series.to_numpy())
    return bool(np.all(steps > 0) if increasing else np.all(steps < 0))


def _ints(case, mask) -> str:
    return ", ".join(str(k) for k in case["links"][mask])


def claim_checks(table: pd.DataFrame) -> list[str]:
    """The paper's Section III claims, each answered from ``table`` (one bullet per line)."""
    lines = []
    for lift, case in table.sort_values("links").groupby("lift", sort=False):
        n = "/".join(str(k) for k in case["links"])
        r, amp, east = case["radius_m"], case["altitude_amplitude_m"], case["center_east_m"]
        lines.append(f"- **{lift} lift** (N = {n}):")
        if len(case) > 1:
            grows = _trend(r, True)
            lines.append(f"  - drogue radius grows with N: {'yes' if grows else 'no'} "
                         f"({(' < ' if grows else ', ').join(f'{v:.1f}' for v in r)} m)")
            closer = _trend((r - FLIGHT_RADIUS).abs(), False)
            lines.append(f"  - radius approaches the flight's ≈ {FLIGHT_RADIUS:g} m as N grows: "
                         f"{'yes' if closer else 'no'} (|r − {FLIGHT_RADIUS:g}| = "
                         f"{_values((r - FLIGHT_RADIUS).abs())} m)")
            shrinks = _trend(amp, False)
            change = 100 * (amp.iloc[-1] / amp.iloc[0] - 1)
            lines.append(f"  - altitude amplitude shrinks (slightly) with N: "
                         f"{'yes' if shrinks else 'no'} ({_values(amp)} m; "
                         f"{change:+.0f} % from N = {case['links'].iloc[0]} "
                         f"to N = {case['links'].iloc[-1]})")
            spread = {name: case[col].max() - case[col].min() for name, col in
                      (("radius", "radius_m"), ("mean altitude", "mean_altitude_m"),
                       ("amplitude", "altitude_amplitude_m"))}
            little = all(v < SMALL_SPREAD for v in spread.values())
            lines.append(f"  - N = {n} differ little (every spread < {SMALL_SPREAD:g} m): "
                         f"{'yes' if little else 'no'} (spread across N: "
                         + ", ".join(f"{k} {v:.1f} m" for k, v in spread.items()) + ")")
        else:
            lines.append("  - trends with N: not checked (one N only)")
        west = bool(np.all(east < 0))
        lines.append(f"  - drogue orbit centre shifted west: {'yes' if west else 'no'} "
                     f"(east offsets {_values(east)} m; north offsets "
                     f"{_values(case['center_north_m'])} m)")
        near = (r / FLIGHT_RADIUS - 1).abs() < CLOSE
        lines.append(f"  - radius within {CLOSE:.0%} of the flight's ≈ {FLIGHT_RADIUS:g} m: "
                     f"{'all N' if near.all() else 'N = ' + (_ints(case, near) or 'none')} "
                     f"({_values(r)} m)")
        near = (amp / FLIGHT_AMPLITUDE - 1).abs() < CLOSE
        lines.append(f"  - altitude amplitude within {CLOSE:.0%} of the flight's ≈ "
                     f"{FLIGHT_AMPLITUDE:g} m: "
                     f"{'all N' if near.all() else 'N = ' + (_ints(case, near) or 'none')} "
                     f"({_values(amp)} m)")
        low, high = case["ground_speed_min_m_s"].min(), case["ground_speed_max_m_s"].max()
        inside = FLIGHT_GROUND_SPEED[0] <= low and high <= FLIGHT_GROUND_SPEED[1]
        lines.append(f"  - drogue ground speed inside the flight's {FLIGHT_GROUND_SPEED[0]:g}–"
                     f"{FLIGHT_GROUND_SPEED[1]:g} m/s: {'yes' if inside else 'no'} "
                     f"({low:.1f}–{high:.1f} m/s over all N)")
    return lines


def lift_effect(table: pd.DataFrame) -> list[str]:
    """Printed minus cross-flow lift, for every N simulated with both."""
    if not set(LIFTS) <= set(table["lift"]):
        return ["- not computed (only one lift direction simulated)"]
    pivot = table.pivot(index="links", columns="lift")
    lines = []
    for n in pivot.index:
        d = {col: pivot.loc[n, (col, "printed")] - pivot.loc[n, (col, "crossflow")]
             for col in ("mean_altitude_m", "radius_m", "altitude_amplitude_m",
                         "tension1_mean_N")}
        lines.append(f"- N = {n}: printed − crossflow: mean altitude "
                     f"{d['mean_altitude_m']:+.1f} m, radius {d['radius_m']:+.1f} m, amplitude "
                     f"{d['altitude_amplitude_m']:+.1f} m, mean T1 {d['tension1_mean_N']:+.2f} N")
    return lines


def report(table: pd.DataFrame, settings: dict, quick: bool) -> str:
    loiter = gt.LoiterCircle(**LOITER)
    wind = ", ".join(f"{w:g}" for w in LOITER["wind"])
    return "\n".join([
        "# Section III model validation: the drogue's periodic orbit",
        "",
        f"System `flight_test` (Table 1). Mothership on a clockwise loiter fixed to the ground: "
        f"radius {LOITER['radius']:g} m, centre {CENTER_NE} m (N, E), altitude "
        f"{LOITER['altitude']:g} m, airspeed {LOITER['speed']:g} m/s, wind ({wind}) m/s NED; "
        f"lap period {loiter.period:.2f} s. Each case is simulated lap by lap from the "
        f"quasi-static cable until the drogue path repeats the previous lap's within "
        f"{settings['tolerance']:g} m at every sample (output step ≈ "
        f"{settings['output_step']:g} s, LSODA rtol {settings['rtol']:g})"
        + (" — **quick run, not for conclusions**." if quick else "."),
        "",
        "The paper forced its simulated mothership along the measured flight trajectory (not "
        "published); here it flies the commanded circle exactly, so the drogue's altitude "
        "oscillation comes from the wind alone.",
        "",
        "Centre offsets are the drogue orbit's fitted centre relative to the mothership circle's "
        "centre (negative east = west). Amplitude is half of (max − min) altitude over the lap. "
        "T1 is the tension of link 1, at the mothership. Wall time covers all laps of the case.",
        "",
        gt.study.markdown_table(table, COLUMNS),
        "",
        "## Flight test (Section III.B; the data are not published)",
        "",
        f"- drogue orbit radius ≈ {FLIGHT_RADIUS:g} m (mothership commanded to 100 m)",
        "- drogue orbit centre shifted west of the mothership's, orbit inclined",
        f"- drogue altitude oscillation amplitude ≈ {FLIGHT_AMPLITUDE:g} m",
        f"- GPS ground speeds of mothership and drogue between {FLIGHT_GROUND_SPEED[0]:g} and "
        f"{FLIGHT_GROUND_SPEED[1]:g} m/s (implies ≈ 6 m/s wind; the wind estimate was ≈ 4 m/s)",
        "",
        "## The paper's claims, checked against the table",
        "",
        *claim_checks(table),
        "",
        "## Effect of the cable-lift direction (eq. 8)",
        "",
        *lift_effect(table),
        "",
    ])


def figures(frames: dict, table: pd.DataFrame, out: Path) -> None:
    """Fig. 7 (time histories) and Fig. 8 (orbits) in spirit: hue by lift, shade by N."""
    maps = {"crossflow": matplotlib.colormaps["Blues"], "printed": matplotlib.colormaps["Oranges"]}
    links = sorted(table["links"].unique())
    shade = {n: 0.5 + 0.45 * k / max(1, len(links) - 1) for k, n in enumerate(links)}
    labels = {key: f"N={key[1]}, {key[0]}" for key in frames}
    styles = {labels[key]: {"color": maps[key[0]](shade[key[1]])} for key in frames}
    labelled = {labels[key]: frame for key, frame in frames.items()}
    fig = gt.plots.plot_time_histories(labelled, ("drogue",), time_from_start=True,
                                       styles=styles)
    fig.suptitle("Drogue over one periodic lap (cf. Fig. 7)")
    fig.savefig(out / "sec3_time_histories.png", dpi=120)
    fig = gt.plots.plot_orbits(labelled, ("drogue",), common_bodies=("mothership",),
                               styles=styles)
    top, side = fig.axes[:2]
    for row in table.itertuples():
        top.plot(row.center_east_m + CENTER_NE[1], row.center_north_m + CENTER_NE[0], "+",
                 color=styles[labels[(row.lift, row.links)]]["color"], markersize=10)
    top.plot(CENTER_NE[1], CENTER_NE[0], "k+", markersize=10)
    shown = max(frames, key=lambda key: (key[0] == "crossflow", key[1]))
    frame = frames[shown]
    times = frame[gt.TIME].iloc[0] + np.arange(4) * gt.LoiterCircle(**LOITER).period / 4
    for ax, vertical in ((top, "north"), (side, "altitude")):
        gt.plots.plot_cable_snapshots(frame, times, ax, vertical=vertical)
    fig.suptitle(f"Periodic orbits (cf. Fig. 8); + fitted centres; grey: cable of "
                 f"{labels[shown]} at quarter laps")
    fig.savefig(out / "sec3_orbits.png", dpi=120)


def run(out_dir, *, quick: bool = False, jobs: int = 1, links=(1, 2, 5)) -> StudyResult:
    """Simulate every (lift, N), write the tables, trajectories and figures into ``out_dir``.

    Everything is written to a temporary directory beside ``out_dir`` and
    moved in only once complete, so an error or interrupt leaves no
    half-written results.  ``jobs`` is part of the study protocol; these
    simulations run one after another.
    """
    settings = QUICK if quick else FULL
    with gt.study.staged_output(out_dir) as scratch:
        frames, rows = {}, []
        start = time.perf_counter()
        for lift in LIFTS:
            for n in links:
                frame, row = simulate_case(lift, n, settings)
                frames[(lift, n)] = frame
                rows.append(row)
                frame.to_csv(scratch / f"sec3_{lift}_N{n}.csv", index=False)
        print(f"all simulations: {time.perf_counter() - start:.1f} s wall time", flush=True)
        table = pd.DataFrame(rows, columns=list(COLUMNS))
        table.to_csv(scratch / "sec3_validation.csv", index=False)
        text = report(table, settings, quick)
        (scratch / "sec3_validation.md").write_text(text, encoding="utf-8")
        figures(frames, table, scratch)
        names = sorted(p.name for p in scratch.glob("*.png"))
    shown = "".join(f"![{name}]({name})\n\n" for name in names)
    return StudyResult("sec3", table, f"{text}\n## Figures\n\n{shown}", names)


def _links(text: str) -> tuple:
    try:
        links = tuple(int(k) for k in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: must be comma-separated integers") from None
    if not links or min(links) < 1 or len(set(links)) != len(links):
        raise argparse.ArgumentTypeError(f"{text!r}: link counts must be distinct and >= 1")
    return tuple(sorted(links))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/sec3", help="output directory")
    parser.add_argument("--links", type=_links, default=(1, 2, 5), help="e.g. 1,2,5")
    parser.add_argument("--quick", action="store_true",
                        help="looser periodicity and integration tolerances, for smoke tests")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="  %(message)s")
    try:
        result = run(args.out, quick=args.quick, links=args.links)
    except gt.OrbitNotPeriodic as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"wrote {args.out}/sec3_validation.md:")
    print(gt.study.markdown_table(result.table, COLUMNS))
    return 0


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
