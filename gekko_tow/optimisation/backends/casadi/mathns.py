"""The math namespace (:mod:`gekko_tow.model.mathns`) in CasADi's flavour: the shared forces
emit CasADi SX expressions, so the compiled back end has no copy of any force."""
from __future__ import annotations

import casadi as ca


class CasadiMath:
    """Namespace for CasADi symbols; ``named`` is the identity (SX shares sub-expressions by itself)."""

    sqrt = staticmethod(ca.sqrt)
    tanh = staticmethod(ca.tanh)
    sin = staticmethod(ca.sin)
    cos = staticmethod(ca.cos)

    def named(self, expr):
        return expr


CASADI = CasadiMath()
