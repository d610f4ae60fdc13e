"""The system description: shipped Table-1 values, derived cable properties, and that every kind
of malformed model file is rejected with a message naming the field and the offending value."""

import dataclasses
import importlib.metadata
import importlib.resources
import json
import math
import textwrap
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gekko_tow.checks import CABLE_LENGTH, LINKS
from gekko_tow.errors import GekkoTowError, ModelError, ModelFileError, ModelValueError
from gekko_tow.model.system import (
    Atmosphere,
    Band,
    Cable,
    available_systems,
    load_system,
    system_from_dict,
)

# A complete, valid model file; each malformed case below edits exactly one piece of it.
VALID = textwrap.dedent("""\
    [mothership]
    mass = 1.76
    lift_coefficient = 0.28
    drag_coefficient = 0.06
    wing_area = 0.307
    wing_span = 1.4

    [drogue]
    mass = 0.32
    lift_coefficient = 0.01
    drag_coefficient = 0.42
    wing_area = 0.055
    diameter = 0.3

    [cable]
    mass = 0.02
    length = 85.0
    youngs_modulus = 1.9e9
    diameter = 0.46e-3
    links = 2

    [atmosphere]
    air_density = 1.225
    gravity = 9.81
    speed_of_sound = 340.3

    [limits]
    airspeed = [10.0, 20.0]
    flight_path_angle = [-0.35, 0.35]
    heading_rate = [-0.35, 0.35]
    tension = [0.0, 10.0]
""")
ATMOSPHERE_BLOCK = "[atmosphere]\nair_density = 1.225\ngravity = 9.81\nspeed_of_sound = 340.3\n"
SYNTAX_ERROR_LINE = VALID.splitlines().index("mass = 0.32") + 1


def edited(old: str, new: str) -> str:
    """VALID with ``old`` (which must occur exactly once) replaced, so no case silently no-ops."""
    assert VALID.count(old) == 1, old
    return VALID.replace(old, new)


def write(tmp_path, text: str):
    path = tmp_path / "system.toml"
    path.write_text(text, encoding="utf-8")
    return path


MALFORMED = [
    pytest.param(edited("length = 85.0", "length = -85.0"), ModelValueError,
                 ["cable.length = -85.0 m is out of range: must be in [1, 10000] m"], id="negative-length"),
    pytest.param(edited("length = 85.0", "length = 0.0"), ModelValueError,
                 ["cable.length", "0.0", "in [1, 10000] m"], id="zero-length"),
    pytest.param(edited("mass = 1.76", "mass = 0"), ModelValueError,
                 ["mothership.mass", "0.0", "in [0.0001, 10000] kg"], id="zero-mass"),
    pytest.param(edited("diameter = 0.46e-3", "diameter = -0.46e-3"), ModelValueError,
                 ["cable.diameter", "-0.00046", "in [1e-05, 0.1] m"], id="negative-diameter"),
    pytest.param(edited("youngs_modulus = 1.9e9", "youngs_modulus = 0.0"), ModelValueError,
                 ["cable.youngs_modulus", "0.0", "in [1e+06, 1e+13] Pa"], id="zero-modulus"),
    pytest.param(edited("links = 2", "links = 0"), ModelValueError,
                 ["cable.links", "0", "in [1, 20]"], id="zero-links"),
    pytest.param(edited("links = 2", "links = 2.5"), ModelValueError,
                 ["cable.links", "2.5", "not an integer"], id="fractional-links"),
    pytest.param(edited("links = 2", 'links = "two"'), ModelValueError,
                 ["cable.links", "'two'", "not an integer"], id="string-links"),
    pytest.param(edited("links = 2", "links = true"), ModelValueError,
                 ["cable.links", "True", "not an integer"], id="bool-links"),
    pytest.param(edited("links = 2", "links = 2\ncolour = 'red'"), ModelFileError,
                 ["unknown key cable.colour", "[cable]", "youngs_modulus"], id="unknown-key"),
    pytest.param(edited("wing_span = 1.4\n", ""), ModelFileError,
                 ["missing key mothership.wing_span", "[mothership]"], id="missing-key"),
    pytest.param(VALID + "\n[wind]\nnorth = 0.5\n", ModelFileError,
                 ["unknown section [wind]", "[atmosphere]"], id="unknown-section"),
    pytest.param(edited(ATMOSPHERE_BLOCK, ""), ModelFileError,
                 ["missing section [atmosphere]"], id="missing-section"),
    pytest.param(edited("wing_area = 0.307", 'wing_area = "big"'), ModelValueError,
                 ["mothership.wing_area", "'big'", "not a number"], id="non-numeric"),
    pytest.param(edited("wing_span = 1.4", "wing_span = [1.4, 1.5]"), ModelValueError,
                 ["mothership.wing_span", "[1.4, 1.5]", "not a number"], id="list-for-scalar"),
    pytest.param(edited("airspeed = [10.0, 20.0]", "airspeed = [20.0, 10.0]"), ModelValueError,
                 ["limits.airspeed", "[20.0, 10.0]", "low < high"], id="band-low-above-high"),
    pytest.param(edited("tension = [0.0, 10.0]", "tension = [5.0, 5.0]"), ModelValueError,
                 ["limits.tension", "[5.0, 5.0]", "low < high"], id="band-low-equals-high"),
    pytest.param(edited("airspeed = [10.0, 20.0]", "airspeed = 14.0"), ModelValueError,
                 ["limits.airspeed", "14.0", "[low, high]"], id="band-not-a-pair"),
    pytest.param(edited("mass = 0.32", "mass = = 0.32"), ModelFileError,
                 ["invalid TOML", f"line {SYNTAX_ERROR_LINE}"], id="toml-syntax-error"),
    pytest.param(None, ModelFileError, ["no such model file"], id="nonexistent-file"),
]


