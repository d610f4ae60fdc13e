"""The ``gekko-tow`` command: reproduce the paper, solve a scenario, simulate a loiter, run a sweep.

Exit codes: 0 success; 1 a solve, limits check or study failed; 2 bad usage or input (one line
on stderr, no traceback unless ``--verbose``); 130 interrupted (SIGINT, Ctrl-C); 143 terminated
(SIGTERM).  Both signals unwind the same way — ``apm`` children killed, GEKKO run folders and
staged output removed — and once one has arrived further ones are ignored, so the cleanup runs
to its end.  Every command writes into a
scratch directory beside its output directory and moves the files in only when complete, so a
failure or Ctrl-C never leaves half-written results — except ``sweep``, whose table grows a
row per finished case on purpose, so that an interrupted sweep resumes.
"""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime
import importlib
import importlib.metadata
import importlib.util
import logging
import os
import pkgutil
import re
import shutil
import signal
import sys
import tempfile
import time
import traceback
from pathlib import Path
from types import ModuleType
from typing import Iterator

import pandas as pd

from ..checks import BACKOFF, CONNECT_TIMEOUT, DRAG, JOBS, OFFSET_TIME, PLANT_DRAG_SCALE, PLANT_LINKS, TAU, WIND
from ..errors import (
    LimitsViolated,
    ModelError,
    PoorLocalOptimum,
    ScenarioError,
    ScenarioValueError,
    SimulationError,
    SolveError,
    Terminated,
    statement,
)
from ..optimisation.backends import BACKENDS
from ..optimisation.closed_loop import CONTROLLER_TUNING, WIND_MODES, ClosedLoopSettings
from ..optimisation.problem import MPCTuning
from ..optimisation.report import OPTIMISATION_LOG
from ..optimisation.robust import robust_solve
from ..optimisation.trajectory import solve_trajectory, solver_log
from ..reporting.cache import ResultCache, default_cache_dir
from ..reporting.jobs import default_workers, shared_engine
from ..reporting.markdown import markdown_table, staged_output
from ..reporting.study import StudyResult, StudyRun, duration, interrupts, running_study
from ..reporting.summary import summarize
from ..simulation.orbit import orbit_metrics
from ..simulation.replay import BAND_TOLERANCE, DRIFT_LIMIT_M
from .scenario import SimulationScenario, TrackingScenario, available_scenarios, load_scenario

FAILED_TAG = "_FAILED"  # in the file names of a failed solve or a trajectory that breaks its limits
PAPER = ("Sun, Hedengren & Beard, \"Optimal Trajectory Generation using Model Predictive Control "
         "for Aerially Towed Cable Systems\"")


_DEFAULT_OUT = "results"
ESTIMATORS = ("none", "mhe")  # fly --estimator


class _InputError(Exception):
    """A command-line input the parser cannot check by itself (e.g. an unknown study name)."""


