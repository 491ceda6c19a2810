"""Two methods, one answer: Lagrange's ``τ = D q̈ + C q̇ + g`` against recursive Newton–Euler.

The Lagrangian side is the symbolic derivation evaluated numerically; the Newton–Euler
side (:mod:`lagrangelab.mechanics.newton_euler`) propagates velocities, accelerations and
forces through the links in float64 and never forms D, C or g. They must agree at random
states, for the default parameters and for perturbed ones. The planar elbow and the
Cartesian arm, rebuilt as chains in the three descriptions (standard DH, modified DH,
product of exponentials), must give the same D as the hand-written systems.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from lagrangelab.mechanics.kinematics import (
    DH,
    Chain,
    Link,
    ModifiedDH,
    Screw,
    mass_matrix_body_jacobians,
    trans,
)
from lagrangelab.mechanics.newton_euler import (
    gravity_torque,
    mass_matrix_rnea,
    numeric_chain,
    rnea,
)
from lagrangelab.mechanics.properties import evaluate_many


def lagrange_tau(der, q, qd, qdd, params) -> np.ndarray:
    """``D q̈ + C q̇ + g`` of a derivation at one state (float64)."""
    spec = der.spec
    state = zip((*spec.q, *spec.q_dot, *spec.q_ddot), (*q, *qd, *qdd), strict=True)
    vals = {s: [v] for s, v in state}
    vals |= {sp.Symbol(k): [v] for k, v in params.items()}
    return evaluate_many(list(der.equations), vals)[:, 0]


def mass_matrix_at(der, q, params) -> np.ndarray:
    spec = der.spec
    vals = {s: [v] for s, v in zip(spec.q, q, strict=True)}
    vals |= {sp.Symbol(k): [v] for k, v in params.items()}
    return evaluate_many(list(der.mass_matrix), vals)[:, 0].reshape(spec.n, spec.n)


def perturbed(spec, rng) -> dict[str, float]:
    """Every parameter moved inside its range (zeros too: products of inertia, COM offsets)."""
    out = {}
    for p in spec.parameters:
        span = p.max - p.min
        v = p.default * rng.uniform(0.7, 1.3) + rng.uniform(-0.02, 0.02) * span
        lo = max(p.min, 1e-3 * p.max) if p.positive else p.min
        out[p.name] = float(np.clip(v, lo, p.max))
    return out


def assert_close(a, b, rtol=1e-9):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.allclose(a, b, rtol=rtol, atol=rtol * (1 + np.abs(b).max())), (a, b)


@pytest.mark.parametrize("system_id", ["mls_3link", "puma560"])
@pytest.mark.parametrize("which", ["default", "perturbed"])
def test_lagrange_equals_newton_euler_at_random_states(derived, system_id, which):
    der = derived(system_id)
    spec = der.spec
    rng = np.random.default_rng(2024 if which == "default" else 7)
    params = spec.defaults() if which == "default" else perturbed(spec, rng)
    nc = numeric_chain(spec.chain, params)
    for _ in range(4):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, (3, spec.n))
        assert_close(rnea(nc, q, qd, qdd, params), lagrange_tau(der, q, qd, qdd, params))


@pytest.mark.parametrize("system_id", ["mls_3link", "puma560"])
def test_mass_matrix_columns_from_newton_euler(derived, system_id):
    """``D e_j = RNEA(q, 0, e_j)`` without gravity (Walker & Orin's method 1)."""
    der = derived(system_id)
    params = der.spec.defaults()
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, der.spec.n)
        assert_close(mass_matrix_rnea(der.spec.chain, q, params), mass_matrix_at(der, q, params))


# --- the planar elbow (Spong 6.4.2) as a chain, three ways -------------------------------
q1, q2 = sp.symbols("q1 q2")
m1, m2, l1, l2, lc1, lc2, I1, I2 = sp.symbols("m1 m2 l1 l2 lc1 lc2 I1 I2")


