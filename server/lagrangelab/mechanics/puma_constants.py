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
   (:data:`ANGLE_SHIFT`: the lecture's ready pose (0, −π/2, π/2) is Corke's ``qr``);
3. each entry as a polynomial in ``c_i = cos q_i`` and ``s_i = sin q_i``, reduced with
   ``s_i² = 1 − c_i²`` (:func:`trig_normal_form`): a unique form, so two trigonometric
   polynomials are equal exactly when their normal forms are;
4. the abbreviated form (:func:`abbreviated_entries`) is linear in the constants; matching
   coefficients of the normal forms gives linear equations, solved exactly, and every
   equation must hold — a residual would mean the form cannot express the engine's D or g.

The motor inertias ``Im_i`` are the armature ``Jm_i G_i²`` on ``D_ii`` (the only terms with
``Jm_i``). The remaining entries of D (a14 … a56) are checked to be combinations of the
same constants (:attr:`PumaConstants.span_check`).

:func:`akb_parameters` maps AKB's own link data (modified DH, ``akb86_modified_dh`` in the
data file) into the engine's parameter names through the link frames, so each constant
can be evaluated for both parameter sets, and :data:`PRINTED` holds Table A3 and the
lecture's formulas *as printed*, for the comparison (:func:`comparison`). :data:`PRINTED_B`
holds the numeric lines of Table A5 (the Coriolis constants b_ijk) that the transcript lets
one read; :mod:`lagrangelab.numeric.puma_coriolis` fits the engine's b_ijk to them.

