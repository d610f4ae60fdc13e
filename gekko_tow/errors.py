"""The exceptions of gekko_tow: one family, so ``except GekkoTowError`` catches everything the package raises.

User mistakes are ``ValueError`` subclasses (:class:`ScenarioError`, :class:`ModelError`), caught
before any work; failures of the numerics are ``RuntimeError`` subclasses (:class:`SolveError`,
:class:`SimulationError`).  The one exception outside the family is :class:`Terminated`, which
is an interrupt (a ``KeyboardInterrupt``), not an error.
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable


class GekkoTowError(Exception):
    """Base of every exception gekko_tow raises on purpose."""


class ScenarioError(GekkoTowError, ValueError):
    """Bad user input (a scenario, a problem or an argument), detected before any solve is attempted."""


class ModelError(GekkoTowError, ValueError):
    """Any problem with a system description.

    Parameters
    ----------
    detail : str
        What is wrong, without the file name.
    path : str, os.PathLike, Traversable or None
        The model file involved, if any; the message then starts with it.
    """

    def __init__(self, detail: str, path: str | os.PathLike | Traversable | None = None):
        self.detail = detail
        self.path = path
        super().__init__(detail if path is None else f"{shown_path(path)}: {detail}")

    def in_file(self, path: str | os.PathLike | Traversable) -> ModelError:
        """The same error, re-issued so that its message names the file it came from.

        Parameters
        ----------
        path : str, os.PathLike or Traversable
            The model file being loaded when the error arose.

        Returns
        -------
        ModelError
            An error of the same type naming ``path``.
        """
        return type(self)(self.detail, path)


class ModelFileError(ModelError):
    """The file cannot be read or parsed, or its sections and keys are not the expected ones."""


SHOWN_CHARACTERS = 60  # a value longer than this is cut in an error message, which stays one line


def shown_path(path: str | os.PathLike | Traversable) -> str:
    """A path as a message shows it: as it is, or as its repr if it has a character a terminal
    would not print (a message stays one printable line)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def statement(field: str, value: Any, problem: str, unit: str = "") -> str:
    """``field = value unit problem``, the value's repr cut to SHOWN_CHARACTERS and on one line."""
    shown = " ".join(repr(value).split())
    if len(shown) > SHOWN_CHARACTERS:
        shown = shown[:SHOWN_CHARACTERS - 1] + "…"
    return f"{field} = {shown} {unit} {problem}" if unit else f"{field} = {shown} {problem}"


class ResultFileError(ScenarioError):
    """A saved result (:meth:`TrajectoryResult.save`'s folder) cannot be loaded: missing, not of this
    format, cut, tampered with or inconsistent.  The message names the file and what is wrong."""


class ScenarioValueError(ScenarioError):
    """An argument (or scenario key) holds a value of the wrong type or outside its allowed range.

    ``field`` is the argument as the API names it (``ConstantGroundSpeedCircle.radius``); the
    message mentions other arguments as ``name = value``, so :meth:`renamed` can word it in a
    scenario file's keys instead.
    """

    def __init__(self, field: str, value: Any, problem: str, unit: str = ""):
        self.field, self.value, self.problem, self.unit = field, value, problem, unit
        super().__init__(statement(field, value, problem, unit))

    def renamed(self, keys: Mapping[str, str]) -> ScenarioValueError:
        """The same error with each argument ``name`` in ``keys`` called ``keys[name]``."""
        field = keys.get(self.field.rsplit(".", 1)[-1], self.field)
        problem = self.problem
        for name, key in keys.items():
            problem = re.sub(rf"(?<![\w.]){re.escape(name)}(?= = )", key, problem)
        return ScenarioValueError(field, self.value, problem, self.unit)