class _Parser(argparse.ArgumentParser):
    """Reports a usage error in one line, with a pointer to --help, and exit code 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    return JOBS.check("--jobs", value, lambda _, value, problem, unit="": argparse.ArgumentTypeError(
        f"{value!r} {problem}"))


def _output_dir(text: str, default: bool = False, option: str = "--out") -> Path:
    """``--out`` as a Path, once it is known that the command can stage files beside it and move them in.

    Checked before any work and creating nothing: it must not be empty, must be a directory if it
    exists, must not lie under a file, and the folder that will hold it (or its nearest existing
    ancestor) must take a new folder of the staging name (a probe, removed at once) — which also
    catches read-only and over-long names.
    """
    fail = lambda problem: _InputError(statement(option, text, problem + (" (the default)" if default else "")))
    out = Path(text)
    if not text.strip():
        raise fail("is empty: give a directory")
    try:
        if out.exists() or out.is_symlink():
            if not out.is_dir():
                raise fail("exists and is not a directory")
            folders = [out, out.parent]  # files are moved into it; the staging folder goes beside it
        else:
            folder = next(p for p in out.parents if p.exists() or p.is_symlink())
            if not folder.is_dir():
                raise fail(f"lies under {str(folder)!r}, which is not a directory")
            folders = [folder]
            longest = os.pathconf(folder, "PC_NAME_MAX") - len(".-12345678")  # the staging folder's name
            if any(len(os.fsencode(part)) > longest for part in out.relative_to(folder).parts):
                raise fail(f"has a name longer than {longest} bytes")
        for folder in folders:
            os.rmdir(tempfile.mkdtemp(prefix=f".{out.name or 'out'}-", dir=folder))
    except OSError as err:
        raise fail(f"cannot be written: {err.strerror or err}") from None
    except ValueError as err:  # a NUL in the path
        raise fail(f"is not a usable path: {err}") from None
    return out


def _parser() -> _Parser:
    parser = _Parser(prog="gekko-tow", description=f"Reproduce {PAPER}, solve trajectory-"
                     "generation scenarios and simulate towed-cable flights.",
                     epilog="Run 'gekko-tow COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    verbose = _Parser(add_help=False)
    verbose.add_argument("--verbose", action="store_true", help="show tracebacks of errors")
    backends = argparse.ArgumentParser(add_help=False)
    backends.add_argument("--backend", choices=BACKENDS,
                          help="the optimisation back end: gekko (APM, the reference) or casadi (the same "
                               "problem compiled, faster) (default: the scenario's [tuning] backend, gekko)")
    shipped = ", ".join(available_scenarios()) or "none"

    reproduce = commands.add_parser(
        "reproduce", parents=[verbose], help="run the paper's studies and write report.md",
        description="Run the paper's studies; write each one's outputs into a subfolder of DIR "
                    "and report.md, which sets our tables and figures beside the paper's and says "
                    "which of its claims hold.  Exit code 0 only if every case succeeded.")
    reproduce.add_argument("--out", metavar="DIR", default=_DEFAULT_OUT,
                           help="output directory (default: %(default)s)")
    reproduce.add_argument("--only", metavar="LIST",
                           help="comma-separated studies, e.g. sec3,sec5a (default: all available)")
    reproduce.add_argument("--jobs", metavar="N", type=_jobs, default=default_workers(),
                           help="solver processes at a time (default: this machine's cores, %(default)s)")
    reproduce.add_argument("--quick", action="store_true",
                           help="fewer cases and looser tolerances: a smoke test, not for conclusions")
    reproduce.add_argument("--cache", metavar="DIR", default=None,
                           help="where solved cases are kept and re-used while nothing that defines them "
                                "changes (problem, tuning, study, gekko_tow's version and code) "
                                f"(default: {default_cache_dir()})")
    reproduce.add_argument("--fresh", action="store_true",
                           help="solve every case again, ignoring the cache (the new results are kept in it)")
    reproduce.set_defaults(run=_reproduce)

    solve = commands.add_parser(
        "solve", parents=[verbose, backends], help="solve one trajectory-generation scenario",
        description="Optimise the mothership trajectory of a scenario, replay it through the "
                    "integrator and write the trajectory, the replay, a summary and figures.  "
                    f"Exit code 1 if the solve fails or the trajectory breaks its limits (a CV "
                    f"more than {100 * BAND_TOLERANCE:g} % of its band outside it, at the time "
                    f"points or in the replay; the mothership or the cable below ground; replay "
                    f"drift over {DRIFT_LIMIT_M:g} m, on every lap of a periodic scenario "
                    f"(initial.mode = 'periodic'), whose laps must also repeat within it): the "
                    f"solver log and a summary (and a limit-breaking trajectory's files) are then "
                    f"written for diagnosis only, as <scenario>{FAILED_TAG}_*.",
        epilog=f"Shipped scenarios (give the name instead of a path): {shipped}")
    solve.add_argument("scenario", metavar="SCENARIO", help="a .toml path or a shipped scenario name")
    solve.add_argument("--out", metavar="DIR", help=f"output directory (default: {_DEFAULT_OUT}/<scenario>)")
    solve.add_argument("--keep-folder", action="store_true",
                       help="keep GEKKO's run folder (model and solver files) for inspection")
    solve.set_defaults(run=_solve)

    simulate = commands.add_parser(
        "simulate", parents=[verbose], help="simulate one prescribed-mothership scenario",
        description="Simulate the cable and drogue behind a prescribed mothership and write the "
                    "trajectory, the orbit metrics and figures.",
        epilog=f"Shipped scenarios (give the name instead of a path): {shipped}")
    simulate.add_argument("scenario", metavar="SCENARIO", help="a .toml path or a shipped scenario name")
    simulate.add_argument("--out", metavar="DIR", help=f"output directory (default: {_DEFAULT_OUT}/<scenario>)")
    simulate.set_defaults(run=_simulate)

    sweep = commands.add_parser(
        "sweep", parents=[verbose, backends], help="solve a base scenario over a grid of key values (dask)",
        description="Solve and replay a base scenario for every case of a sweep file (a grid or a list "
                    "of scenario-key values) on dask.distributed, appending one row per finished case "
                    "to DIR/table.csv; run it again to resume, skipping finished cases.  Draws "
                    "DIR/map.png over two axes.  Exit code 1 if a case hit an engine error.")
    sweep.add_argument("sweep_file", metavar="SWEEP", help="the sweep's .toml file")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing dask scheduler, e.g. tcp://10.0.0.5:8786 (default: a local cluster)")
    sweep.add_argument("--workers", metavar="N", type=_jobs,
                       help="local-cluster worker processes, one thread each (default: one per core)")
    sweep.add_argument("--connect-timeout", metavar="S", type=_number_in(CONNECT_TIMEOUT), default=None,
                       help="seconds to wait for --scheduler to answer (default: 5)")
    sweep.add_argument("--out", metavar="DIR", help=f"output directory (default: {_DEFAULT_OUT}/sweeps/<sweep>)")
    sweep.set_defaults(run=_sweep)

    fly = commands.add_parser(
        "fly", parents=[verbose, backends], help="fly a scenario under receding-horizon MPC through turbulence",
        description="Fly a trajectory-generation scenario through the plant (the integrator's cable with "
                    "more links and the pushing spring, Dryden turbulence at every joint) under "
                    "receding-horizon MPC, re-solved every control step; by default also fly the "
                    "open-loop trajectory through the same gusts.  Writes both flights (0.1 s grid), "
                    "the per-step table, every limit's excursions, a summary and figures, and states "
                    "every excursion (worst, when, where, time outside).  The flights start as the "
                    "scenario's [initial] says (mode 'given' or 'free', with its lead_in).  Exit code "
                    "0 when the closed loop flew the whole duration, the plant stayed physical and no "
                    "hard limit was broken (the cable's tension band, the ground); 1 when not (the "
                    "flight so far is written); with --strict also 1 when any limit is left by more "
                    f"than {100 * BAND_TOLERANCE:g} % of its band.",
        epilog=f"Shipped scenarios (give the name instead of a path): {shipped}")
    fly.add_argument("scenario", metavar="SCENARIO", help="a .toml path or a shipped scenario name")
    fly.add_argument("--turbulence", choices=("none", "light", "moderate", "severe"), default="moderate",
                     help="Dryden intensity, MIL-F-8785C (default: %(default)s)")
    fly.add_argument("--seed", metavar="N", type=_seed, default=0, help="turbulence seed (default: %(default)s)")
    fly.add_argument("--plant-links", metavar="N", type=_plant_links, default=5,
                     help="links of the plant's cable (default: %(default)s)")
    fly.add_argument("--duration", metavar="S", type=_seconds,
                     help="seconds to fly (default: the scenario's horizon)")
    fly.add_argument("--horizon", metavar="S", type=_seconds, default=30.0,
                     help="the controller's prediction horizon, s (default: %(default)s)")
    fly.add_argument("--wind", choices=WIND_MODES, default=ClosedLoopSettings().wind,
                     help="the controller's wind: the scenario's mean wind, the mothership's air-data "
                          f"estimate low-passed over {ClosedLoopSettings().wind_filter:g} s, that and the "
                          "drogue's (air_data), or the plant's true wind (a bound, not a measurement) "
                          "(default: %(default)s)")
    fly.add_argument("--estimator", choices=ESTIMATORS, default="none",
                     help="none: the controller is told the measured state and the wind --wind chooses; "
                          "mhe: the moving-horizon estimator (default: %(default)s)")
    fly.add_argument("--plant-drogue-cd-scale", metavar="X", type=_number_in(PLANT_DRAG_SCALE), default=1.0,
                     help="the plant's drogue drag coefficient is the model's times X, the controller not "
                          f"told ({PLANT_DRAG_SCALE.allowed()}; default: %(default)s)")
    fly.add_argument("--plant-wind", metavar="N,E,D", type=_wind_offset, default=(0.0, 0.0, 0.0),
                     help="a constant wind added to the plant's (m/s, north, east, down), the controller "
                          "not told (default: 0,0,0)")
    fly.add_argument("--strict", action="store_true",
                     help=f"exit code 1 also when any limit is left by more than {100 * BAND_TOLERANCE:g} %% "
                          "of its band (by default only a hard limit: tension, the ground)")
    fly.add_argument("--tau", metavar="S", type=_tau, default=CONTROLLER_TUNING.tau,
                     help="a CV measured outside its band is led back onto it from the measured value "
                          "(TR_INIT=2, TR_OPEN=0) with this time constant, s; 0: the full band from each "
                          "t_k (TR_INIT=0) (default: %(default)s)")
    fly.add_argument("--backoff", metavar="K", type=_number_in(BACKOFF), default=ClosedLoopSettings.backoff,
                     help="the controller plans against every band tightened at each end by K times the "
                          "spread the turbulence gives that variable (0: the true bands) (default: %(default)s)")
    fly.add_argument("--offset-time", metavar="S", type=_offset_time, default=ClosedLoopSettings.offset_time,
                     help="offset-free tracking: the drogue's bias in the path's frame (the measured drogue "
                          "against the model's prediction) is low-passed with this time constant, s, and the "
                          "controller aims its model's drogue that much the other way "
                          f"({OFFSET_TIME.allowed()}, at least two control steps); 0: none "
                          f"(default: {ClosedLoopSettings.offset_time or 0:g})")
    fly.add_argument("--no-open-loop", action="store_true",
                     help="do not fly the open-loop comparison (a scenario with a given initial state then "
                          "skips its solve; a free one still solves it: its state at t = 0 is the start)")
    fly.add_argument("--out", metavar="DIR", help=f"output directory (default: {_DEFAULT_OUT}/<scenario>_fly)")
    fly.set_defaults(run=_fly)

    export = commands.add_parser(
        "export", parents=[verbose], help="export a saved result's mothership path for an autopilot",
        description="Write a saved result's mothership path as time-stamped position, velocity and "
                    "acceleration setpoints in local NED and WGS-84 (setpoints.csv, described in "
                    "setpoints.json) and as a MAVLink plain-text mission (mission.waypoints, QGC WPL 110). "
                    "The setpoints are read back, flown through the integrator and the drogue compared with "
                    f"the result's: exit code 1, nothing written, if it drifts more than {DRIFT_LIMIT_M:g} m.")
    export.add_argument("result_dir", metavar="RESULT_DIR", help="a saved result (TrajectoryResult.save's folder)")
    export.add_argument("--home", metavar="LAT,LON,ALT", required=True,
                        help="the origin of the result's NED frame: latitude and longitude (degrees, WGS-84) "
                             "and height above the WGS-84 ellipsoid (m); a negative latitude needs '=': "
                             "--home=-33.9,151.2,50")
    export.add_argument("--rate", metavar="HZ", type=_number, default=10.0,
                        help="setpoints per second (default: %(default)g)")
    export.add_argument("--waypoint-spacing", metavar="M", type=_number, default=None,
                        help="ground distance between the mission's waypoints, m (default: one at every time "
                             "point of the solve grid)")
    export.add_argument("--out", metavar="DIR", help="output directory (default: RESULT_DIR/autopilot)")
    export.set_defaults(run=_export)

    animate = commands.add_parser(
        "animate", parents=[verbose], help="animate a solved or flown result: GIF (MP4 where ffmpeg exists), 3-D HTML",
        description="Draw the mothership, the cable's joints, the drogue, the desired path and the wind (with the "
                    "gusts of a flight) over a saved result: RESULT_DIR is the output folder of 'gekko-tow solve' or "
                    "'gekko-tow fly', or a folder TrajectoryResult.save or FlightResult.save wrote.  Writes, per "
                    "result (both flights of a fly folder), <name>_animation.gif (Pillow), <name>_animation.mp4 "
                    "where ffmpeg is on the PATH, and <name>_3d.html, an interactive 3-D view in one self-contained "
                    "file (Plotly; opens offline).")
    animate.add_argument("result_dir", metavar="RESULT_DIR",
                         help="the output folder of solve or fly, or a saved result or flight")
    animate.add_argument("--out", metavar="DIR", help="output directory (default: RESULT_DIR)")
    animate.set_defaults(run=_animate)
    return parser


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def _plant_links(text: str) -> int:
    value = _seed(text)
    if not PLANT_LINKS.low <= value <= PLANT_LINKS.high:
        raise argparse.ArgumentTypeError(f"{text!r} must be in [{PLANT_LINKS.low}, {PLANT_LINKS.high}]")
    return value


def _number_in(rule):
    """An argparse type: a number within ``rule`` (a range of :mod:`gekko_tow.checks`), refused in one line."""
    def parse(text: str) -> float:
        value = _number(text)
        if not rule.contains(value):
            raise argparse.ArgumentTypeError(f"{text!r} must be {rule.allowed()}")
        return value

    return parse


def _wind_offset(text: str) -> tuple:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not three numbers N,E,D (m/s)")
    return WIND.check("", [_number(part) for part in parts], lambda _, value, problem, unit="":
                      argparse.ArgumentTypeError(f"{text!r} {problem}"))


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def _seconds(text: str) -> float:
    value = _number(text)
    if not (value > 0 and value < 1e6):
        raise argparse.ArgumentTypeError(f"{text!r} must be in (0, 1e6) s")
    return value


def _tau(text: str) -> float:
    """0 (the full band from t_k) or a CV TAU in the range MPCTuning accepts."""
    value = _number(text)
    if not (value == 0 or TAU.contains(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be 0 or {TAU.allowed()}")
    return value


def _offset_time(text: str) -> float | None:
    """0 (no offset-free tracking: None) or a T_d in the range ClosedLoopSettings accepts."""
    value = _number(text)
    if not (value == 0 or OFFSET_TIME.contains(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be 0 or {OFFSET_TIME.allowed()}, and at least two "
                                         f"control steps")
    return None if value == 0 else value


@contextlib.contextmanager
def _progress_log() -> Iterator[None]:
    """Show the library's progress messages (e.g. each simulated lap) on stdout meanwhile."""
    logger = logging.getLogger("gekko_tow")
    handler = logging.StreamHandler(sys.stdout)
    handler.setFormatter(logging.Formatter("  %(message)s"))
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


