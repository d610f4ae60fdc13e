"""Sweeps: one base scenario solved over a grid or a list of scenario-key values, on dask.distributed.

A sweep file (TOML) names a base tracking scenario and the keys to vary::

    title = "Wind envelope of the 100 m orbit"
    base = "sec5a_wind0_given"     # a shipped scenario, or a .toml path relative to this file
    [set]                          # applied to every case (optional)
    "horizon.duration" = 20.0
    [grid]                         # every combination of these values ...
    wind_speed = [0.0, 5.0, 10.0]
    "path.radius" = [60.0, 100.0]
    # ... or an explicit list instead: [[case]] tables, each giving every varied key
    [map]                          # the two axes of the feasibility / RMS map (default: the first two)
    x = "wind_speed"
    y = "path.radius"
    threshold = 1.0                # m: cells whose best RMS error is larger are crossed out (optional)

A key is ``section.field`` of the scenario file (``path.radius``, ``system.links``,
``limits.airspeed``, ``horizon.duration``, ``tuning.max_iter``, …) or ``wind``; ``wind_speed``
(m/s) and ``wind_from_deg`` (the direction it blows from, degrees clockwise from north: 270 is
the paper's west wind) set ``wind`` by speed and direction; ``cable.length`` (m) cuts the system's
cable to that length, its mass in proportion (the same cable, longer or shorter).  Every case is
built — so checked —
in the driver before any solve; a case the checks reject is a row with status ``rejected``, and
a sweep whose every case is rejected (a misspelt key, say) stops with that error.

Each case is solved and replayed on a worker; its row is appended to ``table.csv`` (flushed and
fsynced) as soon as it finishes, so an interrupted sweep resumes where it stopped: the cases
already in the table are skipped, except those whose worker died.  Statuses: ``ok``,
``limits_violated`` (converged, but the trajectory breaks a limit: not a solution),
``poor_optimum`` (converged within the limits, but clearly worse than a reference: not a
solution either), ``solve_failed``, ``rejected``, ``worker_died`` and ``error`` (an unexpected exception).
"""
from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import re
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

from ..checks import (
    CONNECT_TIMEOUT,
    FILE_BYTES,
    JOBS,
    MAX_CASES,
    PORT,
    TABLE_BYTES,
    FilePath,
    OrNone,
    typed_arguments,
)
from ..errors import (
    LimitsViolated,
    ModelError,
    PoorLocalOptimum,
    ScenarioError,
    ScenarioValueError,
    SolveError,
    WorkerDied,
    shown_path,
)
from ..files import read_text
from ..model.system import check_keys, is_shipped_name, read_toml
from ..model.table import cv_column
from ..optimisation.robust import robust_solve
from ..optimisation.trajectory import TrajectoryResult, solve_trajectory
from ..reporting.jobs import CONNECT_TIMEOUT_S, JobEngine, default_workers, shared_engine_of, worker_name
from ..reporting.summary import integer_counts, summarize
from .scenario import TrackingScenario, scenario_from_dict, scenarios_dir

WIND_SPEED, WIND_FROM = "wind_speed", "wind_from_deg"
CABLE_LENGTH = "cable.length"  # m: the system's cable cut to this length (its mass in proportion)
VIRTUAL = (WIND_SPEED, WIND_FROM, CABLE_LENGTH)  # keys a sweep understands beyond the scenario file's
DEFAULT_WIND_FROM = 270.0  # deg: the paper's winds blow from the west
TABLE, DEFINITION = "table.csv", "sweep.json"
RETRIED = ("worker_died",)  # statuses a resumed sweep solves again: the case was not at fault
BINDING_SLACK = 0.005  # a CV binds when it comes this fraction of its band beyond the optimiser's narrowed band
RESULT_COLUMNS = ("status", "error", "tracking_m2s", "tracking_rms_m", "tracking_max_m", "binding_limits",
                  "worst_excursion_opt_pct", "worst_excursion_replay_pct", "replay_drift_m", "iterations",
                  "wall_time_s", "worker")


