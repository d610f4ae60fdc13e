"""Argument rules, and the allowed range of every number a user sets, each defined once.

A dataclass that takes user input declares each field with :func:`checked` and calls
:func:`check_fields` first thing in ``__post_init__``: every field's rule checks the type and
range and raises the class's error naming the argument (``ConstantGroundSpeedCircle.radius =
1000000000.0 m is out of range: must be in [10, 10000] m``).  The scenario and model loaders pass
the raw TOML values to the same constructors and only reword the argument as the file's key, so
the Python API and the files accept exactly the same values.  bool is never a number.
"""
from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import numbers
import os
import types
import typing
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import pandas as pd

from .errors import ScenarioValueError

Error = Callable[..., Exception]  # (field, value, problem, unit="") -> the exception to raise


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _g(x: float) -> str:
    return f"{x:.6g}"


@dataclass(frozen=True)
class Real:
    """A finite real number (ints accepted, returned as float) in ``[low, high]``.

    ``open`` excludes the bounds it names: "low", "high" or "both".
    """

    unit: str = ""
    low: float = -math.inf
    high: float = math.inf
    open: str = ""

    def contains(self, x: float) -> bool:
        above = x > self.low if self.open in ("low", "both") else x >= self.low
        below = x < self.high if self.open in ("high", "both") else x <= self.high
        return math.isfinite(x) and above and below

    def allowed(self) -> str:
        """The range in words: "finite", "> 0", "in [10, 10000] m", "in (0, 0.1)"."""
        unit = f" {self.unit}" if self.unit else ""
        low_open, high_open = self.open in ("low", "both"), self.open in ("high", "both")
        if math.isinf(self.low) and math.isinf(self.high):
            return "finite"
        if math.isinf(self.high):
            return f"{'>' if low_open else '>='} {_g(self.low)}{unit}"
        if math.isinf(self.low):
            return f"{'<' if high_open else '<='} {_g(self.high)}{unit}"
        return (f"in {'(' if low_open else '['}{_g(self.low)}, {_g(self.high)}"
                f"{')' if high_open else ']'}{unit}")

    def check(self, name: str, value: Any, error: Error) -> float:
        if not _is_real(value):
            raise error(name, value, "is not a number")
        x = float(value)
        if not self.contains(x):
            allowed = self.allowed()
            if not math.isfinite(x) and allowed != "finite":
                allowed = f"finite and {allowed}"
            raise error(name, x, f"is out of range: must be {allowed}", self.unit)
        return x


@dataclass(frozen=True)
class Integer:
    """A true integer (not a bool, not 2.0) in ``[low, high]``."""

    low: int
    high: int

    def check(self, name: str, value: Any, error: Error) -> int:
        if not isinstance(value, (numbers.Integral, np.integer)) or isinstance(value, (bool, np.bool_)):
            raise error(name, value, "is not an integer")
        if not self.low <= value <= self.high:
            raise error(name, int(value), f"is out of range: must be an integer in [{self.low}, {self.high}]")
        return int(value)


@dataclass(frozen=True)
class Flag:
    """True or False (not 1, not "yes")."""

    def check(self, name: str, value: Any, error: Error) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise error(name, value, "is not true or false")
        return bool(value)


@dataclass(frozen=True)
class Choice:
    """One of a few strings."""

    options: tuple[str, ...]

    def check(self, name: str, value: Any, error: Error) -> str:
        if not isinstance(value, str) or value not in self.options:
            raise error(name, value, f"is not one of {', '.join(map(repr, self.options))}")
        return value


@dataclass(frozen=True)
class Text:
    """A string."""

    def check(self, name: str, value: Any, error: Error) -> str:
        if not isinstance(value, str):
            raise error(name, value, "is not a string")
        return value


