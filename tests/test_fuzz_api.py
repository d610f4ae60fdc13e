"""Every public constructor rejects nonsense at once with the package's own error naming the argument.

Each field declared with a rule (gekko_tow.checks) is fed values its rule must refuse — wrong
types, bools for numbers, NaN and infinities, values just outside its range, and (hypothesis)
any float outside it — with every other argument valid; then the cross-argument checks and the
loaders' arguments.  No other exception type may escape.
"""
import dataclasses
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gekko_tow as gt
from gekko_tow.checks import (
    MAX_SAMPLES,
    MAX_STEPS,
    Choice,
    Flag,
    Instance,
    Integer,
    Lines,
    OneOf,
    OrNone,
    Real,
    Text,
    Vector,
)
from gekko_tow.errors import GekkoTowError, ModelError, ScenarioError
from gekko_tow.interface.scenario import SimulationScenario, TrackingScenario
from gekko_tow.model.system import Atmosphere, Band, Cable, Drogue, Mothership

SYSTEM = gt.load_system("flight_test")
CIRCLE = gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0)
PROBLEM = gt.TrackingProblem(SYSTEM, CIRCLE, (0.0, 0.0, 0.0), 12.0)
LOITER = gt.LoiterCircle((0.0, 0.0), 100.0, 125.0, 14.0, (0.5, -4.0, 0.0))

# A valid call of each constructor; each test changes one argument.
VALID = {
    gt.ConstantGroundSpeedCircle: dict(radius=100.0, ground_speed=12.0, altitude=100.0),
    gt.ConstantAirspeedCircle: dict(radius=100.0, airspeed=12.0, altitude=100.0, wind=(0.0, 5.0, 0.0)),
    gt.StraightToOrbit: {},
    gt.OrbitToStraight: {},
    gt.LoiterCircle: dict(center_ne=(0.0, 0.0), radius=100.0, altitude=125.0, speed=14.0, wind=(0.5, -4.0, 0.0)),
    gt.Racetrack: dict(radius=100.0, straight_length=200.0, ground_speed=12.0, altitude=100.0),
    gt.FigureEight: dict(length=400.0, width=200.0, ground_speed=12.0, altitude=100.0),
    gt.CableModel: {},
    gt.MPCTuning: {},
    gt.AltitudeFloor: dict(min_altitude_m=100.0),
    gt.TrackingProblem: dict(system=SYSTEM, path=CIRCLE, wind=(0.0, 0.0, 0.0), duration=12.0),
    TrackingScenario: dict(name="a", title="b", problem=PROBLEM, tuning=gt.MPCTuning()),
    SimulationScenario: dict(name="a", title="b", system=SYSTEM, mothership=LOITER, cable_model=gt.CableModel(),
                             output_step=0.5, duration=4.0, periodic_options={}, rtol=1e-6),
    Atmosphere: dataclasses.asdict(SYSTEM.atmosphere),
    Mothership: dataclasses.asdict(SYSTEM.mothership),
    Drogue: dataclasses.asdict(SYSTEM.drogue),
    Cable: dataclasses.asdict(SYSTEM.cable),
    Band: dict(low=0.0, high=1.0),
}
# The system's parts name their fields as in a model file (cable.links); the rest by class.
OWNER = {Atmosphere: "atmosphere", Mothership: "mothership", Drogue: "drogue", Cable: "cable", Band: "band"}


