"""Plain-data forms of a saved result's parts, for :meth:`TrajectoryResult.save` / ``load`` and
:meth:`FlightResult.save` / ``load`` (:func:`save_flight`, :func:`load_flight`).

Each ``*_to_dict`` writes only numbers, strings, booleans, None, lists and dicts, field by
field, so the JSON holds values and never a live object (a GEKKO model, a function, a numpy
array); each ``*_from_dict`` rebuilds the object through its own constructor, which checks it
again.  Floats survive exactly (JSON writes their shortest round-tripping repr).  The system
is stored by value, so a result stays readable when the model files change.

Reading back trusts nothing: every value is checked for its type (a string where a number
belongs is refused, not converted), and each table is written with its SHA-256, row count and
columns (:func:`write_table`), which :func:`read_table` verifies, so a cut or edited table is a
:class:`~gekko_tow.errors.ResultFileError` and never a silent NaN.
"""
from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..checks import TABLE_BYTES, FilePath
from ..errors import ResultFileError, ScenarioError, ScenarioValueError, shown_path
from ..files import read_bytes, read_text
from ..model.fitted import FourierPath, SplinePath, WaypointPath
from ..model.forces import CableModel
from ..model.path_types import PATH_TYPES
from ..model.state import CableState, InitialState
from ..model.system import Band, TowSystem, system_from_dict
from ..model.table import TIME, cv_column
from ..simulation.replay import ReplayReport
from .problem import MPCTuning, TrackingProblem
from .report import SolveReport

_SYSTEM_PARTS = ("mothership", "drogue", "cable", "atmosphere")
# A waypoint path is stored as the curve fitted to its file (by value: the file may be gone).
_STORED_PATHS = {**{k: v for k, v in PATH_TYPES.items() if v is not WaypointPath},
                 "fourier_series": FourierPath, "cubic_spline": SplinePath}


def _plain(value: Any) -> Any:
    """A field value as JSON data: tuples and arrays become lists, numpy scalars Python numbers."""
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    raise ScenarioError(f"cannot store {type(value).__name__} {value!r} as data")


def _tuples(value: Any) -> Any:
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


def _init_fields(obj) -> dict:
    return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.init}


def system_to_dict(system: TowSystem) -> dict:
    """The system in the shape of a model file (one table per part, bands as [low, high]), and its name."""
    data = {"name": system.name}
    for part in _SYSTEM_PARTS:
        data[part] = _init_fields(getattr(system, part))
    data["limits"] = {f.name: [getattr(system.limits, f.name).low, getattr(system.limits, f.name).high]
                      for f in dataclasses.fields(system.limits)}
    return data


def _system_from_data(data: Mapping) -> TowSystem:
    """Inverse of :func:`system_to_dict`."""
    return system_from_dict({k: v for k, v in data.items() if k != "name"}, data["name"])


def path_to_dict(path) -> dict:
    """``{"type": name, **constructor arguments}``; a waypoint path as the curve fitted to its file."""
    if isinstance(path, WaypointPath):
        path = path._curve  # the path it describes, independent of the file
    names = {cls: name for name, cls in _STORED_PATHS.items()}
    if type(path) not in names:
        raise ScenarioError(f"path {type(path).__name__} cannot be stored: only the types of "
                            f"gekko_tow.model.path_types.PATH_TYPES can ({', '.join(PATH_TYPES)})")
    return {"type": names[type(path)], **_init_fields(path)}


def path_from_dict(data: Mapping):
    """Inverse of :func:`path_to_dict` (a waypoint path comes back as its fitted curve)."""
    arguments = {k: _tuples(v) for k, v in data.items() if k != "type"}
    return _STORED_PATHS[data["type"]](**arguments)


_PROBLEM_PARTS = {"system": (system_to_dict, _system_from_data), "path": (path_to_dict, path_from_dict),
                  "cable_model": (_init_fields, lambda data: CableModel(**data))}


def problem_to_dict(problem: TrackingProblem) -> dict:
    """Every argument of the problem: the system and path by value, the others (wind, horizon, limits,
    start) as numbers, strings and lists."""
    return {f.name: _PROBLEM_PARTS[f.name][0](getattr(problem, f.name)) if f.name in _PROBLEM_PARTS
            else _plain(getattr(problem, f.name)) for f in dataclasses.fields(problem) if f.init}


