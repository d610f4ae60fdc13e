"""One benchmark worker in a fresh process: its RESULT line, and on Ctrl-C or SIGTERM a worker
that unwinds its own solve (apm, run folder) before it is killed."""
from __future__ import annotations

import json
import subprocess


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
