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
from .guess import Guess, InitialState, fly_along, fly_in, initial_guess, steady_tow
from .mpc import MPCTuning, TrackingProblem, TrajectoryResult, solve_trajectory
from .orbit import OrbitNotPeriodic, fit_circle, orbit_metrics, simulate_until_periodic
from .paths import (ConstantAirspeedCircle, ConstantGroundSpeedCircle, DesiredPath, OrbitToStraight,
                    StraightToOrbit, sample)
from .verification import ReplayReport, replay
from .report import markdown_table, staged_output
from .simulation import CableState, quasi_static_cable, simulate
from .steady import SteadyOrbit, design_steady_orbit
from .scenario import SimulationScenario, TrackingScenario, load_scenario
from .study import (Case, Outcome, case_figures, claim, comparison_table, honesty_claims, outcome_table,
                    run_cases, write_study, write_trajectories)
from .studyresult import StudyResult
from .summary import paper_results, summarize
from .system import TowSystem, available_systems, load_system

__all__ = [
    "CableModel", "CableState", "Case", "ConstantAirspeedCircle", "ConstantGroundSpeedCircle",
    "DesiredPath", "Guess", "InitialState", "OrbitToStraight", "StraightToOrbit", "case_figures",
    "claim", "comparison_table", "fly_along", "honesty_claims", "initial_guess", "steady_tow",
    "LoiterCircle", "MPCTuning", "OrbitNotPeriodic", "Outcome", "PiecewiseLinearAcceleration",
    "ReplayReport", "ScenarioError", "SolveError", "SolverTimeLimit", "SteadyOrbit", "TowSystem",
    "TrackingProblem", "TrajectoryResult", "available_systems", "design_steady_orbit", "fit_circle",
    "flight_variables", "fly_in", "load_system", "markdown_table", "orbit_metrics", "outcome_table",
    "paper_results", "quasi_static_cable", "replay", "run_cases", "sample", "simulate",
    "simulate_gekko", "simulate_until_periodic", "solve_trajectory", "staged_output", "summarize",
    "write_trajectories", "write_study", "StudyResult", "load_scenario", "TrackingScenario",
    "SimulationScenario",
]