@pytest.mark.parametrize("text, error, fragments", MALFORMED)
def test_malformed_file_is_rejected_naming_field_and_value(tmp_path, text, error, fragments):
    path = write(tmp_path, text) if text is not None else tmp_path / "missing.toml"
    with pytest.raises(error) as caught:
        load_system(path)
    message = str(caught.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message
    assert caught.value.path == path
    assert isinstance(caught.value, ValueError)


def test_shipped_flight_test_has_table_1_values():
    system = load_system("flight_test")
    assert system.name == "flight_test"
    assert dataclasses.astuple(system.mothership) == (1.76, 0.28, 0.06, 0.307, 1.4)
    assert dataclasses.astuple(system.drogue) == (0.32, 0.01, 0.42, 0.055, 0.3)
    assert dataclasses.astuple(system.cable) == (0.02, 85.0, 1.9e9, 0.46e-3, 2)
    assert dataclasses.astuple(system.atmosphere) == (1.225, 9.81, 340.3)
    limits = system.limits
    assert (limits.airspeed, limits.flight_path_angle) == (Band(10.0, 20.0), Band(-0.35, 0.35))
    assert (limits.heading_rate, limits.tension) == (Band(-0.35, 0.35), Band(0.0, 10.0))


def test_cable_derived_properties():
    cable = load_system("flight_test").cable
    assert cable.area == pytest.approx(1.6619e-7, rel=1e-4)
    assert cable.axial_stiffness == pytest.approx(315.8, rel=1e-3)
    assert cable.link_length == 42.5
    assert cable.link_mass == 0.01
    assert cable.link_stiffness == pytest.approx(315.76 / 42.5, rel=1e-4)


def test_loading_by_path_names_the_system_after_the_file(tmp_path):
    from_path = load_system(write(tmp_path, VALID))
    assert from_path.name == "system"
    assert dataclasses.replace(from_path, name="flight_test") == load_system("flight_test")


def test_with_links_changes_only_the_discretisation():
    system = load_system("flight_test")
    five = system.with_links(5)
    assert five.cable.links == 5 and five.cable.link_length == 17.0
    assert dataclasses.replace(five.cable, links=2) == system.cable
    assert (five.name, five.mothership, five.drogue) == (system.name, system.mothership,
                                                        system.drogue)
    assert system.cable.links == 2


@pytest.mark.parametrize("links", [0, -1, 2.5, "2", True])
def test_with_links_is_validated(links):
    with pytest.raises(ModelValueError, match=r"cable\.links"):
        load_system("flight_test").with_links(links)


def test_direct_construction_message_format():
    with pytest.raises(ModelValueError) as caught:
        Cable(mass=0.02, length=-85.0, youngs_modulus=1.9e9, diameter=0.46e-3, links=2)
    assert str(caught.value) == "cable.length = -85.0 m is out of range: must be in [1, 10000] m"
    assert (caught.value.field, caught.value.value) == ("cable.length", -85.0)


def test_non_finite_values_are_rejected():
    with pytest.raises(ModelValueError, match=r"atmosphere\.air_density = nan .*finite"):
        Atmosphere(air_density=math.nan, gravity=9.81, speed_of_sound=340.3)
    with pytest.raises(ModelValueError, match=r"band\.high = inf .*finite"):
        Band(0.0, math.inf)


def test_integers_become_floats_and_lift_may_be_negative(tmp_path):
    text = edited("mass = 1.76", "mass = 2").replace("lift_coefficient = 0.",
                                                     "lift_coefficient = -0.")
    system = load_system(write(tmp_path, text))
    assert system.mothership.mass == 2.0 and type(system.mothership.mass) is float
    assert (system.mothership.lift_coefficient, system.drogue.lift_coefficient) == (-0.28, -0.01)


def test_negative_drag_is_rejected(tmp_path):
    with pytest.raises(ModelValueError, match=r"drogue\.drag_coefficient = -0\.42 .*in \[0, 10\]"):
        load_system(write(tmp_path, edited("drag_coefficient = 0.42", "drag_coefficient = -0.42")))


@pytest.mark.parametrize("field, band, rule", [
    ("airspeed", Band(0.0, 20.0), "low must be > 0"),
    ("tension", Band(-1.0, 10.0), "low must be >= 0"),
    ("flight_path_angle", Band(-0.35, 1.6), "within (-pi/2, pi/2)"),
])
def test_limit_specific_rules(field, band, rule):
    limits = load_system("flight_test").limits
    with pytest.raises(ModelValueError) as caught:
        dataclasses.replace(limits, **{field: band})
    assert f"limits.{field} = [{band.low}, {band.high}]" in str(caught.value)
    assert rule in str(caught.value)


def test_systems_are_immutable():
    system = load_system("flight_test")
    with pytest.raises(dataclasses.FrozenInstanceError):
        system.cable.links = 3  # type: ignore[misc]


def test_tow_system_checks_its_parts():
    system = load_system("flight_test")
    with pytest.raises(ModelValueError, match="cable"):
        dataclasses.replace(system, cable=system.drogue)
    with pytest.raises(ModelValueError, match="name"):
        dataclasses.replace(system, name="")


def test_system_from_dict_without_a_file_has_no_path():
    with pytest.raises(ModelFileError) as caught:
        system_from_dict({"cable": {}}, "partial")
    assert caught.value.path is None
    assert "missing sections [mothership], [drogue], [atmosphere], [limits]" in str(caught.value)


def test_available_systems_lists_flight_test():
    assert "flight_test" in available_systems()


def test_unknown_shipped_name_lists_the_available_ones():
    with pytest.raises(ModelFileError) as caught:
        load_system("no_such_system")
    assert "'no_such_system'" in str(caught.value) and "flight_test" in str(caught.value)


def test_errors_form_one_value_error_hierarchy():
    assert issubclass(ModelFileError, ModelError) and issubclass(ModelValueError, ModelError)
    assert issubclass(ModelError, ValueError) and issubclass(ModelError, GekkoTowError)


def test_the_tests_run_against_the_installed_package():
    """conftest.py drops the checkout from sys.path: what is tested is what ``pip install .``
    installed, package data included (``gekko_tow.models`` exists only in the install).

    The imported ``gekko_tow`` must be the distribution's own file, wherever its environment
    lives (a ``.venv`` inside the checkout included); an editable install must point at a
    checkout, and the package must come from there."""
    import gekko_tow

    imported = Path(gekko_tow.__file__).resolve()
    dist = importlib.metadata.distribution("gekko_tow")
    origin = json.loads(dist.read_text("direct_url.json") or "{}")
    if origin.get("dir_info", {}).get("editable", False):
        source = Path(origin["url"].removeprefix("file://")).resolve()
        assert imported == source / "gekko_tow" / "__init__.py"
    else:
        checkout = Path(__file__).resolve().parent.parent / "gekko_tow" / "__init__.py"
        assert imported != checkout, "the checkout is imported, not the installed package"
        installed = [f for f in dist.files or () if f.as_posix() == "gekko_tow/__init__.py"]
        assert len(installed) == 1, "the distribution does not list gekko_tow/__init__.py"
        assert imported == Path(dist.locate_file(installed[0])).resolve(), \
            f"imported {imported}, not the installed package"
    assert importlib.resources.files("gekko_tow.models").joinpath("flight_test.toml").is_file()
    assert gekko_tow.load_system("flight_test").cable.length == 85.0


@given(length=st.floats(CABLE_LENGTH.low, CABLE_LENGTH.high), links=st.integers(LINKS.low, LINKS.high))
def test_links_partition_the_cable(length, links):
    cable = Cable(mass=0.02, length=length, youngs_modulus=1.9e9, diameter=0.46e-3, links=links)
    assert cable.link_length * links == pytest.approx(length)
    assert cable.link_mass * links == pytest.approx(0.02)
    assert cable.link_stiffness * cable.link_length == pytest.approx(cable.axial_stiffness)