@dataclass(frozen=True)
class SweepCase:
    """One case: the values of the varied keys and the scenario they give (None if rejected).

    Parameters
    ----------
    case_id : str
        Stable identifier from the values (the table's ``case`` column).
    values : dict
        Varied key → value, as in the sweep file.
    scenario : TrackingScenario or None
        The built scenario; None when the checks rejected it.
    rejected : str or None
        The one-line reason it was rejected.
    """

    case_id: str
    values: dict
    scenario: TrackingScenario | None
    rejected: str | None = None


@dataclass(frozen=True)
class Sweep:
    """A loaded sweep file.

    Parameters
    ----------
    name : str
        The file's stem.
    title : str
        Its title.
    axes : tuple of str
        The varied keys, in the file's order.
    columns : dict
        Varied key → its column in the table (the key with its SI unit appended).
    cases : tuple of SweepCase
        Every case, in order.
    map_axes : tuple of str or None
        The two keys of the map, or None with fewer than two axes.
    definition : str
        Hash of the base scenario, the fixed keys and the axes: a table written by another
        sweep is refused.
    map_threshold : float or None
        RMS tracking error (m) above which the map crosses a cell out.
    """

    name: str
    title: str
    axes: tuple
    columns: dict
    cases: tuple
    map_axes: tuple | None
    definition: str
    map_threshold: float | None = None

    def on_backend(self, name: str) -> Sweep:
        """Every case solved by back end ``name`` (``gekko-tow sweep --backend``); its table is
        another sweep's, so a table solved by the other back end is not resumed into.

        Parameters
        ----------
        name : {"gekko", "casadi"}

        Returns
        -------
        Sweep
        """
        cases = tuple(case if case.scenario is None else dataclasses.replace(
            case, scenario=dataclasses.replace(case.scenario,
                                               tuning=dataclasses.replace(case.scenario.tuning, backend=name)))
            for case in self.cases)
        return dataclasses.replace(self, cases=cases, definition=f"{self.definition}-{name}")


def _fail(file, detail: str) -> ScenarioError:
    return ScenarioError(f"{file}: {detail}")


def _base_data(folder: Path, file: str, base: Any) -> tuple[dict, str, Path]:
    if not isinstance(base, str) or not base.strip():
        raise _fail(file, f"base = {base!r} is not a shipped scenario name or a .toml path")
    if is_shipped_name(base):
        path = scenarios_dir() / f"{base}.toml"
        if not path.is_file():
            raise _fail(file, f"base = {base!r}: no shipped scenario of that name")
    else:
        path = folder / base
    data = read_toml(path, "scenario", lambda detail: _fail(file, f"base = {base!r}: {shown_path(path)}: {detail}"))
    if "path" not in data:
        raise _fail(file, f"base = {base!r} is not a trajectory-generation scenario (it has no [path])")
    return data, Path(base).stem, Path(str(path)).parent


def _wind(values: Mapping, base_wind: Any) -> list | None:
    """The wind vector a case's wind_speed / wind_from_deg give, or None if it sets neither."""
    if WIND_SPEED not in values and WIND_FROM not in values:
        return None
    w = np.asarray(base_wind, dtype=float)
    horizontal = float(np.hypot(w[0], w[1]))
    speed = values.get(WIND_SPEED, horizontal)
    default_from = math.degrees(math.atan2(-w[1], -w[0])) % 360 if horizontal > 0 else DEFAULT_WIND_FROM
    heading = values.get(WIND_FROM, default_from)
    for key, value in ((WIND_SPEED, speed), (WIND_FROM, heading)):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            raise ScenarioError(f"{key} = {value!r} is not a finite number")
    rad = math.radians(heading)
    return [-speed * math.cos(rad), -speed * math.sin(rad), float(w[2])]


