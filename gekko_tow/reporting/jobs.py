"""The one job engine: independent jobs (a study's cases, a sweep's cases, the studies' flights) on dask.distributed.

Jobs run on a local cluster of single-threaded worker processes (every solve is single-threaded,
and GEKKO's ``apm`` is a subprocess of its worker) or on an existing dask scheduler.  What the
engine promises wherever a job runs:

* a worker's GEKKO run folders go into the worker's own folder, below the engine's scratch
  folder: what a job leaves there is removed after it, and the scratch folder (with any folder
  the engine had to create for it) when the engine closes, so even a killed worker leaves nothing;
* a job whose worker process dies (killed, out of memory, crashed) runs once more, on a fresh
  worker, since the death may not have been the job's doing; if that worker dies too,
  :meth:`Job.result` raises :class:`~gekko_tow.errors.WorkerDied` — a typed failure, not a hang;
* a local cluster whose workers are all gone and not restarted (a restart failed) for
  :data:`NO_WORKER_GRACE_S` fails the jobs still waiting with :class:`~gekko_tow.errors.WorkerDied`
  instead of waiting for a worker that will not come;
* Ctrl-C, which a terminal sends to the whole process group, is the driver's: local workers
  ignore it once started, and one that arrives while the cluster starts is acted on once it has.  When the
  engine closes on an interrupt (Ctrl-C, SIGTERM as
  :class:`~gekko_tow.errors.Terminated`) or an error, the queued jobs are dropped and a local
  worker still running a job exits at once, its ``apm`` with it (``PR_SET_PDEATHSIG``), instead
  of solving on.

dask is imported only when an engine starts: ``import gekko_tow`` stays light.
"""
from __future__ import annotations

import contextlib
import contextvars
import logging
import os
import shutil
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

from ..checks import CONNECT_TIMEOUT, JOBS, FilePath, OrNone
from ..errors import ScenarioValueError, WorkerDied

WORKER_RETRIES = 1           # runs more of a job whose worker died (dask's allowed-failures)
NO_WORKER_GRACE_S = 300.0    # s a local cluster may have no worker while jobs wait, before they fail
WORKER_START_TIMEOUT = "120s"  # a (re)started worker's connection to the scheduler: a loaded machine is slow
POLL_S = 0.05                # s between looks for a finished job
WORKER_CHECK_S = 2.0         # s between asking the scheduler whether the cluster still has a worker
CONNECT_TIMEOUT_S = 5.0      # s: default wait for an existing scheduler (a closed port answers at once)
# What a local cluster of one-job-at-a-time workers does not need: dask's profiler, its event
# loops' 20 ms watchdog tick, its 0.5 s system monitor, work stealing (nothing queues at a worker).
# Measured with two workers asleep for 20 s (this VM): the cluster took 2.3-3.1 s of CPU with
# dask's defaults, 0.4 s without these: 11-15 % of a core that the solvers got back.
QUIET_CLUSTER = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s", "distributed.worker.memory.monitor-interval": "5s",
                 "distributed.scheduler.work-stealing": False}
# How a local worker process starts.  On Linux a fork of the driver, which has gekko_tow, GEKKO and
# dask imported already: two workers answered in 0.68 s for 0.73 s of CPU, against 2.54 s and
# 5.12 s when each spawned a fresh interpreter that imported them again (benchmarks/engine_start.py,
# the 2-core VM); a sweep's results are the same to the last bit.  The fork copies the driver's
# signal handlers and mask, which :func:`dask_setup` resets.  Elsewhere (macOS forks badly,
# Windows cannot) dask's default, spawn.
START_METHOD = "fork" if sys.platform.startswith("linux") else "spawn"
_busy = 0                    # in a worker process: jobs running now
_ENGINE: contextvars.ContextVar[JobEngine | None] = contextvars.ContextVar("gekko_tow_engine", default=None)


def default_workers() -> int:
    """One worker per core this process may run on (its CPU affinity where the system has one), in [1, 64].

    Returns
    -------
    int
    """
    count = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(JOBS.low, min(JOBS.high, count))


class Job:
    """A submitted job: its caller's ``tag`` and, once it has finished, its :meth:`result`.

    Parameters
    ----------
    tag : object
        Whatever the caller submitted it with (e.g. its case), to tell which job finished.
    """

    def __init__(self, tag: Any):
        self.tag, self._value, self._error = tag, None, None

    def result(self) -> Any:
        """What the job's function returned, or the exception it raised.

        Returns
        -------
        object

        Raises
        ------
        WorkerDied
            If the worker process running it died on every attempt.
        """
        from distributed import KilledWorker

        if isinstance(self._error, KilledWorker):
            raise WorkerDied(f"the worker process running this job died {WORKER_RETRIES + 1} times (killed, out "
                             f"of memory or crashed); it has no result") from None
        if self._error is not None:
            raise self._error
        return self._value


