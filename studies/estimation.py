"""Beyond the paper (a): moving-horizon estimation of the wind and the drogue's drag in flight.

The plant (5-link cable, the paper's pushing spring, light Dryden turbulence) flies its
mothership on a ground circle that puts the drogue near the paper's 100 m orbit; its drogue's C_D
is off the nominal one by ±30 % and the mean wind is unknown to the estimator (prior: calm).  The
sensors (:mod:`gekko_tow.simulation.sensors`) read it every 2 s; the moving-horizon estimator (2
links, the controller's model) estimates the wind, C_D and the cable drag factor.  Each case is
read by the L1 dead-band estimator (EV_TYPE=1, MEAS_GAP) and the squared-error one (EV_TYPE=2),
with and without GNSS glitches, on the same gusts and the same sensor noise, each on GEKKO (IMODE 5,
the reference) and on CasADi (the same problem compiled), and the two back ends' estimates are
compared step by step.  Part (b) flies the closed loop told the estimator's state and wind (the
compiled estimator and controller: a loop that must keep up with the flight) against the one told
the measured state and the air-data wind, calm, light and moderate.

    python studies/estimation.py [--out results/estimation] [--quick]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np
import pandas as pd

import gekko_tow as gt
from gekko_tow.optimisation.estimation import (
    EstimatorSettings,
    MovingHorizonEstimator,
    Prior,
    estimator_errors,
    estimator_for,
)
from gekko_tow.simulation.sensors import Sensors, SensorSettings

TITLE = "Beyond the paper: moving-horizon estimation of the wind and the drogue's drag"

WIND = (1.0, 4.0, 0.0)            # the plant's mean wind, NED m/s; the estimator's prior is calm
CD_SCALES = (1.3, 0.7)            # the plant's drogue C_D over the nominal one
DURATION, QUICK_DURATION = 100.0, 40.0
STEP = 2.0
SETTLE = 60.0                     # s: the targets hold from here on
CD_TOLERANCE, WIND_TOLERANCE = 0.05, 0.3
OUTLIERS = SensorSettings(outlier_probability=0.05, outlier_size=20.0)
ESTIMATORS = {"L1 dead-band": EstimatorSettings(ev_type=1), "L2": EstimatorSettings(ev_type=2)}
BACKENDS = ("gekko", "casadi")    # part (a): every estimation on both, GEKKO the reference
LOOP_BACKEND = "casadi"           # part (b): the estimator beside the closed-loop study's controller
QUICK_WINDOW = 6
# Part (b): the closed loop told the MHE's state and wind against the one told the measured state
# and the low-passed air-data wind (the closed-loop study's controller), the orbit of that study.
LOOP_INTENSITIES = (None, "light", "moderate")
LOOP_SEEDS, LOOP_LAPS = 5, 1
LOOP_WINDOW = 5
QUICK_LOOP_DURATION = 20.0


@dataclasses.dataclass(frozen=True)
class Estimation:
    """One part (a) estimation: the plant's C_D over the nominal one, the fit (a key of
    :data:`ESTIMATORS`), GNSS glitches or not, and the back end it runs on."""

    cd_scale: float
    fit: str
    glitches: bool
    backend: str

    @property
    def case(self) -> str:
        """The estimation's label without its back end: the same on both."""
        return f"C_D x{self.cd_scale:g}, {self.fit}{', GNSS glitches' if self.glitches else ''}"

    def __str__(self) -> str:
        return f"{self.case} on {self.backend}"


def _plant_system(system, scale: float):
    return dataclasses.replace(system, drogue=dataclasses.replace(
        system.drogue, drag_coefficient=scale * system.drogue.drag_coefficient))


def circle_start(plant: gt.Plant):
    """The plant on the still-air steady orbit that puts its drogue on the paper's circle (r = 100 m,
    100 m up, 12 m/s), and the mothership's circle kinematics t -> (p, v, a), NED."""
    orbit = gt.design_steady_orbit(plant.system, plant.model, 100.0, 100.0, 12.0)
    radius, altitude, rate = orbit.mothership_radius, orbit.mothership_altitude, orbit.rate

    def kinematics(t: float):
        theta = rate * t
        c, s = np.cos(theta), np.sin(theta)
        return (np.array([radius * c, radius * s, -altitude]), radius * rate * np.array([-s, c, 0.0]),
                -radius * rate ** 2 * np.array([c, s, 0.0]))

    p, v, a = kinematics(0.0)
    return plant.start(0.0, p, v, a, orbit.cable), kinematics