class ModelValueError(ModelError):
    """A field holds a value of the wrong type or outside its allowed range.

    The message is one line, ``field = value unit problem``, so the user sees the key, the value
    and what is allowed together.

    Parameters
    ----------
    field : str
        Dotted name of the field, e.g. ``cable.length``.
    value : Any
        The value found.
    problem : str
        What is allowed, e.g. ``"is out of range: must be > 0"``.
    unit : str
        Unit shown after the value (empty for none).
    path : str, os.PathLike, Traversable or None
        The model file involved, if any.
    """

    def __init__(self, field: str, value: Any, problem: str, unit: str = "",
                 path: str | os.PathLike | Traversable | None = None):
        self.field, self.value, self.problem, self.unit = field, value, problem, unit
        super().__init__(statement(field, value, problem, unit), path)

    def in_file(self, path: str | os.PathLike | Traversable) -> ModelValueError:
        """The same error, re-issued so that its message names the file it came from.

        Parameters
        ----------
        path : str, os.PathLike or Traversable
            The model file being loaded when the error arose.

        Returns
        -------
        ModelValueError
            The same field, value and problem, naming ``path``.
        """
        return ModelValueError(self.field, self.value, self.problem, self.unit, path)

    def renamed(self, field: str) -> ModelValueError:
        """The same error for a field known under another name (a Band inside ``[limits]``).

        Parameters
        ----------
        field : str
            The name the user wrote.

        Returns
        -------
        ModelValueError
            The same value and problem under ``field``.
        """
        return ModelValueError(field, self.value, self.problem, self.unit, self.path)


class SimulationError(GekkoTowError, RuntimeError):
    """The stiff integrator or an equilibrium solve did not deliver a state."""


