"""Table A3 against the derived constants: for each, the printed value, what the engine's
(Corke's) parameters and AKB's own data give, the verdict, and the cause of a difference
(the parameter set, the motor inertia, gravity, or not reproduced); the printed formula
with AKB's data, and a one-symbol change that fixes it when one does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import sympy as sp

from ..mathtext.errors import ParseError
from ..mathtext.parser import Parser
from .puma_constants import PumaConstants
from .puma_tables import FORMULAS, NAMES, PRINTED

__all__ = ["ConstantRow", "assumptions", "comparison", "implied_gravity"]


# --- the comparison with Table A3 ---------------------------------------------------------
@dataclass(frozen=True)
class ConstantRow:
    """One row of the comparison: the printed value and what the link data give."""

    name: str
    group: str  # inertial | motor | gravitational
    printed: float
    uncertainty: float
    engine: float  # the constant from the engine's (Corke's) parameter set
    akb: float  # the same expression with AKB's own link data
    verdict: str  # agrees | differs
    cause: str  # "" | parameter set | motor inertia | gravity | not reproduced
    explanation: str
    drivers: tuple[tuple[str, float, float, float], ...]  # (param, engine, akb, effect)
    formula: str | None  # the printed formula (AKB names), if the lecture prints one
    formula_value: float | None  # the printed formula with AKB's data
    formula_fix: str | None  # a one-symbol change that makes it give the derived value

    @property
    def difference(self) -> float:
        return self.engine - self.printed


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.3e}"


def _drivers(
    expr: sp.Expr, engine: Mapping[str, float], akb: Mapping[str, float]
) -> list[tuple[str, float, float, float]]:
    """Parameters whose change from the engine's set to AKB's moves the constant most."""
    base = {sp.Symbol(k): v for k, v in engine.items()}
    v0 = float(expr.xreplace(base))
    out = []
    for s in expr.free_symbols:
        a, e = akb.get(s.name), engine.get(s.name)
        if a is None or e is None or math.isclose(a, e, rel_tol=1e-9, abs_tol=1e-12):
            continue
        v = float(expr.xreplace({**base, s: a}))
        out.append((s.name, float(e), float(a), v - v0))
    out.sort(key=lambda t: -abs(t[3]))
    return out


def _formula_check(
    name: str, derived_akb: float, values: Mapping[str, float]
) -> tuple[str | None, float | None, str | None]:
    """The printed formula with AKB's data, and a one-symbol change that fixes it."""
    text = FORMULAS.get(name)
    if text is None:
        return None, None, None
    names = {k: sp.Symbol(k) for k in values}
    try:
        expr = Parser(names).parse(text)
    except ParseError:
        return text, None, None
    subs = {sp.Symbol(k): v for k, v in values.items()}
    value = float(expr.xreplace(subs))

    def same(v: float) -> bool:  # exact up to rounding: a coincidence is not a fix
        return math.isclose(v, derived_akb, rel_tol=1e-9, abs_tol=1e-15)

    if same(value):
        return text, value, None
    fixes = []
    for sym in sorted(expr.free_symbols, key=str):
        kind = "ad" if sym.name[0] in "ad" else sym.name[0]
        for other in sorted(values):
            if other == sym.name or other[0] not in kind or len(other) != len(sym.name):
                continue
            if same(float(expr.xreplace({sym: sp.Symbol(other)}).xreplace(subs))):
                fixes.append(f"{sym.name} → {other}")
    return text, value, " or ".join(fixes) or None


