"""Golden tests: the free rigid body of Lecture L9, "Example: Single-Object Dynamics".

The textbook forms are typed in here independently of the engine (cross products from
``Matrix.cross``, R from sympy's own ``Quaternion.to_rotation_matrix``) and compared by
meaning: polynomials by ``expand(a − b) == 0``, anything that holds only on |q| = 1 at exact
rational unit quaternions. Where the OCR'd transcript misprints a formula the test uses the
corrected form and says what was wrong.
"""

from __future__ import annotations

import random

import pytest
import sympy as sp

import lagrangelab as ll

S = sp.symbols


def same(a, b) -> bool:
    return sp.expand(a - b) == 0


def same_matrix(A, B) -> bool:
    A, B = sp.Matrix(A), sp.Matrix(B)
    return A.shape == B.shape and all(same(x, y) for x, y in zip(A, B, strict=True))


def cross_matrix(a) -> sp.Matrix:
    """[a]× written out, independently of the engine's ``skew``."""
    return sp.Matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def unit_quaternion(rng: random.Random) -> tuple:
    """An exact rational unit quaternion (inverse stereographic projection)."""
    a, b, c = (sp.Rational(rng.randint(-7, 7), rng.randint(1, 7)) for _ in range(3))
    s = a**2 + b**2 + c**2
    return ((1 - s) / (1 + s), 2 * a / (1 + s), 2 * b / (1 + s), 2 * c / (1 + s))


def random_rationals(symbols, rng: random.Random) -> dict:
    return {s: sp.Rational(rng.randint(-20, 20), rng.randint(1, 10)) for s in symbols}


@pytest.fixture(scope="module")
def der():
    return ll.derive(ll.load_system("free_body"), cache=False)


@pytest.fixture(scope="module")
def sym():
    """The lecture's symbols: body twist ξ = (v, ω), rates, m, I^b, g, wrench, pose."""
    v = sp.Matrix(S("vx_b vy_b vz_b"))
    w = sp.Matrix(S("wx_b wy_b wz_b"))
    vd = sp.Matrix(S("vx_b_dot vy_b_dot vz_b_dot"))
    wd = sp.Matrix(S("wx_b_dot wy_b_dot wz_b_dot"))
    m, g, Ixx, Iyy, Izz, Ixy, Iyz, Ixz = S("m g Ixx Iyy Izz Ixy Iyz Ixz")
    I = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
    f = sp.Matrix(S("fx fy fz"))
    tau = sp.Matrix(S("tx ty tz"))
    quat = S("qw qx qy qz")
    return dict(v=v, w=w, vd=vd, wd=wd, m=m, g=g, I=I, f=f, tau=tau, quat=quat)


def textbook_R(qw, qx, qy, qz) -> sp.Matrix:
    """R_world_body of a unit quaternion from sympy's Quaternion (an independent source)."""
    return sp.Quaternion(qw, qx, qy, qz).to_rotation_matrix()


def test_lecture_body_frame_newton_euler(der, sym):
    v, w, vd, wd, m, I, f, tau = (sym[k] for k in ("v", "w", "vd", "wd", "m", "I", "f", "tau"))
    res = (der.equations - der.generalized_forces).subs(sym["g"], 0)
    # the lecture's matrix form: m v̇ + ω × m v = f, I ω̇ + ω × I ω = τ
    assert same_matrix(res[:3, 0], m * vd + w.cross(m * v) - f)
    assert same_matrix(res[3:, 0], I * wd + w.cross(I * w) - tau)


def test_lecture_body_frame_newton_euler_with_gravity(der, sym):
    m, g, v, w, vd = (sym[k] for k in ("m", "g", "v", "w", "vd"))
    rng = random.Random(1)
    ez = sp.Matrix([0, 0, 1])
    lin = (der.equations - der.generalized_forces)[:3, 0]
    for _ in range(5):
        qv = unit_quaternion(rng)
        R = textbook_R(*qv)
        expected = m * vd + w.cross(m * v) + m * g * R.T * ez - sym["f"]
        at = lin.xreplace(dict(zip(sym["quat"], qv, strict=True)))
        assert same_matrix(at, expected)


