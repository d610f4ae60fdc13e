"""Moving-horizon estimation of the wind, the drogue's drag and the cable, whichever back end solves it.

The estimator (after Sun, Castagno, Hedengren, Beard, *Parameter Estimation for Towed Cable
Systems Using Moving Horizon Estimation*) fits the controller's 2-link model — the same builders,
physics and cable model — to the last ``window_steps`` control steps of sensor readings
(:mod:`gekko_tow.simulation.sensors`), and reports at the window's end:

* the wind w (three components, one value over the window: slowly varying);
* the drogue's C_D (and C_L, if asked: it is weakly observable) and the cable drag factor, a
  factor on every link's drag and lift (eqs. 9-10);
* the state the controller starts from: the mothership's position and velocity and the cable's
  joints.

The measured variables and their weights: GNSS position and velocity of the mothership, its air
data (air-relative velocity, which with the GNSS velocity is the wind triangle), and optionally the
drogue's GNSS position and the load cell's tension.  Each is weighted by 1/σ (L1, ``ev_type=1``) or
1/σ² (squared error, ``ev_type=2``) for the σ the settings expect; the L1 form ignores residuals
inside a dead-band ``gap_sigmas`` σ wide (GEKKO's MEAS_GAP: ±half of it) and grows only linearly
beyond it, so a GNSS glitch pulls on the fit with a bounded force.  The mothership's measured acceleration drives
the model (eq. 12).

:class:`EstimatorSettings` (how it runs), :class:`MovingHorizonEstimate` (one step's result),
:func:`estimator_for` (the back end's estimator), :func:`measurement_for` (the controller's
:class:`~gekko_tow.optimisation.control.Measurement` from the readings and the estimate) and
:class:`MovingHorizonEstimator` (all of it in the closed loop).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import (
    CHANGE_COST,
    COEFFICIENT_CHANGE,
    GAP_SIGMAS,
    ITERATIONS,
    NODES,
    NOISE_FLOOR,
    SOLVER_TIME,
    STEP,
    WIND,
    WIND_CHANGE,
    WINDOW_STEPS,
    Choice,
    OneOf,
    Real,
    check_fields,
    checked,
)
from ..errors import ScenarioError, ScenarioValueError
from ..model.forces import CableModel
from ..model.state import CableState
from ..model.system import TowSystem
from ..simulation.sensors import Readings
from .backends import backend
from .control import Measurement

PARAMETERS = ("wind", "drogue_cd", "drogue_cl", "cable_drag_factor")
MEASURED = ("position", "velocity", "air_velocity", "drogue_position", "tension")
# Where each estimated parameter may go (NED m/s for each wind component).
PARAMETER_BOUNDS = {"wind": (-50.0, 50.0), "drogue_cd": (1e-3, 10.0), "drogue_cl": (-10.0, 10.0),
                    "cable_drag_factor": (0.05, 10.0)}


@dataclass(frozen=True)
class EstimatorSettings:
    """How the moving-horizon estimator runs.

    Parameters
    ----------
    step : float
        Control step, s: one reading per step, the window's time step.
    window_steps : int
        Steps in the window (its length is ``window_steps × step``).
    ev_type : {1, 2}
        GEKKO EV_TYPE: 1 the L1 norm with MEAS_GAP dead-bands, 2 the squared error.
    gap_sigmas : float
        MEAS_GAP of every measured variable in units of its σ (``ev_type=1`` only): the dead-band's
        width, a residual within ±half of it costs nothing.
    position_noise, velocity_noise, air_velocity_noise, tension_noise : float
        The σ the weights are made of (m, m/s, m/s, N); a GNSS position's serves the drogue's too.
    wmodel : float
        WMODEL as a fraction of each variable's WMEAS: the pull towards the previous window's
        prediction (GEKKO's forgetting of what left the window).
    estimate : tuple of str
        What is fitted, of ``wind``, ``drogue_cd``, ``drogue_cl``, ``cable_drag_factor``; the others are
        held at their prior.
    wind_dmax : float
        DMAX of each wind component: its largest change per step, m/s.
    coefficient_dmax : float
        DMAX of C_D, C_L and the drag factor per step.
    change_cost : float
        Weight of the parameters' arrival cost, ``change_cost`` · Σ (Δθ / DMAX)² over the estimated
        parameters, Δθ each one's change from the last estimate.  Readings that a range of estimates
        fit equally well (noise-free ones, or noise inside the dead-band: the L1 fit is flat there)
        then give the estimate nearest the last one, not wherever the solver stops, so that noise
        inside the dead-band does not move it.  Off (0) by default: it also holds the estimate
        at the edge of that range nearest the prior (measured from a C_D 30 % off: 17 % short
        after two solves, against 1 % without it).
    nodes : int
        Collocation nodes per step (GEKKO NODES).
    max_iter : int
        IPOPT iterations per solve.
    time_budget : float
        Wall time a solve may take (GEKKO MAX_TIME), s.
    first_time_budget : float
        The same for the first window's COLDSTART pass and solve, which start from the prior.
    backend : {"gekko", "casadi"}
        The solver: GEKKO's IMODE 5 (the reference) or the same problem compiled by CasADi (for a
        loop that must keep up with the flight); ``wmodel`` must be 0 on ``casadi``.
    """

    step: float = checked(STEP, 2.0)
    window_steps: int = checked(WINDOW_STEPS, 10)
    ev_type: int = checked(OneOf((1, 2), "1 (L1 with dead-bands), 2 (squared error)"), 1)
    gap_sigmas: float = checked(GAP_SIGMAS, 2.0)
    position_noise: float = checked(NOISE_FLOOR, 0.5)
    velocity_noise: float = checked(NOISE_FLOOR, 0.1)
    air_velocity_noise: float = checked(NOISE_FLOOR, 0.3)
    tension_noise: float = checked(NOISE_FLOOR, 0.05)
    wmodel: float = checked(Real("", 0.0, 0.99), 0.0)
    estimate: tuple = ("wind", "drogue_cd", "cable_drag_factor")
    wind_dmax: float = checked(WIND_CHANGE, 1.0)
    coefficient_dmax: float = checked(COEFFICIENT_CHANGE, 0.1)
    change_cost: float = checked(CHANGE_COST, 0.0)
    nodes: int = checked(NODES, 3)
    max_iter: int = checked(ITERATIONS, 200)
    time_budget: float = checked(SOLVER_TIME, 10.0)
    first_time_budget: float = checked(SOLVER_TIME, 300.0)
    backend: str = checked(Choice(("gekko", "casadi")), "gekko")

    def __post_init__(self):
        check_fields(self, error=ScenarioValueError)
        chosen = self.estimate
        if isinstance(chosen, str) or not isinstance(chosen, (tuple, list)) \
                or not all(isinstance(p, str) and p in PARAMETERS for p in chosen):
            raise ScenarioValueError("EstimatorSettings.estimate", chosen,
                                     f"is not a tuple of {', '.join(PARAMETERS)}")
        object.__setattr__(self, "estimate", tuple(dict.fromkeys(chosen)))
        if self.backend == "casadi" and self.wmodel != 0:
            raise ScenarioValueError("EstimatorSettings.wmodel", self.wmodel,
                                     "must be 0 with backend='casadi' (WMODEL is GEKKO's alone)")

    @property
    def window(self) -> float:
        """The window's length, s."""
        return self.window_steps * self.step

    def dmax(self, parameter: str) -> float:
        """DMAX of ``parameter`` (one of :data:`PARAMETERS`; per wind component for ``wind``)."""
        return self.wind_dmax if parameter == "wind" else self.coefficient_dmax

    @property
    def sigmas(self) -> dict:
        """The σ of each measured variable (:data:`MEASURED`); a GNSS position's serves the drogue's too."""
        return {"position": self.position_noise, "velocity": self.velocity_noise,
                "air_velocity": self.air_velocity_noise, "drogue_position": self.position_noise,
                "tension": self.tension_noise}

    @property
    def weights(self) -> dict:
        """WMEAS of each measured variable: 1/σ (L1) or 1/σ² (squared error)."""
        return {name: 1.0 / sigma if self.ev_type == 1 else 1.0 / sigma ** 2 for name, sigma in self.sigmas.items()}