def available_studies() -> dict[str, str]:
    """Study name → module, for every study module shipped: ``sec<section>_<topic>`` by its
    section (``sec3``, ``sec5a`` …), in section order, then any other (``paper_readings`` …) by
    its module name."""
    package = importlib.import_module("gekko_tow.studies")
    sections, others = {}, {}
    for info in pkgutil.iter_modules(package.__path__):
        match = re.fullmatch(r"(sec\d+[a-z]?)_\w+", info.name)
        if match:
            sections[match.group(1)] = f"{package.__name__}.{info.name}"
        elif not info.name.startswith("_"):
            others[info.name] = f"{package.__name__}.{info.name}"
    return dict(sorted(sections.items())) | dict(sorted(others.items()))


def load_study(name: str) -> ModuleType:
    """The study module ``name`` (``sec3``, ``sec5a`` …), as ``reproduce`` runs it."""
    return importlib.import_module(available_studies()[name])


def _chosen(only: str | None, studies: dict[str, str]) -> list[str]:
    if only is None:
        return list(studies)
    names = [n.strip() for n in only.split(",") if n.strip()]
    unknown = [n for n in names if n not in studies]
    available = ", ".join(studies) or "none"
    if unknown:
        plural = "ies" if len(unknown) > 1 else "y"
        raise _InputError(f"--only {only!r}: unknown stud{plural} {', '.join(unknown)}; "
                          f"available: {available}")
    if not names:
        raise _InputError(f"--only {only!r} names no study; available: {available}")
    return [n for n in studies if n in names]


