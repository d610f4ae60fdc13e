"""What is optimised (:class:`TrackingProblem`) and how it is discretised and weighted (:class:`MPCTuning`)."""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..checks import (
    ACCELERATION,
    BAND_MARGIN,
    CABLE_STRETCH,
    DCOST,
    DCOST_SLOPE,
    FRACTION,
    HORIZON,
    ITERATIONS,
    MAX_STEPS,
    MV_TYPE,
    NODES,
    POSITION,
    SOLVER,
    SOLVER_OPTIONS,
    SOLVER_TIME,
    STEP,
    TAU,
    TR_INIT,
    VELOCITY,
    WEIGHT,
    WIND,
    WIND_MARGIN,
    Choice,
    Flag,
    Instance,
    OrNone,
    check_fields,
    checked,
)
from ..errors import ScenarioValueError, SimulationError
from ..model.demands import check_path_demands
from ..model.forces import CableModel
from ..model.paths import ConstantAirspeedCircle, ConstantGroundSpeedCircle, DesiredPath, sample
from ..model.system import Band, TowSystem
from ..model.table import GROUND_CVS, cv_limit, tension_cv
from ..simulation.equilibrium import SteadyOrbit, design_steady_orbit
from .backends import BACKENDS

CV_NAMES = ("airspeed", "flight_path_angle", "heading_rate")
# The same three limits read on the inertial velocity v_m + w (``limits_on="ground"``):
# ground speed, its flight-path angle and the course rate, each with its air-relative band.
GROUND_CV_NAMES = tuple(GROUND_CVS)
LIMITS_ON = ("air", "ground")
CIRCLES = (ConstantGroundSpeedCircle, ConstantAirspeedCircle)  # flown into by the fly-in (guess.fly_in)
INITIAL_MODES = ("given", "free", "periodic")
REPLAY_LAPS = 3  # a periodic solution is replayed over at least this many laps to show that it repeats

_PATH = Instance(DesiredPath, "a desired path: an object with position(ns, t) and velocity(t) such as "
                              "ConstantGroundSpeedCircle")


def _whole_steps(name: str, value: float, step: float, minimum: int) -> int:
    steps = value / step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < minimum:
        raise ScenarioValueError(f"TrackingProblem.{name}", value,
                                 f"is not a whole number (>= {minimum}) of steps of step = {step!r} s", "s")
    return int(round(steps))


@functools.lru_cache(maxsize=16)
def _steady_orbit(system: TowSystem, model: CableModel, radius: float, altitude: float, speed: float,
                  clockwise: bool) -> SteadyOrbit:
    return design_steady_orbit(system, model, radius, altitude, speed, clockwise)


def still_air_orbit(problem: TrackingProblem) -> SteadyOrbit:
    """The still-air steady orbit that puts the drogue on the problem's circular path, flown at
    the path's speed: the loiter the fly-in starts from (computed once per path and system)."""
    path = problem.path
    speed = path.ground_speed if isinstance(path, ConstantGroundSpeedCircle) else path.airspeed
    return _steady_orbit(problem.system, problem.cable_model, path.radius, path.altitude, speed, path.clockwise)


