"""The public API is documented in numpydoc form, and docstrings name only things that exist.

Every function, class and public method reachable from ``gekko_tow.__all__`` (and
``gekko_tow.study``, ``gekko_tow.plots``) has a docstring; one that takes parameters has a
``Parameters`` section naming each of them, one that returns something has a ``Returns`` (or, for
a generator, ``Yields``) section.  A class documents its constructor's parameters (a dataclass: its
fields).  Cross-references (``:func:`…```, a dotted ``gekko_tow.…`` name) in the package's sources,
the README and the manual (docs/) must resolve, so a renamed module cannot leave a docstring
pointing at nothing.  The checker is itself tested on small undocumented examples.
"""
from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import re
import textwrap
from pathlib import Path

import pytest

import gekko_tow

_ROLE = re.compile(r":(mod|func|class|meth|attr|data|obj|exc):`~?([\w.]+?)(?:\(\))?`")
_DOTTED = re.compile(r"\bgekko_tow(?:\.[A-Za-z_]\w*)+")


# ---------------------------------------------------------------- the checker

def _sections(doc: str) -> dict[str, list[str]]:
    """numpydoc sections of ``doc``: title → its lines (a title is a line underlined by dashes)."""
    lines = inspect.cleandoc(doc).splitlines()
    sections, current = {}, None
    for k, line in enumerate(lines):
        nxt = lines[k + 1].strip() if k + 1 < len(lines) else ""
        if line.strip() and nxt and set(nxt) == {"-"} and len(nxt) >= len(line.strip()):
            current = sections.setdefault(line.strip(), [])
        elif current is not None and not (line.strip() and set(line.strip()) == {"-"}):
            current.append(line)
    return sections


def _documented_names(lines: list[str]) -> set[str]:
    """Names a Parameters section documents: unindented ``name : type`` or ``a, b : type`` lines."""
    names = set()
    for line in lines:
        if line and not line[0].isspace():
            names.update(n.strip().lstrip("*") for n in line.split(":")[0].split(","))
    return names


def _returns_something(fn) -> tuple[bool, bool]:
    """(returns a value, is a generator), from the annotation or else from the source."""
    target = inspect.unwrap(fn)
    generator = inspect.isgeneratorfunction(target)
    annotation = inspect.signature(fn).return_annotation
    if annotation is not inspect.Signature.empty:
        return annotation not in (None, "None"), generator
    tree = ast.parse(textwrap.dedent(inspect.getsource(target)))
    body = tree.body[0]

    def walk(node):       # the function's own statements, not those of functions defined inside it
        for child in ast.iter_child_nodes(node):
            if not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                yield child
                yield from walk(child)

    returns = any(isinstance(n, ast.Return) and n.value is not None
                  and not (isinstance(n.value, ast.Constant) and n.value.value is None) for n in walk(body))
    return returns or generator, generator


def function_problems(name: str, fn, drop_first: bool = False) -> list[str]:
    """What ``fn``'s docstring lacks; ``drop_first`` for a method's ``self`` or ``cls``."""
    doc = fn.__doc__
    if not doc or not doc.strip():
        return [f"{name}: no docstring"]
    sections, problems = _sections(doc), []
    params = list(inspect.signature(inspect.unwrap(fn)).parameters)[1 if drop_first else 0:]
    if params:
        missing = [p for p in params if p not in _documented_names(sections.get("Parameters", []))]
        if "Parameters" not in sections:
            problems.append(f"{name}: no Parameters section (takes {', '.join(params)})")
        elif missing:
            problems.append(f"{name}: Parameters section does not name {', '.join(missing)}")
    returns, generator = _returns_something(fn)
    wanted = ("Yields", "Returns") if generator else ("Returns",)
    if returns and not any(s in sections for s in wanted):
        problems.append(f"{name}: no {wanted[0]} section")
    return problems


