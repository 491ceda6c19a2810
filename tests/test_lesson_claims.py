"""Claims of the lessons, checked with the engine.

Which Coriolis matrices make Ḋ − 2C skew (lesson 07, "Why one C and not another", and
lesson 13), and what locking joint 2 does to the identifiable parameters (lesson 12).

Only C q̇ enters the equations, so C' = C + S gives the same motion iff S(q, q̇) q̇ = 0,
and Ḋ − 2C' = (Ḋ − 2C) − 2S is skew iff S is skew as well. For n = 2 a skew S is
[[0, s], [−s, 0]] and S q̇ = (s q̇₂, −s q̇₁), which vanishes for q̇ ≠ 0 only if s = 0: the
Christoffel C is the only one. For n = 3, S = k [q̇]× is skew and [q̇]× q̇ = q̇ × q̇ = 0:
a second C with both properties.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

import lagrangelab as ll


def _cross(v) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _at_random_states(expr: sp.Matrix, symbols, rng, n=5) -> list[np.ndarray]:
    f = sp.lambdify(symbols, expr, "numpy")
    return [np.array(f(*rng.uniform(-2, 2, len(symbols))), dtype=float) for _ in range(n)]


def test_three_links_have_a_second_skew_coriolis_matrix():
    der = ll.derive(ll.load_system("mls_3link"))
    qd = sp.Matrix(der.q_dot)
    D, C = der.mass_matrix, der.coriolis_matrix
    Ddot = sum((D.diff(q) * v for q, v in zip(der.q, der.q_dot, strict=True)), sp.zeros(3, 3))
    S = sp.Symbol("Ix3") * _cross(qd)  # the lesson's C' = C + I_x3 [θ̇]×
    S = S.xreplace({sp.Symbol("Ix3"): next(s for s in D.free_symbols if s.name == "Ix3")})
    C2 = C + S
    symbols = sorted((D.free_symbols | C.free_symbols | set(qd)), key=lambda s: s.name)
    rng = np.random.default_rng(0)
    for v in _at_random_states(C2 * qd - C * qd, symbols, rng):  # the same equations
        assert np.allclose(v, 0)
    for N in _at_random_states(Ddot - 2 * C2, symbols, rng):  # and still skew
        assert np.allclose(N, -N.T)
    for M in _at_random_states(C2 - C, symbols, rng):  # and a different matrix
        assert np.abs(M).max() > 1e-3


def test_two_links_have_only_the_christoffel_one():
    """A skew S with S q̇ = 0 for all q̇ is zero when n = 2 (the lesson's argument)."""
    s, a, b = sp.symbols("s a b")
    S = sp.Matrix([[0, s], [-s, 0]])
    solutions = sp.solve(list(S * sp.Matrix([a, b])), [s], dict=True)
    assert solutions == [{s: 0}]


def _stacked_rank(q2_value: float, rows: list[int]) -> int:
    """Rank of the planar elbow's base regressor stacked over random states with joint 2
    locked at ``q2_value`` (q̇₂ = q̈₂ = 0), using only the torque rows ``rows``."""
    spec = ll.load_system("planar_elbow")
    der = ll.derive(spec)
    q1, q2 = der.q
    v1, v2 = der.q_dot
    a1, a2 = der.q_ddot
    Y = der.base.Y.xreplace({q2: q2_value, v2: 0, a2: 0})
    params = {s: p.default for p in spec.parameters for s in Y.free_symbols if s.name == p.name}
    f = sp.lambdify((q1, v1, a1), Y.xreplace(params), "numpy")
    rng = np.random.default_rng(3)
    W = np.vstack([np.array(f(*rng.uniform(-2, 2, 3)), dtype=float)[rows] for _ in range(60)])
    s = np.linalg.svd(W, compute_uv=False)
    return int((s > 1e-9 * s[0]).sum())


def test_locking_joint_2_loses_rank_only_at_0_and_pi_or_with_tau1_alone():
    """Lesson 12's note: with q₂ locked the five base parameters stay identifiable from
    both torques, except at q₂ = 0 or π (rank 4); τ₁ alone sees three."""
    assert _stacked_rank(0.8, [0, 1]) == 5
    assert _stacked_rank(-1.9, [0, 1]) == 5
    assert _stacked_rank(0.0, [0, 1]) == 4
    assert _stacked_rank(float(np.pi), [0, 1]) == 4
    assert _stacked_rank(0.8, [0]) == 3
