"""The habits of a package: a version that the command prints and the changelog names, type
information shipped (``py.typed``), and a top-level namespace of what a user needs, which every
``gt.<name>`` written in the repository's code and pages resolves against."""
import importlib.metadata
import importlib.resources
import re
import sys
from pathlib import Path

import pytest

import gekko_tow as gt
from gekko_tow.interface.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
USES = re.compile(r"\bgt\.(\w+)(?:\.(\w+))?")


def test_the_command_prints_the_installed_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out == f"gekko-tow {importlib.metadata.version('gekko_tow')}\n"


def test_the_changelog_has_a_heading_for_the_version():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    headings = re.findall(r"^## (\S+)", (ROOT / "CHANGELOG.md").read_text(encoding="utf-8"), re.MULTILINE)
    assert headings[0] == "Unreleased" and headings[1] == version, headings[:2]


def test_type_information_is_installed():
    assert importlib.resources.files("gekko_tow").joinpath("py.typed").is_file()


def test_the_top_level_holds_the_library_and_not_the_study_harness():
    import gekko_tow.reporting.study as harness
    import gekko_tow.study

    assert len(gt.__all__) == len(set(gt.__all__)) and all(hasattr(gt, name) for name in gt.__all__)
    assert gt.study is gekko_tow.study and all(hasattr(gt.study, name) for name in gt.study.__all__)
    assert not set(gt.__all__) & set(gt.study.__all__)
    assert {"run_cases", "Case", "job_batch", "markdown_table", "paper_results"} <= set(gt.study.__all__)
    assert not [name for name in gt.__all__ if getattr(getattr(gt, name), "__module__", None) == harness.__name__]
    assert {"TrackingProblem", "MPCTuning", "load_system", "solve_trajectory", "TrajectoryResult",
            "fly_closed_loop", "Plant", "summarize", "SolveError"} <= set(gt.__all__)


@pytest.mark.parametrize("folder", ["docs", "studies", "benchmarks", "tests"])
def test_every_gt_name_written_in_the_repository_exists(folder):
    """``gt.<name>`` in code and pages is in ``gt.__all__`` (or is ``gt.plots`` or ``gt.study``), and
    ``gt.study.<name>`` and ``gt.plots.<name>`` exist: a name moved out of the top level leaves no use behind."""
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md"] if folder == "docs" else []
    files += [p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".md", ".ipynb")]
    unknown = set()
    for path in files:
        for name, attribute in USES.findall(path.read_text(encoding="utf-8")):
            if name in ("study", "plots"):
                if attribute and not hasattr(getattr(gt, name), attribute):
                    unknown.add(f"{path.relative_to(ROOT)}: gt.{name}.{attribute}")
            elif name != "__all__" and name not in gt.__all__:
                unknown.add(f"{path.relative_to(ROOT)}: gt.{name}")
    assert not unknown, sorted(unknown)
