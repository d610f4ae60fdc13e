"""gekko-tow export: the geodetic round trip, the mission file read back, the replay check that the
exported setpoints still fly the drogue, and bad input in one line."""
import contextlib
import dataclasses
import io
import json
import math

import numpy as np
import pandas as pd
import pytest

import gekko_tow as gt
from gekko_tow.interface.cli import main
from gekko_tow.model.table import TIME
from gekko_tow.reporting import export as ex
from gekko_tow.simulation.replay import DRIFT_LIMIT_M, flown_mothership

# 10 s of the 5 m/s orbit from the fly-in in 5 steps of 2 s, 2 links: about 8 s of CPU (GEKKO), measured.
PROBLEM = gt.TrackingProblem(gt.load_system("flight_test"), gt.ConstantGroundSpeedCircle(100.0, 12.0, 100.0),
                             (0.0, 5.0, 0.0), 10.0, step=2.0)
HOME = "60,25,150"
# the equator at Greenwich, 60 deg N, either side of the antimeridian, high in the south, and by the pole
HOMES = [ex.Home(0.0, 0.0, 0.0), ex.Home(60.0, 25.0, 150.0), ex.Home(0.5, 179.999, 30.0),
         ex.Home(-45.0, -179.9995, 4000.0), ex.Home(89.99, -180.0, 0.0)]
# WGS-84's meridian radius of curvature at the equator, a(1 - e²): 1 km north there is 1000/M rad of latitude
MERIDIAN_RADIUS_EQUATOR_M = 6378137.0 * (1 - 0.00669437999014)


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved") / "result"
    gt.solve_trajectory(PROBLEM).save(folder)
    return folder


@pytest.fixture(scope="module")
def exported(saved, tmp_path_factory):
    """``gekko-tow export`` of the saved result: its exit code, printed lines and output folder."""
    out = tmp_path_factory.mktemp("exported") / "autopilot"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        code = main(["export", str(saved), "--home", HOME, "--out", str(out)])
    return code, printed.getvalue(), out


@pytest.mark.parametrize("home", HOMES, ids=lambda h: f"{h.latitude_deg:g},{h.longitude_deg:g}")
def test_geodetic_round_trip_to_the_millimetre(home):
    rng = np.random.default_rng(1)
    ned = np.vstack([rng.uniform(-5000, 5000, (2, 200)), rng.uniform(-3000, 100, (1, 200))])
    lat, lon, height = ex.to_geodetic(ned, home)
    assert np.all(np.abs(lat) <= 90) and np.all(np.abs(lon) <= 180)
    assert np.abs(ex.to_ned(lat, lon, height, home) - ned).max() < 1e-3


def test_the_conversion_is_the_earths():
    """Not just a pair of inverses: 1 km north at the equator is WGS-84's meridian arc, east across the
    antimeridian wraps the longitude, and straight up is the height."""
    lat, lon, height = ex.to_geodetic(np.array([[1000.0], [0.0], [0.0]]), ex.Home(0.0, 0.0, 0.0))
    assert lat[0] == pytest.approx(math.degrees(1000.0 / MERIDIAN_RADIUS_EQUATOR_M), abs=1e-8)  # 1 mm
    assert lon[0] == pytest.approx(0.0, abs=1e-12)
    assert height[0] == pytest.approx(1000.0 ** 2 / (2 * MERIDIAN_RADIUS_EQUATOR_M), abs=1e-4)  # off the plane
    _, lon, _ = ex.to_geodetic(np.array([[0.0], [1000.0], [0.0]]), ex.Home(0.0, 179.999, 0.0))
    assert lon[0] == pytest.approx(179.999 + math.degrees(1000.0 / 6378137.0) - 360, abs=1e-8)
    _, _, height = ex.to_geodetic(np.array([[0.0], [0.0], [-250.0]]), ex.Home(60.0, 25.0, 150.0))
    assert height[0] == pytest.approx(400.0, abs=1e-6)


