"""The ``puma-constants`` widget: the lecture's abbreviated PUMA 560 model beside the engine's.

* ``GET /api/systems/puma560/puma-constants`` — Table A3's constants I1…I23, Im1…Im6,
  g1…g5 found from the engine's D(q) and g(q) (:mod:`lagrangelab.mechanics.puma_constants`):
  each as LaTeX in the link parameters, its value for the engine's (Corke's) data and for
  AKB's own link data, the printed value, the verdict and the reason for a difference; the
  abbreviated entries used; and Table A5's readable printed Coriolis constants beside the
  engine's b_ijk (:mod:`lagrangelab.numeric.puma_coriolis`), with what cannot be read. The
  first call matches the normal forms (~15 s, then cached).
* ``POST /api/systems/puma560/puma-gravity {q, params?, joint?, points?}`` — the gravity
  torques g(q) of the engine and of the abbreviated form (with the derived and with the
  printed constants) at one pose, and along a sweep of joint 2 or 3.

Any other system id answers 404. Bad input answers 422 naming the field: ``q`` has 6
finite entries in [−2π, 2π], ``joint`` is 2 or 3, ``2 ≤ points ≤ 721``, parameters inside
their ranges.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from fastapi import APIRouter

from ..deps import HeavyDep, SystemDep
from ..errors import NotFound, invalid_body
from ..schemas.common import ErrorOut
from ..schemas.puma import (
    ConstantsOut,
    GravityIn,
    GravityOut,
)
from ..services import puma
from ..services.validation import check_params

router = APIRouter(prefix="/systems", tags=["widgets"])


def _only_puma(spec) -> None:
    if spec.id != "puma560":
        raise NotFound("this widget is for the system puma560 only")


@router.get(
    "/{system_id}/puma-constants",
    response_model=ConstantsOut,
    responses={404: {"model": ErrorOut, "description": "not the PUMA 560"}},
    summary="The lecture's abbreviated constants, derived and compared with Table A3",
)
def get_constants(spec: SystemDep) -> dict[str, Any]:
    """Every constant of Table A3 (I1…I23, Im1…Im6, g1…g5) found by matching the
    abbreviated form against the engine's D(q) and g(q); printed value, the value from the
    engine's and from AKB's link data, verdict and explanation."""
    _only_puma(spec)
    return puma.constants()


@router.post(
    "/{system_id}/puma-gravity",
    response_model=GravityOut,
    responses={
        404: {"model": ErrorOut, "description": "not the PUMA 560"},
        422: {"description": "q, joint, points or a parameter out of range"},
    },
    dependencies=[HeavyDep],
    summary="Gravity torques at a pose: engine and abbreviated form",
)
def post_gravity(spec: SystemDep, body: GravityIn) -> dict[str, Any]:
    """g(q) of the engine and of the abbreviated form at ``q`` (the engine's angles), and
    along a sweep of joint 2 or 3 over [−π, π] with the other joints at ``q``."""
    _only_puma(spec)
    if len(body.q) != 6:
        raise invalid_body(["q"], f"q must have 6 entries (q1 … q6); got {len(body.q)}")
    for k, v in enumerate(body.q):
        if abs(v) > 2 * math.pi:
            raise invalid_body(["q", k], f"q{k + 1} must be in [−2π, 2π] rad; got {v:g}")
    params = check_params(spec, body.params)
    return puma.gravity(spec, params, np.asarray(body.q, float), body.joint, body.points)
