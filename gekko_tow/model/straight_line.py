"""The physics traced once into straight-line Python, for the integrator's hot path.

An integration calls the cable's accelerations a few thousand times per simulated minute, one
state at a time.  Through :data:`~gekko_tow.model.mathns.SCALAR` each call walks the force
functions again, building tuples and named tuples; most of its time goes to Python's calls, not
to arithmetic.  :class:`TracingMath` is one more math namespace: the same force functions run once
on symbols, which record every arithmetic operation.  :func:`straight_line` compiles the record
into one function of plain float statements in the same order, so that it returns, bit for bit,
what the scalar namespace returns; or, with ``wrt``, the forward derivatives of those operations
(the integrator's Jacobian, exact to rounding).
"""
from __future__ import annotations

import math
from typing import Callable, List, Sequence

_FUNCTIONS = {"sqrt": math.sqrt, "tanh": math.tanh, "sin": math.sin, "cos": math.cos}


class _Record:
    """The operations traced so far: one per line, each to a fresh name."""

    def __init__(self):
        self.lines: List[tuple] = []  # (name, operation, operand atoms)

    def emit(self, operation: str, *operands) -> _Symbol:
        name = f"t{len(self.lines)}"
        self.lines.append((name, operation, tuple(_atom(o) for o in operands)))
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
        return self.record.emit(op, self, other)

    def reflected(self, other):
        return self.record.emit(op, other, self)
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
        return self.record.emit("neg", self)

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
            return x.record.emit(function, x) if isinstance(x, _Symbol) else evaluate(x)
        return call

    def named(self, expr):
        return expr


def _expression(operation: str, atoms: tuple) -> str:
    if operation in _FUNCTIONS:
        return f"_{operation}({atoms[0]})"
    return f"-{atoms[0]}" if operation == "neg" else f"{atoms[0]} {operation} {atoms[1]}"


def _is_name(atom: str) -> bool:
    return not atom.startswith("(")


class _Derivatives:
    """Forward-mode derivatives of the traced lines with respect to one input group, kept sparse:
    each name's derivative is a dict input index → atom, holding only the inputs it depends on.
    Each derivative is one more straight-line statement, so the Jacobian costs a few times the
    function, not one call per input as a complex step does."""

    def __init__(self, inputs: Sequence[_Symbol]):
        self.of = {s.name: {i: "(1.0)"} for i, s in enumerate(inputs)}
        self.lines: List[str] = []

    def _new(self, expression: str) -> str:
        name = f"d{len(self.lines)}"
        self.lines.append(f"    {name} = {expression}")
        return name

    def line(self, target: str, operation: str, atoms: tuple) -> None:
        d = [self.of.get(a, {}) if _is_name(a) else {} for a in atoms]
        if not any(d):
            return
        a = atoms[0]
        if operation in ("+", "-"):
            out = dict(d[0])
            for i, db in d[1].items():
                out[i] = self._new(f"{out[i]} {operation} {db}") if i in out else \
                    (db if operation == "+" else self._new(f"-{db}"))
        elif operation == "*":
            b = atoms[1]
            out = {i: f"{b}" if da == "(1.0)" else self._new(f"{da} * {b}") for i, da in d[0].items()}
            for i, db in d[1].items():
                term = a if db == "(1.0)" else f"{a} * {db}"
                out[i] = self._new(f"{out[i]} + {term}") if i in out else self._new(term)
        elif operation == "/":  # (da - t db) / b
            b = atoms[1]
            out = {i: self._new(f"{da} / {b}") for i, da in d[0].items()}
            for i, db in d[1].items():
                out[i] = self._new(f"{out[i]} - {target} * {db} / {b}") if i in out else \
                    self._new(f"-{target} * {db} / {b}")
        elif operation == "**":
            if d[1]:
                raise TypeError("cannot differentiate a traced exponent")
            slope = self._new(f"{atoms[1]} * {a} ** ({atoms[1]} - 1)")
            out = {i: self._new(f"{slope} * {da}") for i, da in d[0].items()}
        else:
            slope = self._new({"neg": "-1.0", "sqrt": f"0.5 / {target}", "tanh": f"1.0 - {target} * {target}",
                               "sin": f"_cos({a})", "cos": f"-_sin({a})"}[operation])
            out = {i: self._new(f"{slope} * {da}") for i, da in d[0].items()}
        self.of[target] = out


def straight_line(build: Callable[..., Sequence], sizes: Sequence[int], name: str,
                  wrt: int | None = None) -> Callable[..., list]:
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
    wrt : int, optional
        An input group: the function returns the Jacobian of the outputs with respect to it instead.

    Returns
    -------
    callable
        ``f(*groups)`` → list of floats, each group a sequence of floats of its size: the outputs,
        or with ``wrt`` the Jacobian's rows one after the other.  Only the operations an output
        needs are kept.
    """
    record = _Record()
    groups = [[_Symbol(record, f"x{g}_{i}") for i in range(size)] for g, size in enumerate(sizes)]
    outputs = [_atom(o) for o in build(TracingMath(), *groups)]
    needed = {o for o in outputs}
    kept = []
    for line in reversed(record.lines):  # only what an output reads, directly or through others
        if line[0] in needed:
            kept.append(line)
            needed.update(a for a in line[2] if _is_name(a))
    kept.reverse()
    body = [f"    {', '.join(s.name for s in group)}, = g{g}" for g, group in enumerate(groups) if group]
    body += [f"    {target} = {_expression(operation, atoms)}" for target, operation, atoms in kept]
    if wrt is None:
        body.append(f"    return [{', '.join(outputs)}]")
    else:
        derivatives = _Derivatives(groups[wrt])
        for line in kept:
            derivatives.line(*line)
        body += derivatives.lines
        rows = [derivatives.of.get(o, {}) if _is_name(o) else {} for o in outputs]
        body.append(f"    return [{', '.join(row.get(i, '0.0') for row in rows for i in range(sizes[wrt]))}]")
    source = f"def {name}({', '.join(f'g{g}' for g in range(len(groups)))}):\n" + "\n".join(body) + "\n"
    namespace = {f"_{k}": f for k, f in _FUNCTIONS.items()}
    exec(compile(source, f"<straight-line {name}>", "exec"), namespace)
    return namespace[name]
