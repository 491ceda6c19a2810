"""Golden tests: the Murray–Li–Sastry three-link elbow arm (MLS Example 4.3, Lecture L9).

The lecture's printed inertia matrix M11…M33, its ten non-zero Christoffel symbols
Γ_ijk = ½(∂M_ij/∂θ_k + ∂M_ik/∂θ_j − ∂M_jk/∂θ_i) and the gravity vector are typed in here
from the transcript, independently of the engine, and compared by meaning: ``simplify`` of
the difference on these small expressions, and evaluation at random points. Where the
OCR'd transcript misprints a formula, the test uses the corrected form and says what was
wrong.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.mechanics.kinematics import com_positions, joint_axes, mass_matrix_body_jacobians
from lagrangelab.mechanics.lagrange import _body_mass_matrix
from lagrangelab.mechanics.properties import evaluate_many

th1, th2, th3 = sp.symbols("theta1 theta2 theta3")
th1d, th2d, th3d = sp.symbols("theta1_dot theta2_dot theta3_dot")
m1, m2, m3, l0, l1, r0, r1, r2, g = sp.symbols("m1 m2 m3 l0 l1 r0 r1 r2 g")
Ix1, Iy1, Iz1, Ix2, Iy2, Iz2, Ix3, Iy3, Iz3 = sp.symbols("Ix1 Iy1 Iz1 Ix2 Iy2 Iz2 Ix3 Iy3 Iz3")
s2, c2, s3, c3 = sp.sin(th2), sp.cos(th2), sp.sin(th3), sp.cos(th3)
s23, c23 = sp.sin(th2 + th3), sp.cos(th2 + th3)


@pytest.fixture(scope="module")
def der():
    return ll.derive(ll.load_system("mls_3link"), cache=False)


def same(a, b, n_points: int = 12) -> bool:
    """Equal at random angles, rates and positive parameters (float64, relative)."""
    d = sp.sympify(a - b)
    syms = sorted(d.free_symbols | sp.sympify(a).free_symbols, key=str)
    if not syms:
        return sp.simplify(d) == 0
    rng = np.random.default_rng(7)
    vals = {s: rng.uniform(0.1, 2.0, n_points) for s in syms}
    for s in (th1, th2, th3):
        vals[s] = rng.uniform(-np.pi, np.pi, n_points)
    diff, ref = evaluate_many([d, a], vals)
    return bool(np.all(np.abs(diff) <= 1e-12 * (1 + np.abs(ref))))


def test_mls_3link_inertia_matrix_M11_to_M33(der):
    M11 = (
        Iy2 * s2**2
        + Iy3 * s23**2
        + Iz1
        + Iz2 * c2**2
        + Iz3 * c23**2
        + m2 * r1**2 * c2**2
        + m3 * (l1 * c2 + r2 * c23) ** 2
    )
    M22 = Ix2 + Ix3 + m3 * l1**2 + m2 * r1**2 + m3 * r2**2 + 2 * m3 * l1 * r2 * c3
    M23 = Ix3 + m3 * r2**2 + m3 * l1 * r2 * c3
    M33 = Ix3 + m3 * r2**2
    printed = sp.Matrix([[M11, 0, 0], [0, M22, M23], [0, M23, M33]])  # M32 = M23 printed too
    M = der.mass_matrix
    for i in range(3):
        for j in range(3):
            assert sp.simplify(M[i, j] - printed[i, j]) == 0, (i, j, M[i, j])
            assert same(M[i, j], printed[i, j])


def test_mls_3link_inertia_matrix_is_the_lectures_sum_of_body_jacobians(der):
    """M = Σ J_iᵀ 𝔐_i J_i (body Jacobians, MLS 4.19) equals Σ m J_vᵀJ_v + J_ωᵀ R I Rᵀ J_ω
    built from the world-frame Spong Jacobians of the same bodies (Spong 6.2.21)."""
    spec = ll.load_system("mls_3link")
    M_body = mass_matrix_body_jacobians(spec.chain)
    M_world = sp.zeros(3, 3)
    for b in spec.bodies:
        M_world += _body_mass_matrix(b, spec.q, 3)
    for i in range(3):
        for j in range(3):
            assert same(M_body[i, j], M_world[i, j])
            assert same(M_body[i, j], der.mass_matrix[i, j])


# The ten Christoffel symbols the lecture prints (1-based indices, Γ_ijk).
PRINTED_GAMMA = {
    (1, 1, 2): (Iy2 - Iz2 - m2 * r1**2) * c2 * s2
    + (Iy3 - Iz3) * c23 * s23
    - m3 * (l1 * c2 + r2 * c23) * (l1 * s2 + r2 * s23),
    (1, 1, 3): (Iy3 - Iz3) * c23 * s23 - m3 * r2 * s23 * (l1 * c2 + r2 * c23),
    (1, 2, 1): (Iy2 - Iz2 - m2 * r1**2) * c2 * s2
    + (Iy3 - Iz3) * c23 * s23
    - m3 * (l1 * c2 + r2 * c23) * (l1 * s2 + r2 * s23),
    (1, 3, 1): (Iy3 - Iz3) * c23 * s23 - m3 * r2 * s23 * (l1 * c2 + r2 * c23),
    (2, 1, 1): (Iz2 - Iy2 + m2 * r1**2) * c2 * s2
    + (Iz3 - Iy3) * c23 * s23
    + m3 * (l1 * c2 + r2 * c23) * (l1 * s2 + r2 * s23),
    (2, 2, 3): -l1 * m3 * r2 * s3,
    (2, 3, 2): -l1 * m3 * r2 * s3,
    (2, 3, 3): -l1 * m3 * r2 * s3,
    (3, 1, 1): (Iz3 - Iy3) * c23 * s23 + m3 * r2 * s23 * (l1 * c2 + r2 * c23),
    (3, 2, 2): l1 * m3 * r2 * s3,
}


def test_mls_3link_christoffel_symbols_the_ten_printed_and_the_rest_zero(der):
    G = der.christoffel_mls  # 0-based Γ_ijk
    for i in range(3):
        for j in range(3):
            for k in range(3):
                expected = PRINTED_GAMMA.get((i + 1, j + 1, k + 1), 0)
                assert same(G[i][j][k], expected), (i + 1, j + 1, k + 1, G[i][j][k])
    # MLS's Γ_ijk and Spong's c_ijk name the same numbers: Γ_kji = c_ijk
    c = der.christoffel
    for i in range(3):
        for j in range(3):
            for k in range(3):
                assert G[k][j][i] == c[i][j][k]


def test_mls_3link_coriolis_matrix_from_the_printed_christoffel_symbols(der):
    """C_ij = Σ_k Γ_ijk θ̇_k (the lecture's definition)."""
    rates = (th1d, th2d, th3d)
    for i in range(3):
        for j in range(3):
            Cij = sum(PRINTED_GAMMA.get((i + 1, j + 1, k + 1), 0) * rates[k] for k in range(3))
            assert same(der.coriolis_matrix[i, j], Cij)


def test_mls_3link_gravity_vector(der):
    # The transcript prints the second entry as −(m2 g r1 + m3 g l1) cos θ2 − m3 r2 cos(θ2+θ3):
    # the g of the last term is missing (a torque needs it; the third entry has it).
    corrected = sp.Matrix(
        [
            0,
            -(m2 * g * r1 + m3 * g * l1) * c2 - m3 * g * r2 * c23,
            -m3 * g * r2 * c23,
        ]
    )
    misprinted = -(m2 * g * r1 + m3 * g * l1) * c2 - m3 * r2 * c23
    for k in range(3):
        assert sp.simplify(der.gravity[k] - corrected[k]) == 0
    assert not same(der.gravity[1], misprinted)
    spec = ll.load_system("mls_3link")
    assert any("drops a g" in note for note in spec.notes)


def test_mls_3link_equations_of_motion_printed_form(der):
    """τ_i = Σ_j M_ij θ̈_j + Σ_jk Γ_ijk θ̇_j θ̇_k + ∂V/∂θ_i (the lecture's scalar form)."""
    spec = der.spec
    rates, accs = spec.q_dot, spec.q_ddot
    G = der.christoffel_mls
    for i in range(3):
        rhs = sum(der.mass_matrix[i, j] * accs[j] for j in range(3))
        rhs += sum(G[i][j][k] * rates[j] * rates[k] for j in range(3) for k in range(3))
        rhs += der.gravity[i]
        assert same(der.equations[i], rhs)


def test_mls_3link_geometry_at_zero_and_lowering():
    """COMs at (0,0,r0), (0,r1,l0), (0,l1+r2,l0) at θ = 0; θ2 > 0 lowers the arm."""
    spec = ll.load_system("mls_3link")
    coms = com_positions(spec.chain)
    at_zero = {th1: 0, th2: 0, th3: 0}
    expected = [(0, 0, r0), (0, r1, l0), (0, l1 + r2, l0)]
    for com, e in zip(coms, expected, strict=True):
        assert sp.Matrix(com).subs(at_zero) == sp.Matrix(e)
    z2, o2 = joint_axes(spec.chain)[1]
    assert z2.subs(at_zero) == sp.Matrix([-1, 0, 0]) and o2 == sp.Matrix([0, 0, l0])
    height = coms[2][2].subs({th1: 0, th3: 0})
    assert sp.diff(height, th2).subs(th2, 0) == -(l1 + r2)  # down as θ2 grows
    for b in spec.bodies:  # principal axes parallel to the base axes at θ = 0
        assert b.rotation.subs(at_zero) == sp.eye(3)


def test_mls_3link_takes_the_small_path_with_a_regressor(der):
    assert der.small and der.regressor is not None and der.regressor.ok
    assert all(c.ok for c in der.checks.values())
    assert der.checks["skew_symmetry"].method == "symbolic"


def test_mls_3link_parameters_as_the_design_table():
    spec = ll.load_system("mls_3link")
    expected = dict(
        m1=2,
        m2=1.5,
        m3=1,
        l0=0.5,
        l1=0.6,
        l2=0.5,
        r0=0.25,
        r1=0.3,
        r2=0.25,
        Ix1=0.02,
        Iy1=0.02,
        Iz1=0.01,
        Ix2=0.05,
        Iy2=0.004,
        Iz2=0.045,
        Ix3=0.025,
        Iy3=0.002,
        Iz3=0.022,
        g=9.81,
    )
    assert spec.defaults() == pytest.approx(expected)
    assert list(spec.defaults()) == list(expected)
    assert [c.name for c in spec.coordinates] == ["theta1", "theta2", "theta3"]
    assert [i.name for i in spec.inputs] == ["tau1", "tau2", "tau3"]
    assert spec.parameter("Ix1").latex == "I_{x1}" and spec.parameter("r0").latex == "r_0"


def test_mls_3link_takes_the_small_path_with_tidy_results():
    """The 3-DOF arm is a lesson page: its D is tidy enough to expand (the fast path of the
    derivation), and D, C, g stay the size a student reads (77, 294 and 20 operations
    today). Bounded by work, not by a stopwatch: bench/derive.py measures the time."""
    der = ll.derive(ll.load_system("mls_3link"), cache=False)
    assert der.small
    ops = [sum(sp.count_ops(e) for e in M) for M in (der.mass_matrix, der.coriolis_matrix)]
    assert ops[0] <= 120 and ops[1] <= 450, ops
    assert sum(sp.count_ops(e) for e in der.gravity) <= 30
