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

__all__ = ["collect_by", "expands_small", "is_small", "tidy"]

SMALL_OPS = 2500

SMALL_TERMS = 400
"""Most terms ``expand`` may produce in an entry of D for the small (tidied) path."""


def is_small(expr: sp.Basic, limit: int = SMALL_OPS) -> bool:
    """Whether an expression is small enough to tidy and print in full."""
    return bool(sp.count_ops(expr, visual=False) <= limit)


def expanded_terms(e: sp.Basic) -> int:
    """An upper bound on the number of terms of ``expand(e)``: sums add, products multiply.

    >>> a, b, c = sp.symbols("a b c")
    >>> expanded_terms((a + b) ** 2 * (a + c)), len(sp.expand((a + b) ** 2 * (a + c)).args)
    (8, 6)
    """
    if e.is_Add:
        return sum(expanded_terms(a) for a in e.args)
    if e.is_Mul:
        out = 1
        for a in e.args:
            out *= expanded_terms(a)
        return out
    if e.is_Pow and e.exp.is_Integer and e.exp > 0:
        return int(expanded_terms(e.base) ** int(e.exp))
    return 1


def expands_small(e: sp.Basic) -> bool:
    """Small to print *and* to expand: a compact D of a 6-link arm (short products of sums,
    MLS 4.19) counts few operations but expands to thousands of terms."""
    return expanded_terms(e) <= SMALL_TERMS and is_small(e)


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
