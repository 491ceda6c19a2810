"""Answer checking by meaning, with specific feedback.

An answer is compared with the expected expression by evaluating both at random points of
the declared sampling ranges (never by simplifying: a correct answer in another form must
pass, and ``simplify`` can change form without deciding equality). Before saying "wrong",
the checker tries the diagnoses a tutor would: a sign error, a constant factor (a missing
½ or 2), a single missing or extra term of the expected sum or one term with the wrong
sign, a transposed matrix, the answer of another quantity (``feedback`` rules given by the
instructor, with partial score — checked first).

Equations compare ``lhs − rhs`` up to a non-zero constant factor (``m a = F`` equals
``F − m a = 0``); vectors and matrices entry by entry.

>>> import sympy as sp
>>> m, v = sp.symbols("m v")
>>> c = Checker({"m": (0.5, 2.0), "v": (-3.0, 3.0)})
>>> c.check("m v^2 / 2", m * v**2 / 2).correct
True
>>> c.check("m v^2", m * v**2 / 2).message
'Off by a constant factor: your answer is $2$ times the expected one.'
"""

from __future__ import annotations

import random
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import sympy as sp

from .parser import ParseError, Parser

__all__ = ["Checker", "FeedbackRule", "Verdict"]

SAMPLES = 12
RTOL = 1e-9


@dataclass(frozen=True)
class FeedbackRule:
    """A specific wrong answer the instructor anticipates: its message and partial score."""

    answer: sp.Basic
    message: str
    score: float = 0.0


@dataclass(frozen=True)
class Verdict:
    correct: bool
    score: float
    message: str
    diagnosis: str = ""
    parsed: sp.Basic | None = field(default=None, compare=False)


