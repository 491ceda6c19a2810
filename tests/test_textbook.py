"""Golden tests: the engine's derivations against the worked examples of the two transcripts.

Compared by meaning (``simplify(a - b) == 0`` on these small expressions), with the
textbook's closed forms typed in here independently of the engine. Where the OCR'd
transcript misprints a formula, the test uses the corrected form and says what was wrong.
"""

from __future__ import annotations

import pytest
import sympy as sp

import lagrangelab as ll


def same(a, b) -> bool:
    return sp.simplify(sp.expand(a - b)) == 0


def same_matrix(A, B) -> bool:
    A, B = sp.Matrix(A), sp.Matrix(B)
    return A.shape == B.shape and all(same(x, y) for x, y in zip(A, B, strict=True))


S = sp.symbols


def test_lecture_falling_mass(derived):
    der = derived("falling_mass")
    h, hd, hdd, m, g, F = S("h h_dot h_ddot m g F")
    assert same(der.lagrangian, m * hd**2 / 2 - m * g * h)
    assert same(der.ddt_dL_dqdot[0], m * hdd)  # "d/dt ∂L/∂q̇ = m a"
    # The lecture prints ∂L/∂q = m g; with h up, V = m g h gives ∂L/∂h = −m g.
    assert same(der.dL_dq[0], -m * g)
    assert same(der.equations[0] - der.generalized_forces[0], m * hdd + m * g - F)


def test_lecture_inverted_pendulum(derived):
    der = derived("inverted_pendulum")
    th, thd, thdd, m, l, g, f = S("theta theta_dot theta_ddot m l g f")
    assert same(der.lagrangian, m * l**2 * thd**2 / 2 - m * g * l * sp.cos(th))
    # generalized force from the input power: F = −f l cos θ
    assert same(der.generalized_forces[0], -f * l * sp.cos(th))
    assert same_matrix(der.input_matrix, [[-l * sp.cos(th)]])
    # m l θ̈ = −f cos θ + m g sin θ (the lecture's equation, divided by l)
    eq = (der.equations[0] - der.generalized_forces[0]) / l
    assert same(eq, m * l * thdd - (-f * sp.cos(th) + m * g * sp.sin(th)))


def test_lecture_cartpole(derived):
    der = derived("cartpole")
    x, th, xd, thd, xdd, thdd = S("x theta x_dot theta_dot x_ddot theta_ddot")
    M, m, l, g, f = S("M m l g f")
    T = (M + m) * xd**2 / 2 - m * l * xd * thd * sp.cos(th) + m * l**2 * thd**2 / 2
    assert same(der.kinetic_energy, T)
    assert same(der.potential_energy, m * g * l * sp.cos(th))
    assert same_matrix(der.generalized_forces, [f, 0])
    e1 = (M + m) * xdd - m * l * sp.cos(th) * thdd + m * l * sp.sin(th) * thd**2 - f
    e2 = l * thdd - g * sp.sin(th) - xdd * sp.cos(th)  # lecture: divided by m l
    res = der.equations - der.generalized_forces
    assert same(res[0], e1)
    assert same(res[1] / (m * l), e2)


def test_spong_6_4_1_cartesian_inertia_matrix_and_equations(derived):
    der = derived("cartesian2")
    q1dd, q2dd, m1, m2, g, f1, f2 = S("q1_ddot q2_ddot m1 m2 g f1 f2")
    assert same_matrix(der.mass_matrix, [[m1 + m2, 0], [0, m2]])  # 6.4.6
    assert same(der.potential_energy, g * (m1 + m2) * S("q1"))  # 6.4.7
    assert all(c == 0 for plane in der.christoffel for row in plane for c in row)
    assert same_matrix(der.gravity, [g * (m1 + m2), 0])  # 6.4.8
    eqs = der.equations - der.generalized_forces  # 6.4.9
    assert same(eqs[0], (m1 + m2) * q1dd + g * (m1 + m2) - f1)
    assert same(eqs[1], m2 * q2dd - f2)


