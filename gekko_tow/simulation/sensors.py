"""What the vehicles measure of the plant: the readings an estimator works from.

Each sensor reads the plant's true state at a control step and adds white Gaussian noise of a
stated σ, drawn from one seeded numpy ``Generator`` (the same seed, the same readings):

* **mothership GNSS**: position (σ per axis, m) and inertial velocity (σ per axis, m/s);
* **air data**: the air-relative velocity vector in NED, v_m = ṗ_m − w at the mothership
  (airspeed, flow angles and attitude combined; σ per axis, m/s);
* **accelerometer**: the mothership's inertial acceleration (σ per axis, m/s²), the input the
  estimator's model is driven by;
* optionally **drogue GNSS** (position, σ per axis) and a **load cell** at the mothership (the
  signed tension of the first link, N).

Real receivers' errors are correlated in time; white noise is the simplest honest model and the
one the L1 dead-band is designed for.  **GNSS glitches** (on request): at each reading, with
probability ``outlier_probability``, a GNSS position (the mothership's and the drogue's, each on
its own draw) jumps by ``outlier_size`` metres in a uniformly random direction.  The glitch draws
are made whatever the probability, so one seed gives the same noise with glitches and without.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import (
    ACCELERATION_NOISE,
    OUTLIER_SIZE,
    POSITION_NOISE,
    PROBABILITY,
    SEED,
    TENSION_NOISE,
    VELOCITY_NOISE,
    Flag,
    check_fields,
    checked,
)
from ..errors import ScenarioValueError
from ..model.forces import tension_magnitude
from ..model.mathns import NUMPY
from .plant import Plant, PlantState


@dataclass(frozen=True)
class SensorSettings:
    """The sensors fitted and their noise.

    Parameters
    ----------
    position_noise : float
        σ of a GNSS position per axis, m (mothership and drogue).
    velocity_noise : float
        σ of the mothership's GNSS velocity per axis, m/s.
    air_velocity_noise : float
        σ of the air-data velocity per axis, m/s.
    acceleration_noise : float
        σ of the accelerometer per axis, m/s².
    tension_noise : float
        σ of the load cell, N.
    drogue_gnss, load_cell : bool
        Whether the drogue carries a GNSS receiver and the mothership a load cell.
    outlier_probability : float
        Chance of a GNSS glitch per receiver and reading.
    outlier_size : float
        The glitch's jump, m.
    seed : int
        The noise generator's seed.
    """

    position_noise: float = checked(POSITION_NOISE, 0.5)
    velocity_noise: float = checked(VELOCITY_NOISE, 0.1)
    air_velocity_noise: float = checked(VELOCITY_NOISE, 0.3)
    acceleration_noise: float = checked(ACCELERATION_NOISE, 0.05)
    tension_noise: float = checked(TENSION_NOISE, 0.05)
    drogue_gnss: bool = checked(Flag(), True)
    load_cell: bool = checked(Flag(), True)
    outlier_probability: float = checked(PROBABILITY, 0.0)
    outlier_size: float = checked(OUTLIER_SIZE, 20.0)
    seed: int = checked(SEED, 0)

    def __post_init__(self):
        check_fields(self, error=ScenarioValueError)


@dataclass(frozen=True)
class Readings:
    """One control step's readings (NED, SI).

    Parameters
    ----------
    time : float
        s.
    mothership_position, mothership_velocity : numpy.ndarray (3,)
        GNSS: m, and inertial m/s.
    air_velocity : numpy.ndarray (3,)
        Air data: the mothership's velocity relative to the air, m/s.
    mothership_acceleration : numpy.ndarray (3,)
        Accelerometer: inertial, m/s².
    drogue_position : numpy.ndarray (3,) or None
        Drogue GNSS, m; None without one.
    tension : float or None
        Load cell at the mothership, N; None without one.
    glitched : tuple of str
        The receivers whose position jumped at this reading ("mothership", "drogue").
    """

    time: float
    mothership_position: np.ndarray
    mothership_velocity: np.ndarray
    air_velocity: np.ndarray
    mothership_acceleration: np.ndarray
    drogue_position: np.ndarray | None = None
    tension: float | None = None
    glitched: tuple = ()

    @property
    def airspeed(self) -> float:
        """‖v_m‖, m/s."""
        return float(np.linalg.norm(self.air_velocity))

    @property
    def wind_triangle(self) -> np.ndarray:
        """Ground velocity minus air velocity: the wind at the mothership as measured, m/s (3,)."""
        return self.mothership_velocity - self.air_velocity


class Sensors:
    """The sensors on ``plant``'s vehicles; :meth:`step` reads a state.

    Parameters
    ----------
    plant : Plant
        The true system (its wind gives the air data, its cable the load cell).
    settings : SensorSettings
    """

    def __init__(self, plant: Plant, settings: SensorSettings = SensorSettings()):
        if not isinstance(plant, Plant):
            raise ScenarioValueError("Sensors.plant", plant, "is not a Plant")
        if not isinstance(settings, SensorSettings):
            raise ScenarioValueError("Sensors.settings", settings, "is not a SensorSettings")
        self.plant, self.settings = plant, settings
        self.rng = np.random.default_rng(settings.seed)

    def _noisy(self, value, sigma: float) -> np.ndarray:
        return np.asarray(value, dtype=float) + sigma * self.rng.standard_normal(np.shape(value))

    def _gnss(self, position, name: str, glitched: list) -> np.ndarray:
        s = self.settings
        reading = self._noisy(position, s.position_noise)
        draw, direction = self.rng.random(), self.rng.standard_normal(3)  # drawn always: the same noise
        if draw < s.outlier_probability:                                    # with glitches or without
            reading = reading + s.outlier_size * direction / np.linalg.norm(direction)
            glitched.append(name)
        return reading

    def first_link_tension(self, state: PlantState) -> float:
        """The true signed tension of the plant's first link (what the load cell reads), N.

        Parameters
        ----------
        state : PlantState

        Returns
        -------
        float
        """
        cable = self.plant.system.cable
        length = float(np.linalg.norm(state.mothership_position - state.cable.positions[0]))
        return float(tension_magnitude(NUMPY, length, cable.link_length, cable.link_stiffness, self.plant.model))

    def step(self, state: PlantState) -> Readings:
        """Read ``state``: every fitted sensor, with its noise (and a glitch, if one is drawn).

        Parameters
        ----------
        state : PlantState

        Returns
        -------
        Readings
        """
        if not isinstance(state, PlantState):
            raise ScenarioValueError("Sensors.step.state", state, "is not a PlantState")
        s, glitched = self.settings, []
        position = self._gnss(state.mothership_position, "mothership", glitched)
        velocity = self._noisy(state.mothership_velocity, s.velocity_noise)
        air = self._noisy(self.plant.air_velocity(state), s.air_velocity_noise)
        acceleration = self._noisy(state.mothership_acceleration, s.acceleration_noise)
        drogue = self._gnss(state.cable.positions[-1], "drogue", glitched) if s.drogue_gnss else None
        tension = float(self._noisy(self.first_link_tension(state), s.tension_noise)) if s.load_cell else None
        return Readings(state.time, position, velocity, air, acceleration, drogue, tension, tuple(glitched))
