"""The lecture's abbreviated PUMA 560 model, *found* from the engine's D(q) and g(q).

Armstrong, Khatib & Burdick (1986; the lecture's Tables A3–A4, "AKB") write the PUMA's
inertia matrix and gravity vector with constants that multiply short trigonometric terms::

    a22 = Im2 + I2 + I6 + I20 SS4 SS5 + I21 SS4
          + 2 (I5 S3 + I12 C3 + I15 C5 + I16 (S3 C5 + C3 C4 S5) + I22 C4 S5)
    G2  = g1 C2 + g2 S23 + g3 S2 + g4 C23 + g5 (S23 C5 + C23 C4 S5)

(``S3 = sin q3``, ``SS4 = sin² q4``, ``SC23 = sin(q2+q3) cos(q2+q3)``, …). Here every constant
is an expression of the link parameters, obtained by matching — nothing is typed from the
transcript:

1. the engine's D and g of ``puma560`` (Corke's standard-DH model), with the parameters that
   are zero in the data set to zero and link 6 symmetric (``Iyy6 = Ixx6``), as AKB assume;
2. in the lecture's joint angles, which are the engine's minus π for joints 2 and 3
   (:data:`~.puma_tables.ANGLE_SHIFT`: the lecture's ready pose (0, −π/2, π/2) is Corke's
   ``qr``);
3. each entry as a polynomial in ``c_i = cos q_i`` and ``s_i = sin q_i``, reduced with
   ``s_i² = 1 − c_i²`` (:func:`~.trig_normal_form.trig_normal_form`): a unique form, so two
   trigonometric polynomials are equal exactly when their normal forms are;
4. the abbreviated form (:func:`abbreviated_entries`) is linear in the constants; matching
   coefficients of the normal forms gives linear equations, solved exactly, and every
   equation must hold — a residual would mean the form cannot express the engine's D or g.

The motor inertias ``Im_i`` are the armature ``Jm_i G_i²`` on ``D_ii`` (the only terms with
``Jm_i``). The remaining entries of D (a14 … a56) are checked to be combinations of the
same constants (:attr:`PumaConstants.span_check`).

:func:`~.puma_akb.akb_parameters` maps AKB's own link data (modified DH,
``akb86_modified_dh`` in the data file) into the engine's parameter names through the link
frames, so each constant can be evaluated for both parameter sets, and
:data:`~.puma_tables.PRINTED` holds Table A3 and the lecture's formulas *as printed*, for
the comparison (:func:`~.puma_comparison.comparison`). :data:`~.puma_tables.PRINTED_B`
holds the numeric lines of Table A5 (the Coriolis constants b_ijk) that the transcript lets
one read; :mod:`lagrangelab.numeric.puma_coriolis` fits the engine's b_ijk to them. The
tables themselves are :mod:`~.puma_tables`.
"""

from __future__ import annotations

import logging
import pickle
from collections.abc import Mapping
from dataclasses import dataclass

import sympy as sp

from . import cache as disk_cache
from .puma_tables import ANGLE_SHIFT, GRAVITATIONAL, INERTIAL, LATEX, MOTORS, NAMES, K, Q
from .results import Derivation
from .trig_normal_form import trig_normal_form

log = logging.getLogger(__name__)

__all__ = ["ENTRY_INDEX", "PumaConstants", "abbreviated_entries", "puma_constants"]


