"""Run GEKKO (local APM/IPOPT) solves that either return a verified solution or raise SolveError.

GEKKO 1.3.3 reports failures inconsistently: with ``debug=1`` an APM ``@error`` becomes a
bare ``Exception`` and a MAX_TIME overrun becomes ``Exception('Time Limit Exceeded: …')``;
with ``debug=0`` the last iterate is loaded silently and only APPSTATUS tells.  It also
leaves a run folder in the temp directory per model and discards the solver output unless
it prints it.  ``solve`` turns all of that into one contract.

GEKKO starts ``apm`` with ``subprocess.Popen`` and waits in ``communicate()``; an interrupt
(Ctrl-C, or SIGTERM turned into :class:`~gekko_tow.errors.Terminated`) there would leave
``apm`` running in a folder that is about to be removed, and killing Python outright would
orphan it.  So GEKKO's module is given :class:`ApmProcess` as its ``Popen`` (for every local
GEKKO solve in this process): ``apm`` runs in its own session, so a terminal's Ctrl-C reaches
only Python, which decides; it is killed as soon as the wait for it is interrupted; and on
Linux it is killed by the kernel when the Python thread that started it dies, even by SIGKILL
(``prctl(PR_SET_PDEATHSIG, SIGKILL)`` in the child before ``exec``).
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import io
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import types
from typing import Iterator

from gekko import GEKKO

from ....errors import SolveError, SolverTimeLimit
from ...report import SolveReport

_ITERATIONS = re.compile(r"^Number of Iterations\.*:\s*(\d+)", re.MULTILINE)
_EXIT = re.compile(r"^EXIT:\s*(.*?)\.?\s*$", re.MULTILINE)
# APM's summary line (" Objective      :   4.73"); IPOPT's own line uses dots, not spaces.
_APM_OBJECTIVE = re.compile(r"^\s*Objective\s+:\s*(\S+)", re.MULTILINE)
_IPOPT_SUCCESS = ("Optimal Solution Found", "Solved To Acceptable Level")
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
_prctl = ctypes.CDLL(None, use_errno=True).prctl if sys.platform.startswith("linux") else None


def _die_with(parent: int):
    """``preexec_fn`` for a child that must not outlive ``parent`` (runs between fork and exec)."""
    def preexec() -> None:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the request took effect
            os._exit(1)
    return preexec


class ApmProcess(subprocess.Popen):
    """The ``apm`` child: own session, killed with its parent, killed when its wait is interrupted."""

    def __init__(self, *args, **kwargs):
        kwargs["start_new_session"] = True
        if _prctl is not None:
            kwargs["preexec_fn"] = _die_with(os.getpid())
        super().__init__(*args, **kwargs)

    def communicate(self, *args, **kwargs):
        try:
            out = super().communicate(*args, **kwargs)
        except BaseException as exc:
            if not isinstance(exc, subprocess.TimeoutExpired):  # GEKKO kills on MAX_TIME itself
                self.kill()
                self.wait()
            raise
        _last_apm.returncode = self.returncode
        return out


_last_apm = threading.local()  # returncode: how this thread's last apm ended (negative: by that signal)


# GEKKO calls ``subprocess.Popen``, ``PIPE``, ``TimeoutExpired``, ``call`` through its module's
# ``subprocess`` name: give it the same module with Popen replaced.
importlib.import_module("gekko.gekko").subprocess = types.SimpleNamespace(**{**vars(subprocess),
                                                                            "Popen": ApmProcess})


def new_model(name: str) -> GEKKO:
    """A local GEKKO model whose run folder is private to this solve.

    GEKKO creates the folder with ``tempfile.mkdtemp(suffix=name)``, which is unique across
    threads and processes by itself, so the name only needs to be valid for APM (it names
    the files inside the folder) and recognisable when a folder is kept for debugging.
    """
    safe = re.sub(r"[^a-z0-9_]", "_", name.lower()) or "model"
    return GEKKO(remote=False, name=safe)


@contextlib.contextmanager
def guarded_model(name: str, keep_folder: bool = False) -> Iterator[GEKKO]:
    """A :func:`new_model` whose run folder goes if anything fails before, between or after
    its solves (a bad guess, Ctrl-C during a kept presolve), unless the caller keeps it.

    GEKKO creates the folder when the model is constructed, so a model that is never
    solved would otherwise leave it behind.
    """
    m = new_model(name)
    try:
        yield m
    except BaseException:
        if not keep_folder:
            shutil.rmtree(m._path, ignore_errors=True)
        raise


def solve(m: GEKKO, *, keep_folder: bool = False, max_time: float | None = None,
          max_iter: int | None = None) -> SolveReport:
    """Solve ``m`` and verify success, or raise SolveError; never return a partial result.

    We run with ``debug=1`` rather than ``debug=0``: on failure GEKKO then raises before
    loading anything, so the model's ``.value`` arrays are never overwritten by a failed
    iterate, and the time-limit path (only taken with ``debug<=1``) kills APM for us.  Only
    GEKKO's solver-failure exceptions (``@error…``, ``Time Limit Exceeded…``) become
    SolveError; other exceptions are bugs in the model (e.g. mismatched array lengths) and
    propagate unchanged.  A success is double-checked against APPSTATUS and IPOPT's EXIT line.

    ``disp=True`` is the only way to obtain the APM/IPOPT output: GEKKO print()s it after the
    process ends.  It is captured per thread (see ``_captured_stdout``), parsed, and attached
    to SolveError as ``log``.

    The run folder is removed after success and failure unless ``keep_folder``.  It also
    holds APM's warm-start files (``*.t0``), so keep it on every solve but the last when a
    model is solved repeatedly; a model whose folder is gone cannot be solved again.
    """
    folder = m._path
    if not os.path.isdir(folder):
        raise ValueError(f"run folder {folder} was removed by an earlier solve(); "
                         "pass keep_folder=True to solve a model more than once")
    if max_time is not None:
        m.options.MAX_TIME = max_time
    if max_iter is not None:
        m.options.MAX_ITER = max_iter
    log = io.StringIO()
    _last_apm.returncode = None
    try:
        start = time.perf_counter()
        try:
            with _captured_stdout(log):
                m.solve(disp=True, debug=1)
        except Exception as exc:
            message = str(exc)
            if message.startswith(("@error", "Time Limit Exceeded")):
                raise _failure(message, log.getvalue(), folder, keep_folder, m.options.MAX_TIME) from exc
            _check_not_killed(log.getvalue(), folder, keep_folder)
            raise
        wall_time = time.perf_counter() - start
        text = log.getvalue()
        _check_not_killed(text, folder, keep_folder)  # GEKKO may have read an earlier solve's files
        exits = _EXIT.findall(text)
        if m.options.APPSTATUS != 1 or (exits and exits[-1] not in _IPOPT_SUCCESS):
            raise _failure(f"APPSTATUS={m.options.APPSTATUS}", text, folder, keep_folder, m.options.MAX_TIME)
        iterations = _iterations(text)
        return SolveReport(
            # APOPT prints no IPOPT summary but does fill ITERATIONS (which IPOPT leaves at 0).
            iterations=m.options.ITERATIONS if iterations is None else iterations,
            wall_time_s=wall_time,
            solver_time_s=float(m.options.SOLVETIME),
            objective=float(m.options.OBJFCNVAL),
            status=exits[-1] if exits else "Successful solution",
            run_folder=folder if keep_folder else None,
            log=text,
        )
    finally:
        if not keep_folder:
            shutil.rmtree(folder, ignore_errors=True)


def _failure(message: str, log: str, folder: str, keep_folder: bool, max_time: float) -> SolveError:
    """Build the SolveError for a failed solve from GEKKO's message and the captured log
    (``max_time``: the MAX_TIME it ran under, named by a time limit whichever side stopped it)."""
    iterations = _iterations(log)
    objective = _objective(_APM_OBJECTIVE.findall(log))
    common = dict(iterations=iterations, run_folder=folder, folder_kept=keep_folder,
                  objective=objective, log=log)
    if message.startswith("Time Limit Exceeded"):
        # GEKKO killed APM at MAX_TIME and discarded its output, so the log is empty.
        return SolverTimeLimit(f"time limit ({message.split(':')[-1].strip()} s)", **common)
    if message.startswith("@error: Max Time"):
        # APM's own MAX_TIME check, in case it fires before GEKKO's subprocess timeout.
        return SolverTimeLimit(f"time limit ({max_time:g} s, stopped by APM)", **common)
    exits = _EXIT.findall(log)
    # APM's reason: a heading and usually one explanatory line, e.g. "Equation Definition:
    # Equation without an equality (=) or inequality (>,<)"; later lines echo model text.
    lines = [line.strip() for line in message.removeprefix("@error:").splitlines() if line.strip()]
    reason = ": ".join(lines[:2])
    return SolveError(exits[-1] if exits else reason, **common)


def _check_not_killed(log: str, folder: str, keep_folder: bool) -> None:
    """A SolveError if this thread's apm was ended by a signal (``kill -9``, the out-of-memory
    killer): GEKKO then fails on missing files, or loads what an earlier solve left in the folder."""
    code = getattr(_last_apm, "returncode", None)
    if code is not None and code < 0:
        raise SolveError(f"apm was killed by {signal.Signals(-code).name}", iterations=_iterations(log),
                         run_folder=folder, folder_kept=keep_folder, log=log)


def _objective(printed: list[str]) -> float | None:
    """APM's last printed objective; None if absent, NaN or unreadable (e.g. Fortran '****')."""
    try:
        value = float(printed[-1])
    except (IndexError, ValueError):
        return None
    return None if math.isnan(value) else value


