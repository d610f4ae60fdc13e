"""A small math namespace so the physics is written once.

The force functions in :mod:`gekko_tow.model.forces` take a namespace ``ns`` and
3-vectors as plain tuples of scalars.  With :class:`NumpyMath` the scalars are
floats or numpy arrays (vectorised over states or time).  Each optimisation
back end brings its own namespace with the same five members (``sqrt``,
``tanh``, ``sin``, ``cos``, ``named``): GEKKO's emits APM expressions and
Intermediates, CasADi's symbolic expressions.
"""
from __future__ import annotations

import math
from typing import Any, Tuple

import numpy as np

Vec = Tuple[Any, Any, Any]


class NumpyMath:
    """Namespace for numerical evaluation (floats or numpy arrays)."""

    sqrt = staticmethod(np.sqrt)
    tanh = staticmethod(np.tanh)
    sin = staticmethod(np.sin)
    cos = staticmethod(np.cos)

    def named(self, expr):
        return expr


class ScalarMath(NumpyMath):
    """Namespace for plain Python floats: the integrator's hot path, several times
    faster than numpy scalars."""

    sqrt = staticmethod(math.sqrt)
    tanh = staticmethod(math.tanh)
    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)


NUMPY = NumpyMath()
SCALAR = ScalarMath()


def add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(k, a: Vec) -> Vec:
    return (k * a[0], k * a[1], k * a[2])


def dot(a: Vec, b: Vec):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


def smooth_norm(ns, a: Vec, eps: float):
    """‖a‖ guarded as sqrt(a·a + eps²): finite, differentiable, never zero."""
    return ns.sqrt(dot(a, a) + eps * eps)


def named_vec(ns, a: Vec) -> Vec:
    return tuple(ns.named(c) for c in a)
