"""Cheap, predictable trigonometric tidying for display.

Never used as a correctness check (DESIGN.md: compare by evaluating, never by simplifying).
``tidy`` expands, rewrites ``sin²x → 1 − cos²x`` and folds
``sin a sin b + cos a cos b → cos(a − b)`` (sympy's Fu rules TR5 and TR10i): enough to turn
``Jᵥᵀ Jᵥ`` of a planar arm into the textbook ``l₁² + l_c2² + 2 l₁ l_c2 cos q₂``, and ~100×
faster than ``trigsimp``.

>>> import sympy as sp
>>> q1, q2, a, b = sp.symbols("q1 q2 a b")
>>> tidy((a*sp.sin(q1) + b*sp.sin(q1 + q2))**2 + (a*sp.cos(q1) + b*sp.cos(q1 + q2))**2)
a**2 + 2*a*b*cos(q2) + b**2
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable

import sympy as sp

# `sympy.simplify.fu` the attribute is the function `fu`; the module holds the TR rules.
_fu = importlib.import_module("sympy.simplify.fu")

__all__ = ["collect_by", "is_small", "tidy"]

SMALL_OPS = 2500


def is_small(expr: sp.Basic, limit: int = SMALL_OPS) -> bool:
    """Whether an expression is small enough to tidy and print in full."""
    return sp.count_ops(expr, visual=False) <= limit


def tidy(expr: sp.Expr) -> sp.Expr:
    """Expand and fold the Pythagorean and angle-difference identities (see module doc)."""
    e = sp.expand(expr)
    if not e.has(sp.sin, sp.cos):
        return e
    e = _fu.TR10i(_fu.TR5(e))
    return sp.expand(e)


def collect_by(expr: sp.Expr, symbols: Iterable[sp.Symbol]) -> sp.Expr:
    """Group terms by the given symbols (masses), as a textbook writes ``m₂(l₁² + …)``."""
    syms = [s for s in symbols if expr.has(s)]
    return sp.collect(expr, syms) if syms else expr
