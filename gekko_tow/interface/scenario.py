"""Scenario files: one trajectory-generation or forward-simulation problem, in human-edited TOML.

Like the system files (:mod:`gekko_tow.model.system`), a scenario is checked completely when it is
loaded, so a typo fails at once with a message naming the file, the key, the value and what is
allowed, rather than minutes later as a solver that does not converge.

A *tracking* scenario (it has a ``[path]``) becomes a :class:`TrackingProblem` and its
:class:`MPCTuning`, for ``gekko-tow solve``; a *simulation* scenario (it has a ``[mothership]``)
prescribes the mothership's flight, for ``gekko-tow simulate``.  The paper's cases are shipped
in ``models/scenarios/`` and load by name.
"""
from __future__ import annotations

import dataclasses
import inspect
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ..checks import (
    LAP_TOLERANCE,
    LAPS,
    MAX_SAMPLES,
    OUTPUT_STEP,
    RTOL,
    SIMULATED,
    WIND,
    Choice,
    Flag,
    Instance,
    OrNone,
    Real,
    Text,
    Vector,
    check_fields,
    checked,
)
from ..errors import ModelError, ModelValueError, ScenarioError, ScenarioValueError, shown_path
from ..model.forces import CableModel
from ..model.mothership import LoiterCircle
from ..model.path_types import PATH_TYPES
from ..model.system import Band, TowSystem, check_keys, is_shipped_name, load_system, models_dir, read_toml
from ..optimisation.problem import TUNING_PRESETS, MPCTuning, TrackingProblem
from ..simulation.integrator import SimulationResult, simulate
from ..simulation.orbit import simulate_until_periodic

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

__all__ = ["MOTHERSHIP_TYPES", "PATH_TYPES", "SimulationScenario", "TrackingScenario",
           "available_scenarios", "load_scenario", "scenario_from_dict"]

# A section's ``type`` names a class; the class's dataclass fields are the section's other keys
# (a field named ``wind`` is filled from the scenario's wind).  A new type plugs in by one line
# (path types in gekko_tow.model.path_types.PATH_TYPES, which saved results use too).
MOTHERSHIP_TYPES: dict[str, type] = {
    "loiter": LoiterCircle,
}

_TRACKING_CABLE_MODEL = {f.name: f.default for f in dataclasses.fields(TrackingProblem)}["cable_model"]


@dataclass(frozen=True)
class TrackingScenario:
    """A trajectory-generation problem and how to solve it (``gekko-tow solve``).

    Parameters
    ----------
    name : str
        The file's stem, used in output file names.
    title : str
        Human-readable title.
    problem : TrackingProblem
        What to solve.
    tuning : MPCTuning
        How to solve it.
    robust : bool
        Solve from several starts and keep the best honest optimum (``[initial] robust = true``,
        :func:`~gekko_tow.optimisation.robust.robust_solve`), for a case on a knife edge.
    """

    name: str = checked(Text())
    title: str = checked(Text())
    problem: TrackingProblem = checked(Instance(TrackingProblem, "a TrackingProblem"))
    tuning: MPCTuning = checked(Instance(MPCTuning, "an MPCTuning"))
    robust: bool = checked(Flag(), False)

    def __post_init__(self):
        check_fields(self)


_PERIODIC = {"tolerance": LAP_TOLERANCE, "max_laps": LAPS}  # simulate_until_periodic's options
_DEFAULT_LAPS = inspect.signature(simulate_until_periodic).parameters["max_laps"].default