def _section(name: str, title: str, result: StudyResult) -> str:
    """The study's Markdown one heading level down, its figure links re-rooted at its folder."""
    if not result.markdown:
        return f"## {title}\n\n❌ The study did not complete: {'; '.join(result.failures)}\n"
    text = re.sub(r"^#", "##", result.markdown, flags=re.MULTILINE)
    for figure in result.figures:
        text = text.replace(f"]({figure})", f"]({name}/{figure})")
    return text


def _version() -> str:
    try:
        return importlib.metadata.version("gekko_tow")
    except importlib.metadata.PackageNotFoundError:
        return "(not installed)"


def _report(entries: list, args) -> str:
    rows = [{"study": name, "title": title, "result": "✅ passed" if r.ok else "❌ failed",
             "wall time (s)": elapsed, "outputs": f"[{name}/]({name}/)"}
            for name, title, r, elapsed in entries]
    lines = [f"# Reproducing {PAPER}", "",
             f"Written by `gekko-tow {' '.join(args.argv)}` on "
             f"{datetime.datetime.now():%Y-%m-%d %H:%M} (gekko_tow {_version()}).  Each study's "
             f"section below sets our numbers beside the paper's and checks its claims.", ""]
    if args.quick:
        lines += ["**Quick run** (`--quick`): fewer cases and looser tolerances, to check that "
                  "everything runs — not for conclusions.", ""]
    lines += [markdown_table(pd.DataFrame(rows), digits=0), ""]
    failures = [f"- {name}: {line}" for name, _, r, _ in entries for line in r.failures]
    if failures:
        lines += ["Failures:", "", *failures, ""]
    findings = [f"- {name}: {line}" for name, _, r, _ in entries for line in r.findings]
    if findings:
        lines += ["Findings (cases whose not solving, or not honestly, is a result reported in their "
                  "study's table; not failures):", "", *findings, ""]
    lines += [_section(name, title, r) for name, title, r, _ in entries]
    return "\n".join(lines)


def _study_cost(cache: ResultCache, name: str, quick: bool) -> tuple[float | None, str]:
    """What the study cost when it last passed (as quick or full), s, and with how many jobs."""
    mode = "quick" if quick else "full"
    jobs = cache.cost(f"study:{name}:{mode}:jobs")
    return cache.cost(f"study:{name}:{mode}"), "" if jobs is None else f" ({jobs:g} job{'s' * (jobs != 1)})"


def _reproduce(args) -> int:
    studies = available_studies()
    names = _chosen(args.only, studies)
    out = _output_dir(args.out, default=args.out == _DEFAULT_OUT)
    cache_dir = _output_dir(args.cache or str(default_cache_dir()), default=args.cache is None, option="--cache")
    cache = ResultCache(cache_dir, reuse=not args.fresh)
    modules = {name: load_study(name) for name in names}
    mode = "quick" if args.quick else "full"
    print(f"{len(names)} stud{'ies' if len(names) != 1 else 'y'}, {args.jobs} job{'s' * (args.jobs > 1)}; "
          + ("--fresh: solving every case again" if args.fresh else f"re-using unchanged cases from {cache_dir}"),
          flush=True)
    entries = []
    # One cluster of --jobs workers for every study's parallel cases, started when first needed.
    with staged_output(out) as scratch, _progress_log(), shared_engine(args.jobs):
        for index, (name, module) in enumerate(modules.items()):
            measured = {n: _study_cost(cache, n, args.quick) for n in names[index:]}
            costs = {n: seconds for n, (seconds, _) in measured.items()}
            later = names[index + 1:]
            later_s = sum(costs[n] for n in later if costs[n] is not None)
            unmeasured = tuple(n for n in later if costs[n] is None)
            this = "not measured yet" if costs[name] is None else \
                f"{duration(costs[name])} last time{measured[name][1]}"
            known, unknown = (costs[name] or 0.0) + later_s, (name,) * (costs[name] is None) + unmeasured
            whole = " + ".join([duration(known)] * (known > 0 or not unknown)
                               + [f"{', '.join(unknown)} (not measured yet)"] * bool(unknown))
            print(f"== {name}: {module.TITLE}", flush=True)
            print(f"ETA {name}: {this}; whole run {whole}", flush=True)
            start = time.perf_counter()
            try:
                with running_study(StudyRun(name, cache, later_s, unmeasured)):
                    result = module.run(scratch / name, quick=args.quick, jobs=args.jobs)
            except Exception as err:  # a crashed study is reported; the others still run
                if args.verbose:
                    traceback.print_exc()
                shutil.rmtree(scratch / name, ignore_errors=True)  # whatever it left half-written
                result = StudyResult(name, pd.DataFrame(), "", [], False,
                                     [f"{type(err).__name__}: {err}"])
            elapsed = time.perf_counter() - start
            if result.ok:
                cache.record(f"study:{name}:{mode}", elapsed)
                cache.record(f"study:{name}:{mode}:jobs", args.jobs)
            print(f"== {name}: {'passed' if result.ok else 'FAILED'} in {elapsed:.1f} s", flush=True)
            for line in result.failures:
                print(f"   {line}", flush=True)
            entries.append((name, module.TITLE, result, elapsed))
        (scratch / "report.md").write_text(_report(entries, args), encoding="utf-8")
    passed = sum(r.ok for _, _, r, _ in entries)
    print(f"{passed} of {len(entries)} studies passed; wrote {out / 'report.md'}")
    return 0 if passed == len(entries) else 1