@dataclass(frozen=True)
class Prior:
    """What the estimator assumes before it has measured anything.

    Parameters
    ----------
    wind : tuple
        NED, m/s.
    drogue_cd, drogue_cl, cable_drag_factor : float
        None: the system's C_D and C_L, and a drag factor of 1.
    """

    wind: tuple = (0.0, 0.0, 0.0)
    drogue_cd: float | None = None
    drogue_cl: float | None = None
    cable_drag_factor: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "wind", WIND.check("Prior.wind", self.wind, ScenarioValueError))
        for name, rule in (("drogue_cd", Real("", 0.0, 10.0, open="low")), ("drogue_cl", Real("", -10.0, 10.0)),
                           ("cable_drag_factor", Real("", 0.0, 10.0, open="low"))):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, rule.check(f"Prior.{name}", value, ScenarioValueError))

    def coefficients(self, system: TowSystem) -> tuple[float, float, float]:
        """(C_D, C_L, drag factor), the system's where not given."""
        cd = system.drogue.drag_coefficient if self.drogue_cd is None else self.drogue_cd
        cl = system.drogue.lift_coefficient if self.drogue_cl is None else self.drogue_cl
        return cd, cl, self.cable_drag_factor


@dataclass(frozen=True)
class MovingHorizonEstimate:
    """One estimator step: what it makes of the readings up to ``time``.

    Parameters
    ----------
    time : float
        s (the newest reading's).
    wind : numpy.ndarray (3,)
        NED, m/s.
    drogue_cd, drogue_cl, cable_drag_factor : float
    mothership_position, mothership_velocity : numpy.ndarray (3,)
        At ``time``, m and inertial m/s.
    cable : CableState or None
        The model's joints at ``time``; None until the window has filled once.
    solve_time_s : float
        Wall time of this step's solve(s), s (0 while filling).
    iterations : int or None
    status : str
        The solver's status, "filling the window (k/K readings)", or "failed: …".
    fallback : bool
        True if this step's solve failed (or overran) and the previous estimate is returned.
    fallbacks : int
        Fallbacks so far.
    """

    time: float
    wind: np.ndarray
    drogue_cd: float
    drogue_cl: float
    cable_drag_factor: float
    mothership_position: np.ndarray
    mothership_velocity: np.ndarray
    cable: CableState | None
    solve_time_s: float
    iterations: int | None
    status: str
    fallback: bool
    fallbacks: int

    @property
    def ready(self) -> bool:
        """True once the estimator has a cable state (the window has filled)."""
        return self.cable is not None