@dataclass(frozen=True)
class SimulationScenario:
    """A forward simulation behind a prescribed mothership.

    ``duration`` None means whole laps until the drogue's orbit repeats
    (:func:`simulate_until_periodic`, with ``periodic_options`` as given in the file).
    At most MAX_SAMPLES rows are simulated (``max_laps`` laps when periodic).

    Parameters
    ----------
    name : str
        The file's stem, used in output file names.
    title : str
        Human-readable title.
    system : TowSystem
        The towed system.
    mothership : LoiterCircle
        The prescribed mothership flight.
    cable_model : CableModel
        The cable modelling choices.
    output_step : float
        Output spacing, s.
    duration : float or None
        Simulated time, s; ``None`` for whole laps until periodic.
    periodic_options : dict
        ``tolerance`` and/or ``max_laps`` for :func:`simulate_until_periodic`.
    rtol : float
        The integrator's relative tolerance.
    """

    name: str = checked(Text())
    title: str = checked(Text())
    system: TowSystem = checked(Instance(TowSystem, "a TowSystem"))
    mothership: LoiterCircle = checked(Instance(LoiterCircle, "a LoiterCircle"))
    cable_model: CableModel = checked(Instance(CableModel, "a CableModel"))
    output_step: float = checked(OUTPUT_STEP)
    duration: float | None = checked(OrNone(SIMULATED))
    periodic_options: dict = checked(Instance(Mapping, "a table of options"))
    rtol: float = checked(RTOL)

    def __post_init__(self):
        check_fields(self)
        options = dict(self.periodic_options)
        check_keys("SimulationScenario.periodic_options", options, [], list(_PERIODIC), error=ScenarioError)
        for key, rule in _PERIODIC.items():
            if key in options:
                options[key] = rule.check(f"SimulationScenario.{key}", options[key], ScenarioValueError)
        object.__setattr__(self, "periodic_options", options)
        if self.duration is not None and self.output_step > self.duration:
            raise ScenarioValueError("SimulationScenario.output_step", self.output_step,
                                     f"is out of range: must be <= duration = {self.duration:g} s", "s")
        span = self.duration if self.duration is not None else \
            options.get("max_laps", _DEFAULT_LAPS) * self.mothership.period
        if span / self.output_step > MAX_SAMPLES:
            what = f"duration = {self.duration:g} s" if self.duration is not None else \
                f"max_laps = {options.get('max_laps', _DEFAULT_LAPS)} laps of {self.mothership.period:.4g} s"
            raise ScenarioValueError("SimulationScenario.output_step", self.output_step,
                                     f"is out of range: {what} would give {span / self.output_step:.4g} "
                                     f"samples, at most {MAX_SAMPLES}", "s")

    def run(self) -> SimulationResult:
        """Simulate the scenario (whole laps until periodic when ``duration`` is None).

        Returns
        -------
        SimulationResult
            The simulated trajectory table and how it was obtained.
        """
        if self.duration is None:
            return simulate_until_periodic(self.system, self.mothership, model=self.cable_model,
                                           output_step=self.output_step, rtol=self.rtol,
                                           **self.periodic_options)
        return simulate(self.system, self.mothership, self.duration, model=self.cable_model,
                        output_step=self.output_step, rtol=self.rtol)


_SECTIONS = ("system", "horizon", "path", "initial", "limits", "tuning", "cable_model",
             "mothership", "simulation")
# Where a TrackingProblem's or SimulationScenario's arguments are set in a scenario file.
_PROBLEM_KEYS = {"wind": "wind", "duration": "horizon.duration", "step": "horizon.step",
                 "initial": "initial.mode", "lead_in": "initial.lead_in",
                 "tension_limits": "limits.tension_limits", "system.limits.airspeed": "limits.airspeed",
                 "limits_on": "limits.on", "p_m0": "initial.p_m0", "v_m0": "initial.v_m0"}
_SIMULATION_KEYS = {name: f"simulation.{name}" for name in ("output_step", "duration", "rtol", *_PERIODIC)}


def _keys(section: str, table: Any, required: Sequence[str], optional: Sequence[str] = ()) -> Mapping:
    """``table`` after rejecting unknown and missing keys, listing the allowed ones.

    ``section`` "" is the file's top level, whose tables are shown as ``[name]``.
    """
    where = f"[{section}]" if section else "the file"
    if not isinstance(table, Mapping):
        raise ScenarioValueError(where, table, "is not a table of keys")

    check_keys(where, table, required, optional, error=ScenarioError,
               show=lambda k: f"{section}.{k}" if section else f"[{k}]" if k in _SECTIONS else str(k))
    return table


def _built(cls: type, keys: Mapping[str, str], *args, **kwargs):
    """``cls(*args, **kwargs)`` with a bad argument reported under its key in the file."""
    try:
        return cls(*args, **kwargs)
    except ScenarioValueError as err:
        raise err.renamed(keys) from None


