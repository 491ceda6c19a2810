"""Model surgery: the corrections an answer (a parsed, whitelisted tree) makes to the
true model's ``M q̈ + r = 0``, for each kind of piece (see the package doc).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import sympy as sp

from .job import NoModel, Piece
from .models import Surgery, TrueSystem
from .words import tex

__all__ = ["surgery_of"]


def _euler_lagrange_of(dL: sp.Expr, system: TrueSystem) -> tuple[sp.Matrix, sp.Matrix]:
    """ΔM = ∂²ΔL/∂q̇∂q̇ᵀ and Δr = (∂²ΔL/∂q̇∂qᵀ) q̇ − ∂ΔL/∂q: the change of ``M q̈ + r``
    that a change ΔL of the Lagrangian makes (d/dt ∂L/∂q̇ − ∂L/∂q, Spong 6.3.6)."""
    q, v, n = system.q, system.v, system.n
    grad_v = [sp.diff(dL, vi) for vi in v]
    dM = sp.Matrix(n, n, lambda i, j: sp.diff(grad_v[i], v[j]))
    dr = sp.Matrix(
        [
            sum((sp.diff(grad_v[i], q[k]) * v[k] for k in range(n)), sp.S.Zero) - sp.diff(dL, q[i])
            for i in range(n)
        ]
    )
    return dM, dr


def _uses(value: Any, symbols: Sequence[sp.Symbol]) -> list[str]:
    free = value.free_symbols if isinstance(value, sp.Basic) else set()
    return [s.name for s in symbols if s in free]


def surgery_of(system: TrueSystem, piece: Piece, value: Any, latex: Mapping[str, str]) -> Surgery:
    """The corrections the answer ``value`` (a parsed tree) makes to the true model."""
    n = system.n
    zM, zr = sp.zeros(n, n), sp.zeros(n, 1)
    k = piece.kind

    def refuse(symbols, what: str) -> None:
        used = _uses(value, symbols)
        if used:
            names = ", ".join(tex(u, latex) for u in used)
            raise NoModel(f"{what} cannot depend on {names}, and your answer does")

    is_eq = isinstance(value, sp.Eq)
    is_matrix = isinstance(value, sp.MatrixBase)
    if k == "equation":
        if not is_eq:
            raise NoModel(
                "an equation of motion has an '=' sign; your answer is an expression, so it "
                "does not say how the system moves"
            )
        return _row_surgery(system, piece.index[0], value.lhs - value.rhs, latex)
    if is_eq:
        raise NoModel("this exercise asks for an expression, and your answer is an equation")
    if piece.whole:
        shape = (n, n) if k == "D" else (n, 1)
        if not is_matrix or value.shape != shape:
            want = "matrix" if k == "D" else "vector"
            raise NoModel(f"this exercise asks for a {want} of size {shape[0]}×{shape[1]}")
    elif is_matrix:
        raise NoModel("this exercise asks for one expression, and your answer is a matrix")
    if k == "lhs":
        i = piece.index[0]
        return _row_surgery(system, i, value - system.der.generalized_forces[i], latex)
    if k == "qdd":
        refuse(system.a, "an acceleration written out")
        return Surgery(zM, zr, qdd={piece.index[0]: value})
    true = system.true_part(piece)
    delta = value - true
    if k == "D":
        refuse((*system.v, *system.a, *system.u), "the inertia matrix D(q)")
        if piece.whole:
            sym = (delta + delta.T) / 2
            asym = None
            for i in range(n):
                for j in range(i + 1, n):
                    if sp.expand(value[i, j] - value[j, i]) != 0:
                        asym = f"$d_{{{i + 1}{j + 1}}} \\ne d_{{{j + 1}{i + 1}}}$"
                        break
                if asym:
                    break
            dM = sp.Matrix(sym)
        else:
            i, j = piece.index
            dM = sp.zeros(n, n)
            dM[i, j] = delta
            dM[j, i] = delta
            asym = None
        dL = (sp.Matrix(system.v).T * dM * sp.Matrix(system.v))[0] / 2
        M, r = _euler_lagrange_of(dL, system)
        return Surgery(M, r, lagrangian=True, asymmetric=asym)
    if k in ("T", "V", "L"):
        refuse((*system.a, *system.u), {"T": "T", "V": "V", "L": "L"}[k])
        dL = -delta if k == "V" else delta
        M, r = _euler_lagrange_of(dL, system)
        return Surgery(M, r, lagrangian=True)
    if k == "g":
        refuse((*system.v, *system.a, *system.u), "the gravity vector g(q)")
        dr = sp.Matrix(delta) if piece.whole else _unit(n, piece.index[0]) * delta
        return Surgery(zM, dr)
    if k == "tau":
        refuse(system.a, "a generalized force")
        dr = -(sp.Matrix(delta) if piece.whole else _unit(n, piece.index[0]) * delta)
        return Surgery(zM, dr)
    if k == "dL_dq":
        refuse((*system.a, *system.u), "∂L/∂q")
        return Surgery(zM, -_unit(n, piece.index[0]) * delta)
    v = system.v
    if k in ("christoffel", "christoffel_mls"):
        # Spong's c_ijk multiplies q̇_i q̇_j in equation k, the MLS Γ_ijk multiplies
        # q̇_j q̇_k in equation i; both are symmetric in the pair, which appears twice
        refuse((*system.v, *system.a, *system.u), "a Christoffel symbol")
        i, j, row = (
            (piece.index[0], piece.index[1], piece.index[2])
            if k == "christoffel"
            else (piece.index[1], piece.index[2], piece.index[0])
        )
        twice = 1 if i == j else 2
        return Surgery(zM, _unit(n, row) * (twice * delta * v[i] * v[j]))
    if k == "C":
        refuse((*system.a, *system.u), "an entry of C(q, q̇)")
        i, j = piece.index
        return Surgery(zM, _unit(n, i) * (delta * v[j]))
    raise NoModel(f"no motion is defined for a piece of kind {k!r}")


def _unit(n: int, i: int) -> sp.Matrix:
    e = sp.zeros(n, 1)
    e[i, 0] = 1
    return e


def _row_surgery(system: TrueSystem, i: int, residual: sp.Expr, latex) -> Surgery:
    """Equation i replaced by ``residual = 0``, which must be linear in q̈."""
    n = system.n
    row = sp.Matrix(1, n, lambda _, j: sp.diff(residual, system.a[j]))
    for j in range(n):
        if row[0, j].free_symbols & set(system.a):
            raise NoModel(
                f"your equation is not linear in {tex(system.a[j].name, latex)}, so it does "
                "not give one acceleration for a state: it is not an equation of motion"
            )
    if all(e == 0 for e in row):
        raise NoModel(
            "your equation has no acceleration in it, so it does not say how the system "
            "moves: it is not an equation of motion"
        )
    rest = residual.xreplace({a: 0 for a in system.a})
    return Surgery(sp.zeros(n, n), sp.zeros(n, 1), rows={i: (row, rest)})