class Batch:
    """Jobs submitted together and taken back as they finish (:meth:`JobEngine.batch`).

    Iterating yields each :class:`Job` as it finishes, jobs submitted meanwhile included, until
    none is left.  A result is fetched from its worker as soon as its job finishes, and the
    worker forgets it: a worker that dies later costs no finished job.
    """

    def __init__(self, engine: JobEngine):
        from distributed import as_completed

        self._engine, self._jobs = engine, {}
        self._finished = as_completed(with_results=True, raise_errors=False)

    def submit(self, function: Callable, *args, tag: Any = None) -> Job:
        """Run ``function(*args)`` on a worker (both picklable; ``function`` importable there).

        Parameters
        ----------
        function : callable
        *args
            Its arguments.
        tag : object
            Kept on the :class:`Job` (default: None).

        Returns
        -------
        Job
        """
        future = self._engine.client.submit(_run, function, *args, pure=False)
        job = Job(tag)
        self._jobs[future.key] = job, future
        self._finished.add(future)
        return job

    def __iter__(self) -> Iterator[Job]:
        workerless, checked = None, time.monotonic()  # workerless: when the cluster was first seen without one
        while not self._finished.is_empty():
            if not self._finished.has_ready():
                if time.monotonic() - checked > WORKER_CHECK_S:
                    workerless, checked = self._engine.workerless_since(workerless), time.monotonic()
                    if workerless is not None and checked - workerless > NO_WORKER_GRACE_S:
                        yield from self._abandoned()
                        return
                time.sleep(POLL_S)
                continue
            future, value = next(self._finished)
            job, _ = self._jobs.pop(future.key)
            if future.status == "error":
                job._error = value[1].with_traceback(value[2])  # (type, exception, traceback)
            elif future.status == "cancelled":
                job._error = value
            else:
                job._value = value
            future.release()
            yield job

    def _abandoned(self) -> Iterator[Job]:
        """Every job still waiting, failed: the local cluster has had no worker for too long."""
        waiting = list(self._jobs.values())
        self.cancel()
        for job, _ in waiting:
            job._error = WorkerDied(f"no worker was left to run this job: the local cluster's workers died and "
                                    f"were not restarted within {NO_WORKER_GRACE_S:g} s; it has no result")
            yield job

    def cancel(self) -> None:
        """Drop the jobs not finished yet (a running one ends with its worker only when the engine closes)."""
        futures = [future for _, future in self._jobs.values()]
        self._jobs.clear()
        if futures:
            self._engine.client.cancel(futures)


