"""The grasp in numbers: fingertip forces from joint torques and the balance of the box.

:func:`compile_grasp` lambdifies a :class:`~lagrangelab.mechanics.grasp.GraspModel`
(tips, Jacobians, the drawing's points); :func:`analyse` takes a pose, the four torques,
the box mass and the friction coefficient and returns the fingertip forces
``F_i = J_i^{-T} τ_i``, the net force and moment on the box, each contact's normal and
tangential force, and the verdict:

* ``slips`` — a finger does not press on its face (``F·n ≤ 0``) or its force leaves the
  friction cone ``|F·t| > μ F·n``;
* ``accelerates`` — the contacts hold but ``F_1 + F_2 + m_b g ≠ 0`` (or the moment is not
  zero): the box moves off with ``a = (F_1 + F_2 + m_b g) / m_b``;
* ``held`` — in both cones, and force and moment balance within :data:`TOLERANCE` of the
  weight.

The box is axis-aligned: its left face passes through the left fingertip, its right face
through the right one, its centre c midway between them; the inward normals are ±x.

:func:`balancing_forces` solves the balance for a given squeeze (the normal force of both
fingers) — the torques ``J_iᵀ F_i`` that hold the box — and the least squeeze that keeps
both forces in their cones.

>>> import lagrangelab as ll
>>> from lagrangelab.mechanics.grasp import grasp_model
>>> spec = ll.load_system("two_fingers")
>>> g = compile_grasp(grasp_model(spec))
>>> p = spec.defaults()
>>> q = [-2.0, 1.3, 2.0 - np.pi, -1.3]
>>> bal = balancing_forces(g, q, p, box_mass=0.2, squeeze=3.0, mu=0.5)
>>> r = analyse(g, q, bal["tau"], p, box_mass=0.2, mu=0.5)
>>> r["verdict"], round(bal["squeeze_min"], 3)
('held', 1.962)
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import sympy as sp

from ..mechanics.grasp import GraspModel

__all__ = ["TOLERANCE", "CompiledGrasp", "analyse", "balancing_forces", "compile_grasp"]

TOLERANCE = 0.02
"""The box counts as balanced when |net force| and |net moment| / (box width) are below
this fraction of its weight (sliders never hit an exact zero)."""
SINGULAR = 1e-6  # |det J| / (l1 l2) below this: the finger is stretched or folded


@dataclass(frozen=True)
class CompiledGrasp:
    model: GraspModel
    q_names: tuple[str, ...]
    p_names: tuple[str, ...]
    joints: tuple[tuple[int, int], tuple[int, int]]  # coordinate indices of each finger
    _tips: Any
    _jacobians: Any
    _points: Any
    _rods: Any

    def args(
        self, q: Sequence[float], params: Mapping[str, float]
    ) -> tuple[list[float], list[float]]:
        return [float(x) for x in q], [float(params[n]) for n in self.p_names]

    def tips(self, q: Sequence[float], params: Mapping[str, float]) -> np.ndarray:
        """The fingertips, shape (2, 2): rows p_1, p_2."""
        return np.asarray(self._tips(*self.args(q, params)), float).reshape(2, 2)

    def jacobians(self, q: Sequence[float], params: Mapping[str, float]) -> np.ndarray:
        """J_1, J_2, shape (2, 2, 2)."""
        return np.asarray(self._jacobians(*self.args(q, params)), float).reshape(2, 2, 2)

    def drawing(self, q: Sequence[float], params: Mapping[str, float]) -> dict[str, Any]:
        """The named points and rods of the system's ``visual``, as [x, y]."""
        names = list(self.model.points)
        pts = np.asarray(self._points(*self.args(q, params)), float).reshape(-1, 2)
        rods = np.asarray(self._rods(*self.args(q, params)), float).reshape(-1, 2, 2)
        return {
            "points": {n: pts[k].tolist() for k, n in enumerate(names)},
            "rods": [
                {"name": r[0], "from": rods[k][0].tolist(), "to": rods[k][1].tolist()}
                for k, r in enumerate(self.model.rods)
            ],
        }