class Checker:
    """Check answers over the symbols ``ranges = {name: (low, high)}`` (sampling ranges)."""

    def __init__(
        self,
        ranges: Mapping[str, tuple[float, float]],
        *,
        seed: int = 0,
        state: Sequence[str] | None = None,
        latex_names: Mapping[str, str] | None = None,
    ):
        self.symbols = {name: sp.Symbol(name) for name in ranges}
        # symbol name → its LaTeX, for the names in the feedback
        self.latex_names = {sp.Symbol(k): v for k, v in (latex_names or {}).items()}
        self.ranges = dict(ranges)
        self.parser = Parser(self.symbols)
        rng = random.Random(seed)
        self.points = [
            {self.symbols[n]: sp.Float(rng.uniform(lo, hi), 20) for n, (lo, hi) in ranges.items()}
            for _ in range(SAMPLES)
        ]
        # ``state``: the names of q, q̇, q̈ and the inputs. Two equations are the same when
        # their residuals differ by a factor that does not depend on these (m l θ̈ = … and
        # θ̈ = …/(m l), or ÷ (m1 + m2)): each point gets a twin with the state redrawn.
        self.state = [n for n in (state or ()) if n in self.symbols]
        self.twins = [
            {
                **pt,
                **{self.symbols[n]: sp.Float(rng.uniform(*self.ranges[n]), 20) for n in self.state},
            }
            for pt in self.points
        ]

    # --- numeric comparison ------------------------------------------------------------------
    def _values(self, e: sp.Basic, points=None) -> list[complex] | None:
        out = []
        for pt in self.points if points is None else points:
            try:
                v = complex(sp.N(e.xreplace(pt), 15))
            except (TypeError, ValueError, ZeroDivisionError):
                return None
            if v != v or abs(v) == float("inf"):
                return None
            out.append(v)
        return out

    @staticmethod
    def _close(a: list[complex], b: list[complex]) -> bool:
        scale = max([1e-12, *(abs(x) for x in a), *(abs(x) for x in b)])
        return all(abs(x - y) <= RTOL * scale for x, y in zip(a, b, strict=True))

    def _ratio(self, a: list[complex], b: list[complex]) -> complex | None:
        """The constant c with a = c·b at every point, if there is one."""
        pairs = [(x, y) for x, y in zip(a, b, strict=True) if abs(y) > 1e-12]
        if len(pairs) < len(a) // 2:
            return None
        c = pairs[0][0] / pairs[0][1]
        if all(abs(x - c * y) <= RTOL * max(abs(x), abs(c * y), 1e-12) for x, y in pairs):
            return c
        return None

    # --- the check ---------------------------------------------------------------------------
    def check(
        self,
        text: str,
        expected: sp.Basic,
        *,
        rules: Sequence[FeedbackRule] = (),
    ) -> Verdict:
        """Parse ``text`` with the safe parser and compare it with ``expected``."""
        try:
            answer = self.parser.parse(text)
        except ParseError as exc:
            return Verdict(False, 0.0, f"I could not read your answer: {exc}", "parse")
        return self.compare(answer, expected, rules=rules)

    def compare(self, answer, expected, *, rules: Sequence[FeedbackRule] = ()) -> Verdict:
        kind_a, kind_e = _kind(answer), _kind(expected)
        if kind_a != kind_e:
            return Verdict(
                False, 0.0, f"Expected {_article(kind_e)}, got {_article(kind_a)}.", "kind", answer
            )
        if kind_e == "matrix":
            A, E = sp.Matrix(answer), sp.Matrix(expected)
            if A.shape != E.shape:
                return Verdict(
                    False,
                    0.0,
                    f"Expected a {E.rows}×{E.cols} matrix, got {A.rows}×{A.cols}.",
                    "shape",
                    answer,
                )
            wrong = [
                (r, c)
                for r in range(E.rows)
                for c in range(E.cols)
                if not self._equal(A[r, c], E[r, c])
            ]
            if not wrong:
                return Verdict(True, 1.0, "Correct.", "", answer)
            for rule in rules:  # the instructor's anticipated mistakes come first
                if isinstance(rule.answer, sp.MatrixBase) and rule.answer.shape == A.shape:
                    if all(self._equal(A[k], rule.answer[k]) for k in range(len(A))):
                        return Verdict(False, rule.score, rule.message, "rule", answer)
            if E.rows == E.cols and all(
                self._equal(A[r, c], E[c, r]) for r in range(E.rows) for c in range(E.cols)
            ):
                return Verdict(
                    False,
                    0.0,
                    "Your matrix is the transpose of the expected one (rows and columns swapped).",
                    "transpose",
                    answer,
                )
            where = ", ".join(f"({r + 1}, {c + 1})" for r, c in wrong[:6])
            score = 1.0 - len(wrong) / (E.rows * E.cols)
            return Verdict(
                False, round(score, 3), f"These entries are not right: {where}.", "entries", answer
            )
        if kind_e == "equation":
            a = answer.lhs - answer.rhs
            e = expected.lhs - expected.rhs
            if self._proportional(a, e):
                return Verdict(True, 1.0, "Correct.", "", answer)
            return self._diagnose(a, e, answer, rules, equation=True)
        if self._equal(answer, expected):
            return Verdict(True, 1.0, "Correct.", "", answer)
        return self._diagnose(answer, expected, answer, rules)

    def _proportional(self, a, e) -> bool:
        """a = k·e with k ≠ 0 independent of the state (when the state is declared), else
        k a non-zero number or a product of powers of symbols whose ranges exclude 0
        (m l² θ̈ + … = 0 is the lecture's m l θ̈ = … times l)."""
        va, ve = self._values(a), self._values(e)
        if va is None or ve is None:
            return False
        if self.state:
            wa, we = self._values(a, self.twins), self._values(e, self.twins)
            if wa is None or we is None:
                return False
            for x, y, u, w in zip(va, ve, wa, we, strict=True):
                if abs(y) < 1e-12 or abs(w) < 1e-12:  # e vanishes here: a must too
                    if abs(x) > 1e-9 * max(1.0, abs(y)) or abs(u) > 1e-9 * max(1.0, abs(w)):
                        return False
                    continue
                k1, k2 = x / y, u / w
                if abs(k1) < 1e-12 or abs(k1 - k2) > 1e-7 * max(abs(k1), abs(k2)):
                    return False
            return True
        c = self._ratio(va, ve)
        if c is not None:
            return abs(c) > 1e-12
        k = sp.cancel(sp.expand(a) / sp.expand(e))  # both are parsed or derived: no strings
        factors = sp.Mul.make_args(k)
        for f in factors:
            base = f.as_base_exp()[0]
            if f.is_number:
                if f == 0:
                    return False
                continue
            if not base.is_Symbol:
                return False
            lo, hi = self.ranges.get(base.name, (0, 0))
            if lo <= 0 <= hi:
                return False
        return self._equal(a, k * e)

    def _equal(self, a, b) -> bool:
        va, vb = self._values(a), self._values(b)
        return va is not None and vb is not None and self._close(va, vb)

    def _diagnose(self, a, e, answer, rules, *, equation: bool = False) -> Verdict:
        # an equation's residual a = lhs − rhs matches up to a factor, as a correct one does
        same = self._proportional if equation else self._equal
        for rule in rules:  # the instructor's anticipated mistakes come first
            target = rule.answer
            if equation and isinstance(target, sp.Eq):
                target = target.lhs - target.rhs
            if same(a, target):
                return Verdict(False, rule.score, rule.message, "rule", answer)
        extra = set(a.free_symbols) - set(e.free_symbols)
        if extra:
            names = self._names(extra)
            return Verdict(
                False,
                0.0,
                f"Your answer depends on {names}, the expected one does not.",
                "symbols",
                answer,
            )
        missing = set(e.free_symbols) - set(a.free_symbols)
        va, ve = self._values(a), self._values(e)
        if va is None or ve is None:
            return Verdict(
                False,
                0.0,
                "Your answer cannot be evaluated in the allowed "
                "ranges (division by zero or an undefined value).",
                "undefined",
                answer,
            )
        c = self._ratio(va, ve)
        if c is not None and not equation:
            if abs(c + 1) < 1e-9:
                return Verdict(
                    False,
                    0.0,
                    "Check the sign: your answer is the negative of the expected one.",
                    "sign",
                    answer,
                )
            if abs(c.imag) < 1e-12 and 1e-6 < abs(c.real) < 1e6:
                factor = sp.latex(sp.nsimplify(round(c.real, 9), rational=True))
                return Verdict(
                    False,
                    0.0,
                    f"Off by a constant factor: your answer is ${factor}$ times the expected one.",
                    "factor",
                    answer,
                )
        terms = sp.Add.make_args(sp.expand(e))
        if 1 < len(terms) <= 30:
            for t in terms:  # one term of the expected sum missing, one too many, one flipped
                if same(a, e - t):
                    return Verdict(
                        False, 0.5, "Almost: one term is missing.", "missing-term", answer
                    )
                if same(a, e + t):
                    return Verdict(
                        False, 0.5, "Almost: one term is there twice.", "extra-term", answer
                    )
                if same(a, e - 2 * t):
                    return Verdict(
                        False,
                        0.5,
                        "Almost: one term has the wrong sign.",
                        "term-sign",
                        answer,
                    )
        if missing:
            names = self._names(missing)
            return Verdict(
                False,
                0.0,
                f"The expected answer depends on {names}; yours does not.",
                "symbols",
                answer,
            )
        return Verdict(False, 0.0, "Not right yet.", "wrong", answer)

    def _names(self, symbols) -> str:
        """Symbols as inline math for the feedback ("$m_{2}$, $\\dot{q}_{1}$")."""
        ordered = sorted(symbols, key=str)
        return ", ".join(f"${sp.latex(s, symbol_names=self.latex_names)}$" for s in ordered)


def _kind(x) -> str:
    if isinstance(x, sp.Eq):
        return "equation"
    if isinstance(x, sp.MatrixBase):
        return "matrix"
    return "expression"


def _article(kind: str) -> str:
    return {"equation": "an equation", "matrix": "a vector or matrix"}.get(kind, "an expression")