def apply(data: Mapping, values: Mapping) -> dict:
    """A copy of the raw scenario ``data`` with each ``key`` of ``values`` set.

    Parameters
    ----------
    data : Mapping
        A parsed scenario file.
    values : Mapping
        Key (``section.field``, ``wind``, ``wind_speed`` or ``wind_from_deg``) → value;
        ``cable.length`` is left to :func:`with_cable_length`.

    Returns
    -------
    dict
        The changed scenario data.
    """
    for name, given in (("data", data), ("values", values)):
        if not isinstance(given, Mapping):
            raise ScenarioValueError(f"apply.{name}", given, "is not a mapping of scenario keys")
    try:
        out = json.loads(json.dumps(data))
    except (TypeError, ValueError) as err:
        raise ScenarioValueError("apply.data", data, f"is not plain scenario data ({err})") from None
    for key, value in values.items():
        if key in VIRTUAL:
            continue
        section, _, field = key.partition(".")
        if not field:
            out[key] = value
        else:
            table = out.setdefault(section, {})
            if not isinstance(table, dict):
                raise ScenarioError(f"{key}: [{section}] is not a table in the base scenario")
            table[field] = value
    wind = _wind(values, out.get("wind", [0.0, 0.0, 0.0]))
    if wind is not None:
        out["wind"] = wind
    return out


def with_cable_length(scenario: TrackingScenario, length: Any) -> TrackingScenario:
    """The scenario with its system's cable cut to ``length`` m, the cable's mass in proportion.

    Parameters
    ----------
    scenario : TrackingScenario
        A built scenario.
    length : float
        The new unstretched cable length, m (checked like a system file's).

    Returns
    -------
    TrackingScenario
        The same scenario on the changed system (the problem re-checked).

    Raises
    ------
    ScenarioError
        For a length outside the system file's range, or a problem the new cable makes impossible.
    """
    system = scenario.problem.system
    cable = system.cable
    if not isinstance(length, (int, float)) or isinstance(length, bool):
        raise ScenarioError(f"{CABLE_LENGTH} = {length!r} is not a number (m)")
    try:
        changed = dataclasses.replace(cable, length=length)  # the length's own range first
        changed = dataclasses.replace(changed, mass=cable.mass * length / cable.length)
    except ModelError as err:
        raise ScenarioError(f"{CABLE_LENGTH} = {length!r} m: {err}") from None
    problem = dataclasses.replace(scenario.problem, system=dataclasses.replace(system, cable=changed))
    return dataclasses.replace(scenario, problem=problem)


def _unit(key: str) -> str:
    """The table column for a varied key: its SI unit appended where the key does not say it."""
    units = {WIND_SPEED: "m_s", "wind": "m_s", "path.radius": "m", "path.ground_speed": "m_s",
             "path.airspeed": "m_s", "path.altitude": "m", "path.straight_length": "m", "path.length": "m",
             "path.width": "m", "horizon.duration": "s", "horizon.step": "s", "initial.lead_in": "s",
             "limits.airspeed": "m_s", "limits.flight_path_angle": "rad", "limits.heading_rate": "rad_s",
             "limits.tension": "N", "cable.length": "m"}
    return f"{key}_{units[key]}" if key in units else key


def _case_id(values: Mapping) -> str:
    return hashlib.sha1(json.dumps(values, sort_keys=True).encode()).hexdigest()[:10]


def _check_value(file, where: str, key: Any, value: Any) -> None:
    """A varied or fixed value is a TOML scalar or a list of scalars (``wind``, a limit's band)."""
    items = value if isinstance(value, list) else [value]
    if not all(isinstance(v, (bool, int, float, str)) for v in items):
        raise _fail(file, f"{where}.{key} = {value!r} is not a scenario key's value (a number, string, "
                          f"boolean or list of them)")


def load_sweep(source: str | os.PathLike) -> Sweep:
    """Load and check a sweep file; build (and so check) every case's scenario.

    Parameters
    ----------
    source : str or os.PathLike
        The sweep's ``.toml`` file.

    Returns
    -------
    Sweep
        Its cases, each with its scenario or the reason it was rejected.

    Raises
    ------
    ScenarioError
        As :func:`sweep_from_dict`, the message starting with the file.
    """
    FilePath("a sweep file").check("load_sweep.source", source, ScenarioValueError)
    file = Path(source)
    data = read_toml(file, "sweep", lambda detail: _fail(file, detail))
    return sweep_from_dict(data, file.stem, file.parent, where=str(file))