def invalid(rule) -> list:
    """Values ``rule`` must refuse."""
    junk = [None, "1", b"1", [], {}, object(), complex(1, 1)]
    if isinstance(rule, OrNone):
        return [v for v in invalid(rule.rule) if v is not None]
    if isinstance(rule, Real):
        out = junk + [True, np.bool_(False), [1.0], math.nan, math.inf, -math.inf]
        for bound, excluded, sign in ((rule.low, rule.open in ("low", "both"), -1),
                                      (rule.high, rule.open in ("high", "both"), 1)):
            if math.isfinite(bound):
                out.append(bound + sign * max(1.0, abs(bound)))
                if excluded:
                    out.append(bound)
        return out
    if isinstance(rule, Integer):
        return junk + [True, float(rule.low), rule.low - 1, rule.high + 1, 10 ** 30, np.float64(rule.low)]
    if isinstance(rule, Flag):
        return junk + [1, 0, 1.0, "true", "yes"]
    if isinstance(rule, Choice):
        return junk + [1, True, "nope", rule.options[0].upper() + "!"]
    if isinstance(rule, Text):
        return [None, 1, b"x", ["a"], True]
    if isinstance(rule, Vector):
        n = rule.length
        out = [None, "ab" * n, 1.0, [1.0] * (n + 1), [1.0] * (n - 1), [True] * n, ["1"] * n, [math.nan] * n,
               [math.inf] + [0.0] * (n - 1), {"a": 1}, np.zeros(n + 1)]
        if math.isfinite(rule.component.high):
            out.append([rule.component.high * 2] + [0.0] * (n - 1))
        if rule.norm is not None and math.isfinite(rule.norm.high):
            out.append([rule.norm.high * 0.9] * n)  # each component fine, the magnitude not
        return out
    if isinstance(rule, Instance):
        return [None, "flight_test", 5, True, object(), [1.0]]
    if isinstance(rule, OneOf):
        return junk + [True, max(rule.options) + 1, str(rule.options[0]), float(rule.options[0])]
    if isinstance(rule, Lines):
        return [None, 1, "tol 1e-8", ["tol"], ["tol 1e-8 extra"], [1], [None], {"tol": 1}]
    raise AssertionError(f"no invalid values for {rule!r}")


FIELDS = [(cls, f.name) for cls in VALID for f in dataclasses.fields(cls) if "rule" in f.metadata]


def _error_of(cls):
    return ModelError if cls in OWNER else ScenarioError


@pytest.mark.parametrize("cls, name", FIELDS, ids=[f"{c.__name__}.{n}" for c, n in FIELDS])
def test_constructor_rejects_bad_arguments_naming_them(cls, name):
    values = invalid({f.name: f for f in dataclasses.fields(cls)}[name].metadata["rule"])
    for value in values:
        with pytest.raises(GekkoTowError) as caught:
            cls(**{**VALID[cls], name: value})
        err = caught.value
        assert isinstance(err, _error_of(cls)), repr(err)
        assert f"{OWNER.get(cls, cls.__name__)}.{name} = " in str(err), str(err)
        assert "\n" not in str(err)


def test_every_constructor_argument_has_a_rule():
    unchecked = [f"{cls.__name__}.{f.name}" for cls in VALID for f in dataclasses.fields(cls)
                 if f.init and "rule" not in f.metadata]
    assert unchecked == []
    assert sum(len(invalid(f.metadata["rule"])) for cls in VALID for f in dataclasses.fields(cls)
               if "rule" in f.metadata) >= 300


REAL_FIELDS = [(cls, f.name, f.metadata["rule"]) for cls in VALID for f in dataclasses.fields(cls)
               if isinstance(getattr(f.metadata.get("rule"), "rule", f.metadata.get("rule")), Real)]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_any_float_outside_a_range_is_rejected(data):
    cls, name, rule = data.draw(st.sampled_from(REAL_FIELDS))
    rule = getattr(rule, "rule", rule)
    below = st.floats(max_value=rule.low, exclude_max=rule.open not in ("low", "both")) \
        if math.isfinite(rule.low) else st.just(-math.inf)
    above = st.floats(min_value=rule.high, exclude_min=rule.open not in ("high", "both")) \
        if math.isfinite(rule.high) else st.just(math.inf)
    value = data.draw(st.one_of(below, above, st.just(math.nan)))
    with pytest.raises(_error_of(cls), match=rf"{OWNER.get(cls, cls.__name__)}\.{name} = .* out of range"):
        cls(**{**VALID[cls], name: value})


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_any_float_inside_a_path_range_is_accepted(data):
    cls, name, rule = data.draw(st.sampled_from([f for f in REAL_FIELDS if f[0] is gt.ConstantGroundSpeedCircle]))
    value = data.draw(st.floats(rule.low, rule.high))
    assert getattr(cls(**{**VALID[cls], name: value}), name) == value


def _raises(error, text, call, *args, **kwargs):
    with pytest.raises(error) as caught:
        call(*args, **kwargs)
    assert text in str(caught.value), str(caught.value)
    assert "\n" not in str(caught.value)


