"""What a desired drogue path asks of the mothership, checked against its limits before any work.

One check for every path type (circles, transitions, patterns, waypoint files, any
:class:`~gekko_tow.model.paths.DesiredPath`): it reads only ``path.velocity``, so it samples the
path every DEMAND_STEP and, from the drogue's velocity ṗ and acceleration p̈ there, estimates

* the airspeed ‖ṗ - w‖ (``limits_on = "ground"``: ‖ṗ‖) — the mothership flies at least as fast:
  as fast on a straight, faster in a turn, where it circles outside the drogue at the same rate
  (6 % faster on the paper's 100 m, 12 m/s circle, 13 % at 25 m/s);
* the flight-path angle of that velocity, γ = asin(-v_d / ‖v‖);
* the heading rate as the turn rate of the drogue's ground track, (ṗ × p̈)_d / ‖ṗ_h‖², which the
  mothership matches on its larger concentric circle (in wind its air-relative heading rate varies
  about this, with the same mean over a lap);
* with ``tension_limits``, the tension of the drogue's link, ‖m_dr p̈ - F_dr(ṗ - w) - m_dr g‖
  (eq. 14 solved for the cable's pull): the links above carry more.

All four are what the mothership needs at the least while the drogue is on its path.  Tracking is
soft, so a path that asks a little beyond a limit is still solved, tracked less well where it asks
too much (the paper's 10 m/s constant-ground-speed circle asks 22 m/s of the 20 m/s band); a
demand more than DEMAND_MARGIN of the limit beyond it is refused, in one line naming the key, the
demand and when, the limit and the margin.  The low end of the airspeed and tension bands is not
checked: the mothership can always fly farther than the drogue (weave, or circle wider).
"""
from __future__ import annotations

import numpy as np

from ..checks import DEMAND_MARGIN
from ..errors import ScenarioValueError
from .forces import drogue_aerodynamics
from .mathns import NUMPY
from .system import Band, TowSystem

DEMAND_STEP = 0.05       # s: spacing of the samples of the path
DIFFERENCE_STEP = 1e-4   # s: the central difference of ṗ that gives p̈
_SPEED_KEYS = ("ground_speed", "airspeed")  # a path's field that sets its pace, blamed first


