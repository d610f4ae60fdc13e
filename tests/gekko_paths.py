"""A desired path's position as APM evaluates it, for the path tests (test_paths, test_fitted_paths)."""
import numpy as np

from gekko_tow.model.paths import sample
from gekko_tow.optimisation.backends.gekko.mathns import GekkoMath


def gekko_miss(path, times: np.ndarray, name: str) -> float:
    """Largest |APM - numpy| of ``path``'s position over ``times`` (s), m, past the first point.

    APM integrates the clock ṫ = 1 (IMODE 4, 3 nodes) and evaluates ``position`` on it; numpy is
    evaluated at APM's own clock values, since its ṫ = 1 holds only to the solver's tolerance.
    The first point is APM's initial guess, so it is left out.
    """
    from gekko_tow.optimisation.backends.gekko.runner import new_model, solve

    m = new_model(name)
    m.time = times
    clock = m.Var(value=times)
    m.Equation(clock.dt() == 1)
    coordinates = [m.Var() for _ in range(3)]
    for x, p in zip(coordinates, path.position(GekkoMath(m), clock)):
        m.Equation(x == p)
    m.options.IMODE, m.options.NODES = 4, 3
    solve(m)
    got = np.array([list(x.value) for x in coordinates], dtype=float)
    expected = sample(path, np.array(list(clock.value), dtype=float))
    return float(np.abs(got - expected)[:, 1:].max())