def class_problems(name: str, cls: type) -> list[str]:
    """What ``cls``'s docstring and those of its public methods lack.

    Inherited methods count as long as they come from the same top-level package (``object``'s and
    ``Exception``'s are not ours); a constructor is checked where it is defined, so a subclass that
    inherits one unchanged is not asked to repeat its parameters.
    """
    home = cls.__module__.split(".")[0]
    ours = [k for k in cls.__mro__ if k.__module__.split(".")[0] == home]
    doc = cls.__doc__
    if not doc or not doc.strip():
        return [f"{name}: no docstring"]
    problems = []
    if dataclasses.is_dataclass(cls) and "__init__" in vars(cls):
        params = [f.name for f in dataclasses.fields(cls) if f.init]
    elif getattr(vars(cls).get("__init__"), "__module__", "").split(".")[0] == home:   # not Protocol's
        params = list(inspect.signature(cls).parameters)
    else:
        params = []
    if params:
        # a dataclass's fields are its constructor's parameters and its attributes: either title will do
        sections = _sections(doc)
        title = "Attributes" if dataclasses.is_dataclass(cls) and "Parameters" not in sections else "Parameters"
        missing = [p for p in params if p not in _documented_names(sections.get(title, []))]
        if title not in sections:
            problems.append(f"{name}: no Parameters section (constructed from {', '.join(params)})")
        elif missing:
            problems.append(f"{name}: Parameters section does not name {', '.join(missing)}")
    seen = set()
    for klass in ours:
        for attr, member in vars(klass).items():
            if attr.startswith("_") or attr in seen:
                continue
            seen.add(attr)
            where = f"{name}.{attr}"
            if isinstance(member, property):
                if not (member.fget.__doc__ or "").strip():
                    problems.append(f"{where}: no docstring")
            elif isinstance(member, (classmethod, staticmethod)):
                problems += function_problems(where, member.__func__, isinstance(member, classmethod))
            elif inspect.isfunction(member):
                problems += function_problems(where, member, drop_first=True)
    return problems


def api_problems(namespace: dict[str, object]) -> list[str]:
    """Every problem of the functions and classes in ``namespace`` (constants are skipped)."""
    problems = []
    for name, obj in sorted(namespace.items()):
        if inspect.isclass(obj):
            problems += class_problems(name, obj)
        elif callable(obj):
            problems += function_problems(name, obj)
    return problems


# ---------------------------------------------------------------- the public API

def _public_api() -> dict[str, object]:
    api = {name: getattr(gekko_tow, name) for name in gekko_tow.__all__}
    api.update({f"study.{name}": getattr(gekko_tow.study, name) for name in gekko_tow.study.__all__})
    plots = gekko_tow.plots
    api.update({f"plots.{n}": f for n, f in vars(plots).items()
                if not n.startswith("_") and inspect.isfunction(f) and f.__module__ == plots.__name__})
    return api


def test_every_public_function_and_class_has_a_numpydoc_docstring():
    problems = api_problems(_public_api())
    assert not problems, f"{len(problems)} docstring problems:\n" + "\n".join(problems)


def test_the_public_api_walked_is_the_whole_api():
    api = _public_api()
    assert {"solve_trajectory", "TrackingProblem", "simulate", "study.run_cases", "plots.plot_orbits"} <= set(api)
    assert len([o for o in api.values() if callable(o)]) > 50


# ---------------------------------------------------------------- the checker can fail

def _bare(x, y):
    return x + y


def _no_returns(x):
    """Add one.

    Parameters
    ----------
    x : float
        A number.
    """
    return x + 1


def _half_documented(x, y):
    """Nothing returned.

    Parameters
    ----------
    x : float
        Documented; ``y`` is not.
    """


def _well_documented(x, *, y=1.0):
    """Sum of two numbers.

    Parameters
    ----------
    x, y : float
        The numbers.

    Returns
    -------
    float
        ``x + y``.
    """
    return x + y


def _generator(n):
    """Count.

    Parameters
    ----------
    n : int
        How far.
    """
    yield from range(n)