# --- the abbreviated form --------------------------------------------------------------------
def abbreviated_entries() -> dict[str, sp.Expr]:
    """AKB's abbreviated entries of D (a11 … a66) and g (G2 … G5) in the lecture's angles
    ``q1 … q6``, linear in the constants ``I1 … I23, Im1 … Im6, g1 … g5``.

    The transcript's Table A4 is garbled (entries renamed, terms lost); these are the
    entries that match the engine exactly, and they fix every constant.
    """
    C = {i: sp.cos(Q[i - 1]) for i in range(1, 7)}
    S = {i: sp.sin(Q[i - 1]) for i in range(1, 7)}
    C23, S23 = sp.cos(Q[1] + Q[2]), sp.sin(Q[1] + Q[2])
    k = K
    wrist_22 = k["I20"] * S[4] ** 2 * S[5] ** 2 + k["I21"] * S[4] ** 2
    a12_wrist = (
        -k["I15"] * C23 * S[4] * S[5]
        + k["I18"] * (S23 * C[4] * S[5] - C23 * C[5])
        + k["I19"] * S23 * S[4] * C[4]
        + k["I20"] * S[4] * (S23 * C[4] * C[5] ** 2 + C23 * S[5] * C[5])
        + k["I22"] * S23 * S[4] * S[5]
    )
    G23 = k["g2"] * S23 + k["g4"] * C23 + k["g5"] * (S23 * C[5] + C23 * C[4] * S[5])
    return {
        "a11": k["Im1"]
        + k["I1"]
        + k["I3"] * C[2] ** 2
        + k["I7"] * S23**2
        + k["I10"] * S23 * C23
        + k["I11"] * S[2] * C[2]
        + k["I20"]
        * (S[5] ** 2 * (S23**2 * (1 + C[4] ** 2) - 1) - 2 * S23 * C23 * C[4] * S[5] * C[5])
        + k["I21"] * S23**2 * C[4] ** 2
        + 2
        * (
            k["I5"] * C[2] * S23
            + k["I12"] * C[2] * C23
            + k["I15"] * (S23**2 * C[5] + S23 * C23 * C[4] * S[5])
            + k["I16"] * C[2] * (S23 * C[5] + C23 * C[4] * S[5])
            + k["I18"] * S[4] * S[5]
            + k["I22"] * (S23 * C23 * C[5] + C23**2 * C[4] * S[5])
        ),
        "a12": k["I4"] * S[2]
        + k["I8"] * C23
        + k["I9"] * C[2]
        + k["I13"] * S23
        + k["I16"] * S[2] * S[4] * S[5]
        + a12_wrist,
        "a13": k["I8"] * C23 + k["I13"] * S23 + a12_wrist,
        "a22": k["Im2"]
        + k["I2"]
        + k["I6"]
        + wrist_22
        + 2
        * (
            k["I5"] * S[3]
            + k["I12"] * C[3]
            + k["I15"] * C[5]
            + k["I16"] * (S[3] * C[5] + C[3] * C[4] * S[5])
            + k["I22"] * C[4] * S[5]
        ),
        "a23": k["I5"] * S[3]
        + k["I6"]
        + k["I12"] * C[3]
        + k["I16"] * (S[3] * C[5] + C[3] * C[4] * S[5])
        + wrist_22
        + 2 * (k["I15"] * C[5] + k["I22"] * C[4] * S[5]),
        "a33": k["Im3"] + k["I6"] + wrist_22 + 2 * (k["I15"] * C[5] + k["I22"] * C[4] * S[5]),
        "a44": k["Im4"] + k["I14"] - k["I20"] * S[5] ** 2,
        "a55": k["Im5"] + k["I17"],
        "a66": k["Im6"] + k["I23"],
        "G2": k["g1"] * C[2] + k["g3"] * S[2] + G23,
        "G3": G23,
        "G4": -k["g5"] * S23 * S[4] * S[5],
        "G5": k["g5"] * (C23 * S[5] + S23 * C[4] * C[5]),
    }


ENTRY_INDEX = {
    **{f"a{i}{j}": ("D", i - 1, j - 1) for i in range(1, 7) for j in range(i, 7)},
    **{f"G{i}": ("g", i - 1, 0) for i in range(1, 7)},
}


def _entry_latex(name: str) -> str:
    if name.startswith("a"):
        return f"a_{{{name[1:]}}}"
    return f"G_{{{name[1:]}}}"