def test_the_mission_file_reads_back(saved, exported):
    code, _, out = exported
    assert code == 0
    items = ex.read_mission((out / ex.MISSION_FILE).read_text(encoding="utf-8"))
    result = gt.TrajectoryResult.load(saved)
    times = result.frame[TIME].to_numpy()
    assert len(items) == 1 + len(times)  # the home, then a waypoint at every time point of the solve grid
    home = items[0]
    assert (home.index, home.current, home.frame, home.command) == (0, 1, ex.MAV_FRAME_GLOBAL, ex.MAV_CMD_NAV_WAYPOINT)
    assert (home.latitude_deg, home.longitude_deg, home.altitude_m) == (60.0, 25.0, 150.0)
    assert [i.index for i in items] == list(range(len(items)))
    assert {(i.frame, i.command, i.current, i.autocontinue) for i in items[1:]} == \
        {(ex.MAV_FRAME_GLOBAL_RELATIVE_ALT, ex.MAV_CMD_NAV_WAYPOINT, 0, 1)}
    position, _ = flown_mothership(result.frame, PROBLEM.wind).state(times)
    lat, lon, height = ex.to_geodetic(position, ex.Home.parse(HOME))
    written = np.array([[i.latitude_deg, i.longitude_deg, i.altitude_m] for i in items[1:]])
    assert np.abs(written[:, 0] - lat).max() <= 0.5e-8 and np.abs(written[:, 1] - lon).max() <= 0.5e-8
    assert np.abs(written[:, 2] - (height - 150.0)).max() <= 0.5e-3  # heights above the home
    with pytest.raises(gt.ScenarioError, match="line 1"):
        ex.read_mission("QGC WPL 100\n")
    lines = ex.write_mission(items).splitlines()
    lines[2] = lines[2].rsplit("\t", 1)[0]  # item 1 without its autocontinue
    with pytest.raises(gt.ScenarioError, match="line 3: not a mission item .11 tab-separated fields"):
        ex.read_mission("\n".join(lines))


def test_the_setpoints_are_the_flown_path_in_both_frames(saved, exported):
    code, _, out = exported
    table = pd.read_csv(out / ex.SETPOINTS_CSV)
    description = json.loads((out / ex.SETPOINTS_JSON).read_text(encoding="utf-8"))
    assert description["rate_hz"] == 10.0 and description["rows"] == len(table) == 101
    assert set(description["columns"]) == set(table.columns)
    t = table[TIME].to_numpy()
    assert np.allclose(np.diff(t), 0.1) and t[0] == 0.0 and t[-1] == pytest.approx(10.0)
    ned = table[ex.POSITION].to_numpy().T
    back = ex.to_ned(table[ex.LATITUDE_COLUMN], table[ex.LONGITUDE_COLUMN], table[ex.HEIGHT_COLUMN],
                     ex.Home.parse(HOME))
    assert np.abs(back - ned).max() < 1e-3
    result = gt.TrajectoryResult.load(saved)
    flown = flown_mothership(result.frame, PROBLEM.wind)
    assert np.abs(table[ex.VELOCITY].to_numpy().T - flown.state(t)[1]).max() < 1e-9
    # the velocity is the position's rate: a centred difference of the written positions
    rate = (ned[:, 2:] - ned[:, :-2]) / (t[2:] - t[:-2])
    assert np.abs(rate - table[ex.VELOCITY].to_numpy().T[:, 1:-1]).max() < 0.05


def test_the_replay_check_passes_on_a_good_result(exported):
    code, printed, out = exported
    check = json.loads((out / ex.SETPOINTS_JSON).read_text(encoding="utf-8"))["check"]
    assert code == 0 and check["passed"] and f"within the {DRIFT_LIMIT_M:g} m limit" in printed
    # the quintics through the setpoints fly the replay's cubics: the same drogue, to the integrator's tolerance
    assert check["difference_m"] < 1e-3 and check["mothership_difference_m"] < 1e-3
    assert check["rms_error_m"] == pytest.approx(check["reference_rms_error_m"], abs=1e-3)