def compile_grasp(model: GraspModel) -> CompiledGrasp:
    spec = model.spec
    q = list(spec.q)
    p = list(spec.params)
    tips = sp.Matrix([list(f.tip) for f in model.fingers])
    jac = sp.Matrix([[*f.J] for f in model.fingers])
    pts = sp.Matrix([list(v) for v in model.points.values()] or [[0, 0]])
    rods = sp.Matrix([[*a, *b] for _, a, b in model.rods] or [[0, 0, 0, 0]])

    def f(M: sp.Matrix) -> Callable[..., Any]:
        fn: Callable[..., Any] = sp.lambdify([q, p], M, modules="numpy", cse=True)
        return fn

    idx = {s.name: k for k, s in enumerate(q)}
    joints = tuple(tuple(idx[j] for j in fi.joints) for fi in model.fingers)
    return CompiledGrasp(
        model,
        tuple(s.name for s in q),
        tuple(s.name for s in p),
        joints,  # type: ignore[arg-type]
        f(tips),
        f(jac),
        f(pts),
        f(rods),
    )


def _geometry(tips: np.ndarray) -> dict[str, Any]:
    left, right = (0, 1) if tips[0, 0] <= tips[1, 0] else (1, 0)
    normals = np.zeros((2, 2))
    normals[left] = (1.0, 0.0)  # the left finger presses the left face: inward is +x
    normals[right] = (-1.0, 0.0)
    center = tips.mean(axis=0)
    width = float(abs(tips[1, 0] - tips[0, 0]))
    return {"normals": normals, "center": center, "width": width}


def _fmt(x: float) -> str:
    """A number for a sentence: 3 digits, round-off (|x| < 1e-9) as 0."""
    return f"{0.0 if abs(x) < 1e-9 else x:.3g}"


def _cross(r: np.ndarray, f: np.ndarray) -> float:
    return float(r[0] * f[1] - r[1] * f[0])


def fingertip_forces(
    J: np.ndarray, tau: Sequence[float], joints: tuple[tuple[int, int], tuple[int, int]]
) -> tuple[np.ndarray, list[str]]:
    """``F_i = J_i^{-T} τ_i`` for both fingers; a singular finger gets NaN and a note."""
    torques = np.asarray(tau, float)
    F = np.full((2, 2), np.nan)
    notes = []
    for i in range(2):
        Ji = J[i]
        scale = max(float(np.abs(Ji).max()), 1e-12) ** 2
        if abs(np.linalg.det(Ji)) / scale < SINGULAR:
            notes.append(f"finger {i + 1} is at a singular pose (det J = 0): J^T is not invertible")
            continue
        F[i] = np.linalg.solve(Ji.T, torques[list(joints[i])])
    return F, notes