def fly_readings(plant: gt.Plant, sensors: Sensors, duration: float, step: float = STEP):
    """Fly the mothership on its circle for ``duration`` s (commanded a_m, open loop); the readings
    at every step and the true states."""
    state, kinematics = circle_start(plant)
    readings, states = [], []
    for k in range(int(round(duration / step)) + 1):
        readings.append(sensors.step(state))
        states.append(state)
        if k < int(round(duration / step)):
            state, _ = plant.step(state, kinematics(state.time)[2], kinematics(state.time + step)[2], step)
    return readings, states


def estimate_flight(readings, system, settings: EstimatorSettings, prior: Prior, truth: dict,
                    local_wind=None) -> pd.DataFrame:
    """Run the estimator over ``readings``; one row per step, estimates beside ``truth``
    (``drogue_cd``, ``wind`` (3,): the mean wind) and, if ``local_wind`` (the true wind at the
    mothership at each reading, (K, 3)) is given, beside its mean over the estimator's window: what
    a window-long constant wind can at best be in turbulence."""
    rows = []
    with estimator_for(system, settings=settings, prior=prior) as estimator:
        for k, r in enumerate(readings):
            e = estimator.step(r)
            if local_wind is not None:
                window = np.asarray(local_wind)[max(0, k - settings.window_steps):k + 1].mean(axis=0)
                rows_extra = {"window_wind_error_m_s": float(np.linalg.norm(e.wind - window))}
            else:
                rows_extra = {}
            rows.append({"time_s": e.time, "wind_n_m_s": e.wind[0], "wind_e_m_s": e.wind[1],
                         "wind_d_m_s": e.wind[2], "drogue_cd": e.drogue_cd, "drogue_cl": e.drogue_cl,
                         "cable_drag_factor": e.cable_drag_factor, "true_drogue_cd": truth["drogue_cd"],
                         "wind_error_m_s": float(np.linalg.norm(e.wind - np.asarray(truth["wind"]))),
                         "cd_error_pct": 100 * (e.drogue_cd / truth["drogue_cd"] - 1),
                         "solve_time_s": e.solve_time_s, "iterations": e.iterations, "ready": e.ready,
                         "fallback": e.fallback, "status": e.status, **rows_extra})
    return pd.DataFrame(rows)


def settled_within(frame: pd.DataFrame, column: str, tolerance: float) -> float:
    """The first time from which ``|column| <= tolerance`` at every later step, s (NaN: never)."""
    ok = (frame[column].abs() <= tolerance).to_numpy() & frame["ready"].to_numpy()
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return float(frame["time_s"].iloc[0])
    return float(frame["time_s"].iloc[bad[-1] + 1]) if bad[-1] + 1 < len(frame) else np.nan


def case_row(estimation: Estimation, frame: pd.DataFrame, settle: float) -> dict:
    late = frame[(frame["time_s"] >= settle) & frame["ready"]]
    solved = frame[frame["ready"] & ~frame["fallback"]]
    return {"case": estimation.case, "backend": estimation.backend, "cd_scale": estimation.cd_scale,
            "fit": estimation.fit, "glitches": estimation.glitches,
            "cd_settled_s": settled_within(frame, "cd_error_pct", 100 * CD_TOLERANCE),
            "wind_settled_s": settled_within(frame, "wind_error_m_s", WIND_TOLERANCE),
            "cd_rms_error_pct": float(np.sqrt((late["cd_error_pct"] ** 2).mean())) if len(late) else np.nan,
            "wind_rms_error_m_s": float(np.sqrt((late["wind_error_m_s"] ** 2).mean())) if len(late) else np.nan,
            "final_cd_error_pct": float(frame["cd_error_pct"].iloc[-1]),
            "final_wind_error_m_s": float(frame["wind_error_m_s"].iloc[-1]),
            "window_wind_rms_error_m_s": float(np.sqrt((late["window_wind_error_m_s"] ** 2).mean()))
            if len(late) and "window_wind_error_m_s" in late else np.nan,
            "solve_median_s": float(solved["solve_time_s"].median()) if len(solved) else np.nan,
            "solve_max_s": float(solved["solve_time_s"].max()) if len(solved) else np.nan,
            "iterations_median": float(solved["iterations"].median()) if len(solved) else np.nan,
            "fallbacks": int(frame["fallback"].sum())}


