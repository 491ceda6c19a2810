"""The PUMA 560's abbreviated model as the lecture prints it: names, tables, formulas.

Armstrong, Khatib & Burdick (1986; the lecture's Tables A3–A5, "AKB"): the names of the
constants (``I1 … I23``, ``Im1 … Im6``, ``g1 … g5``) and the lecture's joint angles; Table
A3 (value, ±) with the Part I/II formulas transcribed literally (:data:`PRINTED`); AKB's
trigonometric shorthand (:data:`ABBREVIATIONS`); and the numeric lines of Table A5, the
Coriolis constants, with what of that table cannot be read (:data:`PRINTED_B`,
:data:`UNREAD_B`). Data only: the constants are found by
:mod:`~lagrangelab.mechanics.puma_constants` and compared by
:mod:`~lagrangelab.mechanics.puma_comparison`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import sympy as sp

__all__ = [
    "ABBREVIATIONS",
    "ANGLE_SHIFT",
    "FORMULAS",
    "GRAVITATIONAL",
    "INERTIAL",
    "LATEX",
    "MOTORS",
    "NAMES",
    "PRINTED",
    "PRINTED_B",
    "UNREAD_B",
    "K",
    "PrintedCoriolis",
    "PrintedTerm",
    "Q",
    "akb_term",
]

# engine angle = lecture angle + shift. q1 enters neither D nor g (the waist turns about
# the vertical); the frame map of akb_parameters also turns the base by π (q1 + π).
ANGLE_SHIFT = (0, sp.pi, sp.pi, 0, 0, 0)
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
FORMULAS = {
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
    n: {"value": v, "uncertainty": u, "formula": FORMULAS.get(n)} for n, (v, u) in _TABLE.items()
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