class JobEngine:
    """A local dask cluster of single-threaded worker processes, or an existing scheduler, for independent jobs.

    Use it as a context manager; it starts on the first :meth:`batch` (or :meth:`start`), and
    closing it — at the end of the ``with`` block, whatever ended it — stops the workers and
    removes its scratch folder.  See the module's docstring for what it promises.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster, in [1, 64] (default: :func:`default_workers`).
    scheduler : str, optional
        Address of an existing dask scheduler (``tcp://host:8786``) instead of a local cluster;
        its workers are its own.
    scratch : str or os.PathLike, optional
        The local workers' folder, created and removed with any folder created for it
        (default: a new temporary folder).
    connect_timeout : float
        Seconds to wait for ``scheduler`` to answer, in [0.1, 600].
    """

    def __init__(self, workers: int | None = None, *, scheduler: str | None = None,
                 scratch: str | os.PathLike | None = None, connect_timeout: float = CONNECT_TIMEOUT_S):
        OrNone(JOBS).check("JobEngine.workers", workers, ScenarioValueError)
        CONNECT_TIMEOUT.check("JobEngine.connect_timeout", connect_timeout, ScenarioValueError)
        if scratch is not None:
            FilePath("a folder").check("JobEngine.scratch", scratch, ScenarioValueError)
        if scheduler is not None and workers is not None:
            raise ScenarioValueError("JobEngine.workers", workers, "sets the local cluster's size; with "
                                     "scheduler = ... the cluster has its own")
        self.workers = workers if workers is not None or scheduler is not None else default_workers()
        self.scheduler, self.connect_timeout = scheduler, connect_timeout
        self._scratch = None if scratch is None else Path(scratch)
        self._made: list[Path] = []  # folders this engine created, deepest first
        self.client = self._cluster = self._start_method = None

    @property
    def where(self) -> str:
        """Where the jobs run: ``"local cluster of 2 workers"`` or the scheduler's address."""
        return self.scheduler if self.scheduler is not None else \
            f"local cluster of {self.workers} worker{'s' * (self.workers != 1)}"

    def start(self) -> JobEngine:
        """Start the local cluster, or connect to the scheduler (once).

        Returns
        -------
        JobEngine
            This engine.

        Raises
        ------
        ScenarioValueError
            Naming ``JobEngine.scheduler``, if the scheduler does not answer within ``connect_timeout``.
        """
        if self.client is not None:
            return self
        from dask import config
        from distributed import Client, LocalCluster

        if self.scheduler is not None:
            try:
                self.client = Client(self.scheduler, timeout=self.connect_timeout)
            except (OSError, TimeoutError) as err:
                raise ScenarioValueError("JobEngine.scheduler", self.scheduler, f"did not answer within "
                                         f"connect_timeout = {self.connect_timeout:g} s "
                                         f"({' '.join(str(err).split())[:120]})") from None
            return self
        try:
            # for the engine's life: dask reads it again when it restarts a worker that died
            self._start_method = config.set({"distributed.worker.multiprocessing-method": START_METHOD})
            scratch = self._make_scratch()
            # A worker is given one job at a time (saturation 1: the rest wait at the scheduler), so a
            # worker that dies takes no queued job down with it.
            settings = {"distributed.scheduler.allowed-failures": WORKER_RETRIES,
                        "distributed.scheduler.worker-saturation": 1.0, "temporary-directory": str(scratch),
                        "distributed.comm.timeouts.connect": WORKER_START_TIMEOUT, **QUIET_CLUSTER}
            with config.set(settings), _signals_held():
                # the dashboard on a free port (":0"): two clusters at once do not collide on 8787, which
                # dask warns about on stderr, beside the one line a command prints
                self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                             dashboard_address=":0", local_directory=str(scratch),
                                             preload=[__name__], silence_logs=logging.CRITICAL)
            self.client = Client(self._cluster)
        except BaseException:
            self.close()
            raise
        return self

    def _make_scratch(self) -> Path:
        if self._scratch is None:
            self._scratch = Path(tempfile.mkdtemp(prefix="gekko-tow-jobs-"))
            self._made = [self._scratch]
            return self._scratch
        missing = [p for p in (self._scratch, *self._scratch.parents) if not os.path.lexists(p)]
        self._scratch.mkdir(parents=True)
        self._made = missing
        return self._scratch

    @contextlib.contextmanager
    def batch(self) -> Iterator[Batch]:
        """A :class:`Batch` of jobs on this engine (started if need be); its unfinished jobs are
        dropped if the block ends in an exception.

        Yields
        ------
        Batch
        """
        batch = Batch(self.start())
        try:
            yield batch
        except BaseException:
            if self.client is not None:
                with contextlib.suppress(Exception):
                    batch.cancel()
            raise

    def workerless_since(self, since: float | None) -> float | None:
        """When this local cluster was first seen without a worker, for :class:`Batch`'s watchdog.

        Parameters
        ----------
        since : float or None
            The answer of the previous look (``time.monotonic()``), or None.

        Returns
        -------
        float or None
            ``since``, or now if it was None, while the cluster has no worker; None while it has one,
            or for an existing scheduler's engine (whose workers come and go).
        """
        if self._cluster is None or self.client.nthreads():
            return None
        return time.monotonic() if since is None else since

    def running(self) -> int:
        """Jobs being run by a worker now (not queued).

        Returns
        -------
        int
        """
        threads = self.client.nthreads()
        return sum(min(len(tasks), threads.get(w, 1)) for w, tasks in self.client.processing().items())

    def close(self) -> None:
        """Stop the local workers (a busy one at once) and disconnect; remove the scratch folder.

        dask's own loggers are held at CRITICAL while it shuts down: the cluster's ``silence_logs``
        ends with the cluster, and a comm that a stopping worker closes is otherwise logged with a
        traceback ("Batched Comm Closed", seen on a sweep's Ctrl-C) before the one line the
        command prints."""
        dask_log = logging.getLogger("distributed")
        level = dask_log.level
        dask_log.setLevel(logging.CRITICAL)
        try:
            if self.client is not None:
                self.client.close()
            if self._cluster is not None:
                self._cluster.close()
        finally:
            dask_log.setLevel(level)
            self.client = self._cluster = None
            if self._start_method is not None:
                self._start_method.__exit__(None, None, None)
                self._start_method = None
            if self._made:
                shutil.rmtree(self._made[0], ignore_errors=True)
                for folder in self._made[1:]:  # made only to hold it: gone if nothing else was put there
                    with contextlib.suppress(OSError):
                        folder.rmdir()
            self._made = []

    def __enter__(self) -> JobEngine:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        self.close()


@contextlib.contextmanager
def shared_engine(workers: int) -> Iterator[JobEngine]:
    """Every :func:`job_batch` of ``workers`` workers inside the block runs on one local cluster,
    started when first needed (``gekko-tow reproduce``: one cluster for all its studies).

    Parameters
    ----------
    workers : int
        Worker processes, in [1, 64].

    Yields
    ------
    JobEngine
    """
    with JobEngine(workers) as engine:
        token = _ENGINE.set(engine)
        try:
            yield engine
        finally:
            _ENGINE.reset(token)