def test_the_issues_calls_are_refused_at_construction():
    _raises(ScenarioError, "TrackingProblem.system = 'flight_test' is not a TowSystem", gt.TrackingProblem,
            system="flight_test", path=None, wind=(0.0, 0.0, 0.0), duration=12.0, step=True, tension_limits="yes")
    _raises(ScenarioError, "TrackingProblem.path = None is not a desired path", gt.TrackingProblem,
            SYSTEM, None, (0.0, 0.0, 0.0), 12.0)
    _raises(ScenarioError, "TrackingProblem.step = True is not a number", gt.TrackingProblem,
            SYSTEM, CIRCLE, (0.0, 0.0, 0.0), 12.0, step=True)
    _raises(ScenarioError, "TrackingProblem.tension_limits = 'yes' is not true or false", gt.TrackingProblem,
            SYSTEM, CIRCLE, (0.0, 0.0, 0.0), 12.0, tension_limits="yes")
    _raises(ScenarioError, "ConstantGroundSpeedCircle.center_ne = (0.0,) is not a list of 2 numbers",
            gt.ConstantGroundSpeedCircle, 100.0, 12.0, 100.0, center_ne=(0.0,), theta0=math.nan)
    _raises(ScenarioError, "ConstantGroundSpeedCircle.theta0 = nan rad is out of range",
            gt.ConstantGroundSpeedCircle, 100.0, 12.0, 100.0, theta0=math.nan)
    _raises(ScenarioError, "MPCTuning.max_time = inf s is out of range: must be finite and in (0, 86400] s",
            gt.MPCTuning, max_time=math.inf)


@pytest.mark.parametrize("kwargs, text", [
    (dict(duration=13.0), "TrackingProblem.duration = 13.0 s is not a whole number (>= 2) of steps of step = 2.0 s"),
    (dict(duration=3600.0, step=0.1), f"at most {MAX_STEPS}"),
    (dict(initial="free", lead_in=3.0), "TrackingProblem.lead_in = 3.0 s is not a whole number"),
    (dict(wind=(0.0, 15.0, 0.0)), "TrackingProblem.wind = [0.0, 15.0, 0.0] m/s is too strong for the fly-in"),
    (dict(wind=(0.0, 45.0, 0.0), path=gt.StraightToOrbit()), "makes the path unflyable"),
    (dict(wind=(0.0, 5.0, 0.0), path=gt.ConstantAirspeedCircle(100.0, 12.0, 100.0, (0.0, 4.0, 0.0))),
     "differs from the wind the path is flown in"),
])
def test_problems_that_cannot_be_started_or_tracked_are_refused(kwargs, text):
    _raises(ScenarioError, text, gt.TrackingProblem, **{**VALID[gt.TrackingProblem], **kwargs})


@pytest.mark.parametrize("kwargs, text", [
    (dict(output_step=5.0), "SimulationScenario.output_step = 5.0 s is out of range: must be <= duration = 4 s"),
    (dict(duration=90_000.0, output_step=0.5), f"at most {MAX_SAMPLES}"),
    (dict(duration=None, periodic_options={"max_laps": 100}, output_step=0.01), f"at most {MAX_SAMPLES}"),
    (dict(periodic_options={"laps": 3}), "unknown key laps"),
    (dict(periodic_options={"max_laps": 1}), "SimulationScenario.max_laps = 1"),
    (dict(periodic_options={"tolerance": -1.0}), "SimulationScenario.tolerance = -1.0 m"),
])
def test_simulations_too_big_or_malformed_are_refused(kwargs, text):
    _raises(ScenarioError, text, SimulationScenario, **{**VALID[SimulationScenario], **kwargs})


@pytest.mark.parametrize("kwargs, text", [
    (dict(speed=4.0), "LoiterCircle.speed = 4.0 m/s does not beat wind"),
    (dict(speed=4.0, speed_reference="ground"), None),  # a ground-speed loiter need not beat the wind
])
def test_loiter_wind_margin(kwargs, text):
    args = {**VALID[gt.LoiterCircle], **kwargs}
    if text is None:
        assert gt.LoiterCircle(**args).speed == 4.0
    else:
        _raises(ScenarioError, text, gt.LoiterCircle, **args)


