"""The PUMA 560 (Corke's standard-DH model): kinematics, D, g and Ḋ − 2C, checked numerically.

Its expressions are far too large to compare symbolically, so every property is checked by
evaluation: D symmetric positive definite at random q, the motors' J_m G² on D's diagonal,
the gravity torque at ``qz`` and ``qr`` against finite differences of V and against
Newton–Euler with q̇ = q̈ = 0 (and Corke's ``gravload(qz)``), Ḋ − 2C skew-symmetric at random
states with Ḋ from finite differences of D along q̇, and the zero-pose frame positions.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.mechanics.kinematics import link_frames
from lagrangelab.mechanics.newton_euler import (
    forward_kinematics,
    gravity_torque,
    numeric_chain,
    potential_energy,
)
from lagrangelab.mechanics.properties import evaluate_many
from lagrangelab.systems.puma560 import data

pytestmark = pytest.mark.slow  # the PUMA 560: a cold derivation of tens of seconds

QZ = np.zeros(6)
QR = np.array([0.0, np.pi / 2, -np.pi / 2, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def der(derived):
    return derived("puma560")  # once per run, shared with the other PUMA tests


@pytest.fixture(scope="module")
def params():
    return ll.load_system("puma560").defaults()


def at(M, spec, params, q, qd=None):
    """Entries of a sympy matrix at one or more states (float64), shaped (points, rows, cols)."""
    q = np.atleast_2d(q)
    k = len(q)
    vals = {s: q[:, i] for i, s in enumerate(spec.q)}
    if qd is not None:
        qd = np.atleast_2d(qd)
        vals |= {s: qd[:, i] for i, s in enumerate(spec.q_dot)}
    vals |= {sp.Symbol(n): np.full(k, v) for n, v in params.items()}
    out = evaluate_many(list(M), vals)
    return out.T.reshape(k, M.rows, M.cols)


def test_puma560_takes_the_large_path_and_its_checks_pass(der):
    # the large path (no expansion, no symbolic regressor): bench/derive.py times it
    assert not der.small
    assert der.regressor is None
    failed = {k: c.method for k, c in der.checks.items() if not c.ok}
    assert not failed


def test_puma560_mass_matrix_symmetric_positive_definite(der, params):
    rng = np.random.default_rng(0)
    Q = rng.uniform(-np.pi, np.pi, (20, 6))
    for D in at(der.mass_matrix, der.spec, params, Q):
        assert np.allclose(D, D.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(D).min() > 0


def test_puma560_mass_matrix_includes_the_motor_armature(der, params):
    """D(q) = D_links(q) + diag(J_m G²): set every J_m to 0 and the diagonal drops by J_m G²."""
    no_motors = params | {f"Jm{i}": 0.0 for i in range(1, 7)}
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, (5, 6))
    with_m = at(der.mass_matrix, der.spec, params, Q)
    without = at(der.mass_matrix, der.spec, no_motors, Q)
    armature = np.diag([params[f"Jm{i}"] * params[f"G{i}"] ** 2 for i in range(1, 7)])
    for a, b in zip(with_m, without, strict=True):
        assert np.allclose(a - b, armature, rtol=1e-12, atol=1e-12)
    # the reflected rotor inertia is large: J_m1 G1² = 0.0002 · 62.6111² ≈ 0.784 kg m²
    assert armature[0, 0] == pytest.approx(0.784, abs=1e-3)


@pytest.mark.parametrize("name, q", [("qz", QZ), ("qr", QR)])
def test_puma560_gravity_torque_three_ways(der, params, name, q):
    g_lagrange = at(der.gravity, der.spec, params, q)[0, :, 0]
    nc = numeric_chain(der.spec.chain, params)
    g_rnea = gravity_torque(nc, q, params)  # RNEA with q̇ = q̈ = 0
    h = 1e-6  # central differences of V from the numeric forward kinematics
    g_fd = np.array(
        [
            (potential_energy(nc, q + h * e, params) - potential_energy(nc, q - h * e, params))
            / (2 * h)
            for e in np.eye(6)
        ]
    )
    assert np.allclose(g_lagrange, g_rnea, atol=1e-10)
    assert np.allclose(g_lagrange, g_fd, atol=1e-6)


def test_puma560_gravity_load_at_qz_as_corkes_toolbox(der, params):
    """Corke's ``p560.gravload(qz)`` gives (0, 37.4837, 0.2489, 0, 0, 0) N m: at qz the upper
    arm is horizontal, so joint 2 carries Σ m_i g x_i and joint 3 the forearm's share."""
    g = at(der.gravity, der.spec, params, QZ)[0, :, 0]
    assert np.allclose(g, [0, 37.4837, 0.2489, 0, 0, 0], atol=5e-4)
    # at qr the arm stands vertical: only the small COM offsets leave a torque
    g_r = at(der.gravity, der.spec, params, QR)[0, :, 0]
    assert np.abs(g_r).max() < 0.2 * np.abs(g).max()


