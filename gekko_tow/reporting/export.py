"""A solved trajectory handed to an autopilot: dense setpoints, a ground station's mission, and the
replay that checks them.

Frames.  A result is in local NED (north, east, down, m) on the tangent plane at a *home*.  The
geodetic coordinates are WGS-84 latitude and longitude (degrees) and the **height above the WGS-84
ellipsoid** (m), converted about the home by pymap3d (``ned2geodetic``, ``geodetic2ned``): the home's
altitude is read as an ellipsoidal height too.  Given a height above mean sea level instead, every
exported height is above sea level to within the geoid's change across the flight (centimetres per
kilometre), since only differences from the home's height come from the conversion.  Velocities
and accelerations stay in NED (inertial: the ground's, wind included), as autopilots take them.

Setpoints.  The mothership as the replay flies it (:func:`~gekko_tow.simulation.replay.flown_mothership`:
the optimised accelerations integrated in closed form, so position, velocity and acceleration agree)
is sampled at ``rate_hz`` from the result's first time point (a free initial state's lead-in has
negative times; tracking starts at t = 0) to its last.  Between samples the autopilot is to fly
the quintic matching all three at both ends (:class:`~gekko_tow.model.mothership.SampledSetpoints`).

Mission.  The MAVLink plain-text mission ("QGC WPL 110"): item 0 the home (MAV_FRAME_GLOBAL, its
height as given), then MAV_CMD_NAV_WAYPOINT items in MAV_FRAME_GLOBAL_RELATIVE_ALT, heights above
the home.  Relative heights are what QGroundControl and Mission Planner make by default, and they
do not depend on the altitude datum: the ellipsoid or sea level give the same waypoints.

Check.  :func:`check_setpoints` reads the written setpoints back (positions from the geodetic
columns), flies them through the independent integrator from the result's start and compares the
drogue with the optimised one, with the result's own replay and with the desired path; a drift
over :data:`~gekko_tow.simulation.replay.DRIFT_LIMIT_M` fails the export before anything is moved
into the output directory.
"""
from __future__ import annotations

import io
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pymap3d

from ..checks import (
    HOME_ALTITUDE,
    LATITUDE,
    LONGITUDE,
    MAX_SAMPLES,
    SETPOINT_RATE,
    TABLE_BYTES,
    WAYPOINT_SPACING,
    OrNone,
    check_fields,
    checked,
    typed_arguments,
)
from ..errors import ScenarioError, ScenarioValueError, SetpointCheckFailed, shown_path
from ..files import read_text
from ..model.mothership import SampledSetpoints
from ..model.paths import sample
from ..model.table import TIME, position_columns, vector_columns, velocity_columns
from ..optimisation.trajectory import TrajectoryResult
from ..simulation.replay import DRIFT_LIMIT_M, flown_mothership, replay
from .markdown import staged_output

POSITION = position_columns("mothership")
VELOCITY = velocity_columns("mothership")
ACCELERATION = vector_columns("mothership_acc", "m_s2")
LATITUDE_COLUMN, LONGITUDE_COLUMN, HEIGHT_COLUMN = "latitude_deg", "longitude_deg", "height_wgs84_m"
SETPOINTS_CSV, SETPOINTS_JSON, MISSION_FILE = "setpoints.csv", "setpoints.json", "mission.waypoints"

MISSION_HEADER = "QGC WPL 110"
MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT = 0, 3
MAV_CMD_NAV_WAYPOINT = 16
# The mission file's precision: 1e-8 degrees is 1.1 mm or less on the ground, heights to the millimetre.
DEGREE_DECIMALS, HEIGHT_DECIMALS = 8, 3


