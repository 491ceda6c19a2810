"""``POST /api/systems/{id}/identify``: least-squares identification of θ in ``Y θ = τ``.

The page's ``identify`` widget (lesson "Linearity in the parameters") runs a simulated
experiment on the arm (:func:`lagrangelab.numeric.identify.excite`), adds noise of a chosen
level to one measured channel, stacks the regressor and solves for θ — the base set, every
monomial, or one of the lecture's forms — and shows the estimate beside the true values.
``GET /api/systems/{id}/identify`` lists the parametrizations a system offers.

Limits (422 naming the field and its range otherwise): ``1 ≤ duration ≤ 30 s`` at
``20 … 200`` samples per second (at most 3 000 samples), ``0 ≤ noise ≤ 0.5`` (a fraction of
the channel's RMS), ``0.05 ≤ amplitude ≤ 1.5``; only systems whose inputs are their
generalized forces (B = I) and that have a symbolic regressor.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sympy as sp
from fastapi import APIRouter

from ...numeric.identify import forms_of, identify
from ..deps import HeavyDep, SystemDep
from ..errors import InvalidInput
from ..schemas.common import ErrorOut
from ..schemas.identify import (
    MAX_POINTS,
    MAX_SAMPLES,
    FormsOut,
    IdentifyIn,
    IdentifyOut,
)
from ..services.identify import experiment, identifiable_model, relations, size, titles
from ..services.validation import check_params, check_vector

router = APIRouter(prefix="/systems", tags=["widgets"])


@router.get(
    "/{system_id}/identify",
    response_model=FormsOut,
    responses={404: {"model": ErrorOut, "description": "unknown system id"}},
    summary="The parametrizations θ a system can be identified in",
)
def identify_forms(spec: SystemDep) -> dict[str, Any]:
    """``base`` (the minimal base set), ``monomials`` and the system's declared forms."""
    model = identifiable_model(spec)
    named = titles(model)
    return {
        "system": spec.id,
        "forms": [
            {"name": f, "title": named.get(f, f), "size": size(model, f)} for f in forms_of(model)
        ],
    }


@router.post(
    "/{system_id}/identify",
    response_model=IdentifyOut,
    responses={
        404: {"model": ErrorOut, "description": "unknown system id"},
        422: {"description": "a field is out of range, or the system cannot be identified"},
    },
    dependencies=[HeavyDep],
    summary="Identify θ by least squares from a simulated, noisy experiment",
)
def identify_route(spec: SystemDep, body: IdentifyIn) -> dict[str, Any]:
    """Simulate the experiment (gravity compensation at ``q_star``, a PD pull and a
    multisine of joint torques, held between samples), add Gaussian noise to one channel,
    stack ``Y(q̃, q̃̇, q̃̈)`` and solve ``min ‖W θ − τ̃‖``. Returns each θ_j's true value,
    estimate and standard error, whether it is identifiable, the rank and singular values
    of W, the fit residual and (at most 600 samples of) the measured and fitted torques.
    Under a second for 30 s of data."""
    model = identifiable_model(spec)
    params = check_params(spec, body.params)
    forms = forms_of(model)
    if body.form not in forms:
        raise InvalidInput(["body", "form"], f"form must be one of: {', '.join(forms)}")
    samples = round(body.duration * body.rate)
    if samples > MAX_SAMPLES:
        raise InvalidInput(
            ["body", "rate"],
            f"duration × rate = {samples} samples is above the cap of {MAX_SAMPLES}",
        )
    names = ", ".join(model.coordinate_names)
    q_star = check_vector("q_star", body.q_star, model.nq, names)
    if q_star is None:
        q_star = np.asarray(spec.initial_q or [0.0] * model.n, float)
    key = (
        spec.id,
        spec.fingerprint(),
        tuple(sorted(params.items())),
        body.duration,
        body.rate,
        body.amplitude,
        tuple(q_star.tolist()),
    )
    try:
        data = experiment(
            model,
            key,
            duration=body.duration,
            params=params,
            q_star=q_star,
            rate=body.rate,
            amplitude=body.amplitude,
        )
    except FloatingPointError as exc:
        raise InvalidInput(["body", "amplitude"], f"the experiment failed: {exc}") from exc
    fit = identify(model, data, body.form, noise=body.noise, channel=body.channel, seed=body.seed)
    latex_names = spec.latex_names()
    s = fit.singular_values
    kept = s[: fit.rank]
    step = max(1, int(np.ceil(len(data.t) / MAX_POINTS)))
    theta_tex = [sp.latex(th, symbol_names=latex_names) for th in fit.theta]
    return {
        "system": spec.id,
        "form": body.form,
        "title": titles(model).get(body.form, body.form),
        "theta": [
            {
                "latex": tex,
                "expr": str(th),
                "true": float(tr),
                "estimate": float(est),
                "std_error": float(se) if ok else None,
                "identifiable": bool(ok),
            }
            for th, tex, tr, est, se, ok in zip(
                fit.theta,
                theta_tex,
                fit.true,
                fit.estimate,
                fit.std_error,
                fit.identifiable,
                strict=True,
            )
        ],
        "rank": fit.rank,
        "size": len(fit.theta),
        "singular_values": s.tolist(),
        "condition": float(kept[0] / kept[-1]) if len(kept) else None,
        "residual_rms": fit.residual_rms,
        "relative_residual": fit.relative_residual,
        "samples": len(data.t),
        "relations": relations(model.der, latex_names),
        "t": data.t[::step].tolist(),
        "tau_measured": fit.tau_measured[::step].tolist(),
        "tau_fit": fit.tau_fit[::step].tolist(),
        "q": data.q[::step].tolist(),
        "latex": {
            "model": r"Y(q, \dot q, \ddot q)\,\theta = \tau",
            "theta": r"\theta = \begin{bmatrix}" + r" \\ ".join(theta_tex) + r"\end{bmatrix}",
            "least_squares": r"\hat\theta = \arg\min_\theta \textstyle\sum_k "
            r"\lVert Y(\tilde q_k, \dot{\tilde q}_k, \ddot{\tilde q}_k)\,\theta "
            r"- \tilde\tau_k \rVert^2",
        },
    }