def problem_from_dict(data: Mapping) -> TrackingProblem:
    """Inverse of :func:`problem_to_dict`."""
    return TrackingProblem(**{k: _PROBLEM_PARTS[k][1](v) if k in _PROBLEM_PARTS else _tuples(v)
                              for k, v in data.items()})


def tuning_to_dict(tuning: MPCTuning) -> dict:
    """Every tuning field (solver options as a list of strings)."""
    return _init_fields(tuning)


def tuning_from_dict(data: Mapping) -> MPCTuning:
    """Inverse of :func:`tuning_to_dict`."""
    return MPCTuning(**data)


def state_to_dict(state: InitialState) -> dict:
    """Mothership position and air velocity, joint positions and velocities, as nested lists."""
    return {"mothership_position": _plain(state.mothership_position),
            "mothership_air_velocity": _plain(state.mothership_air_velocity),
            "cable_positions": _plain(state.cable.positions), "cable_velocities": _plain(state.cable.velocities)}


def state_from_dict(data: Mapping) -> InitialState:
    """Inverse of :func:`state_to_dict`."""
    _expect_keys("state", data, ("mothership_position", "mothership_air_velocity", "cable_positions",
                                 "cable_velocities"))
    for key in ("mothership_position", "mothership_air_velocity"):
        if len(_expect(f"state.{key}", data[key], "numbers")) != 3:
            raise TypeError(f"state.{key} = {_shown(data[key])} is not 3 numbers (n, e, d)")
    for key in ("cable_positions", "cable_velocities"):
        rows = data[key]
        if not isinstance(rows, list) or not rows or not all(_KINDS["numbers"](r) and len(r) == 3 for r in rows):
            raise TypeError(f"state.{key} = {_shown(rows)} is not a list of (n, e, d) rows of 3 numbers")
    return InitialState(np.array(data["mothership_position"], dtype=float),
                        np.array(data["mothership_air_velocity"], dtype=float),
                        CableState(np.array(data["cable_positions"], dtype=float).reshape(-1, 3),
                                   np.array(data["cable_velocities"], dtype=float).reshape(-1, 3)))


def report_to_dict(report: SolveReport) -> dict:
    """Iterations, times, objective, status and run folder of one solve."""
    return _init_fields(report)


def report_from_dict(data: Mapping) -> SolveReport:
    """Inverse of :func:`report_to_dict`, every field checked for its type."""
    return SolveReport(**check_plain(SolveReport, data, "report"))


def replay_to_dict(report: ReplayReport) -> dict:
    """The replay's verdicts (drifts, excursions, tracking); its table is stored beside, as CSV."""
    return {f.name: _plain(getattr(report, f.name)) if f.name != "excursions" else dict(report.excursions)
            for f in dataclasses.fields(report) if f.name != "frame"}


def replay_from_dict(data: Mapping, frame: pd.DataFrame) -> ReplayReport:
    """Inverse of :func:`replay_to_dict`, given the replay's table; every field checked for its type."""
    data = check_plain(ReplayReport, data, "replay", skip=("frame",))
    return ReplayReport(frame=frame, **{k: _tuples(v) for k, v in data.items()})


# ---- Checking what is read back ----
def _shown(value: Any) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:59] + "…"


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_KINDS = {  # what a JSON value must be, by name
    "number": _is_number,
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "text": lambda v: isinstance(v, str),
    "text or null": lambda v: v is None or isinstance(v, str),
    "numbers": lambda v: isinstance(v, list) and all(_is_number(x) for x in v),
    "number table": lambda v: isinstance(v, dict) and all(isinstance(k, str) and _is_number(x) for k, x in v.items()),
}
_ANNOTATIONS = {float: "number", int: "integer", str: "text", str | None: "text or null", tuple: "numbers",
                dict: "number table"}


def _expect(where: str, value: Any, kind: str) -> Any:
    """``value`` if it is of ``kind`` (see _KINDS); else a TypeError naming ``where``."""
    if not _KINDS[kind](value):
        raise TypeError(f"{where} = {_shown(value)} is not {'an' if kind[0] in 'aeiou' else 'a'} {kind}"
                        if kind not in ("numbers", "number table") else
                        f"{where} = {_shown(value)} is not a {'list' if kind == 'numbers' else 'table'} of numbers")
    return value


