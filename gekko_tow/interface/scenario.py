"""Scenario files: one trajectory-generation or forward-simulation problem, in human-edited TOML.

Like the system files (:mod:`gekko_tow.system`), a scenario is checked completely when it is
loaded, so a typo fails at once with a message naming the file, the key, the value and what is
allowed, rather than minutes later as a solver that does not converge.

A *tracking* scenario (it has a ``[path]``) becomes a :class:`TrackingProblem` and its
:class:`MPCTuning`, for ``gekko-tow solve``; a *simulation* scenario (it has a ``[mothership]``)
prescribes the mothership's flight, for ``gekko-tow simulate``.  The paper's cases are shipped
in ``models/scenarios/`` and load by name.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ..errors import ModelError, ScenarioError
from ..model.forces import CableModel
from ..model.mothership import LoiterCircle
from ..model.paths import ConstantAirspeedCircle, ConstantGroundSpeedCircle, OrbitToStraight, StraightToOrbit
from ..model.system import Band, TowSystem, check_keys, load_system, models_dir
from ..optimisation.problem import MPCTuning, TrackingProblem
from ..simulation.integrator import SimulationResult, simulate
from ..simulation.orbit import simulate_until_periodic

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

__all__ = ["MOTHERSHIP_TYPES", "PATH_TYPES", "SimulationScenario", "TrackingScenario",
           "available_scenarios", "load_scenario", "scenario_from_dict"]

# A section's ``type`` names a class; the class's dataclass fields are the section's other keys
# (a field named ``wind`` is filled from the scenario's wind).  A new type plugs in by one line.
PATH_TYPES: dict[str, type] = {
    "constant_ground_speed_circle": ConstantGroundSpeedCircle,  # Section V.A
    "constant_airspeed_circle": ConstantAirspeedCircle,         # Section V.B
    "straight_to_orbit": StraightToOrbit,                       # Section V.C
    "orbit_to_straight": OrbitToStraight,
}
MOTHERSHIP_TYPES: dict[str, type] = {
    "loiter": LoiterCircle,
}

_TRACKING_CABLE_MODEL = {f.name: f.default for f in dataclasses.fields(TrackingProblem)}["cable_model"]


@dataclass(frozen=True)
class TrackingScenario:
    """A trajectory-generation problem and how to solve it."""

    name: str
    title: str
    problem: TrackingProblem
    tuning: MPCTuning


@dataclass(frozen=True)
class SimulationScenario:
    """A forward simulation behind a prescribed mothership.

    ``duration`` None means whole laps until the drogue's orbit repeats
    (:func:`simulate_until_periodic`, with ``periodic_options`` as given in the file).
    """

    name: str
    title: str
    system: TowSystem
    mothership: LoiterCircle
    cable_model: CableModel
    output_step: float
    duration: float | None
    periodic_options: dict
    rtol: float

    def run(self) -> SimulationResult:
        """Simulate the scenario (whole laps until periodic when ``duration`` is None)."""
        if self.duration is None:
            return simulate_until_periodic(self.system, self.mothership, model=self.cable_model,
                                           output_step=self.output_step, rtol=self.rtol,
                                           **self.periodic_options)
        return simulate(self.system, self.mothership, self.duration, model=self.cable_model,
                        output_step=self.output_step, rtol=self.rtol)


def _fail(name: str, value: Any, problem: str, unit: str = "") -> ScenarioError:
    shown = f"{value!r} {unit}" if unit else repr(value)
    return ScenarioError(f"{name} = {shown} {problem}")


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _real(name: str, value: Any, unit: str = "", positive: bool = False) -> float:
    if not _is_real(value):
        raise _fail(name, value, "is not a number")
    x = float(value)
    if not math.isfinite(x):
        raise _fail(name, x, "is out of range: must be finite", unit)
    if positive and not x > 0:
        raise _fail(name, x, "is out of range: must be > 0", unit)
    return x


def _integer(name: str, value: Any, minimum: int | None = None) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        raise _fail(name, value, "is not an integer")
    if minimum is not None and value < minimum:
        raise _fail(name, value, f"is out of range: must be >= {minimum}")
    return int(value)


def _boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise _fail(name, value, "is not true or false")
    return value


def _text(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise _fail(name, value, "is not a string")
    return value


def _choice(name: str, value: Any, allowed: Sequence[str], what: str) -> str:
    if value not in allowed:
        raise _fail(name, value, f"is not a known {what}; allowed: {', '.join(allowed)}")
    return value


def _numbers(name: str, value: Any, length: int | None, unit: str = "") -> tuple:
    if not isinstance(value, list) or (length is not None and len(value) != length):
        size = f"{length} numbers" if length is not None else "numbers"
        raise _fail(name, value, f"is not a list of {size}")
    return tuple(_real(f"{name}[{k}]", v, unit) for k, v in enumerate(value))


_SECTIONS = ("system", "horizon", "path", "initial", "limits", "tuning", "cable_model",
             "mothership", "simulation")


def _keys(section: str, table: Any, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    """``table`` after rejecting unknown and missing keys, listing the allowed ones.

    ``section`` "" is the file's top level, whose tables are shown as ``[name]``.
    """
    where = f"[{section}]" if section else "the file"
    if not isinstance(table, Mapping):
        raise ScenarioError(f"{where} must be a table of keys, got {table!r}")

    check_keys(where, table, required, optional, error=ScenarioError,
               show=lambda k: f"{section}.{k}" if section else f"[{k}]" if k in _SECTIONS else str(k))
    return table


def _kind(f: dataclasses.Field) -> str:
    """A field's annotation reduced to float, int, bool, str or tuple ('' for anything else)."""
    text = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return text.replace("| None", "").strip().split("[")[0]