def sweep_from_dict(data: Mapping, name: str, folder: str | os.PathLike = ".", *, where: str | None = None) -> Sweep:
    """A sweep from parsed TOML (or a dict built in Python, as the envelope study does).

    Parameters
    ----------
    data : Mapping
        ``base``, and ``title``, ``set``, ``grid`` or ``case``, ``map`` as in a sweep file.
    name : str
        The sweep's name.
    folder : str or os.PathLike
        Where a relative ``base`` path is taken from.
    where : str, optional
        How errors name the sweep (default ``name``).

    Returns
    -------
    Sweep
        Its cases, each with its scenario or the reason it was rejected.

    Raises
    ------
    ScenarioError
        One line naming the sweep and the key: unknown keys, no axes, a grid and a list
        together, a case that does not give every varied key, a map axis that is not varied,
        or every case rejected (the first case's reason).
    """
    file = where or name
    FilePath("a folder").check("sweep_from_dict.folder", folder, ScenarioValueError)
    if not isinstance(data, Mapping):
        raise _fail(file, f"a sweep must be a table of keys, got {data!r}")
    check_keys("the sweep file", data, ["base"], ["title", "set", "grid", "case", "map"],
               error=lambda detail: _fail(file, detail))
    base, base_name, base_dir = _base_data(Path(folder), file, data["base"])
    fixed = data.get("set", {})
    if not isinstance(fixed, Mapping):
        raise _fail(file, f"[set] must be a table of scenario keys, got {fixed!r}")
    for key, value in fixed.items():
        _check_value(file, "set", key, value)
    if ("grid" in data) == ("case" in data):
        raise _fail(file, "give exactly one of [grid] (every combination) and [[case]] (an explicit list)")
    if "grid" in data:
        grid = data["grid"]
        if not isinstance(grid, Mapping) or not grid:
            raise _fail(file, f"[grid] must be a table of key = [values], got {grid!r}")
        for key, values in grid.items():
            if not isinstance(values, list) or not values:
                raise _fail(file, f"grid.{key} = {values!r} is not a non-empty list of values")
            for value in values:
                _check_value(file, "grid", key, value)
        count = math.prod(len(values) for values in grid.values())
        if count > MAX_CASES:
            sizes = " x ".join(f"{len(v)} {k}" for k, v in grid.items())
            raise _fail(file, f"[grid] has {count} cases ({sizes}), more than {MAX_CASES}, the most a sweep may "
                              f"have: each case is a solve of 20-150 s; split the grid or thin its values")
        axes = tuple(grid)
        combos = [dict(zip(axes, combo)) for combo in itertools.product(*grid.values())]
    else:
        listed = data["case"]
        if not isinstance(listed, list) or not listed or not all(isinstance(c, Mapping) for c in listed):
            raise _fail(file, "[[case]] must be one or more tables of key = value")
        if len(listed) > MAX_CASES:
            raise _fail(file, f"[[case]] lists {len(listed)} cases, more than {MAX_CASES}, the most a sweep may "
                              f"have: each case is a solve of 20-150 s")
        axes = tuple(dict.fromkeys(k for c in listed for k in c))
        for k, c in enumerate(listed, start=1):
            missing = [a for a in axes if a not in c]
            if missing:
                raise _fail(file, f"case {k} does not give {', '.join(missing)}; every case gives every varied key")
            for key, value in c.items():
                _check_value(file, f"case {k}", key, value)
        combos = [dict(c) for c in listed]
    overlap = [a for a in axes if a in fixed]
    if overlap:
        raise _fail(file, f"set.{overlap[0]} is also varied; a key is either set or varied")
    map_axes, threshold = (axes[:2] if len(axes) >= 2 else None), None
    if "map" in data:
        m = data["map"]
        check_keys("[map]", m if isinstance(m, Mapping) else {}, ["x", "y"], ["threshold"],
                   error=lambda detail: _fail(file, detail))
        for which in ("x", "y"):
            if m[which] not in axes:
                raise _fail(file, f"map.{which} = {m[which]!r} is not a varied key; varied: {', '.join(axes)}")
        map_axes = (m["x"], m["y"])
        threshold = m.get("threshold")
        if threshold is not None and not (isinstance(threshold, (int, float)) and not isinstance(threshold, bool)
                                          and math.isfinite(threshold) and threshold > 0):
            raise _fail(file, f"map.threshold = {threshold!r} m is out of range: must be a finite number > 0")
    cases, ids = [], set()
    for values in combos:
        case_id = _case_id(values)
        if case_id in ids:
            raise _fail(file, f"the case {values} appears twice")
        ids.add(case_id)
        try:
            given = {**fixed, **values}
            scenario = scenario_from_dict(apply(base, given), f"{base_name}_{case_id}", base_dir)
            if CABLE_LENGTH in given and isinstance(scenario, TrackingScenario):
                scenario = with_cable_length(scenario, given[CABLE_LENGTH])
        except ScenarioError as err:
            cases.append(SweepCase(case_id, values, None, " ".join(str(err).split())))
            continue
        if not isinstance(scenario, TrackingScenario):
            raise _fail(file, f"base = {data['base']!r} is not a trajectory-generation scenario")
        cases.append(SweepCase(case_id, values, scenario))
    if all(c.scenario is None for c in cases):
        raise _fail(file, f"every case is rejected; the first ({cases[0].values}): {cases[0].rejected}")
    definition = hashlib.sha1(json.dumps([base, fixed, list(axes)], sort_keys=True).encode()).hexdigest()[:12]
    return Sweep(name, str(data.get("title", name)), axes, {a: _unit(a) for a in axes},
                 tuple(cases), map_axes, definition, threshold)


