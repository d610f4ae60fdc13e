"""Cable and drogue aerodynamics (eqs. 2-10) against values computed by hand."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gekko_tow.model.forces import (
    FRICTION_MACH_LIMIT,
    CableModel,
    drogue_aerodynamics,
    friction_length,
    link_aerodynamics,
    link_tension,
    normal_coefficient,
)
from gekko_tow.model.mathns import NUMPY, smooth_norm

RHO, D, A = 1.225, 0.46e-3, 340.3


def hand_link_force(alpha, length, speed, lift_up=True):
    """Drag (along -v) and lift magnitude straight from eqs. 3-6, 9-10 (C_f: M_p < 0.4)."""
    mp, mn = speed * abs(math.cos(alpha)) / A, speed * math.sin(alpha) / A
    assert mp < 0.4
    cf = 0.038 - 0.0425 * mp
    cn = 1.17 + mn / 40 - mn ** 2 / 4 + 5 * mn ** 3 / 8
    q = 0.5 * RHO * length * D * speed ** 2
    return q * (cf + cn * math.sin(alpha) ** 3), q * cn * math.sin(alpha) ** 2 * math.cos(alpha)


def aero(l, v, lift="crossflow"):
    length = smooth_norm(NUMPY, l, 1e-6)
    return np.array(link_aerodynamics(NUMPY, l, length, v, RHO, D, A, CableModel(lift=lift)))


@pytest.mark.parametrize("alpha_deg", [90.0, 45.0, 30.0, 0.0])
@pytest.mark.parametrize("speed", [14.0, 130.0])
def test_link_force_matches_hand_values(alpha_deg, speed):
    # Flow along +North; link from the lower joint up and forward at alpha.
    alpha, length = math.radians(alpha_deg), 42.5
    l = (length * math.cos(alpha), 0.0, -length * math.sin(alpha))
    v = (speed, 0.0, 0.0)
    drag, lift = hand_link_force(alpha, length, speed)
    force = aero(l, v)
    # Drag along -v, cross-flow lift upwards (-Down).
    assert force == pytest.approx([-drag, 0.0, -lift], rel=1e-7, abs=1e-12)


def test_printed_lift_points_down():
    l, v = (30.0, 0.0, -30.0), (14.0, 0.0, 0.0)
    up, down = aero(l, v, "crossflow"), aero(l, v, "printed")
    assert up[2] < 0 < down[2]
    assert up[0] == pytest.approx(down[0])


def test_friction_is_eq5_low_mach_branch():
    assert FRICTION_MACH_LIMIT == 0.4
    for mach in (0.0, 0.05, 0.2, 0.38):
        for length in (1.0, 42.5):
            assert friction_length(mach * length, length) / length == pytest.approx(
                0.038 - 0.0425 * mach, abs=1e-12)


def test_normal_coefficient():
    assert normal_coefficient(0.0) == pytest.approx(1.17)
    assert normal_coefficient(0.4) == pytest.approx(1.17 + 0.01 - 0.04 + 0.04)


def test_drogue_forces_by_hand():
    rho, cl, cd, s = 1.225, 0.01, 0.42, 0.055
    speed = 12.0
    force = np.array(drogue_aerodynamics(NUMPY, (0.0, speed, 0.0), rho, cl, cd, s))
    q = 0.5 * rho * s * speed ** 2
    assert force == pytest.approx([0.0, -q * cd, -q * cl], rel=1e-7)
    # Climbing at 30°: lift stays perpendicular to the flow, in the vertical plane.
    v = (speed * math.cos(0.5), 0.0, -speed * math.sin(0.5))
    force = np.array(drogue_aerodynamics(NUMPY, v, rho, cl, cd, s))
    lift = force + q * cd * np.array(v) / speed
    assert np.linalg.norm(lift) == pytest.approx(q * cl, rel=1e-6)
    assert abs(lift @ np.array(v)) < 1e-6 * np.linalg.norm(lift) * speed  # speed guard only


def test_tension_linear_and_tension_only():
    l = (0.0, 0.0, -10.1)
    stretch = link_tension(NUMPY, l, 10.1, 10.0, 50.0, CableModel())
    assert stretch == pytest.approx((0.0, 0.0, -50.0 * 0.1))
    slack = (0.0, 0.0, -9.0)
    pushing = link_tension(NUMPY, slack, 9.0, 10.0, 50.0, CableModel(slack="linear"))
    limp = link_tension(NUMPY, slack, 9.0, 10.0, 50.0, CableModel(slack="tension_only"))
    assert pushing[2] == pytest.approx(50.0)
    assert 0 >= limp[2] > -1e-3 * 50.0 * 10.0


def test_cable_model_rejects_unknown_options():
    with pytest.raises(ValueError, match="lift"):
        CableModel(lift="down")
    with pytest.raises(ValueError, match="slack"):
        CableModel(slack="rope")


vectors = st.tuples(*[st.floats(-50, 50, allow_nan=False)] * 3)


@settings(max_examples=200, deadline=None)
@given(l=vectors, v=vectors)
def test_link_force_properties(l, v):
    """Finite everywhere; drag never pushes along the flow; lift ⟂ flow; orientation-free."""
    force = aero(l, v)
    assert np.all(np.isfinite(force))
    assert force @ np.array(v) <= 1e-9
    flipped = aero(tuple(-x for x in l), v)
    assert force == pytest.approx(flipped, abs=1e-9)
    lift = aero(l, v) - aero(l, v, "printed")  # twice the lift vector
    assert abs(lift @ np.array(v)) <= 1e-6 * (1 + np.linalg.norm(lift) * np.linalg.norm(v))


def test_degenerate_states_stay_finite():
    for l, v in [((0, 0, 0), (14, 0, 0)), ((10, 0, 0), (0, 0, 0)), ((10, 0, 0), (14, 0, 0)),
                 ((0, 0, 0), (0, 0, 0))]:
        assert np.all(np.isfinite(aero(l, v)))
    assert np.all(np.isfinite(drogue_aerodynamics(NUMPY, (0.0, 0.0, 5.0), RHO, 0.01, 0.42, 0.055)))
    assert np.all(np.isfinite(drogue_aerodynamics(NUMPY, (0.0, 0.0, 0.0), RHO, 0.01, 0.42, 0.055)))