def _abbreviation_latex(expr: sp.Expr) -> str:
    """LaTeX with AKB's abbreviations ``C_i, S_i, C_{23}`` for the trigonometric factors,
    one term per constant in table order (``I_{m1} + I_{1} + I_{3} C_2^2 + …``)."""
    reps = {}
    for i in range(1, 7):
        reps[sp.cos(Q[i - 1])] = sp.Symbol(f"C_{i}")
        reps[sp.sin(Q[i - 1])] = sp.Symbol(f"S_{i}")
    reps[sp.cos(Q[1] + Q[2])] = sp.Symbol("C_{23}")
    reps[sp.sin(Q[1] + Q[2])] = sp.Symbol("S_{23}")
    e = sp.expand(expr)
    parts = []
    for n in MOTORS + INERTIAL + GRAVITATIONAL:  # the motor first, as AKB write it
        factor = sp.factor_terms(e.coeff(K[n]))
        if factor == 0:
            continue
        number, rest = factor.as_coeff_Mul()
        body = sp.latex(rest.xreplace(reps))
        if isinstance(rest, sp.Add):
            body = rf"\left({body}\right)"
        term = LATEX[n] if rest == 1 else f"{LATEX[n]}\\, {body}"
        if abs(number) != 1:
            term = f"{sp.latex(abs(number))}\\, {term}"
        parts.append(("-" if number < 0 else "+", term))
    text = " ".join(f"{sign} {t}" for sign, t in parts)
    return text[2:] if text.startswith("+ ") else text


# --- matching --------------------------------------------------------------------------------
@dataclass(frozen=True)
class PumaConstants:
    """The constants as expressions of the engine's link parameters, and how they were found.

    ``expressions[name]`` — a sympy expression in the ``puma560`` parameter symbols;
    ``entries[name]`` — the abbreviated entry (sympy, lecture angles); ``assumptions`` —
    the parameters set to zero (or equal) before matching; ``span_check`` — for every entry
    of D not in ``entries``: True when it is a combination of the constants.
    """

    expressions: dict[str, sp.Expr]
    entries: dict[str, sp.Expr]
    assumptions: dict[str, sp.Expr]
    span_check: dict[str, bool]
    equations: int

    def values(self, params: Mapping[str, float]) -> dict[str, float]:
        """Each constant evaluated at parameter values (by name)."""
        subs = {sp.Symbol(k): v for k, v in params.items()}
        return {n: float(e.xreplace(subs)) for n, e in self.expressions.items()}

    def latex(self, names: Mapping[sp.Symbol, str]) -> dict[str, str]:
        return {n: sp.latex(e, symbol_names=dict(names)) for n, e in self.expressions.items()}

    def entries_latex(self) -> list[dict[str, str]]:
        return [
            {"name": n, "latex": f"{_entry_latex(n)} = {_abbreviation_latex(e)}"}
            for n, e in self.entries.items()
        ]


def _assumptions(defaults: Mapping[str, float]) -> dict[sp.Symbol, sp.Expr]:
    out: dict[sp.Symbol, sp.Expr] = {
        sp.Symbol(k): sp.Integer(0)
        for k, v in defaults.items()
        if v == 0 and not k.startswith(("Jm", "G"))
    }
    out[sp.Symbol("Iyy6")] = sp.Symbol("Ixx6")  # link 6 symmetric about its axis (AKB)
    return out


def _engine_entry(der: Derivation, name: str, zero: Mapping[sp.Symbol, sp.Expr]) -> sp.Expr:
    kind, i, j = ENTRY_INDEX[name]
    e = der.mass_matrix[i, j] if kind == "D" else der.gravity[i]
    e = e.xreplace(zero)
    return e.xreplace({q: q + s for q, s in zip(Q, ANGLE_SHIFT, strict=True) if s != 0})


