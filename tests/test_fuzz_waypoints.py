"""Waypoint CSV files as a careless or hostile user writes them: refused in one line naming the file
(and the line, column and value where there is one), by size and type before reading, in bounded time;
a spreadsheet's byte-order mark accepted."""
import math
import os
import re
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gekko_tow.checks import ALTITUDE, FILE_BYTES, MAX_HARMONICS, MAX_WAYPOINTS, WAYPOINT_SPAN
from gekko_tow.errors import ScenarioError
from gekko_tow.model.demands import check_path_demands
from gekko_tow.model.fitted import WaypointPath, read_waypoints
from gekko_tow.model.system import load_system

HEADER = "n_m,e_m,d_m\n"
LINE = "0,0,-100\n100,0,-100\n"


def _refused(path, text, **kwargs):
    start = time.perf_counter()
    with pytest.raises(ScenarioError, match=text) as caught:
        WaypointPath(str(path), **({"ground_speed": 10.0} | kwargs))
    message = str(caught.value)
    assert "\n" not in message and str(path) in message and len(message) < 400
    assert time.perf_counter() - start < 20.0  # generous: it took well under 1 s where it once hung
    return message


def test_a_fifo_is_refused_without_being_opened(tmp_path):
    fifo = tmp_path / "track.csv"
    os.mkfifo(fifo)
    _refused(fifo, "is not a regular file")  # opening it would block for ever


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_a_device_is_refused(device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    _refused(device, "is not a regular file")


def test_a_directory_is_refused(tmp_path):
    _refused(tmp_path, "is a directory")


def test_an_oversize_file_is_refused_by_its_size(tmp_path):
    path = tmp_path / "track.csv"
    with open(path, "w") as handle:  # a million rows: refused from its size, not read
        handle.write(HEADER + "0,0,-100\n" * 1_000_000)
    assert path.stat().st_size > FILE_BYTES
    _refused(path, f"is larger than {FILE_BYTES} bytes")


def test_more_rows_than_the_cap_are_refused(tmp_path):
    path = tmp_path / "track.csv"
    path.write_text(HEADER + "".join(f"{k},0,-100\n" for k in range(MAX_WAYPOINTS + 1)))
    _refused(path, f"more than {MAX_WAYPOINTS} waypoints")
    path.write_text(HEADER + "".join(f"{k},0,-100\n" for k in range(MAX_WAYPOINTS)))
    assert len(read_waypoints(path)[1]) == MAX_WAYPOINTS


@pytest.mark.parametrize("cell", ["1" * 200_000, '"' + "1" * 200_000 + '"'])
def test_a_huge_cell_is_refused_with_its_line(tmp_path, cell):
    path = tmp_path / "track.csv"
    path.write_text(HEADER + "0,0,-100\n0,0," + cell + "\n")
    _refused(path, "line 3")


def test_a_spreadsheets_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "track.csv"
    path.write_text(HEADER + LINE, encoding="utf-8-sig")
    assert path.read_bytes().startswith(b"\xef\xbb\xbf")
    assert WaypointPath(str(path), ground_speed=10.0).fit_error_m < 1e-6


@pytest.mark.parametrize("data, text", [
    (b"n_m,e_m,d_m\n0,0,-100\n\xe9,0,-100\n", "not UTF-8 text"),
    (b"\xff\xfen\x00_\x00m\x00", "not UTF-8 text"),  # UTF-16
    (b"", "empty waypoint file"),
    (b"n_m,e_m,d_m\n0,0,-100\n\x00,0,-100\n", "line 3"),
])
def test_undecodable_or_empty_files_are_refused(tmp_path, data, text):
    path = tmp_path / "track.csv"
    path.write_bytes(data)
    _refused(path, text)


@pytest.mark.parametrize("rows, text", [
    ("0,0,5\n100,0,-100\n",
     "line 2: d_m = '5' m is out of range: the altitude -d_m must be " + re.escape(ALTITUDE.allowed())),
    ("0,0,-100\n100,0,0\n", "line 3: d_m = '0'"),
    ("0,0,-100\n100,0,-1e6\n", "line 3: d_m = '-1e6'"),
    ("0,1e9,-100\n100,0,-100\n", "line 2: e_m = '1e9' m is out of range"),
    ("0,0,-100\n100,0,-inf\n", "line 3: d_m = '-inf' m is out of range: the altitude -d_m must be finite"),
])
def test_waypoints_below_the_ground_or_far_away_are_refused(tmp_path, rows, text):
    path = tmp_path / "track.csv"
    path.write_text(HEADER + rows)
    _refused(path, text)


def test_a_span_beyond_the_limit_is_refused_before_any_sampling(tmp_path):
    path = tmp_path / "track.csv"
    path.write_text("time_s,n_m,e_m,d_m\n0,0,0,-100\n1e5,100,0,-100\n")
    _refused(path, "span = 100000.0 s is out of range: from the first to the last must be "
             + re.escape(WAYPOINT_SPAN.allowed()),
             ground_speed=None)
    path.write_text(HEADER + "0,0,-100\n100000,0,-100\n")  # timed by a slow ground speed: 1e5 s
    _refused(path, "span = 100000.0 s", ground_speed=1.0)


def test_the_largest_files_are_checked_in_bounded_time(tmp_path):
    """MAX_WAYPOINTS rows: the open path's fit check and flyability check, and the closed path's harmonic
    search (capped at MAX_HARMONICS), each take seconds at most."""
    path = tmp_path / "track.csv"
    n = MAX_WAYPOINTS
    path.write_text(HEADER + "".join(f"{100 * math.cos(2 * math.pi * k / n)},{100 * math.sin(2 * math.pi * k / n)},"
                                     f"{-100 - (k % 7)}\n" for k in range(n)))
    start = time.perf_counter()
    open_path = WaypointPath(str(path), ground_speed=10.0)
    span = float(open_path._times[-1] - open_path._times[0])
    with pytest.raises(ScenarioError, match="turn at"):  # its 7-row zigzag turns faster than the mothership can
        check_path_demands(load_system("flight_test"), open_path, (0.0, 0.0, 0.0), 0.0, span)
    assert time.perf_counter() - start < 30.0
    message = _refused(path, "misses one by", closed=True)  # the 7-row zigzag needs more than the cap
    assert f"with {MAX_HARMONICS} harmonics" in message


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=300) | st.text(alphabet="0123456789.,-+eE#\n\r\t \"nan;time_sdm", max_size=300)
       .map(lambda t: t.encode()))
def test_any_bytes_are_accepted_or_refused_in_one_line(tmp_path, data):
    path = tmp_path / "fuzz.csv"
    path.write_bytes(data)
    try:
        WaypointPath(str(path), ground_speed=10.0)
    except ScenarioError as err:
        assert "\n" not in str(err) and str(path) in str(err) or str(err).startswith("WaypointPath.")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(rows=st.lists(st.tuples(*[st.floats(allow_nan=True, allow_infinity=True, width=64)] * 3), min_size=2,
                     max_size=8))
def test_any_numbers_are_accepted_or_refused_naming_the_file(tmp_path, rows):
    path = tmp_path / "fuzz.csv"
    path.write_text(HEADER + "".join(",".join(repr(v) for v in row) + "\n" for row in rows))
    try:
        WaypointPath(str(path), ground_speed=10.0)
    except ScenarioError as err:
        assert "\n" not in str(err) and str(path) in str(err)
    else:
        assert all(ALTITUDE.contains(-d) for _, _, d in rows)
