"""What every moving-horizon estimator shares, whichever back end solves it: the window of
readings, its first guess, and each step's bookkeeping (filling, failed or late solves), so that
a back end only builds and solves its problem (:mod:`gekko_tow.optimisation.estimation` says what
is fitted to what)."""
from __future__ import annotations

import time
from collections import deque

import numpy as np

from ..errors import ScenarioError, ScenarioValueError, SolveError
from ..model.forces import CableModel
from ..model.system import TowSystem
from ..simulation.equilibrium import quasi_static_cable
from ..simulation.sensors import Readings
from .estimation import EstimatorSettings, MovingHorizonEstimate, Prior

_TIME_TOLERANCE = 1e-6  # s: readings one control step apart
ALWAYS_MEASURED = ("position", "velocity", "air_velocity")


def read(readings: Readings, name: str) -> np.ndarray:
    """The reading of measured variable ``name`` (one of
    :data:`~gekko_tow.optimisation.estimation.MEASURED`), or a one-line error if it is missing."""
    value = {"position": readings.mothership_position, "velocity": readings.mothership_velocity,
             "air_velocity": readings.air_velocity, "drogue_position": readings.drogue_position,
             "tension": None if readings.tension is None else [readings.tension]}[name]
    if value is None:
        raise ScenarioError(f"readings at t = {readings.time:g} s lack the {name.replace('_', ' ')} the "
                            f"estimator was started with")
    return np.asarray(value, dtype=float)


def measured_in(first: Readings) -> tuple:
    """The measured variables of an estimator started at ``first``: the mothership's GNSS and air
    data always, the drogue's GNSS and the load cell if the first readings carry them."""
    return ALWAYS_MEASURED + (("drogue_position",) if first.drogue_position is not None else ()) \
        + (("tension",) if first.tension is not None else ())


class WindowEstimator:
    """The window of readings and the step's bookkeeping; a back end's estimator subclasses it
    and provides ``_start(first)`` (build at the first reading), ``_solve() -> iterations`` (one
    step's solve on ``self.readings``; SolveError on failure), ``_estimate(readings, elapsed,
    iterations)`` and ``close()``.

    Parameters
    ----------
    system : TowSystem
        The estimator's model (the controller's: 2 links).
    model : CableModel
        Its cable model.
    settings : EstimatorSettings
    prior : Prior
        Where the parameters start.
    """

    def __init__(self, system: TowSystem, model: CableModel, settings: EstimatorSettings, prior: Prior):
        self.system, self.model, self.settings, self.prior = system, model, settings, prior
        self.readings: deque = deque(maxlen=settings.window_steps + 1)  # the readings' times t_{k-W} … t_k
        self.fallbacks, self.solves, self.since = 0, 0, 0  # since: steps since the last solution
        self.measured: tuple = ()
        cd, cl, factor = prior.coefficients(system)
        self.last = MovingHorizonEstimate(np.nan, np.array(prior.wind, dtype=float), cd, cl, factor, np.full(3, np.nan),
                                          np.full(3, np.nan), None, 0.0, None, "no reading yet", False, 0)

    def first_guess(self, window: list) -> tuple:
        """The first window's guess: the wind at the window's mean wind triangle (ground minus air
        velocity) if the wind is estimated, else the prior's; the mothership as read; the cable
        quasi-static behind it in that wind.

        Returns
        -------
        tuple
            (wind (3,), positions (3, K), air velocities (3, K), cables: list of CableState).
        """
        wind = np.array(self.prior.wind, dtype=float)
        if "wind" in self.settings.estimate:
            wind = np.mean([r.wind_triangle for r in window], axis=0)
        positions, velocities = self.series(window, "position"), self.series(window, "velocity")
        cables = [quasi_static_cable(self.system, self.model, r.mothership_position, r.mothership_velocity, wind)
                  for r in window]
        return wind, positions, velocities - wind[:, None], cables

    def series(self, window: list, name: str) -> np.ndarray:
        """The window's readings of ``name``, (size, K)."""
        return np.array([read(r, name) for r in window]).T

    @staticmethod
    def accelerations(window: list) -> np.ndarray:
        """The window's measured accelerations, the model's input (eq. 12), (3, K)."""
        return np.array([r.mothership_acceleration for r in window], dtype=float).T

    def step(self, readings: Readings) -> MovingHorizonEstimate:
        """Take the newest readings (one control step after the previous) and estimate.

        Parameters
        ----------
        readings : Readings

        Returns
        -------
        MovingHorizonEstimate
            The prior (no cable state) while the window fills; the previous estimate with
            ``fallback=True`` if the solve fails or overruns its budget.
        """
        if not isinstance(readings, Readings):
            raise ScenarioValueError("Estimator.step.readings", readings, "is not a Readings")
        if self.readings:
            gap = readings.time - self.readings[-1].time
            if abs(gap - self.settings.step) > _TIME_TOLERANCE:
                raise ScenarioError(f"readings at t = {readings.time:g} s: {gap:g} s after the previous, "
                                    f"must be one step ({self.settings.step:g} s)")
        if not self.measured:
            self.measured = measured_in(readings)
            self._start(readings)
        for name in self.measured:
            read(readings, name)
        self.readings.append(readings)
        self.since += 1
        if len(self.readings) < self.readings.maxlen:
            return self._filling(readings)
        start = time.perf_counter()
        try:
            iterations = self._solve()
        except SolveError as err:
            self.fallbacks += 1
            return self._fallback(readings, f"failed: {err.status}", err.iterations, time.perf_counter() - start)
        elapsed = time.perf_counter() - start
        if elapsed > self.settings.time_budget and self.solves > 1:
            self.fallbacks += 1
            return self._fallback(readings, f"overran the {self.settings.time_budget:g} s budget", iterations,
                                  elapsed)
        self.last = self._estimate(readings, elapsed, iterations)
        return self.last

    def _filling(self, readings: Readings) -> MovingHorizonEstimate:
        last = self.last
        return MovingHorizonEstimate(readings.time, last.wind, last.drogue_cd, last.drogue_cl, last.cable_drag_factor,
                                     np.array(readings.mothership_position, dtype=float),
                                     np.array(readings.mothership_velocity, dtype=float), None, 0.0, None,
                                     f"filling the window ({len(self.readings)}/{self.readings.maxlen} readings)",
                                     False, self.fallbacks)

    def _fallback(self, readings: Readings, status: str, iterations, elapsed: float) -> MovingHorizonEstimate:
        """The previous estimate, at this step's time (its state as the previous step left it)."""
        last = self.last
        position = last.mothership_position if last.ready else np.array(readings.mothership_position, dtype=float)
        velocity = last.mothership_velocity if last.ready else np.array(readings.mothership_velocity, dtype=float)
        return MovingHorizonEstimate(readings.time, last.wind, last.drogue_cd, last.drogue_cl, last.cable_drag_factor,
                                     position, velocity, last.cable, elapsed, iterations, status, True, self.fallbacks)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