def test_lecture_body_frame_lagrangian_and_momentum(der, sym):
    v, w, vd, wd, m, I = (sym[k] for k in ("v", "w", "vd", "wd", "m", "I"))
    T = m * (v.T * v)[0] / 2 + (w.T * I * w)[0] / 2  # ½ m‖v‖² + ½ ωᵀ I ω
    assert same(der.kinetic_energy, T)
    assert same(der.lagrangian, T - sym["m"] * sym["g"] * S("z"))
    # ∂L/∂v = m v, ∂L/∂ω = I ω
    assert same_matrix(der.dL_dqdot, sp.Matrix.vstack(m * v, I * w))
    # d/dt in the frozen frame: m v̇ + [ω] m v and I ω̇ + [ω] I ω (the lecture's two lines)
    ddt = sp.Matrix.vstack(m * vd + cross_matrix(w) * m * v, I * wd + cross_matrix(w) * I * w)
    assert same_matrix(der.ddt_dL_dqdot, ddt)
    assert der.q_dot == tuple(S("vx_b vy_b vz_b wx_b wy_b wz_b"))


def test_lecture_spatial_frame_newton_euler(der, sym):
    """Rotating the body equations gives m v̇_s = f_s, I_s ω̇_s + ω_s × I_s ω_s = τ_s."""
    m, g, I, v, w, vd, wd = (sym[k] for k in ("m", "g", "I", "v", "w", "vd", "wd"))
    bf = der.body_form
    xi_s, xi_s_dot = bf["spatial_velocity"], bf["spatial_acceleration"]
    rng = random.Random(2)
    ez = sp.Matrix([0, 0, 1])
    body = der.equations  # D ξ̇ + C ξ + g, body components
    for _ in range(4):
        qv = unit_quaternion(rng)
        R = textbook_R(*qv)
        pt = dict(zip(sym["quat"], qv, strict=True))
        pt.update(random_rationals([*v, *w, *vd, *wd, m, g, *set(I)], rng))
        I_s = R * I * R.T
        v_s, w_s = R * v, R * w
        # Ṙ = R[ω_b]×: v̇_s = R(v̇ + ω × v), ω̇_s = R ω̇ (ω × ω = 0)
        v_s_dot, w_s_dot = R * (vd + w.cross(v)), R * wd
        spatial_lin = m * v_s_dot + m * g * ez
        spatial_ang = I_s * w_s_dot + w_s.cross(I_s * w_s)
        rotated = sp.diag(R, R) * body
        expected = sp.Matrix.vstack(spatial_lin, spatial_ang)
        assert same_matrix(rotated.xreplace(pt), expected.xreplace(pt))
        # the engine's own spatial form, at ξ_s = (R v, R ω), ξ̇_s = (v̇_s, ω̇_s)
        at = dict(pt)
        at.update(zip(xi_s, [*v_s.xreplace(pt), *w_s.xreplace(pt)], strict=True))
        at.update(zip(xi_s_dot, [*v_s_dot.xreplace(pt), *w_s_dot.xreplace(pt)], strict=True))
        assert same_matrix(bf["spatial_equations"].xreplace(at), rotated.xreplace(pt))
        assert same_matrix(
            bf["spatial_mass_matrix"].xreplace(pt), sp.diag(m, m, m, I_s).xreplace(pt)
        )
    assert der.checks["spatial_newton_euler"].ok
    assert der.checks["spatial_inertia_rate"].ok


