"""The physical description of a towed-cable system, and loading it from human-edited TOML files.

Every value is checked when its dataclass is built, so a bad model file fails at load time with
a message naming the field, instead of surfacing later as a solver that does not converge.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, ClassVar

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

from ..checks import (
    AIR_DENSITY,
    AREA,
    CABLE_DIAMETER,
    CABLE_LENGTH,
    COEFFICIENT,
    DRAG,
    FILE_BYTES,
    GRAVITY,
    LINKS,
    MASS,
    SPAN,
    SPEED_OF_SOUND,
    YOUNGS_MODULUS,
    Real,
    check_fields,
    checked,
)
from ..errors import ModelError, ModelFileError, ModelValueError
from ..files import read_text

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

__all__ = [
    "Atmosphere", "Band", "Cable", "Drogue", "Limits", "Mothership", "TowSystem", "available_systems",
    "load_system", "system_from_dict",
]


class _Checked:
    """Applies each field's rule at construction, storing the normalised value (ints as floats)."""

    _section: ClassVar[str]

    def __post_init__(self) -> None:
        check_fields(self, self._section, ModelValueError)


@dataclass(frozen=True)
class Atmosphere(_Checked):
    """Constant atmosphere; the paper gives none, the shipped file documents our choice."""

    _section: ClassVar[str] = "atmosphere"
    air_density: float = checked(AIR_DENSITY)
    gravity: float = checked(GRAVITY)
    speed_of_sound: float = checked(SPEED_OF_SOUND)


@dataclass(frozen=True)
class _Body(_Checked):
    """What the mothership and the drogue share in Table 1: mass and wing (lift, drag, area)."""

    mass: float = checked(MASS)
    lift_coefficient: float = checked(COEFFICIENT)
    drag_coefficient: float = checked(DRAG)
    wing_area: float = checked(AREA)


@dataclass(frozen=True)
class Mothership(_Body):
    """The towing UAV (paper Table 1)."""

    _section: ClassVar[str] = "mothership"
    wing_span: float = checked(SPAN)


@dataclass(frozen=True)
class Drogue(_Body):
    """The towed body at the cable's end (paper Table 1)."""

    _section: ClassVar[str] = "drogue"
    diameter: float = checked(SPAN)


@dataclass(frozen=True)
class Cable(_Checked):
    """The elastic cable, discretised into ``links`` equal lumped-mass links (paper Section II)."""

    _section: ClassVar[str] = "cable"
    mass: float = checked(MASS)
    length: float = checked(CABLE_LENGTH)
    youngs_modulus: float = checked(YOUNGS_MODULUS)
    diameter: float = checked(CABLE_DIAMETER)
    links: int = checked(LINKS)

    @property
    def area(self) -> float:
        """Cross-section area, m^2."""
        return math.pi * self.diameter ** 2 / 4

    @property
    def axial_stiffness(self) -> float:
        """E·A, N: the force that would double the cable's length."""
        return self.youngs_modulus * self.area

    @property
    def link_length(self) -> float:
        """Unstretched length of one link, m."""
        return self.length / self.links

    @property
    def link_mass(self) -> float:
        """Mass lumped at each joint, kg."""
        return self.mass / self.links

    @property
    def link_stiffness(self) -> float:
        """Spring constant of one link, E·A / link_length, N/m."""
        return self.axial_stiffness / self.link_length


@dataclass(frozen=True)
class Band(_Checked):
    """A closed interval [low, high] for a constrained variable."""

    _section: ClassVar[str] = "band"
    low: float = checked(Real())
    high: float = checked(Real())

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.low < self.high:
            raise ModelValueError(self._section, [self.low, self.high],
                                  "is out of range: must have low < high")