def test_puma560_ddot_minus_2c_is_skew_symmetric(der, params):
    """N = Ḋ − 2C with Ḋ = (D(q + h q̇) − D(q − h q̇)) / 2h: N + Nᵀ = 0 and xᵀ N x = 0."""
    spec = der.spec
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(4):
        q, qd = rng.uniform(-np.pi, np.pi, (2, 6))
        Dp, Dm = at(der.mass_matrix, spec, params, np.vstack([q + h * qd, q - h * qd]))
        Ddot = (Dp - Dm) / (2 * h)
        C = at(der.coriolis_matrix, spec, params, q, qd)[0]
        N = Ddot - 2 * C
        scale = np.abs(Ddot).max() + np.abs(C).max()
        assert np.abs(N + N.T).max() < 1e-6 * scale
        x = rng.normal(size=6)
        assert abs(x @ N @ x) < 1e-6 * scale * (x @ x)
        # and C is not skew itself (the test can fail): C q̇ carries real forces
        assert np.abs(C + C.T).max() > 1e-3 * scale


def test_puma560_zero_pose_frames_from_standard_dh(params):
    """At qz: the upper arm along +x (a2), the shoulder offset d3 along −y, the forearm up
    (d4); the wrist centre at (a2 + a3, −d3, d1 + d4) = (0.4521, −0.15005, 1.10363)."""
    spec = ll.load_system("puma560")
    d1, a2, a3, d3, d4 = (params[k] for k in ("d1", "a2", "a3", "d3", "d4"))
    expected_origins = [
        (0, 0, d1),
        (a2, 0, d1),
        (a2 + a3, -d3, d1),
        (a2 + a3, -d3, d1 + d4),
        (a2 + a3, -d3, d1 + d4),
        (a2 + a3, -d3, d1 + d4),
    ]
    subs = {s: 0 for s in spec.q} | {sp.Symbol(k): v for k, v in params.items()}
    frames = link_frames(spec.chain)
    numeric, z, o = forward_kinematics(numeric_chain(spec.chain, params), QZ)
    for i, p in enumerate(expected_origins):
        assert np.allclose(np.array(frames[i][:3, 3].subs(subs), float).ravel(), p)
        assert np.allclose(numeric[i, :3, 3], p)
    assert np.allclose(numeric[3, :3, 3], (0.4521, -0.15005, 1.10363), atol=1e-6)
    # joint axes at qz: z0 up (waist), z1 = z2 = −y (shoulder, elbow), z3 = z5 up, z4 = −y
    assert np.allclose(
        z, [[0, 0, 1], [0, -1, 0], [0, -1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1]], atol=1e-12
    )
    # qr, the "ready" pose: everything straight up above the waist
    numeric_r, _, _ = forward_kinematics(numeric_chain(spec.chain, params), QR)
    assert np.allclose(numeric_r[5, :3, 3], (a3, -d3, d1 + a2 + d4))


def test_puma560_parameters_from_the_data_file():
    spec = ll.load_system("puma560")
    dh = data()["standard_dh"]
    p = spec.defaults()
    assert [c.name for c in spec.coordinates] == [f"q{i}" for i in range(1, 7)]
    assert [u.name for u in spec.inputs] == [f"tau{i}" for i in range(1, 7)]
    assert (p["d1"], p["a2"], p["a3"], p["d3"], p["d4"]) == (
        dh["d"][0],
        dh["a"][1],
        dh["a"][2],
        dh["d"][2],
        dh["d"][3],
    )
    for i in range(1, 7):
        assert p[f"m{i}"] == dh["mass"][i - 1]
        assert [p[f"r{a}{i}"] for a in "xyz"] == dh["com_in_link_frame"][i - 1]
        assert p[f"G{i}"] == dh["gear_ratio_G"][i - 1]
        assert p[f"Jm{i}"] == dh["motor_inertia_Jm"][i - 1]
    assert p["g"] == 9.81
    for par in spec.parameters:
        assert par.min <= par.default <= par.max
    assert spec.parameter("m1").default == 0.0 and not spec.parameter("m1").positive
    # α is exact (sympy.pi/2), so cos α = 0 cancels terms instead of leaving 6e-17
    assert spec.chain.links[0].joint.alpha == sp.pi / 2
