"""A unique form of trigonometric polynomials, so that equality is a comparison of keys.

>>> q2, q3 = sp.symbols("q2 q3")
>>> nf = trig_normal_form(sp.sin(q2 + q3) ** 2, (q2, q3))
>>> nf == trig_normal_form(1 - sp.cos(q2 + q3) ** 2, (q2, q3))
True
>>> nf[(1, 1), (1, 1)]   # the coefficient of s2 s3 c2 c3 (s- and c-exponents)
2
"""

from __future__ import annotations

from collections.abc import Sequence
from math import comb
from typing import Any

import sympy as sp

__all__ = ["trig_normal_form"]


Exponents = tuple[tuple[int, ...], tuple[int, ...]]
"""``(a, b)``: the exponents of the sines and of the cosines, in the order of the angles."""


def trig_normal_form(expr: sp.Expr, angles: Sequence[sp.Symbol]) -> dict[Exponents, sp.Expr]:
    """``expr`` as ``Σ coeff · Π s_i^a_i c_i^b_i`` with every ``a_i ∈ {0, 1}``.

    ``sin`` and ``cos`` of sums of ``angles`` are expanded, ``s_i² = 1 − c_i²`` applied; the
    result maps ``(a, b)`` (exponent tuples, in the order of ``angles``) to the coefficient,
    a polynomial in the remaining symbols. Two trigonometric polynomials are equal iff
    their normal forms are equal.
    """
    n = len(angles)
    s = sp.symbols(f"_s0:{n}")
    c = sp.symbols(f"_c0:{n}")
    to_sc = {sp.cos(a): c[k] for k, a in enumerate(angles)}
    to_sc.update({sp.sin(a): s[k] for k, a in enumerate(angles)})
    reps = {}
    for atom in expr.atoms(sp.sin, sp.cos):
        if not atom.has(*angles):
            continue
        reps[atom] = sp.expand_trig(atom).xreplace(to_sc)
    e = sp.sympify(expr).xreplace(reps)
    if e.has(*angles):
        raise ValueError("the expression has angles outside sin/cos of sums")
    others = sorted(e.free_symbols - set(s) - set(c), key=str)
    poly = sp.Poly(e, *s, *c, *others, domain="QQ")
    acc: dict[Exponents, dict[tuple[int, ...], Any]] = {}
    for mon, coef in poly.terms():
        se, ce, pe = list(mon[:n]), list(mon[n : 2 * n]), mon[2 * n :]
        parts = {tuple([0] * n): coef}  # c-exponents to add → coefficient
        for i in range(n):
            m, se[i] = divmod(se[i], 2)
            if m:  # s^(2m) = (1 − c²)^m
                new: dict[tuple[int, ...], Any] = {}
                for add, cf in parts.items():
                    for k in range(m + 1):
                        a = list(add)
                        a[i] += 2 * k
                        new[tuple(a)] = new.get(tuple(a), 0) + cf * comb(m, k) * (-1) ** k
                parts = new
        for add, cf in parts.items():
            key = (tuple(se), tuple(x + y for x, y in zip(ce, add, strict=True)))
            bucket = acc.setdefault(key, {})
            bucket[pe] = bucket.get(pe, 0) + cf
    out = {}
    for key, bucket in acc.items():
        coeff = sp.Add(
            *(
                sp.Rational(cf) * sp.Mul(*(o**k for o, k in zip(others, pe, strict=True)))
                for pe, cf in bucket.items()
                if cf != 0
            )
        )
        if coeff != 0:
            out[key] = coeff
    return out
