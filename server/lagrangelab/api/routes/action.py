"""``POST /api/systems/{id}/action``: the action S[q + εδ] around the true motion.

The page's ``action`` widget (lesson "The principle of stationary action") sends an initial
state, a duration and the amplitudes of a few sine modes ``δ_i(t) = Σ_k a_ik sin(kπt/t_f)``;
the answer is the curve ``S(ε)``, the first and second variation at ε = 0, the Hessian of
S in the mode amplitudes (minimum or saddle), the discrete action of the ``midpoint`` and
``rk4`` integrators' paths, and the formulas (LaTeX, derived with sympy) in the system's
symbols. Numbers come from :mod:`lagrangelab.numeric.action`.

Limits (422 naming the field and its range otherwise): systems of at most
``MAX_COORDINATES`` coordinates, ``0 < duration ≤ 10 s``, at most 6 modes with
``|a_ik| ≤ 5``, ``ε_max ≤ 10``, 3 … 201 values of ε, an even number 20 … 2000 of quadrature
intervals, and 0 … 500 steps (of at most 0.1 s) for the discrete check.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter

from ...numeric.action import action_scan, discrete_action_check
from ..deps import HeavyDep, SystemDep
from ..errors import InvalidInput, invalid_body
from ..schemas.action import (
    MAX_COORDINATES,
    MAX_DISCRETE_DT,
    MAX_MODES,
    ActionIn,
    ActionOut,
)
from ..schemas.common import ErrorOut
from ..services.action import formulas, perturbation_latex
from ..services.models import MODELS
from ..services.validation import check_params, check_vector

router = APIRouter(prefix="/systems", tags=["widgets"])


def _path_error(msg: str) -> InvalidInput:
    return InvalidInput(["path", "system_id"], msg)


@router.post(
    "/{system_id}/action",
    response_model=ActionOut,
    responses={
        404: {"model": ErrorOut, "description": "unknown system id"},
        422: {"description": "a field is missing, has the wrong size or is out of range"},
    },
    dependencies=[HeavyDep],
    summary="The action S[q + εδ] around the true motion",
)
def action(spec: SystemDep, body: ActionIn) -> dict[str, Any]:
    """Simulate the true path from (q0, q̇0) for ``duration`` seconds, perturb it by
    ``ε δ(t)`` with ``δ_i = Σ_k a_ik sin(kπt/t_f)`` (zero at both ends) and integrate
    ``L = T − V`` along each perturbed path (Simpson). Returns ``S(ε)``, ``dS/dε`` and
    ``d²S/dε²`` at 0 from the first and second variation, the Hessian of S in the mode
    amplitudes with its eigenvalues (all positive: a minimum among these perturbations),
    and the discrete action of the ``midpoint`` and ``rk4`` paths with the residual of its
    stationarity conditions. A few tens of ms for one or two coordinates."""
    if spec.kind != "lagrangian":
        raise _path_error(f"{spec.id} is not described by coordinates and their rates")
    if len(spec.coordinates) > MAX_COORDINATES:
        raise _path_error(
            f"the action is computed for systems of at most {MAX_COORDINATES} coordinates; "
            f"{spec.id} has {len(spec.coordinates)}"
        )
    model = MODELS.get(spec)
    if not model.natural_form:  # a damper breaks Hamilton's principle; T₁, T₀ its L = T − V
        raise _path_error(
            f"the action is computed for systems with T = ½ q̇ᵀ D(q) q̇ and no dissipation; "
            f"{spec.id} has a kinetic energy with parts linear in or free of q̇, a damper, "
            "or explicit time"
        )
    params = check_params(spec, body.params)
    names = ", ".join(model.coordinate_names)
    q0 = check_vector("q0", body.q0, model.nq, names)
    qd0 = check_vector("qd0", body.qd0, model.n, ", ".join(model.velocity_names))
    rows = body.amplitudes
    if len(rows) != model.n:
        raise invalid_body(
            ["amplitudes"], f"amplitudes needs {model.n} rows (one per coordinate: {names})"
        )
    widths = {len(r) for r in rows}
    if len(widths) != 1 or not 1 <= widths.pop() <= MAX_MODES:
        raise invalid_body(
            ["amplitudes"], f"every row of amplitudes has the same number of modes, 1 … {MAX_MODES}"
        )
    if body.intervals % 2:
        raise invalid_body(["intervals"], "intervals must be even (Simpson's rule), 20 … 2000")
    if body.discrete_steps and body.duration / body.discrete_steps > MAX_DISCRETE_DT:
        need = int(np.ceil(body.duration / MAX_DISCRETE_DT))
        raise invalid_body(
            ["discrete_steps"],
            f"discrete_steps must be ≥ {need} for t_f = {body.duration:g} s "
            f"(steps of at most {MAX_DISCRETE_DT} s), and ≤ 500",
        )
    amplitudes = np.asarray(rows, float)
    eps = np.linspace(-body.eps_max, body.eps_max, body.eps_samples)
    try:
        scan = action_scan(
            model,
            q0,
            qd0,
            body.duration,
            amplitudes,
            params=params,
            eps=eps,
            intervals=body.intervals,
        )
        discrete = (
            discrete_action_check(model, q0, qd0, body.duration, body.discrete_steps, params=params)
            if body.discrete_steps
            else []
        )
    except FloatingPointError as exc:
        raise invalid_body(["duration"], f"the motion cannot be followed this long: {exc}") from exc
    return {
        "system": spec.id,
        "coordinates": list(model.coordinate_names),
        "t": scan.t.tolist(),
        "q": scan.q.tolist(),
        "delta": scan.delta.tolist(),
        "eps": scan.eps.tolist(),
        "S": scan.S.tolist(),
        "S0": scan.S0,
        "dS": scan.dS,
        "d2S": scan.d2S,
        "modes": amplitudes.shape[1],
        "hessian": scan.hessian.tolist(),
        "eigenvalues": scan.eigenvalues.tolist(),
        "lowest": scan.lowest.tolist(),
        "classification": scan.classification,
        "negative": scan.negative,
        "discrete": [
            {
                "integrator": d.integrator,
                "dt": d.dt,
                "action": d.action,
                "residual": d.residual,
                "momentum": d.momentum,
            }
            for d in discrete
        ],
        "latex": {
            **formulas(spec, model.der),
            "perturbation": perturbation_latex(spec, amplitudes),
        },
        "warning": scan.warning,
    }
