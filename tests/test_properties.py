"""Invariant tests (hypothesis) on every Lagrangian built-in system.

At random states and random parameters inside their declared ranges:
D(q) symmetric positive definite, Ḋ − 2C skew-symmetric (Spong Theorem 6.3.1, so
xᵀ(Ḋ − 2C)x = 0), the regressor reproduces τ (Y θ = τ), the base parameters too, and the
Euler–Lagrange residual vanishes. Evaluated in float64 through ``lambdify``.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import lagrangelab as ll
from lagrangelab.mechanics.lagrange import ddt

SMALL = [
    "falling_mass",
    "inverted_pendulum",
    "cartpole",
    "cartesian2",
    "planar_elbow",
    "planar_elbow_remote",
    "mls_3link",
]

_models: dict = {}


def model(system_id: str):
    """Numeric functions of (state, params) for the quantities under test."""
    if system_id in _models:
        return _models[system_id]
    spec = ll.load_system(system_id)
    der = ll.derive(spec, cache=False)
    q, qd, qdd = spec.q, spec.q_dot, spec.q_ddot
    args = (*q, *qd, *qdd, *spec.params)
    n = spec.n
    Ddot = sp.zeros(n, n)
    for i in range(n):
        Ddot += der.mass_matrix.diff(q[i]) * qd[i]
    el = sp.Matrix(
        [
            ddt(sp.diff(der.lagrangian, v), q, qd, qdd) - sp.diff(der.lagrangian, s)
            for v, s in zip(qd, q, strict=True)
        ]
    )
    f = {
        "D": sp.lambdify(args, der.mass_matrix),
        "N": sp.lambdify(args, Ddot - 2 * der.coriolis_matrix),
        "lhs": sp.lambdify(args, der.equations),
        "el": sp.lambdify(args, el),
        "Ytheta": sp.lambdify(args, der.regressor.Y * sp.Matrix(der.regressor.theta)),
        "Ybase": sp.lambdify(args, der.base.Y * sp.Matrix(der.base.theta)),
    }
    _models[system_id] = (spec, f)
    return spec, f


def draw_params(spec, data):
    out = []
    for p in spec.parameters:
        lo = max(p.min, 0.05 * p.max) if p.positive else p.min
        out.append(data.draw(st.floats(lo, p.max, allow_nan=False)))
    return out


@pytest.mark.parametrize("system_id", SMALL)
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_invariants_at_random_states(system_id, data):
    spec, f = model(system_id)
    n = spec.n
    state = data.draw(st.lists(st.floats(-3, 3), min_size=3 * n, max_size=3 * n))
    params = draw_params(spec, data)
    args = (*state, *params)
    D = np.asarray(f["D"](*args), float)
    assert np.allclose(D, D.T)
    assert np.all(np.linalg.eigvalsh(D) > 0), "D(q) must be positive definite"
    N = np.asarray(f["N"](*args), float)
    scale = 1 + np.abs(N).max()
    assert np.allclose(N + N.T, 0, atol=1e-10 * scale), "Ḋ − 2C must be skew-symmetric"
    x = np.asarray(state[:n])
    assert abs(x @ N @ x) < 1e-9 * scale * (1 + x @ x)
    lhs = np.asarray(f["lhs"](*args), float).ravel()
    tol = 1e-9 * (1 + np.abs(lhs).max())
    assert np.allclose(np.asarray(f["el"](*args), float).ravel(), lhs, atol=tol)
    assert np.allclose(np.asarray(f["Ytheta"](*args), float).ravel(), lhs, atol=tol)
    assert np.allclose(np.asarray(f["Ybase"](*args), float).ravel(), lhs, atol=tol)


@pytest.mark.parametrize("system_id", SMALL)
def test_every_check_passes(system_id):
    der = ll.derive(ll.load_system(system_id), cache=False)
    failed = {k: c.method for k, c in der.checks.items() if not c.ok}
    assert not failed


def test_checks_catch_a_wrong_coriolis_matrix():
    """The skew-symmetry check can fail: a C that is not built from Christoffel symbols."""
    from lagrangelab.mechanics.properties import run_checks

    spec = ll.load_system("planar_elbow")
    der = ll.derive(spec, cache=False)
    q = spec.q
    dD = [der.mass_matrix.diff(s) for s in q]
    el = der.ddt_dL_dqdot - der.dL_dq
    C = sp.Matrix(der.coriolis_matrix)
    # Another factorisation of the same C q̇ would keep the EL residual zero but break
    # skew-symmetry: move the q̇1 q̇2 term of row 1 entirely onto column 2.
    h = -S("m2") * S("l1") * S("lc2") * sp.sin(q[1])
    q1d, q2d = spec.q_dot
    C_bad = sp.Matrix([[0, 2 * h * q1d + h * q2d], [-h * q1d, 0]])
    assert sp.expand((C_bad - C) * sp.Matrix(spec.q_dot)) == sp.zeros(2, 1)
    checks = run_checks(spec, der.mass_matrix, C_bad, der.gravity, dD, el, True)
    assert checks["euler_lagrange_residual"].ok
    assert not checks["skew_symmetry"].ok


def S(name):
    return sp.Symbol(name)
