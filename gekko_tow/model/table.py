"""Trajectory tables: column names (SI units in the names) and derived columns.

Every result — forward simulation, GEKKO simulation, MPC solution, replay —
is a DataFrame with these columns, so one set of tools reads them all.
Axes are North-East-Down; ``_m`` metres, ``_m_s`` m/s, ``_N`` newtons.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..checks import typed_arguments
from .cable import joint_forces
from .forces import CableModel
from .mathns import NUMPY
from .system import TowSystem

AXES = ("n", "e", "d")
TIME = "time_s"


def vector_columns(prefix: str, unit: str) -> list[str]:
    return [f"{prefix}_{axis}_{unit}" for axis in AXES]


def position_columns(body: str) -> list[str]:
    """The position columns of a body, so callers never spell column names themselves.

    Parameters
    ----------
    body : str
        ``"mothership"``, ``"drogue"``, ``"desired"`` or ``"joint{j}"``.

    Returns
    -------
    list of str
        ``[body_n_m, body_e_m, body_d_m]``.
    """
    return vector_columns(body, "m")


def velocity_columns(body: str) -> list[str]:
    """The inertial (ground-referenced) velocity columns of a body.

    Parameters
    ----------
    body : str
        ``"mothership"`` or ``"joint{j}"`` (the drogue's velocity is that of joint N).

    Returns
    -------
    list of str
        ``[body_vel_n_m_s, body_vel_e_m_s, body_vel_d_m_s]``.
    """
    return vector_columns(f"{body}_vel", "m_s")


MACH = "mach_parallel_max"  # the largest link Mach number along its axis, M_p (eq. 5)


def joint_name(j: int) -> str:
    return f"joint{j}"


def cable_bodies(links: int) -> list[str]:
    """The bodies along the cable, mothership first: ``["mothership", "joint1", …, "joint{links}"]``."""
    return ["mothership", *(joint_name(j) for j in range(1, links + 1))]


def tension_column(j: int) -> str:
    """The column of link j's signed tension (negative: a pushing link).

    Parameters
    ----------
    j : int
        Link number, 1 … N (link 1 is at the mothership).

    Returns
    -------
    str
        ``tension{j}_N``.
    """
    return f"tension{j}_N"


def stretch_column(j: int) -> str:
    return f"stretch{j}_m"


@typed_arguments
def links_in(frame: pd.DataFrame) -> int:
    """Number of cable links N a trajectory table describes (its joints 1..N).

    Parameters
    ----------
    frame : pandas.DataFrame
        A trajectory table.

    Returns
    -------
    int
        N, counted from the ``joint{j}`` position columns.
    """
    n = 0
    while position_columns(joint_name(n + 1))[0] in frame:
        n += 1
    return n


# The mothership's constrained variables (CVs): name → (column, axis label).  A link's
# tension is the CV ``tension{j}``, in the column ``tension{j}_N``.
CV_COLUMNS = {"airspeed": ("airspeed_m_s", "V_a (m/s)"),
              "flight_path_angle": ("flight_path_angle_rad", "γ_a (rad)"),
              "heading_rate": ("heading_rate_rad_s", "dψ/dt (rad/s)"),
              # The same limits on the inertial velocity v_m + w (TrackingProblem.limits_on = "ground").
              "ground_speed": ("ground_speed_m_s", "‖v_m + w‖ (m/s)"),
              "ground_flight_path_angle": ("ground_flight_path_angle_rad", "γ of v_m + w (rad)"),
              "course_rate": ("course_rate_rad_s", "dχ/dt (rad/s)")}


# The limited quantity whose band (and unit) each ground-referenced CV borrows.
GROUND_CVS = {"ground_speed": "airspeed", "ground_flight_path_angle": "flight_path_angle",
              "course_rate": "heading_rate"}


def cv_limit(name: str) -> str:
    """The :class:`~gekko_tow.model.system.Limits` band that limits the CV ``name``
    (``"course_rate"`` → ``"heading_rate"``)."""
    return GROUND_CVS.get(name, name)


def tension_cv(j: int) -> str:
    """The CV name of link j's tension."""
    return f"tension{j}"


def cv_column(name: str) -> str:
    """The table column holding the constrained variable ``name``.

    Parameters
    ----------
    name : str
        ``"airspeed"``, ``"flight_path_angle"``, ``"heading_rate"`` or ``"tension{j}"``.

    Returns
    -------
    str
        Its column, e.g. ``airspeed_m_s`` or ``tension1_N``.
    """
    return CV_COLUMNS[name][0] if name in CV_COLUMNS else f"{name}_N"


def cv_label(name: str) -> str:
    """An axis label, with unit, for the constrained variable ``name``."""
    return CV_COLUMNS[name][1] if name in CV_COLUMNS else f"{name} (N)"


def trajectory_frame(system: TowSystem, model: CableModel, wind, times, mothership_position,
                     mothership_velocity, positions, velocities) -> pd.DataFrame:
    """Assemble the table from arrays.

    Shapes: ``times`` (T,), mothership arrays (3, T) with *inertial* velocity,
    joint arrays (N, 3, T).  Tension and stretch are recomputed from the
    positions with the model's own tension law, so every producer reports
    them the same way.
    """
    times = np.asarray(times, dtype=float)
    pm = np.asarray(mothership_position, dtype=float)
    vm = np.asarray(mothership_velocity, dtype=float)
    pj = np.asarray(positions, dtype=float)
    vj = np.asarray(velocities, dtype=float)
    n = system.cable.links
    wind = tuple(np.asarray(wind, dtype=float))
    data = {TIME: times}
    data.update(zip(position_columns("mothership"), pm))
    data.update(zip(velocity_columns("mothership"), vm))
    for j in range(1, n + 1):
        data.update(zip(position_columns(joint_name(j)), pj[j - 1]))
        data.update(zip(velocity_columns(joint_name(j)), vj[j - 1]))
    forces = joint_forces(NUMPY, system, model, tuple(pm), tuple(vm),
                          [tuple(x) for x in pj], [tuple(x) for x in vj], wind)
    for j in range(1, n + 1):
        data[tension_column(j)] = np.asarray(forces.tension[j - 1]) * np.ones_like(times)
        data[stretch_column(j)] = np.asarray(forces.length[j - 1]) - system.cable.link_length
    data[MACH] = np.max(np.broadcast_arrays(*forces.mach_parallel), axis=0) * np.ones_like(times)
    data.update(zip(position_columns("drogue"), pj[-1]))
    air = vj[-1] - np.asarray(wind)[:, None]
    data["drogue_airspeed_m_s"] = np.sqrt((air ** 2).sum(axis=0))
    return pd.DataFrame(data)


def joint_arrays(frame: pd.DataFrame, n: int):
    """Inverse of :func:`trajectory_frame` for the joints: (N, 3, T) positions, velocities."""
    pos = np.array([frame[position_columns(joint_name(j))].to_numpy().T for j in range(1, n + 1)])
    vel = np.array([frame[velocity_columns(joint_name(j))].to_numpy().T for j in range(1, n + 1)])
    return pos, vel
