"""gekko_tow: optimal trajectory generation for aerially towed cable systems with GEKKO.

A mothership tows a drogue on a long elastic cable; the package models the
system (Sun, Hedengren & Beard, Section II), simulates it, and computes the
mothership path that puts the drogue on a desired path (Section IV), checking
every solution by replaying it through an independent integrator.

Plots live in :mod:`gekko_tow.plots` (imported on demand: it loads matplotlib).
"""
from .errors import ScenarioError, SolveError, SolverTimeLimit
from .forces import CableModel
from .gekko_sim import simulate_gekko
from .mothership import LoiterCircle, PiecewiseLinearAcceleration, flight_variables
from .mpc import InitialState, MPCTuning, TrackingProblem, TrajectoryResult, fly_in, solve_trajectory
from .orbit import OrbitNotPeriodic, fit_circle, orbit_metrics, simulate_until_periodic
from .paths import ConstantGroundSpeedCircle, DesiredPath, sample
from .verification import ReplayReport, replay
from .report import markdown_table, staged_output
from .simulation import CableState, quasi_static_cable, simulate
from .steady import SteadyOrbit, design_steady_orbit
from .study import Case, Outcome, outcome_table, run_cases, write_trajectories
from .summary import paper_results, summarize
from .system import TowSystem, available_systems, load_system

__all__ = [
    "CableModel", "CableState", "Case", "ConstantGroundSpeedCircle", "DesiredPath", "InitialState",
    "LoiterCircle", "MPCTuning", "OrbitNotPeriodic", "Outcome", "PiecewiseLinearAcceleration",
    "ReplayReport", "ScenarioError", "SolveError", "SolverTimeLimit", "SteadyOrbit", "TowSystem",
    "TrackingProblem", "TrajectoryResult", "available_systems", "design_steady_orbit", "fit_circle",
    "flight_variables", "fly_in", "load_system", "markdown_table", "orbit_metrics", "outcome_table",
    "paper_results", "quasi_static_cable", "replay", "run_cases", "sample", "simulate",
    "simulate_gekko", "simulate_until_periodic", "solve_trajectory", "staged_output", "summarize",
    "write_trajectories",
]