@contextlib.contextmanager
def job_batch(workers: int) -> Iterator[Batch]:
    """A :class:`Batch` on a local cluster of ``workers`` workers: the :func:`shared_engine` of the
    enclosing block if it has as many, else a new engine, closed when the block ends.

    Parameters
    ----------
    workers : int
        Worker processes, in [1, 64].

    Yields
    ------
    Batch
    """
    with contextlib.ExitStack() as stack:
        engine = shared_engine_of(workers) or stack.enter_context(JobEngine(workers))
        with engine.batch() as batch:
            yield batch


def each(function: Callable, items, workers: int, done: Callable | None = None) -> list:
    """``function(item)`` for every item, ``workers`` at a time (in this process for 1), in order.

    A study's independent flights or estimations written once: with one worker nothing starts a
    cluster; with more they run on :func:`job_batch`'s engine.  ``done(result)`` is called as
    each one finishes (in the order they finish), e.g. to print its line.

    Parameters
    ----------
    function : callable
        Picklable and importable on a worker (a module-level function of an installed module).
    items : iterable
        Its arguments, one per job.
    workers : int
        Worker processes, in [1, 64].
    done : callable, optional
        Called with each result as it arrives.

    Returns
    -------
    list
        The results in the order of ``items``.

    Raises
    ------
    Exception
        What a job raised (:class:`~gekko_tow.errors.WorkerDied` if its worker died on every attempt).
    """
    items = list(items)
    results = [None] * len(items)
    if workers <= 1:
        for i, item in enumerate(items):
            results[i] = function(item)
            if done is not None:
                done(results[i])
        return results
    with job_batch(workers) as batch:
        for i, item in enumerate(items):
            batch.submit(function, item, tag=i)
        for job in batch:
            results[job.tag] = job.result()
            if done is not None:
                done(results[job.tag])
    return results


def shared_engine_of(workers: int) -> JobEngine | None:
    """The :func:`shared_engine` of the enclosing block, if it has ``workers`` workers.

    Parameters
    ----------
    workers : int
        Worker processes wanted.

    Returns
    -------
    JobEngine or None
    """
    shared = _ENGINE.get()
    return shared if shared is not None and shared.workers == workers else None


def worker_name() -> str:
    """The dask worker running this job (``pid1234`` outside one), for the records of where a job ran.

    Returns
    -------
    str
    """
    try:
        from distributed import get_worker
        return str(get_worker().name)
    except (ImportError, ValueError):
        return f"pid{os.getpid()}"


_HELD = {signal.SIGINT, signal.SIGTERM}


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM held back (blocked, not ignored) in the driver while the local cluster
    starts, and delivered when it has, so the interrupt stops a whole cluster, not half a one (an
    ignored Ctrl-C would be lost, and the run go on).  A spawned worker starts with no signal
    blocked: one still importing when a terminal's Ctrl-C reaches the process group prints its
    KeyboardInterrupt before it goes.  A forked one may start with them blocked, as its driver's
    thread was.  From :func:`dask_setup` on, every worker ignores Ctrl-C."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, _HELD)


def _run(function: Callable, *args) -> Any:
    """A job on its worker: GEKKO's run folders in the worker's folder, and whatever the job left there removed."""
    global _busy
    from distributed import get_worker

    folder = Path(get_worker().local_directory) / "gekko"
    folder.mkdir(parents=True, exist_ok=True)
    tempfile.tempdir = str(folder)
    _busy += 1
    try:
        return function(*args)
    finally:
        _busy -= 1
        if not _busy:  # no other job of this worker is using it
            for leftover in folder.iterdir():
                shutil.rmtree(leftover, ignore_errors=True)


def dask_setup(worker) -> None:
    """dask's preload hook on a local worker as it starts: Ctrl-C is the driver's, not the worker's,
    and SIGTERM (how a nanny stops its worker) ends it.  A forked worker (:data:`START_METHOD`) comes
    with the driver's handlers, and with SIGINT and SIGTERM blocked if its cluster started inside
    :func:`_signals_held`: a signal held back until here is delivered as these lines say.

    Parameters
    ----------
    worker : distributed.Worker
    """
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        if hasattr(signal, "pthread_sigmask"):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _HELD)


def dask_teardown(worker) -> None:
    """dask's preload hook on a local worker as it closes: a worker still running a job (the engine
    closed on an interrupt or an error) exits at once, its ``apm`` with it, rather than solve on.

    Parameters
    ----------
    worker : distributed.Worker
    """
    if _busy:
        os._exit(128 + signal.SIGTERM)