def _scenario(args, kind: type):
    out = None if args.out is None else _output_dir(args.out)
    scenario = load_scenario(args.scenario)
    if not isinstance(scenario, kind):
        what, other = (("a simulation scenario (it has [mothership])", "simulate")
                       if kind is TrackingScenario else
                       ("a trajectory-generation scenario (it has [path])", "solve"))
        raise _InputError(f"{args.scenario} is {what}; run it with gekko-tow {other}")
    return scenario, out or _output_dir(str(Path(_DEFAULT_OUT) / scenario.name), default=True)


def _save(fig, path: Path) -> str:
    fig.savefig(path, dpi=110)
    return path.name


def _write_solution(result, scenario, scratch: Path, name: str, note: str, *, saved: bool = False) -> dict:
    """Trajectory, replay, summary (CSV and Markdown) and figures of ``result``, files named
    after ``name``; returns the summary row.  ``saved``: a solution, so the folder is a saved
    result (result.json beside the tables) that :meth:`TrajectoryResult.load` reads."""
    from ..reporting import plots

    row = {"scenario": scenario.name, **summarize(result)}
    if saved:
        result.save(scratch, prefix=f"{name}_")
    else:  # not a solution: its tables for diagnosis, and no result.json that load would take for one
        result.frame.to_csv(scratch / f"{name}_trajectory.csv", index=False)
        result.replay.frame.to_csv(scratch / f"{name}_replay.csv", index=False)
    pd.DataFrame([row]).to_csv(scratch / f"{name}_summary.csv", index=False)
    figures = [_save(plots.plot_solution(result, kind, title=scenario.title), scratch / f"{name}_{kind}.png")
               for kind in plots.SOLUTION_FIGURES]
    table = pd.DataFrame({"quantity": list(row), "value": list(row.values())})
    text = [f"# {scenario.title}", "", note, "", markdown_table(table, digits=4), "",
            *(f"![{f}]({f})\n" for f in figures)]
    (scratch / f"{name}_summary.md").write_text("\n".join(text), encoding="utf-8")
    return row


def _tuning(scenario: TrackingScenario, args) -> MPCTuning:
    """The scenario's tuning on the back end ``--backend`` names (if it names one)."""
    return scenario.tuning if args.backend is None else dataclasses.replace(scenario.tuning, backend=args.backend)


def _write_failure(err: SolveError, scenario, scratch: Path, name: str) -> None:
    """The solver log and a one-row summary (CSV and Markdown) of a solve that failed after starting."""
    phase = "optimisation" if OPTIMISATION_LOG in err.log else "presolve"
    row = {"scenario": scenario.name, "status": err.status, "failed_in": phase,
           "iterations": err.iterations, "objective": err.objective, "run_folder": err.run_folder,
           "run_folder_kept": err.folder_kept}
    pd.DataFrame([row]).to_csv(scratch / f"{name}_summary.csv", index=False)
    (scratch / f"{name}_solver.log").write_text(err.log, encoding="utf-8")
    table = pd.DataFrame({"quantity": list(row), "value": [str(v) for v in row.values()]})
    text = [f"# {scenario.title}", "", f"**NOT A SOLUTION.** Scenario `{scenario.name}`: the {phase} "
            f"failed: {err.status}. The solver's output is in `{name}_solver.log`.", "",
            markdown_table(table), ""]
    (scratch / f"{name}_summary.md").write_text("\n".join(text), encoding="utf-8")


def _solve(args) -> int:
    scenario, out = _scenario(args, TrackingScenario)
    problem = scenario.problem
    span = f"one lap of {problem.period:.4g} s in {len(problem.solve_times) - 1} steps of {problem.solve_step:.4g} s" \
        if problem.initial == "periodic" else f"{problem.duration:g} s in steps of {problem.step:g} s"
    print(f"solving {scenario.name} ({scenario.title}): {span}, {problem.initial} initial state, "
          f"wind {problem.wind} m/s", flush=True)
    name = f"{scenario.name}{FAILED_TAG}"
    robust = None
    try:
        if scenario.robust:
            robust = robust_solve(problem, _tuning(scenario, args))
            result = robust.result
        else:
            result = solve_trajectory(problem, _tuning(scenario, args), keep_folder=args.keep_folder)
    except (LimitsViolated, PoorLocalOptimum) as err:
        # Not a solution: written for diagnosis under names that say so, then exit code 1.
        what = "breaks its limits" if isinstance(err, LimitsViolated) else "is a poor local optimum"
        detail = "\n".join(f"- {v}" for v in err.violations) if isinstance(err, LimitsViolated) else f"- {err}"
        with staged_output(out) as scratch:
            _write_solution(err.result, scenario, scratch, name,
                            f"**NOT A SOLUTION.** Scenario `{scenario.name}`: `gekko-tow solve` found a "
                            f"trajectory that {what}, written for diagnosis only:\n\n" + detail)
            (scratch / f"{name}_solver.log").write_text(solver_log(err.result), encoding="utf-8")
        print(f"wrote the trajectory that {what}, for diagnosis only: {out}/{name}_*")
        raise
    except SolveError as err:
        # No trajectory to write (GEKKO loads nothing from a failed solve): the solver's log and why.
        with staged_output(out) as scratch:
            _write_failure(err, scenario, scratch, name)
        print(f"wrote the solver log and the failure's summary, for diagnosis: {out}/{name}_*")
        raise
    with staged_output(out) as scratch:
        row = _write_solution(result, scenario, scratch, scenario.name,
                              f"Scenario `{scenario.name}`, solved by `gekko-tow solve`."
                              + (f" {robust.describe()}." if robust else ""), saved=True)
        if robust:
            robust.starts.to_csv(scratch / f"{scenario.name}_starts.csv", index=False)
    if robust:
        print(robust.describe())
    print(f"solved in {result.wall_time_s:.1f} s wall time on {result.tuning.backend}, {result.presolve.iterations} + "
          f"{result.report.iterations} iterations (COLDSTART pass + optimisation), "
          f"objective {result.objective:.6g} (tracking {row['tracking_m2s']:.4g} m²s)")
    print(f"replay drift {result.replay.drift_m:.3f} m; worst CV excursion {row['worst_excursion_opt_pct']:.2f} % "
          f"of its band at the time points, {row['worst_excursion_replay_pct']:.2f} % in the replay")
    if result.replay.laps > 1:
        print(f"periodic: one lap of {problem.period:.4g} s, replayed {result.replay.laps} times: drift per lap "
              f"{', '.join(f'{d:.3f}' for d in result.replay.lap_drift_m)} m, lap-to-lap difference "
              f"{', '.join(f'{d:.3f}' for d in result.replay.lap_difference_m)} m; tracking over [0, "
              f"{problem.duration:g}] s in the replay {result.replay.tracking_integral:.4g} m²s")
    if args.keep_folder:
        print(f"GEKKO run folder kept: {result.report.run_folder}")
    print(f"wrote {out}/")
    return 0
