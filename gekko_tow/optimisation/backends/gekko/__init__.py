"""The GEKKO back end: APM's IPOPT on the model GEKKO builds (the reference)."""
from .controller import Controller
from .estimator import Estimator
from .transcription import solve_problem

EXTENDS = True  # the extend= hook adds GEKKO objects to the model

__all__ = ["EXTENDS", "Controller", "Estimator", "solve_problem"]