>>> q2, q3 = sp.symbols("q2 q3")
>>> nf = trig_normal_form(sp.sin(q2 + q3) ** 2, (q2, q3))
>>> nf == trig_normal_form(1 - sp.cos(q2 + q3) ** 2, (q2, q3))
True
>>> nf[(1, 1), (1, 1)]   # the coefficient of s2 s3 c2 c3 (s- and c-exponents)
2
"""

from __future__ import annotations

import logging
import math
import pickle
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from math import comb
from typing import Any

import sympy as sp

from ..mathtext import ParseError, Parser
from . import cache as disk_cache
from .kinematics import Chain, Link, ModifiedDH, link_frames
from .results import Derivation

log = logging.getLogger(__name__)

__all__ = [
    "ABBREVIATIONS",
    "ANGLE_SHIFT",
    "PRINTED",
    "PRINTED_B",
    "UNREAD_B",
    "ConstantRow",
    "PrintedCoriolis",
    "PrintedTerm",
    "PumaConstants",
    "abbreviated_entries",
    "akb_parameters",
    "akb_term",
    "comparison",
    "puma_constants",
    "trig_normal_form",
]

# engine angle = lecture angle + shift. q1 enters neither D nor g (the waist turns about
# the vertical); the frame map of akb_parameters also turns the base by π (q1 + π).
ANGLE_SHIFT = (0, sp.pi, sp.pi, 0, 0, 0)
_FRAME_SHIFT = (sp.pi, sp.pi, sp.pi, 0, 0, 0)

Q = sp.symbols("q1:7")
INERTIAL = tuple(f"I{k}" for k in range(1, 24))
MOTORS = tuple(f"Im{k}" for k in range(1, 7))
GRAVITATIONAL = tuple(f"g{k}" for k in range(1, 6))
NAMES = INERTIAL + MOTORS + GRAVITATIONAL
K = {n: sp.Symbol(n) for n in NAMES}
LATEX = {
    **{f"I{k}": f"I_{{{k}}}" for k in range(1, 24)},
    **{f"Im{k}": f"I_{{m{k}}}" for k in range(1, 7)},
    **{f"g{k}": f"g_{{{k}}}" for k in range(1, 6)},
}


# --- Table A3 and the lecture's formulas, as the transcript prints them -----------------
# value, ± (Table A3: inertial constants in kg m², gravitational ones in N m)
_TABLE = {
    "I1": (1.43, 0.05),
    "I2": (1.75, 0.07),
    "I3": (1.38, 0.05),
    "I4": (6.90e-1, 0.20e-1),
    "I5": (3.72e-1, 0.31e-1),
    "I6": (3.33e-1, 0.16e-1),
    "I7": (2.98e-1, 0.29e-1),
    "I8": (-1.34e-1, 0.14e-1),
    "I9": (2.38e-2, 1.20e-2),
    "I10": (-2.13e-2, 0.22e-2),
    "I11": (-1.42e-2, 0.70e-2),
    "I12": (-1.10e-2, 0.11e-2),
    "I13": (-3.79e-3, 0.90e-3),
    "I14": (1.64e-3, 0.07e-3),
    "I15": (1.25e-3, 0.30e-3),
    "I16": (1.24e-3, 0.30e-3),
    "I17": (6.42e-4, 3.00e-4),
    "I18": (4.31e-4, 1.30e-4),
    "I19": (3.00e-4, 14.0e-4),
    "I20": (-2.02e-4, 8.00e-4),
    "I21": (-1.00e-4, 6.00e-4),
    "I22": (-5.80e-5, 1.50e-5),
    "I23": (4.00e-5, 2.00e-5),
    "Im1": (1.14, 0.27),
    "Im2": (4.71, 0.54),
    "Im3": (8.27e-1, 0.93e-1),
    "Im4": (2.00e-1, 0.16e-1),
    "Im5": (1.79e-1, 0.14e-1),
    "Im6": (1.93e-1, 0.16e-1),
    "g1": (-37.2, 0.05),
    "g2": (-8.44, 0.20),
    "g3": (1.02, 0.50),
    "g4": (2.49e-1, 0.25e-1),
    "g5": (-2.82e-2, 0.56e-2),
}
# The lecture's Part I/II formulas, transcribed literally in AKB's own names (modified-DH
# link frames: d2, d3, d4, a2, a3; COM r_i and inertias I_i in AKB's frame i). Where a
# line break swallowed an operator (I3, I8) a '+' is put back. 'a5' does not exist on the
# arm; it is kept as printed.
_FORMULAS = {
    "I2": "Ixx2 + m2 (rx2^2 + ry2^2) + (m3 + m4 + m5 + m6) a2^2",
    "I3": "-Ixz2 + Iyz2 + (m3 + m4 + m5 + m6) a2^2 + m2 rx2^2 - m2 ry2^2",
    "I4": "m2 rx2 (d2 + rz2) + m5 a2 rz2 + (m3 + m4 + m5 + m6) a2 (d2 + d3)",
    "I5": "-m5 a2 rx3 + (m4 + m5 + m6) a2 d4 + m4 a2 rz4",
    "I6": "Izz5 + m5 rz5^2 + m4 a2^2 + m4 (d4 + rz4)^2 + Iyy4 + m5 a5^2 + m5 d4^2 + Izz5"
    " + m6 a2^2 + m6 d4 + m6 rz6^2 + Izz6",
    "I7": "m5 rx2^2 + Izz5 - Iyy3 + m4 rz4^2 + 2 m4 d4 rz4 + (m4 + m5 + m6) (d4^2 - a5^2)"
    " + Iyy3 - Izz4 + Izz5 - Iyy5 + m6 rz6^2 - Izz5 + Izz6",
    "I8": "-m4 (d2 + d3) (d4 + rz4) - (m5 + m6) (d2 + d3) d4 + m5 rx2 rz5 + m5 (d2 + d3) ry5",
    "I9": "m2 ry2 (d2 + rz2)",
    "I10": "2 m4 a2 rz4 + 2 (m4 + m5 + m6) a2 d4",
    "I11": "-2 m5 rz2 ry2",
    "I12": "(m4 + m5 + m6) a2 a5",
    "I13": "(m4 + m5 + m6) a3 (d2 + d3)",
    "I14": "Izz4 + Iyy5 + Izz6",
    "I15": "m6 d4 rz6",
    "I16": "m6 a2 rz6",
    "I17": "Izz5 + Izz6 + m6 rz6^2",
    "I18": "m6 (d2 + d3) rz6",
    "I19": "Iyy5 - Izz4 + Izz5 - Iyy5 + m6 rx2^2 + Izz6 - Izz5",
    "I20": "Iyy5 - Izz5 - m6 rz6^2 + Izz6 - Izz5",
    "I21": "Izz4 - Iyy4 + Izz5 - Izz5",
    "I22": "m6 a3 rz6",
    "I23": "Izz6",
    "g1": "-g ((m3 + m4 + m5 + m6) a2 + m2 rz2)",
    "g2": "g (m3 ry5 - (m4 + m5 + m6) d4 - m4 rz4)",
    "g3": "g m2 ry2",
    "g4": "-g (m4 + m5 + m6) a5",
    "g5": "-g m6 rz6",
}
PRINTED: dict[str, dict[str, Any]] = {
    n: {"value": v, "uncertainty": u, "formula": _FORMULAS.get(n)} for n, (v, u) in _TABLE.items()
}
"""Table A3 of the lecture (value, ±) and its Part I/II formula where it prints one."""


# --- Table A5 (the Coriolis constants), as the transcript prints it ------------------------
# AKB write the velocity terms as τ = A(q) q̈ + B(q)[q̇q̇] + C(q)[q̇²] + g(q), where [q̇q̇] lists
# the 15 products q̇_j q̇_k (j < k) and b_ijk is the coefficient of q̇_j q̇_k in τ_i. The
# transcript's first entry fixes the convention: b112 = 2{−I3 SC2 + I5 C223 + I7 SC23 −
# I12 S223 …} is ∂a11/∂q2 of Table A4's a11 = … + I3 CC2 + I7 SS23 + 2 I5 C2 S23 + 2 I12 C2 C23,
# i.e. b_ijk = ∂a_ij/∂q_k + ∂a_ik/∂q_j − ∂a_jk/∂q_i = Γ_ijk + Γ_ikj = 2Γ_ijk (MLS indexing).
def _abbreviations() -> dict[str, sp.Expr]:
    """AKB's trigonometric shorthand in the lecture's angles: ``C4 = cos q4``, ``SS23 =
    sin²(q2+q3)``, ``SC2 = sin q2 cos q2``, ``C223 = cos(2q2 + q3)``, ``1-2SS4``, …"""
    out: dict[str, sp.Expr] = {}
    angles = {str(i): Q[i - 1] for i in range(1, 7)} | {"23": Q[1] + Q[2]}
    for tag, a in angles.items():
        c, s = sp.cos(a), sp.sin(a)
        out |= {f"C{tag}": c, f"S{tag}": s, f"CC{tag}": c**2, f"SS{tag}": s**2}
        out |= {f"SC{tag}": s * c, f"1-2SS{tag}": 1 - 2 * s**2}
    out["C223"] = sp.cos(2 * Q[1] + Q[2])
    out["S223"] = sp.sin(2 * Q[1] + Q[2])
    return out


ABBREVIATIONS = _abbreviations()


def akb_term(factors: Sequence[str]) -> sp.Expr:
    """The product of AKB abbreviations, e.g. ``akb_term(("SC23", "S4", "S5"))``.

    >>> akb_term(("C2", "1-2SS23"))
    (1 - 2*sin(q2 + q3)**2)*cos(q2)
    """
    return sp.Mul(*(ABBREVIATIONS[f] for f in factors))


@dataclass(frozen=True)
class PrintedTerm:
    """One printed constant of Table A5 and the trigonometric product it multiplies."""

    number: str  # as printed: "-2.76", "7.44e-1" (its digits fix the rounding)
    factors: tuple[str, ...]  # AKB abbreviations, see akb_term
    printed: str  # the term exactly as the transcript has it
    garbled: str = ""  # why the factor is not the printed one, when the OCR broke it

    @property
    def value(self) -> float:
        return float(self.number)

    @property
    def rounding(self) -> float:
        """Half a unit of the last printed digit: ``"-2.13e-2"`` → 5·10⁻⁵, ``"0.60"`` →
        0.005."""
        mantissa, _, exp = self.number.lower().partition("e")
        decimals = len(mantissa.partition(".")[2])
        return 0.5 * 10.0 ** (-decimals + (int(exp) if exp else 0))


@dataclass(frozen=True)
class PrintedCoriolis:
    """A numeric ("≈") line of the transcript's Table A5. ``label`` is the subscript the
    transcript gives it; the OCR renumbered the lines of this table, so which b_ijk a line
    is, is found by comparison with the engine (numeric.puma_coriolis.identify)."""

    label: str
    quote: str
    terms: tuple[PrintedTerm, ...]


def _t(number: str, factors: str, printed: str, garbled: str = "") -> PrintedTerm:
    return PrintedTerm(number, tuple(factors.split()), printed, garbled)


PRINTED_B = (
    PrintedCoriolis(
        "b114",
        r"b_{114} &\approx -2.76 * SC2 + 7.44 \times 10^{-1} * C223 + 0.60 * SC23 "
        r"- 2.13 \times 10^{-2} * (1 - 2 * SS23) .",
        (
            _t("-2.76", "SC2", "-2.76 * SC2"),
            _t("7.44e-1", "C223", r"7.44 \times 10^{-1} * C223"),
            _t("0.60", "SC23", "0.60 * SC23"),
            _t("-2.13e-2", "1-2SS23", r"- 2.13 \times 10^{-2} * (1 - 2 * SS23)"),
        ),
    ),
    PrintedCoriolis(
        "b116",
        r"b_{116} &\approx 7.44 \times 10^{-1} * C2 * C23 + 0.60 * SC23 "
        r"+ 2.20 \times 10^{-2} * C2 * S23 - 2.13 \times 10^{-2} * (1 - 2 * SS23) .",
        (
            _t("7.44e-1", "C2 C23", r"7.44 \times 10^{-1} * C2 * C23"),
            _t("0.60", "SC23", "0.60 * SC23"),
            _t("2.20e-2", "C2 S23", r"2.20 \times 10^{-2} * C2 * S23"),
            _t("-2.13e-2", "1-2SS23", r"- 2.13 \times 10^{-2} * (1 - 2 * SS23)"),
        ),
    ),
    PrintedCoriolis(
        "b118",
        r"b_{118} &\approx -2.50 \times 10^{-3} * SC23 * S4 * S5 + 8.60 \times 10^{-4} * C4 * S5 "
        r"- 2.48 \times 10^{-3} * C2 * S23 + 1 .",
        (
            _t("-2.50e-3", "SC23 S4 S5", r"-2.50 \times 10^{-3} * SC23 * S4 * S5"),
            _t("8.60e-4", "C4 S5", r"8.60 \times 10^{-4} * C4 * S5"),
            _t(
                "-2.48e-3",
                "C2 C23 S4 S5",
                r"- 2.48 \times 10^{-3} * C2 * S23 + 1",
                "the OCR's factor 'C2 * S23 + 1' is no trigonometric product; read as "
                "C2 C23 S4 S5 from the exact line printed above it (−I16 * C2 * C23 * S4 * S5)",
            ),
        ),
    ),
    PrintedCoriolis(
        "b120",
        r"b_{120} &\approx -2.50 \times 10^{-3} * C23 * C4 * S5 + 1.64 \times 10^{-3} * S23 "
        r"+ 0.30 \times 10^{-3} * S23 * (1 - 2 * SS4) .",
        (
            _t("-2.50e-3", "C23 C4 S5", r"-2.50 \times 10^{-3} * C23 * C4 * S5"),
            _t("1.64e-3", "S23", r"1.64 \times 10^{-3} * S23"),
            _t("0.30e-3", "S23 1-2SS4", r"0.30 \times 10^{-3} * S23 * (1 - 2 * SS4)"),
        ),
    ),
    PrintedCoriolis(
        "b122",
        r"b_{122} &\approx -2.50 \times 10^{-3} * C23 * S4 * C5 - 6.42 \times 10^{-4} * C23 * S4 .",
        (
            _t("-2.50e-3", "C23 S4 C5", r"-2.50 \times 10^{-3} * C23 * S4 * C5"),
            _t("-6.42e-4", "C23 S4", r"- 6.42 \times 10^{-4} * C23 * S4"),
        ),
    ),
    PrintedCoriolis(
        "b127",
        r"b_{127} &\approx 2.67 \times 10^{-1} * S23 - 7.58 \times 10^{-5} * C23 .",
        (
            _t("2.67e-1", "S23", r"2.67 \times 10^{-1} * S23"),
            _t("-7.58e-5", "C23", r"- 7.58 \times 10^{-5} * C23"),
        ),
    ),
)
"""The numeric lines of the transcript's Table A5, as printed (labels included)."""