@dataclass(frozen=True)
class TrackingProblem:
    """One trajectory-generation problem: which drogue path, in which wind, over which horizon.

    ``lead_in`` (free initial state only) is how long before t = 0 the
    optimiser may fly to reach its chosen initial state; by default the
    desired path's period rounded up to whole steps (a minute instead of the
    136 s period left the 10 m/s constant-airspeed orbit 38 m RMS off its path,
    against 1.3 m).

    Every argument is checked at construction (:mod:`gekko_tow.checks` gives the ranges), and so
    is what makes the problem impossible to start or to track, each raising :class:`ScenarioError`
    worded in the arguments: the horizon is at most MAX_STEPS steps; the wind can be flown against
    within ``system.limits.airspeed`` over the horizon (a necessary condition: the mothership
    must cover the drogue's track relative to the air, less twice the cable length with
    CABLE_STRETCH); the path asks no more airspeed, flight-path angle, turn rate (and, with
    ``tension_limits``, tension) than the limits allow with DEMAND_MARGIN
    (:func:`~gekko_tow.model.demands.check_path_demands`, the same check for every path type); and,
    for a circle, the fly-in's still-air loiter beats the wind by WIND_MARGIN.

    ``limits_on`` is where the mothership's limits are evaluated: ``"air"`` (as
    printed in Section IV: V_a, γ_a, ψ̇ of the air-relative velocity v_m) or
    ``"ground"`` (the same bands on the inertial velocity v_m + w: ground
    speed, its flight-path angle, the course rate) — a reading of the paper
    that its 5 m/s numbers fit, kept to compare (``studies/paper_readings``).

    ``initial = "periodic"`` (a closed desired path only: one with a
    ``period``) solves over exactly one period T of the path, with every
    state of the mothership and the cable and every a_m periodic (GEKKO's
    ``m.periodic`` with ``m.free_initial``): the optimiser picks the orbit
    that repeats lap after lap, with no lead-in.  One lap is the whole
    answer, so the solve horizon is one period whatever ``duration`` is:
    T divided into the whole number of steps nearest to T / ``step``
    (``solve_step``: 2.014 s for the 52.4 s lap of the paper's 100 m, 12 m/s
    circle).  ``duration`` is then the span the periodic extension is judged
    over: the replay flies ``laps`` laps (at least REPLAY_LAPS, enough to
    cover ``duration``) and reports ∫‖e‖²dt over [0, ``duration``].

    ``p_m0``, ``v_m0`` (initial = "given" only, both or neither): the
    mothership's position (m) and air-relative velocity (m/s, NED) at t = 0,
    e.g. the paper's Tables 2-3, instead of the library's fly-in; the cable
    starts quasi-static behind it (the paper does not give its cable state).

    Parameters
    ----------
    system : TowSystem
        The towed system; its limits are the CVs' bands.
    path : DesiredPath
        The desired drogue path p_dr^d(t).
    wind : tuple of float
        Constant wind w (north, east, down), m/s.
    duration : float
        Reported horizon t1, s: a whole number of steps (periodic: the span the laps are judged over).
    step : float
        Time step, s (the paper's 2 s).
    initial : {"given", "free", "periodic"}
        ``"given"``: the library's fly-in (or ``p_m0``/``v_m0``) fixes the state at t = 0;
        ``"free"``: the optimiser chooses it, among states reachable during ``lead_in``;
        ``"periodic"``: the optimiser chooses the state that repeats after one period of the path.
    tension_limits : bool
        Also make every link's tension a CV in ``system.limits.tension`` (Section V.C).
    cable_model : CableModel
        The optimiser's cable (tension-only spring by default: with the pushing one APM finds
        folded-cable solutions).
    lead_in : float or None
        Free initial state: time before t = 0 the optimiser may fly, s; ``None`` for the
        default above.
    limits_on : {"air", "ground"}
        Which velocity the mothership's limits apply to.
    p_m0, v_m0 : tuple of float or None
        A prescribed mothership start at t = 0 (both or neither; ``initial="given"`` only).

    Raises
    ------
    ScenarioError
        One line naming the argument, its value and what is allowed, before any solve.
    """

    system: TowSystem = checked(Instance(TowSystem, "a TowSystem (e.g. load_system('flight_test'))"))
    path: DesiredPath = checked(_PATH)
    wind: tuple = checked(WIND)
    duration: float = checked(HORIZON)
    step: float = checked(STEP, 2.0)
    initial: str = checked(Choice(INITIAL_MODES), "given")
    tension_limits: bool = checked(Flag(), False)
    cable_model: CableModel = checked(Instance(CableModel, "a CableModel"), CableModel(slack="tension_only"))
    lead_in: float | None = checked(OrNone(HORIZON), None)
    limits_on: str = checked(Choice(LIMITS_ON), "air")
    p_m0: tuple | None = checked(OrNone(POSITION), None)
    v_m0: tuple | None = checked(OrNone(VELOCITY), None)

    def __post_init__(self):
        check_fields(self)
        if (self.p_m0 is None) != (self.v_m0 is None):
            given, missing = ("p_m0", "v_m0") if self.v_m0 is None else ("v_m0", "p_m0")
            raise ScenarioValueError(f"TrackingProblem.{missing}", None,
                                     f"is missing: a prescribed start needs both p_m0 and v_m0 ({given} given)")
        if self.p_m0 is not None and self.initial != "given":
            raise ScenarioValueError("TrackingProblem.p_m0", list(self.p_m0),
                                     f"is a prescribed start, which needs initial = 'given', not {self.initial!r}",
                                     "m")
        path_wind = getattr(self.path, "wind", None)
        if path_wind is not None and tuple(np.asarray(path_wind, dtype=float)) != self.wind:
            raise ScenarioValueError("TrackingProblem.wind", list(self.wind),
                                     f"differs from the wind the path is flown in, path.wind = {list(path_wind)}")
        steps = _whole_steps("duration", self.duration, self.step, 2)
        if self.initial == "periodic":
            steps = self._period_steps()
        if self.lead_in is None:
            lead = getattr(self.path, "period", None) or 10 * self.step  # open paths: period None
            object.__setattr__(self, "lead_in", float(self.step * np.ceil(lead / self.step - 1e-9)))
        if self.initial == "free":
            steps += _whole_steps("lead_in", self.lead_in, self.step, 1)
        if steps > MAX_STEPS:
            lead = f" and lead_in = {self.lead_in:g} s before t = 0" if self.initial == "free" else ""
            if self.initial == "periodic":
                raise ScenarioValueError("TrackingProblem.step", self.step,
                                         f"is out of range: the path's period {self.period:g} s takes {steps} "
                                         f"steps, at most {MAX_STEPS}", "s")
            raise ScenarioValueError("TrackingProblem.duration", self.duration,
                                     f"is out of range: in steps of step = {self.step:g} s{lead} the solve has "
                                     f"{steps} steps, at most {MAX_STEPS}", "s")
        self._check_wind_can_be_flown()
        times = self.solve_times
        check_path_demands(self.system, self.path, self.wind, times[0], times[-1], self.limits_on,
                           self.tension_limits)
        if isinstance(self.path, CIRCLES):
            self._check_fly_in()

    def _period_steps(self) -> int:
        """Steps of one period for ``initial = "periodic"``; a path without a period is refused."""
        if not self.period:
            raise ScenarioValueError(
                "TrackingProblem.initial", self.initial,
                f"needs a closed desired path (one with a period), and {type(self.path).__name__} is open; "
                f"allowed for it: 'given' or 'free'")
        return max(2, int(round(self.period / self.step)))

    def _check_wind_can_be_flown(self) -> None:
        """Over [t0, t] and [t, t1] the mothership's air track is the drogue's ground track less the
        wind's drift, give or take twice the (stretched) cable: its mean airspeed must fit the band."""
        times = self.solve_times
        wind = np.array(self.wind)[:, None]
        track = sample(self.path, times)
        slack = 2 * CABLE_STRETCH * self.system.cable.length
        high = self.system.limits.airspeed.high
        worst, span = 0.0, 0.0
        for air, dt in ((track[:, 1:] - track[:, :1] - wind * (times[1:] - times[0]), times[1:] - times[0]),
                        (track[:, -1:] - track[:, :-1] - wind * (times[-1] - times[:-1]), times[-1] - times[:-1])):
            need = (np.linalg.norm(air, axis=0) - slack) / dt
            k = int(np.argmax(need))
            if need[k] > worst:
                worst, span = float(need[k]), float(dt[k])
        if worst > high:
            # Blame the wind if there is one, else the path's speed.
            speed = next((n for n in ("ground_speed", "airspeed") if hasattr(self.path, n)), None)
            field, value, unit = ("TrackingProblem.wind", list(self.wind), "m/s") if any(self.wind) or speed is None \
                else (f"TrackingProblem.path.{speed}", getattr(self.path, speed), "m/s")
            raise ScenarioValueError(
                field, value,
                f"makes the path unflyable: to keep the drogue on it for {span:g} s the mothership must average at "
                f"least {worst:.4g} m/s through the air (the drogue's track relative to the air, less twice the "
                f"{self.system.cable.length:g} m cable stretched {CABLE_STRETCH - 1:.0%}), above "
                f"system.limits.airspeed = [{self.system.limits.airspeed.low:g}, {high:g}] m/s", unit)

    def _check_fly_in(self) -> None:
        path = self.path
        speed = "ground_speed" if isinstance(path, ConstantGroundSpeedCircle) else "airspeed"
        try:
            orbit = still_air_orbit(self)
        except (SimulationError, ValueError, ArithmeticError):  # the equilibrium solve found nothing finite
            raise ScenarioValueError(
                f"TrackingProblem.path.{speed}", getattr(path, speed),
                f"gives no steady orbit that puts the drogue on the circle (path.radius = {path.radius:g} m, "
                f"path.altitude = {path.altitude:g} m) in still air, which the fly-in starts from", "m/s") from None
        magnitude = float(np.linalg.norm(self.wind))
        if not magnitude <= WIND_MARGIN * orbit.mothership_airspeed:
            raise ScenarioValueError(
                "TrackingProblem.wind", list(self.wind),
                f"is too strong for the fly-in: the mothership enters the orbit on a loiter at the still-air "
                f"steady orbit's airspeed {orbit.mothership_airspeed:.4g} m/s (for path.{speed} = "
                f"{getattr(path, speed):g} m/s), and |w| = {magnitude:.4g} m/s must be at most {WIND_MARGIN:g} x "
                f"that = {WIND_MARGIN * orbit.mothership_airspeed:.4g} m/s", "m/s")

    @property
    def times(self) -> np.ndarray:
        """The reported horizon [0, t1]."""
        return np.linspace(0.0, self.duration, int(round(self.duration / self.step)) + 1)

    @property
    def period(self) -> float | None:
        """The desired path's period T, s; None for an open path."""
        period = getattr(self.path, "period", None)
        return None if period is None else float(period)

    @property
    def laps(self) -> int:
        """How many laps the replay of a periodic solution flies (1 for the other modes)."""
        if self.initial != "periodic":
            return 1
        return max(REPLAY_LAPS, int(np.ceil(self.duration / self.period - 1e-9)))

    @property
    def solve_times(self) -> np.ndarray:
        """The optimised horizon: [0, t1], preceded by the lead-in for a free initial state;
        one period [0, T] for a periodic one."""
        if self.initial == "periodic":
            return np.linspace(0.0, self.period, self._period_steps() + 1)
        start = -self.lead_in if self.initial == "free" else 0.0
        return np.linspace(start, self.duration, int(round((self.duration - start) / self.step)) + 1)

    @property
    def solve_step(self) -> float:
        """The solve grid's step, s: ``step``, or the period's nearest whole division (periodic)."""
        times = self.solve_times
        return float(times[1] - times[0])

    @property
    def cv_names(self) -> tuple:
        """The mothership's constrained variables under ``limits_on``."""
        return CV_NAMES if self.limits_on == "air" else GROUND_CV_NAMES

    @property
    def cv_bands(self) -> dict[str, Band]:
        """The true band of every CV, by name (the optimiser narrows them by ``band_margin``)."""
        limits = self.system.limits
        bands = {name: getattr(limits, cv_limit(name)) for name in self.cv_names}
        if self.tension_limits:
            bands.update({tension_cv(j): limits.tension for j in range(1, self.system.cable.links + 1)})
        return bands


