"""The free body's pose and velocities: the unit quaternion's rotation ``R_world_body``, the
pose rates ``ṗ = R v_b``, ``𝐪̇ = ½ 𝐪 ⊗ (0, ω_b)`` and the frame rate ``RᵀṘ = [ω_b]×``,
derived (on ``|𝐪| = 1``, :mod:`.ring`) and checked, with the names and LaTeX of the body and
spatial velocities.

>>> import sympy as sp
>>> from lagrangelab.mechanics.free_body.ring import UnitQuaternionRing
>>> quat = sp.symbols("qw qx qy qz")
>>> xi = body_velocity_symbols()
>>> pose = pose_kinematics(UnitQuaternionRing([*xi], quat), quat, xi)
>>> pose.rotation[2, 2], all(c.ok for c in pose.checks.values())
(-2*qx**2 - 2*qy**2 + 1, True)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp
from sympy.polys.domains import QQ

from ..results import Check
from .ring import PolyElement, UnitQuaternionRing, is_zero, matmul, to_matrix, transpose

__all__ = [
    "BODY_VELOCITY_NAMES",
    "SPATIAL_VELOCITY_NAMES",
    "Pose",
    "body_acceleration_symbols",
    "body_velocity_latex",
    "body_velocity_symbols",
    "pose_kinematics",
    "quaternion_product",
    "skew",
]

BODY_VELOCITY_NAMES: tuple[str, ...] = ("vx_b", "vy_b", "vz_b", "wx_b", "wy_b", "wz_b")
"""Body twist ``ξ = (v_b, ω_b)``, body components; accelerations add ``_dot``."""

SPATIAL_VELOCITY_NAMES: tuple[str, ...] = ("vx_s", "vy_s", "vz_s", "wx_s", "wy_s", "wz_s")
"""World-frame velocities ``(v_s, ω_s) = (ṗ, R ω_b)`` of the spatial form (``body_form``)."""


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


@dataclass(frozen=True)
class Pose:
    """The kinematics of the pose, on the ring (``_r``: reduced on |𝐪| = 1) and as sympy."""

    ring: UnitQuaternionRing
    quaternion_r: list[PolyElement]
    rotation_r: list[list[PolyElement]]
    """``R_world_body``, the textbook 1 − 2(qy² + qz²) … form."""
    quaternion_rate_r: list[PolyElement]
    """``𝐪̇ = ½ 𝐪 ⊗ (0, ω_b)``."""
    rotation: sp.Matrix
    frame_rate: sp.Matrix
    """``RᵀṘ``, derived; it is ``[ω_b]×`` (``checks["frozen_frame_rate"]``)."""
    pose_rate: sp.Matrix
    """``q̇ = (R v_b, 𝐪̇)``, 7×1."""
    velocity_map: sp.Matrix
    """``J(q)`` with ``q̇ = J ξ``, 7×6."""
    checks: dict[str, Check]

    def ddt(
        self,
        f: PolyElement,
        rates: Sequence[PolyElement] | None = None,
        extra: Sequence[tuple[PolyElement, PolyElement]] = (),
    ) -> PolyElement:
        """d/dt on the ring: chain rule through 𝐪 (at ``rates``, by default the body
        ``𝐪̇``) and any (symbol, rate) in ``extra``."""
        rates = self.quaternion_rate_r if rates is None else rates
        out = sum(
            (f.diff(a) * b for a, b in zip(self.quaternion_r, rates, strict=True)),
            self.ring.ring.zero,
        )
        for a, b in extra:
            out += f.diff(a) * b
        return out


def pose_kinematics(
    P: UnitQuaternionRing, quat: Sequence[sp.Symbol], xi: Sequence[sp.Symbol]
) -> Pose:
    """``R``, the pose rates and ``RᵀṘ`` of the quaternion ``quat`` with the body twist
    ``xi = (v_b, ω_b)``, and the checks that they are what the lecture says."""
    q_r = [P.gen[s] for s in quat]
    om_r = [P.gen[s] for s in xi[3:]]
    v, om = sp.Matrix(xi[:3]), sp.Matrix(xi[3:])
    checks: dict[str, Check] = {}
    # R v = vec(𝐪 ⊗ (0, v) ⊗ 𝐪*), reduced on |𝐪| = 1 to the textbook 1 − 2(qy² + qz²) …
    # form; 𝐪̇ = ½ 𝐪 ⊗ (0, ω_b) because ω_b is in body axes.
    zero, one = P.ring.zero, P.ring.one
    conj = [q_r[0], -q_r[1], -q_r[2], -q_r[3]]
    basis = ([one, zero, zero], [zero, one, zero], [zero, zero, one])
    cols = [quaternion_product(quaternion_product(q_r, [zero, *e]), conj)[1:] for e in basis]
    R_r = [[P.reduce(cols[j][i]) for j in range(3)] for i in range(3)]
    quat_rate_r = [c * QQ(1, 2) for c in quaternion_product(q_r, [zero, *om_r])]

    def ddt_r(f: PolyElement) -> PolyElement:
        return sum((f.diff(a) * b for a, b in zip(q_r, quat_rate_r, strict=True)), zero)

    checks["quaternion_norm_preserved"] = Check(
        "𝐪·𝐪̇ = 0: 𝐪̇ = ½ 𝐪 ⊗ (0, ω_b) keeps |𝐪| = 1",
        sum((a * b for a, b in zip(q_r, quat_rate_r, strict=True)), zero) == 0,
        "symbolic",
        "so reducing modulo |𝐪|² − 1 after a time derivative is legitimate",
    )
    RtR = [[P.reduce(e) for e in row] for row in matmul(transpose(R_r), R_r)]
    checks["rotation_orthogonal"] = Check(
        "RᵀR = 1 on |𝐪| = 1",
        RtR == [[one if i == j else zero for j in range(3)] for i in range(3)],
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    W_r = [
        [P.reduce(e) for e in row]
        for row in matmul(transpose(R_r), [[ddt_r(e) for e in row] for row in R_r])
    ]
    R = to_matrix(R_r)
    W = to_matrix(W_r)  # RᵀṘ, derived; it is [ω_b]× (checked next)
    checks["frozen_frame_rate"] = Check(
        "RᵀṘ = [ω_b]× (the rate of the frozen body frame b(t₀))",
        is_zero(W - skew(om)),
        "symbolic (remainder mod |𝐪|² − 1)",
    )
    pose_rate = sp.Matrix.vstack(R * v, to_matrix(quat_rate_r))
    J = pose_rate.jacobian(sp.Matrix(xi))  # q̇ = J(q) ξ, 7×6
    return Pose(P, q_r, R_r, quat_rate_r, R, W, pose_rate, J, checks)