@dataclass(frozen=True)
class Home:
    """The origin of the local NED frame on the Earth (WGS-84).

    Parameters
    ----------
    latitude_deg, longitude_deg : float
        Geodetic latitude and longitude, degrees.
    altitude_m : float
        Height above the WGS-84 ellipsoid, m (a height above sea level works too: see the module).

    Raises
    ------
    ScenarioError
        One line naming the coordinate, its value and its range.
    """

    latitude_deg: float = checked(LATITUDE)
    longitude_deg: float = checked(LONGITUDE)
    altitude_m: float = checked(HOME_ALTITUDE)

    def __post_init__(self):
        check_fields(self)

    @classmethod
    def parse(cls, text: str) -> Home:
        """``"LAT,LON,ALT"`` (degrees, degrees, metres) as a Home.

        Parameters
        ----------
        text : str
            Three comma-separated numbers.

        Returns
        -------
        Home
            The checked home.

        Raises
        ------
        ScenarioError
            If ``text`` is not three numbers, or one is out of its range.
        """
        parts = text.split(",") if isinstance(text, str) else []
        try:
            values = [float(p) for p in parts]
        except ValueError:
            values = []
        if len(values) != 3:
            raise ScenarioValueError("Home", text, "is not LAT,LON,ALT: three comma-separated numbers "
                                     "(degrees, degrees, metres)")
        return cls(*values)


