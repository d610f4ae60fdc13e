"""The math namespace (:mod:`gekko_tow.model.mathns`) in GEKKO's flavour."""
from __future__ import annotations


class GekkoMath:
    """Namespace that emits GEKKO expressions into model ``m``."""

    def __init__(self, m):
        self.m = m
        self.sqrt = m.sqrt
        self.tanh = m.tanh
        self.sin = m.sin
        self.cos = m.cos

    def named(self, expr):
        return self.m.Intermediate(expr)
