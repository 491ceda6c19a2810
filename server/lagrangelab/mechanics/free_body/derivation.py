"""The free rigid body's derivation: Lagrange's equations in the body twist ξ give the
body-frame Newton–Euler equations ``D ξ̇ + C ξ + g = B u`` (the package doc has the lecture's
equations), with their checks, the regressor and the lesson steps.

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

import sympy as sp

from ..regressor import regressor
from ..results import BaseParameters, Check, FreeBodyDerivation, RegressorResult
from ..spec import SpecError, SystemSpec
from ..steps import in_both_layouts
from .pose import (
    SPATIAL_VELOCITY_NAMES,
    body_acceleration_symbols,
    body_velocity_symbols,
    pose_kinematics,
    skew,
)
from .ring import UnitQuaternionRing, is_zero, random_unit_quaternion
from .spatial import spatial_checks, spatial_form
from .steps import free_body_steps

__all__ = ["INERTIA_NAMES", "derive_free_body"]

INERTIA_NAMES: tuple[str, ...] = ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")
"""Parameter names of the inertia tensor about the COM, body axes (tensor entries)."""

N_ROTATIONS = 8  # random rational rotations for the sampled checks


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
    P = UnitQuaternionRing([*p, *xi, *xi_dot, *om_s, *params], quat)
    # Kinematics: R, the pose rates q̇ = J ξ and RᵀṘ = [ω_b]×, derived and checked (.pose)
    pose = pose_kinematics(P, quat, list(xi))
    checks: dict[str, Check] = dict(pose.checks)
    R, W, pose_rate, J = pose.rotation, pose.frame_rate, pose.pose_rate, pose.velocity_map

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
        is_zero(ddt_dL - dL_dq - lhs),
        "symbolic",
    )
    checks["coriolis_bias"] = Check(
        "C ξ = (ω_b × m v_b, ω_b × I_b ω_b): Coriolis and gyroscopic terms",
        is_zero(C * xi - sp.Matrix.vstack(om.cross(m * v), om.cross(I_b * om))),
        "symbolic",
    )
    checks["mass_matrix_symmetric"] = Check("D symmetric", D == D.T, "symbolic")
    rng = random.Random(0xFB)
    checks["mass_matrix_positive_definite"] = _positive_definite(spec, D, R, quat, I_b, rng)
    # Ḋ = 0 (D holds no pose or velocity), so Ḋ − 2C = −2C must be skew.
    constant = not (D.free_symbols & (set(spec.q) | set(xi)))
    N = -2 * C
    checks["skew_symmetry"] = Check(
        "Ḋ − 2C = −2C skew-symmetric (D constant)", constant and is_zero(N + N.T), "symbolic"
    )

    # Spatial frame (the lecture's second derivation): the same equations in world axes
    checks.update(
        spatial_checks(
            pose, m=m, I_b=I_b, gconst=gconst, up=up, xi=xi, xi_dot=xi_dot, om_s=om_s, T=T, lhs=lhs
        )
    )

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
        **spatial_form(R, m=m, I_b=I_b, gconst=gconst, up=up, xi_s=xi_s, xi_s_dot=xi_s_dot, F=F),
    }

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
    der = replace(der, steps=tuple(in_both_layouts(lambda: free_body_steps(der))))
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
            Rn = R.xreplace(dict(zip(quat, random_unit_quaternion(rng), strict=True)))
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
    checks["regressor"] = Check("Y θ = D ξ̇ + C ξ + g", is_zero(reg.Y * theta - lhs), "symbolic")
    state = sorted(reg.Y.free_symbols - set(quat), key=str)
    blocks = []
    for _ in range(3):
        pt = {s: sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)) for s in state}
        pt.update(zip(quat, random_unit_quaternion(rng), strict=True))
        blocks.append(reg.Y.xreplace(pt))
    p = len(reg.theta)
    if sp.Matrix.vstack(*blocks).rank() < p:
        return reg, None
    return reg, BaseParameters(reg.theta, reg.Y, tuple(range(p)), sp.ImmutableMatrix(sp.eye(p)), ())
