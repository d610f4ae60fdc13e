"""The result cache of ``gekko-tow reproduce``: a solved case is kept, and solved again only
when something that defines it changed.

A case's key is a digest of everything its result depends on: the study it belongs to, the
case's name, its problem and tuning by value (:mod:`gekko_tow.optimisation.archive`: the
system, the path, the wind, the horizon, the limits, every tuning field), the warm start it
is given (its table, bit for bit), the gekko_tow and GEKKO versions, and the source of the
installed package and its studies — so editing the code, even without a new version number,
solves every case again.  Only solved cases are kept: a failure may be the machine's (a time
limit under load), so a failed case is solved again on the next run.

Beside the results the cache keeps what each case and study last cost (wall seconds), from
which the next run's estimates of its remaining time start.
"""
from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import importlib.util
import json
import os
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

import pandas as pd

from ..errors import GekkoTowError
from ..optimisation.archive import problem_to_dict, tuning_to_dict
from ..optimisation.trajectory import TrajectoryResult

KEY_FORMAT = 1   # bump when the key's ingredients change
_COSTS = "costs.json"
_STAMP = "cached.json"


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/gekko_tow/reproduce`` (``~/.cache/gekko_tow/reproduce`` by default).

    Returns
    -------
    pathlib.Path
    """
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "gekko_tow" / "reproduce"


def _version(distribution: str) -> str:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


@lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 of every Python source file of the installed gekko_tow and its studies.

    Returns
    -------
    str
        Hex digest; the same for the same code, wherever it is installed.
    """
    digest = hashlib.sha256()
    for package in ("gekko_tow", "gekko_tow.studies"):
        spec = importlib.util.find_spec(package)
        for folder in sorted(spec.submodule_search_locations or ()):
            root = Path(folder)
            skip = {"studies"} if package == "gekko_tow" else set()  # an editable tree holds no studies/ here
            for path in sorted(p for p in root.rglob("*.py") if not skip & set(p.relative_to(root).parts[:1])):
                digest.update(path.relative_to(root).as_posix().encode())
                digest.update(path.read_bytes())
    return digest.hexdigest()


def _frame_digest(frame: pd.DataFrame) -> str:
    digest = hashlib.sha256(json.dumps(list(map(str, frame.columns))).encode())
    digest.update(pd.util.hash_pandas_object(frame, index=True).to_numpy().tobytes())
    return digest.hexdigest()


def case_key(study: str, case) -> str | None:
    """The digest that names a case's result in the cache.

    Parameters
    ----------
    study : str
        The study's name (``"sec5a"`` …).
    case : Case
        The case (:class:`gekko_tow.reporting.study.Case`).

    Returns
    -------
    str or None
        Hex digest; None if the case cannot be described as data (a path or extension of
        your own that the result archive cannot store), so it cannot be cached.
    """
    try:
        problem = problem_to_dict(case.problem)
        tuning = tuning_to_dict(case.tuning)
    except GekkoTowError:
        return None
    material = {"format": KEY_FORMAT, "study": study, "case": case.name, "problem": problem, "tuning": tuning,
                "guess": None if case.guess is None else _frame_digest(case.guess.frame),
                "started_from": case.started_from, "gekko_tow": _version("gekko_tow"),
                "gekko": _version("gekko"), "code": code_digest()}
    return hashlib.sha256(json.dumps(material, sort_keys=True).encode()).hexdigest()


class ResultCache:
    """Solved cases on disk, by :func:`case_key`, and the measured cost of each case and study.

    Parameters
    ----------
    directory : str or os.PathLike
        Where the cache lives (created when first written).
    reuse : bool
        False (``--fresh``): never read a kept result; solved cases are still written, so the
        next run can re-use them.
    """

    def __init__(self, directory, reuse: bool = True):
        self.directory = Path(directory)
        self.reuse = reuse
        self._costs = self._read_costs()

    def _entry(self, study: str, case, key: str) -> Path:
        return self.directory / study / f"{case.name}-{key[:20]}"

    def get(self, study: str, case) -> tuple[TrajectoryResult, str] | None:
        """The kept result of ``case``, if it has one (and ``reuse``).

        Parameters
        ----------
        study : str
            The study's name.
        case : Case
            The case.

        Returns
        -------
        tuple of (TrajectoryResult, str) or None
            The result and when it was solved (ISO time); None if not kept, not readable or
            not to be re-used.
        """
        key = case_key(study, case)
        if not self.reuse or key is None:
            return None
        entry = self._entry(study, case, key)
        try:
            stamp = json.loads((entry / _STAMP).read_text(encoding="utf-8"))
            if stamp.get("key") != key:
                return None
            return TrajectoryResult.load(entry), stamp.get("solved", "?")
        except (OSError, ValueError, GekkoTowError):
            return None  # absent or damaged: solved again, and written anew

    def put(self, study: str, case, result: TrajectoryResult) -> bool:
        """Keep a solved case (written into a scratch folder, then moved in whole).

        Parameters
        ----------
        study : str
            The study's name.
        case : Case
            The case.
        result : TrajectoryResult
            Its solution.

        Returns
        -------
        bool
            Whether it was kept: not for a case :func:`case_key` cannot describe, nor when the
            cache cannot be written (a full disk costs the next run a solve, not this run).
        """
        key = case_key(study, case)
        if key is None:
            return False
        entry = self._entry(study, case, key)
        try:
            entry.parent.mkdir(parents=True, exist_ok=True)
            scratch = Path(tempfile.mkdtemp(prefix=f".{entry.name}-", dir=entry.parent))
            try:
                result.save(scratch)
                (scratch / _STAMP).write_text(json.dumps(
                    {"key": key, "solved": datetime.datetime.now().isoformat(timespec="seconds")}), encoding="utf-8")
                shutil.rmtree(entry, ignore_errors=True)
                scratch.rename(entry)
            finally:
                shutil.rmtree(scratch, ignore_errors=True)
            self.record(f"case:{study}/{case.name}", result.wall_time_s)
        except (OSError, GekkoTowError):
            return False
        return True

    def _read_costs(self) -> dict:
        try:
            costs = json.loads((self.directory / _COSTS).read_text(encoding="utf-8"))
            return costs if isinstance(costs, dict) else {}
        except (OSError, ValueError):
            return {}

    def cost(self, name: str) -> float | None:
        """What ``name`` last cost, s (``"case:sec5a/free_wind5"``, ``"study:sec5a:quick"`` …), or None.

        Parameters
        ----------
        name : str
            The record's name.

        Returns
        -------
        float or None
        """
        value = self._costs.get(name)
        return float(value) if isinstance(value, (int, float)) and value >= 0 else None

    def record(self, name: str, seconds: float) -> None:
        """Keep what ``name`` cost this time, s (the file is replaced whole).

        Parameters
        ----------
        name : str
            The record's name.
        seconds : float
            Wall time.
        """
        self._costs[name] = float(seconds)
        scratch = self.directory / f".{_COSTS}.{os.getpid()}"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            scratch.write_text(json.dumps(self._costs, indent=1, sort_keys=True), encoding="utf-8")
            scratch.replace(self.directory / _COSTS)
        except OSError:
            scratch.unlink(missing_ok=True)  # an estimate lost, nothing else
