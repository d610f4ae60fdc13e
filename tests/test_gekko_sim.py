"""GEKKO's collocated model against the stiff integrator on the same short scenario."""
import numpy as np
import pytest

from gekko_tow.errors import ScenarioError
from gekko_tow.model.forces import CableModel
from gekko_tow.model.mothership import LoiterCircle, PiecewiseLinearAcceleration
from gekko_tow.model.system import load_system
from gekko_tow.model.table import position_columns, tension_column
from gekko_tow.optimisation.backends.gekko.gekko_sim import simulate_gekko
from gekko_tow.simulation.integrator import simulate

MODEL = CableModel(slack="tension_only")  # APM cannot start the pushing spring from its guess


def _distance(a, b, body):
    cols = position_columns(body)
    return np.sqrt(((a[cols].to_numpy() - b[cols].to_numpy()) ** 2).sum(axis=1))


@pytest.mark.slow
def test_gekko_simulation_matches_integrator():
    """Entering a windy loiter for 12 s; 0.5 s steps, NODES=4.

    Tolerance 1 cm on the drogue: Lobatto collocation with 4 nodes is exact for
    cubics, so the mothership (piecewise-cubic) is exact and the cable — which
    here moves quasi-statically, its fast modes barely excited — is resolved to
    millimetres (measured 1.1 mm over 20 s); IPOPT's tolerance adds ~1e-5 m/step.
    """
    system = load_system("flight_test")
    loiter = LoiterCircle((0.0, 0.0), 100.0, 125.0, 14.0, np.array([0.5, -4.0, 0.0]))
    mothership = PiecewiseLinearAcceleration.sampled(loiter, np.arange(0.0, 12.001, 0.5))
    reference = simulate(system, mothership, 12.0, output_step=0.5, model=MODEL).frame
    run = simulate_gekko(system, mothership, nodes=4, model=MODEL)
    gekko = run.frame
    assert run.report.iterations > 0 and run.initial.positions.shape == (2, 3)
    assert _distance(reference, gekko, "mothership").max() < 5e-3
    assert _distance(reference, gekko, "drogue").max() < 1e-2
    for j in (1, 2):
        column = tension_column(j)
        assert np.abs(reference[column] - gekko[column]).max() < 5e-3
    # The cable really moved: the comparison is not of two resting states.
    assert _distance(reference.iloc[[0]], reference.iloc[[-1]], "drogue")[0] > 100


def test_gekko_simulation_rejects_bad_settings():
    system = load_system("flight_test")
    mothership = PiecewiseLinearAcceleration(np.array([0.0, 1.0]), np.zeros((2, 3)),
                                             np.zeros(3), np.array([14.0, 0, 0]), np.zeros(3))
    with pytest.raises(ScenarioError, match="imode"):
        simulate_gekko(system, mothership, imode=6)
    with pytest.raises(ScenarioError, match="nodes"):
        simulate_gekko(system, mothership, nodes=1)
