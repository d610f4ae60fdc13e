"""The CasADi back end: GEKKO's transcription of the same problem, compiled, solved by IPOPT (MUMPS).

MUMPS' OpenMP threads fought over this project's two cores (measured slower, see
../shared notes): unless the user has chosen, the solver runs on one thread, and parallelism
comes from processes (``--jobs``, sweeps), as with GEKKO.
"""
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from .controller import Controller  # noqa: E402  (after the thread count is set)
from .estimator import Estimator  # noqa: E402
from .transcription import EXTENDS, solve_problem  # noqa: E402

__all__ = ["EXTENDS", "Controller", "Estimator", "solve_problem"]