def estimator_for(system: TowSystem, model: CableModel = CableModel(slack="tension_only"),
                  settings: EstimatorSettings = EstimatorSettings(), prior: Prior = Prior()):
    """The moving-horizon estimator of ``settings.backend`` for ``system``'s cable.

    Parameters
    ----------
    system : TowSystem
        The estimator's model: the controller's (2 links), its C_D and C_L the prior's default.
    model : CableModel
        The controller's cable model.
    settings : EstimatorSettings
    prior : Prior

    Returns
    -------
    object
        The back end's ``Estimator``: ``step(readings) -> MovingHorizonEstimate``, ``close()``; a context manager.
    """
    for name, value, kind in (("system", system, TowSystem), ("model", model, CableModel),
                              ("settings", settings, EstimatorSettings), ("prior", prior, Prior)):
        if not isinstance(value, kind):
            raise ScenarioValueError(f"estimator_for.{name}", value, f"is not a {kind.__name__}")
    return backend(settings.backend).Estimator(system, model, settings, prior)


def measurement_for(readings: Readings, estimate: MovingHorizonEstimate) -> Measurement:
    """The controller's measurement at ``readings.time``: the mothership and the cable as the
    estimate has them (a GNSS glitch does not reach the controller), the air data as read.

    Parameters
    ----------
    readings : Readings
    estimate : MovingHorizonEstimate
        Of the same time, with a cable state (``estimate.ready``).

    Returns
    -------
    Measurement
    """
    if not estimate.ready:
        raise ScenarioError(f"estimate at t = {estimate.time:g} s has no cable state yet (the estimator's "
                            f"window is filling)")
    return Measurement(readings.time, estimate.mothership_position, estimate.mothership_velocity,
                       readings.air_velocity, estimate.cable)


