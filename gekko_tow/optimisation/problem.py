"""What is optimised (:class:`TrackingProblem`) and how it is discretised and weighted (:class:`MPCTuning`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..model.forces import CableModel
from ..model.paths import DesiredPath
from ..model.system import Band, TowSystem
from ..model.table import tension_cv

CV_NAMES = ("airspeed", "flight_path_angle", "heading_rate")


def _whole_steps(name: str, value: float, step: float, minimum: int) -> int:
    if not (isinstance(value, (int, float)) and np.isfinite(value)):
        raise ScenarioError(f"{name} = {value!r} s: must be a finite number")
    steps = value / step
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < minimum:
        raise ScenarioError(f"{name} = {value!r} s is not a whole number (>= {minimum}) of "
                            f"steps of {step!r} s")
    return int(round(steps))


@dataclass(frozen=True)
class TrackingProblem:
    """One trajectory-generation problem: which drogue path, in which wind, over which horizon.

    ``lead_in`` (free initial state only) is how long before t = 0 the
    optimiser may fly to reach its chosen initial state; by default the
    desired path's period rounded up to whole steps (a minute instead of the
    136 s period left the 10 m/s constant-airspeed orbit 38 m RMS off its path,
    against 1.3 m).
    """

    system: TowSystem
    path: DesiredPath
    wind: tuple
    duration: float
    step: float = 2.0
    initial: str = "given"
    tension_limits: bool = False
    cable_model: CableModel = CableModel(slack="tension_only")
    lead_in: float | None = None

    def __post_init__(self):
        wind = np.asarray(self.wind, dtype=float)
        if wind.shape != (3,) or not np.all(np.isfinite(wind)):
            raise ScenarioError(f"wind = {self.wind!r}: must be three finite numbers (north, east, down) m/s")
        object.__setattr__(self, "wind", tuple(float(w) for w in wind))
        if not (isinstance(self.step, (int, float)) and np.isfinite(self.step) and self.step > 0):
            raise ScenarioError(f"step = {self.step!r} s: must be a finite number > 0")
        _whole_steps("duration", self.duration, self.step, 2)
        if self.initial not in ("given", "free"):
            raise ScenarioError(f"initial = {self.initial!r}: must be 'given' or 'free'")
        if self.lead_in is None:
            lead = getattr(self.path, "period", 10 * self.step)
            object.__setattr__(self, "lead_in", float(self.step * np.ceil(lead / self.step - 1e-9)))
        _whole_steps("lead_in", self.lead_in, self.step, 1)

    @property
    def times(self) -> np.ndarray:
        """The reported horizon [0, t1]."""
        return np.linspace(0.0, self.duration, int(round(self.duration / self.step)) + 1)

    @property
    def solve_times(self) -> np.ndarray:
        """The optimised horizon: [0, t1], preceded by the lead-in for a free initial state."""
        start = -self.lead_in if self.initial == "free" else 0.0
        return np.linspace(start, self.duration, int(round((self.duration - start) / self.step)) + 1)

    @property
    def cv_bands(self) -> dict[str, Band]:
        limits = self.system.limits
        bands = {name: getattr(limits, name) for name in CV_NAMES}
        if self.tension_limits:
            bands.update({tension_cv(j): limits.tension for j in range(1, self.system.cable.links + 1)})
        return bands


@dataclass(frozen=True)
class MPCTuning:
    """How the optimal-control problem is discretised and weighted.

    nodes: collocation points per step; 4 with MV_TYPE=1 (a_m linear within a
        step) survives replay — 2 (implicit Euler) damps the cable's fast
        modes and the optimiser exploits it.
    cv_weight: WSPHI = WSPLO of every CV, per unit of excess relative to the
        band's width: large enough for the L1 penalty to be exact.
    band_margin: the optimiser's bands are narrowed by this fraction of their
        width, so that the CVs between collocation nodes stay inside the true
        limits.
    tracking_weight: weight of ∫‖p_dr - p_dr^d‖² dt (each node weighted by
        step/(nodes-1) so the sum approximates the integral).
    lead_in_weight: fraction of the tracking weight applied during a free
        initial state's lead-in; a little keeps the lead-in from wandering.
    dcost: move suppression of a_m (GEKKO DCOST: L1 on the change per step).
    max_acceleration: hard bound on each component of a_m (m/s²).
    max_acceleration_change: hard bound on each component's change per step
        (GEKKO DMAX, m/s² per step): with dcost it keeps the path flyable —
        without it the optimiser zig-zags a_m from node to node.
    """

    nodes: int = 4
    cv_weight: float = 1e5
    band_margin: float = 0.01
    tracking_weight: float = 1.0
    lead_in_weight: float = 0.1
    tau: float = 1.0
    tr_init: int = 0
    dcost: float = 0.05
    max_acceleration: float = 8.0
    max_acceleration_change: float = 2.0
    max_iter: int = 1000
    max_time: float = 600.0

    def __post_init__(self):
        if not (isinstance(self.nodes, int) and 3 <= self.nodes <= 6):
            raise ScenarioError(f"nodes = {self.nodes!r}: must be an integer in [3, 6]")
        for name in ("cv_weight", "tracking_weight", "tau", "max_acceleration",
                     "max_acceleration_change", "max_time"):
            if not getattr(self, name) > 0:
                raise ScenarioError(f"{name} = {getattr(self, name)!r}: must be > 0")
        if not self.dcost >= 0:
            raise ScenarioError(f"dcost = {self.dcost!r}: must be >= 0")
        if not 0 <= self.lead_in_weight <= 1:
            raise ScenarioError(f"lead_in_weight = {self.lead_in_weight!r}: must be in [0, 1]")
        if not 0 <= self.band_margin < 0.5:
            raise ScenarioError(f"band_margin = {self.band_margin!r}: must be in [0, 0.5)")
        if self.tr_init not in (0, 1, 2):
            raise ScenarioError(f"tr_init = {self.tr_init!r}: must be 0, 1 or 2")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ScenarioError(f"max_iter = {self.max_iter!r}: must be an integer >= 1")
