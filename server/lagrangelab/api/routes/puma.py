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
import threading
from typing import Any

import numpy as np
import sympy as sp
from fastapi import APIRouter, HTTPException

from ...mathtext import ParseError, Parser
from ...mechanics import derive
from ...mechanics.puma_akb import akb_names_values, akb_parameters
from ...mechanics.puma_comparison import comparison
from ...mechanics.puma_constants import puma_constants
from ...mechanics.puma_tables import LATEX, NAMES, PRINTED, UNREAD_B
from ...numeric.puma_coriolis import coriolis_comparison
from ...numeric.puma_gravity import abbreviated_gravity, gravity_sweep
from ...systems.puma560 import data as puma_data
from ..deps import HeavyDep, SystemDep
from ..errors import invalid_body
from ..schemas.common import ErrorOut
from ..schemas.puma import (
    ConstantsOut,
    GravityIn,
    GravityOut,
)
from ..services.models import MODELS
from ..services.validation import check_params

router = APIRouter(prefix="/systems", tags=["widgets"])


def _akb_latex(name: str) -> str:
    """``Ixx2`` → ``I_{xx2}``, ``rx2`` → ``r_{x2}``, ``m2`` → ``m_{2}``, ``g`` → ``g``."""
    if name[0] == "I" and len(name) > 2:
        return f"I_{{{name[1:]}}}"
    if name[0] == "r":
        return f"r_{{{name[1:]}}}"
    return f"{name[0]}_{{{name[1:]}}}" if len(name) > 1 else name


def _factor_latex(factors: tuple[str, ...]) -> str:
    """AKB's shorthand as LaTeX: ``("SC23", "S4")`` → ``SC_{23}\\, S_{4}``."""
    out = []
    for f in factors:
        if f.startswith("1-2"):
            out.append(rf"(1 - 2\,{f[3:5]}_{{{f[5:]}}})")
        else:
            head = f.rstrip("0123456789")
            out.append(f"{head}_{{{f[len(head) :]}}}")
    return r"\, ".join(out)


class _Store:
    """The derivation, the matched constants and the comparison, computed once."""

    def __init__(self):
        self._lock = threading.Lock()
        self._done: dict[str, Any] | None = None

    def get(self) -> dict[str, Any]:
        if self._done is not None:
            return self._done
        with self._lock:
            if self._done is None:
                self._done = self._build()
            return self._done

    def _build(self) -> dict[str, Any]:
        from ...systems import load_system

        spec = load_system("puma560")
        der = derive(spec)
        consts = puma_constants(der)
        defaults = spec.defaults()
        akb, _ = akb_parameters(spec.chain, puma_data(), defaults)
        named = akb_names_values(puma_data(), defaults["g"])
        rows = comparison(consts, defaults, akb, named)
        names = {s: t for s, t in spec.latex_names().items()}
        parser = Parser({k: sp.Symbol(k) for k in named} | {"a5": sp.Symbol("a5")})
        akb_names = {sp.Symbol(k): _akb_latex(k) for k in [*named, "a5"]}
        out_rows = []
        for r in rows:
            formula = None
            if r.formula:
                try:
                    formula = sp.latex(parser.parse(r.formula), symbol_names=akb_names)
                except ParseError:
                    formula = r.formula
            out_rows.append(
                {
                    "name": r.name,
                    "latex": LATEX[r.name],
                    "group": r.group,
                    "printed": r.printed,
                    "uncertainty": r.uncertainty,
                    "engine": r.engine,
                    "akb": r.akb,
                    "difference": r.difference,
                    "verdict": r.verdict,
                    "cause": r.cause,
                    "explanation": r.explanation,
                    "expression": sp.latex(consts.expressions[r.name], symbol_names=names),
                    "formula": formula,
                    "formula_value": r.formula_value,
                    "formula_fix": r.formula_fix,
                    "drivers": [
                        {"parameter": p, "engine": e, "akb": a, "effect": d}
                        for p, e, a, d in r.drivers
                    ],
                }
            )
        zero = sorted(k for k, v in consts.assumptions.items() if v == 0)
        g1 = next(r for r in rows if r.name == "g1")
        implied = defaults["g"] * g1.printed / g1.akb
        assumptions = [
            "The lecture's q2 and q3 are the engine's minus π (its ready pose (0, −90°, 90°) "
            "is the engine's (0, 90°, −90°)); q1 enters neither D nor g.",
            f"Parameters that are zero in the data are set to zero: {', '.join(zero)}.",
            "Link 6 is symmetric about its axis (Iyy6 = Ixx6), as AKB assume.",
            "Im_i is the motor's armature Jm_i·G_i² on the diagonal of D.",
            f"g = {defaults['g']:g} m/s² (Table A3's g1 with AKB's data implies "
            f"g ≈ {implied:.2f} m/s²).",
        ]
        coriolis = [
            {
                "label": c.label,
                "entry": c.entry,
                "distance": c.distance,
                "runner_up": c.runner_up[0],
                "runner_up_distance": c.runner_up[1],
                "term": c.term,
                "factor": _factor_latex(c.factors),
                "garbled": c.garbled,
                "printed": c.printed,
                "printed_text": c.number,
                "rounding": c.rounding,
                "engine": c.engine,
                "akb": c.akb,
                "verdict_engine": c.verdict_engine,
                "verdict_akb": c.verdict_akb,
                "left_out": c.left_out,
            }
            for c in coriolis_comparison(MODELS.get(spec), defaults, akb)
        ]
        return {
            "spec": spec,
            "constants": consts,
            "payload": {
                "constants": out_rows,
                "coriolis": coriolis,
                "coriolis_unread": list(UNREAD_B),
                "entries": consts.entries_latex(),
                "assumptions": assumptions,
                "equations": consts.equations,
                "other_entries": consts.span_check,
                "implied_gravity": implied,
                "gravity": defaults["g"],
            },
        }


STORE = _Store()


def _only_puma(spec) -> None:
    if spec.id != "puma560":
        raise HTTPException(status_code=404, detail="this widget is for the system puma560 only")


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
    return STORE.get()["payload"]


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
    done = STORE.get()
    params = check_params(spec, body.params)
    model = MODELS.get(spec)
    p = model.params_array(params)
    q = np.asarray(body.q, float)
    derived = {n: v for n, v in done["constants"].values(params).items() if n[0] == "g"}
    printed = {n: PRINTED[n]["value"] for n in NAMES if n[0] == "g"}
    angles, sweep = gravity_sweep(model, q, p, body.joint, body.points)
    Qs = np.repeat(q[None, :], body.points, axis=0)
    Qs[:, body.joint - 1] = angles
    return {
        "q": q.tolist(),
        "engine": np.asarray(model.gravity(q, p), float).tolist(),
        "abbreviated": abbreviated_gravity(derived, q).tolist(),
        "printed": abbreviated_gravity(printed, q).tolist(),
        "constants": derived,
        "sweep": {
            "joint": body.joint,
            "angle": angles.tolist(),
            "engine": sweep.tolist(),
            "abbreviated": abbreviated_gravity(derived, Qs).tolist(),
            "printed": abbreviated_gravity(printed, Qs).tolist(),
        },
    }