@dataclass(frozen=True)
class Limits:
    """Operating limits of the mothership (and cable tension), paper Section IV."""

    airspeed: Band
    flight_path_angle: Band
    heading_rate: Band
    tension: Band

    _UNITS: ClassVar[dict[str, str]] = {
        "airspeed": "m/s", "flight_path_angle": "rad", "heading_rate": "rad/s", "tension": "N",
    }

    @classmethod
    def unit(cls, name: str) -> str:
        """The unit of a limited quantity: ``"airspeed"`` → m/s; ``"tension2"`` (link 2) → N."""
        return cls._UNITS[name.rstrip("0123456789")]

    def __post_init__(self) -> None:
        for name in self._UNITS:
            band = getattr(self, name)
            if not isinstance(band, Band):
                raise ModelValueError(f"limits.{name}", band, "is not a Band")
        self._require("airspeed", self.airspeed.low > 0, "low must be > 0")
        self._require("tension", self.tension.low >= 0, "low must be >= 0")
        fpa = self.flight_path_angle
        self._require("flight_path_angle", -math.pi / 2 < fpa.low and fpa.high < math.pi / 2,
                      "must lie within (-pi/2, pi/2)")

    def _require(self, name: str, ok: bool, rule: str) -> None:
        if not ok:
            band = getattr(self, name)
            raise ModelValueError(f"limits.{name}", [band.low, band.high],
                                  f"is out of range: {rule}", self._UNITS[name])


_PARTS: dict[str, type] = {
    "mothership": Mothership, "drogue": Drogue, "cable": Cable,
    "atmosphere": Atmosphere, "limits": Limits,
}


@dataclass(frozen=True)
class TowSystem:
    """Everything physical the models need: one mothership, cable, drogue, atmosphere and limits.

    Usually loaded with :func:`load_system`; every part validates its fields when built.

    Parameters
    ----------
    name : str
        What the system is called (a loaded file's stem).
    mothership : Mothership
        The towing UAV (Table 1).
    drogue : Drogue
        The towed body (Table 1).
    cable : Cable
        The elastic cable and its number of links.
    atmosphere : Atmosphere
        Constant air density, gravity and speed of sound.
    limits : Limits
        The mothership's operating bands and the cable's tension band (Section IV).

    Raises
    ------
    ModelValueError
        For a missing name or a part of the wrong type.
    """

    name: str
    mothership: Mothership
    drogue: Drogue
    cable: Cable
    atmosphere: Atmosphere
    limits: Limits

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ModelValueError("name", self.name, "is not a non-empty string")
        for part, cls in _PARTS.items():
            if not isinstance(getattr(self, part), cls):
                raise ModelValueError(part, getattr(self, part), f"is not a {cls.__name__}")

    def with_links(self, n: int) -> TowSystem:
        """The same system with the cable split into ``n`` links (validated like a loaded file).

        Parameters
        ----------
        n : int
            Number of links, ≥ 1.

        Returns
        -------
        TowSystem
            A copy whose cable has ``n`` links.
        """
        return dataclasses.replace(self, cable=dataclasses.replace(self.cable, links=n))


def check_keys(where: str, given: Mapping, required: Sequence[str], optional: Sequence[str] = (), *,
               kind: str = "key", show: Callable[[str], str] = str,
               error: Callable[[str], Exception] = ModelFileError) -> None:
    """Reject unknown and missing keys, listing what is allowed so a typo is easy to spot.

    A key with a newline or another unprintable character is shown as its repr, so the
    message stays one line.
    """
    allowed = [*required, *optional]
    unknown = sorted(str(k) for k in given if k not in allowed)
    missing = [k for k in required if k not in given]
    printable = lambda k: show(k) if show(k).isprintable() else repr(show(k))
    for problem, names in (("unknown", unknown), ("missing", missing)):
        if names:
            plural = "s" if len(names) > 1 else ""
            raise error(f"{problem} {kind}{plural} {', '.join(map(printable, names))} in "
                        f"{where}; allowed {kind}s: {', '.join(map(printable, allowed)) or 'none'}")