def to_geodetic(ned, home: Home) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local NED positions about ``home`` as WGS-84 latitude, longitude and ellipsoidal height.

    Parameters
    ----------
    ned : array_like
        (3, T) north, east, down, m.
    home : Home
        The frame's origin.

    Returns
    -------
    latitude, longitude, height : numpy.ndarray
        Degrees (longitude in [-180, 180]), degrees, m above the ellipsoid; each (T,).
    """
    n, e, d = np.asarray(ned, dtype=float)
    lat, lon, h = pymap3d.ned2geodetic(n, e, d, home.latitude_deg, home.longitude_deg, home.altitude_m)
    return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float), np.asarray(h, dtype=float)


def to_ned(latitude, longitude, height, home: Home) -> np.ndarray:
    """WGS-84 latitude, longitude and ellipsoidal height as local NED positions about ``home``.

    Parameters
    ----------
    latitude, longitude : array_like
        Degrees.
    height : array_like
        m above the ellipsoid.
    home : Home
        The frame's origin.

    Returns
    -------
    numpy.ndarray
        (3, T) north, east, down, m.
    """
    n, e, d = pymap3d.geodetic2ned(np.asarray(latitude, dtype=float), np.asarray(longitude, dtype=float),
                                   np.asarray(height, dtype=float), home.latitude_deg, home.longitude_deg,
                                   home.altitude_m)
    return np.array([n, e, d], dtype=float)


def sample_times(result: TrajectoryResult, rate_hz: float) -> np.ndarray:
    """The setpoints' times: every 1/``rate_hz`` s from the result's first time point, and its last.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory.
    rate_hz : float
        Setpoints per second.

    Returns
    -------
    numpy.ndarray
        Increasing times, s.

    Raises
    ------
    ScenarioError
        If the rate is out of range or gives more than MAX_SAMPLES setpoints.
    """
    rate = SETPOINT_RATE.check("export.rate_hz", rate_hz, ScenarioValueError)
    t = result.frame[TIME].to_numpy()
    span = t[-1] - t[0]
    rows = int(math.floor(span * rate + 1e-9)) + 1
    if rows > MAX_SAMPLES:
        raise ScenarioValueError("export.rate_hz", rate, f"is out of range: {span:g} s at it are more than "
                                 f"{MAX_SAMPLES} setpoints; must be <= {MAX_SAMPLES / span:.4g}", "Hz")
    times = t[0] + np.arange(rows) / rate
    if t[-1] - times[-1] > 1e-9:
        return np.append(times, t[-1])
    times[-1] = t[-1]  # the last sample is the last time point, not a rounding beyond it
    return times


@typed_arguments
def setpoints(result: TrajectoryResult, home: Home, rate_hz: float = 10.0) -> pd.DataFrame:
    """The mothership's time-stamped position, velocity and acceleration setpoints, NED and geodetic.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory.
    home : Home
        The NED frame's origin on the Earth.
    rate_hz : float
        Setpoints per second.

    Returns
    -------
    pandas.DataFrame
        ``time_s``; ``mothership_{n,e,d}_m``, ``mothership_vel_{n,e,d}_m_s`` (inertial),
        ``mothership_acc_{n,e,d}_m_s2``; ``latitude_deg``, ``longitude_deg``, ``height_wgs84_m``.
    """
    times = sample_times(result, rate_hz)
    flown = flown_mothership(result.frame, result.problem.wind, result.tuning.mv_type)
    position, velocity = flown.state(times)
    acceleration = flown.acceleration(times)
    lat, lon, height = to_geodetic(position, home)
    columns = {TIME: times, **dict(zip(POSITION, position)), **dict(zip(VELOCITY, velocity)),
               **dict(zip(ACCELERATION, acceleration)),
               LATITUDE_COLUMN: lat, LONGITUDE_COLUMN: lon, HEIGHT_COLUMN: height}
    return pd.DataFrame(columns)


@dataclass(frozen=True)
class MissionItem:
    """One line of a MAVLink plain-text mission (the fields of MISSION_ITEM_INT, in its order).

    Parameters
    ----------
    index : int
        The item's sequence number; 0 is the home.
    current : int
        1 for the item the vehicle is at.
    frame : int
        MAV_FRAME: 0 global (height above the datum), 3 global, heights above the home.
    command : int
        MAV_CMD: 16 is NAV_WAYPOINT.
    params : tuple of float
        The command's parameters 1-4 (NAV_WAYPOINT: hold s, acceptance radius m, pass radius m, yaw deg).
    latitude_deg, longitude_deg : float
        x, y.
    altitude_m : float
        z, in the item's frame.
    autocontinue : int
        1: go on to the next item.
    """

    index: int
    current: int
    frame: int
    command: int
    params: tuple
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    autocontinue: int = 1

    def line(self) -> str:
        """The item as the file's tab-separated line, at the format's precision (DEGREE_DECIMALS, HEIGHT_DECIMALS).

        Returns
        -------
        str
            Twelve fields, tab-separated.
        """
        fields = [self.index, self.current, self.frame, self.command, *(f"{p:g}" for p in self.params),
                  f"{self.latitude_deg:.{DEGREE_DECIMALS}f}", f"{self.longitude_deg:.{DEGREE_DECIMALS}f}",
                  f"{self.altitude_m:.{HEIGHT_DECIMALS}f}", self.autocontinue]
        return "\t".join(map(str, fields))


def waypoint_times(result: TrajectoryResult, spacing_m: float | None = None) -> np.ndarray:
    """When the mission's waypoints are reached: every time point of the solve grid, or (``spacing_m``)
    every ``spacing_m`` of ground distance along the flown path, the first and last points included.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory.
    spacing_m : float or None
        Ground distance between waypoints, m; None: the solve grid's time points.

    Returns
    -------
    numpy.ndarray
        Increasing times, s.
    """
    t = result.frame[TIME].to_numpy()
    spacing = OrNone(WAYPOINT_SPACING).check("export.spacing_m", spacing_m, ScenarioValueError)
    if spacing is None:
        return t
    # the ground distance flown, on a grid of at most 1 m per sample at the flight's speeds (100 m/s: 0.01 s)
    fine = np.linspace(t[0], t[-1], int(np.ceil((t[-1] - t[0]) / 0.01)) + 1)
    position, _ = flown_mothership(result.frame, result.problem.wind, result.tuning.mv_type).state(fine)
    distance = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(position[:2], axis=1), axis=0))])
    marks = np.arange(spacing, distance[-1], spacing)
    times = np.interp(marks, distance, fine)
    return np.concatenate([[t[0]], times[times < t[-1] - 1e-9], [t[-1]]])


@typed_arguments
def mission(result: TrajectoryResult, home: Home, spacing_m: float | None = None) -> list[MissionItem]:
    """The mothership path as a mission of waypoints: the home first, then NAV_WAYPOINT items.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory.
    home : Home
        The NED frame's origin (item 0).
    spacing_m : float or None
        Ground distance between waypoints, m; None: a waypoint at every time point of the solve grid.

    Returns
    -------
    list of MissionItem
        Item 0 the home (MAV_FRAME_GLOBAL), then one item per waypoint (MAV_FRAME_GLOBAL_RELATIVE_ALT).
    """
    times = waypoint_times(result, spacing_m)
    position, _ = flown_mothership(result.frame, result.problem.wind, result.tuning.mv_type).state(times)
    lat, lon, height = to_geodetic(position, home)
    items = [MissionItem(0, 1, MAV_FRAME_GLOBAL, MAV_CMD_NAV_WAYPOINT, (0.0,) * 4,
                         home.latitude_deg, home.longitude_deg, home.altitude_m)]
    items += [MissionItem(k + 1, 0, MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_CMD_NAV_WAYPOINT, (0.0,) * 4,
                          float(lat[k]), float(lon[k]), float(height[k] - home.altitude_m))
              for k in range(len(times))]
    return items


def write_mission(items: list[MissionItem]) -> str:
    """The mission file's text: the "QGC WPL 110" header, then one line per item.

    Parameters
    ----------
    items : list of MissionItem
        In order, item 0 first.

    Returns
    -------
    str
        The file's text, newline-terminated.
    """
    return "\n".join([MISSION_HEADER, *(item.line() for item in items)]) + "\n"


def read_mission(text: str) -> list[MissionItem]:
    """Parse a MAVLink plain-text mission ("QGC WPL 110", twelve tab-separated fields a line).

    Parameters
    ----------
    text : str
        The file's text.

    Returns
    -------
    list of MissionItem
        Its items, in order.

    Raises
    ------
    ScenarioError
        At the first line that is not of the format, naming it.
    """
    lines = text.splitlines()
    if not lines or lines[0].strip() != MISSION_HEADER:
        raise ScenarioError(f"line 1: {lines[0] if lines else ''!r:.60} is not the header {MISSION_HEADER!r}")
    items = []
    for number, line in enumerate(lines[1:], start=2):
        fields = line.rstrip("\r\n").split("\t")
        try:
            if len(fields) != 12:
                raise ValueError(f"{len(fields)} tab-separated fields, not 12")
            index, current, frame, command, autocontinue = (int(fields[i]) for i in (0, 1, 2, 3, 11))
            params = tuple(float(f) for f in fields[4:8])
            x, y, z = (float(f) for f in fields[8:11])
        except ValueError as err:
            raise ScenarioError(f"line {number}: not a mission item ({err})") from None
        if index != len(items):
            raise ScenarioError(f"line {number}: item index {index}, expected {len(items)}")
        items.append(MissionItem(index, current, frame, command, params, x, y, z, autocontinue))
    return items


@dataclass(frozen=True)
class SetpointCheck:
    """The exported setpoints, read back and flown through the integrator, against the result.

    Parameters
    ----------
    drift_m : float
        max ‖drogue − optimised drogue‖ over the result's time points, m (the replay's drift, flown
        from the exported setpoints).
    difference_m : float
        max ‖drogue − the result's own replay's drogue‖ on the replay grid, m.
    difference_time_s : float
        When ``difference_m`` is reached, s.
    mothership_difference_m : float
        The same for the mothership: how far the setpoints, read back, fly from the replay's, m.
    rms_error_m, reference_rms_error_m : float
        RMS of ‖drogue − desired‖ over t >= 0 on the replay grid: flown from the setpoints, and in
        the result's own replay, m.
    max_error_m, reference_max_error_m : float
        The largest of the same, m.
    worst_excursion : str
        The CV furthest outside its band in the setpoints' replay, in its unit ("none" if none).
    limit_m : float
        The largest accepted ``drift_m`` and ``difference_m``, m.
    """

    drift_m: float
    difference_m: float
    difference_time_s: float
    mothership_difference_m: float
    rms_error_m: float
    reference_rms_error_m: float
    max_error_m: float
    reference_max_error_m: float
    worst_excursion: str
    limit_m: float = DRIFT_LIMIT_M

    @property
    def passed(self) -> bool:
        """Whether the drogue still tracks: the drift and the difference from the result's replay within ``limit_m``."""
        return self.drift_m <= self.limit_m and self.difference_m <= self.limit_m

    def describe(self) -> str:
        """The check in one line, its numbers and its verdict.

        Returns
        -------
        str
            One line.
        """
        verdict = "within" if self.passed else "OVER"
        return (f"drogue {self.difference_m:.3g} m from the result's own replay at most (t = "
                f"{self.difference_time_s:.1f} s) and {self.drift_m:.3g} m from the optimised drogue, {verdict} "
                f"the {self.limit_m:g} m limit; mothership {self.mothership_difference_m:.3g} m from the "
                f"replay's; tracking error RMS {self.rms_error_m:.3f} m, max {self.max_error_m:.3f} m (the "
                f"result's replay: {self.reference_rms_error_m:.3f} m, {self.reference_max_error_m:.3f} m); "
                f"worst CV excursion {self.worst_excursion}")