@dataclass(frozen=True)
class Vector:
    """``length`` numbers (a list, tuple or array), each in ``component``, returned as a tuple of floats;
    ``norm`` bounds their Euclidean norm."""

    length: int
    component: Real
    what: str = ""  # e.g. "(north, east, down)"
    norm: Real | None = None

    def check(self, name: str, value: Any, error: Error) -> tuple:
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)) or len(value) != self.length \
                or not all(_is_real(v) for v in value):
            what = f" {self.what}" if self.what else ""
            raise error(name, value, f"is not a list of {self.length} numbers{what}")
        x = tuple(float(v) for v in value)
        if not all(self.component.contains(v) for v in x):
            raise error(name, list(x), f"is out of range: each component must be {self.component.allowed()}",
                        self.component.unit)
        if self.norm is not None and not self.norm.contains(math.hypot(*x)):
            raise error(name, list(x), f"is out of range: its magnitude {_g(math.hypot(*x))} "
                                       f"{self.norm.unit} must be {self.norm.allowed()}", self.norm.unit)
        return x


@dataclass(frozen=True)
class OneOf:
    """One of a few values (e.g. integer codes), each explained in ``what``."""

    options: tuple
    what: str

    def check(self, name: str, value: Any, error: Error) -> Any:
        if not any(type(value) is type(o) and value == o for o in self.options):  # 1.0, True are not 1
            raise error(name, value, f"is not one of {self.what}")
        return value


@dataclass(frozen=True)
class Lines:
    """A list of strings of ``words`` whitespace-separated words each, returned as a tuple."""

    words: int
    what: str

    def check(self, name: str, value: Any, error: Error) -> tuple:
        if isinstance(value, str) or not isinstance(value, (list, tuple)) \
                or not all(isinstance(v, str) and len(v.split()) == self.words for v in value):
            raise error(name, value, f"is not a list of {self.what} strings")
        return tuple(" ".join(v.split()) for v in value)


@dataclass(frozen=True)
class Instance:
    """An instance of ``kind`` (a class, or a runtime-checkable protocol)."""

    kind: type
    what: str

    def check(self, name: str, value: Any, error: Error) -> Any:
        if not isinstance(value, self.kind):
            raise error(name, value, f"is not {self.what}")
        return value


@dataclass(frozen=True)
class FilePath:
    """A path (a str or os.PathLike, not blank, no NUL) to ``what``; returned as given."""

    what: str

    def check(self, name: str, value: Any, error: Error) -> Any:
        text = os.fspath(value) if isinstance(value, os.PathLike) else value
        if not isinstance(text, str) or not text.strip() or "\0" in text:
            raise error(name, value, f"is not a path to {self.what}")
        return value


@dataclass(frozen=True)
class OrNone:
    """None, or a value that passes ``rule``."""

    rule: Any

    def check(self, name: str, value: Any, error: Error) -> Any:
        return None if value is None else self.rule.check(name, value, error)


def checked(rule, default: Any = dataclasses.MISSING) -> Any:
    """A dataclass field whose value :func:`check_fields` checks with ``rule``."""
    return dataclasses.field(default=default, metadata={"rule": rule})


def check_fields(obj, owner: str | None = None, error: Error = ScenarioValueError) -> None:
    """Check every :func:`checked` field of the frozen dataclass ``obj`` and store the normalised value.

    Errors name the field ``owner.field`` (``owner`` defaults to the class name).
    """
    owner = type(obj).__name__ if owner is None else owner
    for f in dataclasses.fields(obj):
        rule = f.metadata.get("rule")
        if rule is not None:
            object.__setattr__(obj, f.name, rule.check(f"{owner}.{f.name}", getattr(obj, f.name), error))


