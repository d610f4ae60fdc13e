"""Test the *installed* package, not the checkout.

``python -m pytest`` puts the current directory first on ``sys.path``, so from the repository
root the ``gekko_tow/`` folder would shadow the installed package and its data (``gekko_tow.models``,
``gekko_tow.studies`` exist only in the install, through the package-dir mapping).  Dropping the
root here, before any test imports gekko_tow, makes CI exercise exactly what ``pip install .``
installed; an editable install (``pip install -e .``) still points at the checkout on purpose.
"""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != ROOT]


def pytest_configure(config):
    """``gekko-tow reproduce`` keeps solved cases in ``$XDG_CACHE_HOME``: give every test process
    (and what it starts) its own, so no test reads a result another run left, nor leaves one."""
    import atexit
    import os
    import shutil
    import tempfile

    cache = tempfile.mkdtemp(prefix="gekko_tow-test-cache-")
    os.environ["XDG_CACHE_HOME"] = cache
    atexit.register(shutil.rmtree, cache, True)


@pytest.hookimpl(optionalhook=True)  # pytest -p no:xdist has no such hook, and must still run
def pytest_xdist_auto_num_workers(config):
    """``-n auto`` (pyproject.toml): a worker per core, and one more.  Some tests wait on a
    subprocess, a signal or a worker's death with their core idle (measured on 2 cores: the suite
    kept both busy 89 % of its run); the extra worker's solves fill that time."""
    import os

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores + 1


def pytest_collection_modifyitems(items):
    """The longest modules first, so that two workers finish together: the study modules (a
    module-scoped fixture of real solves each, seconds to minutes), then the other modules with
    slow tests, then the rest, each in file order.  pyproject.toml's ``--no-loadscope-reorder``
    keeps this order: xdist's own puts the modules with the most tests first, which left the
    study modules, with few tests, for last, one worker solving them alone at the end."""
    import re

    slow = {item.module.__name__ for item in items if item.get_closest_marker("slow")}

    def rank(item) -> int:
        name = item.module.__name__
        return 0 if re.fullmatch(r"test_\w+_study", name) else 1 if name in slow else 2
    items.sort(key=rank)  # stable: a module's tests keep their order