UNREAD_B = (
    "The labels: the transcript numbers Table A5's lines b112, b113, b114, … b159 one after "
    "the other, exact lines and their '≈' lines alike, so a label says nothing about the "
    "entry (b118 … b159 name no product of six joint rates: a third index above 6).",
    "The exact ('=') lines: operators and factors are lost (b115's 'I5 * C2 + C23' for "
    "I5 C2 C23) and lines run into each other; they are not compared term by term.",
    "Five lines print only '≈ 0' (after b124, b128, b129, b131 and b135 …): with no "
    "number and no certain entry there is nothing to compare.",
    "The relations 'b123 = −b116, b223 = 0' and 'b132 = b124 …', 'b133 = b124 …' (printed "
    "twice, differently) cannot be attributed to entries.",
    "From 'b135' on the transcript repeats Table A4's a23 and a33 (its '≈ 1.16' is a33 = "
    "Im3 + I6 + …) and a34 ('≈ −1.25e-3 S4 S5'), not Coriolis constants.",
)
"""What of Table A5 cannot be read from the transcript (said, not compared)."""


# --- the trigonometric normal form ---------------------------------------------------------
def trig_normal_form(expr: sp.Expr, angles: Sequence[sp.Symbol]) -> dict[tuple, sp.Expr]:
    """``expr`` as ``Σ coeff · Π s_i^a_i c_i^b_i`` with every ``a_i ∈ {0, 1}``.

    ``sin`` and ``cos`` of sums of ``angles`` are expanded, ``s_i² = 1 − c_i²`` applied; the
    result maps ``(a, b)`` (exponent tuples, in the order of ``angles``) to the coefficient,
    a polynomial in the remaining symbols. Two trigonometric polynomials are equal iff
    their normal forms are equal.
    """
    n = len(angles)
    s = sp.symbols(f"_s0:{n}")
    c = sp.symbols(f"_c0:{n}")
    to_sc = {sp.cos(a): c[k] for k, a in enumerate(angles)}
    to_sc.update({sp.sin(a): s[k] for k, a in enumerate(angles)})
    reps = {}
    for atom in expr.atoms(sp.sin, sp.cos):
        if not atom.has(*angles):
            continue
        reps[atom] = sp.expand_trig(atom).xreplace(to_sc)
    e = sp.sympify(expr).xreplace(reps)
    if e.has(*angles):
        raise ValueError("the expression has angles outside sin/cos of sums")
    others = sorted(e.free_symbols - set(s) - set(c), key=str)
    poly = sp.Poly(e, *s, *c, *others, domain="QQ")
    acc: dict[tuple, dict[tuple, Any]] = {}
    for mon, coef in poly.terms():
        se, ce, pe = list(mon[:n]), list(mon[n : 2 * n]), mon[2 * n :]
        parts = {tuple([0] * n): coef}  # c-exponents to add → coefficient
        for i in range(n):
            m, se[i] = divmod(se[i], 2)
            if m:  # s^(2m) = (1 − c²)^m
                new: dict[tuple, Any] = {}
                for add, cf in parts.items():
                    for k in range(m + 1):
                        a = list(add)
                        a[i] += 2 * k
                        new[tuple(a)] = new.get(tuple(a), 0) + cf * comb(m, k) * (-1) ** k
                parts = new
        for add, cf in parts.items():
            key = (tuple(se), tuple(x + y for x, y in zip(ce, add, strict=True)))
            bucket = acc.setdefault(key, {})
            bucket[pe] = bucket.get(pe, 0) + cf
    out = {}
    for key, bucket in acc.items():
        coeff = sp.Add(
            *(
                sp.Rational(cf) * sp.Mul(*(o**k for o, k in zip(others, pe, strict=True)))
                for pe, cf in bucket.items()
                if cf != 0
            )
        )
        if coeff != 0:
            out[key] = coeff
    return out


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


