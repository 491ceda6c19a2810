"""What the ``puma-constants`` widget shows: the lecture's abbreviated PUMA 560 model
beside the engine's, shaped for :mod:`..schemas.puma`.

:func:`constants` matches Table A3's constants against the engine's D(q) and g(q)
(:mod:`lagrangelab.mechanics.puma_constants`), compares them with the printed ones and
AKB's own data (:mod:`lagrangelab.mechanics.puma_comparison`, which also states the
assumptions) and Table A5's Coriolis constants with the engine's b_ijk
(:mod:`lagrangelab.numeric.puma_coriolis`); the first call takes ~15 s, then it is cached.
:func:`gravity` evaluates g(q) of the engine and of the abbreviated form at a pose and
along a sweep of one joint.

>>> _akb_latex("Ixx2"), _akb_latex("rx2"), _akb_latex("m2"), _akb_latex("g")
('I_{xx2}', 'r_{x2}', 'm_{2}', 'g')
>>> _factor_latex(("SC23", "S4"))
'SC_{23}\\\\, S_{4}'
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
import sympy as sp

from ...mathtext.errors import ParseError
from ...mathtext.parser import Parser
from ...mechanics import SystemSpec, derive
from ...mechanics.puma_akb import akb_names_values, akb_parameters
from ...mechanics.puma_comparison import assumptions, comparison, implied_gravity
from ...mechanics.puma_constants import PumaConstants, puma_constants
from ...mechanics.puma_tables import LATEX, NAMES, PRINTED, UNREAD_B
from ...numeric.puma_coriolis import coriolis_comparison
from ...numeric.puma_gravity import abbreviated_gravity, gravity_sweep
from ...systems import load_system
from ...systems.puma560 import data as puma_data
from .models import MODELS

__all__ = ["constants", "gravity"]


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
        implied = implied_gravity(rows, defaults["g"])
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
            "constants": consts,
            "payload": {
                "constants": out_rows,
                "coriolis": coriolis,
                "coriolis_unread": list(UNREAD_B),
                "entries": consts.entries_latex(),
                "assumptions": assumptions(consts, defaults["g"], implied),
                "equations": consts.equations,
                "other_entries": consts.span_check,
                "implied_gravity": implied,
                "gravity": defaults["g"],
            },
        }


_STORE = _Store()


def constants() -> dict[str, Any]:
    """Every constant of Table A3 beside the engine's and AKB's, Table A5's readable
    Coriolis constants, the entries matched and the assumptions (``ConstantsOut``)."""
    return _STORE.get()["payload"]


def gravity(
    spec: SystemSpec, params: dict[str, float], q: np.ndarray, joint: int, points: int
) -> dict[str, Any]:
    """g(q) of the engine and of the abbreviated form (with the derived constants at
    ``params`` and with the printed ones) at ``q``, and along ``points`` angles of
    ``joint`` over [−π, π] with the other joints at ``q`` (``GravityOut``)."""
    matched: PumaConstants = _STORE.get()["constants"]
    model = MODELS.get(spec)
    p = model.params_array(params)
    derived = {n: v for n, v in matched.values(params).items() if n[0] == "g"}
    printed = {n: PRINTED[n]["value"] for n in NAMES if n[0] == "g"}
    angles, sweep = gravity_sweep(model, q, p, joint, points)
    Qs = np.repeat(q[None, :], points, axis=0)
    Qs[:, joint - 1] = angles
    return {
        "q": q.tolist(),
        "engine": np.asarray(model.gravity(q, p), float).tolist(),
        "abbreviated": abbreviated_gravity(derived, q).tolist(),
        "printed": abbreviated_gravity(printed, q).tolist(),
        "constants": derived,
        "sweep": {
            "joint": joint,
            "angle": angles.tolist(),
            "engine": sweep.tolist(),
            "abbreviated": abbreviated_gravity(derived, Qs).tolist(),
            "printed": abbreviated_gravity(printed, Qs).tolist(),
        },
    }
