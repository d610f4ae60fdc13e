"""What the controller is told at each control step: sensors read the plant, an estimator makes of
the readings the state and the wind the controller plans from.

The closed loop is four parts, each an object with a ``step`` (do-mpc's model → controller /
estimator / simulator split):

* the **sensors**, ``step(plant_state) -> readings`` (:class:`ExactSensors`: the plant's state
  exactly, no noise);
* the **estimator**, ``step(readings, flown) -> Estimate`` (:class:`Estimator`;
  :class:`WindEstimator` is the wind as ``ClosedLoopSettings.wind`` chooses it);
* the **controller**, ``step(k, measurement, wind) -> StepRecord``
  (:func:`~gekko_tow.optimisation.closed_loop.controller_for`);
* the **plant**, ``step(state, a_start, a_end, Δ) -> (state, samples)``
  (:class:`~gekko_tow.simulation.plant.Plant`).

``flown`` is the plant's samples over the step just flown (both ends, the plant's table with the
wind at the mothership and the drogue), None before the first: an estimator that filters what
the vehicle measured between control steps reads it there.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pandas as pd

from ..checks import LINKS, Instance
from ..errors import ScenarioValueError
from ..model.table import vector_columns
from ..simulation.plant import OUTPUT_STEP, Plant, PlantState
from .control import ClosedLoopSettings, Measurement
from .problem import TrackingProblem

__all__ = ["Estimate", "Estimator", "ExactSensors", "Sensing", "WindEstimator"]


@dataclass(frozen=True)
class Estimate:
    """What the estimator tells the controller at t_k.

    Parameters
    ----------
    measurement : Measurement
        The state the controller starts its plan from (the mothership, the cable at its joints).
    wind : numpy.ndarray or None
        The wind at the controller's joints 0..N: one (3,) vector for all of them, or (N+1, 3);
        None: the problem's mean wind.
    parameters : dict
        Estimated model parameters by name (e.g. a drag coefficient), each a float; written to
        the flight's step table as ``estimate_<name>``.
    """

    measurement: Measurement
    wind: np.ndarray | None = None
    parameters: dict = field(default_factory=dict)


@runtime_checkable
class Sensing(Protocol):
    """Anything that reads the plant at t_k: ``step(state)`` returns what its estimator reads."""

    def step(self, state: PlantState) -> Any:
        """The readings at ``state``.

        Parameters
        ----------
        state : PlantState

        Returns
        -------
        object
            What the estimator reads (:class:`Measurement` for :class:`ExactSensors`).
        """


@runtime_checkable
class Estimator(Protocol):
    """Anything that turns the readings at t_k (and the step flown before) into an
    :class:`Estimate`; an optional ``label`` names it in the flight's summary."""

    def step(self, readings: Any, flown: pd.DataFrame | None) -> Estimate:
        """The estimate at t_k.

        Parameters
        ----------
        readings : object
            The sensors' at t_k.
        flown : pandas.DataFrame or None
            The plant's samples over the step just flown (both ends); None at the first step.

        Returns
        -------
        Estimate
        """


@dataclass(frozen=True)
class ExactSensors:
    """The plant's state as it is, no noise: the mothership by GPS/INS and air data, the cable
    resampled to the controller's ``links`` joints (:meth:`Measurement.of`).

    Parameters
    ----------
    plant : Plant
    links : int
        The controller's links.
    """

    plant: Plant
    links: int

    def __post_init__(self):
        Instance(Plant, "a Plant").check("ExactSensors.plant", self.plant, ScenarioValueError)
        LINKS.check("ExactSensors.links", self.links, ScenarioValueError)

    def step(self, state: PlantState) -> Measurement:
        """The measurement at ``state``.

        Parameters
        ----------
        state : PlantState

        Returns
        -------
        Measurement
        """
        return Measurement.of(self.plant, state, self.links)


class WindEstimator:
    """The wind the controller's model takes, by ``settings.wind``
    (:data:`~gekko_tow.optimisation.control.WIND_MODES`), the measurement passed through as the state.

    * ``"mean"``: the problem's mean wind (None).
    * ``"estimate"``: the mothership's ground velocity minus its air velocity, read every
      :data:`OUTPUT_STEP` in ``flown``, through a first-order low-pass of time constant
      ``wind_filter`` (implicit Euler per sample), from the mean wind; the same at every joint.
    * ``"air_data"``: that at the mothership and, from the drogue's air data, at the drogue;
      joint j takes the blend of the two by its place j/N along the cable.
    * ``"true"``: the plant's wind at each joint at t_k (``plant`` needed): no vehicle measures
      it; it bounds what knowing the present wind can give.

    Parameters
    ----------
    settings : ClosedLoopSettings
        Its ``wind`` is the mode, its ``wind_filter`` the low-pass's time constant, s.
    problem : TrackingProblem
        The controller's: its mean wind (the filter's start) and links N.
    plant : Plant
        Read by ``"true"`` only.
    """

    def __init__(self, settings: ClosedLoopSettings, problem: TrackingProblem, plant: Plant):
        for name, value, kind in (("settings", settings, ClosedLoopSettings), ("problem", problem, TrackingProblem),
                                  ("plant", plant, Plant)):
            Instance(kind, f"a {kind.__name__}").check(f"WindEstimator.{name}", value, ScenarioValueError)
        self.label, self.plant = settings.wind, plant
        self.estimate = np.tile(np.asarray(problem.wind, dtype=float), (2, 1))  # at the mothership, at the drogue
        self.alpha = OUTPUT_STEP / (settings.wind_filter + OUTPUT_STEP)
        self.place = np.linspace(0.0, 1.0, problem.system.cable.links + 1)[:, None]  # joint j's place, j/N

    def step(self, readings: Measurement, flown: pd.DataFrame | None) -> Estimate:
        """Filter the winds read over ``flown`` and give the wind at t_k.

        Parameters
        ----------
        readings : Measurement
        flown : pandas.DataFrame or None

        Returns
        -------
        Estimate
        """
        if flown is not None:
            measured = np.stack([flown[vector_columns(name, "m_s")].to_numpy()[1:]
                                 for name in ("wind", "drogue_wind")], axis=1)
            for w in measured:
                self.estimate = self.estimate + self.alpha * (w - self.estimate)
        return Estimate(readings, self._wind(readings))

    def _wind(self, measurement: Measurement) -> np.ndarray | None:
        if self.label == "estimate":
            return self.estimate[0]
        if self.label == "air_data":
            return (1 - self.place) * self.estimate[0] + self.place * self.estimate[1]
        if self.label == "true":
            points = np.vstack([measurement.mothership_position, measurement.cable.positions])
            return self.plant.wind_at(points, measurement.time)
        return None
