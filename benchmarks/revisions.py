"""This tree against an older revision: the revision checked, and each run alternately in its own
fresh process, so that a change of machine load hits both."""
from __future__ import annotations

import os
import platform
import subprocess
import tempfile
from pathlib import Path
from typing import Callable

from mpc_cases import checkout  # benchmarks/mpc_cases.py, beside this script


def check_revision(parser, revision: str) -> None:
    """``parser.error`` (exit 2, one line) unless ``revision`` names a commit of this repository."""
    repo = str(Path(__file__).resolve().parent.parent)
    if subprocess.run(["git", "-C", repo, "rev-parse", "--verify", "--quiet", f"{revision}^{{commit}}"],
                      capture_output=True).returncode:
        parser.error(f"--against = {revision!r}: must be a git revision of {repo}")


def alternating_runs(revision: str, repeat: int, run: Callable[[str | None], dict]) -> dict[str, list]:
    """Print the machine; then ``run(pythonpath)`` ``repeat`` times for ``revision`` (checked out in a
    temporary folder) and for this tree (None), alternating: ``{"base": [...], "this": [...]}``."""
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.platform()}, "
          f"Python {platform.python_version()}, load average {os.getloadavg()[0]:.1f} (start)", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        base_path = checkout(revision, os.path.join(tmp, "base"))
        runs: dict = {"base": [], "this": []}
        for _ in range(repeat):
            runs["base"].append(run(base_path))
            runs["this"].append(run(None))
    return runs
