"""Plain-data forms of a trajectory result's parts, for :meth:`TrajectoryResult.save` / ``load``.

Each ``*_to_dict`` writes only numbers, strings, booleans, None, lists and dicts, field by
field, so the JSON holds values and never a live object (a GEKKO model, a function, a numpy
array); each ``*_from_dict`` rebuilds the object through its own constructor, which checks it
again.  Floats survive exactly (JSON writes their shortest round-tripping repr).  The system
is stored by value, so a result stays readable when the model files change.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..errors import ScenarioError
from ..model.fitted import FourierPath, SplinePath, WaypointPath
from ..model.forces import CableModel
from ..model.path_types import PATH_TYPES
from ..model.state import CableState, InitialState
from ..model.system import TowSystem, system_from_dict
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
    return InitialState(np.array(data["mothership_position"], dtype=float),
                        np.array(data["mothership_air_velocity"], dtype=float),
                        CableState(np.array(data["cable_positions"], dtype=float).reshape(-1, 3),
                                   np.array(data["cable_velocities"], dtype=float).reshape(-1, 3)))


def report_to_dict(report: SolveReport) -> dict:
    """Iterations, times, objective, status and run folder of one solve."""
    return _init_fields(report)


def report_from_dict(data: Mapping) -> SolveReport:
    """Inverse of :func:`report_to_dict`."""
    return SolveReport(**data)


def replay_to_dict(report: ReplayReport) -> dict:
    """The replay's verdicts (drifts, excursions, tracking); its table is stored beside, as CSV."""
    return {f.name: _plain(getattr(report, f.name)) if f.name != "excursions" else dict(report.excursions)
            for f in dataclasses.fields(report) if f.name != "frame"}


def replay_from_dict(data: Mapping, frame: pd.DataFrame) -> ReplayReport:
    """Inverse of :func:`replay_to_dict`, given the replay's table."""
    return ReplayReport(frame=frame, **{k: _tuples(v) for k, v in data.items()})