# ---- The allowed range of every number a user sets (scenario keys and constructor arguments) ----
# Wide enough for any vehicle this kind of model describes, narrow enough that nothing overflows,
# allocates without bound or takes hours: beyond them the code is not meant to run.
RADIUS = Real("m", 10.0, 10_000.0)            # a desired drogue circle or a mothership loiter
SPEED = Real("m/s", 1.0, 100.0)               # a path's ground speed or airspeed, a loiter's speed
ALTITUDE = Real("m", 10.0, 10_000.0)          # above the ground
ALTITUDE_MARGIN = Real("m", 0.0, 1000.0)      # how far above an altitude floor the optimiser's band starts
COORDINATE = Real("m", -100_000.0, 100_000.0)  # a north or east position
PLACE = Vector(2, COORDINATE, "(north, east)")
ANGLE = Real("rad", -2 * math.pi, 2 * math.pi)  # a phase on a circle
SIZE = Real("m", 10.0, 100_000.0)             # a pattern's length or width (figure-eight)
STRAIGHT = Real("m", 0.0, 100_000.0)          # a straight or an easing along a pattern (racetrack)
FIT = Real("m", 0.0, 1000.0, open="low")      # how closely a path fitted to waypoints must pass them
WIND = Vector(3, Real("m/s"), "(north, east, down)", norm=Real("m/s", 0.0, 50.0))
LINKS = Integer(1, 20)                        # lumped-mass links of the cable
STEP = Real("s", 0.1, 10.0)                   # the optimisation's time step
HORIZON = Real("s", 0.0, 3600.0, open="low")  # a horizon, a lead-in or a switching time
MAX_STEPS = 1000                              # time steps of one optimisation, lead-in included
OUTPUT_STEP = Real("s", 1e-3, 100.0)          # a simulation's output interval
SIMULATED = Real("s", 0.0, 100_000.0, open="low")  # a simulation's duration
MAX_SAMPLES = 100_000                         # output rows of one simulation
LAPS = Integer(2, 100)                        # laps a periodic simulation may fly
LAP_TOLERANCE = Real("m", 0.0, 1000.0, open="low")
RTOL = Real("", 1e-12, 1e-2)                  # the integrator's relative tolerance
# |w| <= this x airspeed on a constant-airspeed circle or loiter: eq. 22's θ̇ stays away from 0, so
# ConstantAirspeedCircle's θ(t) needs at most ~90 Fourier terms over the whole SPEED and RADIUS
# ranges (measured), which APM accepts; 180 terms (|w| = 0.96 v_a) overflow its "Max Equation
# Length", and 8 501 (|w| = 0.999 v_a) took 82 s to fit.
WIND_MARGIN = 0.9
# A cable stretches under load; 10 % covers tensions up to a tenth of its E·A.
CABLE_STRETCH = 1.1
# How far beyond a limit of the mothership (a fraction of the limit) a desired path may ask before it
# is refused unsolved (gekko_tow.model.demands): tracking is soft, so a path asking a little more is
# solved and tracked less well there; the paper's 10 m/s constant-ground-speed circle asks 10 % more
# airspeed than the 20 m/s limit.
DEMAND_MARGIN = 0.2
# ---- A system's model file (TowSystem's parts); the flight-test system sits well inside ----
MASS = Real("kg", 1e-4, 1e4)                  # the mothership, the drogue, the whole cable
COEFFICIENT = Real("", -10.0, 10.0)           # a lift coefficient
DRAG = Real("", 0.0, 10.0)                    # a drag coefficient
AREA = Real("m^2", 1e-4, 1e3)                 # a wing's (reference) area
SPAN = Real("m", 1e-2, 100.0)                 # a wing span, a drogue's diameter
CABLE_LENGTH = Real("m", 1.0, 10_000.0)
CABLE_DIAMETER = Real("m", 1e-5, 0.1)
YOUNGS_MODULUS = Real("Pa", 1e6, 1e13)
AIR_DENSITY = Real("kg/m^3", 0.01, 2.0)
GRAVITY = Real("m/s^2", 1.0, 30.0)
SPEED_OF_SOUND = Real("m/s", 100.0, 1000.0)
# ---- MPCTuning ----
NODES = Integer(2, 6)                         # 2 is GEKKO's default (MPCTuning.paper_defaults)
MV_TYPE = Integer(0, 1)                       # GEKKO MV_TYPE: a_m held (0) or linear (1) within a step
POSITION = Vector(3, COORDINATE, "(north, east, down)")       # a prescribed mothership position
VELOCITY = Vector(3, Real("m/s"), "(north, east, down)", norm=SPEED)  # a prescribed air-relative velocity
WEIGHT = Real("", 0.0, 1e9, open="low")       # cv_weight, tracking_weight
FRACTION = Real("", 0.0, 1.0)                 # lead_in_weight
BAND_MARGIN = Real("", 0.0, 0.5, open="high")
TAU = Real("s", 0.0, 1e4, open="low")
TR_INIT = Integer(0, 2)
DCOST = Real("", 0.0, 1e9)
ACCELERATION = Real("m/s^2", 0.0, 100.0, open="low")  # about 10 g
ITERATIONS = Integer(1, 100_000)
SOLVER_TIME = Real("s", 0.0, 86_400.0, open="low")
SOLVER = OneOf((1, 3), "1 (APOPT), 3 (IPOPT)")  # GEKKO SOLVER values the runner can judge
SOLVER_OPTIONS = Lines(2, "'name value'")     # lines of the solver's option file
DCOST_SLOPE = Real("", 0.0, 10.0)             # GEKKO MV_DCOST_SLOPE
BACKOFF = Real("", 0.0, 5.0)                  # ClosedLoopSettings.backoff: k of the bands' k·σ back-off
OFFSET_TIME = Real("s", 1.0, 3600.0)          # ClosedLoopSettings.offset_time: T_d of the drogue bias
MIN_BAND_FRACTION = 0.1                       # a backed-off band keeps at least this share of its true width
# ---- CableModel ----
SLACK_SMOOTHING = Real("", 0.0, 0.1, open="both")
# ---- Sensors and the moving-horizon estimator ----
POSITION_NOISE = Real("m", 0.0, 100.0)        # σ of a GNSS position, per axis
VELOCITY_NOISE = Real("m/s", 0.0, 10.0)       # σ of a GNSS or air-data velocity, per axis
ACCELERATION_NOISE = Real("m/s^2", 0.0, 10.0)  # σ of an accelerometer, per axis
TENSION_NOISE = Real("N", 0.0, 100.0)         # σ of a load cell
NOISE_FLOOR = Real("", 0.0, 1e6, open="low")  # the σ an estimator expects (its weights are 1/σ or 1/σ²)
PROBABILITY = Real("", 0.0, 1.0)
OUTLIER_SIZE = Real("m", 0.0, 10_000.0)       # a GNSS glitch's jump
SEED = Integer(0, 2 ** 63 - 1)                # a numpy Generator's seed
WINDOW_STEPS = Integer(2, 100)                # control steps in an estimator's window
GAP_SIGMAS = Real("", 0.0, 100.0)             # an L1 dead-band (MEAS_GAP) in units of the expected σ
WIND_CHANGE = Real("m/s", 0.0, 50.0, open="low")  # DMAX of a wind estimate per step
COEFFICIENT_CHANGE = Real("", 0.0, 10.0, open="low")  # DMAX of an estimated coefficient per step
CHANGE_COST = Real("", 0.0, 1e6)              # weight of an estimator's arrival cost on its parameters
# ---- The command line ----
PLANT_LINKS = Integer(1, 50)                  # links of a closed-loop flight's plant (fly --plant-links)
# fly --plant-drogue-cd-scale: the plant's drogue C_D over the model's; a factor of 4 either way is far
# beyond any drag uncertainty worth a robustness test (the MHE study tests +-30 %)
PLANT_DRAG_SCALE = Real("", 0.25, 4.0)
JOBS = Integer(1, 64)                         # reproduce --jobs, sweep --workers: solver processes at a time
# A sweep's cases: each is a solve of 20-150 s, so 10 000 keep 64 workers busy for about a day,
# and a grid beyond that is far more likely a slip (a list of a thousand where ten were meant).
MAX_CASES = 10_000
CONNECT_TIMEOUT = Real("s", 0.1, 600.0)       # waiting for an existing dask scheduler to answer
PORT = Integer(1, 65535)
# ---- Export for an autopilot (gekko-tow export) ----
LATITUDE = Real("deg", -90.0, 90.0)           # the home's geodetic (WGS-84) latitude
LONGITUDE = Real("deg", -180.0, 180.0)
# The home's height above the WGS-84 ellipsoid: from below the lowest shore (the Dead Sea, about 430 m
# below sea level) to above the highest summit (8849 m); the geoid is within about 110 m of the ellipsoid.
HOME_ALTITUDE = Real("m", -500.0, 9000.0)
SETPOINT_RATE = Real("Hz", 0.1, 100.0)        # dense setpoints per second (an autopilot's offboard rate)
WAYPOINT_SPACING = Real("m", 1.0, 10_000.0)   # ground distance between a mission's waypoints
# ---- Files ----
FILE_BYTES = 1 << 20                          # a scenario, model, sweep or waypoint file is at most 1 MiB
TABLE_BYTES = 1 << 28                         # a saved result's or a sweep's table (CSV) is at most 256 MiB
# ---- Waypoint files ----
# Each waypoint of an open path is two GEKKO intermediates at every collocation node, and the
# path's checks cost waypoints x samples: beyond these a file describes no path the solver could take.
MAX_WAYPOINTS = 500
MAX_HARMONICS = 90                            # a closed path's series: APM takes ~90 terms, not 180 (WIND_MARGIN)
WAYPOINT_TIME = Real("s", -100_000.0, 100_000.0)  # a waypoint's time_s
WAYPOINT_SPAN = Real("s", 0.0, 7200.0, open="low")  # first to last waypoint: a horizon and a lead-in