def _iterations(log: str) -> int | None:
    """Total IPOPT iterations: IMODE=7 and COLDSTART=2 run IPOPT several times per solve."""
    counts = _ITERATIONS.findall(log)
    return sum(int(c) for c in counts) if counts else None


class _ThreadRoutedStdout:
    """Sends writes from threads that are capturing to their own buffer, others to ``stream``.

    ``contextlib.redirect_stdout`` swaps the process-wide ``sys.stdout``; two overlapping
    solves in different threads would capture each other's output and could restore the
    wrong stream on exit.  Routing by thread keeps concurrent logs separate.
    """

    def __init__(self, stream):
        self.stream = stream

    def write(self, text: str) -> int:
        target = getattr(_capture_target, "buffer", None)
        return (self.stream if target is None else target).write(text)

    def flush(self) -> None:
        self.stream.flush()

    def __getattr__(self, name: str):
        return getattr(self.stream, name)


_capture_target = threading.local()
_capture_lock = threading.Lock()
_capture_users = 0
_router: _ThreadRoutedStdout | None = None


@contextlib.contextmanager
def _captured_stdout(buffer: io.StringIO) -> Iterator[None]:
    """Capture this thread's ``print`` output into ``buffer``; install the router while in use."""
    global _capture_users, _router
    with _capture_lock:
        if _capture_users == 0:
            _router = _ThreadRoutedStdout(sys.stdout)
            sys.stdout = _router
        _capture_users += 1
    _capture_target.buffer = buffer
    try:
        yield
    finally:
        _capture_target.buffer = None
        with _capture_lock:
            _capture_users -= 1
            if _capture_users == 0 and sys.stdout is _router:
                sys.stdout = _router.stream