def test_lecture_spatial_frame_momentum_uses_spatial_inertia(der, sym):
    # The transcript prints ∂L/∂ω^s = I^b ω^s; with T = ½ m‖v^s‖² + ½ ω^sᵀ I^s ω^s it is
    # I^s ω^s, I^s = R I^b Rᵀ, which differs from I^b ω^s once the body has turned.
    bf = der.body_form
    w_s = bf["spatial_velocity"][3:, 0]
    rng = random.Random(3)
    qv = unit_quaternion(rng)
    R = textbook_R(*qv)
    pt = dict(zip(sym["quat"], qv, strict=True))
    p_w = bf["spatial_momentum"][3:, 0].xreplace(pt)
    I = sym["I"]
    assert same_matrix(p_w, (R * I * R.T) * w_s)
    assert not same_matrix(p_w, I * w_s)
    assert same_matrix(bf["spatial_momentum"][:3, 0], sym["m"] * bf["spatial_velocity"][:3, 0])
    # and T is the same in both frames (checked on |q| = 1 by the engine, here at a point)
    v, w = sym["v"], sym["w"]
    at = dict(pt)
    at.update(zip(bf["spatial_velocity"], [*(R * v), *(R * w)], strict=True))
    assert same(bf["spatial_kinetic_energy"].xreplace(at), der.kinetic_energy)


def test_design_free_body_mass_and_coriolis_matrices(der, sym):
    m, I, w = sym["m"], sym["I"], sym["w"]
    assert same_matrix(der.mass_matrix, sp.diag(m, m, m, I))  # blockdiag(m·1, I_b)
    C = sp.diag(m * cross_matrix(w), -cross_matrix(I * w))  # blockdiag(m[ω]×, −[I ω]×)
    assert same_matrix(der.coriolis_matrix, C)
    assert der.christoffel == () and der.christoffel_mls == ()
    assert same_matrix(der.input_matrix, sp.eye(6))
    assert same_matrix(der.generalized_forces, sp.Matrix.vstack(sym["f"], sym["tau"]))


def test_design_free_body_gravity(der, sym):
    m, g = sym["m"], sym["g"]
    qw, qx, qy, qz = sym["quat"]
    # symbolically, with the textbook R of a unit quaternion: R^T e_z is R's third row
    R_row3 = [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx**2 + qy**2)]
    assert same_matrix(der.gravity, [m * g * e for e in R_row3] + [0, 0, 0])
    # numerically at random unit quaternions, against sympy's rotation matrix
    rng = random.Random(4)
    defaults = {m: sp.Integer(2), g: sp.Rational(981, 100)}
    for _ in range(5):
        qv = unit_quaternion(rng)
        pt = {**defaults, **dict(zip(sym["quat"], qv, strict=True))}
        expected = (m * g * textbook_R(*qv).T * sp.Matrix([0, 0, 1])).xreplace(pt)
        got = der.gravity.xreplace(pt)
        assert same_matrix(got[:3, 0], expected)
        assert got[3:, 0] == sp.zeros(3, 1)  # through the COM: no torque
        assert same((got[:3, 0].T * got[:3, 0])[0], (m * g).xreplace(pt) ** 2)  # |g| = m g
    assert same(der.potential_energy, m * g * S("z"))


def test_lecture_coriolis_and_gyroscopic_terms(der, sym):
    m, I, v, w = sym["m"], sym["I"], sym["v"], sym["w"]
    xi = sp.Matrix([*v, *w])
    Cxi = der.coriolis_matrix * xi
    assert same_matrix(Cxi[:3, 0], w.cross(m * v))  # Coriolis term ω × m v
    assert same_matrix(Cxi[3:, 0], w.cross(I * w))  # gyroscopic term ω × I ω
    assert same_matrix(der.body_form["bias"], Cxi)
    assert der.checks["coriolis_bias"].ok
    # the gyroscopic torque vanishes for a spin about a principal axis of a diagonal I_b
    principal = {S("Ixy"): 0, S("Iyz"): 0, S("Ixz"): 0, w[0]: 0, w[1]: 0}
    assert Cxi[3:, 0].xreplace(principal).applyfunc(sp.expand) == sp.zeros(3, 1)