def plot_estimates(flights: dict, title: str = ""):
    """Estimates against truth over time: C_D error (%) and wind error (m/s), one line per flight.

    Parameters
    ----------
    flights : dict
        :class:`Estimation` -> the table of :func:`estimate_flight`.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, (ax_cd, ax_w) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for estimation, frame in flights.items():
        ready = frame[frame["ready"]]
        style = "--" if estimation.backend == "casadi" else "-"  # the compiled estimator dashed beside GEKKO's
        ax_cd.plot(ready["time_s"], ready["cd_error_pct"], style, label=str(estimation))
        ax_w.plot(ready["time_s"], ready["wind_error_m_s"], style, label=str(estimation))
    for ax, tol, label in ((ax_cd, 100 * CD_TOLERANCE, "C_D error (%)"), (ax_w, WIND_TOLERANCE, "wind error (m/s)")):
        ax.axhline(tol, color="k", lw=0.8, ls="--")
        if ax is ax_cd:
            ax.axhline(-tol, color="k", lw=0.8, ls="--")
        ax.axvline(SETTLE, color="grey", lw=0.8, ls=":")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    ax_w.set_xlabel("time (s)")
    ax_cd.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def claims(table: pd.DataFrame) -> list[str]:
    """The issue's targets, each checked against the measured table."""
    lines = []
    for row in table[~table["glitches"]].itertuples():
        lines.append(gt.study.claim(f"{row.case} on {row.backend}: C_D within {100 * CD_TOLERANCE:g} % and wind "
                              f"within {WIND_TOLERANCE:g} m/s of truth within {SETTLE:g} s",
                              bool(row.cd_settled_s <= SETTLE and row.wind_settled_s <= SETTLE),
                              f"C_D from {row.cd_settled_s:g} s, wind from {row.wind_settled_s:g} s"))
    for scale, backend in sorted(set(zip(table["cd_scale"], table["backend"]))):
        mine = table[(table["cd_scale"] == scale) & (table["backend"] == backend)]

        def degradation(fit: str) -> tuple[float, float]:
            clean, dirty = (mine[(mine["fit"] == fit) & (mine["glitches"] == g)].iloc[0] for g in (False, True))
            return (dirty.cd_rms_error_pct - clean.cd_rms_error_pct,
                    dirty.wind_rms_error_m_s - clean.wind_rms_error_m_s)
        l1, l2 = degradation("L1 dead-band"), degradation("L2")
        for i, what in enumerate(("C_D RMS error (%)", "wind RMS error (m/s)")):
            # not measured (an estimator with no solution after the settling time) does not hold
            ok = bool(np.isfinite(l1[i]) and np.isfinite(l2[i])
                      and (l1[i] < 0.5 * l2[i] if l2[i] > 0 else l1[i] <= 0))
            lines.append(gt.study.claim(f"C_D x{scale:g} on {backend}, GNSS glitches: the L1 estimate's {what} "
                                        f"degrades by less than half the L2 one's", ok,
                                        f"L1 +{l1[i]:.3g}, L2 +{l2[i]:.3g}"))
    return lines


def failures_and_findings(table: pd.DataFrame) -> tuple[list[str], list[str]]:
    """Part (a)'s failures — a fallback of the estimator the closed loop flies (the L1 dead-band fit
    on :data:`LOOP_BACKEND`) — and its findings, the other estimators' fallbacks, which the table
    counts: GEKKO's solves overrun their wall-time budget on a loaded machine (at two jobs on the
    2-core VM most of them did), and the squared-error fit's do not always converge."""
    failures, findings = [], []
    for row in table[table["fallbacks"] > 0].itertuples():
        line = f"{row.case} on {row.backend}: {row.fallbacks} fallback(s)"
        flown = row.backend == LOOP_BACKEND and row.fit == "L1 dead-band"
        (failures if flown else findings).append(line)
    return failures, findings