# ---- The package's own objects passed to its public functions ----
def _package_kinds(annotation: Any) -> tuple | None:
    """The classes an annotation allows when every one of them is the package's (or a DataFrame),
    ``None`` among them; ``None`` (not checked) when any other kind is allowed too."""
    members = typing.get_args(annotation) if isinstance(annotation, types.UnionType) \
        or typing.get_origin(annotation) is typing.Union else (annotation,)
    kinds = []
    for kind in members:
        if kind is type(None):
            kinds.append(kind)
        elif isinstance(kind, type) and (kind.__module__.startswith("gekko_tow.") or kind is pd.DataFrame) \
                and (not getattr(kind, "_is_protocol", False) or getattr(kind, "_is_runtime_protocol", False)):
            kinds.append(kind)
        else:
            return None
    return tuple(kinds)


def typed_arguments(func: Callable) -> Callable:
    """Check, before any work, each argument of ``func`` annotated with the package's own classes.

    A string where a ``TrackingProblem`` belongs then fails in one line naming the argument
    (``solve_trajectory.problem = 'x' is not a TrackingProblem``), not with an AttributeError
    somewhere inside the solve.  Annotations are resolved at the first call, so a module may
    annotate with classes it imports late.
    """
    signature = inspect.signature(func)
    kinds = functools.cache(lambda: _argument_kinds(func, signature))

    @functools.wraps(func)
    def checked_call(*args, **kwargs):
        for name, value in signature.bind(*args, **kwargs).arguments.items():
            allowed = kinds().get(name)
            if allowed and not isinstance(value, allowed):
                names = " or ".join("None" if k is type(None) else k.__name__ for k in allowed)
                raise ScenarioValueError(f"{func.__name__}.{name}", value, f"is not {_article(names)}")
        return func(*args, **kwargs)

    checked_call.__wrapped_arguments__ = True
    return checked_call


def _argument_kinds(func: Callable, signature: inspect.Signature) -> dict[str, tuple]:
    """Each checked parameter's allowed classes (an annotation that names nothing importable is not checked)."""
    kinds: dict[str, tuple] = {}
    for name, parameter in signature.parameters.items():
        annotation = parameter.annotation
        if isinstance(annotation, str):
            try:
                annotation = eval(annotation, func.__globals__)  # noqa: S307 - the module's own annotation
            except (NameError, AttributeError, TypeError):
                continue
        if annotation is not inspect.Parameter.empty and (allowed := _package_kinds(annotation)):
            kinds[name] = allowed
    return kinds


def _article(names: str) -> str:
    return ("an " if names[0] in "AEIOU" else "a ") + names