def _expect_keys(where: str, data: Any, keys) -> None:
    if not isinstance(data, Mapping):
        raise TypeError(f"{where} = {_shown(data)} is not a table")
    missing, unknown = [k for k in keys if k not in data], [k for k in data if k not in keys]
    if missing or unknown:
        raise KeyError(f"{where}: {'missing' if missing else 'unknown'} key {(missing or unknown)[0]!r}")


def check_plain(cls: type, data: Any, where: str, skip: tuple = ()) -> dict:
    """``data`` as the fields of the dataclass ``cls``: exactly its fields (those with defaults may be
    absent), each of the JSON kind its annotation says (float a number, int an integer, str text …).

    Parameters
    ----------
    cls : type
        A dataclass of plain fields (SolveReport, ReplayReport).
    data : Any
        The parsed JSON.
    where : str
        How errors name it.
    skip : tuple of str
        Fields stored elsewhere (a table).

    Returns
    -------
    dict
        ``data``, checked.

    Raises
    ------
    TypeError, KeyError
        Naming the key and the value.
    """
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.name not in skip]
    required = [f.name for f in fields if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    _expect_keys(where, {k: v for k, v in data.items() if k in required} if isinstance(data, Mapping) else data,
                 required)
    names = {f.name for f in fields}
    unknown = [k for k in data if k not in names]
    if unknown:
        raise KeyError(f"{where}: unknown key {unknown[0]!r}")
    for name, value in data.items():
        hint = hints[name]
        kind = _ANNOTATIONS.get(hint if not isinstance(hint, types.GenericAlias) else typing.get_origin(hint))
        if kind is not None:
            _expect(f"{where}.{name}", value, kind)
    return dict(data)


def check_result_values(data: Mapping) -> None:
    """The scalar parts of a saved result's JSON: numbers, tables of numbers, text.

    Parameters
    ----------
    data : Mapping
        The parsed ``result.json``.

    Raises
    ------
    TypeError
        Naming the key and the value.
    """
    for key, kind in (("objective", "number"), ("wall_time_s", "number"), ("objective_parts", "number table"),
                      ("timings", "number table"), ("extension", "text or null")):
        _expect(key, data[key], kind)


def write_table(frame: pd.DataFrame, path: Path) -> dict:
    """Write ``frame`` as CSV to ``path`` (through a temporary file, so a crash leaves no half table).

    Parameters
    ----------
    frame : pandas.DataFrame
        The table.
    path : Path
        Where.

    Returns
    -------
    dict
        Its stamp for result.json: ``file``, ``sha256`` of the bytes written, ``rows``, ``columns``.
    """
    data = frame.to_csv(index=False).encode("utf-8")
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        temporary.write_bytes(data)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
    return {"file": path.name, "sha256": hashlib.sha256(data).hexdigest(), "rows": len(frame),
            "columns": [str(c) for c in frame.columns]}


def read_table(folder: Path, stamp: Any, text: tuple = (), index: str = "result.json") -> pd.DataFrame:
    """The table ``stamp`` (from :func:`write_table`) describes, verified against it.

    Parameters
    ----------
    folder : Path
        The saved result's folder.
    stamp : dict
        ``file``, ``sha256``, ``rows``, ``columns``.
    text : tuple of str
        Columns that hold text (a flight's step ``status``), read as written (an empty text is
        no NaN); every other column must be numeric.
    index : str
        The file that holds ``stamp``, as errors name it.

    Returns
    -------
    pandas.DataFrame
        The table, its floats read back to the last bit, every column numeric.

    Raises
    ------
    ResultFileError
        For a missing, oversize, cut or changed table, naming it.
    """
    _expect_keys("table", stamp, ("file", "sha256", "rows", "columns"))
    name = _expect("table.file", stamp["file"], "text")
    if Path(name).name != name or name.startswith("."):
        raise TypeError(f"table.file = {_shown(name)} is not a file name in the result's folder")
    path = folder / name
    data = read_bytes(path, "saved table", TABLE_BYTES, lambda detail: ResultFileError(f"{shown_path(path)}: {detail}"))
    if hashlib.sha256(data).hexdigest() != stamp["sha256"]:
        raise ResultFileError(f"{shown_path(path)}: its SHA-256 differs from the one save() recorded in {index}: "
                              f"the table was cut or changed ({len(data)} bytes)")
    if stamp["columns"] == [] and stamp["rows"] == 0 and data.strip() == b"":
        return pd.DataFrame()  # a table with no columns (a flight stopped before its first step)
    # round_trip: the floats read back are the ones written (pandas' default parser may differ in the last bit)
    frame = pd.read_csv(io.BytesIO(data), float_precision="round_trip",
                        converters={c: str for c in text if c in stamp["columns"]})
    if len(frame) != stamp["rows"]:
        raise ResultFileError(f"{shown_path(path)}: {len(frame)} rows where {index} records {_shown(stamp['rows'])}")
    if list(frame.columns) != stamp["columns"]:
        raise ResultFileError(f"{shown_path(path)}: its columns ({', '.join(map(str, frame.columns[:3]))}, …) are "
                              f"not the ones {index} records ({_shown(stamp['columns'])})")
    words = [c for c in frame.columns if c not in text and not pd.api.types.is_numeric_dtype(frame[c])]
    if words:
        raise ResultFileError(f"{shown_path(path)}: column {words[0]} holds text where numbers belong")
    return frame


# ---- A flight through the plant (FlightResult.save / load) ----
FLIGHT_FORMAT, FLIGHT_VERSION = "gekko_tow.FlightResult", 1
FLIGHT_CSV, STEPS_CSV, FLIGHT_JSON = "flight.csv", "steps.csv", "flight.json"
_STEP_TEXT = ("status",)  # the steps table's one text column
_FLIGHT_COLUMNS = (TIME, "tracking_error_m")  # what every flown table has
_STEP_COLUMNS = (TIME, "solve_time_s", "solver_time_s", "iterations", "status", "fallback")


def saved_folder(owner: str, method: str, directory) -> Path:
    """``directory`` of ``owner.method`` (``"FlightResult"``, ``"save"``) as a path, refused in one line if not one."""
    return Path(FilePath("a folder").check(f"{owner}.{method}.directory", directory, ScenarioValueError))


def open_saved_folder(folder: Path, index: str) -> None:
    """Make ``folder`` ready for a save: a directory (created), its index file ``index`` removed
    first, so that the old tables' stamps never describe the new tables."""
    if folder.exists() and not folder.is_dir():
        raise ResultFileError(f"{folder}: exists and is not a directory; save() writes a folder")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / index).unlink(missing_ok=True)