def _errors(frame: pd.DataFrame) -> np.ndarray:
    """‖drogue − desired‖ at each row of t >= 0, m."""
    rows = frame[frame[TIME] >= -1e-9]
    return np.linalg.norm(rows[position_columns("drogue")].to_numpy()
                          - rows[position_columns("desired")].to_numpy(), axis=1)


@typed_arguments
def check_setpoints(result: TrajectoryResult, table: pd.DataFrame, home: Home) -> SetpointCheck:
    """Fly setpoints (as :func:`setpoints` writes them) through the integrator and compare the drogue.

    Positions are taken from the geodetic columns (converted back about ``home``), velocities and
    accelerations from the NED ones; between samples the mothership flies
    :class:`~gekko_tow.model.mothership.SampledSetpoints`.  The cable starts from the result's start
    state; the grid is the result's own replay's (replayed again if the result holds none), and a
    periodic result is compared over its one lap.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory the setpoints were exported from.
    table : pandas.DataFrame
        The setpoints.
    home : Home
        The home they were exported about.

    Returns
    -------
    SetpointCheck
        The drifts and tracking errors; see :attr:`SetpointCheck.passed`.
    """
    problem = result.problem
    times = table[TIME].to_numpy(dtype=float)
    position = to_ned(table[LATITUDE_COLUMN], table[LONGITUDE_COLUMN], table[HEIGHT_COLUMN], home)
    flown = SampledSetpoints(times, position.T, table[VELOCITY].to_numpy(dtype=float),
                             table[ACCELERATION].to_numpy(dtype=float), problem.wind)
    reference = result.replay if result.replay is not None else result.run_replay()
    grid = reference.frame[TIME].to_numpy()
    periodic = problem.initial == "periodic"
    exported = replay(problem.system, problem.cable_model, problem.wind, result.frame, result.start.cable,
                      problem.cv_bands, lambda t: sample(problem.path, t), float(grid[1] - grid[0]),
                      until=problem.duration if periodic else None, mothership=flown)
    ours = exported.frame
    theirs = reference.frame.iloc[:len(ours)]  # a periodic result's replay flies more laps: its first
    if len(theirs) != len(ours) or not np.allclose(theirs[TIME].to_numpy(), ours[TIME].to_numpy(), atol=1e-9):
        raise ScenarioError(f"the result's replay grid ({len(grid)} rows from t = {grid[0]:g} s) does not hold "
                            f"the setpoints' replay grid ({len(ours)} rows): replay the result again")
    apart = {body: np.linalg.norm(ours[position_columns(body)].to_numpy()
                                  - theirs[position_columns(body)].to_numpy(), axis=1)
             for body in ("drogue", "mothership")}
    worst = int(np.argmax(apart["drogue"]))
    ours_error, theirs_error = _errors(ours), _errors(theirs)
    name, excess = max(exported.excursions.items(), key=lambda kv: kv[1] / _width(problem, kv[0]),
                       default=("none", 0.0))
    excursion = "none" if excess <= 0 else f"{name} {100 * excess / _width(problem, name):.2f} % of its band"
    return SetpointCheck(exported.drift_m, float(apart["drogue"][worst]), float(ours[TIME].iloc[worst]),
                         float(apart["mothership"].max()), _rms(ours_error), _rms(theirs_error),
                         float(ours_error.max()), float(theirs_error.max()), excursion)