def analyse(
    grasp: CompiledGrasp,
    q: Sequence[float],
    tau: Sequence[float],
    params: Mapping[str, float],
    *,
    box_mass: float,
    mu: float,
) -> dict[str, Any]:
    """Forces, balance and verdict of the box held at pose ``q`` with torques ``tau``
    (one per coordinate, in the system's order)."""
    g = float(params.get("g", 9.81))
    tips = grasp.tips(q, params)
    J = grasp.jacobians(q, params)
    geo = _geometry(tips)
    F, notes = fingertip_forces(J, tau, grasp.joints)
    weight = np.array([0.0, -box_mass * g])
    out: dict[str, Any] = {
        "tips": tips.tolist(),
        "jacobians": J.tolist(),
        "center": geo["center"].tolist(),
        "width": geo["width"],
        "weight": weight.tolist(),
        "notes": notes,
    }
    if np.isnan(F).any() or tips[0, 0] == tips[1, 0]:
        out.update(verdict="slips", reason=" ".join(notes) or "the fingertips meet")
        out.update(forces=None, net=None, moment=None, contacts=None, acceleration=None)
        return out
    net = F[0] + F[1] + weight
    moment = sum(_cross(tips[i] - geo["center"], F[i]) for i in range(2))
    contacts = []
    for i in range(2):
        n = geo["normals"][i]
        fn = float(F[i] @ n)
        ft = float(F[i, 1])  # the tangent of a vertical face is ±y
        contacts.append(
            {"normal": fn, "tangential": ft, "limit": mu * max(fn, 0.0), "normal_dir": n.tolist()}
        )
    W = box_mass * g
    tol_force = TOLERANCE * W
    tol_moment = TOLERANCE * W * max(geo["width"], 1e-3)
    pressing = [c["normal"] > 0 for c in contacts]
    in_cone = [abs(c["tangential"]) <= c["limit"] + 1e-12 for c in contacts]
    if not all(pressing):
        k = pressing.index(False)
        verdict, reason = "slips", f"finger {k + 1} does not press on the box (F·n ≤ 0)"
    elif not all(in_cone):
        k = in_cone.index(False)
        c = contacts[k]
        verdict = "slips"
        reason = (
            f"finger {k + 1}'s force leaves its friction cone: |F_t| = {_fmt(abs(c['tangential']))}"
            f" N > μ F_n = {_fmt(c['limit'])} N"
        )
    elif np.linalg.norm(net) > tol_force or abs(moment) > tol_moment:
        verdict = "accelerates"
        a = net / box_mass
        reason = (
            f"the forces do not balance: net force ({_fmt(net[0])}, {_fmt(net[1])}) N, moment "
            f"{_fmt(moment)} N m; the box starts with a = ({_fmt(a[0])}, {_fmt(a[1])}) m/s²"
        )
    else:
        verdict, reason = "held", "both forces are in their cones and the box is balanced"
    out.update(
        forces=F.tolist(),
        net=net.tolist(),
        moment=moment,
        contacts=contacts,
        acceleration=(net / box_mass).tolist(),
        verdict=verdict,
        reason=reason,
    )
    return out


def balancing_forces(
    grasp: CompiledGrasp,
    q: Sequence[float],
    params: Mapping[str, float],
    *,
    box_mass: float,
    squeeze: float,
    mu: float,
) -> dict[str, Any] | None:
    """The fingertip forces that hold the box with normal force ``squeeze`` on both faces,
    the joint torques ``τ_i = J_iᵀ F_i`` that make them, and the least squeeze for which
    both forces stay in their friction cones (``None`` if none does); ``None`` altogether
    when the fingertips are above one another (no box fits between them)."""
    g = float(params.get("g", 9.81))
    tips = grasp.tips(q, params)
    J = grasp.jacobians(q, params)
    geo = _geometry(tips)
    if geo["width"] < 1e-9:
        return None
    r = tips - geo["center"]
    nx = geo["normals"][:, 0]  # ±1
    # unknowns F1y, F2y; F_ix = squeeze · n_ix. Rows: Σ F_y = m g; Σ r × F = 0.
    A = np.array([[1.0, 1.0], [r[0, 0], r[1, 0]]])
    W = box_mass * g

    def vertical(N: float) -> np.ndarray:
        b = np.array([W, N * (r[0, 1] * nx[0] + r[1, 1] * nx[1])])
        return np.linalg.solve(A, b)

    Fy = vertical(squeeze)
    F = np.column_stack([squeeze * nx, Fy])
    tau = np.zeros(len(grasp.q_names))
    for i in range(2):
        tau[list(grasp.joints[i])] = J[i].T @ F[i]
    # F_iy = a_i + b_i N; cone |a_i + b_i N| ≤ μ N  ⇔  (μ − b_i) N ≥ a_i, (μ + b_i) N ≥ −a_i
    a = vertical(0.0)
    b = vertical(1.0) - a
    lows = [0.0]
    for ai, bi in zip(a, b, strict=True):
        for coef, rhs in ((mu - bi, ai), (mu + bi, -ai)):
            if coef > 1e-12:
                lows.append(rhs / coef)
            elif rhs > 1e-12:
                lows.append(float("inf"))
    least = max(lows)
    return {
        "forces": F.tolist(),
        "tau": tau.tolist(),
        "squeeze_min": float(least) if math.isfinite(least) else None,
    }
