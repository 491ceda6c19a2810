"""The free rigid body: Lagrange's equations in body velocities give Newton–Euler.

Lecture L9, "Example: Single-Object Dynamics"; Lynch & Park, *Modern Robotics* §8.2
("Dynamics of a Single Rigid Body"). One rigid body with its frame at the centre of mass:

* pose ``q = (p, 𝐪)``: the COM position ``p = (x, y, z)`` in world axes and the unit
  quaternion ``𝐪 = (qw, qx, qy, qz)`` of ``R_world_body`` (7 coordinates, 6 degrees of
  freedom, ``|𝐪| = 1``);
* velocity ``ξ = (v_b, ω_b)`` in body axes, symbols ``vx_b … wz_b`` and rates
  ``vx_b_dot … wz_b_dot``. ``ω_b`` is not the rate of any coordinate (a quasi-velocity),
  so the equations are written in ``ξ``, and the pose follows from
  ``ṗ = R v_b``, ``𝐪̇ = ½ 𝐪 ⊗ (0, ω_b)``.

The derivation (every line computed here, none typed in):

    T = ½ ξᵀ 𝔐 ξ,  𝔐 = blockdiag(m·1, I_b),  V = m g p_z,  L = T − V
    ∂L/∂ξ = 𝔐 ξ = (m v_b, I_b ω_b)                      (momentum in body axes)
    d/dt|_{b(t₀)} 𝔐 ξ = 𝔐 ξ̇ + blockdiag([ω_b]×, [ω_b]×) 𝔐 ξ   (RᵀṘ = [ω_b]×)

so that, with the wrench ``F = (f_b, τ_b)`` dual to ``ξ`` (power ``Fᵀ ξ``), the body-frame
Newton–Euler equations

    m v̇_b + ω_b × m v_b + m g Rᵀ e_z = f_b
    I_b ω̇_b + ω_b × I_b ω_b          = τ_b

In DESIGN's form ``D ξ̇ + C ξ + g = B u``: ``D = 𝔐``, ``C = blockdiag(m[ω_b]×, −[I_b ω_b]×)``
(skew, so ``Ḋ − 2C = −2C`` is skew), ``g = (m g Rᵀ e_z, 0)``, ``B = 1``. Rotated to the world
(``v_s = ṗ = R v_b``, ``ω_s = R ω_b``, ``I_s = R I_b Rᵀ``) they are the spatial Newton–Euler
equations ``m v̇_s + m g e_z = f_s``, ``I_s ω̇_s + ω_s × I_s ω_s = τ_s`` (``body_form``).

The quaternion identities (``RᵀR = 1``, ``RᵀṘ = [ω_b]×``, ``İ_s = [ω_s]× I_s − I_s [ω_s]×``)
hold on ``|𝐪| = 1`` only; they are established exactly by reducing polynomials modulo
``qw² + qx² + qy² + qz² − 1`` (a remainder, not a simplification: it is unique).

>>> import sympy as sp
>>> from lagrangelab.systems import load_system
>>> der = derive_free_body(load_system("free_body"))
>>> der.coriolis_matrix[:3, :3]
Matrix([
[      0, -m*wz_b,  m*wy_b],
[ m*wz_b,       0, -m*wx_b],
[-m*wy_b,  m*wx_b,       0]])
>>> der.gravity[:3, 0].T  # m g Rᵀ e_z: the third row of R
Matrix([[2*g*m*(-qw*qy + qx*qz), 2*g*m*(qw*qx + qy*qz), g*m*(-2*qx**2 - 2*qy**2 + 1)]])
>>> all(c.ok for c in der.checks.values())
True
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import sympy as sp
from sympy.polys.domains import QQ
from sympy.polys.orderings import lex
from sympy.polys.rings import ring

from .regressor import regressor
from .results import BaseParameters, Check, FreeBodyDerivation, RegressorResult, Step
from .spec import SpecError, SystemSpec
from .steps import in_both_layouts, latex_of

__all__ = [
    "BODY_VELOCITY_NAMES",
    "INERTIA_NAMES",
    "SPATIAL_VELOCITY_NAMES",
    "FreeBodyDerivation",
    "body_acceleration_symbols",
    "body_velocity_latex",
    "body_velocity_symbols",
    "derive_free_body",
    "quaternion_product",
    "skew",
]

BODY_VELOCITY_NAMES: tuple[str, ...] = ("vx_b", "vy_b", "vz_b", "wx_b", "wy_b", "wz_b")
"""Body twist ``ξ = (v_b, ω_b)``, body components; accelerations add ``_dot``."""

SPATIAL_VELOCITY_NAMES: tuple[str, ...] = ("vx_s", "vy_s", "vz_s", "wx_s", "wy_s", "wz_s")
"""World-frame velocities ``(v_s, ω_s) = (ṗ, R ω_b)`` of the spatial form (``body_form``)."""

INERTIA_NAMES: tuple[str, ...] = ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")
"""Parameter names of the inertia tensor about the COM, body axes (tensor entries)."""

N_ROTATIONS = 8  # random rational rotations for the sampled checks


def body_velocity_symbols(names: Sequence[str] = BODY_VELOCITY_NAMES) -> tuple[sp.Symbol, ...]:
    """``(vx_b, vy_b, vz_b, wx_b, wy_b, wz_b)`` as Symbols."""
    return tuple(sp.Symbol(n) for n in names)


def body_acceleration_symbols(
    names: Sequence[str] = BODY_VELOCITY_NAMES,
) -> tuple[sp.Symbol, ...]:
    """``(vx_b_dot, …, wz_b_dot)``: the rates ``ξ̇`` of the body twist."""
    return tuple(sp.Symbol(f"{n}_dot") for n in names)


def body_velocity_latex() -> dict[str, str]:
    """LaTeX of the body and spatial velocity symbols and their rates (for ``symbol_latex``).

    >>> body_velocity_latex()["wx_b_dot"]
    '\\\\dot{\\\\omega}^b_x'
    """
    out: dict[str, str] = {}
    for frame, names in (("b", BODY_VELOCITY_NAMES), ("s", SPATIAL_VELOCITY_NAMES)):
        for name in names:
            base = "v" if name[0] == "v" else r"\omega"
            out[name] = f"{base}^{frame}_{name[1]}"
            out[f"{name}_dot"] = rf"\dot{{{base}}}^{frame}_{name[1]}"
    return out


def skew(v: Sequence[sp.Expr]) -> sp.Matrix:
    """``[v]×``, the matrix with ``[v]× u = v × u``.

    >>> a, b, c = sp.symbols("a b c")
    >>> skew([a, b, c]) * sp.Matrix([1, 0, 0]) == sp.Matrix([a, b, c]).cross(sp.Matrix([1, 0, 0]))
    True
    """
    x, y, z = v
    return sp.Matrix([[0, -z, y], [z, 0, -x], [-y, x, 0]])


def quaternion_product(a: Sequence[Any], b: Sequence[Any]) -> list[Any]:
    """Hamilton product ``(a₀, a) ⊗ (b₀, b) = (a₀b₀ − a·b, a₀b + b₀a + a × b)``.

    Works on anything with ``+`` and ``*`` (sympy expressions, polynomial-ring elements).

    >>> quaternion_product([0, 1, 0, 0], [0, 0, 1, 0])  # i j = k
    [0, 0, 0, 1]
    """
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return [
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + b0 * a1 + a2 * b3 - a3 * b2,
        a0 * b2 + b0 * a2 + a3 * b1 - a1 * b3,
        a0 * b3 + b0 * a3 + a1 * b2 - a2 * b1,
    ]


# --- polynomials on |𝐪| = 1 ------------------------------------------------------------
PolyElement = Any
"""An element of sympy's sparse polynomial ring (sympy ships no types for it)."""


