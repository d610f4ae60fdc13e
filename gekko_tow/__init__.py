"""gekko_tow: optimal trajectory generation for aerially towed cable systems with GEKKO.

A mothership tows a drogue on a long elastic cable; the package models the
system (Sun, Hedengren & Beard, Section II), simulates it, and computes the
mothership path that puts the drogue on a desired path.
"""
from .errors import ScenarioError, SolveError, SolverTimeLimit
from .forces import CableModel
from .gekko_sim import simulate_gekko
from .mothership import LoiterCircle, PiecewiseLinearAcceleration
from .orbit import OrbitNotPeriodic, fit_circle, orbit_metrics, simulate_until_periodic
from .simulate import CableState, quasi_static_cable, simulate
from .system import TowSystem, available_systems, load_system

__all__ = [
    "CableModel", "CableState", "LoiterCircle", "PiecewiseLinearAcceleration", "ScenarioError",
    "SolveError", "SolverTimeLimit", "TowSystem", "available_systems", "load_system",
    "quasi_static_cable", "simulate", "simulate_gekko",
    "OrbitNotPeriodic", "fit_circle", "orbit_metrics", "simulate_until_periodic",
]
