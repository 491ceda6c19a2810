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

import threading
from collections import OrderedDict
from typing import Any

import numpy as np
import sympy as sp
from fastapi import APIRouter

from ...numeric.identify import Experiment, excite, forms_of, identify
from ...numeric.model import CompiledModel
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
from ..services.models import MODELS
from ..services.validation import check_params, check_vector

router = APIRouter(prefix="/systems", tags=["widgets"])


def _titles(model: CompiledModel) -> dict[str, str]:
    der = model.der
    out = {"base": "the minimal base set", "monomials": "every product of parameters"}
    out.update({f.name: f.title for f in der.regressor_forms})
    return out


def _size(model: CompiledModel, form: str) -> int:
    der = model.der
    if form == "base":
        return len(der.base.theta)
    if form == "monomials":
        return len(der.regressor.theta)
    return next(len(f.theta) for f in der.regressor_forms if f.name == form)


def _model(spec) -> CompiledModel:
    if spec.kind != "lagrangian":
        raise InvalidInput(["path", "system_id"], f"{spec.id} has no regressor in coordinates")
    model = MODELS.get(spec)
    B = sp.Matrix(model.der.input_matrix)
    if B.shape != (model.n, model.n) or B != sp.eye(model.n):
        raise InvalidInput(
            ["path", "system_id"],
            f"{spec.id}: identification needs one torque or force per joint (B = I)",
        )
    if not forms_of(model):
        raise InvalidInput(["path", "system_id"], f"{spec.id} has no symbolic regressor")
    return model


def _relations(der, names: dict) -> list[str]:
    """The base set's merges as LaTeX: "m_2 ℓ_1² and I_1 multiply the same column of Y"."""
    base, full = der.base, der.regressor
    if base is None or full is None:
        return []
    out = []
    for b, th in enumerate(full.theta):
        if b in base.kept:
            continue
        combo = [(base.K[a, b], full.theta[base.kept[a]]) for a in range(len(base.kept))]
        combo = [(k, t) for k, t in combo if k != 0]
        tb = sp.latex(th, symbol_names=names)
        if len(combo) == 1 and combo[0][0] == 1:
            other = sp.latex(combo[0][1], symbol_names=names)
            out.append(rf"{tb}\ \text{{and}}\ {other}\ \text{{multiply the same column of }} Y")
        else:
            rhs = " + ".join(
                rf"{sp.latex(k)}\,y_{{{sp.latex(t, symbol_names=names)}}}" for k, t in combo
            )
            out.append(rf"y_{{{tb}}} = {rhs or '0'}")
    return out


@router.get(
    "/{system_id}/identify",
    response_model=FormsOut,
    responses={404: {"model": ErrorOut, "description": "unknown system id"}},
    summary="The parametrizations θ a system can be identified in",
)
def identify_forms(spec: SystemDep) -> dict[str, Any]:
    """``base`` (the minimal base set), ``monomials`` and the system's declared forms."""
    model = _model(spec)
    titles = _titles(model)
    return {
        "system": spec.id,
        "forms": [
            {"name": f, "title": titles.get(f, f), "size": _size(model, f)} for f in forms_of(model)
        ],
    }


_EXPERIMENTS: OrderedDict = OrderedDict()
_EXPERIMENTS_LOCK = threading.Lock()


def _experiment(model, key, **kwargs) -> Experiment:
    """The same experiment is simulated once (moving the noise slider re-uses it)."""
    with _EXPERIMENTS_LOCK:
        hit = _EXPERIMENTS.get(key)
        if hit is not None:
            _EXPERIMENTS.move_to_end(key)
            return hit
    data = excite(model, **kwargs)
    with _EXPERIMENTS_LOCK:
        _EXPERIMENTS[key] = data
        while len(_EXPERIMENTS) > 16:
            _EXPERIMENTS.popitem(last=False)
    return data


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
    model = _model(spec)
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
        data = _experiment(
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
        "title": _titles(model).get(body.form, body.form),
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
        "relations": _relations(model.der, latex_names),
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
