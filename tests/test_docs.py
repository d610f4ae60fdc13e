"""The manual builds, and every example in it runs.

``mkdocs build --strict`` renders the site and the API reference; the test extra has what it
needs, so CI builds it (a slow test, failing on any warning: a broken link, a missing reference),
and runs every Python example of the site (slow tests too).  The fast checks, without MkDocs,
catch what breaks the build most often, and what the README shares with it: a page in the
navigation that does not exist, a page left out of it, a relative link or anchor to nothing, a
Python example that does not parse, and the README's install and test commands drifting from
what CI runs.
"""
import os
import re
import subprocess
import sys
import unicodedata
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
TEXTS = [ROOT / "README.md", ROOT / "CHANGELOG.md", *PAGES]
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
SNIPPET = re.compile(r'^--8<-- "([^"]+)"\s*$', re.MULTILINE)


def config() -> dict:
    return yaml.safe_load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"))


def nav_pages(nav) -> list[str]:
    """Every page file named in mkdocs.yml's nav, in order."""
    if isinstance(nav, str):
        return [nav]
    if isinstance(nav, list):
        return [page for item in nav for page in nav_pages(item)]
    if isinstance(nav, dict):
        return [page for value in nav.values() for page in nav_pages(value)]
    raise AssertionError(f"nav entry {nav!r} is neither a page, a list nor a section")


def prose(text: str) -> str:
    """The text outside fenced code blocks (links in code are not links)."""
    return re.sub(r"^```.*?^```", "", text, flags=re.MULTILINE | re.DOTALL)