def backends_apart(flights: dict) -> pd.DataFrame:
    """Per estimation, how far the CasADi estimates are from GEKKO's at the steps both solved."""
    rows = []
    for estimation, gekko in flights.items():
        other = flights.get(dataclasses.replace(estimation, backend="casadi"))
        if estimation.backend != "gekko" or other is None:
            continue
        both = gekko["ready"] & ~gekko["fallback"] & other["ready"] & ~other["fallback"]
        cd = 100 * (other["drogue_cd"] / gekko["drogue_cd"] - 1).abs()[both]
        wind = np.linalg.norm(other[["wind_n_m_s", "wind_e_m_s", "wind_d_m_s"]].to_numpy()
                              - gekko[["wind_n_m_s", "wind_e_m_s", "wind_d_m_s"]].to_numpy(), axis=1)[both]
        solved = [f[f["ready"] & ~f["fallback"]]["solve_time_s"].median() for f in (gekko, other)]
        rows.append({"case": estimation.case, "steps_both_solved": int(both.sum()),
                     "cd_apart_median_pct": float(cd.median()) if both.any() else np.nan,
                     "cd_apart_max_pct": float(cd.max()) if both.any() else np.nan,
                     "wind_apart_median_m_s": float(np.median(wind)) if both.any() else np.nan,
                     "wind_apart_max_m_s": float(wind.max()) if both.any() else np.nan,
                     "solve_median_ratio_gekko_over_casadi": solved[0] / solved[1]})
    return pd.DataFrame(rows)


def fly_with_and_without(problem: gt.TrackingProblem, start, intensity, seed: int, window: int) -> list[dict]:
    """Part (b): one plant (5 links, the study's C_D × 1.3, ``intensity``, ``seed``) flown twice from
    ``start`` by the closed-loop study's controller: told the measured state and the low-passed
    air-data wind, and told the MHE's estimate from noisy sensors; one summary row each."""
    from gekko_tow.studies.closed_loop import PLANT_LINKS, SETTINGS, TUNING

    settings = dataclasses.replace(SETTINGS, horizon=min(SETTINGS.horizon, problem.duration))
    altitude = float(-gt.sample(problem.path, [0.0])[2, 0])
    truth = _plant_system(problem.system, CD_SCALES[0])
    plant = gt.Plant.in_turbulence(truth, problem.wind, intensity, seed=seed, links=PLANT_LINKS, altitude=altitude)
    rows = []
    for told in ("air-data wind", "MHE"):
        began = time.process_time()
        if told == "MHE":
            with MovingHorizonEstimator(problem, EstimatorSettings(step=problem.step, window_steps=window,
                                                                   backend=LOOP_BACKEND),
                                        Prior(wind=problem.wind)) as mhe:  # the controller adapts to its C_D
                flight = gt.fly_closed_loop(problem, plant, tuning=TUNING, settings=dataclasses.replace(
                                            settings, adapt=True), start=start,
                                            sensors=Sensors(plant, SensorSettings(seed=seed)), estimator=mhe)
        else:
            flight = gt.fly_closed_loop(problem, plant, tuning=TUNING, settings=settings, start=start)
        row = {"turbulence": intensity or "calm", "seed": seed, "told": told, **{
            k: flight.summary()[k] for k in ("rms_error_m", "max_error_m", "worst_excursion_pct",
                                             "real_time_factor_median", "fallbacks")}}
        if "estimate_drogue_cd" in flight.steps:
            row.update(estimator_errors(flight, truth.drogue.drag_coefficient, problem.wind))
        row["cpu_s"] = time.process_time() - began  # this process's: the controller; APM's runs are children
        rows.append(row)
        print(f"[(b) {row['turbulence']} seed {seed}, {told}] RMS error {row['rms_error_m']:.2f} m"
              + (f", final C_D error {row['final_cd_error_pct']:+.1f} %, wind error {row['final_wind_error_m_s']:.2f}"
                 f" m/s, fallbacks {row['estimator_fallbacks']}" if told == "MHE" else ""), flush=True)
    return rows