@typed_arguments
def binding_limits(result: TrajectoryResult) -> list[str]:
    """The CV limits a trajectory presses against: ``airspeed_high``, ``heading_rate_low`` …

    A limit binds when its CV, at any time point, reaches the optimiser's narrowed band (the
    true band less ``tuning.band_margin`` of its width) to within BINDING_SLACK of the width.

    Parameters
    ----------
    result : TrajectoryResult
        A solved case.

    Returns
    -------
    list of str
        ``{cv}_{high|low}`` for each binding limit.
    """
    frame, margin = result.frame, result.tuning.band_margin + BINDING_SLACK
    out = []
    for name, band in result.problem.cv_bands.items():
        y = frame[cv_column(name)].to_numpy()
        width = band.high - band.low
        if y.max() >= band.high - margin * width:
            out.append(f"{name}_high")
        if y.min() <= band.low + margin * width:
            out.append(f"{name}_low")
    return out


def _result_row(result: TrajectoryResult) -> dict:
    row = summarize(result)
    return {"tracking_m2s": row["tracking_m2s"], "tracking_rms_m": row["tracking_rms_m"],
            "tracking_max_m": row["tracking_max_m"], "binding_limits": ";".join(binding_limits(result)),
            "worst_excursion_opt_pct": row["worst_excursion_opt_pct"],
            "worst_excursion_replay_pct": row.get("worst_excursion_replay_pct"),
            "replay_drift_m": row.get("replay_drift_m"), "iterations": row["iterations"]}


@typed_arguments
def solve_case(case: SweepCase) -> dict:
    """Solve and replay one case; its table row (without the axes).

    Runs on a dask worker (or anywhere).  Never raises for a case's own failure: a solver
    failure, a limit-breaking trajectory or an unexpected exception become the row's status.

    Parameters
    ----------
    case : SweepCase
        A case whose scenario was built.

    Returns
    -------
    dict
        The result columns (RESULT_COLUMNS).
    """
    start = time.perf_counter()
    row: dict[str, Any] = {"worker": worker_name()}
    try:
        scenario = case.scenario
        result = robust_solve(scenario.problem, scenario.tuning).result if scenario.robust else \
            solve_trajectory(scenario.problem, scenario.tuning)
        row.update(status="ok", error="", **_result_row(result))
    except LimitsViolated as err:
        row.update(status="limits_violated", error=" ".join(str(err).split()), **_result_row(err.result))
    except PoorLocalOptimum as err:
        row.update(status="poor_optimum", error=" ".join(str(err).split()), **_result_row(err.result))
    except SolveError as err:
        row.update(status="solve_failed", error=" ".join(str(err).split()), iterations=err.iterations)
    except Exception as err:  # a bug, not the case's verdict: kept as a row all the same
        row.update(status="error", error=f"{type(err).__name__}: {' '.join(str(err).split())}")
    row["wall_time_s"] = time.perf_counter() - start
    return row