@pytest.fixture(scope="module")
def elbow_symbols():
    return S("q1 q2 q1_dot q2_dot q1_ddot q2_ddot m1 m2 l1 lc1 lc2 I1 I2 g")


def test_spong_6_4_2_planar_elbow_inertia_matrix(derived, elbow_symbols):
    q1, q2, *_, m1, m2, l1, lc1, lc2, I1, I2, g = elbow_symbols
    D = derived("planar_elbow").mass_matrix
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2
    d22 = m2 * lc2**2 + I2
    assert same_matrix(D, [[d11, d12], [d12, d22]])  # 6.4.18


def test_spong_6_4_2_planar_elbow_christoffel_symbols(derived, elbow_symbols):
    q1, q2, *_, m1, m2, l1, lc1, lc2, I1, I2, g = elbow_symbols
    c = derived("planar_elbow").christoffel
    h = -m2 * l1 * lc2 * sp.sin(q2)  # 6.4.19
    expected = {
        (1, 1, 1): 0,
        (1, 2, 1): h,
        (2, 1, 1): h,
        (2, 2, 1): h,
        (1, 1, 2): -h,
        (1, 2, 2): 0,
        (2, 1, 2): 0,
        (2, 2, 2): 0,
    }
    for (i, j, k), value in expected.items():
        assert same(c[i - 1][j - 1][k - 1], value), (i, j, k)


def test_spong_6_4_2_planar_elbow_gravity_and_equations(derived, elbow_symbols):
    q1, q2, q1d, q2d, q1dd, q2dd, m1, m2, l1, lc1, lc2, I1, I2, g = elbow_symbols
    der = derived("planar_elbow")
    # 6.4.21–6.4.22; the transcript prints "m1 l1 c1 + m2 l1" and "m2 l2 c2" for
    # (m1 lc1 + m2 l1) and m2 lc2, and V2 with l2 where the COM needs lc2 (6.4.20).
    phi1 = (m1 * lc1 + m2 * l1) * g * sp.cos(q1) + m2 * lc2 * g * sp.cos(q1 + q2)
    phi2 = m2 * lc2 * g * sp.cos(q1 + q2)
    assert same_matrix(der.gravity, [phi1, phi2])
    assert same(
        der.potential_energy, (m1 * lc1 + m2 * l1) * g * sp.sin(q1) + m2 * lc2 * g * sp.sin(q1 + q2)
    )
    h = -m2 * l1 * lc2 * sp.sin(q2)
    D = der.mass_matrix
    e1 = D[0, 0] * q1dd + D[0, 1] * q2dd + 2 * h * q1d * q2d + h * q2d**2 + phi1  # 6.4.23
    e2 = D[1, 0] * q1dd + D[1, 1] * q2dd - h * q1d**2 + phi2
    assert same_matrix(der.equations, [e1, e2])
    # 6.4.24
    assert same_matrix(der.coriolis_matrix, [[h * q2d, h * q2d + h * q1d], [-h * q1d, 0]])


def test_spong_6_4_3_remote_link_inertia_matrix_christoffel_and_equations(derived):
    p1, p2, p1d, p2d, p1dd, p2dd = S("p1 p2 p1_dot p2_dot p1_ddot p2_ddot")
    m1, m2, l1, lc1, lc2, I1, I2, g = S("m1 m2 l1 lc1 lc2 I1 I2 g")
    der = derived("planar_elbow_remote")
    d12 = m2 * l1 * lc2 * sp.cos(p2 - p1)
    D = [[m1 * lc1**2 + m2 * l1**2 + I1, d12], [d12, m2 * lc2**2 + I2]]
    assert same_matrix(der.mass_matrix, D)  # 6.4.28
    c = der.christoffel
    s21 = m2 * l1 * lc2 * sp.sin(p2 - p1)
    expected = {
        (1, 1, 1): 0,
        (1, 2, 1): 0,
        (2, 1, 1): 0,
        (2, 2, 1): -s21,
        (1, 1, 2): s21,
        (1, 2, 2): 0,
        (2, 1, 2): 0,
        (2, 2, 2): 0,
    }  # 6.4.29
    for (i, j, k), value in expected.items():
        assert same(c[i - 1][j - 1][k - 1], value), (i, j, k)
    phi1 = (m1 * lc1 + m2 * l1) * g * sp.cos(p1)
    phi2 = m2 * lc2 * g * sp.cos(p2)
    assert same_matrix(der.gravity, [phi1, phi2])
    e1 = D[0][0] * p1dd + D[0][1] * p2dd - s21 * p2d**2 + phi1  # the final equations
    e2 = D[1][0] * p1dd + D[1][1] * p2dd + s21 * p1d**2 + phi2
    assert same_matrix(der.equations, [e1, e2])


