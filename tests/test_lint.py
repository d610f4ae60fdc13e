"""The project's lint is part of the test suite, so CI enforces it (configuration in pyproject.toml)."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CHECKED = ("gekko_tow", "studies", "tests", "benchmarks")


def test_ruff_passes_on_the_sources():
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", *CHECKED], cwd=ROOT,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


def test_ruff_fails_on_a_violation(tmp_path):
    # the check above can fail: the same configuration rejects an unused import
    bad = tmp_path / "bad.py"
    bad.write_text("import os\n")
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--config",
                          str(ROOT / "pyproject.toml"), str(bad)], capture_output=True, text=True)
    assert run.returncode == 1 and "F401" in run.stdout, run.stdout + run.stderr
