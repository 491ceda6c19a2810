"""A planar grasp with two fingers: fingertip Jacobians, τ = Jᵀ F, and the balance of a box.

A system qualifies when its ``visual`` names two points ``tip1`` and ``tip2`` (the
fingertips, as expressions of q and the parameters; e.g. ``lessons/8-grasping/
two_fingers.yaml``). Finger i's joints are the coordinates its tip depends on — two for
a planar two-link finger — and its Jacobian is

    J_i(q) = ∂p_i/∂q_i   (2×2),     ṗ_i = J_i q̇_i.

A force F_i that the fingertip exerts on an object does work at the rate F_i·ṗ_i =
(J_iᵀ F_i)·q̇_i, so the joint torques that produce it in a finger at rest are
``τ_i = J_iᵀ F_i`` (the lecture's Q1) and, where det J_i ≠ 0, ``F_i = J_i^{-T} τ_i``.
A box held by the two fingertips is at rest when (Q2)

    F_1 + F_2 + m_b g = 0,    (p_1 − c) × F_1 + (p_2 − c) × F_2 = 0,

with ``g = (0, −g)`` and c the box's centre, and each force lies in its friction cone
``|F_i · t| ≤ μ F_i · n_i`` about the inward normal n_i of the face it presses.

>>> import lagrangelab as ll
>>> spec = ll.load_system("two_fingers")
>>> model = grasp_model(spec)
>>> [f.joints for f in model.fingers]
[('q1', 'q2'), ('q3', 'q4')]
>>> model.fingers[0].det
l1*l2*sin(q2)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import sympy as sp

from .spec import SystemSpec

__all__ = ["Finger", "GraspError", "GraspModel", "grasp_model"]

TIPS = ("tip1", "tip2")


class GraspError(ValueError):
    """The system is not a two-finger planar grasp (the message says why)."""


@dataclass(frozen=True)
class Finger:
    """One finger: its joints, fingertip position, Jacobian, and F = J^{-T} τ."""

    name: str
    joints: tuple[str, ...]
    tip: sp.ImmutableMatrix  # 2×1: p_i(q)
    J: sp.ImmutableMatrix  # 2×2: ∂p_i/∂q_i
    det: sp.Expr
    force_of_torque: sp.ImmutableMatrix  # 2×1: J^{-T} τ_i in the symbols tau<j>
    torques: tuple[sp.Symbol, ...]

    @property
    def JT(self) -> sp.ImmutableMatrix:
        return sp.ImmutableMatrix(self.J.T)


@dataclass(frozen=True)
class GraspModel:
    """The two fingers of ``spec`` and the named points of its drawing (2-vectors)."""

    spec: SystemSpec
    fingers: tuple[Finger, Finger]
    points: dict[str, sp.ImmutableMatrix]
    rods: tuple[tuple[str, sp.ImmutableMatrix, sp.ImmutableMatrix], ...]

    def latex(self) -> dict[str, list[Any]]:
        """Each finger's p_i, J_i, J_iᵀ, det J_i and F_i = J_i^{-T} τ_i as LaTeX."""
        names = {s: t for s, t in self.spec.latex_names().items()}

        def tex(e: sp.Basic) -> str:
            printed: str = sp.latex(e, symbol_names=names)
            return printed

        out: list[dict[str, Any]] = []
        for k, f in enumerate(self.fingers, start=1):
            tau = sp.Matrix(f.torques)
            wrt = ", ".join(names.get(sp.Symbol(j), j) for j in f.joints)
            out.append(
                {
                    "name": f.name,
                    "joints": list(f.joints),
                    "tip": rf"p_{k} = {tex(f.tip)}",
                    "J": rf"J_{k} = \frac{{\partial p_{k}}}{{\partial ({wrt})}} = {tex(f.J)}",
                    "JT": rf"{tex(tau)} = J_{k}^T F_{k} = {tex(f.JT)} F_{k}",
                    "det": rf"\det J_{k} = {tex(f.det)}",
                    "F": rf"F_{k} = J_{k}^{{-T}} {tex(tau)} = {tex(f.force_of_torque)}",
                }
            )
        return {
            "fingers": out,
            "balance": [
                r"F_1 + F_2 + m_b \begin{bmatrix} 0 \\ -g \end{bmatrix} = 0",
                r"(p_1 - c) \times F_1 + (p_2 - c) \times F_2 = 0",
                r"|F_i \cdot t| \le \mu\, F_i \cdot n_i, \quad F_i \cdot n_i > 0",
            ],
        }


def _visual_point(spec: SystemSpec, name: str) -> sp.ImmutableMatrix | None:
    for v in spec.visual:
        if v.name == name and v.at is not None:
            return sp.ImmutableMatrix([sp.sympify(v.at[0]), sp.sympify(v.at[1])])
    return None


def grasp_model(spec: SystemSpec) -> GraspModel:
    """The fingers of a system with visual points ``tip1`` and ``tip2`` (else
    :class:`GraspError`)."""
    q = {s.name: s for s in spec.q}
    fingers = []
    for k, tip_name in enumerate(TIPS, start=1):
        tip = _visual_point(spec, tip_name)
        if tip is None:
            raise GraspError(f"{spec.id} has no visual point {tip_name!r} (a fingertip)")
        joints = tuple(n for n in q if tip.has(q[n]))
        if len(joints) != 2:
            raise GraspError(
                f"{spec.id}: {tip_name} depends on {len(joints)} coordinates; a planar "
                "finger here has two joints"
            )
        J = tip.jacobian([q[n] for n in joints]).applyfunc(sp.expand)
        det = sp.trigsimp(sp.factor(sp.expand_trig(J.det())))
        # τ of joint q_j is named tau<j> (the inputs of two_fingers.yaml)
        torques = tuple(sp.Symbol(f"tau{spec.q.index(q[n]) + 1}") for n in joints)
        # J^{-T} τ by the adjugate: (Jᵀ)⁻¹ = adj(Jᵀ) / det J
        F = (J.T.adjugate() * sp.Matrix(torques) / det).applyfunc(sp.factor)
        fingers.append(
            Finger(
                f"finger {k}",
                joints,
                sp.ImmutableMatrix(tip),
                sp.ImmutableMatrix(J),
                det,
                sp.ImmutableMatrix(F),
                torques,
            )
        )
    points = {}
    rods = []
    for v in spec.visual:
        if v.at is not None:
            points[v.name] = sp.ImmutableMatrix([sp.sympify(v.at[0]), sp.sympify(v.at[1])])
        elif v.start is not None and v.end is not None:
            rods.append(
                (
                    v.name,
                    sp.ImmutableMatrix([sp.sympify(v.start[0]), sp.sympify(v.start[1])]),
                    sp.ImmutableMatrix([sp.sympify(v.end[0]), sp.sympify(v.end[1])]),
                )
            )
    return GraspModel(spec, (fingers[0], fingers[1]), points, tuple(rods))