def write_index(folder: Path, index: str, data: dict) -> None:
    """Write a save's index file last, through a temporary name: an interrupted save is never loaded."""
    temporary = folder / f".{index}.tmp"
    temporary.write_text(json.dumps(data, indent=1, ensure_ascii=False), encoding="utf-8")
    temporary.replace(folder / index)


def read_index(folder: Path, index: str, what: str, title: str, form: str, version: int):
    """A saved folder's index file read carefully and its format and version checked.

    Returns ``(data, fail)``: the index as a dict, and ``fail(detail)``, the one-line
    ResultFileError naming the index file, for the caller's own checks.  ``what`` names the
    file (``"saved result"``), ``title`` what the index must be (``"saved trajectory result"``).
    """
    path = folder / index
    fail = lambda detail: ResultFileError(f"{shown_path(path)}: {detail}")  # noqa: E731
    try:
        data = json.loads(read_text(path, what, TABLE_BYTES, fail))
    except (json.JSONDecodeError, RecursionError) as err:
        raise fail(f"not a {title} (invalid JSON: {err})") from None
    if not isinstance(data, dict) or data.get("format") != form or data.get("version") != version:
        raise fail(f"not a {title} of format {form!r} version {version}")
    return data, fail


def save_flight(flight, directory) -> Path:
    """Write a :class:`~gekko_tow.optimisation.closed_loop.FlightResult` into ``directory``.

    ``flight.csv`` (the plant on its 0.1 s grid), ``steps.csv`` (one row per control step) and
    ``flight.json``: the label, the limits checked, the control step, why it stopped, ``info``, and
    each table's SHA-256, rows and columns.  Every file goes through a temporary name, flight.json
    last, so an interrupted save is never loaded (the same care as :meth:`TrajectoryResult.save`).

    Parameters
    ----------
    flight : FlightResult
        The flight.
    directory : str or os.PathLike
        Where (created if needed; the files of an earlier save are replaced).

    Returns
    -------
    pathlib.Path
        The directory.

    Raises
    ------
    ResultFileError
        If ``directory`` exists and is not a directory, or cannot be written.
    """
    folder = saved_folder("FlightResult", "save", directory)
    try:
        open_saved_folder(folder, FLIGHT_JSON)
        data = {"format": FLIGHT_FORMAT, "version": FLIGHT_VERSION,
                "tables": {"flight": write_table(flight.flight, folder / FLIGHT_CSV),
                           "steps": write_table(flight.steps, folder / STEPS_CSV)},
                "label": flight.label, "step": _plain(flight.step), "stopped": flight.stopped,
                "bands": {name: [_plain(b.low), _plain(b.high)] for name, b in flight.bands.items()},
                "info": {str(k): _plain(v) for k, v in flight.info.items()}}
        write_index(folder, FLIGHT_JSON, data)
    except OSError as err:
        raise ResultFileError(f"{folder}: cannot save the flight: {err.strerror or err}") from None
    return folder