def _field_value(name: str, f: dataclasses.Field, value: Any) -> Any:
    """A TOML value checked against the dataclass field it fills, by the field's annotation."""
    kind = _kind(f)
    if kind == "float":
        return _real(name, value)
    if kind == "int":
        return _integer(name, value)
    if kind == "bool":
        return _boolean(name, value)
    if kind == "str":
        return _text(name, value)
    if kind == "tuple":
        # (north, east) pairs are named *_ne; other tuples have their default's length.
        length = 2 if f.name.endswith("_ne") else \
            len(f.default) if isinstance(f.default, tuple) else None
        return _numbers(name, value, length)
    return value


def _init_fields(cls: type) -> list[dataclasses.Field]:
    return [f for f in dataclasses.fields(cls) if f.init]


def _required(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def _typed(section: str, table: Any, registry: dict[str, type], what: str, wind: tuple):
    """An instance of the class ``[section].type`` names, built from the section's other keys."""
    if not isinstance(table, Mapping):
        raise ScenarioError(f"[{section}] must be a table of keys, got {table!r}")
    if "type" not in table:
        raise ScenarioError(f"missing key {section}.type in [{section}]; allowed types: "
                            f"{', '.join(registry)}")
    cls = registry[_choice(f"{section}.type", table["type"], list(registry), what)]
    params = [f for f in _init_fields(cls) if f.name != "wind"]
    if "wind" in table:
        raise ScenarioError(f"{section}.wind: the {section} is flown in the scenario's wind; "
                            f"set wind = [north, east, down] at the top of the file")
    _keys(section, table, ["type", *(f.name for f in params if _required(f))],
          [f.name for f in params if not _required(f)])
    kwargs = {f.name: _field_value(f"{section}.{f.name}", f, table[f.name])
              for f in params if f.name in table}
    if any(f.name == "wind" for f in _init_fields(cls)):
        kwargs["wind"] = wind
    return cls(**kwargs)


def _system(table: Any, base: Path) -> TowSystem:
    _keys("system", table, ["model"], ["links"])
    model = table["model"]
    if not isinstance(model, str) or not model.strip():
        raise _fail("system.model", model, "is not a shipped system name or a path to a .toml file")
    shipped = not model.endswith(".toml") and "/" not in model and os.sep not in model
    try:
        system = load_system(model if shipped else base / model)
    except ModelError as err:
        raise ScenarioError(f"system.model = {model!r}: {err.detail if shipped else err}") from None
    if "links" in table:
        system = system.with_links(_integer("system.links", table["links"], minimum=1))
    return system


def _cable_model(table: Any, default: CableModel) -> CableModel:
    fields = _init_fields(CableModel)
    _keys("cable_model", table, [], [f.name for f in fields])
    kwargs = {f.name: _field_value(f"cable_model.{f.name}", f, table[f.name])
              for f in fields if f.name in table}
    try:
        return dataclasses.replace(default, **kwargs)
    except ValueError as err:  # CableModel's own range checks
        raise ScenarioError(str(err)) from None


def _limits(table: Any, system: TowSystem) -> tuple[TowSystem, bool]:
    """The system with the bands ``[limits]`` overrides, and whether tensions are limited."""
    bands = [f.name for f in dataclasses.fields(type(system.limits))]
    _keys("limits", table, [], [*bands, "tension_limits"])
    changed = {}
    for name in bands:
        if name in table:
            low, high = _numbers(f"limits.{name}", table[name], 2)
            if not low < high:
                raise _fail(f"limits.{name}", table[name], "is out of range: must have low < high")
            changed[name] = Band(low, high)
    try:
        limits = dataclasses.replace(system.limits, **changed)
    except ModelError as err:  # Limits' own checks, e.g. airspeed low > 0
        raise ScenarioError(err.detail) from None
    tension = _boolean("limits.tension_limits", table.get("tension_limits", False))
    return dataclasses.replace(system, limits=limits), tension


def _tuning(table: Any) -> MPCTuning:
    fields = _init_fields(MPCTuning)
    _keys("tuning", table, [], [f.name for f in fields])
    kwargs = {f.name: _field_value(f"tuning.{f.name}", f, table[f.name])
              for f in fields if f.name in table}
    try:
        return MPCTuning(**kwargs)
    except ScenarioError as err:
        raise ScenarioError(f"[tuning] {err}") from None


def _tracking(data: Mapping, name: str, title: str, wind: tuple, base: Path) -> TrackingScenario:
    _keys("", data, ["wind", "system", "horizon", "path", "initial"],
          ["title", "limits", "tuning", "cable_model"])
    system = _system(data["system"], base)
    kwargs: dict[str, Any] = {}
    if "limits" in data:
        system, kwargs["tension_limits"] = _limits(data["limits"], system)
    horizon = _keys("horizon", data["horizon"], ["duration"], ["step"])
    kwargs["duration"] = _real("horizon.duration", horizon["duration"], "s")
    if "step" in horizon:
        kwargs["step"] = _real("horizon.step", horizon["step"], "s", positive=True)
    initial = _keys("initial", data["initial"], ["mode"], ["lead_in"])
    kwargs["initial"] = _choice("initial.mode", initial["mode"], ("given", "free"), "initial-state mode")
    if "lead_in" in initial:
        if kwargs["initial"] != "free":
            raise ScenarioError("initial.lead_in applies only to mode = 'free' (a given initial "
                                "state is reached by the fly-in, not optimised)")
        kwargs["lead_in"] = _real("initial.lead_in", initial["lead_in"], "s", positive=True)
    if "cable_model" in data:
        kwargs["cable_model"] = _cable_model(data["cable_model"], _TRACKING_CABLE_MODEL)
    path = _typed("path", data["path"], PATH_TYPES, "path type", wind)
    problem = TrackingProblem(system, path, wind, **kwargs)
    tuning = _tuning(data["tuning"]) if "tuning" in data else MPCTuning()
    return TrackingScenario(name, title, problem, tuning)


def _simulation(data: Mapping, name: str, title: str, wind: tuple, base: Path) -> SimulationScenario:
    _keys("", data, ["wind", "system", "mothership", "simulation"], ["title", "cable_model"])
    system = _system(data["system"], base)
    model = _cable_model(data["cable_model"], CableModel()) if "cable_model" in data else CableModel()
    settings = _keys("simulation", data["simulation"], ["output_step"],
                     ["duration", "until_periodic", "tolerance", "max_laps", "rtol"])
    step = _real("simulation.output_step", settings["output_step"], "s", positive=True)
    periodic = _boolean("simulation.until_periodic", settings.get("until_periodic", False))
    if periodic == ("duration" in settings):
        raise ScenarioError("[simulation] needs exactly one of simulation.duration and "
                            "simulation.until_periodic = true")
    options = {}
    for key in ("tolerance", "max_laps"):
        if key in settings and not periodic:
            raise ScenarioError(f"simulation.{key} applies only with simulation.until_periodic = true")
    if "tolerance" in settings:
        options["tolerance"] = _real("simulation.tolerance", settings["tolerance"], "m", positive=True)
    if "max_laps" in settings:
        options["max_laps"] = _integer("simulation.max_laps", settings["max_laps"], minimum=2)
    duration = None
    if not periodic:
        duration = _real("simulation.duration", settings["duration"], "s", positive=True)
        if step > duration:
            raise _fail("simulation.output_step", step,
                        f"is out of range: must be <= simulation.duration ({duration:g} s)", "s")
    rtol = _real("simulation.rtol", settings.get("rtol", 1e-8), positive=True)
    mothership = _typed("mothership", data["mothership"], MOTHERSHIP_TYPES, "mothership type", wind)
    return SimulationScenario(name, title, system, mothership, model, step, duration, options, rtol)


def scenario_from_dict(data: Mapping, name: str, base: Path = Path(".")
                       ) -> TrackingScenario | SimulationScenario:
    """Build a scenario from parsed TOML; relative system paths are taken from ``base``."""
    if not isinstance(data, Mapping):
        raise ScenarioError(f"a scenario must be a table of sections, got {data!r}")
    if ("path" in data) == ("mothership" in data):
        raise ScenarioError("a scenario has either a [path] section (trajectory generation, "
                            "gekko-tow solve) or a [mothership] section (simulation, "
                            "gekko-tow simulate)")
    if "wind" not in data:
        raise ScenarioError("missing key wind in the file (wind = [north, east, down] m/s)")
    wind = _numbers("wind", data["wind"], 3, "m/s")
    title = _text("title", data.get("title", name))
    build = _tracking if "path" in data else _simulation
    return build(data, name, title, wind, base)


def scenarios_dir() -> Path | Traversable:
    """The shipped scenario files (the paper's cases)."""
    return models_dir() / "scenarios"


def available_scenarios() -> list[str]:
    """Names accepted by :func:`load_scenario` for the shipped scenario files."""
    folder = scenarios_dir()
    if not folder.is_dir():
        return []
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir()
                  if p.name.endswith(".toml") and p.is_file())


def load_scenario(source: str | os.PathLike) -> TrackingScenario | SimulationScenario:
    """Load a scenario by shipped name (``'sec5a_wind5_free'``) or from a path to a ``.toml`` file.

    The naming rule is :func:`gekko_tow.load_system`'s; the scenario is named after the file's
    stem.  Every error is a :class:`ScenarioError` whose message starts with the file.
    """
    if isinstance(source, str) and not source.endswith(".toml") and "/" not in source \
            and os.sep not in source:
        path = scenarios_dir() / f"{source}.toml"
        if not path.is_file():
            names = ", ".join(available_scenarios()) or "none"
            raise ScenarioError(f"no shipped scenario named {source!r}; available: {names}")
        name = source
    else:
        path = Path(source)
        name = path.stem
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ScenarioError(f"{path}: cannot read scenario file: {err}") from None
    try:
        return scenario_from_dict(tomllib.loads(text), name, Path(str(path)).parent)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: invalid TOML: {err}") from None
    except ScenarioError as err:
        raise ScenarioError(f"{path}: {err}") from None
