"""Trajectory generation by nonlinear MPC in GEKKO (paper Section IV, eq. 17).

The decision variables are the mothership's accelerations a_m (MVs).  The
mothership's limits are CVs kept inside dead-bands by GEKKO's native L1 slack
penalty (CV_TYPE=1, SPHI/SPLO, WSPHI/WSPLO, TAU, TR_INIT); the drogue's
squared distance from the desired path is a lower-weight objective term
(17a).  Every solution is replayed through the stiff integrator
(:mod:`gekko_tow.simulation.replay`) before it is returned.

Initial states.  ``"given"``: the library flies the mothership into the orbit
in forward simulation and the optimisation starts from the state reached at
t = 0.  ``"free"``: the optimiser chooses the state at t = 0 itself, but only
among states it can reach by flying (within the limits, from that same kind of
fly-in) during a lead-in before t = 0 whose tracking error is not counted —
so the chosen state is one the real system can be in.  ``"periodic"`` (a
closed path): the horizon is one period of the path and every state and a_m
repeats after it (GEKKO's ``m.periodic`` with ``m.free_initial``); the replay
flies the lap several times from the optimised state at t = 0 and checks that
it repeats, so a periodic orbit whose cable state is not physical fails.
"""
from __future__ import annotations

import dataclasses
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..checks import typed_arguments
from ..errors import LimitsViolated, ResultFileError, ScenarioError, ScenarioValueError
from ..model.mothership import flight_variables, ground_flight_variables
from ..model.paths import sample
from ..model.state import InitialState
from ..model.table import (
    TIME,
    cv_column,
    position_columns,
    trajectory_frame,
    vector_columns,
)
from ..simulation.replay import ReplayReport, limit_violations, replay, tracking_integral
from . import archive, quality
from .backends import backend
from .extensions import Extension, extension_violations
from .guess import Guess, initial_guess, warm_start
from .problem import MPCTuning, TrackingProblem
from .report import Solution, SolveReport, solve_logs