class _Ring:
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


def _mm(
    A: Sequence[Sequence[PolyElement]], B: Sequence[Sequence[PolyElement]]
) -> list[list[PolyElement]]:
    return [
        [sum((A[i][k] * B[k][j] for k in range(len(B))), 0 * A[0][0]) for j in range(len(B[0]))]
        for i in range(len(A))
    ]


def _mv(A: Sequence[Sequence[PolyElement]], v: Sequence[PolyElement]) -> list[PolyElement]:
    return [sum((A[i][k] * v[k] for k in range(len(v))), 0 * A[0][0]) for i in range(len(A))]


def _tr(A: Sequence[Sequence[PolyElement]]) -> list[list[PolyElement]]:
    return [list(r) for r in zip(*A, strict=True)]


def _cross(a: Sequence[PolyElement], b: Sequence[PolyElement]) -> list[PolyElement]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _to_matrix(A: Sequence[Any]) -> sp.Matrix:
    """A vector or a matrix (a list of rows) of ring elements as a sympy Matrix."""
    if A and isinstance(A[0], list):
        return sp.Matrix([[e.as_expr() for e in row] for row in A])
    return sp.Matrix([e.as_expr() for e in A])


def _is_zero(M: sp.Matrix) -> bool:
    return all(sp.expand(e) == 0 for e in M)


def _random_unit_quaternion(rng: random.Random) -> tuple[sp.Rational, ...]:
    """An exact rational point of S³ (inverse stereographic projection of a rational a, b, c):
    evaluating at it keeps identities that hold on |𝐪| = 1 exact, with no rounding."""
    a, b, c = (sp.Rational(rng.randint(-9, 9), rng.randint(1, 9)) for _ in range(3))
    s = a**2 + b**2 + c**2
    return ((1 - s) / (1 + s), 2 * a / (1 + s), 2 * b / (1 + s), 2 * c / (1 + s))