def path_demands(system: TowSystem, path, wind, times, limits_on: str = "air") -> dict[str, np.ndarray]:
    """The mothership's least airspeed, flight-path angle, heading rate and the drogue link's
    tension while the drogue flies ``path`` at ``times`` (see the module docstring).

    Parameters
    ----------
    system : TowSystem
        The drogue's mass and aerodynamics, the atmosphere.
    path : DesiredPath
        Anything with ``velocity(t)``.
    wind : sequence of float
        w (north, east, down), m/s.
    times : array_like
        Times, s.
    limits_on : {"air", "ground"}
        Whether the mothership's limits are read on its air-relative or its inertial velocity.

    Returns
    -------
    dict
        ``airspeed`` (m/s), ``flight_path_angle`` (rad), ``heading_rate`` (rad/s) and
        ``tension`` (N), each an array of ``times``' shape.
    """
    t = np.asarray(times, dtype=float)
    w = np.asarray(wind, dtype=float).reshape((3,) + (1,) * t.ndim)
    v = path.velocity(t)
    a = (path.velocity(t + DIFFERENCE_STEP) - path.velocity(t - DIFFERENCE_STEP)) / (2 * DIFFERENCE_STEP)
    air = v - w
    flown = air if limits_on == "air" else v
    speed = np.linalg.norm(flown, axis=0)
    level = v[0] ** 2 + v[1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        turn = np.where(level > 0, (v[0] * a[1] - v[1] * a[0]) / level, 0.0)
        gamma = np.where(speed > 0, np.arcsin(np.clip(-flown[2] / speed, -1.0, 1.0)), 0.0)
    drogue, atmosphere = system.drogue, system.atmosphere
    force = np.array(drogue_aerodynamics(NUMPY, tuple(air), atmosphere.air_density, drogue.lift_coefficient,
                                         drogue.drag_coefficient, drogue.wing_area))
    weight = drogue.mass * atmosphere.gravity * np.array([0.0, 0.0, 1.0]).reshape(w.shape)
    tension = np.linalg.norm(drogue.mass * a - force - weight, axis=0)  # eq. 14: m a = T + F + m g
    return {"airspeed": speed, "flight_path_angle": gamma, "heading_rate": turn, "tension": tension}


def allowed_band(band: Band) -> tuple[float, float]:
    """The band widened by DEMAND_MARGIN of each limit's magnitude: what a path may ask."""
    return band.low - DEMAND_MARGIN * abs(band.low), band.high + DEMAND_MARGIN * abs(band.high)


_UNITS = {"airspeed": "m/s", "flight_path_angle": "rad", "heading_rate": "rad/s", "tension": "N"}
_WHAT = {
    "airspeed": "the mothership to fly at least {value:.4g} m/s {frame}",
    "flight_path_angle": "a flight-path angle of {value:.4g} rad {frame}",
    "heading_rate": "the mothership to turn at {value:.4g} rad/s",
    "tension": "a tension of at least {value:.4g} N in the drogue's link",
}
_CHECKED_ENDS = {"airspeed": ("high",), "flight_path_angle": ("low", "high"), "heading_rate": ("low", "high"),
                 "tension": ("high",)}


def _worst(demands: dict, limits, names) -> tuple | None:
    """(name, index, value, band, allowed) of the demand farthest beyond its allowed band, or None."""
    worst, beyond = None, 0.0
    for name in names:
        band = getattr(limits, name)
        low, high = allowed_band(band)
        values = demands[name]
        for end in _CHECKED_ENDS[name]:
            excess = (values - high) if end == "high" else (low - values)
            k = int(np.argmax(excess >= excess.max() - 1e-9 * abs(excess.max())))  # the first of equals
            relative = excess[k] / max(band.high - band.low, 1e-300)
            if excess[k] > 0 and relative > beyond:
                worst, beyond = (name, k, float(values[k]), band, (low, high)), relative
    return worst


def check_path_demands(system: TowSystem, path, wind, start: float, end: float, limits_on: str = "air",
                       tension_limits: bool = False, owner: str = "TrackingProblem") -> None:
    """Refuse a path that asks the mothership for more than its limits allow, with the margin.

    Parameters
    ----------
    system : TowSystem
        Its limits are the bands; its drogue and atmosphere give the tension.
    path : DesiredPath
        The desired drogue path; an optional ``locate(t)`` names where it is at t (a waypoint file's lines).
    wind : sequence of float
        w, m/s.
    start, end : float
        The span the path is flown over, s (a free initial state's lead-in included).
    limits_on : {"air", "ground"}
        As in :class:`~gekko_tow.optimisation.problem.TrackingProblem`.
    tension_limits : bool
        Also check the tension band.
    owner : str
        The class named in the error's key.

    Raises
    ------
    ScenarioValueError
        One line: the key to blame (the wind when the path would be flyable in still air, else the
        path's speed, else the path), what the path asks and when, the band, the margin and what it allows.
    """
    times = np.arange(start, end + DEMAND_STEP / 2, DEMAND_STEP)
    names = ["airspeed", "flight_path_angle", "heading_rate"] + (["tension"] if tension_limits else [])
    worst = _worst(path_demands(system, path, wind, times, limits_on), system.limits, names)
    if worst is None:
        return
    name, k, value, band, (low, high) = worst
    unit = _UNITS[name]
    calm = np.any(np.asarray(wind, dtype=float) != 0) and \
        _worst(path_demands(system, path, (0.0, 0.0, 0.0), times, limits_on), system.limits, names) is None
    speed = next((n for n in _SPEED_KEYS if getattr(path, n, None) is not None), None)
    if calm:
        field, shown, shown_unit = f"{owner}.wind", list(map(float, wind)), "m/s"
    elif speed is not None:
        field, shown, shown_unit = f"{owner}.path.{speed}", getattr(path, speed), "m/s"
    elif getattr(path, "file", None) is not None:
        field, shown, shown_unit = f"{owner}.path.file", path.file, ""
    else:
        field, shown, shown_unit = f"{owner}.path", type(path).__name__, ""
    frame = "through the air" if limits_on == "air" else "over the ground"
    where = f", {path.locate(times[k])}" if hasattr(path, "locate") else ""
    ask = _WHAT[name].format(value=value, frame=frame)
    allowed = f"[{low:.4g}, {high:.4g}]" if len(_CHECKED_ENDS[name]) == 2 else f"at most {high:.4g}"
    raise ScenarioValueError(
        field, shown,
        f"asks too much of the mothership: the drogue's path needs {ask} at t = {times[k]:.4g} s{where}, "
        f"beyond system.limits.{name} = [{band.low:g}, {band.high:g}] {unit} by more than the "
        f"{100 * DEMAND_MARGIN:g} % margin a path may ask (allowed: {allowed} {unit})", shown_unit)