def elbow_chain(convention: str) -> Chain:
    """Link frames: DH at the distal ends, modified DH at the joints, PoE at the COMs."""
    J1, J2 = sp.diag(0, 0, I1), sp.diag(0, 0, I2)
    if convention == "dh":
        links = (
            Link.of(DH(a=l1), mass=m1, com=(lc1 - l1, 0, 0), inertia=J1),
            Link.of(DH(a=l2), mass=m2, com=(lc2 - l2, 0, 0), inertia=J2),
        )
    elif convention == "mdh":
        links = (
            Link.of(ModifiedDH(), mass=m1, com=(lc1, 0, 0), inertia=J1),
            Link.of(ModifiedDH(a=l1), mass=m2, com=(lc2, 0, 0), inertia=J2),
        )
    else:
        links = (
            Link.of(Screw.of((0, 0, 1), (0, 0, 0), trans(lc1, 0, 0)), mass=m1, inertia=J1),
            Link.of(Screw.of((0, 0, 1), (l1, 0, 0), trans(l1 + lc2, 0, 0)), mass=m2, inertia=J2),
        )
    return Chain((q1, q2), links)


@pytest.mark.parametrize("convention", ["dh", "mdh", "poe"])
def test_planar_elbow_as_a_chain_has_spongs_inertia_matrix(derived, convention):
    der = derived("planar_elbow")
    D = mass_matrix_body_jacobians(elbow_chain(convention))
    for a, b in zip(D, der.mass_matrix, strict=True):
        assert sp.simplify(a - b) == 0


@pytest.mark.parametrize("convention", ["dh", "mdh", "poe"])
def test_planar_elbow_newton_euler_equals_its_lagrange_equations(derived, convention):
    der = derived("planar_elbow")
    params = der.spec.defaults()
    nc = numeric_chain(elbow_chain(convention), params)
    rng = np.random.default_rng(11)
    for _ in range(4):
        q, qd, qdd = rng.uniform(-3, 3, (3, 2))
        tau = rnea(nc, q, qd, qdd, gravity=(0.0, -params["g"], 0.0))  # gravity −y here
        assert_close(tau, lagrange_tau(der, q, qd, qdd, params))


# --- prismatic joints: the Cartesian arm (Spong 6.4.1) ------------------------------------
def cartesian_chain(convention: str) -> Chain:
    """q1 slides up (+z), q2 along +x on link 1; point masses."""
    a, b = sp.symbols("m1 m2")
    c1, c2 = sp.symbols("q1 q2")
    if convention == "dh":  # z1 = +x0: θ1 = π/2 then α1 = π/2
        links = (Link(DH(theta=sp.pi / 2, alpha=sp.pi / 2), "P", a), Link(DH(), "P", b))
    else:
        links = (Link(Screw.of((0, 0, 1)), "P", a), Link(Screw.of((1, 0, 0)), "P", b))
    return Chain((c1, c2), links)


@pytest.mark.parametrize("convention", ["dh", "poe"])
def test_cartesian_arm_prismatic_joints_both_methods(derived, convention):
    der = derived("cartesian2")
    chain = cartesian_chain(convention)
    D = mass_matrix_body_jacobians(chain)
    assert sp.simplify(D - der.mass_matrix) == sp.zeros(2, 2)
    params = der.spec.defaults()
    nc = numeric_chain(chain, params)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, qd, qdd = rng.uniform(-2, 2, (3, 2))
        assert_close(rnea(nc, q, qd, qdd, params), lagrange_tau(der, q, qd, qdd, params))
    m1_, m2_, g_ = params["m1"], params["m2"], params["g"]
    assert_close(gravity_torque(nc, [0.3, -0.2], params), [(m1_ + m2_) * g_, 0.0])


def test_armature_adds_to_the_diagonal_only():
    """``τ_i`` gains ``J_a q̈_i``: no velocity or gravity term (the reflected rotor inertia)."""
    q, m, l, Ja = sp.symbols("q m l Ja")
    chain = Chain((q,), (Link(DH(a=l), mass=m, armature=Ja),))
    assert sp.expand(mass_matrix_body_jacobians(chain)[0, 0]) == Ja + l**2 * m
    nc = numeric_chain(chain, {"m": 2.0, "l": 0.5, "Ja": 0.3})
    base = rnea(nc, [0.4], [1.0], [0.0], gravity=(0, 0, 0))
    assert_close(rnea(nc, [0.4], [1.0], [2.0], gravity=(0, 0, 0)) - base, [2.0 * (0.5 + 0.3)])