# --- the derivation ----------------------------------------------------------------------
def _parts(
    spec: SystemSpec,
) -> tuple[
    tuple[sp.Symbol, ...],
    tuple[sp.Symbol, ...],
    sp.Symbol,
    sp.Matrix,
    sp.Expr,
    sp.Matrix,
    tuple[sp.Symbol, ...],
]:
    """Symbols of the spec: position, quaternion, m, I_b, the gravity constant, the wrench."""
    if spec.n != 7:
        raise SpecError(f"{spec.id}: a free body has 7 coordinates (p, quaternion), not {spec.n}")
    names = {p.name: p.symbol for p in spec.parameters}
    missing = [n for n in ("m", *INERTIA_NAMES) if n not in names]
    if missing:
        raise SpecError(f"{spec.id}: a free body needs the parameters {', '.join(missing)}")
    Ixx, Iyy, Izz, Ixy, Iyz, Ixz = (names[n] for n in INERTIA_NAMES)
    I_b = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
    if len(spec.inputs) not in (0, 6):
        raise SpecError(
            f"{spec.id}: the inputs of a free body are the 6 components of the "
            f"body wrench (f_b, τ_b), not {len(spec.inputs)}"
        )
    # rational, so that the exact polynomial checks also take a numeric g (9.81 → 981/100)
    g = sp.nsimplify(spec.gravity) if spec.gravity is not None else sp.Integer(0)
    up = sp.Matrix([sp.nsimplify(u) for u in spec.up])
    return spec.q[:3], spec.q[3:], names["m"], I_b, g, up, spec.u


