"""The same cable–drogue model simulated by GEKKO (IMODE 7, local IPOPT).

This is the model the optimiser uses, run forward with the mothership's
acceleration fixed; comparing it with :func:`gekko_tow.simulate`
checks the GEKKO equations and their collocation against the integrator.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..errors import ScenarioError
from ..model.forces import CableModel
from ..model.mothership import PiecewiseLinearAcceleration
from ..model.state import CableState
from ..model.system import TowSystem
from ..model.table import trajectory_frame
from ..simulation.equilibrium import quasi_static_cable
from .builder import add_cable, add_mothership
from .runner import guarded_model, solve


def simulate_gekko(system: TowSystem, mothership: PiecewiseLinearAcceleration, *,
                   model: CableModel = CableModel(), initial: CableState | None = None,
                   nodes: int = 4, imode: int = 7, keep_folder: bool = False) -> pd.DataFrame:
    """Simulate on the mothership's own time grid with ``nodes`` collocation points per step.

    The acceleration is an MV with STATUS=0 and MV_TYPE=1, i.e. exactly the
    piecewise-linear input that ``mothership`` integrates in closed form.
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
    frame.attrs.update(wall_time_s=report.wall_time_s, iterations=report.iterations,
                       initial=initial)
    return frame