class Table:
    """The sweep's table on disk, appended one fsynced row at a time.

    Constructing it only reads and checks what ``out_dir`` holds; :meth:`create` writes.

    Parameters
    ----------
    out_dir : Path
        The sweep's output directory.
    sweep : Sweep
        The sweep whose rows it holds.

    Raises
    ------
    ScenarioError
        If ``out_dir`` holds the table of a different sweep, a table without its ``sweep.json``,
        a ``sweep.json`` or table that cannot be read, or a table whose rows are not this sweep's columns.
    """

    def __init__(self, out_dir: Path, sweep: Sweep):
        self.path = out_dir / TABLE
        self.definition = out_dir / DEFINITION
        self.columns = ["case", *sweep.columns.values(), *RESULT_COLUMNS]
        self.sweep = sweep
        self.stamp = {"sweep": sweep.name, "definition": sweep.definition, "columns": self.columns}
        fail = lambda detail: ScenarioError(f"{self.definition}: {detail}")  # noqa: E731
        other = (f"{out_dir} holds the table of a different sweep (or of this one before its base, fixed keys or "
                 f"axes changed); give another --out or delete it")
        if os.path.lexists(self.definition):
            try:
                stored = json.loads(read_text(self.definition, "sweep definition", FILE_BYTES, fail))
            except (json.JSONDecodeError, RecursionError) as err:
                raise fail(f"is not a sweep definition (invalid JSON: {err}); give another --out or delete "
                           f"{out_dir}") from None
            if stored != self.stamp:
                raise ScenarioError(other)
        elif os.path.lexists(self.path):
            raise ScenarioError(f"{self.path} has no {DEFINITION} beside it, so it is not known to be this "
                                f"sweep's table; give another --out or delete it")
        if os.path.lexists(self.path):
            self.rows()  # readable, with this sweep's columns

    def create(self) -> str | None:
        """Write ``sweep.json`` and the header, or repair the table: a last row cut mid-line (a crash
        while it was written) is dropped, so that the next row is not glued onto it.

        Returns
        -------
        str or None
            What was repaired, to tell the user.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        temporary = self.definition.with_name(f".{DEFINITION}.tmp")
        temporary.write_text(json.dumps(self.stamp, indent=1), encoding="utf-8")
        temporary.replace(self.definition)
        if not self.path.exists():
            self._write(",".join(self.columns) + "\n")
            return None
        with open(self.path, "rb+") as handle:
            data = handle.read()
            if data.endswith(b"\n"):
                return None
            handle.truncate(data.rfind(b"\n") + 1)
            handle.flush()
            os.fsync(handle.fileno())
        return f"dropped the last row of {self.path}, cut mid-line (a crash while it was written); its case runs again"

    def _write(self, text: str) -> None:
        with open(self.path, "a", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())

    def rows(self) -> pd.DataFrame:
        """Every complete row so far (a line cut short by a crash is ignored)."""
        if not self.path.exists():
            return pd.DataFrame(columns=self.columns)
        fail = lambda detail: ScenarioError(f"{self.path}: {detail}")  # noqa: E731
        text = read_text(self.path, "sweep table", TABLE_BYTES, fail)
        if not text.endswith("\n"):
            text = text[: text.rfind("\n") + 1]
        try:
            lines = list(csv.reader(text.splitlines()))
        except csv.Error as err:
            raise fail(f"is not a sweep table: {err}") from None
        if not lines or lines[0] != self.columns:
            raise fail(f"its header is not this sweep's columns ({', '.join(self.columns[:4])}, …); give another "
                       f"--out or delete it")
        for number, line in enumerate(lines[1:], start=2):
            if len(line) != len(self.columns):
                raise fail(f"line {number} has {len(line)} fields where the header has {len(self.columns)}")
        frame = pd.DataFrame(lines[1:], columns=lines[0]) if len(lines) > 1 else pd.DataFrame(columns=self.columns)
        numeric = [c for c in frame.columns if c not in ("case", "status", "error", "binding_limits", "worker")]
        for column in numeric:
            try:
                frame[column] = pd.to_numeric(frame[column].replace("", np.nan))
            except (TypeError, ValueError):  # a list-valued axis such as wind stays text
                pass
        return integer_counts(frame)

    def latest(self) -> pd.DataFrame:
        """The last row of each case (a case whose worker died has a later row once resumed)."""
        return self.rows().drop_duplicates("case", keep="last").reset_index(drop=True)

    def finished(self) -> set[str]:
        """Cases a resumed sweep skips: in the table with a status that is the case's own."""
        rows = self.rows()
        return set(rows.loc[~rows["status"].isin(RETRIED), "case"])

    def append(self, case: SweepCase, result: Mapping) -> dict:
        """Write one case's row; returns it."""
        row = {"case": case.case_id, **{self.sweep.columns[a]: _cell(case.values[a]) for a in self.sweep.axes},
               **{c: result.get(c, "") for c in RESULT_COLUMNS}}
        line = _csv_line([row[c] for c in self.columns])
        self._write(line)
        return row