def _simulate(args) -> int:
    from ..reporting import plots

    scenario, out = _scenario(args, SimulationScenario)
    span = "until the drogue orbit is periodic" if scenario.duration is None else \
        f"for {scenario.duration:g} s"
    print(f"simulating {scenario.name} ({scenario.title}) {span}", flush=True)
    with _progress_log():
        run = scenario.run()
    frame = run.frame
    periodic = {} if run.laps is None else {"laps": run.laps, "lap_difference_m": run.lap_difference_m}
    rows = [{"body": body, **orbit_metrics(frame, body), **periodic} for body in ("mothership", "drogue")]
    metrics = pd.DataFrame(rows)
    name = scenario.name
    with staged_output(out) as scratch:
        frame.to_csv(scratch / f"{name}_trajectory.csv", index=False)
        metrics.to_csv(scratch / f"{name}_orbit.csv", index=False)
        labelled = {name: frame}
        figures = [
            _save(plots.plot_orbits(labelled), scratch / f"{name}_orbits.png"),
            _save(plots.plot_time_histories(labelled, ("mothership", "drogue")),
                  scratch / f"{name}_time_histories.png"),
        ]
        transposed = metrics.set_index("body").T.reset_index(names="quantity")
        text = [f"# {scenario.title}", "", f"Scenario `{name}`, simulated by `gekko-tow simulate` "
                f"{span}.", "", markdown_table(transposed), "", *(f"![{f}]({f})\n" for f in figures)]
        (scratch / f"{name}_orbit.md").write_text("\n".join(text), encoding="utf-8")
    d = rows[1]
    laps = f"; periodic after {periodic['laps']} laps" if periodic else ""
    print(f"drogue orbit: radius {d['radius_m']:.1f} m, centre ({d['center_n_m']:.1f}, "
          f"{d['center_e_m']:.1f}) m N/E, mean altitude {d['mean_altitude_m']:.1f} m, altitude "
          f"amplitude {d['altitude_amplitude_m']:.1f} m{laps}")
    print(f"wrote {out}/")
    return 0


def _sweep(args) -> int:
    from ..reporting.plots import plot_sweep_map
    from .sweep import CONNECT_TIMEOUT_S, check_scheduler, load_sweep, run_sweep

    options = {"scheduler": "--scheduler", "workers": "--workers", "connect_timeout": "--connect-timeout"}
    if args.scheduler is not None and args.workers:
        raise _InputError("--workers sets the local cluster's size; with --scheduler the cluster has its own")
    if args.connect_timeout is not None and args.scheduler is None:
        raise _InputError("--connect-timeout is the wait for --scheduler; without it the cluster is local")
    try:
        scheduler = None if args.scheduler is None else check_scheduler(args.scheduler)
    except ScenarioValueError as err:
        raise err.renamed(options) from None
    sweep = load_sweep(args.sweep_file)
    if args.backend:
        sweep = sweep.on_backend(args.backend)
    out = _output_dir(args.out) if args.out else _output_dir(f"{_DEFAULT_OUT}/sweeps/{sweep.name}", default=True)
    try:
        table = run_sweep(sweep, out, scheduler=scheduler, workers=args.workers,
                          connect_timeout=args.connect_timeout or CONNECT_TIMEOUT_S)
    except ScenarioValueError as err:
        raise err.renamed(options) from None
    except KeyboardInterrupt as stop:
        what = "terminated" if isinstance(stop, Terminated) else "interrupted"
        print(f"gekko-tow sweep: {what}; every finished case is in {out / 'table.csv'}: run the same "
              f"command again to resume", file=sys.stderr)
        return 128 + (signal.SIGTERM if isinstance(stop, Terminated) else signal.SIGINT)
    counts = table["status"].value_counts()
    print("statuses: " + ", ".join(f"{status} {n}" for status, n in counts.items()))
    if sweep.map_axes is not None:
        x, y = (sweep.columns[a] for a in sweep.map_axes)
        scratch = out / ".map.png"
        plot_sweep_map(table, x, y, threshold=sweep.map_threshold, title=sweep.title).savefig(scratch, dpi=110)
        scratch.replace(out / "map.png")
    print(f"wrote {out}/")
    return 1 if table["status"].isin(("error", "worker_died")).any() else 0


def _mhe_settings(problem, backend: str):
    """fly --estimator mhe's settings: the controller's control step and back end."""
    from ..optimisation.estimation import EstimatorSettings

    try:
        return EstimatorSettings(step=problem.step, backend=backend)
    except ScenarioValueError as err:
        raise err.renamed({"step": "step"}) from None


def _mhe(problem, settings):
    """The moving-horizon estimator of the controller's model, its prior the scenario's mean wind
    and the model's drogue C_D."""
    from ..optimisation.estimation import MovingHorizonEstimator, Prior

    return MovingHorizonEstimator(problem, settings, Prior(wind=problem.wind))


def _estimator_line(flight, drag: float, wind) -> str:
    """The estimates' final errors against the plant's drogue C_D and mean wind, and the fallbacks."""
    from ..optimisation.estimation import estimator_errors

    e = estimator_errors(flight, drag, wind)
    return (f"  estimator: final C_D error {e['final_cd_error_pct']:+.1f} %, wind error "
            f"{e['final_wind_error_m_s']:.2f} m/s from the plant's mean wind, solve median "
            f"{e['estimator_solve_median_s']:.2f} s, estimator + controller real-time factor median "
            f"{e['loop_real_time_factor_median']:.2f}, fallbacks {e['estimator_fallbacks']}")


