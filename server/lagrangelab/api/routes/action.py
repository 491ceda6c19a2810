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

import threading
from typing import Any

import numpy as np
import sympy as sp
from fastapi import APIRouter

from ...mechanics.action import action_terms, perturbation_symbols, second_variation_integrand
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
from ..services.models import MODELS
from ..services.validation import check_params, check_vector

router = APIRouter(prefix="/systems", tags=["widgets"])


def _names(spec) -> tuple[dict, tuple, tuple]:
    """LaTeX names of the system's symbols and of the perturbation symbols δ, δ̇."""
    names = dict(spec.latex_names())
    deltas, deltas_dot = perturbation_symbols(spec.q)
    for c, d, dd in zip(spec.coordinates, deltas, deltas_dot, strict=True):
        sub = "" if len(deltas) == 1 else f"_{{{c.latex}}}"
        names[d] = rf"\delta{sub}"
        names[dd] = rf"\dot\delta{sub}"
    return names, deltas, deltas_dot


_FORMULAS: dict[tuple[str, str], dict[str, str]] = {}
_FORMULAS_LOCK = threading.Lock()


def _formulas(spec, der) -> dict[str, str]:
    """The formulas that depend on the system only (sympy → LaTeX), once per system."""
    key = (spec.id, spec.fingerprint())
    with _FORMULAS_LOCK:
        hit = _FORMULAS.get(key)
        if hit is not None:
            return hit
        terms = action_terms(der)
        names, deltas, deltas_dot = _names(spec)
        dLdq = [sp.Symbol(f"dLdq{i}") for i in range(len(deltas))]
        dLdv = [sp.Symbol(f"dLdv{i}") for i in range(len(deltas))]
        first = sp.Add(
            *(a * d + b * dd for a, b, d, dd in zip(dLdq, dLdv, deltas, deltas_dot, strict=True))
        )
        first_names = dict(names)
        for a, b, c, qd in zip(dLdq, dLdv, spec.coordinates, spec.q_dot, strict=True):
            first_names[a] = rf"\frac{{\partial L}}{{\partial {c.latex}}}"
            first_names[b] = rf"\frac{{\partial L}}{{\partial {names[qd]}}}"
        T = sp.latex(der.kinetic_energy, symbol_names=names)
        V = der.potential_energy
        V_tex = sp.latex(V, symbol_names=names)
        V_tex = rf"\left({V_tex}\right)" if isinstance(V, sp.Add) else V_tex
        out = {
            "lagrangian": rf"L = T - V = {T} - {V_tex}" if V != 0 else f"L = T = {T}",
            "action": r"S[q + \varepsilon\delta] = \int_0^{t_f} L\big(q + \varepsilon\delta,"
            r"\ \dot q + \varepsilon\dot\delta\big)\,dt",
            "first_variation": r"\frac{dS}{d\varepsilon}\Big|_0 = \int_0^{t_f} \Big("
            + sp.latex(first, symbol_names=first_names)
            + r"\Big)\,dt",
            "second_variation": r"\frac{d^2S}{d\varepsilon^2}\Big|_0 = \int_0^{t_f} \Big("
            + _quadratic_form(second_variation_integrand(terms), deltas_dot, deltas, names)
            + r"\Big)\,dt",
            "discrete_lagrangian": r"S_d = \sum_k h\,L\Big(\tfrac{q_k + q_{k+1}}{2},"
            r"\ \tfrac{q_{k+1} - q_k}{h}\Big)",
        }
        _FORMULAS[key] = out
        return out


def _quadratic_form(expr: sp.Expr, rates: tuple, values: tuple, names: dict) -> str:
    """A quadratic form in δ, δ̇ written coefficient × monomial: the δ̇ terms first."""
    monomials = []
    for group in ((rates, rates), (values, rates), (values, values)):
        for i, a in enumerate(group[0]):
            for b in group[1][(i if group[0] is group[1] else 0) :]:
                monomials.append(a * b)
    poly = sp.Poly(expr, *values, *rates)
    parts = []
    for mono in monomials:
        coeff = sp.factor_terms(poly.coeff_monomial(mono))
        if coeff == 0:
            continue
        sign = " - " if coeff.could_extract_minus_sign() else " + "
        coeff = -coeff if sign == " - " else coeff
        c = sp.latex(coeff, symbol_names=names)
        if isinstance(coeff, sp.Add):
            c = rf"\left({c}\right)"
        elif coeff == 1:
            c = ""
        parts.append(sign + c + r"\," + sp.latex(mono, symbol_names=names))
    text = "".join(parts)
    return (text[3:] if text.startswith(" + ") else "-" + text[3:]) if text else "0"


def _perturbation(spec, amplitudes: np.ndarray) -> str:
    """δ_i(t) = Σ_k a_ik sin(kπt/t_f) with the amplitudes rounded to 3 digits."""
    names, deltas, _ = _names(spec)
    t, tf = sp.Symbol("t"), sp.Symbol("t_f")
    rows = []
    for d, row in zip(deltas, amplitudes, strict=True):
        expr = sp.Add(
            *(
                sp.Float(round(float(a), 3), 3) * sp.sin(sp.Integer(k + 1) * sp.pi * t / tf)
                for k, a in enumerate(row)
                if round(float(a), 3) != 0
            )
        )
        rows.append(rf"{names[d]}(t) = {sp.latex(expr)}")
    return r",\quad ".join(rows)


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
            f"{spec.id} has a kinetic energy with parts linear in or free of q̇, or a damper"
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
        "latex": {**_formulas(spec, model.der), "perturbation": _perturbation(spec, amplitudes)},
        "warning": scan.warning,
    }