class MovingHorizonEstimator:
    """The moving-horizon estimator in the closed loop (the
    :class:`~gekko_tow.optimisation.estimators.Estimator` protocol): it reads the
    :class:`~gekko_tow.simulation.sensors.Sensors`' readings and tells the controller the state
    the MHE estimates and its wind (the same at every joint).

    While the window fills, and until the first solve succeeds, the controller is told the
    mothership as read, the cable quasi-static behind it and the prior's wind; after a failed or
    overrun solve the same, with the last estimate's wind and drag (the back end's fallback), each
    counted in ``fallbacks`` and in the step table's ``estimate_fallback`` column.

    Parameters
    ----------
    problem : TrackingProblem
        The controller's: its system (links), cable model and control step are the estimator's.
    settings : EstimatorSettings
        Its ``step`` must be the problem's.
    prior : Prior

    Notes
    -----
    A context manager: :meth:`close` removes the solver's run folder.
    """

    label = "mhe"

    def __init__(self, problem, settings: EstimatorSettings = EstimatorSettings(), prior: Prior = Prior()):
        from .problem import TrackingProblem  # the problem sits beside; imported here to keep this module light

        if not isinstance(problem, TrackingProblem):
            raise ScenarioValueError("MovingHorizonEstimator.problem", problem, "is not a TrackingProblem")
        if abs(settings.step - problem.step) > 1e-9:
            raise ScenarioValueError("EstimatorSettings.step", settings.step,
                                     f"must be the controller's control step, {problem.step:g} s")
        self.problem, self.prior = problem, prior
        self.mhe = estimator_for(problem.system, problem.cable_model, settings, prior)
        self.last: MovingHorizonEstimate | None = None

    @property
    def fallbacks(self) -> int:
        """Failed or overrun solves so far."""
        return self.mhe.fallbacks

    def step(self, readings: Readings, flown=None):
        """The estimate at ``readings.time``.

        Parameters
        ----------
        readings : Readings
        flown : pandas.DataFrame or None
            Unused: the MHE reads only the sensors.

        Returns
        -------
        Estimate
        """
        from ..simulation.equilibrium import quasi_static_cable
        from .estimators import Estimate

        estimate = self.last = self.mhe.step(readings)
        parameters = {"drogue_cd": estimate.drogue_cd, "cable_drag_factor": estimate.cable_drag_factor,
                      **dict(zip(("wind_n_m_s", "wind_e_m_s", "wind_d_m_s"), estimate.wind)),
                      "fallback": float(estimate.fallback), "solve_time_s": estimate.solve_time_s,
                      "iterations": np.nan if estimate.iterations is None else float(estimate.iterations)}
        if estimate.ready and not estimate.fallback:
            return Estimate(measurement_for(readings, estimate), np.array(estimate.wind), parameters)
        # No estimate of this step: the state as read, the cable quasi-static behind the mothership,
        # and the last estimate's wind (the prior's while the window fills).  A failed or late solve's
        # state would be the last solved step's, the mothership tens of metres back along its path.
        wind = np.asarray(estimate.wind if estimate.ready else self.prior.wind, dtype=float)
        cable = quasi_static_cable(self.problem.system, self.problem.cable_model, readings.mothership_position,
                                   readings.mothership_velocity, wind)
        measurement = Measurement(readings.time, np.asarray(readings.mothership_position, dtype=float),
                                  np.asarray(readings.mothership_velocity, dtype=float), readings.air_velocity, cable)
        return Estimate(measurement, wind, parameters)

    def close(self) -> None:
        """Remove the solver's run folder."""
        self.mhe.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def estimator_errors(flight, drogue_cd: float, wind) -> dict:
    """How a flight's moving-horizon estimates ended against the truth, and what they cost.

    Parameters
    ----------
    flight : FlightResult
        A closed-loop flight told :class:`MovingHorizonEstimator`'s estimates (its step table has
        the ``estimate_*`` columns).
    drogue_cd : float
        The plant's drogue C_D.
    wind : array_like
        The plant's mean wind, (3,) NED m/s.

    Returns
    -------
    dict
        ``final_cd_error_pct``, ``final_wind_error_m_s`` (the last step's), and over the steps the
        estimator solved (not filling its window) ``estimator_solve_median_s``,
        ``estimator_iterations_median`` and ``loop_real_time_factor_median`` (estimator and
        controller together, per control step); ``estimator_fallbacks``.
    """
    steps = flight.steps
    last = steps.iloc[-1]
    solved = steps[steps["estimate_solve_time_s"] > 0]
    both = (solved["solve_time_s"] + solved["estimate_solve_time_s"]).to_numpy(dtype=float)
    estimated = np.array([last[f"estimate_wind_{axis}_m_s"] for axis in "ned"])
    return {"final_cd_error_pct": 100 * (last["estimate_drogue_cd"] / drogue_cd - 1),
            "final_wind_error_m_s": float(np.linalg.norm(estimated - np.asarray(wind, dtype=float))),
            "estimator_solve_median_s": float(np.median(solved["estimate_solve_time_s"])) if len(solved) else np.nan,
            "estimator_iterations_median": float(np.nanmedian(solved["estimate_iterations"]))
            if len(solved) and solved["estimate_iterations"].notna().any() else np.nan,
            "loop_real_time_factor_median": float(np.median(both)) / flight.step if len(both) else np.nan,
            "estimator_fallbacks": int(steps["estimate_fallback"].sum())}

