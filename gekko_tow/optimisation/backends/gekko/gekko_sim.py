"""The same cable–drogue model simulated by GEKKO (IMODE 7, local IPOPT).

This is the model the optimiser uses, run forward with the mothership's
acceleration fixed; comparing it with :func:`gekko_tow.simulate`
checks the GEKKO equations and their collocation against the integrator.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from ....checks import typed_arguments
from ....errors import ScenarioError
from ....model.forces import CableModel
from ....model.mothership import PiecewiseLinearAcceleration
from ....model.state import CableState
from ....model.system import TowSystem
from ....model.table import trajectory_frame
from ....simulation.equilibrium import quasi_static_cable
from ...report import SolveReport
from .builder import add_cable, add_mothership
from .runner import guarded_model, solve


@dataclass(frozen=True)
class GekkoSimulation:
    """A GEKKO simulation: the trajectory table, the cable's initial state and the solve's report.

    Attributes
    ----------
    frame : pandas.DataFrame
        The trajectory table on the mothership's time grid.
    initial : CableState
        The cable state the simulation started from.
    report : SolveReport
        Iterations, wall and solver time of the GEKKO solve.
    """

    frame: pd.DataFrame
    initial: CableState
    report: SolveReport

    def to_pandas(self) -> pd.DataFrame:
        """The trajectory table (the same object as ``frame``).

        Returns
        -------
        pandas.DataFrame
            ``frame``, for code that expects pandas' spelling.
        """
        return self.frame


@typed_arguments
def simulate_gekko(system: TowSystem, mothership: PiecewiseLinearAcceleration, *,
                   model: CableModel = CableModel(), initial: CableState | None = None,
                   nodes: int = 4, imode: int = 7, keep_folder: bool = False) -> GekkoSimulation:
    """Simulate on the mothership's own time grid with ``nodes`` collocation points per step.

    The acceleration is an MV with STATUS=0 and MV_TYPE=1, i.e. exactly the
    piecewise-linear input that ``mothership`` integrates in closed form.

    Parameters
    ----------
    system : TowSystem
        The towed system.
    mothership : PiecewiseLinearAcceleration
        The prescribed mothership; its time points are the simulation's grid.
    model : CableModel
        The cable modelling choices.
    initial : CableState, optional
        The cable at the first time point; by default quasi-static.
    nodes : int
        Collocation points per step, in [2, 6].
    imode : int
        GEKKO's simulation mode: 4 (simultaneous) or 7 (sequential).
    keep_folder : bool
        Keep GEKKO's run folder for inspection.

    Returns
    -------
    GekkoSimulation
        The trajectory table, the initial cable state and the solve report.
    """
    if imode not in (4, 7):
        raise ScenarioError(f"imode = {imode!r}: simulation modes are 4 (simultaneous) or 7 (sequential)")
    if not (isinstance(nodes, int) and 2 <= nodes <= 6):
        raise ScenarioError(f"nodes = {nodes!r}: must be an integer in [2, 6]")
    times = mothership.times
    wind = mothership.wind
    pm, vm = mothership.state(times)
    if initial is None:
        initial = quasi_static_cable(system, model, pm[:, 0], vm[:, 0], wind)
    # Kinematic guess: the initial cable shape carried along with the mothership.
    offsets = initial.positions - pm[:, 0]
    guess_pos = offsets[:, :, None] + pm[None]
    guess_vel = np.repeat(vm[None], system.cable.links, axis=0)
    guess_pos[:, :, 0] = initial.positions
    guess_vel[:, :, 0] = initial.velocities

    with guarded_model("tow_sim", keep_folder) as m:
        m.time = times - times[0]
        ms = add_mothership(m, wind, pm, vm - wind[:, None], mothership.accelerations.T)
        for a in ms.acceleration:
            a.STATUS = 0
        cable = add_cable(m, system, model, wind, ms.position, ms.inertial_velocity,
                          guess_pos, guess_vel)
        m.options.IMODE = imode
        m.options.NODES = nodes
        m.options.MV_TYPE = 1
        m.options.RTOL = m.options.OTOL = 1e-8  # tighter than APM's 1e-6: this is a reference run
        report = solve(m, keep_folder=keep_folder)
    value = lambda var: np.array(list(var.value), dtype=float)
    frame = trajectory_frame(
        system, model, wind, times,
        np.array([value(x) for x in ms.position]),
        np.array([value(v) for v in ms.air_velocity]) + wind[:, None],
        np.array([[value(x) for x in joint] for joint in cable.positions]),
        np.array([[value(v) for v in joint] for joint in cable.velocities]))
    return GekkoSimulation(frame, initial, report)