def _fly(args) -> int:
    import numpy as np

    from ..model.paths import sample
    from ..optimisation.closed_loop import (
        check_closed_loop,
        flight_start,
        fly_closed_loop,
        fly_open_loop,
        start_problem,
    )
    from ..optimisation.margins import sized_for
    from ..reporting.flights import flight_table, write_flights
    from ..simulation.excursions import excursion_lines
    from ..simulation.plant import Plant
    from ..simulation.sensors import Sensors, SensorSettings

    out = None if args.out is None else _output_dir(args.out)
    scenario = load_scenario(args.scenario)
    if not isinstance(scenario, TrackingScenario):
        raise _InputError(f"{args.scenario} is a simulation scenario (it has [mothership]); "
                          f"gekko-tow fly flies trajectory-generation scenarios (with [path])")
    base = scenario.problem
    if base.initial == "periodic":
        raise _InputError(statement("initial.mode", base.initial, "is not flown by gekko-tow fly: a flight starts "
                                    "from a 'given' or a 'free' initial state (a periodic solve is one lap)"))
    out = out or _output_dir(str(Path(_DEFAULT_OUT) / f"{scenario.name}_fly"), default=True)
    duration = base.duration if args.duration is None else args.duration
    initial, open_loop = base.initial, not args.no_open_loop  # the scenario's own start
    # Every limit that depends on the flight, the lead-in, limits.on or the plant, before any work,
    # in the words of the option or key the user set.
    for check, option in ((lambda: check_closed_loop(base), {"limits_on": "limits.on"}),
                          (lambda: dataclasses.replace(base, duration=duration),
                           {"duration": "--duration", "lead_in": "initial.lead_in"}),
                          # the open loop over the flight or one horizon, its lead-in included
                          (lambda: start_problem(dataclasses.replace(base, duration=duration), args.horizon,
                                                 initial),
                           {"duration": "--duration" if duration >= args.horizon else "--horizon",
                            "horizon": "--horizon", "lead_in": "initial.lead_in"})):
        try:
            check()
        except ScenarioValueError as err:
            raise err.renamed(option) from None
        except ScenarioError as err:
            raise ScenarioError(f"{next(iter(option.values()))}: {err}") from None
    problem = dataclasses.replace(base, duration=duration)
    try:
        dataclasses.replace(base, duration=args.horizon, initial="given", lead_in=None)  # whole steps, checked now
        settings = ClosedLoopSettings(horizon=args.horizon, wind=args.wind, backoff=args.backoff,
                                      offset_time=args.offset_time)
    except ScenarioValueError as err:
        raise err.renamed({"duration": "--horizon"}) from None
    except ScenarioError as err:
        raise ScenarioError(f"--horizon: {err}") from None
    try:
        settings.check_step(problem.step)  # T_d against the scenario's control step
    except ScenarioValueError as err:
        raise err.renamed({"offset_time": "--offset-time"}) from None
    plant_wind = np.asarray(problem.wind) + np.asarray(args.plant_wind)
    if not WIND.norm.contains(float(np.linalg.norm(plant_wind))):
        raise _InputError(statement("--plant-wind", list(args.plant_wind), f"makes the plant's wind "
                                    f"{[round(w, 6) for w in plant_wind.tolist()]} m/s, whose magnitude must be "
                                    f"{WIND.norm.allowed()}"))
    drogue = problem.system.drogue
    drag = drogue.drag_coefficient * args.plant_drogue_cd_scale
    if not DRAG.contains(drag):
        raise _InputError(statement("--plant-drogue-cd-scale", args.plant_drogue_cd_scale, f"makes the plant's "
                                    f"drogue C_D {drag:g}, which must be {DRAG.allowed()}"))
    system = dataclasses.replace(problem.system, drogue=dataclasses.replace(drogue, drag_coefficient=drag))
    intensity = None if args.turbulence == "none" else args.turbulence
    altitude = float(-sample(problem.path, [0.0])[2, 0])
    plant = Plant.in_turbulence(system, tuple(plant_wind.tolist()), intensity, seed=args.seed,
                                links=args.plant_links, altitude=altitude)
    try:
        sized_for(settings, problem, plant)  # the back-off against the bands, before any work
    except ScenarioValueError as err:
        raise err.renamed({"backoff": "--backoff"}) from None
    backend = _tuning(scenario, args).backend
    mhe = _mhe_settings(problem, backend) if args.estimator == "mhe" else None  # checked before any work
    offsets = "".join([f", drogue C_D x{args.plant_drogue_cd_scale:g}"] * (args.plant_drogue_cd_scale != 1)
                      + [f", wind offset {list(args.plant_wind)} m/s"] * any(args.plant_wind))
    wind = f"{args.wind} wind" + (f" ({settings.wind_filter:g} s low-pass)" if args.wind in ("estimate", "air_data")
                                  else "")
    if mhe is not None:  # the controller adapts to the MHE's drogue C_D and cable drag factor
        settings = dataclasses.replace(settings, adapt=True)
        wind = f"the MHE's state, wind and drag ({mhe.backend}, window {mhe.window:g} s, noisy sensors)"
    start_words = f"free initial state (lead-in {problem.lead_in:g} s)" if initial == "free" else "given initial state"
    print(f"flying {scenario.name} ({scenario.title}) for {duration:g} s: {args.turbulence} turbulence "
          f"(seed {args.seed}), plant {args.plant_links} links{offsets}, controller {problem.system.cable.links} "
          f"links, horizon {args.horizon:g} s, step {problem.step:g} s, {wind}, {start_words}", flush=True)
    if initial == "free":
        print("open loop: solving the whole flight once (the scenario's free initial state); the flights start "
              "from its state at t = 0" + ("" if open_loop else "; the open loop is not flown"), flush=True)
    elif open_loop:
        print("open loop: solving the whole flight once from the scenario's given initial state", flush=True)
    tuning = _tuning(scenario, args)
    try:
        start = flight_start(problem, plant, args.horizon, tuning, initial, open_loop=open_loop)
    except SolveError as err:
        if initial == "free":
            raise  # no free start without its open-loop solution
        print(f"  open-loop solve failed ({err}); flying closed loop only, from the same given start", flush=True)
        start = flight_start(problem, plant, args.horizon, tuning, initial)
    if start.plan_note:
        print(f"  {start.plan_note}", flush=True)

    def progress(r) -> None:
        it = "-" if r.iterations is None else f"{r.iterations}"
        note = f"  [fallback: {r.status}]" if r.fallback else ""
        print(f"  t = {r.time_s:6.1f} s  solve {r.solve_time_s:6.2f} s  {it:>3} it  "
              f"error {r.tracking_error_m:6.2f} m{note}", flush=True)

    tuning = (dataclasses.replace(tuning, tr_init=CONTROLLER_TUNING.tr_init, tau=args.tau)
              if args.tau > 0 else dataclasses.replace(tuning, tr_init=0))
    with contextlib.ExitStack() as stack:
        loop = {} if mhe is None else {"sensors": Sensors(plant, SensorSettings(seed=args.seed)),
                                       "estimator": stack.enter_context(_mhe(problem, mhe))}
        flights = {"closed_loop": fly_closed_loop(problem, plant, tuning=tuning, settings=settings,
                                                  start=start, progress=progress, **loop)}
    if start.plan is not None and open_loop:
        flights["open_loop"] = fly_open_loop(problem, plant, start)
    excursions = {label: flight.excursions() for label, flight in flights.items()}
    said = {label: excursion_lines(table) for label, table in excursions.items()}
    name = f"{scenario.name}_fly"
    title = f"{scenario.title}: {args.turbulence} turbulence, seed {args.seed}"
    limits = "".join(f"\n\n{label.replace('_', ' ')}, limits left: "
                     + ("none." if not lines else "\n\n" + "\n".join(f"- {line}" for line in lines))
                     for label, lines in said.items())
    with staged_output(out) as scratch:
        write_flights(flights, scratch, name, title, f"Flown by `gekko-tow {' '.join(args.argv)}`." + limits)
        for label, table in excursions.items():
            table.to_csv(scratch / f"{name}_{label}_excursions.csv", index=False)
    table = flight_table(flights)
    for row in table.itertuples():
        print(f"{row.flight}: RMS error {row.rms_error_m:.2f} m, max {row.max_error_m:.2f} m, worst limit "
              f"excursion {row.worst_excursion_pct:.2f} % of its band, fallbacks {row.fallbacks}"
              + (f", real-time factor median {row.real_time_factor_median:.2f}"
                 if np.isfinite(row.real_time_factor_median) else ""))
        if row.flight == "closed_loop" and mhe is not None:
            print(_estimator_line(flights["closed_loop"], drag, plant_wind))
        for line in said[row.flight] or ["inside every limit"]:
            print(f"  {line}")
    print(f"wrote {out}/")
    closed, judged = flights["closed_loop"], excursions["closed_loop"]
    if closed.stopped:
        print(f"gekko-tow fly: {closed.stopped}; the flight so far is written", file=sys.stderr)
        return 1
    hard = judged[judged["hard"] & judged["broken"]]["limit"].tolist() if len(judged) else []
    if hard:
        print(f"gekko-tow fly: the closed loop broke a hard limit ({', '.join(hard)})", file=sys.stderr)
        return 1
    left = judged[judged["broken"]]["limit"].tolist() if len(judged) else []
    if args.strict and left:
        print(f"gekko-tow fly: --strict: the closed loop left a limit by more than {100 * BAND_TOLERANCE:g} % of "
              f"its band ({', '.join(left)})", file=sys.stderr)
        return 1
    return 0