def load_flight(directory) -> dict:
    """The fields of the flight :func:`save_flight` wrote into ``directory``, every one checked.

    Guarantees as :meth:`TrajectoryResult.load`'s: the format and version are this package's;
    each table's SHA-256, rows and columns are the ones recorded; every value has its type; each
    band has low < high; the flight has ``time_s``, ``tracking_error_m`` and a column for each
    band, the steps table the columns every step records.

    Parameters
    ----------
    directory : str or os.PathLike
        The folder :func:`save_flight` wrote.

    Returns
    -------
    dict
        ``label``, ``flight``, ``steps``, ``bands``, ``step``, ``stopped``, ``info``: the
        arguments of :class:`~gekko_tow.optimisation.closed_loop.FlightResult`.

    Raises
    ------
    ResultFileError
        One line naming the file and what is wrong.
    """
    folder = saved_folder("FlightResult", "load", directory)
    data, fail = read_index(folder, FLIGHT_JSON, "saved flight", "saved flight", FLIGHT_FORMAT, FLIGHT_VERSION)
    try:
        _expect_keys("flight.json", data, ("format", "version", "tables", "label", "step", "stopped", "bands", "info"))
        _expect_keys("tables", data["tables"], ("flight", "steps"))
        label, stopped = _expect("label", data["label"], "text"), _expect("stopped", data["stopped"], "text or null")
        step = _expect("step", data["step"], "number")
        if not (np.isfinite(step) and step > 0):
            raise ValueError(f"step = {step!r} is not a control step > 0 s")
        if not isinstance(data["bands"], dict):
            raise TypeError(f"bands = {_shown(data['bands'])} is not a table")
        bands = {}
        for name, band in data["bands"].items():
            if len(_expect(f"bands.{name}", band, "numbers")) != 2:
                raise TypeError(f"bands.{name} = {_shown(band)} is not [low, high]")
            bands[name] = Band(*band)
        info = data["info"]
        if not isinstance(info, dict) or not all(v is None or isinstance(v, (str, bool)) or _is_number(v)
                                                 for v in info.values()):
            raise TypeError(f"info = {_shown(info)} is not a table of numbers, texts, booleans and nulls")
        flown = read_table(folder, data["tables"]["flight"], index=FLIGHT_JSON)
        steps = read_table(folder, data["tables"]["steps"], text=_STEP_TEXT, index=FLIGHT_JSON)
    except ResultFileError:
        raise
    except (KeyError, TypeError, ValueError) as err:  # ModelError (a band) is a ValueError
        detail = err.args[0] if isinstance(err, KeyError) and err.args else err
        raise fail(f"damaged saved flight: {' '.join(str(detail).split())}") from None
    needed = [*_FLIGHT_COLUMNS, *(cv_column(name) for name in bands)] if len(flown.columns) else []
    missing = [c for c in needed if c not in flown.columns]
    missing += [c for c in _STEP_COLUMNS if len(steps.columns) and c not in steps.columns]
    if missing:
        raise fail(f"its tables lack column {missing[0]}, which every flight records")
    return {"label": label, "flight": flown, "steps": steps, "bands": bands, "step": float(step),
            "stopped": stopped, "info": dict(info)}