def _width(problem, name: str) -> float:
    band = problem.cv_bands[name]
    return band.high - band.low


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2)))


@dataclass(frozen=True)
class Export:
    """What :func:`export` wrote.

    Parameters
    ----------
    folder : pathlib.Path
        The output directory.
    setpoints : pandas.DataFrame
        The setpoints as read back from the written file.
    mission : list of MissionItem
        The mission's items, home first.
    check : SetpointCheck
        The replay of the setpoints.
    rate_hz : float
        Setpoints per second.
    """

    folder: Path
    setpoints: pd.DataFrame
    mission: list
    check: SetpointCheck
    rate_hz: float


def _read_back(path: Path) -> pd.DataFrame:
    text = read_text(path, "setpoints", TABLE_BYTES, lambda detail: ScenarioError(f"{shown_path(path)}: {detail}"))
    return pd.read_csv(io.StringIO(text))


@typed_arguments
def export(result: TrajectoryResult, home: Home, out, rate_hz: float = 10.0, spacing_m: float | None = None,
           source: str | None = None) -> Export:
    """Write the setpoints, their description and the mission into ``out``, once their replay tracks.

    Everything is written into a scratch directory beside ``out`` and moved in only when the
    check has passed, so a failure or a signal leaves ``out`` as it was.

    Parameters
    ----------
    result : TrajectoryResult
        The solved trajectory.
    home : Home
        The NED frame's origin on the Earth.
    out : str or os.PathLike
        The output directory (created if need be; files of the same names are replaced).
    rate_hz : float
        Setpoints per second.
    spacing_m : float or None
        The mission's waypoint spacing, m; None: a waypoint at every time point of the solve grid.
    source : str or None
        Where the result was read from, recorded in the description.

    Returns
    -------
    Export
        What was written and the check's numbers.

    Raises
    ------
    ScenarioError
        For a rate or spacing out of range.
    SetpointCheckFailed
        If the setpoints, replayed, leave the drift limit (nothing is written).
    """
    table = setpoints(result, home, rate_hz)
    items = mission(result, home, spacing_m)
    with staged_output(out) as scratch:
        table.to_csv(scratch / SETPOINTS_CSV, index=False)
        written = _read_back(scratch / SETPOINTS_CSV)
        check = check_setpoints(result, written, home)
        if not check.passed:
            raise SetpointCheckFailed(check)
        (scratch / MISSION_FILE).write_text(write_mission(items), encoding="utf-8")
        description = _description(result, home, rate_hz, written, items, check, source)
        (scratch / SETPOINTS_JSON).write_text(json.dumps(description, indent=1, ensure_ascii=False), encoding="utf-8")
    return Export(Path(out), written, items, check, float(rate_hz))


