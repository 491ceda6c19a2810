"""The free body in world axes (the lecture's second derivation; Modern Robotics §8.2.2):
``v_s = R v_b``, ``ω_s = R ω_b``, ``I_s = R I_b Rᵀ``, and the spatial Newton–Euler equations
``m v̇_s + m g e_z = f_s``, ``I_s ω̇_s + ω_s × I_s ω_s = τ_s`` — checked to be the body-frame
equations rotated by ``blockdiag(R, R)``, exactly on ``|𝐪| = 1``.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp
from sympy.polys.domains import QQ

from ..results import Check
from .pose import Pose, quaternion_product, skew
from .ring import cross, matmul, matvec, transpose

__all__ = ["spatial_checks", "spatial_form"]


def spatial_checks(
    pose: Pose,
    *,
    m: sp.Symbol,
    I_b: sp.Matrix,
    gconst: sp.Expr,
    up: sp.Matrix,
    xi: Sequence[sp.Symbol],
    xi_dot: Sequence[sp.Symbol],
    om_s: Sequence[sp.Symbol],
    T: sp.Expr,
    lhs: sp.Matrix,
) -> dict[str, Check]:
    """İ_s, the kinetic energy in both frames, and R·(body equations) = spatial equations.

    ``lhs`` is the body-frame ``D ξ̇ + C ξ + g``; ``T`` the kinetic energy ``½ ξᵀ 𝔐 ξ``.
    The momentum ``I_s ω_s`` is differentiated directly; ``İ_s`` comes from
    ``𝐪̇ = ½ (0, ω_s) ⊗ 𝐪`` (ω_s in world axes)."""
    P, q_r, R_r = pose.ring, pose.quaternion_r, pose.rotation_r
    zero = P.ring.zero
    xi_r = [P.gen[s] for s in xi]
    xid_r = [P.gen[s] for s in xi_dot]
    v_r, om_r, oms_r = xi_r[:3], xi_r[3:], [P.gen[s] for s in om_s]
    checks: dict[str, Check] = {}
    I_r = [[P(e) for e in row] for row in I_b.tolist()]
    Is_r = matmul(matmul(R_r, I_r), transpose(R_r))
    quat_rate_s = [c * QQ(1, 2) for c in quaternion_product([zero, *oms_r], q_r)]
    Is_dot = [[pose.ddt(e, quat_rate_s) for e in row] for row in Is_r]
    sk_s = [[P(e) for e in row] for row in skew(sp.Matrix(om_s)).tolist()]
    Is_dot_expected = [
        [a - b for a, b in zip(r1, r2, strict=True)]
        for r1, r2 in zip(matmul(sk_s, Is_r), matmul(Is_r, sk_s), strict=True)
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
    vs_r, ws_r = matvec(R_r, v_r), matvec(R_r, om_r)
    T_s = (
        P(m) * sum((c * c for c in vs_r), zero)
        + sum((a * b for a, b in zip(ws_r, matvec(Is_r, ws_r), strict=True)), zero)
    ) * QQ(1, 2)
    checks["kinetic_energy_frame_invariant"] = Check(
        "½ m|v_s|² + ½ ω_sᵀ I_s ω_s = ½ ξᵀ 𝔐 ξ",
        P.reduce(T_s - P(T)) == 0,
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    # Rotating the body equations by blockdiag(R, R) must give the spatial ones at
    # ξ_s = blockdiag(R, R) ξ, ξ̇_s = d/dt(blockdiag(R, R) ξ).
    rates = list(zip(xi_r, xid_r, strict=True))
    vs_dot = [pose.ddt(e, extra=rates) for e in vs_r]
    ws_dot = [pose.ddt(e, extra=rates) for e in ws_r]
    grav_s = [P(m) * P(gconst) * P(c) for c in up]
    spatial_lin = [P(m) * a + b for a, b in zip(vs_dot, grav_s, strict=True)]
    spatial_ang = [
        a + b for a, b in zip(matvec(Is_r, ws_dot), cross(ws_r, matvec(Is_r, ws_r)), strict=True)
    ]
    lhs_r = [P(e) for e in lhs]
    rotated = matvec(R_r, lhs_r[:3]) + matvec(R_r, lhs_r[3:])
    checks["spatial_newton_euler"] = Check(
        "R·(body Newton–Euler) = spatial Newton–Euler: m v̇_s + m g e_z = f_s, "
        "I_s ω̇_s + ω_s × I_s ω_s = τ_s",
        all(P.reduce(a - b) == 0 for a, b in zip(rotated, spatial_lin + spatial_ang, strict=True)),
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    return checks


def spatial_form(
    R: sp.Matrix,
    *,
    m: sp.Symbol,
    I_b: sp.Matrix,
    gconst: sp.Expr,
    up: sp.Matrix,
    xi_s: sp.Matrix,
    xi_s_dot: sp.Matrix,
    F: sp.Matrix,
) -> dict[str, sp.Basic]:
    """The spatial form's entries of ``body_form``: velocities, ``I_s``, ``T_s``, the mass
    matrix, bias, gravity and forces, the momentum ``∂L/∂ξ_s`` and the equations."""
    om_s = xi_s[3:, :]
    I_s = R * I_b * R.T
    RR = sp.diag(R, R)
    T_s_expr = (m * (xi_s[:3, :].T * xi_s[:3, :])[0] + (om_s.T * I_s * om_s)[0]) / 2
    form: dict[str, sp.Basic] = {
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
    form["spatial_momentum"] = sp.ImmutableMatrix(  # lecture: ∂L/∂ω_s = I_s ω_s
        [sp.diff(form["spatial_kinetic_energy"], s) for s in xi_s]
    )
    form["spatial_equations"] = sp.ImmutableMatrix(
        form["spatial_mass_matrix"] * xi_s_dot + form["spatial_bias"] + form["spatial_gravity"]
    )
    return form