@dataclass(frozen=True)
class TrajectoryResult:
    """An optimised trajectory and everything needed to judge it.

    ``frame`` covers the solved horizon (a free initial state's lead-in has
    negative times; a periodic one's covers one lap); ``initial`` is the state
    at t = 0 and ``start`` the fixed state at the first solve time, from which
    the replay integrates (the same for a given initial state; for a periodic
    one the optimised state at t = 0, so the replay tests it).  ``objective`` is
    GEKKO's OBJFCNVAL — the sum APM minimised, internal collocation nodes
    included.  ``objective_parts`` evaluates each term on the time points
    from t = 0: ``tracking`` = ∫‖p_dr - p_dr^d‖² dt (trapezoid, m²s), one
    penalty per CV (Σ W·excess over the true limits, initial node excluded
    as in APM) and ``moves``, the DCOST term exactly as the objective holds
    it (Σ DCOST·|Δa_m| over every step of the solve grid, the lead-in and
    the first move from a_m's initial value included, weighted by
    MV_DCOST_SLOPE); terms an ``extend`` function added are in ``objective``
    only.  OBJFCNVAL also holds IPOPT's relaxation of the CVs' dead-band
    slacks: each may end 1e-8 below zero, times its weight cv_weight/width, at
    every node, -0.107 on a 12 s calm circle (18 nodes, measured).  ``extension`` describes that function
    (its repr), or is None.  ``timings`` holds the wall time of each phase in
    seconds: ``guess`` (forward simulation, or the warm start), ``build`` (the
    GEKKO model), ``presolve`` and ``optimisation`` (the two solves, files and
    APM start-up included) and ``replay``.

    :meth:`save` writes the result as CSV tables and a JSON of everything
    else, :meth:`load` reads it back: a loaded result plots, summarises and
    replays (:meth:`run_replay`) like the original.

    Parameters
    ----------
    problem : TrackingProblem
        What was solved.
    tuning : MPCTuning
        How.
    frame : pandas.DataFrame
        The optimised trajectory table on the solve grid.
    initial : InitialState
        The state at t = 0.
    start : InitialState
        The fixed (periodic: optimised) state at the first solve time, where the replay starts.
    objective : float
        GEKKO's OBJFCNVAL.
    objective_parts : dict of str to float
        ``tracking`` (m²s), one penalty per CV, and ``moves``.
    presolve, report : SolveReport
        The COLDSTART pass and the optimisation.
    wall_time_s : float
        Guess, both solves and the replay, s.
    replay : ReplayReport or None
        The replay, unless ``check_replay=False``.
    extension : str or None
        The ``extend`` function's repr.
    timings : dict of str to float
        Wall time of each phase, s: ``guess``, ``build``, ``presolve``,
        ``optimisation``, ``replay``.
    """

    problem: TrackingProblem
    tuning: MPCTuning
    frame: pd.DataFrame
    initial: InitialState
    start: InitialState
    objective: float
    objective_parts: dict
    presolve: SolveReport
    report: SolveReport
    wall_time_s: float
    replay: ReplayReport | None = None
    extension: str | None = None
    timings: dict = dataclasses.field(default_factory=dict)

    @property
    def iterations(self) -> int:
        """IPOPT iterations of both solves."""
        return self.presolve.iterations + self.report.iterations

    @property
    def horizon(self) -> pd.DataFrame:
        """The rows of [0, t1] (of the one lap [0, T] for a periodic problem)."""
        return self.frame[self.frame[TIME] >= -1e-9]

    @property
    def tracking_errors(self) -> np.ndarray:
        """‖p_dr − p_dr^d‖ at each time point of [0, t1], m."""
        f = self.horizon
        return np.linalg.norm(f[position_columns("drogue")].to_numpy()
                              - f[position_columns("desired")].to_numpy(), axis=1)

    def to_pandas(self) -> pd.DataFrame:
        """The optimised trajectory table (the same object as ``frame``).

        Returns
        -------
        pandas.DataFrame
            One row per time point, SI units in the column names.
        """
        return self.frame

    def plot(self, kind: str = "views", **keywords):
        """A figure of the result, drawn from its replay where it has one.

        Parameters
        ----------
        kind : {"views", "limits", "tracking", "tension", "accel"}
            Which figure (:func:`~gekko_tow.reporting.plots.plot_solution`).
        **keywords
            Passed to the plot function: ``title``, ``ax`` (or ``fig``) …

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ..reporting.plots import plot_solution  # reporting sits above optimisation: imported at call time

        return plot_solution(self, kind, **keywords)

    def run_replay(self, output_step: float = 0.1, rtol: float = 1e-8) -> ReplayReport:
        """Replay the optimised accelerations through the integrator from ``start`` (again).

        Parameters
        ----------
        output_step : float
            The replay's output grid (s).
        rtol : float
            The integrator's relative and absolute tolerance.

        Returns
        -------
        ReplayReport
            The replayed table, its drift from the optimised drogue and its limit excursions.
        """
        return _replay(self.problem, self.tuning, self.frame, self.start, output_step, rtol)

    def save(self, directory, *, prefix: str = "") -> Path:
        """Write the result into ``directory`` (created if needed; files of an earlier save are replaced).

        ``trajectory.csv`` (the time points), ``replay.csv`` (the replay's grid, if replayed) and
        ``result.json``: the problem with its system and path by value, the tuning, both states,
        the objective and its parts, both solve reports, the replay's verdicts, the extension, and
        each table's SHA-256, rows and columns, which :meth:`load` verifies.  Each file is written
        to a temporary name and renamed, result.json last, so an interrupted save is never loaded.

        Parameters
        ----------
        directory : str or os.PathLike
            Where to write.
        prefix : str
            Put before the tables' names (``gekko-tow solve`` writes ``<scenario>_trajectory.csv``);
            result.json records them, so :meth:`load` reads either.

        Returns
        -------
        pathlib.Path
            The directory.

        Raises
        ------
        ResultFileError
            If ``directory`` is not a path, or exists and is not a directory, or cannot be written.
        """
        folder = archive.saved_folder("TrajectoryResult", "save", directory)
        if not isinstance(prefix, str) or Path(f"{prefix}x").name != f"{prefix}x" or prefix.startswith("."):
            raise ScenarioValueError("TrajectoryResult.save.prefix", prefix, "is not the start of a file name")
        try:
            archive.open_saved_folder(folder, _RESULT_JSON)
            tables = {"trajectory": archive.write_table(self.frame, folder / f"{prefix}{_TRAJECTORY_CSV}")}
            if self.replay is not None:
                tables["replay"] = archive.write_table(self.replay.frame, folder / f"{prefix}{_REPLAY_CSV}")
            data = {"format": _FORMAT, "version": _VERSION, "tables": tables,
                    "problem": archive.problem_to_dict(self.problem), "tuning": archive.tuning_to_dict(self.tuning),
                    "initial": archive.state_to_dict(self.initial), "start": archive.state_to_dict(self.start),
                    "objective": self.objective, "objective_parts": dict(self.objective_parts),
                    "presolve": archive.report_to_dict(self.presolve), "report": archive.report_to_dict(self.report),
                    "wall_time_s": self.wall_time_s, "timings": dict(self.timings),
                    "replay": None if self.replay is None else archive.replay_to_dict(self.replay),
                    "extension": self.extension}
            archive.write_index(folder, _RESULT_JSON, data)
        except OSError as err:
            raise ResultFileError(f"{folder}: cannot save the result: {err.strerror or err}") from None
        return folder

    @classmethod
    def load(cls, directory) -> TrajectoryResult:
        """Read a result written by :meth:`save`, checking everything it reads.

        Guarantees: the format and version are this package's; each table's SHA-256, row count
        and columns are the ones :meth:`save` recorded (a cut or edited table is refused, never
        read as NaN); every stored value has its type (a string where a number belongs is
        refused); the problem, tuning and system pass their constructors' checks; and the parts
        agree — the trajectory's times are the problem's solve grid, its joint and tension
        columns the system's link count, the states that many joints.

        Parameters
        ----------
        directory : str or os.PathLike
            The folder :meth:`save` wrote.

        Returns
        -------
        TrajectoryResult
            Equal field by field to the saved one (tables to the last bit).

        Raises
        ------
        ResultFileError
            One line naming the file and what is wrong.
        """
        folder = archive.saved_folder("TrajectoryResult", "load", directory)
        data, fail = archive.read_index(folder, _RESULT_JSON, "saved result", "saved trajectory result", _FORMAT,
                                        _VERSION)
        try:
            archive.check_result_values(data)
            tables = data["tables"]
            frame = archive.read_table(folder, tables["trajectory"])
            replayed = None if data["replay"] is None else \
                archive.replay_from_dict(data["replay"], archive.read_table(folder, tables["replay"]))
            result = cls(archive.problem_from_dict(data["problem"]), archive.tuning_from_dict(data["tuning"]),
                         frame, archive.state_from_dict(data["initial"]), archive.state_from_dict(data["start"]),
                         data["objective"], data["objective_parts"], archive.report_from_dict(data["presolve"]),
                         archive.report_from_dict(data["report"]), data["wall_time_s"], replayed,
                         data["extension"], data["timings"])
        except ResultFileError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as err:  # ScenarioError, ModelError are ValueErrors
            detail = err.args[0] if isinstance(err, KeyError) and err.args else err
            raise fail(f"damaged saved result: {' '.join(str(detail).split())}") from None
        _check_consistent(result, fail)
        return result


def _check_consistent(result: TrajectoryResult, fail) -> None:
    """A loaded result's parts agree: the table's times are the problem's grid, its links the system's."""
    problem, frame = result.problem, result.frame
    times, grid = frame[TIME].to_numpy() if TIME in frame else np.array([]), problem.solve_times
    if len(times) != len(grid) or not np.allclose(times, grid, rtol=0.0, atol=1e-9):
        raise fail(f"the trajectory's {len(times)} time points are not the problem's solve grid of {len(grid)} "
                   f"(duration {problem.duration:g} s, step {problem.step:g} s): result.json and "
                   "its trajectory table disagree")
    links = problem.system.cable.links
    found = sum(1 for c in frame.columns if re.fullmatch(r"tension\d+_N", str(c)))
    joints = sum(1 for c in frame.columns if re.fullmatch(r"joint\d+_n_m", str(c)))
    states = {len(s.cable.positions) for s in (result.initial, result.start)}
    if found != links or joints != links or states != {links}:
        raise fail(f"the system has {links} links, the trajectory {joints} joints and {found} tensions, the stored "
                   f"states {sorted(states)} joints: result.json and its trajectory table disagree")


_FORMAT, _VERSION = "gekko_tow.TrajectoryResult", 2
_TRAJECTORY_CSV, _REPLAY_CSV, _RESULT_JSON = "trajectory.csv", "replay.csv", "result.json"


def _replay(problem: TrackingProblem, tuning: MPCTuning, frame: pd.DataFrame, start: InitialState,
            output_step: float = 0.1, rtol: float = 1e-8) -> ReplayReport:
    periodic = problem.initial == "periodic"  # one lap, flown problem.laps times, judged over [0, t1]
    return replay(problem.system, problem.cable_model, problem.wind, frame, start.cable, problem.cv_bands,
                  lambda t: sample(problem.path, t), output_step, rtol, mv_type=tuning.mv_type,
                  laps=problem.laps, until=problem.duration if periodic else None)


def _result_frame(problem: TrackingProblem, solved: Solution) -> pd.DataFrame:
    system, wind = problem.system, np.array(problem.wind)
    times, air, accel = solved.times, solved.mothership_air_velocity, solved.acceleration
    frame = trajectory_frame(system, problem.cable_model, wind, times, solved.mothership_position,
                             air + wind[:, None], solved.joint_positions, solved.joint_velocities)
    extra = dict(zip(vector_columns("mothership_air_vel", "m_s"), air))
    extra.update(zip(vector_columns("mothership_acc", "m_s2"), accel))
    extra.update(zip(position_columns("desired"), sample(problem.path, times)))
    extra.update(flight_variables(air, accel, system.atmosphere.gravity))
    extra.update(ground_flight_variables(air, accel, wind, system.atmosphere.gravity))
    return pd.concat([frame, pd.DataFrame(extra)], axis=1)


def _objective_parts(problem: TrackingProblem, tuning: MPCTuning, frame: pd.DataFrame) -> dict:
    horizon = frame[frame[TIME] >= -1e-9]
    parts = {"tracking": tracking_integral(horizon)}
    for name, band in problem.cv_bands.items():
        y = frame[cv_column(name)].to_numpy()[1:]
        weight = tuning.cv_weight / (band.high - band.low)
        parts[name] = float(weight * (np.maximum(0, y - band.high) + np.maximum(0, band.low - y)).sum())
    # GEKKO's DCOST term: Σ_k DCOST (1 + MV_DCOST_SLOPE (k - 1)) |a_k - a_{k-1}| over the steps k = 1..N of
    # the solve grid, the first from a_m's fixed initial value; within a step a_m is linear or held, so the
    # internal nodes add nothing (measured against OBJFCNVAL: NODES 2 and 4, MV_TYPE 0 and 1).
    moves = np.abs(np.diff(frame[vector_columns("mothership_acc", "m_s2")].to_numpy(), axis=0)).sum(axis=1)
    slope = 1 + tuning.mv_dcost_slope * np.arange(len(moves))
    parts["moves"] = float(tuning.dcost * (slope * moves).sum())
    return parts


def solver_log(result: TrajectoryResult) -> str:
    """Both solves' APM/IPOPT output, each under its heading: what a failed solve's log holds too.

    Parameters
    ----------
    result : TrajectoryResult
        A solved (or limit-breaking) trajectory.

    Returns
    -------
    str
        The presolve's log, then the optimisation's.
    """
    return solve_logs(result.presolve.log, result.report.log)


@typed_arguments
def solve_trajectory(problem: TrackingProblem, tuning: MPCTuning = MPCTuning(), *,
                     guess: Guess | TrajectoryResult | None = None, keep_folder: bool = False,
                     check_replay: bool = True, extend: Extension | None = None,
                     timers: bool = False, references: tuple = (), retry: bool = True) -> TrajectoryResult:
    """Optimise the mothership trajectory; raise :class:`SolveError` if IPOPT fails, its
    subclass :class:`LimitsViolated` (carrying the result) if the trajectory breaks its limits,
    and :class:`PoorLocalOptimum` if it is a local optimum clearly worse than a reference.

    Two solves on one model: a COLDSTART=1 pass (MVs fixed at the guess, i.e.
    a simulation that fills every collocation node, which GEKKO would
    otherwise start at 1.0), then the optimisation warm-started from it.  For
    ``initial="periodic"`` the pass simulates one period from the guess's
    start; only then are the states and MVs made periodic and their initial
    values freed (with MVs fixed, v(T) = v(0) would ask ∫a_m = 0 of the guess).

    Parameters
    ----------
    problem : TrackingProblem
        The desired drogue path, wind, horizon and limits.
    tuning : MPCTuning
        Discretisation, weights and solver options.
    guess : Guess, TrajectoryResult or None
        The whole-horizon guess: by default :func:`initial_guess`; a
        :class:`TrajectoryResult` of a neighbouring problem (another wind, see
        :func:`wind_continuation`) warm-starts from its mothership track, flown
        from this problem's own start (:func:`gekko_tow.optimisation.guess.warm_start`).
    keep_folder : bool
        Keep GEKKO's run folder for inspection.
    check_replay : bool
        Replay the solution through the integrator (and check its limits there).
    extend : callable, optional
        ``extend(m, variables)`` is called with the built GEKKO model and its
        :class:`~gekko_tow.optimisation.extensions.ModelVariables` before the
        solves, to add equations, inequalities (held out of the COLDSTART pass,
        which must have no degree of freedom), CVs or objective terms (e.g.
        :func:`~gekko_tow.optimisation.extensions.altitude_floor`); if it has a
        method ``violations(frame, where)``, the limits it sets are checked too.
    timers : bool
        Ask APM for its timer table (``DIAGLEVEL=1``), printed at the end of
        each solve's ``log``.
    references : tuple of TrajectoryResult
        Other solutions of the same problem (another start, another back end) the optimum is
        compared with, besides its own guess and, for a circle in still air, the steady orbit
        (:mod:`gekko_tow.optimisation.quality`).
    retry : bool
        Solve once more from the reference a poor optimum lost to, if that is not where it
        started; without it, or if that fails too, :class:`PoorLocalOptimum` is raised.

    Returns
    -------
    TrajectoryResult
        The optimised trajectory, its objective and solve reports, its replay
        and ``timings``, the wall time of each phase.
    """
    if extend is not None and not callable(extend):
        raise ScenarioError(f"extend = {extend!r}: must be a function fn(m, variables) or None")
    if extend is not None and not backend(tuning.backend).EXTENDS:
        raise ScenarioError(f"extend = {extend!r}: the hook adds GEKKO objects to a GEKKO model; "
                            f"MPCTuning.backend = {tuning.backend!r} has none (use backend = 'gekko')")
    start = time.perf_counter()
    if not all(isinstance(r, TrajectoryResult) for r in references):
        raise ScenarioError(f"references = {references!r:.60}: must be a tuple of TrajectoryResult")
    others = [quality.result_reference(problem, r, f"reference {i + 1}") for i, r in enumerate(references)]
    guessed = "its warm start (a neighbour's solution flown here)" if isinstance(guess, TrajectoryResult) \
        else "its initial guess" if guess is None else "the given guess"
    own_guess = guess is None
    if isinstance(guess, TrajectoryResult):
        guess = warm_start(problem, guess.frame)
    elif guess is None:
        guess = initial_guess(problem)
    timings = {"guess": time.perf_counter() - start}
    solved = backend(tuning.backend).solve_problem(problem, tuning, guess, keep_folder=keep_folder, extend=extend,
                                                   timers=timers)
    timings.update(solved.timings)
    frame = _result_frame(problem, solved)
    links = problem.system.cable.links
    zero = int(np.argmin(np.abs(frame[TIME].to_numpy())))
    initial = InitialState.from_frame(frame, zero, problem.wind, links)
    start_state = initial if problem.initial == "periodic" else guess.start
    replay_at = time.perf_counter()
    replayed = _replay(problem, tuning, frame, start_state) if check_replay else None
    timings["replay"] = time.perf_counter() - replay_at
    result = TrajectoryResult(problem, tuning, frame, initial, start_state, solved.objective,
                              _objective_parts(problem, tuning, frame), solved.presolve, solved.report,
                              time.perf_counter() - start, replayed, None if extend is None else repr(extend), timings)
    violations = limit_violations(frame, problem.cv_bands, links, replayed)
    violations += extension_violations(extend, frame, replayed)
    if violations:
        raise LimitsViolated(result, violations)

    def again(better: quality.Reference) -> TrajectoryResult:
        return solve_trajectory(problem, tuning, guess=better.start, keep_folder=keep_folder,
                                check_replay=check_replay, extend=extend, timers=timers,
                                references=references, retry=False)
    return quality.gated(result, quality.references_for(result, guess, guessed, own_guess, others),
                         again if retry else None)


@typed_arguments
def with_wind(problem: TrackingProblem, wind) -> TrackingProblem:
    """The same problem in another wind: a path that depends on the wind (the
    constant-airspeed circle) follows it; the solve grid (lead-in included) is kept.

    Parameters
    ----------
    problem : TrackingProblem
        The problem.
    wind : array_like
        The new wind (north, east, down), m/s.

    Returns
    -------
    TrackingProblem
        A validated copy in ``wind``.
    """
    path = problem.path
    if dataclasses.is_dataclass(path) and any(f.name == "wind" for f in dataclasses.fields(path)):
        path = dataclasses.replace(path, wind=tuple(wind))
    return dataclasses.replace(problem, path=path, wind=tuple(wind))


@typed_arguments
def wind_continuation(problem: TrackingProblem, tuning: MPCTuning = MPCTuning(), *,
                      fractions=(0.0, 0.5), check_replay: bool = True) -> list[TrajectoryResult]:
    """Solve ``problem`` by continuation in the wind speed.

    The problem is solved in its wind scaled by each of ``fractions`` in turn
    (:func:`with_wind`), each solve warm-started from the one before, and last
    in its own wind from the last of them.  Local optima matter in the windy
    cases: a solve started from the calmer solution can reach a lower Φ than
    one started from the library's fly-in (``studies/paper_readings``).

    Parameters
    ----------
    problem, tuning : TrackingProblem, MPCTuning
        The problem to solve and how.
    fractions : sequence of float
        Increasing fractions of ``problem.wind`` in [0, 1) solved first.
    check_replay : bool
        Replay every solve through the integrator (and check its limits there).

    Returns
    -------
    list of TrajectoryResult
        One per step, the last for ``problem`` itself.
    """
    steps = [float(f) for f in fractions]
    if not all(0 <= f < 1 for f in steps) or any(b <= a for a, b in zip(steps, steps[1:])):
        raise ScenarioError(f"fractions = {tuple(fractions)!r}: must increase within [0, 1)")
    results, previous = [], None
    for fraction in [*steps, 1.0]:
        step = problem if fraction == 1.0 else with_wind(problem, [fraction * w for w in problem.wind])
        previous = solve_trajectory(step, tuning, guess=previous, check_replay=check_replay)
        results.append(previous)
    return results
