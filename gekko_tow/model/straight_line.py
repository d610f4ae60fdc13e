"""The physics traced once into straight-line Python, for the integrator's hot path.

An integration calls the cable's accelerations a few thousand times per simulated minute, one
state at a time.  Through :data:`~gekko_tow.model.mathns.SCALAR` each call walks the force
functions again, building tuples and named tuples; most of its time goes to Python's calls, not
to arithmetic.  :class:`TracingMath` is one more math namespace: the same force functions run once
on symbols, which record every arithmetic operation.  :func:`straight_line` compiles the record
into one function of plain float statements in the same order, so that it returns, bit for bit,
what the scalar namespace returns.
"""
from __future__ import annotations

import math
from typing import Callable, List, Sequence

_FUNCTIONS = {"sqrt": math.sqrt, "tanh": math.tanh, "sin": math.sin, "cos": math.cos}


class _Record:
    """The operations traced so far: one assignment per operation, each to a fresh name."""

    def __init__(self):
        self.lines: List[tuple] = []  # (name, expression, names it reads)

    def emit(self, expression: str, *operands) -> _Symbol:
        name = f"t{len(self.lines)}"
        self.lines.append((name, expression.format(*(_atom(o) for o in operands)),
                           [o.name for o in operands if isinstance(o, _Symbol)]))
        return _Symbol(self, name)


def _atom(value) -> str:
    if isinstance(value, _Symbol):
        return value.name
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
        return f"({value!r})"  # repr round-trips a float exactly
    raise TypeError(f"cannot trace {value!r}: only finite numbers and traced symbols")


def _operator(op: str):
    """A binary operator's method and its reflected twin, each recording ``left op right``."""
    def forward(self, other):
        return self.record.emit("{} " + op + " {}", self, other)

    def reflected(self, other):
        return self.record.emit("{} " + op + " {}", other, self)
    return forward, reflected


class _Symbol:
    """A traced scalar: arithmetic on it records the operation and returns the result's symbol.
    It has no truth value and no order, so physics that branches on a state cannot be traced."""

    __slots__ = ("record", "name")

    def __init__(self, record: _Record, name: str):
        self.record, self.name = record, name

    __add__, __radd__ = _operator("+")
    __sub__, __rsub__ = _operator("-")
    __mul__, __rmul__ = _operator("*")
    __truediv__, __rtruediv__ = _operator("/")
    __pow__, __rpow__ = _operator("**")

    def __neg__(self):
        return self.record.emit("-{}", self)

    def __bool__(self):
        raise TypeError("a traced value has no truth value: the traced physics may not branch on the state")


class TracingMath:
    """The math namespace that records: ``sqrt``, ``tanh``, ``sin`` and ``cos`` of a symbol are
    recorded calls, of a number computed at once (as :data:`~gekko_tow.model.mathns.SCALAR` does);
    ``named`` is the identity."""

    def __getattr__(self, function: str):
        if function not in _FUNCTIONS:
            raise AttributeError(function)
        evaluate = _FUNCTIONS[function]

        def call(x):
            return x.record.emit(f"_{function}({{}})", x) if isinstance(x, _Symbol) else evaluate(x)
        return call

    def named(self, expr):
        return expr


def straight_line(build: Callable[..., Sequence], sizes: Sequence[int], name: str) -> Callable[..., list]:
    """Trace ``build`` on symbols and compile it into a function of plain floats.

    Parameters
    ----------
    build : callable
        ``build(ns, *groups)`` → its outputs (symbols or numbers), each group a list of that many
        input symbols.
    sizes : sequence of int
        The length of each input group.
    name : str
        The compiled function's name, as tracebacks and profiles show it.

    Returns
    -------
    callable
        ``f(*groups)`` → list of floats, each group a sequence of floats of its size.  Only the
        operations an output needs are kept.
    """
    record = _Record()
    groups = [[_Symbol(record, f"x{g}_{i}") for i in range(size)] for g, size in enumerate(sizes)]
    outputs = [_atom(o) for o in build(TracingMath(), *groups)]
    needed = {o for o in outputs}
    kept = []
    for line in reversed(record.lines):  # only what an output reads, directly or through others
        if line[0] in needed:
            kept.append(line)
            needed.update(line[2])
    body = [f"    {', '.join(s.name for s in group)}, = g{g}" for g, group in enumerate(groups) if group]
    body += [f"    {target} = {expression}" for target, expression, _ in reversed(kept)]
    body.append(f"    return [{', '.join(outputs)}]")
    source = f"def {name}({', '.join(f'g{g}' for g in range(len(groups)))}):\n" + "\n".join(body) + "\n"
    namespace = {f"_{k}": f for k, f in _FUNCTIONS.items()}
    exec(compile(source, f"<straight-line {name}>", "exec"), namespace)
    return namespace[name]