def _export(args) -> int:
    from ..checks import SETPOINT_RATE, WAYPOINT_SPACING, OrNone
    from ..optimisation.trajectory import TrajectoryResult
    from ..reporting import export as autopilot

    try:
        home = autopilot.Home.parse(args.home)
    except ScenarioValueError as err:
        raise err.renamed({"Home": "--home", "latitude_deg": "--home latitude", "longitude_deg": "--home longitude",
                           "altitude_m": "--home altitude"}) from None
    SETPOINT_RATE.check("--rate", args.rate, ScenarioValueError)
    OrNone(WAYPOINT_SPACING).check("--waypoint-spacing", args.waypoint_spacing, ScenarioValueError)
    result = TrajectoryResult.load(args.result_dir)
    try:
        times = autopilot.sample_times(result, args.rate)
    except ScenarioValueError as err:
        raise err.renamed({"rate_hz": "--rate"}) from None
    out = _output_dir(args.out) if args.out else _output_dir(str(Path(args.result_dir) / "autopilot"), default=True)
    problem = result.problem
    print(f"exporting {args.result_dir}: {problem.system.cable.links} links, [{times[0]:g}, {times[-1]:g}] s, "
          f"{problem.initial} initial state; home {home.latitude_deg:g} deg, {home.longitude_deg:g} deg, "
          f"{home.altitude_m:g} m above the WGS-84 ellipsoid", flush=True)
    done = autopilot.export(result, home, out, args.rate, args.waypoint_spacing, source=str(args.result_dir))
    print(f"setpoints: {len(done.setpoints)} at {args.rate:g} Hz ({autopilot.SETPOINTS_CSV}, described in "
          f"{autopilot.SETPOINTS_JSON}); mission: home + {len(done.mission) - 1} waypoints "
          f"({autopilot.MISSION_FILE}, heights above the home)")
    print(f"replay of the exported setpoints (positions read back from latitude, longitude and height): "
          f"{done.check.describe()}")
    print(f"wrote {out}/")
    return 0


def _animate(args) -> int:
    from ..reporting.animation import motion, write_animation, write_view
    from ..reporting.saved import load_saved

    out = None if args.out is None else _output_dir(args.out)
    results = load_saved(args.result_dir)  # every file checked before any drawing
    for result in results.values():
        motion(result)  # and something to draw in each (a flight that stopped at once has not)
    out = out or _output_dir(args.result_dir, option="RESULT_DIR")
    print(f"animating {', '.join(results)} from {args.result_dir}", flush=True)
    written = []
    with staged_output(out) as scratch:
        for name, result in results.items():
            start = time.perf_counter()
            files = write_animation(result, scratch, name, title=name)
            files.append(write_view(result, scratch / f"{name}_3d.html", title=name))
            written += [f.name for f in files]
            print(f"  {name}: {', '.join(f.name for f in files)} in {time.perf_counter() - start:.1f} s", flush=True)
    if not any(name.endswith(".mp4") for name in written):
        print("no ffmpeg on the PATH: wrote GIFs, no MP4")
    print(f"wrote {out}/")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = _parser().parse_args(argv)
    except SystemExit as stop:  # --help (0) or a usage error (2), already printed
        return int(stop.code or 0)
    args.argv = argv
    try:
        with interrupts():
            return args.run(args)
    except KeyboardInterrupt as stop:
        what = "terminated" if isinstance(stop, Terminated) else "interrupted"
        print(f"gekko-tow {args.command}: {what}; the output directory was left as it was",
              file=sys.stderr)
        return 128 + (signal.SIGTERM if isinstance(stop, Terminated) else signal.SIGINT)
    except (ScenarioError, ModelError, _InputError) as err:
        return _failed(args, err, 2)
    except (SolveError, SimulationError, OSError) as err:  # OrbitNotPeriodic is a SimulationError
        return _failed(args, err, 1)


def _failed(args, err: Exception, code: int) -> int:
    if args.verbose:
        traceback.print_exception(err)
    message = " ".join(str(err).split())  # one line, whatever the value held
    print(f"gekko-tow {args.command}: error: {message}", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