def comparison(
    constants: PumaConstants,
    engine_params: Mapping[str, float],
    akb_params: Mapping[str, float],
    akb_named: Mapping[str, float],
) -> list[ConstantRow]:
    """Every constant: printed (Table A3), from the engine's parameters, from AKB's data,
    the verdict and the reason for a difference."""
    ev = constants.values(engine_params)
    av = constants.values(akb_params)
    g = engine_params.get("g", 9.81)
    rows = []
    for name in NAMES:
        pr = PRINTED[name]
        printed, unc = pr["value"], pr["uncertainty"]
        e, a = ev[name], av[name]
        group = (
            "motor" if name.startswith("Im") else "gravitational" if name[0] == "g" else "inertial"
        )
        drivers = tuple(_drivers(constants.expressions[name], engine_params, akb_params)[:3])
        agrees = abs(e - printed) <= unc
        akb_agrees = abs(a - printed) <= unc
        cause, text = "", f"within the printed ±{_fmt(unc)}"
        if group == "gravitational" and a != 0:
            implied = g * printed / a
            text += (
                f"; AKB's own data give {_fmt(a)} with g = {g:g}, so the table implies "
                f"g ≈ {implied:.3g} m/s²"
            )
        if not agrees:
            top = [d for d in drivers if abs(d[3]) >= 0.1 * abs(e - a)] or list(drivers[:1])
            changes = ", ".join(
                f"{p} = {_fmt(x)} (engine) vs {_fmt(y)} (AKB)" for p, x, y, _ in top
            )
            if group == "motor":
                i = name[2:]
                G = engine_params[f"G{i}"]
                cause = "motor inertia"
                text = (
                    f"Im{i} = Jm{i}·G{i}²: the engine's rotor inertia Jm{i} = "
                    f"{_fmt(engine_params[f'Jm{i}'])} kg m² gives {_fmt(e)}; the printed "
                    f"{_fmt(printed)} (measured with the drive train) means Jm{i} ≈ "
                    f"{_fmt(printed / G**2)} kg m²"
                )
            elif akb_agrees:
                cause = "parameter set"
                text = (
                    f"AKB's own link data give {_fmt(a)}, inside the printed ±; the engine's "
                    f"(Corke's) data differ: {changes}"
                )
            else:
                cause = "not reproduced"
                if abs(e - a) < 0.1 * abs(e - printed):
                    text = f"AKB's own link data give {_fmt(a)} as well"
                else:
                    text = (
                        f"AKB's own link data give {_fmt(a)}, also outside the printed ± "
                        f"(the sets differ in {changes})"
                    )
                text += ": neither parameter set reproduces the printed value"
        f_text, f_value, f_fix = _formula_check(name, a, akb_named)
        rows.append(
            ConstantRow(
                name,
                group,
                printed,
                unc,
                e,
                a,
                "agrees" if agrees else "differs",
                cause,
                text,
                drivers,
                f_text,
                f_value,
                f_fix,
            )
        )
    return rows


# --- what the comparison assumes ----------------------------------------------------------
def implied_gravity(rows: list[ConstantRow], g: float) -> float:
    """The g that Table A3's printed g1 implies with AKB's own data: g · g1_printed / g1_AKB
    (every gravitational constant is proportional to g)."""
    g1 = next(r for r in rows if r.name == "g1")
    return g * g1.printed / g1.akb


def assumptions(constants: PumaConstants, g: float, implied: float) -> list[str]:
    """The assumptions under which the constants were matched, one sentence each, as the
    widget lists them below its method: the lecture's angle convention, the parameters set
    to zero, link 6's symmetry, the motors' armature, and the g used (beside the g the
    printed g1 implies, :func:`implied_gravity`)."""
    zero = sorted(k for k, v in constants.assumptions.items() if v == 0)
    return [
        "The lecture's q2 and q3 are the engine's minus π (its ready pose (0, −90°, 90°) "
        "is the engine's (0, 90°, −90°)); q1 enters neither D nor g.",
        f"Parameters that are zero in the data are set to zero: {', '.join(zero)}.",
        "Link 6 is symmetric about its axis (Iyy6 = Ixx6), as AKB assume.",
        "Im_i is the motor's armature Jm_i·G_i² on the diagonal of D.",
        f"g = {g:g} m/s² (Table A3's g1 with AKB's data implies g ≈ {implied:.2f} m/s²).",
    ]