def _description(result, home, rate_hz, table, items, check, source) -> dict:
    """setpoints.json: what the setpoints and the mission are, in which frames and units, and their check."""
    t = table[TIME].to_numpy()
    units = {TIME: "s, the result's time (tracking starts at 0; a lead-in is negative)",
             **{c: "m, local NED about the home" for c in POSITION},
             **{c: "m/s, inertial (ground) velocity, NED" for c in VELOCITY},
             **{c: "m/s^2, NED" for c in ACCELERATION},
             LATITUDE_COLUMN: "deg, WGS-84 geodetic", LONGITUDE_COLUMN: "deg, WGS-84, in [-180, 180]",
             HEIGHT_COLUMN: "m above the WGS-84 ellipsoid (the home's altitude read as such)"}
    return {"format": "gekko-tow autopilot setpoints", "version": 1, "source": source,
            "home": asdict(home), "datum": "WGS-84; heights above the ellipsoid; conversion pymap3d "
            "ned2geodetic about the home", "rate_hz": float(rate_hz), "rows": len(table),
            "span_s": [float(t[0]), float(t[-1])], "periodic": result.problem.initial == "periodic",
            "between_samples": "the quintic matching position, velocity and acceleration at both ends",
            "columns": units,
            "mission": {"file": MISSION_FILE, "format": MISSION_HEADER, "items": len(items),
                        "home": "item 0, MAV_FRAME_GLOBAL (0), altitude as given",
                        "waypoints": "MAV_CMD_NAV_WAYPOINT (16), MAV_FRAME_GLOBAL_RELATIVE_ALT (3): height "
                                     "above the home"},
            "check": {**asdict(check), "passed": check.passed}}