def _estimate(job) -> tuple:
    """One part (a) estimation: (its :class:`Estimation`, its per-step frame, wall time s)."""
    estimation, readings, model_system, settings, truth, local = job
    began = time.perf_counter()
    frame = estimate_flight(readings, model_system, settings, Prior(), truth, local)
    return estimation, frame, time.perf_counter() - began


def _fly_both(job) -> list[dict]:
    """One part (b) plant flown with and without the estimator (:func:`fly_with_and_without`)."""
    return fly_with_and_without(*job)


def closed_loop_part(quick: bool, jobs: int = 1) -> pd.DataFrame:
    """Part (b) over calm, light and moderate turbulence, :data:`LOOP_SEEDS` seeds each, one lap of
    the closed-loop study's orbit (``quick``: light, one seed, a 20 s flight, a 4-step window)."""
    from gekko_tow.studies.closed_loop import ORBIT, _laps_duration
    from gekko_tow.studies.closed_loop import STEP as LOOP_STEP
    from gekko_tow.studies.closed_loop import WIND as LOOP_WIND

    system = gt.load_system("flight_test")
    duration = QUICK_LOOP_DURATION if quick else _laps_duration(ORBIT, LOOP_LAPS)
    problem = gt.TrackingProblem(system, ORBIT, LOOP_WIND, duration, LOOP_STEP)
    calm = gt.Plant.in_turbulence(system, problem.wind, None, links=5)
    start = gt.flight_start(problem, calm, 30.0, initial="given")
    flights = [(problem, start, intensity, seed, 4 if quick else LOOP_WINDOW)
               for intensity in (("light",) if quick else LOOP_INTENSITIES)
               for seed in range(1 if quick else LOOP_SEEDS)]
    return pd.DataFrame([row for rows in gt.study.each(_fly_both, flights, jobs) for row in rows])