def _section_keys(section: str, cls: type) -> dict[str, str]:
    return {f.name: f"{section}.{f.name}" for f in dataclasses.fields(cls) if f.init}


def _typed(section: str, table: Any, registry: dict[str, type], wind: Any):
    """An instance of the class ``[section].type`` names, built from the section's other keys."""
    if not isinstance(table, Mapping):
        raise ScenarioValueError(f"[{section}]", table, "is not a table of keys")
    if "type" not in table:
        raise ScenarioError(f"missing key {section}.type in [{section}]; allowed types: "
                            f"{', '.join(registry)}")
    kind = Choice(tuple(registry)).check(f"{section}.type", table["type"], ScenarioValueError)
    cls = registry[kind]
    params = [f for f in dataclasses.fields(cls) if f.init and f.name != "wind"]
    if "wind" in table:
        raise ScenarioError(f"{section}.wind: the {section} is flown in the scenario's wind; "
                            f"set wind = [north, east, down] at the top of the file")
    required = [f.name for f in params if f.default is dataclasses.MISSING]
    _keys(section, table, ["type", *required], [f.name for f in params if f.name not in required])
    kwargs = {f.name: table[f.name] for f in params if f.name in table}
    if "wind" in _section_keys(section, cls):
        kwargs["wind"] = wind
    return _built(cls, {**_section_keys(section, cls), "wind": "wind"}, **kwargs)


def _system(table: Any, base: Path) -> TowSystem:
    _keys("system", table, ["model"], ["links"])
    model = table["model"]
    if not isinstance(model, str) or not model.strip():
        raise ScenarioValueError("system.model", model, "is not a shipped system name or a path to a .toml file")
    shipped = is_shipped_name(model)
    try:
        system = load_system(model if shipped else base / model)
    except ModelError as err:
        raise ScenarioError(f"system.model = {model!r}: {err.detail if shipped else err}") from None
    if "links" in table:
        try:
            system = system.with_links(table["links"])
        except ModelValueError as err:
            raise ScenarioValueError("system.links", err.value, err.problem) from None
    return system


def _cable_model(table: Any, default: CableModel) -> CableModel:
    _keys("cable_model", table, [], list(_section_keys("cable_model", CableModel)))
    return _built(dataclasses.replace, _section_keys("cable_model", CableModel), default, **table)


def _limits(table: Any, system: TowSystem) -> tuple[TowSystem, dict]:
    """The system with the bands ``[limits]`` overrides, and the problem's ``tension_limits`` and
    ``limits_on`` (key ``on``: "air" or "ground") where set (unchecked)."""
    bands = [f.name for f in dataclasses.fields(type(system.limits))]
    _keys("limits", table, [], [*bands, "tension_limits", "on"])
    changed = {}
    try:
        for name in bands:
            if name in table:
                low, high = Vector(2, Real(), "[low, high]").check(f"limits.{name}", table[name], ScenarioValueError)
                changed[name] = Band(low, high)
        limits = dataclasses.replace(system.limits, **changed)
    except ModelValueError as err:  # Band's and Limits' own checks, e.g. airspeed low > 0
        raise ScenarioValueError(f"limits.{name}" if err.field == "band" else err.field,
                                 err.value, err.problem, err.unit) from None
    options = {"tension_limits": table.get("tension_limits", False)}
    if "on" in table:
        options["limits_on"] = table["on"]
    return dataclasses.replace(system, limits=limits), options