def _engine_entry(der: Derivation, name: str, zero: Mapping) -> sp.Expr:
    kind, i, j = ENTRY_INDEX[name]
    e = der.mass_matrix[i, j] if kind == "D" else der.gravity[i]
    e = e.xreplace(zero)
    return e.xreplace({q: q + s for q, s in zip(Q, ANGLE_SHIFT, strict=True) if s != 0})


def _solve(der: Derivation, entries: dict[str, sp.Expr], zero: Mapping) -> tuple[dict, int]:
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


def _in_span(der: Derivation, name: str, exprs: dict[str, sp.Expr], zero: Mapping) -> bool:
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


# --- AKB's own parameter set, in the engine's frames ----------------------------------------
def _num(x: float) -> sp.Rational:
    return sp.Rational(repr(float(x)))


def akb_chain(data: Mapping[str, Any]) -> Chain:
    """AKB's modified-DH PUMA (lecture angles), numeric link data from ``akb86_modified_dh``."""
    rows = data["akb86_modified_dh"]
    links = []
    for i in range(6):
        alpha = sp.nsimplify(rows["alpha"][i] / math.pi) * sp.pi
        Ixx, Iyy, Izz, Ixy, Iyz, Ixz = (_num(v) for v in rows["I"][i])
        inertia = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        links.append(
            Link(
                ModifiedDH(alpha=alpha, a=_num(rows["a"][i]), d=_num(rows["d"][i])),
                "R",
                _num(rows["m"][i]),
                tuple(_num(v) for v in rows["r"][i]),
                inertia,
                _num(rows["Jm"][i]) * _num(rows["G"][i]) ** 2,
            )
        )
    return Chain(Q, tuple(links))