class SolveError(GekkoTowError, RuntimeError):
    """GEKKO/APM/IPOPT did not deliver a solution; no partial result is returned.

    ``status`` is IPOPT's EXIT message (e.g. "Converged to a point of local
    infeasibility. Problem may be infeasible") or, when IPOPT never reported
    one, APM's ``@error`` reason or "time limit". ``log`` holds the captured
    APM/IPOPT output for diagnosis; it is kept out of ``str()`` because it
    runs to hundreds of lines.

    Parameters
    ----------
    status : str
        IPOPT's or APM's reason for stopping.
    iterations : int or None
        IPOPT iterations taken, if reported.
    run_folder : str
        GEKKO's run folder of the failed solve.
    folder_kept : bool
        Whether that folder was kept for inspection (otherwise it has been removed).
    objective : float or None
        The last objective reported, if any.
    log : str
        The captured APM/IPOPT output.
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


@dataclass(frozen=True)
class LimitViolation:
    """One limit a trajectory breaks: which, by how much, when, and where it was seen.

    ``excess`` is how far past the limit the quantity goes at its worst (in ``unit``), at
    ``time_s``; ``band_pct`` is that excess as a percentage of the band's width (CVs only).
    ``where`` is ``"nodes"`` (the optimiser's time points) or ``"replay"`` (the integrator's grid).

    Parameters
    ----------
    quantity : str
        What is limited, e.g. a CV's label or a joint's altitude.
    excess : float
        How far past the limit at the worst, in ``unit``.
    unit : str
        Unit of ``excess``.
    bound : str
        Which limit, e.g. ``"above its upper limit 20"``.
    time_s : float
        When the worst excess occurs, s.
    where : {"nodes", "replay"}
        Where it was seen.
    band_pct : float or None
        ``excess`` as a percentage of the band's width (CVs only).
    """

    quantity: str
    excess: float
    unit: str
    bound: str
    time_s: float
    where: str
    band_pct: float | None = None

    def __str__(self) -> str:
        share = "" if self.band_pct is None else f" ({self.band_pct:.1f} % of its width)"
        place = "at the nodes" if self.where == "nodes" else "in the replay"
        return f"{self.quantity} {self.excess:.4g} {self.unit} {self.bound}{share} at t = {self.time_s:.1f} s {place}"


class LimitsViolated(SolveError):
    """The solver converged, but the trajectory breaks its limits: it is *not* a solution.

    Raised by ``solve_trajectory`` when a CV leaves its band by more than
    ``BAND_TOLERANCE`` of the band's width (at the nodes or in the replay), the mothership or
    a cable joint goes below ground, or the replay drifts beyond ``DRIFT_LIMIT_M`` (both in
    :mod:`gekko_tow.simulation.replay`).  ``violations`` lists each broken limit at its worst;
    ``result`` is the ``TrajectoryResult`` for diagnosis — never use it as a solution.

    Parameters
    ----------
    result : TrajectoryResult
        The converged but limit-breaking trajectory, with its replay.
    violations : sequence of LimitViolation
        Every broken limit, each at its worst.
    """

    def __init__(self, result: Any, violations: tuple[LimitViolation, ...] | list[LimitViolation]):
        self.result = result
        self.violations = tuple(violations)
        report = result.report
        super().__init__("limits violated", result.iterations, report.run_folder or "",
                         report.run_folder is not None, report.objective)

    def _summary(self) -> str:
        return (f"limits violated: {'; '.join(map(str, self.violations))} (IPOPT converged in "
                f"{self.iterations} iterations, but this trajectory is not a solution)")

    def __reduce__(self):
        return (type(self), (self.result, self.violations))


class PoorLocalOptimum(SolveError):
    """IPOPT converged within the limits and the replay agreed, but to a local optimum clearly
    worse than a reference the solve had (:mod:`gekko_tow.optimisation.quality`): *not* a solution.

    ``result`` is that trajectory, for diagnosis only; ``reference`` names the better trajectory
    and ``reference_tracking`` its Φ_tracking, ``tracking`` the optimum's and ``allowed`` the most
    the gate accepts against that reference (all m²s).

    Parameters
    ----------
    result : TrajectoryResult
        The converged but poor trajectory.
    reference : str
        What it was compared with, e.g. ``"its initial guess (fly-in)"``.
    reference_tracking, tracking, allowed : float
        Φ_tracking of the reference and of the optimum, and the gate's limit, m²s.
    """

    def __init__(self, result: Any, reference: str, reference_tracking: float, tracking: float, allowed: float):
        self.result, self.reference = result, reference
        self.reference_tracking, self.tracking, self.allowed = reference_tracking, tracking, allowed
        report = result.report
        super().__init__("poor local optimum", result.iterations, report.run_folder or "",
                         report.run_folder is not None, report.objective)

    def _summary(self) -> str:
        return (f"poor local optimum: Φ_tracking {self.tracking:.6g} m²s, against {self.reference_tracking:.6g} m²s "
                f"of {self.reference} (at most {self.allowed:.6g} m²s allowed); IPOPT converged within the limits "
                f"in {self.iterations} iterations, but this trajectory is not a solution")

    def __reduce__(self):
        return (type(self), (self.result, self.reference, self.reference_tracking, self.tracking, self.allowed))


class NonPhysicalPlant(SimulationError):
    """The simulated plant left the physical range (a NaN, a link stretched past its limit, the
    integrator giving up) at ``time``; ``frame`` holds the flight up to the last sound sample.

    Parameters
    ----------
    time : float
        When the plant left the physical range, s.
    reason : str
        What went wrong.
    frame : pandas.DataFrame or None
        The flight up to the last sound sample.
    """

    def __init__(self, time: float, reason: str, frame: Any = None):
        self.time, self.reason, self.frame = time, reason, frame
        super().__init__(f"plant non-physical at t = {time:.2f} s: {reason}")

    def __reduce__(self):
        return (type(self), (self.time, self.reason, self.frame))


class SetpointCheckFailed(SimulationError):
    """Exported autopilot setpoints, read back and replayed, do not fly the drogue where the result
    does (:func:`gekko_tow.reporting.export.check_setpoints`); nothing was written.

    Parameters
    ----------
    check : SetpointCheck
        The replay's numbers.
    """

    def __init__(self, check: Any):
        self.check = check
        super().__init__(f"the exported setpoints, replayed, do not track (nothing was written): {check.describe()}")

    def __reduce__(self):
        return (type(self), (self.check,))


class WorkerDied(GekkoTowError, RuntimeError):
    """The worker process running a job died before it returned — killed, out of memory, crashed —
    on every attempt (:class:`~gekko_tow.reporting.jobs.JobEngine` runs a job whose worker dies once
    more); its job has no result, and the others go on."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised by gekko-tow's handler so that it unwinds exactly like Ctrl-C (children
    killed, run folders and staged output removed); ``gekko-tow`` then exits with 143."""
