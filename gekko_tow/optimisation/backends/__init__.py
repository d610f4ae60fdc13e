"""The optimisation back ends, each in a room of its own, chosen by name.

A back end is a subpackage with ``solve_problem(problem, tuning, guess, *, keep_folder, extend,
timers) -> Solution`` and a receding-horizon ``Controller``.  ``gekko`` (APM, the reference and
the paper's formulation) and ``casadi`` (the same transcription compiled by CasADi, for speed).
Only these subpackages import GEKKO or CasADi; they are loaded on first use.
"""
from __future__ import annotations

import importlib
from types import ModuleType

BACKENDS = ("gekko", "casadi")


def backend(name: str) -> ModuleType:
    """The back end called ``name`` (one of :data:`BACKENDS`), imported on first use."""
    if name not in BACKENDS:
        raise ValueError(f"unknown back end {name!r}: one of {', '.join(BACKENDS)}")
    return importlib.import_module(f".{name}", __name__)