def test_lecture_free_body_skew_symmetry_and_power(der, sym):
    D, C = der.mass_matrix, der.coriolis_matrix
    pose = set(ll.load_system("free_body").q)
    assert not D.free_symbols & (pose | set(der.q_dot))  # D constant, so Ḋ = 0
    N = -2 * C
    assert same_matrix(N + N.T, sp.zeros(6, 6))
    assert der.checks["skew_symmetry"].ok
    # ξᵀ C ξ = 0: without gravity the wrench's power Fᵀξ is dT/dt = ξᵀ D ξ̇
    xi = sp.Matrix(der.q_dot)
    xi_dot = sp.Matrix(der.q_ddot)
    assert same((xi.T * C * xi)[0], 0)
    F = der.equations.subs(sym["g"], 0)
    assert same(
        (F.T * xi)[0],
        sum(sp.diff(der.kinetic_energy, a) * b for a, b in zip(xi, xi_dot, strict=True)),
    )


def test_free_body_mass_matrix_positive_definite(der):
    assert der.checks["mass_matrix_positive_definite"].ok
    spec = ll.load_system("free_body")
    D = der.mass_matrix.xreplace({p.symbol: sp.nsimplify(p.default) for p in spec.parameters})
    assert all(e > 0 for e in D.eigenvals())


def test_free_body_regressor(der):
    reg = der.regressor
    assert reg is not None and reg.ok
    assert {str(t) for t in reg.theta} == {"m", "g*m", "Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"}
    assert same_matrix(reg.Y * sp.Matrix(reg.theta), der.equations)
    assert der.base is not None and len(der.base.theta) == 8


def test_free_body_spec():
    spec = ll.load_system("free_body")
    assert spec.kind == "free_body"
    assert [c.name for c in spec.coordinates] == ["x", "y", "z", "qw", "qx", "qy", "qz"]
    assert [c.latex for c in spec.coordinates][:4] == ["p_x", "p_y", "p_z", "q_w"]
    assert spec.defaults() == {
        "m": 2.0,
        "Ixx": 0.1,
        "Iyy": 0.2,
        "Izz": 0.3,
        "Ixy": 0.0,
        "Iyz": 0.0,
        "Ixz": 0.0,
        "g": 0.0,
    }
    for name in ("m", "Ixx", "Iyy", "Izz"):
        assert spec.parameter(name).positive and spec.parameter(name).min > 0
    assert (spec.parameter("Ixy").min, spec.parameter("Ixy").max) == (-0.5, 0.5)
    assert (spec.parameter("g").min, spec.parameter("g").max) == (0.0, 30.0)
    assert [i.name for i in spec.inputs] == ["fx", "fy", "fz", "tx", "ty", "tz"]


def test_free_body_derive_facade(der):
    spec = ll.load_system("free_body")
    fresh = ll.derive(spec, cache=False)
    assert isinstance(fresh, ll.Derivation)
    assert all(c.ok for c in fresh.checks.values()), fresh.checks
    assert fresh.equations.shape == (6, 1)
    ids = [s.id for s in fresh.steps]
    for expected in (
        "coordinates",
        "kinetic_energy",
        "potential_energy",
        "lagrangian",
        "dL_dqdot",
        "ddt",
        "equations",
        "matrix_form",
        "coriolis",
        "gravity",
        "spatial_frame",
        "skew_symmetry",
    ):
        assert expected in ids
    assert all(s.latex and s.text for s in fresh.steps)
    # pose rates: ṗ = R v_b and q̇ = ½ q ⊗ (0, ω_b) keep |q| = 1
    quat = sp.Matrix(spec.q[3:])
    q_rate = fresh.body_form["pose_rate"][3:, 0]
    assert same((quat.T * q_rate)[0], 0)
