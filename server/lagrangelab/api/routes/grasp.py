"""The ``grasp`` widget: joint torques to fingertip forces, and the balance of a held box.

* ``GET /api/systems/{id}/grasp`` — the fingers of a two-finger system (one whose
  ``visual`` names ``tip1`` and ``tip2``): each fingertip ``p_i(q)``, its Jacobian
  ``J_i = ∂p_i/∂q_i``, ``τ_i = J_iᵀ F_i``, ``det J_i`` and ``F_i = J_i^{-T} τ_i`` as LaTeX
  derived with sympy (:mod:`lagrangelab.mechanics.grasp`), and the balance conditions.
* ``POST /api/systems/{id}/grasp {q, tau, params?, box_mass?, mu?, squeeze?}`` — at pose
  ``q`` with joint torques ``tau``: the fingertip forces, the net force and moment on the
  box, each contact's normal and tangential force, the verdict held / slips / accelerates
  and why (:mod:`lagrangelab.numeric.grasp`); the drawing's points; and the torques that
  would hold the box with normal force ``squeeze``, with the least squeeze that does.

A system without fingertips answers 404. Bad input answers 422 naming the field: ``q``
and ``tau`` have one finite entry per coordinate (``|q_i| ≤ 2π``, ``|τ_i| ≤ 20 N m``),
``0.001 ≤ box_mass ≤ 10 kg``, ``0 ≤ mu ≤ 2``, ``0 ≤ squeeze ≤ 100 N``, parameters inside
their ranges.
"""

from __future__ import annotations

import math
from typing import Any

from fastapi import APIRouter

from ...numeric.grasp import TOLERANCE, analyse, balancing_forces
from ..deps import SystemDep
from ..errors import invalid_body
from ..schemas.common import ErrorOut
from ..schemas.grasp import (
    MAX_TORQUE,
    GraspIn,
    GraspModelOut,
    GraspOut,
)
from ..services.grasp import compiled_grasp
from ..services.validation import check_params

router = APIRouter(prefix="/systems", tags=["widgets"])


NOT_A_GRASP = {404: {"model": ErrorOut, "description": "unknown id, or no fingertips"}}


@router.get(
    "/{system_id}/grasp",
    response_model=GraspModelOut,
    responses=NOT_A_GRASP,
    summary="Fingertip Jacobians and τ = Jᵀ F (LaTeX)",
)
def get_grasp(spec: SystemDep) -> dict[str, Any]:
    """Each finger's tip position, Jacobian, τ = Jᵀ F and F = J^{-T} τ, derived with
    sympy from the fingertip positions the system declares."""
    return {**compiled_grasp(spec).model.latex(), "tolerance": TOLERANCE}


@router.post(
    "/{system_id}/grasp",
    response_model=GraspOut,
    responses={**NOT_A_GRASP, 422: {"description": "a field is out of range"}},
    summary="Fingertip forces, the box's balance and the verdict",
)
def post_grasp(spec: SystemDep, body: GraspIn) -> dict[str, Any]:
    """F_i = J_i^{-T} τ_i at the pose, the net force and moment on the box, the friction
    cones, held / slips / accelerates, and the torques that would hold the box."""
    grasp = compiled_grasp(spec)
    n = len(spec.q)
    names = ", ".join(c.name for c in spec.coordinates)
    for field, values in (("q", body.q), ("tau", body.tau)):
        if len(values) != n:
            raise invalid_body(
                [field], f"{field} must have {n} entries ({names}); got {len(values)}"
            )
    for k, v in enumerate(body.q):
        if abs(v) > 2 * math.pi:
            raise invalid_body(["q", k], f"q[{k}] must be in [−2π, 2π] rad; got {v:g}")
    for k, v in enumerate(body.tau):
        if abs(v) > MAX_TORQUE:
            raise invalid_body(
                ["tau", k], f"tau[{k}] must be in [−{MAX_TORQUE:g}, {MAX_TORQUE:g}] N m"
            )
    params = check_params(spec, body.params)
    out = analyse(grasp, body.q, body.tau, params, box_mass=body.box_mass, mu=body.mu)
    out["drawing"] = grasp.drawing(body.q, params)
    out["balance"] = balancing_forces(
        grasp, body.q, params, box_mass=body.box_mass, squeeze=body.squeeze, mu=body.mu
    )
    return out
