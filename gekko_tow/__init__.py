"""gekko_tow: optimal trajectory generation for aerially towed cable systems with GEKKO.

A mothership tows a drogue on a long elastic cable; the package models the
system (Sun, Hedengren & Beard, Section II), simulates it, and computes the
mothership path that puts the drogue on a desired path (Section IV), checking
every solution by replaying it through an independent integrator.

The wings, each importing only those listed before it: :mod:`gekko_tow.model`
(physics), :mod:`gekko_tow.simulation` (integration, equilibria, replay),
:mod:`gekko_tow.optimisation` (GEKKO), :mod:`gekko_tow.reporting` (tables,
figures) and :mod:`gekko_tow.interface` (scenario files, command line).
Everything a user needs is re-exported here; ``gekko_tow.plots`` is loaded on
first use, since it imports matplotlib.
"""
import importlib

from .errors import (
    GekkoTowError,
    LimitsViolated,
    LimitViolation,
    ModelError,
    ModelFileError,
    ModelValueError,
    NonPhysicalPlant,
    PoorLocalOptimum,
    ResultFileError,
    ScenarioError,
    SimulationError,
    SolveError,
    SolverTimeLimit,
    WorkerDied,
)
from .interface.scenario import SimulationScenario, TrackingScenario, load_scenario
from .interface.sweep import Sweep, SweepCase, load_sweep, run_sweep, solve_case, sweep_from_dict
from .model.fitted import FourierPath, SplinePath, WaypointPath
from .model.forces import CableModel
from .model.mothership import (
    LoiterCircle,
    PiecewiseConstantAcceleration,
    PiecewiseLinearAcceleration,
    flight_variables,
    ground_flight_variables,
)
from .model.paths import (
    ConstantAirspeedCircle,
    ConstantGroundSpeedCircle,
    DesiredPath,
    OrbitToStraight,
    StraightToOrbit,
    sample,
)
from .model.patterns import FigureEight, Racetrack
from .model.state import CableState, InitialState
from .model.system import TowSystem, available_systems, load_system
from .model.table import TIME, cv_column, links_in, position_columns, tension_column, velocity_columns
from .optimisation.backends.gekko.gekko_sim import GekkoSimulation, simulate_gekko
from .optimisation.closed_loop import (
    CONTROLLER_TUNING,
    ClosedLoopSettings,
    FlightResult,
    FlightStart,
    controller_for,
    flight_start,
    fly_closed_loop,
    fly_open_loop,
)
from .optimisation.closed_loop import WIND_MODES as CLOSED_LOOP_WIND_MODES
from .optimisation.extensions import AltitudeFloor, ModelVariables, altitude_floor
from .optimisation.guess import Guess, fly_along, fly_in, fly_onto, initial_guess, prescribed_start, warm_start
from .optimisation.problem import MPCTuning, TrackingProblem
from .optimisation.robust import RobustSolve, robust_solve
from .optimisation.trajectory import TrajectoryResult, solve_trajectory, wind_continuation, with_wind
from .reporting.flights import flight_table, write_flights
from .reporting.jobs import JobEngine, job_batch
from .reporting.markdown import markdown_table, staged_output
from .reporting.study import (
    BEST_HEADERS,
    CONTINUED,
    TABLE_HEADERS,
    Case,
    Outcome,
    StudyResult,
    base_case,
    best_honest,
    best_section,
    case_figures,
    claim,
    comparison_table,
    continue_in_wind,
    honesty_claims,
    interrupts,
    mark_best,
    outcome_table,
    run_cases,
    run_script,
    unsolved_status,
    write_study,
    write_trajectories,
)
from .reporting.summary import integer_counts, paper_results, summarize
from .simulation.equilibrium import SteadyOrbit, design_steady_orbit, quasi_static_cable, steady_tow
from .simulation.integrator import SimulationResult, simulate
from .simulation.orbit import OrbitNotPeriodic, fit_circle, orbit_metrics, simulate_until_periodic
from .simulation.plant import Plant, PlantState, resample_cable
from .simulation.replay import DRIFT_LIMIT_M, ReplayReport, replay
from .simulation.turbulence import DiscreteGust, DrydenScales, DrydenTurbulence

__all__ = [
    "AltitudeFloor", "CableModel", "CableState", "Case", "ConstantAirspeedCircle", "ConstantGroundSpeedCircle",
    "DRIFT_LIMIT_M", "DesiredPath", "FigureEight", "FourierPath", "GekkoSimulation", "GekkoTowError", "Guess",
    "InitialState", "LimitViolation", "LimitsViolated", "LoiterCircle", "MPCTuning", "ModelError", "ModelFileError",
    "ModelValueError", "ModelVariables", "OrbitNotPeriodic", "OrbitToStraight", "Outcome",
    "PiecewiseConstantAcceleration", "PiecewiseLinearAcceleration", "Racetrack", "ReplayReport", "ResultFileError",
    "ScenarioError",
    "SimulationError", "SimulationResult", "SimulationScenario", "SolveError", "SolverTimeLimit", "SplinePath",
    "SteadyOrbit", "StraightToOrbit", "StudyResult", "Sweep", "SweepCase", "TABLE_HEADERS", "TIME", "TowSystem",
    "TrackingProblem", "TrackingScenario", "TrajectoryResult", "WaypointPath", "altitude_floor", "available_systems",
    "case_figures", "claim", "comparison_table", "cv_column", "design_steady_orbit", "fit_circle", "flight_variables",
    "fly_along", "fly_in", "fly_onto", "ground_flight_variables", "honesty_claims", "initial_guess", "links_in",
    "load_scenario", "load_sweep", "load_system", "markdown_table", "orbit_metrics", "outcome_table", "paper_results",
    "position_columns", "prescribed_start", "quasi_static_cable", "replay", "run_cases", "run_sweep", "sample",
    "simulate", "simulate_gekko", "simulate_until_periodic", "solve_case", "solve_trajectory", "staged_output",
    "steady_tow", "summarize", "sweep_from_dict", "tension_column", "velocity_columns", "warm_start",
    "wind_continuation", "with_wind", "write_study", "write_trajectories",
]


__all__ += ["PoorLocalOptimum", "RobustSolve", "robust_solve"]
__all__ += [
    "CLOSED_LOOP_WIND_MODES", "CONTROLLER_TUNING", "ClosedLoopSettings", "DiscreteGust", "DrydenScales",
    "DrydenTurbulence",
    "FlightResult", "FlightStart",
    "NonPhysicalPlant", "Plant", "PlantState", "controller_for", "flight_start", "flight_table",
    "fly_closed_loop", "fly_open_loop", "resample_cable", "write_flights",
]
__all__ += ["JobEngine", "WorkerDied", "interrupts", "job_batch", "run_script"]
__all__ += ["BEST_HEADERS", "CONTINUED", "base_case", "best_honest", "best_section", "continue_in_wind",
            "integer_counts", "mark_best", "unsolved_status"]


def __getattr__(name):
    # ``gekko_tow.plots`` without paying for matplotlib at import time.
    if name == "plots":
        return importlib.import_module(".reporting.plots", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