def akb_parameters(engine_chain: Chain, data: Mapping[str, Any], defaults: Mapping[str, float]):
    """AKB's link data as values of the engine's parameters (``puma560`` names).

    The lengths are AKB's (``d3 = d2ᴬ + d3ᴬ``, ``d4 = d4ᴬ``, ``a3 = −a3ᴬ``); each link's COM
    and inertia tensor are carried from AKB's frame {i} into Corke's frame {i} by the
    constant transform between the two frames of the same link,
    ``T = T_world_corke_i⁻¹ T_world_akb_i`` (evaluated where both chains coincide).
    Returns ``(values, transforms)``.
    """
    rows = data["akb86_modified_dh"]
    values = dict(defaults)
    values.update(
        {
            "a2": float(rows["a"][2]),
            "a3": -float(rows["a"][3]),
            "d3": float(rows["d"][1]) + float(rows["d"][2]),
            "d4": float(rows["d"][3]),
        }
    )
    # AKB's base frame sits at the shoulder: compare with Corke's at d1 = 0
    lengths = {sp.Symbol(k): _num(values[k]) for k in ("a2", "a3", "d3", "d4")}
    lengths[sp.Symbol("d1")] = sp.Integer(0)
    akb = akb_chain(data)
    at_a = {q: 0 for q in Q}
    at_c = {q: s for q, s in zip(Q, _FRAME_SHIFT, strict=True)}
    transforms = []
    for i, (Fc, Fa) in enumerate(zip(link_frames(engine_chain), link_frames(akb), strict=True)):
        Tc = sp.Matrix(Fc).xreplace(lengths).xreplace(at_c)
        Ta = sp.Matrix(Fa).xreplace(at_a)
        T = (Tc.inv() * Ta).applyfunc(sp.nsimplify)
        R, p = T[:3, :3], T[:3, 3]
        r_a = sp.Matrix([_num(v) for v in rows["r"][i]])
        r_c = R * r_a + p
        Ixx, Iyy, Izz, Ixy, Iyz, Ixz = (_num(v) for v in rows["I"][i])
        I_a = sp.Matrix([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        I_c = R * I_a * R.T
        k = i + 1
        values[f"m{k}"] = float(rows["m"][i])
        for ax, v in zip("xyz", r_c, strict=True):
            values[f"r{ax}{k}"] = float(v)
        for key, (r, c) in {
            "Ixx": (0, 0),
            "Iyy": (1, 1),
            "Izz": (2, 2),
            "Ixy": (0, 1),
            "Iyz": (1, 2),
            "Ixz": (0, 2),
        }.items():
            values[f"{key}{k}"] = float(I_c[r, c])
        values[f"Jm{k}"] = float(rows["Jm"][i])
        values[f"G{k}"] = float(rows["G"][i])
        transforms.append(T)
    return values, transforms


def akb_names_values(data: Mapping[str, Any], g: float) -> dict[str, float]:
    """AKB's own parameters under AKB's names (for evaluating the printed formulas)."""
    rows = data["akb86_modified_dh"]
    out = {"g": g}
    for i in range(6):
        k = i + 1
        out[f"m{k}"] = rows["m"][i]
        out[f"d{k}"] = rows["d"][i]
        out[f"a{k}"] = rows["a"][i] if k in (2, 3) else 0.0
        for ax, v in zip("xyz", rows["r"][i], strict=True):
            out[f"r{ax}{k}"] = v
        for key, v in zip(("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz"), rows["I"][i], strict=True):
            out[f"{key}{k}"] = v
    out["a2"], out["a3"] = rows["a"][2], rows["a"][3]
    return out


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


def _drivers(expr: sp.Expr, engine: Mapping, akb: Mapping) -> list[tuple[str, float, float, float]]:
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


def _formula_check(name: str, derived_akb: float, values: Mapping[str, float]):
    """The printed formula with AKB's data, and a one-symbol change that fixes it."""
    text = _FORMULAS.get(name)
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