def derive_free_body(spec: SystemSpec) -> FreeBodyDerivation:
    """Body-frame Newton–Euler equations of a free rigid body from Lagrange's equations.

    Returns ``D ξ̇ + C(ξ) ξ + g(q) = B u`` with ``ξ = (v_b, ω_b)`` (6×1), ``D = 𝔐`` (6×6),
    ``C = blockdiag(m[ω_b]×, −[I_b ω_b]×)``, ``g = (m g Rᵀ e_z, 0)``, ``B = 1`` (6×6), the
    checks and the lesson steps; the spatial form is in ``body_form`` (see the module doc;
    Lecture L9, "Single-Object Dynamics"; Modern Robotics §8.2).
    """
    p, quat, m, I_b, gconst, up, u = _parts(spec)
    xi = sp.Matrix(body_velocity_symbols())
    xi_dot = sp.Matrix(body_acceleration_symbols())
    v, om = xi[:3, :], xi[3:, :]
    xi_s = sp.Matrix(body_velocity_symbols(SPATIAL_VELOCITY_NAMES))
    xi_s_dot = sp.Matrix(body_acceleration_symbols(SPATIAL_VELOCITY_NAMES))
    om_s = xi_s[3:, :]
    params = list(spec.params) + sorted(gconst.free_symbols - set(spec.params), key=str)
    P = _Ring([*p, *xi, *xi_dot, *om_s, *params], quat)
    q_r = [P.gen[s] for s in quat]
    xi_r = [P.gen[s] for s in xi]
    xid_r = [P.gen[s] for s in xi_dot]
    v_r, om_r, oms_r = xi_r[:3], xi_r[3:], [P.gen[s] for s in om_s]
    checks: dict[str, Check] = {}

    # Kinematics. R v = vec(𝐪 ⊗ (0, v) ⊗ 𝐪*), reduced on |𝐪| = 1 to the textbook
    # 1 − 2(qy² + qz²) … form; 𝐪̇ = ½ 𝐪 ⊗ (0, ω_b) because ω_b is in body axes.
    zero, one = P.ring.zero, P.ring.one
    conj = [q_r[0], -q_r[1], -q_r[2], -q_r[3]]
    basis = ([one, zero, zero], [zero, one, zero], [zero, zero, one])
    cols = [quaternion_product(quaternion_product(q_r, [zero, *e]), conj)[1:] for e in basis]
    R_r = [[P.reduce(cols[j][i]) for j in range(3)] for i in range(3)]
    quat_rate_r = [c * QQ(1, 2) for c in quaternion_product(q_r, [zero, *om_r])]

    def ddt_r(
        f: PolyElement,
        rates: Sequence[PolyElement] = quat_rate_r,
        extra: Sequence[tuple[PolyElement, PolyElement]] = (),
    ) -> PolyElement:
        """d/dt on the ring: chain rule through 𝐪 (given rates) and any (symbol, rate)."""
        out = sum((f.diff(a) * b for a, b in zip(q_r, rates, strict=True)), zero)
        for a, b in extra:
            out += f.diff(a) * b
        return out

    checks["quaternion_norm_preserved"] = Check(
        "𝐪·𝐪̇ = 0: 𝐪̇ = ½ 𝐪 ⊗ (0, ω_b) keeps |𝐪| = 1",
        sum((a * b for a, b in zip(q_r, quat_rate_r, strict=True)), zero) == 0,
        "symbolic",
        "so reducing modulo |𝐪|² − 1 after a time derivative is legitimate",
    )
    RtR = [[P.reduce(e) for e in row] for row in _mm(_tr(R_r), R_r)]
    checks["rotation_orthogonal"] = Check(
        "RᵀR = 1 on |𝐪| = 1",
        RtR == [[one if i == j else zero for j in range(3)] for i in range(3)],
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    W_r = [
        [P.reduce(e) for e in row]
        for row in _mm(_tr(R_r), [[ddt_r(e) for e in row] for row in R_r])
    ]
    R = _to_matrix(R_r)
    W = _to_matrix(W_r)  # RᵀṘ, derived; it is [ω_b]× (checked next)
    checks["frozen_frame_rate"] = Check(
        "RᵀṘ = [ω_b]× (the rate of the frozen body frame b(t₀))",
        _is_zero(W - skew(om)),
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    quat_rate = _to_matrix(quat_rate_r)
    pose_rate = sp.Matrix.vstack(R * v, quat_rate)
    J = pose_rate.jacobian(xi)  # q̇ = J(q) ξ, 7×6

    # Energies: the lecture's T = ½ ξᵀ 𝔐 ξ; D is its Hessian in ξ (constant).
    Mfrak = sp.diag(m, m, m, I_b)
    T = sp.expand((xi.T * Mfrak * xi)[0] / 2)
    V = sp.expand(m * gconst * (up.T * sp.Matrix(p))[0])
    L = T - V
    D = sp.hessian(T, xi)
    dL_dxi = sp.Matrix([sp.diff(L, s) for s in xi])  # momentum (m v_b, I_b ω_b)

    # d/dt of the momentum in the frozen frame b(t₀): R_{b(t₀)b(t)} = R(t₀)ᵀR(t), so
    # d/dt (R(t₀)ᵀ R(t) 𝔐ξ)|t₀ = 𝔐ξ̇ + RᵀṘ 𝔐ξ — the lecture's boxed body-acceleration rule,
    # applied to both halves of the momentum.
    momentum_rate = sp.Matrix(
        [sum(sp.diff(e, s) * r for s, r in zip(xi, xi_dot, strict=True)) for e in dL_dxi]
    )
    frame_terms = sp.diag(W, W) * dL_dxi
    ddt_dL = (momentum_rate + frame_terms).applyfunc(sp.expand)

    # Coordinate part: the change of L along the motion each ξ_k generates, Jᵀ ∂L/∂q
    # (Boltzmann–Hamel); T depends on ξ only, so this is −Jᵀ ∂V/∂q.
    dL_dq_coords = sp.Matrix([sp.diff(L, s) for s in spec.q])
    dL_dq = (J.T * dL_dq_coords).applyfunc(sp.expand)

    # Wrench and twist are dual: P = f_b·v_b + τ_b·ω_b = Fᵀξ, so F = ∂P/∂ξ and B = ∂F/∂u.
    if u:
        power = sum((a * b for a, b in zip(u, xi, strict=True)), sp.Integer(0))
        F = sp.Matrix([sp.diff(power, s) for s in xi])
        B = F.jacobian(u)
    else:
        F, B = sp.zeros(6, 1), sp.zeros(6, 0)

    # Matrix form D ξ̇ + C ξ + g. The moving-frame terms b = (ω × m v, ω × h) are written
    # C ξ = b with skew blocks (DESIGN's C): ∂b_v/∂v_b = m[ω_b]× (b_v is linear in v_b), and
    # ω × h = −[h]× ω with h = ∂L/∂ω_b. (∂b/∂ξ itself is not skew.)
    bias = frame_terms.applyfunc(sp.expand)
    h = dL_dxi[3:, :]
    C = sp.diag(bias[:3, :].jacobian(v), -skew(h)).applyfunc(sp.expand)
    g = (-dL_dq).applyfunc(sp.factor_terms)  # m g (Rᵀ e_z) with m g in front
    lhs = D * xi_dot + C * xi + g

    checks["euler_lagrange_residual"] = Check(
        "Lagrange residual d/dt|b ∂L/∂ξ − Jᵀ∂L/∂q − (D ξ̇ + C ξ + g) = 0",
        _is_zero(ddt_dL - dL_dq - lhs),
        "symbolic",
    )
    checks["coriolis_bias"] = Check(
        "C ξ = (ω_b × m v_b, ω_b × I_b ω_b): Coriolis and gyroscopic terms",
        _is_zero(C * xi - sp.Matrix.vstack(om.cross(m * v), om.cross(I_b * om))),
        "symbolic",
    )
    checks["mass_matrix_symmetric"] = Check("D symmetric", D == D.T, "symbolic")
    rng = random.Random(0xFB)
    checks["mass_matrix_positive_definite"] = _positive_definite(spec, D, R, quat, I_b, rng)
    # Ḋ = 0 (D holds no pose or velocity), so Ḋ − 2C = −2C must be skew.
    constant = not (D.free_symbols & (set(spec.q) | set(xi)))
    N = -2 * C
    checks["skew_symmetry"] = Check(
        "Ḋ − 2C = −2C skew-symmetric (D constant)", constant and _is_zero(N + N.T), "symbolic"
    )

    # Spatial frame (the lecture's second derivation): v_s = R v_b, ω_s = R ω_b,
    # I_s = R I_b Rᵀ. The momentum I_s ω_s is differentiated directly; İ_s comes from
    # 𝐪̇ = ½ (0, ω_s) ⊗ 𝐪 (ω_s in world axes).
    I_r = [[P(e) for e in row] for row in I_b.tolist()]
    Is_r = _mm(_mm(R_r, I_r), _tr(R_r))
    quat_rate_s = [c * QQ(1, 2) for c in quaternion_product([zero, *oms_r], q_r)]
    Is_dot = [[ddt_r(e, quat_rate_s) for e in row] for row in Is_r]
    sk_s = [[P(e) for e in row] for row in skew(om_s).tolist()]
    Is_dot_expected = [
        [a - b for a, b in zip(r1, r2, strict=True)]
        for r1, r2 in zip(_mm(sk_s, Is_r), _mm(Is_r, sk_s), strict=True)
    ]
    checks["spatial_inertia_rate"] = Check(
        "İ_s = [ω_s]× I_s − I_s [ω_s]×, so d/dt(I_s ω_s) = I_s ω̇_s + ω_s × I_s ω_s",
        all(
            P.reduce(a - b) == 0
            for r1, r2 in zip(Is_dot, Is_dot_expected, strict=True)
            for a, b in zip(r1, r2, strict=True)
        ),
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    vs_r, ws_r = _mv(R_r, v_r), _mv(R_r, om_r)
    T_s = (
        P(m) * sum((c * c for c in vs_r), zero)
        + sum((a * b for a, b in zip(ws_r, _mv(Is_r, ws_r), strict=True)), zero)
    ) * QQ(1, 2)
    checks["kinetic_energy_frame_invariant"] = Check(
        "½ m|v_s|² + ½ ω_sᵀ I_s ω_s = ½ ξᵀ 𝔐 ξ",
        P.reduce(T_s - P(T)) == 0,
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    # Rotating the body equations by blockdiag(R, R) must give the spatial ones at
    # ξ_s = blockdiag(R, R) ξ, ξ̇_s = d/dt(blockdiag(R, R) ξ).
    rates = list(zip(xi_r, xid_r, strict=True))
    vs_dot = [ddt_r(e, extra=rates) for e in vs_r]
    ws_dot = [ddt_r(e, extra=rates) for e in ws_r]
    grav_s = [P(m) * P(gconst) * P(c) for c in up]
    spatial_lin = [P(m) * a + b for a, b in zip(vs_dot, grav_s, strict=True)]
    spatial_ang = [
        a + b for a, b in zip(_mv(Is_r, ws_dot), _cross(ws_r, _mv(Is_r, ws_r)), strict=True)
    ]
    lhs_r = [P(e) for e in lhs]
    rotated = _mv(R_r, lhs_r[:3]) + _mv(R_r, lhs_r[3:])
    checks["spatial_newton_euler"] = Check(
        "R·(body Newton–Euler) = spatial Newton–Euler: m v̇_s + m g e_z = f_s, "
        "I_s ω̇_s + ω_s × I_s ω_s = τ_s",
        all(P.reduce(a - b) == 0 for a, b in zip(rotated, spatial_lin + spatial_ang, strict=True)),
        "symbolic (remainder mod |𝐪|² − 1)",
    )

    I_s = R * I_b * R.T
    RR = sp.diag(R, R)
    T_s_expr = (m * (xi_s[:3, :].T * xi_s[:3, :])[0] + (om_s.T * I_s * om_s)[0]) / 2
    body_form = {
        "body_velocity": sp.ImmutableMatrix(xi),
        "body_acceleration": sp.ImmutableMatrix(xi_dot),
        "rotation": sp.ImmutableMatrix(R),
        "frame_rate": sp.ImmutableMatrix(W),
        "body_inertia": sp.ImmutableMatrix(I_b),
        "body_mass_matrix": sp.ImmutableMatrix(Mfrak),
        "momentum": sp.ImmutableMatrix(dL_dxi),
        "bias": sp.ImmutableMatrix(bias),
        "pose_rate": sp.ImmutableMatrix(pose_rate),
        "velocity_map": sp.ImmutableMatrix(J),
        "dL_dq_coordinates": sp.ImmutableMatrix(dL_dq_coords),
        "input_power": sp.ImmutableMatrix([(F.T * xi)[0]]),
        "spatial_velocity": sp.ImmutableMatrix(xi_s),
        "spatial_acceleration": sp.ImmutableMatrix(xi_s_dot),
        "spatial_from_body": sp.ImmutableMatrix(RR),
        "spatial_inertia": sp.ImmutableMatrix(I_s),
        "spatial_kinetic_energy": T_s_expr,
        "spatial_inertia_rate": sp.ImmutableMatrix(skew(om_s) * I_s - I_s * skew(om_s)),
        "spatial_mass_matrix": sp.ImmutableMatrix(sp.diag(m, m, m, I_s)),
        "spatial_bias": sp.ImmutableMatrix(
            sp.Matrix.vstack(sp.zeros(3, 1), skew(om_s) * (I_s * om_s))
        ),
        "spatial_gravity": sp.ImmutableMatrix(sp.Matrix.vstack(m * gconst * up, sp.zeros(3, 1))),
        "spatial_forces": sp.ImmutableMatrix(RR * F),
    }
    body_form["spatial_momentum"] = sp.ImmutableMatrix(  # lecture: ∂L/∂ω_s = I_s ω_s
        [sp.diff(body_form["spatial_kinetic_energy"], s) for s in xi_s]
    )
    body_form["spatial_equations"] = sp.ImmutableMatrix(
        body_form["spatial_mass_matrix"] * xi_s_dot
        + body_form["spatial_bias"]
        + body_form["spatial_gravity"]
    )

    reg, base = _regressor(spec, lhs, quat, rng, checks)
    der = FreeBodyDerivation(
        spec=spec,
        kinetic_energy=T,
        potential_energy=V,
        lagrangian=L,
        dL_dqdot=sp.ImmutableMatrix(dL_dxi),
        ddt_dL_dqdot=sp.ImmutableMatrix(ddt_dL),
        dL_dq=sp.ImmutableMatrix(dL_dq),
        generalized_forces=sp.ImmutableMatrix(F),
        mass_matrix=sp.ImmutableMatrix(D),
        christoffel=(),  # not applicable: ξ are quasi-velocities (see the step)
        christoffel_mls=(),
        coriolis_matrix=sp.ImmutableMatrix(C),
        gravity=sp.ImmutableMatrix(g),
        input_matrix=sp.ImmutableMatrix(B),
        regressor=reg,
        regressor_forms=(),
        base=base,
        checks=checks,
        steps=(),
        body_form=body_form,
    )
    # the steps quote the results, in both layouts (steps.in_both_layouts)
    der = replace(der, steps=tuple(in_both_layouts(lambda: _steps(der))))
    return der


def _positive_definite(
    spec: SystemSpec,
    D: sp.Matrix,
    R: sp.Matrix,
    quat: Sequence[sp.Symbol],
    I_b: sp.Matrix,
    rng: random.Random,
) -> Check:
    """D = 𝔐 at the default parameters (it holds no pose), and the spatial inertia
    R I_b Rᵀ (the lower block of the spatial mass matrix) at random exact rotations:
    Cholesky in rational arithmetic, so no tolerance is involved."""
    defaults = {p.symbol: sp.nsimplify(p.default) for p in spec.parameters}
    I_def = I_b.xreplace(defaults)
    try:
        sp.Matrix(D.xreplace(defaults)).cholesky(hermitian=False)
        for _ in range(N_ROTATIONS):
            Rn = R.xreplace(dict(zip(quat, _random_unit_quaternion(rng), strict=True)))
            (Rn * I_def * Rn.T).cholesky(hermitian=False)
    except ValueError as exc:
        return Check("D positive definite", False, "Cholesky (exact)", str(exc))
    return Check(
        "D positive definite",
        True,
        "Cholesky (exact) of D at the default parameters and of the spatial inertia "
        f"R I_b Rᵀ at {N_ROTATIONS} random rotations",
    )


def _regressor(
    spec: SystemSpec,
    lhs: sp.Matrix,
    quat: Sequence[sp.Symbol],
    rng: random.Random,
    checks: dict[str, Check],
) -> tuple[RegressorResult, BaseParameters | None]:
    """``Y θ = D ξ̇ + C ξ + g`` with θ the products of parameters (m, g m, the I entries).

    With the body frame at the COM the first moments m·c vanish, so of a rigid body's 10
    inertial parameters only m and the 6 entries of I_b remain (and g m, g being a parameter
    here). All columns are kept as base parameters when Y stacked at exact random states has
    full rank."""
    reg: RegressorResult = regressor(spec, lhs)
    if not reg.ok:
        return reg, None
    theta = sp.Matrix(reg.theta)
    checks["regressor"] = Check("Y θ = D ξ̇ + C ξ + g", _is_zero(reg.Y * theta - lhs), "symbolic")
    state = sorted(reg.Y.free_symbols - set(quat), key=str)
    blocks = []
    for _ in range(3):
        pt = {s: sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)) for s in state}
        pt.update(zip(quat, _random_unit_quaternion(rng), strict=True))
        blocks.append(reg.Y.xreplace(pt))
    p = len(reg.theta)
    if sp.Matrix.vstack(*blocks).rank() < p:
        return reg, None
    return reg, BaseParameters(reg.theta, reg.Y, tuple(range(p)), sp.ImmutableMatrix(sp.eye(p)), ())


# --- steps -------------------------------------------------------------------------------
def _rows(
    labels: Sequence[str], values: Sequence[sp.Expr], names: dict[sp.Symbol, str], label: str
) -> str:
    body = r" \\ ".join(
        f"{a} &= {latex_of(e, names, label=label)}" for a, e in zip(labels, values, strict=True)
    )
    return r"\begin{aligned}" + body + r"\end{aligned}"


def _steps(der: FreeBodyDerivation) -> tuple[Step, ...]:
    """The lesson's steps, in the lecture's order (L9, "Single-Object Dynamics")."""
    spec, bf = der.spec, der.body_form
    names = {sp.Symbol(k): v for k, v in body_velocity_latex().items()}
    names.update(spec.latex_names())

    def L(e: sp.Basic, label: str = "") -> str:
        return latex_of(e, names, label=label)

    qlat = ", ".join(names[s] for s in spec.q)
    xi = bf["body_velocity"]
    xlat = [names[s] for s in xi]
    chk = der.checks

    def tick(key: str) -> str:
        return r"\checkmark" if chk[key].ok else r"\times"

    steps: list[Step] = []

    def add(id_: str, title: str, latex: str, text: str) -> None:
        steps.append(Step(id_, title, latex, text))

    add(
        "coordinates",
        "Pose and body velocity",
        rf"q = ({qlat})^T,\quad q_w^2 + q_x^2 + q_y^2 + q_z^2 = 1,\quad "
        rf"\xi = \begin{{pmatrix}} v^b \\ \omega^b \end{{pmatrix}} = ({', '.join(xlat)})^T",
        "The pose is the position p of the centre of mass (world axes, metres) and a unit "
        "quaternion: 7 coordinates for 6 degrees of freedom. The velocity is the body twist "
        "ξ = (v_b, ω_b) in body axes. ω_b is not the time derivative of any coordinate (a "
        "quasi-velocity), so Lagrange's equations are written in ξ, not in q̇.",
    )
    add(
        "kinematics",
        "Rotation and pose rates",
        r"R_{\mathrm{world\,body}} = "
        + L(bf["rotation"], "R")
        + r",\quad \dot p = R\,v^b,\quad \dot{\mathbf q} = \tfrac12\,\mathbf q\otimes"
        r"(0, \omega^b),\quad R^T\dot R = "
        + L(bf["frame_rate"])
        + r" = [\omega^b]_\times\ "
        + tick("frozen_frame_rate"),
        "R turns body components into world components, R v = vec(q ⊗ (0, v) ⊗ q*), written "
        "on |q| = 1. The quaternion rate keeps |q| = 1, and RᵀṘ = [ω_b]× follows by reducing "
        "modulo |q|² − 1 (checked symbolically): the body frame turns at ω_b.",
    )
    add(
        "kinetic_energy",
        "Kinetic energy",
        r"T = \tfrac12\,\xi^T\mathfrak{M}\,\xi = "
        + L(der.kinetic_energy, "T")
        + r",\quad \mathfrak{M} = \begin{pmatrix} m\,\mathrm{Id}_{3\times3} & 0 \\ 0 & I^b "
        r"\end{pmatrix}",
        "The lecture's kinetic energy of a rigid body with its frame at the centre of mass: "
        "½ m |v_b|² + ½ ω_bᵀ I_b ω_b. 𝔐 is the body inertia matrix (6×6).",
    )
    add(
        "potential_energy",
        "Potential energy",
        "V = " + L(der.potential_energy, "V"),
        "Gravity acts along −z of the world: V = m g p_z. The lecture's body feels only the "
        "wrench (no potential energy): that is g = 0, the default.",
    )
    add(
        "lagrangian",
        "Lagrangian",
        "L = T - V = " + L(der.lagrangian, "L"),
        "The Lagrangian is the kinetic minus the potential energy.",
    )
    add(
        "dL_dqdot",
        "Momentum",
        r"\frac{\partial L}{\partial \xi} = \mathfrak{M}\,\xi = "
        + L(der.dL_dqdot, "p")
        + r":\quad \frac{\partial L}{\partial v^b} = m\,v^b,\ "
        r"\frac{\partial L}{\partial \omega^b} = I^b\omega^b",
        "Differentiate L with respect to the body velocities: the linear momentum m v_b and "
        "the angular momentum I_b ω_b about the centre of mass, both in body axes.",
    )
    ddt_rows = _rows(
        [rf"\frac{{d}}{{dt}}\frac{{\partial L}}{{\partial {x}}}" for x in xlat],
        der.ddt_dL_dqdot,
        names,
        r"\dot p",
    )
    add(
        "ddt",
        "Rate of the momentum in the moving frame",
        r"\frac{d}{dt}\Big|_{b(t_0)}\frac{\partial L}{\partial \xi} = \mathfrak{M}\dot\xi + "
        r"\begin{pmatrix}[\omega^b]_\times & 0 \\ 0 & [\omega^b]_\times\end{pmatrix}"
        r"\mathfrak{M}\,\xi:\quad " + ddt_rows,
        "The momentum must be differentiated in a frame that does not move: the frozen copy "
        "b(t₀) of the body frame. R_{b(t₀)b(t)} = R(t₀)ᵀR(t), so d/dt (R_{b(t₀)b(t)} 𝔐ξ) at "
        "t₀ = 𝔐ξ̇ + RᵀṘ 𝔐ξ with RᵀṘ = [ω_b]× — the lecture's body-frame acceleration rule, "
        "whose extra term is the Coriolis acceleration.",
    )
    add(
        "dL_dq",
        "Partial derivatives with respect to the pose",
        r"J^T\frac{\partial L}{\partial q} = " + L(der.dL_dq, "f") + r",\quad \dot q = J(q)\,\xi",
        "The pose part of Lagrange's equations is the change of L along the motion each ξ_k "
        "produces, Jᵀ ∂L/∂q with q̇ = J(q) ξ (Boltzmann–Hamel). T depends on ξ only, so "
        "only gravity appears: −(m g Rᵀ e_z, 0).",
    )
    eq_rows = [
        L(e, "E") + " &= " + L(f, "F")
        for e, f in zip(der.equations, der.generalized_forces, strict=True)
    ]
    add(
        "equations",
        "Body-frame Newton–Euler equations",
        r"\begin{aligned} m\dot v^b + \omega^b\times m v^b + m g R^T e_z &= f^b \\ "
        r"I^b\dot\omega^b + \omega^b\times I^b\omega^b &= \tau^b \end{aligned}\qquad"
        r"\begin{aligned}" + r" \\ ".join(eq_rows) + r"\end{aligned}",
        "Set d/dt ∂L/∂ξ − Jᵀ∂L/∂q equal to the body wrench F = (f_b, τ_b) about the centre "
        "of mass; F and ξ are dual (the input power is f_b·v_b + τ_b·ω_b = Fᵀξ), so "
        "B is the identity. These are the body-frame Newton–Euler equations.",
    )
    add(
        "matrix_form",
        "Matrix form",
        r"D\dot\xi + C(\xi)\,\xi + g(q) = B u,\quad D = \mathfrak{M} = " + L(der.mass_matrix, "d"),
        "Collect the ξ̇ terms: D is the body inertia matrix 𝔐, constant, symmetric and "
        "positive definite (it does not depend on the pose).",
    )
    add(
        "christoffel",
        "Christoffel symbols",
        r"c_{ijk}:\ \text{not applicable}",
        "No Christoffel symbols here: ξ are quasi-velocities, not rates of coordinates, and "
        "D = 𝔐 is constant, so c_ijk built from ∂D/∂q would all vanish and miss the ω_b× "
        "terms. The velocity terms come from the rotating frame instead (RᵀṘ = [ω_b]×).",
    )
    Cxi = der.coriolis_matrix * sp.Matrix(xi)
    add(
        "coriolis",
        "Coriolis matrix",
        r"C = \begin{pmatrix} m[\omega^b]_\times & 0 \\ 0 & -[I^b\omega^b]_\times"
        r"\end{pmatrix} = "
        + L(der.coriolis_matrix, "C")
        + r",\quad C\xi = \begin{pmatrix}\underbrace{\omega^b\times m v^b}_{\text{Coriolis}}"
        r" \\ \underbrace{\omega^b\times I^b\omega^b}_{\text{gyroscopic}}\end{pmatrix} = "
        + L(Cxi, "b")
        + r"\ "
        + tick("coriolis_bias"),
        "Write the ω_b× terms as C ξ. The linear block is ∂(ω_b × m v_b)/∂v_b = m[ω_b]×; "
        "the angular one uses ω × h = −[h]× ω with h = I_b ω_b, so both blocks are "
        "skew-symmetric ([ω_b]× I_b gives the same C ξ but is not skew). ω_b × m v_b is the "
        "Coriolis term of the body-frame acceleration, ω_b × I_b ω_b the gyroscopic torque.",
    )
    add(
        "gravity",
        "Gravity vector",
        r"g(q) = J^T\frac{\partial V}{\partial q} = \begin{pmatrix} m g R^T e_z \\ 0 "
        r"\end{pmatrix} = " + L(der.gravity, "g"),
        "Gravity in body components: the world force −m g e_z seen from the body, moved to "
        "the left-hand side. Through the centre of mass it has no torque.",
    )
    I_s = r"I^s = R I^b R^T"
    add(
        "spatial_frame",
        "Spatial-frame Newton–Euler equations",
        r"v^s = \dot p = R v^b,\ \omega^s = R\omega^b,\ "
        + I_s
        + r":\quad T = \tfrac12 m\|v^s\|^2 + \tfrac12 (\omega^s)^T I^s\omega^s,\quad "
        r"\frac{\partial L}{\partial \omega^s} = I^s\omega^s,\quad \dot I^s = [\omega^s]_\times"
        r" I^s - I^s[\omega^s]_\times,\quad \begin{pmatrix} m\,\mathrm{Id} & 0 \\ 0 & I^s "
        r"\end{pmatrix}\begin{pmatrix}\dot v^s \\ \dot\omega^s\end{pmatrix} + \begin{pmatrix}"
        r" m g e_z \\ \omega^s\times I^s\omega^s\end{pmatrix} = \begin{pmatrix} f^s \\ \tau^s"
        r"\end{pmatrix}\ " + tick("spatial_newton_euler"),
        "The same T in world velocities (checked). In the world frame the momentum I_s ω_s "
        "is differentiated directly; I_s changes as the body turns, İ_s = [ω_s]× I_s − "
        "I_s [ω_s]× (from q̇ = ½ (0, ω_s) ⊗ q), which gives the gyroscopic term ω_s × I_s ω_s "
        "and no Coriolis term. Rotating the body-frame equations by R gives exactly these, "
        "with f_s = R f_b and τ_s = R τ_b (checked symbolically).",
    )
    add(
        "skew_symmetry",
        "Skew-symmetry of Ḋ − 2C",
        r"\dot D - 2C = -2C,\quad (-2C)^T = 2C\ " + tick("skew_symmetry"),
        "D is constant, so Ḋ − 2C = −2C, skew because both blocks of C are: ξᵀ C ξ = 0, "
        "the velocity terms do no work (the kinetic energy changes only through F and g).",
    )
    reg = der.regressor
    if reg is not None and reg.ok:
        theta = r",\ ".join(sp.latex(t, symbol_names=names) for t in reg.theta)
        add(
            "regressor",
            "Linearity in the parameters",
            r"Y(q,\xi,\dot\xi)\,\theta = F,\quad \theta = ("
            + theta
            + r")^T,\quad Y = "
            + L(reg.Y, "y"),
            f"The equations are linear in {len(reg.theta)} products of parameters: the mass, "
            "the mass times g and the six entries of I_b"
            + ("; all of them are identifiable from the motion." if der.base is not None else "."),
        )
    return tuple(steps)