def test_sparse_setpoints_are_measured_not_assumed(saved):
    """At 0.3 Hz the samples miss the solve grid's nodes: the quintics fly elsewhere, and the check says how far."""
    result = gt.TrajectoryResult.load(saved)
    home = ex.Home.parse(HOME)
    check = ex.check_setpoints(result, ex.setpoints(result, home, 0.3), home)
    assert check.mothership_difference_m > 1e-3 and check.difference_m > 1e-3


def test_the_replay_check_fails_on_a_tampered_result(saved, tmp_path):
    """A result whose accelerations no longer fly its drogue, or setpoints moved by a metre, fail: nothing written."""
    result = gt.TrajectoryResult.load(saved)
    home = ex.Home.parse(HOME)
    frame = result.frame.assign(mothership_acc_e_m_s2=result.frame["mothership_acc_e_m_s2"] + 0.5)
    out = tmp_path / "out"
    with pytest.raises(gt.SimulationError, match="do not track .nothing was written.: .* OVER the 0.5 m limit"):
        ex.export(dataclasses.replace(result, frame=frame), home, out)
    assert not out.exists() and list(tmp_path.iterdir()) == []
    table = ex.setpoints(result, home)
    moved = table.assign(latitude_deg=table["latitude_deg"] + 1e-5)  # 1.1 m north
    check = ex.check_setpoints(result, moved, home)
    assert not check.passed and check.difference_m > DRIFT_LIMIT_M


@pytest.mark.parametrize("home, line", [
    ("95,0,0", "--home latitude = 95.0 deg is out of range: must be in [-90, 90] deg"),
    ("0,-181,0", "--home longitude = -181.0 deg is out of range: must be in [-180, 180] deg"),
    ("0,0,20000", "--home altitude = 20000.0 m is out of range: must be in [-500, 9000] m"),
    ("0,nan,0", "--home longitude = nan deg is out of range: must be finite and in [-180, 180] deg"),
    ("60,25", "--home = '60,25' is not LAT,LON,ALT: three comma-separated numbers"),
    ("north,east,up", "--home = 'north,east,up' is not LAT,LON,ALT"),
])
def test_a_bad_home_gives_one_line(saved, tmp_path, capsys, home, line):
    out = tmp_path / "out"
    assert main(["export", str(saved), f"--home={home}", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1 and line in captured.err
    assert not out.exists()


def test_other_bad_input_gives_one_line(saved, tmp_path, capsys):
    out = tmp_path / "out"
    for args, line in ((["--rate", "0"], "--rate = 0.0 Hz is out of range: must be in [0.1, 100] Hz"),
                       (["--waypoint-spacing", "0.5"], "--waypoint-spacing = 0.5 m is out of range"),
                       (["--rate", "fast"], "argument --rate: 'fast' is not a number")):
        assert main(["export", str(saved), "--home", HOME, "--out", str(out), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and line in err
    assert main(["export", str(tmp_path), "--home", HOME, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "result.json: no such saved result file" in err
    assert not out.exists()


def test_waypoints_at_a_spacing(saved):
    result = gt.TrajectoryResult.load(saved)
    home = ex.Home.parse(HOME)
    items = ex.mission(result, home, spacing_m=30.0)
    ne = ex.to_ned([i.latitude_deg for i in items[1:]], [i.longitude_deg for i in items[1:]],
                   [home.altitude_m + i.altitude_m for i in items[1:]], home)[:2]
    chords = np.linalg.norm(np.diff(ne, axis=1), axis=0)  # of 30 m arcs of the ground track, the last shorter
    assert np.all((chords[:-1] > 27.0) & (chords[:-1] <= 30.0 + 1e-6)) and 0 < chords[-1] <= 30.0 + 1e-6
    track = ex.setpoints(result, home, 100.0)[ex.POSITION[:2]].to_numpy()  # home, first, every 30 m, last
    assert len(items) - 3 == math.floor(np.linalg.norm(np.diff(track, axis=0), axis=1).sum() / 30.0)
