"""gekko_tow: optimal trajectory generation for aerially towed cable systems with GEKKO.

A mothership tows a drogue on a long elastic cable; the package models the
system (Sun, Hedengren & Beard, Section II), simulates it, and computes the
mothership path that puts the drogue on a desired path (Section IV), checking
every solution by replaying it through an independent integrator.

The wings, each importing only those listed before it: :mod:`gekko_tow.model`
(physics), :mod:`gekko_tow.simulation` (integration, equilibria, replay),
:mod:`gekko_tow.optimisation` (GEKKO), :mod:`gekko_tow.reporting` (tables,
figures) and :mod:`gekko_tow.interface` (scenario files, command line).
Everything a user of the library needs is re-exported here (``__all__``, by
topic); ``gekko_tow.plots`` is loaded on first use, since it imports matplotlib,
and so is ``gekko_tow.study``, the harness the paper's studies are written with.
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
from .model.mothership import LoiterCircle, PiecewiseConstantAcceleration, PiecewiseLinearAcceleration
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
from .model.table import TIME, cv_column, position_columns, tension_column, velocity_columns
from .optimisation.closed_loop import (
    CONTROLLER_TUNING,
    ClosedLoopSettings,
    Flight,
    FlightResult,
    FlightStart,
    controller_for,
    flight_start,
    fly_closed_loop,
    fly_open_loop,
    plant_bands,
)
from .optimisation.closed_loop import WIND_MODES as CLOSED_LOOP_WIND_MODES
from .optimisation.estimators import Estimate, Estimator, ExactSensors, Sensing, WindEstimator
from .optimisation.extensions import AltitudeFloor, ModelVariables, altitude_floor
from .optimisation.guess import Guess, fly_along, fly_in, fly_onto, initial_guess, prescribed_start, warm_start
from .optimisation.problem import MPCTuning, TrackingProblem
from .optimisation.robust import RobustSolve, robust_solve
from .optimisation.trajectory import TrajectoryResult, solve_trajectory, wind_continuation, with_wind
from .reporting.summary import summarize
from .simulation.equilibrium import SteadyOrbit, design_steady_orbit, quasi_static_cable, steady_tow
from .simulation.integrator import SimulationResult, simulate
from .simulation.orbit import OrbitNotPeriodic, orbit_metrics, simulate_until_periodic
from .simulation.plant import Plant, PlantState
from .simulation.replay import DRIFT_LIMIT_M, ReplayReport, replay
from .simulation.turbulence import DiscreteGust, DrydenScales, DrydenTurbulence

# What a user of the library needs, by topic; the study harness is gekko_tow.study.
__all__ = [
    # the system and its state
    "CableModel", "CableState", "InitialState", "TowSystem", "available_systems", "load_system",
    # desired drogue paths and prescribed mothership flights
    "ConstantAirspeedCircle", "ConstantGroundSpeedCircle", "DesiredPath", "FigureEight", "FourierPath",
    "LoiterCircle", "OrbitToStraight", "PiecewiseConstantAcceleration", "PiecewiseLinearAcceleration", "Racetrack",
    "SplinePath", "StraightToOrbit", "WaypointPath", "sample",
    # the problem, its tuning and what may be added to it
    "AltitudeFloor", "MPCTuning", "ModelVariables", "TrackingProblem", "altitude_floor",
    # solving, and where a solve starts
    "Guess", "RobustSolve", "fly_along", "fly_in", "fly_onto", "initial_guess", "prescribed_start", "robust_solve",
    "solve_trajectory", "warm_start", "wind_continuation", "with_wind",
    # results, their tables and their check by the integrator
    "DRIFT_LIMIT_M", "ReplayReport", "TIME", "TrajectoryResult", "cv_column", "position_columns", "replay",
    "summarize", "tension_column", "velocity_columns",
    # simulation, equilibria and orbits
    "SimulationResult", "SteadyOrbit", "design_steady_orbit", "orbit_metrics", "quasi_static_cable", "simulate",
    "simulate_until_periodic", "steady_tow",
    # the closed loop, the plant it flies and the turbulence
    "CLOSED_LOOP_WIND_MODES", "CONTROLLER_TUNING", "ClosedLoopSettings", "DiscreteGust", "DrydenScales",
    "DrydenTurbulence", "Estimate", "Estimator", "ExactSensors", "Flight", "FlightResult", "FlightStart", "Plant",
    "PlantState", "Sensing", "WindEstimator", "controller_for", "flight_start", "fly_closed_loop", "fly_open_loop",
    "plant_bands",
    # scenario files and sweeps
    "SimulationScenario", "Sweep", "SweepCase", "TrackingScenario", "load_scenario", "load_sweep", "run_sweep",
    "solve_case", "sweep_from_dict",
    # errors
    "GekkoTowError", "LimitViolation", "LimitsViolated", "ModelError", "ModelFileError", "ModelValueError",
    "NonPhysicalPlant", "OrbitNotPeriodic", "PoorLocalOptimum", "ResultFileError", "ScenarioError",
    "SimulationError", "SolveError", "SolverTimeLimit", "WorkerDied",
]

_ON_FIRST_USE = {"plots": ".reporting.plots", "study": ".study"}  # matplotlib; the harness

def __getattr__(name):
    # ``gekko_tow.plots`` without paying for matplotlib at import time, ``gekko_tow.study`` when a study needs it.
    if name in _ON_FIRST_USE:
        return importlib.import_module(_ON_FIRST_USE[name], __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
