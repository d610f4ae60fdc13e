"""Exceptions raised by gekko_tow: solver failures and invalid user input."""

from __future__ import annotations


class ScenarioError(ValueError):
    """Bad user input, detected before any solve is attempted."""


class SolveError(RuntimeError):
    """GEKKO/APM/IPOPT did not deliver a solution; no partial result is returned.

    ``status`` is IPOPT's EXIT message (e.g. "Converged to a point of local
    infeasibility. Problem may be infeasible") or, when IPOPT never reported
    one, APM's ``@error`` reason or "time limit". ``log`` holds the captured
    APM/IPOPT output for diagnosis; it is kept out of ``str()`` because it
    runs to hundreds of lines.
    """

    def __init__(self, status: str, iterations: int | None = None, run_folder: str = "",
                 folder_kept: bool = False, objective: float | None = None, log: str = ""):
        self.status = status
        self.iterations = iterations
        self.run_folder = run_folder
        self.folder_kept = folder_kept
        self.objective = objective
        self.log = log
        super().__init__(self._summary())

    def _summary(self) -> str:
        iterations = "unknown" if self.iterations is None else str(self.iterations)
        objective = "n/a" if self.objective is None else f"{self.objective:.10g}"
        folder = "kept" if self.folder_kept else "removed"
        return (f"solve failed: {self.status} (iterations: {iterations}, objective: {objective}, "
                f"run folder {folder}: {self.run_folder})")

    def __reduce__(self):
        # Rebuild from the fields so the error survives pickling back from a worker process.
        return (type(self), (self.status, self.iterations, self.run_folder, self.folder_kept,
                             self.objective, self.log))


class SolverTimeLimit(SolveError):
    """The solve was stopped by MAX_TIME; if GEKKO killed APM, its output (log, iterations) is lost."""