@dataclass(frozen=True)
class MPCTuning:
    """How the optimal-control problem is discretised and weighted.

    The formulation itself is not tuning: IMODE=6 (control) and CV_TYPE=1 (the dead-bands).

    Parameters
    ----------
    nodes : int
        Collocation points per step; 4 with MV_TYPE=1 (a_m linear within a step) survives
        replay — 2 (implicit Euler) damps the cable's fast modes and the optimiser exploits it.
    mv_type : int
        GEKKO MV_TYPE, how a_m varies within a step: 1 linear (ours), 0 held at the step's end
        value (GEKKO's default).  The replay flies a_m exactly that way.
    cv_weight : float
        WSPHI = WSPLO of every CV, per unit of excess relative to the band's width: large
        enough for the L1 penalty to be exact.
    band_margin : float
        The optimiser's bands are narrowed by this fraction of their width, so that the CVs
        between collocation nodes stay inside the true limits.
    tracking_weight : float
        Weight of ∫‖p_dr - p_dr^d‖² dt (each node weighted by step/(nodes-1) so the sum
        approximates the integral).
    lead_in_weight : float
        Fraction of the tracking weight applied during a free initial state's lead-in; a little
        keeps the lead-in from wandering.
    tau : float
        GEKKO TAU of the CVs' reference trajectory, s (used only when ``tr_init`` > 0).
    tr_init : int
        GEKKO TR_INIT; 0 applies the full dead-band from t = 0.
    dcost : float
        Move suppression of a_m (GEKKO DCOST: L1 on the change per step).
    max_acceleration : float
        Hard bound on each component of a_m, m/s².
    max_acceleration_change : float
        Hard bound on each component's change per step (GEKKO DMAX, m/s² per step): with dcost
        it keeps the path flyable — without it the optimiser zig-zags a_m from node to node.
    max_iter, max_time : int, float
        GEKKO MAX_ITER and MAX_TIME (s) of each of the two solves.
    solver : int
        GEKKO SOLVER, 3 = IPOPT (the solver whose output
        :func:`gekko_tow.optimisation.backends.gekko.runner.solve` checks), 1 = APOPT.
    solver_options : tuple of str
        Lines of the solver's option file (GEKKO ``m.solver_options``), each ``"name value"``.
    mv_dcost_slope : float
        GEKKO MV_DCOST_SLOPE; 0 weights every move of a_m alike (GEKKO's default 0.1 makes the
        last of 75 steps' moves 8.4x dearer).
    backend : {"gekko", "casadi"}
        Which back end solves the problem: GEKKO's APM (the reference, the paper's studies'
        default) or the same transcription compiled by CasADi (for speed: the closed loop,
        sweeps, long studies).  ``solver``, ``solver_options`` and ``max_time`` are each back
        end's own (CasADi: IPOPT's options, e.g. ``"linear_solver mumps"``).

    Raises
    ------
    ScenarioError
        For a value outside its range (:mod:`gekko_tow.checks`).
    """

    nodes: int = checked(NODES, 4)
    mv_type: int = checked(MV_TYPE, 1)
    cv_weight: float = checked(WEIGHT, 1e5)
    band_margin: float = checked(BAND_MARGIN, 0.01)
    tracking_weight: float = checked(WEIGHT, 1.0)
    lead_in_weight: float = checked(FRACTION, 0.1)
    tau: float = checked(TAU, 1.0)
    tr_init: int = checked(TR_INIT, 0)
    dcost: float = checked(DCOST, 0.05)
    max_acceleration: float = checked(ACCELERATION, 8.0)
    max_acceleration_change: float = checked(ACCELERATION, 2.0)
    max_iter: int = checked(ITERATIONS, 1000)
    max_time: float = checked(SOLVER_TIME, 600.0)
    solver: int = checked(SOLVER, 3)
    solver_options: tuple[str, ...] = checked(SOLVER_OPTIONS, ("mu_strategy adaptive",))
    mv_dcost_slope: float = checked(DCOST_SLOPE, 0.0)
    backend: str = checked(Choice(BACKENDS), "gekko")

    def __post_init__(self):
        check_fields(self)
        if self.backend == "casadi" and self.solver != 3:
            raise ScenarioValueError("MPCTuning.solver", self.solver,
                                     "is not available on backend = 'casadi', which runs IPOPT: allowed: 3")

    @classmethod
    def paper_defaults(cls, **changes) -> MPCTuning:
        """The discretisation the paper most likely ran: GEKKO's defaults.

        NODES = 2 (implicit Euler), MV_TYPE = 0 (a_m held within a step) and
        the limits at the time points only (no band margin); weights and move
        suppression as ours.  Its trajectories do not survive an exact replay
        (``studies/paper_readings``): use it to compare, not to fly.

        Parameters
        ----------
        **changes
            Any other field of :class:`MPCTuning`.

        Returns
        -------
        MPCTuning
        """
        return cls(**{"nodes": 2, "mv_type": 0, "band_margin": 0.0, **changes})


TUNING_PRESETS = {"library": MPCTuning, "paper_defaults": MPCTuning.paper_defaults}