_ADDRESS = re.compile(r"(?:(?:tcp|tls)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.\-]*):(\d{1,5})")


def check_scheduler(address: Any) -> str:
    """A dask scheduler's address, ``tcp://HOST:PORT`` (``tls://`` or no scheme too), checked by its form.

    Parameters
    ----------
    address : str
        The address given.

    Returns
    -------
    str
        The address, stripped.

    Raises
    ------
    ScenarioValueError
        Naming ``run_sweep.scheduler``, for anything else.
    """
    match = _ADDRESS.fullmatch(address.strip()) if isinstance(address, str) else None
    if match is None or not PORT.low <= int(match.group(2)) <= PORT.high:
        raise ScenarioValueError("run_sweep.scheduler", address, f"is not a dask scheduler address: must be "
                                 f"tcp://HOST:PORT (or tls://), PORT in [{PORT.low}, {PORT.high}]")
    return address.strip()


def _cell(value: Any) -> Any:
    return json.dumps(value) if isinstance(value, list) else value


def _csv_line(values: list) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(["" if v is None else v for v in values])
    return buffer.getvalue()


def _eta(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m" if seconds >= 3600 else \
        f"{seconds // 60}m{seconds % 60:02d}s"


@dataclass
class _Progress:
    total: int
    skipped: int
    out: Any
    start: float = dataclasses.field(default_factory=time.perf_counter)
    done: int = 0
    failed: int = 0

    def finished(self, case: SweepCase, row: Mapping, running: int) -> None:
        if row["status"] == "ok":
            self.done += 1
        else:
            self.failed += 1
        finished = self.done + self.failed
        remaining = self.total - self.skipped - finished
        elapsed = time.perf_counter() - self.start
        eta = _eta(elapsed / finished * remaining) if finished else "?"
        values = ", ".join(f"{k}={v}" for k, v in case.values.items())
        rms = row.get("tracking_rms_m")
        detail = f"RMS {rms:.3g} m, " if isinstance(rms, float) and math.isfinite(rms) else ""
        print(f"[{self.skipped + finished:>4}/{self.total}] done {self.done}, failed {self.failed}, running "
              f"{running}, queued {remaining - running}, ETA {eta} | {values}: {row['status']} "
              f"({detail}{float(row['wall_time_s']):.1f} s)", file=self.out, flush=True)


@typed_arguments
def run_sweep(sweep: Sweep, out_dir: str | os.PathLike, *, scheduler: str | None = None,
              workers: int | None = None, solve: Callable[[SweepCase], dict] = solve_case,
              out=sys.stdout, connect_timeout: float = CONNECT_TIMEOUT_S) -> pd.DataFrame:
    """Solve every case not yet in ``out_dir``'s table on the job engine (dask.distributed,
    :mod:`gekko_tow.reporting.jobs`); return the whole table.

    Everything is checked before anything is written: the arguments, what ``out_dir`` holds,
    and the scheduler, which must answer within ``connect_timeout``.

    Parameters
    ----------
    sweep : Sweep
        From :func:`load_sweep`.
    out_dir : str or os.PathLike
        Where ``table.csv`` is appended (and resumed from).
    scheduler : str, optional
        Address of an existing dask scheduler (``tcp://host:8786``); by default a local cluster
        of ``workers`` single-threaded worker processes (inside
        :func:`~gekko_tow.reporting.jobs.shared_engine` of as many workers, as in ``gekko-tow
        reproduce``, that one).
    workers : int, optional
        Workers of the local cluster (default: one per core, at most 64), in [1, 64].
    solve : callable
        The case function run on the workers (default :func:`solve_case`).
    out : file
        Where the progress lines go.
    connect_timeout : float
        Seconds to wait for ``scheduler`` to answer, in [0.1, 600].

    Returns
    -------
    pandas.DataFrame
        The table's last row of every case, this run's and earlier runs'.

    Raises
    ------
    ScenarioError
        For a bad argument, an ``out_dir`` holding another sweep's table, or a scheduler that
        does not answer; nothing is written then.
    """
    OrNone(JOBS).check("run_sweep.workers", workers, ScenarioValueError)
    CONNECT_TIMEOUT.check("run_sweep.connect_timeout", connect_timeout, ScenarioValueError)
    if scheduler is not None:
        scheduler = check_scheduler(scheduler)
        if workers is not None:
            raise ScenarioValueError("run_sweep.workers", workers, "sets the local cluster's size; with "
                                     "scheduler = ... the cluster has its own")
    if not callable(solve):
        raise ScenarioValueError("run_sweep.solve", solve, "is not a function of a SweepCase")
    FilePath("a folder").check("run_sweep.out_dir", out_dir, ScenarioValueError)
    out_dir = Path(out_dir)
    table = Table(out_dir, sweep)
    skip = table.finished()
    earlier = len(skip & {c.case_id for c in sweep.cases})
    rejected = [c for c in sweep.cases if c.scenario is None and c.case_id not in skip]
    todo = [c for c in sweep.cases if c.case_id not in skip and c.scenario is not None]
    if not todo:
        _start_table(table, rejected, out)
        _report_start(sweep, table, earlier, rejected, todo, out)
        return table.latest()
    with contextlib.ExitStack() as stack:
        engine = shared_engine_of(workers or default_workers()) if scheduler is None else None
        if engine is None:  # GEKKO's run folders of a local cluster go below out_dir, in .dask
            engine = stack.enter_context(JobEngine(workers, scheduler=scheduler, scratch=out_dir / ".dask",
                                                   connect_timeout=connect_timeout))
        try:
            engine.start()
        except ScenarioValueError as err:
            raise err.renamed({"scheduler": "run_sweep.scheduler"}) from None
        _start_table(table, rejected, out)
        _report_start(sweep, table, earlier, rejected, todo, out)
        print(f"solving on {engine.where}", file=out, flush=True)
        progress = _Progress(len(sweep.cases), len(sweep.cases) - len(todo), out)
        with engine.batch() as batch:
            for case in todo:
                batch.submit(solve, case, tag=case)
            for job in batch:
                try:
                    row = job.result()
                except WorkerDied:
                    row = {"status": "worker_died", "error": "the worker solving this case died", "wall_time_s": 0.0}
                except Exception as err:  # anything else the engine raises for one case
                    row = {"status": "error", "error": f"{type(err).__name__}: {err}", "wall_time_s": 0.0}
                table.append(job.tag, row)
                progress.finished(job.tag, row, engine.running())
    return table.latest()


def _start_table(table: Table, rejected: list, out) -> None:
    """The table's files, repaired if a crash cut its last row, and the rows of the cases the checks rejected."""
    repaired = table.create()
    if repaired:
        print(repaired, file=out, flush=True)
    for case in rejected:
        table.append(case, {"status": "rejected", "error": case.rejected, "wall_time_s": 0.0})


def _report_start(sweep: Sweep, table: Table, earlier: int, rejected: list, todo: list, out) -> None:
    print(f"sweep {sweep.name}: {len(sweep.cases)} cases, {earlier} already in {table.path}, {len(rejected)} "
          f"rejected by the checks, {len(todo)} to solve", file=out, flush=True)
