"""The action ``S[q] = ∫ L(q, q̇) dt`` and its first two variations, symbolically.

Hamilton's principle (lecture L9, "The Principle of Stationary Action"): the motion between
two instants makes ``S`` stationary among all paths with the same end points. Perturb the
path by ``ε δ(t)`` with ``δ(t₁) = δ(t₂) = 0``; then

* the **first variation**
  ``dS/dε|₀ = ∫ (∂L/∂q · δ + ∂L/∂q̇ · δ̇) dt = −∫ (d/dt ∂L/∂q̇ − ∂L/∂q) · δ dt``
  (integrating by parts; the boundary term vanishes with δ) is zero for every δ exactly
  when the Euler–Lagrange equations hold;
* the **second variation**
  ``d²S/dε²|₀ = ∫ (δᵀ L_qq δ + 2 δᵀ L_qq̇ δ̇ + δ̇ᵀ L_q̇q̇ δ̇) dt``
  decides whether the stationary point is a minimum (positive for every δ) or a saddle.
  ``L_q̇q̇ = D(q)`` is positive definite, so short paths are minima; the ``L_qq`` term can
  win for long, slow perturbations (Jacobi's conjugate points; Gelfand & Fomin §26).

:func:`action_terms` returns the derivatives the numeric stage needs (``numeric.action``
compiles them); :func:`second_variation_integrand` writes the integrand with symbols δ, δ̇
for display.

>>> from lagrangelab.systems import load_system
>>> from lagrangelab.mechanics.lagrange import derive
>>> terms = action_terms(derive(load_system("inverted_pendulum"), cache=False))
>>> terms.L_vv, terms.L_qq
(Matrix([[l**2*m]]), Matrix([[g*l*m*cos(theta)]]))
>>> second_variation_integrand(terms)
delta**2*g*l*m*cos(theta) + delta_dot**2*l**2*m
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from .results import Derivation

__all__ = ["ActionTerms", "action_terms", "perturbation_symbols", "second_variation_integrand"]


@dataclass(frozen=True)
class ActionTerms:
    """``L`` and its first and second partial derivatives in ``(q, q̇)``.

    ``dL_dq[i] = ∂L/∂q_i``, ``dL_dqdot[i] = ∂L/∂q̇_i`` (n×1); the Hessian blocks are n×n
    with ``L_qq[i, j] = ∂²L/∂q_i∂q_j``, ``L_qv[i, j] = ∂²L/∂q_i∂q̇_j``,
    ``L_vv[i, j] = ∂²L/∂q̇_i∂q̇_j``.
    """

    q: tuple[sp.Symbol, ...]
    q_dot: tuple[sp.Symbol, ...]
    lagrangian: sp.Expr
    dL_dq: sp.ImmutableMatrix
    dL_dqdot: sp.ImmutableMatrix
    L_qq: sp.ImmutableMatrix
    L_qv: sp.ImmutableMatrix
    L_vv: sp.ImmutableMatrix


def action_terms(der: Derivation) -> ActionTerms:
    """The derivatives of ``L = T − V`` the action and its variations need.

    Only for systems described by coordinates and their rates (not the free body, whose
    velocities are a body twist).
    """
    if der.spec.kind != "lagrangian":
        raise ValueError(f"{der.spec.id}: the action needs L(q, q̇) in coordinates and rates")
    q, v = tuple(der.q), tuple(der.q_dot)
    L = der.lagrangian
    Lq = sp.ImmutableMatrix(der.dL_dq)
    Lv = sp.ImmutableMatrix(der.dL_dqdot)
    n = len(q)
    # Hessian blocks by differentiating the first derivatives once more (they are the
    # derivation's own ∂L/∂q and ∂L/∂q̇, so no expression is differentiated twice over)
    Lqq = sp.ImmutableMatrix(n, n, lambda i, j: sp.diff(Lq[i], q[j]))
    Lqv = sp.ImmutableMatrix(n, n, lambda i, j: sp.diff(Lq[i], v[j]))
    Lvv = sp.ImmutableMatrix(n, n, lambda i, j: sp.diff(Lv[i], v[j]))
    return ActionTerms(q, v, L, Lq, Lv, Lqq, Lqv, Lvv)


def perturbation_symbols(
    q: Sequence[sp.Symbol],
) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
    """Symbols ``δ_i`` and ``δ̇_i`` for the coordinates ``q`` (named ``delta`` and
    ``delta_dot`` for one coordinate, ``delta_<q>`` and ``delta_<q>_dot`` otherwise)."""
    if len(q) == 1:
        return (sp.Symbol("delta"),), (sp.Symbol("delta_dot"),)
    d = tuple(sp.Symbol(f"delta_{s.name}") for s in q)
    dd = tuple(sp.Symbol(f"delta_{s.name}_dot") for s in q)
    return d, dd


def second_variation_integrand(terms: ActionTerms) -> sp.Expr:
    """``δᵀ L_qq δ + 2 δᵀ L_qq̇ δ̇ + δ̇ᵀ L_q̇q̇ δ̇`` in the symbols of
    :func:`perturbation_symbols` (its integral over the time span is ``d²S/dε²`` at 0)."""
    d, dd = perturbation_symbols(terms.q)
    dv, ddv = sp.Matrix(d), sp.Matrix(dd)
    form = dv.T * terms.L_qq * dv + 2 * dv.T * terms.L_qv * ddv + ddv.T * terms.L_vv * ddv
    return sp.expand(form[0, 0])
