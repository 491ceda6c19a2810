"""Polynomials on the unit sphere |𝐪| = 1: the exact algebra the free body's identities are
checked in (a remainder modulo ``qw² + qx² + qy² + qz² − 1``, not a simplification: it is
unique), with the few matrix operations the derivation needs on ring elements.

>>> import sympy as sp
>>> qw, qx, qy, qz = sp.symbols("qw qx qy qz")
>>> P = UnitQuaternionRing([], [qw, qx, qy, qz])
>>> P.reduce(P(qw**2 + qx**2 + qy**2 + qz**2)) == P.ring.one
True
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from typing import Any

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.orderings import lex
from sympy.polys.rings import ring

__all__ = [
    "PolyElement",
    "UnitQuaternionRing",
    "cross",
    "is_zero",
    "matmul",
    "matvec",
    "random_unit_quaternion",
    "to_matrix",
    "transpose",
]

PolyElement = Any
"""An element of sympy's sparse polynomial ring (sympy ships no types for it)."""


class UnitQuaternionRing:
    """Polynomials in the pose, velocities and parameters (sympy's sparse ring, lex with qw
    first). ``reduce`` is the remainder modulo ``|𝐪|² − 1``: its leading term is qw², so the
    remainder has degree ≤ 1 in qw and is unique — two polynomials agree on the unit sphere
    iff their remainders are equal. Much faster than ``expand`` on expressions."""

    def __init__(self, symbols: Sequence[sp.Symbol], quat: Sequence[sp.Symbol]) -> None:
        order = [*quat, *(s for s in symbols if s not in quat)]
        self.ring, *gens = ring(order, QQ, lex)
        self.gen = dict(zip(order, gens, strict=True))
        w, x, y, z = (self.gen[s] for s in quat)
        self.unit = w**2 + x**2 + y**2 + z**2 - 1

    def __call__(self, expr: sp.Basic | int) -> PolyElement:
        return self.ring.from_expr(sp.sympify(expr))

    def reduce(self, p: PolyElement) -> PolyElement:
        return p.rem([self.unit])


def matmul(
    A: Sequence[Sequence[PolyElement]], B: Sequence[Sequence[PolyElement]]
) -> list[list[PolyElement]]:
    return [
        [sum((A[i][k] * B[k][j] for k in range(len(B))), 0 * A[0][0]) for j in range(len(B[0]))]
        for i in range(len(A))
    ]


def matvec(A: Sequence[Sequence[PolyElement]], v: Sequence[PolyElement]) -> list[PolyElement]:
    return [sum((A[i][k] * v[k] for k in range(len(v))), 0 * A[0][0]) for i in range(len(A))]


def transpose(A: Sequence[Sequence[PolyElement]]) -> list[list[PolyElement]]:
    return [list(r) for r in zip(*A, strict=True)]


def cross(a: Sequence[PolyElement], b: Sequence[PolyElement]) -> list[PolyElement]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def to_matrix(A: Sequence[Any]) -> sp.Matrix:
    """A vector or a matrix (a list of rows) of ring elements as a sympy Matrix."""
    if A and isinstance(A[0], list):
        return sp.Matrix([[e.as_expr() for e in row] for row in A])
    return sp.Matrix([e.as_expr() for e in A])


def is_zero(M: sp.Matrix) -> bool:
    return all(sp.expand(e) == 0 for e in M)


def random_unit_quaternion(rng: random.Random) -> tuple[sp.Rational, ...]:
    """An exact rational point of S³ (inverse stereographic projection of a rational a, b, c):
    evaluating at it keeps identities that hold on |𝐪| = 1 exact, with no rounding."""
    a, b, c = (sp.Rational(rng.randint(-9, 9), rng.randint(1, 9)) for _ in range(3))
    s = a**2 + b**2 + c**2
    return ((1 - s) / (1 + s), 2 * a / (1 + s), 2 * b / (1 + s), 2 * c / (1 + s))