@pytest.mark.parametrize("kwargs, text", [
    (dict(times=[0.0]), "PiecewiseLinearAcceleration.times = [0.0] is not at least two"),
    (dict(times=[0.0, 0.0]), "PiecewiseLinearAcceleration.times"),
    (dict(times="soon"), "PiecewiseLinearAcceleration.times = 'soon' is not a 1-D array of numbers"),
    (dict(times=[[0.0, 1.0]]), "PiecewiseLinearAcceleration.times"),
    (dict(times=[0.0, math.nan]), "PiecewiseLinearAcceleration.times"),
    (dict(accelerations=np.zeros((3, 3))), "PiecewiseLinearAcceleration.accelerations"),
    (dict(accelerations=[[0.0, 0.0, math.inf]] * 2), "PiecewiseLinearAcceleration.accelerations"),
    (dict(accelerations=None), "PiecewiseLinearAcceleration.accelerations"),
    (dict(position0=(0.0, 0.0)), "PiecewiseLinearAcceleration.position0"),
    (dict(air_velocity0="fast"), "PiecewiseLinearAcceleration.air_velocity0"),
    (dict(wind=(0.0, math.nan, 0.0)), "PiecewiseLinearAcceleration.wind"),
])
def test_piecewise_linear_acceleration_arguments(kwargs, text):
    args = dict(times=[0.0, 1.0], accelerations=np.zeros((2, 3)), position0=(0.0, 0.0, -100.0),
                air_velocity0=(12.0, 0.0, 0.0), wind=(0.0, 0.0, 0.0))
    _raises(ScenarioError, text, gt.PiecewiseLinearAcceleration, **{**args, **kwargs})


def test_system_wholes_check_their_parts():
    _raises(ModelError, "name = '' is not a non-empty string", dataclasses.replace, SYSTEM, name="")
    _raises(ModelError, "cable = 'steel' is not a Cable", dataclasses.replace, SYSTEM, cable="steel")
    _raises(ModelError, "limits.airspeed = None is not a Band", dataclasses.replace, SYSTEM.limits, airspeed=None)
    _raises(ModelError, "band = [2.0, 1.0] is out of range: must have low < high", Band, 2.0, 1.0)
    _raises(ModelError, "cable.links = 21", SYSTEM.with_links, 21)


@pytest.fixture
def odd_files(tmp_path):
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    (tmp_path / "folder.toml").mkdir()
    (tmp_path / "big.toml").write_text("# " + "x" * (1 << 20) + "\n")
    (tmp_path / "deep.toml").write_text("x = " + "[" * 50_000 + "]" * 50_000 + "\n")
    (tmp_path / "latin1.toml").write_bytes(b"title = '\xe9'\n")
    return tmp_path


@pytest.mark.parametrize("load, error", [(gt.load_system, ModelError), (gt.load_scenario, ScenarioError)])
@pytest.mark.parametrize("name, text", [
    ("pipe.toml", "is not a regular file"), ("folder.toml", "is a directory"),
    ("big.toml", "is larger than 1048576 bytes"), ("deep.toml", "nested too deeply"),
    ("latin1.toml", "not UTF-8 text"), ("missing.toml", "no such"), ("nul\x00.toml", "cannot read"),
])
def test_loaders_refuse_files_they_cannot_read_naming_them(odd_files, load, error, name, text):
    path = odd_files / name
    with pytest.raises(error) as caught:
        load(path)
    assert str(path) in str(caught.value) or "nul" in str(caught.value)
    assert text in str(caught.value)


@pytest.mark.parametrize("load, error", [(gt.load_system, ModelError), (gt.load_scenario, ScenarioError)])
@pytest.mark.parametrize("source", [None, 5, ["flight_test"], b"flight_test"])
def test_loaders_refuse_a_source_that_is_no_name_or_path(load, error, source):
    with pytest.raises(error, match=r"\.source = "):
        load(source)


def test_loaders_refuse_unknown_shipped_names():
    _raises(ModelError, "no shipped system named 'nope\\x00'", gt.load_system, "nope\x00")
    _raises(ScenarioError, "no shipped scenario named ''", gt.load_scenario, "")
    _raises(ModelError, "/dev/zero: is not a regular file", gt.load_system, "/dev/zero")