def slug(heading: str) -> str:
    """The anchor Python-Markdown's toc gives a heading (its default slugify, markup removed)."""
    text = re.sub(r"[`*]", "", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


def anchors(path: Path) -> set[str]:
    text = prose(path.read_text(encoding="utf-8"))
    found, seen = set(), {}
    for heading in re.findall(r"^#{1,6}\s+(.+?)\s*#*$", text, flags=re.MULTILINE):
        base = slug(heading)
        n = seen.get(base, 0)
        seen[base] = n + 1
        found.add(base if n == 0 else f"{base}_{n}")
    return found


def test_every_page_of_the_navigation_exists_and_every_page_is_in_it():
    cfg = config()
    assert cfg["docs_dir"] == "docs" and cfg.get("strict") is True
    named = nav_pages(cfg["nav"])
    missing = [page for page in named if not (DOCS / page).is_file()]
    assert not missing, f"in mkdocs.yml's nav but not in docs/: {missing}"
    assert len(named) == len(set(named)), "a page appears twice in the nav"
    left_out = [p.relative_to(DOCS).as_posix() for p in PAGES if p.relative_to(DOCS).as_posix() not in named]
    assert not left_out, f"pages not in mkdocs.yml's nav: {left_out}"


def test_the_back_ends_page_is_in_the_navigation():
    """The lead's CasADi page has its place (docs/backends.md) under its title."""
    sections = [item for item in config()["nav"] if isinstance(item, dict)]
    assert {"Back ends: GEKKO and CasADi": "backends.md"} in sections


def test_the_api_reference_is_generated_from_the_docstrings_of_modules_that_exist():
    import importlib.util

    handler = config()["plugins"][1]["mkdocstrings"]["handlers"]["python"]["options"]
    assert handler["docstring_style"] == "numpy"
    targets = [t for page in (DOCS / "api").glob("*.md")
               for t in re.findall(r"^::: (\S+)", page.read_text(encoding="utf-8"), re.MULTILINE)]
    assert "gekko_tow.optimisation.trajectory" in targets
    assert [t for t in targets if importlib.util.find_spec(t) is None] == []


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_relative_link_and_anchor_resolves(path):
    text = prose(path.read_text(encoding="utf-8"))
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue  # http(s), mailto: not checked here (no network)
        file, _, anchor = target.partition("#")
        resolved = (path.parent / file).resolve() if file else path
        if not resolved.exists():
            broken.append(f"{target}: no such file")
            continue
        if DOCS in path.parents and DOCS not in resolved.parents:
            broken.append(f"{target}: outside docs/, which the built site does not hold")
        if anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            broken.append(f"{target}: no heading with anchor #{anchor}")
    assert not broken, f"{path.relative_to(ROOT)}: " + "; ".join(broken)


def test_snippets_name_files_that_exist():
    for page in PAGES:
        for name in SNIPPET.findall(page.read_text(encoding="utf-8")):
            assert (ROOT / name).is_file(), f"{page.relative_to(ROOT)} includes {name}, which does not exist"


@pytest.mark.parametrize("path", TEXTS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_python_example_parses(path):
    blocks = re.findall(r"^```python\n(.*?)^```", path.read_text(encoding="utf-8"), re.MULTILINE | re.DOTALL)
    for number, block in enumerate(blocks, 1):
        compile(block, f"{path.relative_to(ROOT)} example {number}", "exec")


def test_the_readme_is_short_and_its_commands_are_what_ci_runs():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 200
    for command in ("pip install '.[test]'", "python -m pytest"):
        assert command in readme and command in ci, command
    assert "docs/getting-started.md" in readme  # the way into the manual


def test_the_slug_matches_python_markdowns_for_the_headings_used():
    assert slug("Adding your own constraints: `extend`") == "adding-your-own-constraints-extend"
    assert slug("Section V.A — constant-ground-speed orbit") == "section-va-constant-ground-speed-orbit"
    assert slug("Verification: the replay") == "verification-the-replay"


def python_blocks(path: Path) -> list[str]:
    return python_blocks_of(path.read_text(encoding="utf-8"))


def python_blocks_of(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.MULTILINE | re.DOTALL)


def test_the_getting_started_example_is_the_readmes():
    assert python_blocks(DOCS / "getting-started.md")[0] == python_blocks(ROOT / "README.md")[0]


@pytest.mark.slow
def test_the_readmes_example_runs(tmp_path, monkeypatch, capsys):
    """As written, in an empty folder: a short solve, replayed, saved, reloaded, drawn."""
    import gekko_tow as gt

    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(compile(python_blocks(ROOT / "README.md")[0], "README.md", "exec"), namespace)
    rms, drift = (float(x) for x in capsys.readouterr().out.split())
    result = namespace["result"]
    assert drift == result.replay.drift_m <= 0.5 and rms == gt.summarize(result)["tracking_rms_m"]
    assert gt.TrajectoryResult.load(tmp_path / "runs" / "first").frame.equals(result.frame)
    assert (tmp_path / "first.png").stat().st_size > 10_000


def run_elsewhere() -> dict[str, str]:
    """Examples a test of their own runs and checks what they print: not run twice (example → test)."""
    path_page = (DOCS / "tutorials" / "path.md").read_text(encoding="utf-8")
    own_path = path_page[path_page.index("## Your own path in Python"):]
    return {python_blocks(ROOT / "README.md")[0]: "test_the_readmes_example_runs",  # getting-started's too
            python_blocks_of(own_path)[0]: "test_fitted_paths.py::test_the_manuals_own_path_example_solves"}


EXAMPLE_PAGES = [page for page in PAGES if set(python_blocks(page)) - set(run_elsewhere())]


def test_the_examples_run_elsewhere_are_run_there():
    here = Path(__file__).read_text(encoding="utf-8")
    fitted = (ROOT / "tests" / "test_fitted_paths.py").read_text(encoding="utf-8")
    assert sorted(run_elsewhere().values()) == ["test_fitted_paths.py::test_the_manuals_own_path_example_solves",
                                                "test_the_readmes_example_runs"]
    assert "def test_the_readmes_example_runs(" in here
    assert "def test_the_manuals_own_path_example_solves(" in fitted
    assert '_manual_block("tutorials/path.md", "## Your own path in Python")' in fitted
    assert {"tutorials/python.md", "tutorials/turbulence.md", "backends.md"} <= {
        page.relative_to(DOCS).as_posix() for page in EXAMPLE_PAGES}


@pytest.mark.slow
@pytest.mark.parametrize("page", EXAMPLE_PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_python_example_of_the_site_runs(page, tmp_path, monkeypatch):
    """A page's examples in order, as a reader runs them (a later one may use an earlier one's
    names), in an empty working folder of their own; each raises nothing."""
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    namespace, elsewhere = {"__name__": "__main__"}, run_elsewhere()
    try:
        for number, block in enumerate(python_blocks(page), 1):
            if block not in elsewhere:
                exec(compile(block, f"{page.relative_to(ROOT)} example {number}", "exec"), namespace)
    finally:
        plt.close("all")


@pytest.mark.slow
def test_the_site_builds_in_strict_mode_without_a_warning(tmp_path):
    """``mkdocs build --strict``: any warning (a broken link or anchor, a page left out, an API
    reference to nothing) fails it; the API reference is generated from the docstrings."""
    site = tmp_path / "site"
    build = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
                            str(ROOT / "mkdocs.yml"), "--site-dir", str(site)], capture_output=True, text=True,
                           env={**os.environ, "NO_MKDOCS_2_WARNING": "1"}, timeout=600)
    log = build.stdout + build.stderr
    assert build.returncode == 0, log
    assert not re.findall(r"^(?:WARNING|ERROR)\b.*$", log, re.MULTILINE), log
    api = (site / "api" / "optimisation" / "index.html").read_text(encoding="utf-8")
    assert 'id="gekko_tow.optimisation.trajectory.solve_trajectory"' in api
    # the notebook tutorial is published beside its page, which links it (tests/test_notebook.py runs it)
    notebook = Path("tutorials") / "first-solve.ipynb"
    assert (site / notebook).read_bytes() == (DOCS / notebook).read_bytes()
    assert 'href="first-solve.ipynb"' in (site / "tutorials" / "index.html").read_text(encoding="utf-8")