@dataclasses.dataclass(frozen=True)
class _Fields:
    """A dataclass with a field but no Parameters section."""

    width: float

    def area(self) -> float:
        return self.width ** 2


def test_checker_flags_what_is_missing():
    assert function_problems("f", _bare) == ["f: no docstring"]
    assert function_problems("f", _no_returns) == ["f: no Returns section"]
    assert function_problems("f", _half_documented) == ["f: Parameters section does not name y"]
    assert function_problems("f", _generator) == ["f: no Yields section"]
    assert function_problems("f", _well_documented) == []
    assert class_problems("C", _Fields) == ["C: no Parameters section (constructed from width)",
                                            "C.area: no docstring"]


def test_checker_reads_returns_from_the_source_when_unannotated():
    def procedure(x):
        """Nothing back.

        Parameters
        ----------
        x : list
            Appended to.
        """
        def inner():
            return 1
        x.append(inner())
        return None

    assert function_problems("f", procedure) == []


# ---------------------------------------------------------------- references resolve

def _package_modules():
    yield gekko_tow
    for info in pkgutil.walk_packages(gekko_tow.__path__, "gekko_tow."):
        if not info.name.endswith("__main__"):      # importing it would run the command line
            yield importlib.import_module(info.name)


def _resolves(target: str, module, is_module: bool = False) -> bool:
    """Whether ``target`` names something from ``module`` (or absolutely); a module if ``is_module``.

    Relative spellings (``..simulation.plant``) count as dangling: the package writes names in full.
    """
    if target.startswith("."):
        return False
    head, *rest = target.split(".")
    if head in vars(module):
        obj = vars(module)[head]
    else:
        for k in range(len(rest), -1, -1):        # the longest importable prefix, then attributes
            try:
                obj = importlib.import_module(".".join([head, *rest[:k]]))
            except ImportError:
                continue
            rest = rest[k:]
            break
        else:
            return hasattr(gekko_tow, head) and _resolves(f"gekko_tow.{target}", gekko_tow, is_module)
    for part in rest:
        if not hasattr(obj, part):
            return False
        obj = getattr(obj, part)
    return inspect.ismodule(obj) or not is_module


def dangling_references(text: str, module) -> list[str]:
    """Cross-references and dotted ``gekko_tow.…`` names in ``text`` that name nothing."""
    roles = set(_ROLE.findall(text))
    dotted = set(_DOTTED.findall(text)) - {target for _, target in roles}
    classes = [c for c in vars(module).values() if inspect.isclass(c)]

    def member(target):   # :meth:`name` inside a class's docstring names a method of that class
        return "." not in target and any(hasattr(c, target) for c in classes)

    return sorted({t for role, t in roles if not (_resolves(t, module, role == "mod")
                                                 or role in ("meth", "attr") and member(t))}
                  | {t for t in dotted if not _resolves(t, module)})


def test_docstrings_name_only_modules_and_objects_that_exist():
    dangling = []
    for module in _package_modules():
        source = Path(module.__file__).read_text(encoding="utf-8")
        dangling += [f"{module.__name__}: {t}" for t in dangling_references(source, module)]
    assert not dangling, "references to nothing:\n" + "\n".join(dangling)


@pytest.mark.parametrize("text", [":mod:`gekko_tow.replay`", "see :func:`gekko_tow.simulate.simulate`",
                                  "the table of gekko_tow.frames", ":class:`NoSuchThing`",
                                  ":mod:`..simulation.plant`"])
def test_a_stale_reference_is_caught(text):
    assert dangling_references(text, gekko_tow.simulation.integrator)


_ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("page", ["README.md", "CHANGELOG.md", *sorted(p.relative_to(_ROOT).as_posix()
                                                       for p in (_ROOT / "docs").rglob("*.md"))])
def test_the_readme_and_the_manual_name_only_modules_and_objects_that_exist(page):
    assert not dangling_references((_ROOT / page).read_text(encoding="utf-8"), gekko_tow)