def test_lecture_planar_elbow_regressor_nine_and_six_parameters(derived, elbow_symbols):
    q1, q2, q1d, q2d, q1dd, q2dd, m1, m2, l1, lc1, lc2, I1, I2, g = elbow_symbols
    der = derived("planar_elbow")
    tau = der.equations
    forms = {f.name: f for f in der.regressor_forms}
    nine, six = forms["lecture9"], forms["lecture6"]
    assert nine.ok and six.ok
    assert same_matrix(nine.Y * sp.Matrix(nine.theta), tau)
    assert same_matrix(six.Y * sp.Matrix(six.theta), tau)
    # The lecture's y_ij (6-parameter form), corrected: y13 has q̈, not q̇.
    y13 = sp.cos(q2) * (2 * q1dd + q2dd) - sp.sin(q2) * (q2d**2 + 2 * q1d * q2d)
    y23 = sp.cos(q2) * q1dd + sp.sin(q2) * q1d**2
    Y6 = [
        [q1dd, q1dd + q2dd, y13, g * sp.cos(q1), g * sp.cos(q1), g * sp.cos(q1 + q2)],
        [0, q1dd + q2dd, y23, 0, 0, g * sp.cos(q1 + q2)],
    ]
    assert same_matrix(six.Y, Y6)
    # the automatic monomial regressor finds the same nine products of parameters
    assert {sp.srepr(t) for t in der.regressor.theta} == {sp.srepr(t) for t in nine.theta}
    assert same_matrix(der.regressor.Y * sp.Matrix(der.regressor.theta), tau)


def test_planar_elbow_base_parameters_merge_indistinguishable_columns(derived, elbow_symbols):
    *_, m1, m2, l1, lc1, lc2, I1, I2, g = elbow_symbols
    base = derived("planar_elbow").base
    assert len(base.theta) == 5
    expected = [
        m1 * lc1**2 + m2 * l1**2 + I1,
        m2 * lc2**2 + I2,
        m2 * l1 * lc2,
        g * (m1 * lc1 + m2 * l1),
        g * m2 * lc2,
    ]
    got = {sp.srepr(sp.expand(t)) for t in base.theta}
    assert got == {sp.srepr(sp.expand(t)) for t in expected}
    assert len(base.relations) == 4
    assert any("I1" in r and "only their sum" in r for r in base.relations)


def test_six_parameter_form_that_cannot_express_tau_is_reported():
    from lagrangelab.mechanics.regressor import regressor, regressor_for
    from lagrangelab.mechanics.spec import RegressorForm

    spec = ll.load_system("planar_elbow")
    der = ll.derive(spec, cache=False)
    m1, m2, l1, lc1, lc2, I1 = S("m1 m2 l1 lc1 lc2 I1")
    # the transcript's misprinted θ2 = m1 lc2² + m2 l1² + I1 (and θ4 = m1 lc1 only)
    printed = RegressorForm(
        "printed",
        "as printed",
        (
            m1 * lc1**2 + m2 * l1**2 + I1,
            m1 * lc2**2 + m2 * l1**2 + I1,
            m2 * l1 * lc2,
            m1 * lc1,
            m2 * lc2,
            m2 * lc2,
        ),
        known=("g",),
    )
    res = regressor_for(spec, der.equations, printed, regressor(spec, der.equations))
    assert not res.ok
    assert "cannot express" in res.message