def _band(key: str, raw: Any) -> Band:
    name = f"limits.{key}"
    if not isinstance(raw, (list, tuple)) or len(raw) != 2:
        raise ModelValueError(name, raw, "is not a [low, high] pair")
    try:
        return Band(*raw)
    except ModelValueError as err:
        raise err.renamed(name + err.field[len(Band._section):]) from None


def system_from_dict(data: Mapping, name: str) -> TowSystem:
    """Build a TowSystem from parsed TOML: one table per part, one key per dataclass field."""
    if not isinstance(data, Mapping):
        raise ModelFileError(f"a system description must be a table of sections, got {data!r}")
    check_keys("the file", data, list(_PARTS), kind="section", show=lambda s: f"[{s}]")
    parts: dict[str, Any] = {}
    for section, cls in _PARTS.items():
        table = data[section]
        if not isinstance(table, Mapping):
            raise ModelFileError(f"[{section}] must be a table of keys, got {table!r}")
        keys = [f.name for f in fields(cls)]
        check_keys(f"[{section}]", table, keys, show=lambda k, s=section: f"{s}.{k}")
        if cls is Limits:
            parts[section] = Limits(**{k: _band(k, table[k]) for k in keys})
        else:
            parts[section] = cls(**{k: table[k] for k in keys})
    return TowSystem(name=name, **parts)


def models_dir() -> Traversable:
    """The shipped model and scenario files (package data ``gekko_tow.models``)."""
    return importlib.resources.files("gekko_tow.models")


def available_systems() -> list[str]:
    """Names accepted by :func:`load_system` for the model files shipped with the package.

    Returns
    -------
    list of str
        Sorted file stems, e.g. ``["flight_test"]``.
    """
    folder = models_dir()
    if not folder.is_dir():
        return []
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir()
                  if p.name.endswith(".toml") and p.is_file())


def is_shipped_name(source: str | os.PathLike) -> bool:
    """A str without a directory separator or ``.toml`` suffix names a shipped file; anything else is a path."""
    return isinstance(source, str) and not source.endswith(".toml") and "/" not in source \
        and os.sep not in source


def load_system(source: str | os.PathLike) -> TowSystem:
    """Load a system by shipped name (``'flight_test'``) or from a path to a ``.toml`` file.

    A str without a directory separator or ``.toml`` suffix is a shipped name; anything else is
    a path. The system is named after the file's stem.

    Parameters
    ----------
    source : str or os.PathLike
        A shipped name or a path to a ``.toml`` model file.

    Returns
    -------
    TowSystem
        The validated system.

    Raises
    ------
    ModelFileError
        If the file is missing, unreadable or has unknown or missing sections or keys.
    ModelValueError
        If a value is of the wrong type or out of range (the message names the field).
    """
    if not isinstance(source, (str, os.PathLike)):
        raise ModelValueError("load_system.source", source, "is not a shipped system name or a path")
    if is_shipped_name(source):
        if source not in available_systems():
            names = ", ".join(available_systems()) or "none"
            raise ModelFileError(f"no shipped system named {source!r}; available: {names}")
        return _load(models_dir() / f"{source}.toml", source)
    path = Path(source)
    return _load(path, path.stem)


def read_toml(path: Path | Traversable, what: str, error: Callable[[str], Exception]) -> dict:
    """The parsed TOML ``what`` file at ``path``; ``error(detail)`` for anything that stops it.

    Read as :func:`gekko_tow.files.read_text` reads every file, at most FILE_BYTES; whatever the
    TOML parser raises, deep nesting included, becomes ``error``.
    """
    text = read_text(path, what, FILE_BYTES, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise error(f"invalid TOML: {err}") from None
    except RecursionError:
        raise error("invalid TOML: arrays or tables nested too deeply") from None


def _load(path: Path | Traversable, name: str) -> TowSystem:
    data = read_toml(path, "model", lambda detail: ModelFileError(detail, path))
    try:
        return system_from_dict(data, name)
    except ModelError as err:
        raise err.in_file(path) from None
