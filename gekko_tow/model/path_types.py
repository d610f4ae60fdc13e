"""Every desired-path type by the name scenario files (``[path] type``) and saved results give it."""
from __future__ import annotations

from .fitted import WaypointPath
from .paths import ConstantAirspeedCircle, ConstantGroundSpeedCircle, OrbitToStraight, StraightToOrbit
from .patterns import FigureEight, Racetrack

PATH_TYPES: dict[str, type] = {
    "constant_ground_speed_circle": ConstantGroundSpeedCircle,  # Section V.A
    "constant_airspeed_circle": ConstantAirspeedCircle,         # Section V.B
    "straight_to_orbit": StraightToOrbit,                       # Section V.C
    "orbit_to_straight": OrbitToStraight,
    "racetrack": Racetrack,                                     # beyond the paper
    "figure_eight": FigureEight,
    "waypoints": WaypointPath,                                  # path.file: a CSV beside the scenario
}