def run(out_dir="results/estimation", *, quick: bool = False, jobs: int = 1) -> gt.study.StudyResult:
    """Fly every case and estimator; write the table, the per-step estimates and the figures.

    ``quick``: C_D × 1.3 only, a 40 s flight and a 6-step window; part (b) one light-turbulence flight
    of 20 s each way, a 4-step window.  ``jobs``: estimations and flights at a time (each its own
    GEKKO estimator; a step's time budget is wall time, so more jobs than cores make more fallbacks).
    """
    system = gt.load_system("flight_test")
    model_system = system.with_links(2)
    duration = QUICK_DURATION if quick else DURATION
    scales = CD_SCALES[:1] if quick else CD_SCALES
    settle = min(SETTLE, duration)
    flights, rows, estimations = {}, [], []
    for scale in scales:
        plant = gt.Plant.in_turbulence(_plant_system(system, scale), WIND, "light", seed=0)
        truth = {"drogue_cd": scale * system.drogue.drag_coefficient, "wind": WIND}
        for glitches in (False, True):
            sensors = Sensors(plant, OUTLIERS if glitches else dataclasses.replace(OUTLIERS, outlier_probability=0.0))
            began = time.perf_counter()
            readings, states = fly_readings(plant, sensors, duration)
            local = [plant.wind_at(x.mothership_position, x.time) for x in states]
            print(f"[C_D x{scale:g}{' glitches' if glitches else ''}] flown in {time.perf_counter() - began:.0f} s, "
                  f"{sum(bool(r.glitched) for r in readings)} glitched readings", flush=True)
            for fit, settings in ESTIMATORS.items():
                for backend in BACKENDS:
                    chosen = dataclasses.replace(settings, backend=backend,
                                                 **({"window_steps": QUICK_WINDOW} if quick else {}))
                    estimations.append((Estimation(scale, fit, glitches, backend), readings, model_system, chosen,
                                        truth, local))

    def estimated(item) -> None:
        estimation, frame, wall = item
        print(f"[{estimation}] final C_D error {frame['cd_error_pct'].iloc[-1]:.1f} %, wind error "
              f"{frame['wind_error_m_s'].iloc[-1]:.2f} m/s, solve median "
              f"{case_row(estimation, frame, settle)['solve_median_s']:.2f} s ({wall:.0f} s)", flush=True)

    for estimation, frame, _ in gt.study.each(_estimate, estimations, jobs, estimated):
        flights[estimation] = frame
        rows.append(case_row(estimation, frame, settle))
    table = pd.DataFrame(rows)
    lines = claims(table)
    apart = backends_apart(flights)
    loop = closed_loop_part(quick, jobs)
    failures, findings = failures_and_findings(table)
    with gt.study.staged_output(out_dir) as scratch:
        table.to_csv(scratch / "estimation_table.csv", index=False)
        loop.to_csv(scratch / "estimation_closed_loop.csv", index=False)
        apart.to_csv(scratch / "estimation_backends.csv", index=False)
        pd.concat([f.assign(case=e.case, backend=e.backend) for e, f in flights.items()]).to_csv(
            scratch / "estimation_steps.csv", index=False)
        figures = []
        for scale in scales:
            shown = {e: f for e, f in flights.items() if e.cd_scale == scale}
            fig = plot_estimates(shown, f"Plant C_D × {scale:g}, wind {WIND} m/s unknown, light turbulence")
            name = f"estimation_cd_x{scale:g}.png".replace(".", "_", 1)
            fig.savefig(scratch / name, dpi=110)
            figures.append(name)
        notes = [f"Plant: 5-link cable, pushing spring, light Dryden turbulence (seed 0), mean wind {WIND} m/s; "
                 f"mothership on a ground circle (commanded a_m).  Estimator: GEKKO IMODE 5 and the same problem "
                 f"compiled by CasADi, 2 links, window "
                 f"{(QUICK_WINDOW if quick else EstimatorSettings().window_steps) * STEP:g} s, prior calm wind and the "
                 f"nominal C_D.  Glitches: p = {OUTLIERS.outlier_probability:g} per receiver and reading, "
                 f"{OUTLIERS.outlier_size:g} m.  RMS errors from {settle:g} s; solve times are wall times on this "
                 f"(shared) machine.", ""]
        loop_note = ("Part (b): the closed-loop study's orbit and controller (CasADi), plant C_D x"
                     f"{CD_SCALES[0]:g}; 'MHE': told the estimator's ({LOOP_BACKEND}) state and wind from noisy "
                     f"sensors (window {4 if quick else LOOP_WINDOW} steps), 'air-data wind': the measured state and "
                     "the low-passed air-data wind.  Real-time factors are wall times on this (shared) machine.")
        apart_note = ("Each estimation's CasADi estimates against GEKKO's, at the steps both back ends solved "
                      "(C_D in % of GEKKO's, the wind as the norm of the difference), and the ratio of their median "
                      "solve times in this run.")
        shown = table.drop(columns=["cd_scale", "fit", "glitches"])  # the case's label says them
        text = "\n".join([f"# {TITLE}", "", gt.study.markdown_table(shown), "", *notes,
                          "## The two back ends", "", gt.study.markdown_table(apart), "", apart_note, "",
                          "## Targets", "", *lines, "",
                          "## (b) The closed loop with and without the estimator", "",
                          gt.study.markdown_table(loop), "", loop_note, "",
                          "## Figures", "", *[f"![{n}]({n})" for n in figures], ""])
        (scratch / "estimation_table.md").write_text(text, encoding="utf-8")
    return gt.study.StudyResult("estimation", table, text, figures, not failures, failures, findings)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/estimation")
    parser.add_argument("--quick", action="store_true", help="one C_D offset, a 40 s flight, a 12 s window")
    parser.add_argument("--jobs", type=int, default=1, help="estimations and flights at a time (default: 1)")
    args = parser.parse_args(argv)
    result = run(args.out, quick=args.quick, jobs=args.jobs)
    print(result.markdown)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(gt.study.run_script(main))
