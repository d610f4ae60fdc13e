"""What GEKKO's native CV_TYPE=1 dead band actually sums, pinned by hand-solvable problems.

Model: x' = u with implicit Euler (NODES=2), so x_k = x_{k-1} + dt_k * u_k; u is a bounded MV
with DCOST=0; x itself is the CV with band [SPLO, SPHI].  With TR_INIT=0 the band applies
unchanged from t=0 (the default TAU=60 then plays no part).  The objective is
sum over nodes k >= 1 of WSPHI*max(0, x_k - SPHI) + WSPLO*max(0, SPLO - x_k):
the initial node is excluded and nothing is weighted by the step length.
"""

import glob
import itertools
import os
import tempfile

import numpy as np
import pytest

from gekko_tow.optimisation.backends.gekko.runner import new_model, solve

WSPHI, WSPLO = 3.0, 7.0
_names = itertools.count()


def solve_band(times, x0, u_max, splo, sphi):
    """Optimise u in [-u_max, u_max] to keep x in [splo, sphi]; return (objective, x)."""
    name = f"db_{os.getpid()}_{next(_names)}"
    m = new_model(name)
    m.time = np.asarray(times, dtype=float)
    m.options.IMODE = 6
    m.options.NODES = 2
    m.options.CV_TYPE = 1
    u = m.MV(0, lb=-u_max, ub=u_max)
    u.STATUS = 1
    u.DCOST = 0
    x = m.CV(x0)
    x.STATUS = 1
    x.SPLO, x.SPHI = splo, sphi
    x.WSPLO, x.WSPHI = WSPLO, WSPHI
    x.TR_INIT = 0
    m.Equation(x.dt() == u)
    report = solve(m)
    assert glob.glob(os.path.join(tempfile.gettempdir(), f"*{name}")) == []
    return report.objective, np.array(x.value.value, dtype=float)


def test_band_reachable_costs_nothing():
    objective, x = solve_band(range(5), x0=1.5, u_max=1.0, splo=1.0, sphi=2.0)
    assert abs(objective) < 1e-5
    assert np.all((x[1:] > 1.0 - 1e-6) & (x[1:] < 2.0 + 1e-6))


def test_initial_node_is_not_penalised():
    # x(0) = 4 is 2 above the band, but x_1 can already be back at 2: zero cost.
    objective, x = solve_band(range(5), x0=4.0, u_max=3.0, splo=1.0, sphi=2.0)
    assert abs(objective) < 1e-5
    assert x[0] == pytest.approx(4.0)


def test_high_side_excess_weighted_by_wsphi():
    # Fastest descent from 4 at 0.5 per step: x = 3.5, 3.0, 2.5, 2.0; excess over 2.5 is 1.0 + 0.5.
    objective, x = solve_band(range(5), x0=4.0, u_max=0.5, splo=-10.0, sphi=2.5)
    assert objective == pytest.approx(WSPHI * 1.5, rel=1e-5)
    assert x[1:3] == pytest.approx([3.5, 3.0], abs=1e-5)


def test_low_side_excess_weighted_by_wsplo():
    objective, x = solve_band(range(5), x0=-4.0, u_max=0.5, splo=-2.5, sphi=10.0)
    assert objective == pytest.approx(WSPLO * 1.5, rel=1e-5)
    assert x[1:3] == pytest.approx([-3.5, -3.0], abs=1e-5)


def test_excess_is_not_weighted_by_step_length():
    # Steps of 1 s and 2 s: x = 3.5, 2.5; excess over 2 is 1.5 + 0.5 = 2 (dt-weighted: 2.5).
    objective, x = solve_band([0.0, 1.0, 3.0], x0=4.0, u_max=0.5, splo=-10.0, sphi=2.0)
    assert objective == pytest.approx(WSPHI * 2.0, rel=1e-5)
    assert x[1:] == pytest.approx([3.5, 2.5], abs=1e-5)