def _tracking(data: Mapping, name: str, title: str, wind: tuple, base: Path) -> TrackingScenario:
    _keys("", data, ["wind", "system", "horizon", "path", "initial"],
          ["title", "limits", "tuning", "cable_model"])
    system = _system(data["system"], base)
    kwargs: dict[str, Any] = {}
    if "limits" in data:
        system, options = _limits(data["limits"], system)
        kwargs.update(options)
    horizon = _keys("horizon", data["horizon"], ["duration"], ["step"])
    kwargs.update(horizon)
    initial = _keys("initial", data["initial"], ["mode"], ["lead_in", "p_m0", "v_m0", "robust"])
    robust = Flag().check("initial.robust", initial.get("robust", False), ScenarioValueError)
    kwargs["initial"] = initial["mode"]
    kwargs.update({key: initial[key] for key in ("p_m0", "v_m0") if key in initial})
    if "lead_in" in initial:
        if initial["mode"] != "free":
            raise ScenarioError(f"initial.lead_in applies only to mode = 'free', not {initial['mode']!r} (a given "
                                f"initial state is reached by the fly-in, a periodic one needs no lead-in)")
        kwargs["lead_in"] = initial["lead_in"]
    if "cable_model" in data:
        kwargs["cable_model"] = _cable_model(data["cable_model"], _TRACKING_CABLE_MODEL)
    path_table = data["path"]
    if isinstance(path_table, Mapping) and isinstance(path_table.get("file"), str):
        path_table = {**path_table, "file": str(base / path_table["file"])}  # relative to this file
    path = _typed("path", path_table, PATH_TYPES, wind)
    problem = _built(TrackingProblem, _PROBLEM_KEYS, system, path, wind, **kwargs)
    tuning = MPCTuning()
    if "tuning" in data:
        # A preset ("library", or "paper_defaults": GEKKO's default discretisation) with any field changed.
        keys = _section_keys("tuning", MPCTuning)
        table = dict(_keys("tuning", data["tuning"], [], ["preset", *keys]))
        preset = Choice(tuple(TUNING_PRESETS)).check("tuning.preset", table.pop("preset", "library"),
                                                     ScenarioValueError)
        tuning = _built(TUNING_PRESETS[preset], keys, **table)
    return TrackingScenario(name, title, problem, tuning, robust)


def _simulation(data: Mapping, name: str, title: str, wind: tuple, base: Path) -> SimulationScenario:
    _keys("", data, ["wind", "system", "mothership", "simulation"], ["title", "cable_model"])
    system = _system(data["system"], base)
    model = _cable_model(data["cable_model"], CableModel()) if "cable_model" in data else CableModel()
    settings = _keys("simulation", data["simulation"], ["output_step"],
                     ["duration", "until_periodic", "tolerance", "max_laps", "rtol"])
    periodic = Flag().check("simulation.until_periodic", settings.get("until_periodic", False), ScenarioValueError)
    if periodic == ("duration" in settings):
        raise ScenarioError("[simulation] needs exactly one of simulation.duration and "
                            "simulation.until_periodic = true")
    for key in _PERIODIC:
        if key in settings and not periodic:
            raise ScenarioError(f"simulation.{key} applies only with simulation.until_periodic = true")
    mothership = _typed("mothership", data["mothership"], MOTHERSHIP_TYPES, wind)
    return _built(SimulationScenario, _SIMULATION_KEYS, name, title, system, mothership, model,
                  settings["output_step"], settings.get("duration"),
                  {key: settings[key] for key in _PERIODIC if key in settings}, settings.get("rtol", 1e-8))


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
    wind = WIND.check("wind", data["wind"], ScenarioValueError)
    title = Text().check("title", data.get("title", name), ScenarioValueError)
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
    stem.  Every error is a :class:`ScenarioError` whose message starts with the file; a path
    must be a regular file of at most FILE_BYTES.

    Parameters
    ----------
    source : str or os.PathLike
        A shipped scenario name or a path to a ``.toml`` file.

    Returns
    -------
    TrackingScenario or SimulationScenario
        A tracking scenario if the file has ``[path]``, a simulation scenario if it has
        ``[mothership]``.

    Raises
    ------
    ScenarioError
        One line naming the file, the key, the value and what is allowed.
    """
    if not isinstance(source, (str, os.PathLike)):
        raise ScenarioValueError("load_scenario.source", source, "is not a shipped scenario name or a path")
    if is_shipped_name(source):
        if source not in available_scenarios():
            names = ", ".join(available_scenarios()) or "none"
            raise ScenarioError(f"no shipped scenario named {source!r}; available: {names}")
        path, name = scenarios_dir() / f"{source}.toml", source
    else:
        path = Path(source)
        name = path.stem
    data = read_toml(path, "scenario", lambda detail: ScenarioError(f"{shown_path(path)}: {detail}"))
    try:
        return scenario_from_dict(data, name, Path(str(path)).parent)
    except ScenarioError as err:
        raise ScenarioError(f"{shown_path(path)}: {err}") from None
