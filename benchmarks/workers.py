"""One benchmark worker in a fresh process: its RESULT line, and on Ctrl-C or SIGTERM a worker
that unwinds its own solve (apm, run folder) before it is killed."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path


def worker_result(command: list, env: dict | None = None) -> tuple[dict | None, str]:
    """Run ``command``; return the JSON after its ``RESULT `` line (None if it printed none) and the
    last line of its stderr (why, when there is no result)."""
    worker = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        stdout, stderr = worker.communicate()
    except BaseException:  # interrupted: the worker unwinds its solve first
        worker.terminate()
        try:
            worker.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            worker.kill()
            worker.communicate()
        raise
    for line in stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):]), ""
    return None, (stderr.strip().splitlines() or ["no output"])[-1]


def revision_result(script: str, arguments: list, pythonpath: str | None) -> dict:
    """``script --worker arguments…`` in a fresh ``nice -n 10`` process importing ``pythonpath``
    first (None: this tree): its RESULT, or a RuntimeError saying why there is none."""
    env = dict(os.environ, PYTHONPATH=pythonpath or str(Path(__file__).resolve().parent.parent))
    result, why = worker_result(["nice", "-n", "10", sys.executable, script, "--worker", *arguments], env)
    if result is None:
        raise RuntimeError(f"worker failed: {why}")
    return result


def apart_m(a: list, b: list) -> float:
    """The largest distance between two drogue tracks sampled alike, m."""
    return max(sum((x - y) ** 2 for x, y in zip(p, q)) ** 0.5 for p, q in zip(a, b))


def _terminated(signum, frame):
    """SIGTERM unwinds like Ctrl-C, once."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


def run_benchmark(main, name: str) -> None:
    """Run a benchmark's ``main()`` and exit with its code; SIGTERM and Ctrl-C unwind its workers
    and end it with one line and 130.  (A worker may import an old revision, which has no
    ``gt.study.run_script``; so the benchmarks, scripts beside the package, carry their own handler.)"""
    signal.signal(signal.SIGTERM, _terminated)
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        sys.exit(130)