def _solve(
    der: Derivation, entries: dict[str, sp.Expr], zero: Mapping[sp.Symbol, sp.Expr]
) -> tuple[dict[str, sp.Expr], int]:
    """Match normal forms; returns the constants and the number of equations."""
    motors = {}
    for i in range(1, 7):
        d = der.mass_matrix[i - 1, i - 1].xreplace(zero)
        jm = sp.Symbol(f"Jm{i}")
        motors[f"Im{i}"] = sp.expand(d - d.xreplace({jm: 0}))
    unknowns = [n for n in NAMES if not n.startswith("Im")]
    rows: list[list[sp.Expr]] = []
    rhs: list[sp.Expr] = []
    for name, abbr in entries.items():
        abbr = abbr.xreplace({K[m]: v for m, v in motors.items()})
        target = trig_normal_form(_engine_entry(der, name, zero), Q)
        form = trig_normal_form(abbr, Q)
        # the abbreviated side is linear in the constants: split each coefficient
        for key in sorted(set(target) | set(form), key=str):
            coef = sp.expand(form.get(key, 0))
            row = [coef.coeff(K[u]) for u in unknowns]
            rest = sp.expand(coef - sum(r * K[u] for r, u in zip(row, unknowns, strict=True)))
            rows.append(row)
            rhs.append(sp.expand(target.get(key, 0) - rest))
    M = sp.Matrix(rows)
    b = sp.Matrix(rhs)
    # a square, invertible selection of the equations, then every equation checked
    _, pivots = M.T.rref(simplify=False)
    if len(pivots) < len(unknowns):
        raise ValueError("the abbreviated form does not determine every constant")
    Ms, bs = M.extract(list(pivots), list(range(M.cols))), b.extract(list(pivots), [0])
    x = Ms.LUsolve(bs).applyfunc(sp.expand)
    residual = (M * x - b).applyfunc(sp.expand)
    bad = [k for k, r in enumerate(residual) if r != 0]
    if bad:
        raise ValueError(f"the abbreviated form leaves a residual in {len(bad)} equations")
    out = dict(zip(unknowns, x, strict=True))
    out.update(motors)
    return {n: out[n] for n in NAMES}, len(rows)


def _in_span(
    der: Derivation, name: str, exprs: dict[str, sp.Expr], zero: Mapping[sp.Symbol, sp.Expr]
) -> bool:
    """Is every normal-form coefficient of entry ``name`` a rational combination of the
    constants? (the entry can then be written in them)."""
    target = trig_normal_form(_engine_entry(der, name, zero), Q)
    basis = [sp.Poly(exprs[n], *sorted(der.spec.params, key=str)) for n in NAMES]
    mons = sorted({m for p in basis for m in p.monoms()})
    A = sp.Matrix([[p.coeff_monomial(m) for p in basis] for m in mons])
    for coef in target.values():
        p = sp.Poly(coef, *sorted(der.spec.params, key=str))
        if any(m not in mons for m in p.monoms()):
            return False
        v = sp.Matrix([p.coeff_monomial(m) for m in mons])
        try:
            sol, params = A.gauss_jordan_solve(v)
        except ValueError:
            return False
    return True


def puma_constants(der: Derivation, *, cache: bool = True) -> PumaConstants:
    """Match the abbreviated form against ``der`` (the ``puma560`` derivation).

    About 15 s the first time (normal forms of the large entries), then read from the disk
    cache (:mod:`.cache`: keyed by the spec, its default values and this package's code).
    """
    if not cache:
        return _match(der)
    spec = der.spec
    return disk_cache.get_or_build(
        disk_cache.PUMA_CONSTANTS,
        (spec.id, spec.fingerprint(), sorted(spec.defaults().items())),
        lambda: _match(der),
        serialize=lambda result: pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL),
        deserialize=_unpickle_constants,
        label=spec.id,
    )


def _unpickle_constants(payload: bytes) -> PumaConstants:
    hit = pickle.loads(payload)  # an authenticated entry (see .cache)
    if not isinstance(hit, PumaConstants):
        raise TypeError(f"a {type(hit).__name__}, not PumaConstants")
    return hit


def _match(der: Derivation) -> PumaConstants:
    zero = _assumptions(der.spec.defaults())
    entries = abbreviated_entries()
    exprs, count = _solve(der, entries, zero)
    span = {
        n: _in_span(der, n, exprs, zero)
        for n in ENTRY_INDEX
        if n.startswith("a") and n not in entries
    }
    return PumaConstants(
        expressions=exprs,
        entries=entries,
        assumptions={str(k): v for k, v in zero.items()},
        span_check=span,
        equations=count,
    )
