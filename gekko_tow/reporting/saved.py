"""What a folder of ``gekko-tow`` output holds: a saved trajectory result or saved flights, loaded.

``gekko-tow solve`` writes a saved result (``result.json`` beside its tables), ``gekko-tow fly``
one saved flight per subfolder (``flight.json`` beside its tables); :meth:`TrajectoryResult.save`
and :meth:`FlightResult.save` write the same.  :func:`load_saved` takes any of these folders,
so a command that reads results (``animate``) needs no option saying which kind it was given.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import ResultFileError, ScenarioValueError, shown_path
from ..optimisation.archive import FLIGHT_JSON
from ..optimisation.closed_loop import FlightResult
from ..optimisation.trajectory import _RESULT_JSON as RESULT_JSON  # TrajectoryResult.save's index
from ..optimisation.trajectory import TrajectoryResult


def load_saved(folder) -> dict[str, TrajectoryResult | FlightResult]:
    """Every result saved in ``folder``: itself, or (a ``fly`` folder) its subfolders that hold a flight.

    Parameters
    ----------
    folder : str or os.PathLike
        The output folder of ``gekko-tow solve`` or ``fly``, or a folder :meth:`TrajectoryResult.save`
        or :meth:`FlightResult.save` wrote.

    Returns
    -------
    dict
        Name → result (a TrajectoryResult or a FlightResult), each loaded and checked; the name
        is the folder's own for a result saved in ``folder`` itself, the subfolder's for a flight.

    Raises
    ------
    ResultFileError
        One line naming the folder (or the file) and why: no such folder, not a folder, nothing
        saved in it, or a saved file that is damaged.
    """
    if not isinstance(folder, (str, os.PathLike)) or not str(folder).strip() or "\0" in str(folder):
        raise ScenarioValueError("load_saved.folder", folder, "is not a path to a folder")
    path = Path(folder)
    if not path.exists():
        raise ResultFileError(f"{shown_path(path)}: no such folder")
    if not path.is_dir():
        raise ResultFileError(f"{shown_path(path)}: is not a folder; give the output folder of gekko-tow solve or fly")
    name = path.resolve().name or "result"
    found: dict[str, TrajectoryResult | FlightResult] = {}
    if (path / RESULT_JSON).exists():
        found[name] = TrajectoryResult.load(path)
    if (path / FLIGHT_JSON).exists():
        found[name if name not in found else f"{name}_flight"] = FlightResult.load(path)
    if not found:
        try:
            flights = sorted(p for p in path.iterdir() if p.is_dir() and (p / FLIGHT_JSON).exists())
        except OSError as err:
            raise ResultFileError(f"{shown_path(path)}: cannot read the folder: {err.strerror or err}") from None
        found = {p.name: FlightResult.load(p) for p in flights}
    if not found:
        raise ResultFileError(f"{shown_path(path)}: holds no saved result ({RESULT_JSON}) and no saved flight "
                              f"({FLIGHT_JSON}, or a subfolder with one): give the output folder of gekko-tow solve "
                              f"or fly")
    return found
