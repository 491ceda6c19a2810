"""Answer checking by meaning, with specific feedback.

An answer is compared with the expected expression by evaluating both at random points of
the declared sampling ranges (never by simplifying: a correct answer in another form must
pass, and ``simplify`` can change form without deciding equality). Before saying "wrong",
the checker tries the diagnoses a tutor would, and names what is wrong: a sign error, a
constant factor (a missing ½ or 2), a decimal that is close but rounded, a wrong index
(``q1`` where ``q2`` belongs), the one term of the expected sum that is missing, there
twice, of the wrong sign or with the wrong factor (and which term), a transposed matrix,
the entries of a vector that are wrong and what is wrong with each, the answer of another
quantity (``feedback`` rules given by the instructor, with partial score — checked first).

Equations compare ``lhs − rhs`` up to a non-zero constant factor (``m a = F`` equals
``F − m a = 0``); vectors and matrices entry by entry. When an exercise asks for a
quantity by name (its ``quantities``: ``F``, ``theta_ddot``), an answer ``F = …`` is
checked as its right-hand side.

Feedback is plain text whose math is always between single dollars (``$q_{1}$``), so the
page renders each fragment with KaTeX (``content.markdown.feedback_html`` marks them).

>>> import sympy as sp
>>> m, v = sp.symbols("m v")
>>> c = Checker({"m": (0.5, 2.0), "v": (-3.0, 3.0)})
>>> c.check("m v^2 / 2", m * v**2 / 2).correct
True
>>> c.check("m v^2", m * v**2 / 2).message
'Off by a constant factor: your answer is $2$ times the expected one.'
>>> c.check("m v^2 / 2", m * v**2 / 2 + m * v).message
'Almost: the term $m v$ is missing.'
"""

from __future__ import annotations

import math
import random
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace

import sympy as sp

from ..mathtext.errors import ParseError
from ..mathtext.parser import Parser

__all__ = ["Checker", "FeedbackRule", "Verdict", "significant_figures"]

SAMPLES = 12
RTOL = 1e-9
ROUNDED = 1e-3
"""A pure number within this relative error (but not within the tolerance) is "close,
but rounded" (3.1416 for π), not "off by a factor 3927/3125"."""
MAX_FACTOR = 12
"""A constant factor is named as a fraction when its numerator and denominator are at
most this (a lost ½ or 2, a 3/2); a wrong pure number with another ratio (1.17 for
1.159, 201927093/200000000) is just wrong, and a symbolic answer's factor is given as a
decimal."""
MAX_TERMS = 30
"""The term diagnoses look at expected sums of 2 to this many terms."""
MAX_INDEX_TRIES = 300
"""Substitutions the wrong-index diagnosis tries at most (each costs one evaluation)."""


@dataclass(frozen=True)
class FeedbackRule:
    """A specific wrong answer the instructor anticipates: its message and partial score."""

    answer: sp.Basic
    message: str
    score: float = 0.0
    diagnosis: str = "rule"
    """``rule`` for an anticipated mistake, ``accepted`` for an ``accept:`` entry. A rule
    whose score is 1 is a right answer: its verdict is correct (the exercise is solved)."""


@dataclass(frozen=True)
class Verdict:
    correct: bool
    score: float
    message: str
    diagnosis: str = ""
    parsed: sp.Basic | None = field(default=None, compare=False)


@dataclass(frozen=True)
class Finding:
    """What a diagnosis found, said two ways: ``sentence`` about the whole answer ("Check
    the sign: …"), ``clause`` about one entry of a vector ("has the wrong sign")."""

    diagnosis: str
    score: float
    sentence: str
    clause: str


class Checker:
    """Check answers over the symbols ``ranges = {name: (low, high)}`` (sampling ranges)."""

    def __init__(
        self,
        ranges: Mapping[str, tuple[float, float]],
        *,
        seed: int = 0,
        state: Sequence[str] | None = None,
        latex_names: Mapping[str, str] | None = None,
        quantities: Sequence[str] = (),
        tolerance: float | None = None,
        atol: float | None = None,
        sigfigs: int | None = None,
    ):
        self.symbols = {name: sp.Symbol(name) for name in ranges}
        # symbol name → its LaTeX, for the names in the feedback
        self.latex_names = {sp.Symbol(k): v for k, v in (latex_names or {}).items()}
        self.ranges = dict(ranges)
        # what the exercise asks for, by name: ``F = …`` is an answer ``…`` (see compare)
        self.quantities = {sp.Symbol(n) for n in quantities}
        self.parser = Parser(self.symbols, quantities={q.name: q for q in self.quantities})
        # a numeric answer (no symbols on either side) may be rounded when the exercise
        # says how much: a relative ``tolerance``, an absolute ``atol``, or agreement to
        # ``sigfigs`` significant figures (any of them accepts). Answers with symbols are
        # compared at the sampling points with RTOL always: there a "tolerance" would
        # let a wrong coefficient through.
        self.rtol = RTOL
        self.num_rtol = float(tolerance) if tolerance else None
        self.num_atol = float(atol) if atol else None
        self.sigfigs = int(sigfigs) if sigfigs else None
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

    def _close(self, a: list[complex], b: list[complex]) -> bool:
        scale = max([1e-12, *(abs(x) for x in a), *(abs(x) for x in b)])
        return all(abs(x - y) <= self.rtol * scale for x, y in zip(a, b, strict=True))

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
        return self.compare(answer, expected, rules=rules, text=text)

    def compare(
        self,
        answer,
        expected,
        *,
        rules: Sequence[FeedbackRule] = (),
        text: str | None = None,
    ) -> Verdict:
        """Compare a parsed answer with ``expected``; ``text`` (the answer as typed) lets
        a bare number be told it has too few significant figures."""
        if text is not None:
            few = self._too_few_figures(text, expected)
            if few is not None:
                return replace(few, parsed=answer)
        parsed = answer
        if _kind(expected) == "expression" and isinstance(answer, sp.Eq):
            # "Which force F …?" answered ``F = m (h_ddot + g)``: the value is the other side
            value = self._asked(answer, expected)
            if value is not None:
                return replace(self.compare(value, expected, rules=rules), parsed=parsed)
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
                        return _rule_verdict(rule, answer)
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
            score = 1.0 - len(wrong) / (E.rows * E.cols)
            return Verdict(
                False,
                round(score, 3),
                f"These entries are not right: {self._entries(A, E, wrong, E.cols == 1)}.",
                "entries",
                answer,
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

    def _asked(self, answer: sp.Eq, expected) -> sp.Basic | None:
        """The side of ``Q = value`` (or ``value = Q``) that is not the asked quantity Q."""
        for side, other in ((answer.lhs, answer.rhs), (answer.rhs, answer.lhs)):
            if side in self.quantities and side not in expected.free_symbols:
                if not isinstance(other, sp.MatrixBase):
                    return other
        return None

    def _entries(self, A, E, wrong, vector: bool) -> str:
        """The wrong entries, each with what is wrong with it where a diagnosis finds it
        ("entry 1 has the wrong sign"); the others are only named, after them."""
        named, plain = [], []
        for r, c in wrong[:6]:
            where = f"entry {r + 1}" if vector else f"({r + 1}, {c + 1})"
            finding = self._find(A[r, c], E[r, c])
            if finding is not None:
                named.append(f"{where} {finding.clause}")
            else:
                plain.append(where)
        if len(wrong) > 6:
            plain.append(f"{len(wrong) - 6} more")
        if not named:
            return ", ".join(plain)
        return "; ".join(named) + (f"; also {', '.join(plain)}" if plain else "")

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
        if va is None or vb is None:
            return False
        if self._close(va, vb):
            return True
        numeric = not getattr(a, "free_symbols", True) and not getattr(b, "free_symbols", True)
        return numeric and self.rounding_declared and self._within(va[0], vb[0])

    @property
    def rounding_declared(self) -> bool:
        """Whether the exercise accepts rounded numbers (tolerance, atol or sigfigs)."""
        return bool(self.num_rtol or self.num_atol or self.sigfigs)

    def _within(self, a: complex, e: complex) -> bool:
        """A number ``a`` is close enough to the expected number ``e`` by any declared
        criterion: ``|a − e| ≤ tolerance·|e|``, ``≤ atol``, or ``e`` rounded to
        ``sigfigs`` significant figures is within half a unit of the last of them
        (2.397 for 2.39737… at 4 figures; 2.398 is not)."""
        err = abs(a - e)
        if self.num_rtol and err <= self.num_rtol * abs(e):
            return True
        if self.num_atol and err <= self.num_atol:
            return True
        if self.sigfigs and abs(e) > 0:
            unit = 10.0 ** (math.floor(math.log10(abs(e))) - self.sigfigs + 1)
            return err <= 0.5 * unit * (1 + 1e-9)
        return False

    def _tolerance_text(self) -> str:
        parts = []
        if self.sigfigs:
            parts.append(f"{self.sigfigs} significant figures")
        if self.num_rtol:
            parts.append(f"a relative error of {self.num_rtol:g}")
        if self.num_atol:
            parts.append(f"an absolute error of {self.num_atol:g}")
        return " or ".join(parts)

    def _too_few_figures(self, text: str, expected) -> Verdict | None:
        """A bare number with fewer significant figures than the exercise asks for (as
        WeBWorK and PrairieLearn say it), unless it is exactly right (``2.5`` for 5/2)."""
        if not self.sigfigs or getattr(expected, "free_symbols", True):
            return None
        given = significant_figures(text)
        if given is None or given >= self.sigfigs:
            return None
        try:
            value = complex(sp.N(self.parser.parse(text), 15))
            target = complex(sp.N(expected, 15))
        except (ParseError, TypeError, ValueError):
            return None
        if abs(value - target) <= RTOL * max(abs(target), 1e-12):
            return None
        return Verdict(
            False,
            0.0,
            f"Give your answer to {self.sigfigs} significant figures: {text.strip()} has {given}.",
            "sigfigs",
        )

    def _diagnose(self, a, e, answer, rules, *, equation: bool = False) -> Verdict:
        # an equation's residual a = lhs − rhs matches up to a factor, as a correct one does
        same = self._proportional if equation else self._equal
        for rule in rules:  # the instructor's anticipated mistakes come first
            target = rule.answer
            if equation and isinstance(target, sp.Eq):
                target = target.lhs - target.rhs
            if same(a, target):
                return _rule_verdict(rule, answer)
        finding = self._find(a, e, equation=equation)
        if finding is not None:
            return Verdict(False, finding.score, finding.sentence, finding.diagnosis, answer)
        return Verdict(False, 0.0, "Not right yet.", "wrong", answer)

    def _find(self, a, e, *, equation: bool = False) -> Finding | None:
        """The first diagnosis that fits a wrong answer ``a`` for ``e`` (in the order of
        the table in docs/authoring.md §7), or None."""
        same = self._proportional if equation else self._equal
        index = self._index_slip(a, e, same)
        if index is not None:
            wrong, right = (self._tex(s) for s in index)
            return Finding(
                "index",
                0.0,
                f"Check the indices: you wrote ${wrong}$ where ${right}$ belongs.",
                f"has ${wrong}$ where ${right}$ belongs",
            )
        extra = set(a.free_symbols) - set(e.free_symbols)
        if extra:
            names = self._names(extra)
            return Finding(
                "symbols",
                0.0,
                f"Your answer depends on {names}, the expected one does not.",
                f"depends on {names}, the expected one does not",
            )
        missing = set(e.free_symbols) - set(a.free_symbols)
        va, ve = self._values(a), self._values(e)
        if va is None or ve is None:
            return Finding(
                "undefined",
                0.0,
                "Your answer cannot be evaluated in the allowed "
                "ranges (division by zero or an undefined value).",
                "cannot be evaluated in the allowed ranges",
            )
        c = self._ratio(va, ve)
        if c is not None and not equation:
            if abs(c + 1) < 1e-9:
                return Finding(
                    "sign",
                    0.0,
                    "Check the sign: your answer is the negative of the expected one.",
                    "has the wrong sign",
                )
            if abs(c - 1) < ROUNDED and not a.free_symbols and self.rounding_declared:
                return Finding(
                    "rounded",
                    0.0,
                    f"Close, but not accurate enough: this exercise accepts "
                    f"{self._tolerance_text()}; give more digits.",
                    "is close, but not accurate enough",
                )
            if abs(c - 1) < ROUNDED and not a.free_symbols:
                return Finding(
                    "rounded",
                    0.0,
                    "Close, but rounded: give the exact value "
                    "(with pi, sqrt(…) or fractions, not decimals).",
                    "is close, but rounded: give the exact value",
                )
            if abs(c - 1) < ROUNDED:  # 3.1416 sqrt(l/g) for pi sqrt(l/g)
                return Finding(
                    "rounded",
                    0.0,
                    "Close, but not exact: a number in your answer is rounded "
                    "(write pi, sqrt(…) or fractions, not decimals).",
                    "is close, but a number in it is rounded",
                )
            if abs(c.imag) < 1e-12 and 1e-6 < abs(c.real) < 1e6:
                ratio = sp.nsimplify(round(c.real, 9), rational=True)
                if abs(ratio.p) <= MAX_FACTOR and ratio.q <= MAX_FACTOR:  # ½, 2, 3/2, −4 …
                    factor = sp.latex(ratio)
                elif a.free_symbols:  # a factor, but no slip of a ½: say its size
                    factor = f"{c.real:.3g}"
                else:  # a wrong number: its ratio to the answer is no diagnosis (and a clue)
                    factor = None
                if factor is not None:
                    return Finding(
                        "factor",
                        0.0,
                        f"Off by a constant factor: your answer is ${factor}$ times the "
                        "expected one.",
                        f"is ${factor}$ times the expected one",
                    )
        term = self._term_slip(a, e, va, ve, same, equation=equation)
        if term is not None:
            return term
        if missing:
            names = self._names(missing)
            return Finding(
                "symbols",
                0.0,
                f"The expected answer depends on {names}; yours does not.",
                f"does not depend on {names}, the expected one does",
            )
        return None

    def _term_slip(self, a, e, va, ve, same, *, equation: bool) -> Finding | None:
        """One term ``t`` of the expected sum is wrong: ``a = e + r·t``. For an
        expression ``r`` is read off the values (r = −1: missing, +1: there twice, −2: the
        wrong sign, else the factor 1 + r on it); an equation, whose scale is free, is
        tried for the first three only."""
        terms = sp.Add.make_args(sp.expand(e))
        if not 1 < len(terms) <= MAX_TERMS:
            return None
        diff = [x - y for x, y in zip(va, ve, strict=True)]
        for t in terms:
            if equation:
                r = next((r for r in (-1, 1, -2) if same(a, e + r * t)), None)
            else:
                vt = self._values(t)
                ratio = self._ratio(diff, vt) if vt is not None else None
                r = None
                if ratio is not None and abs(ratio.imag) < 1e-9:
                    k = sp.nsimplify(round(1 + ratio.real, 9), rational=True)
                    # a factor a student writes (½, 2, 3/2), not a numeric accident
                    if (
                        isinstance(k, sp.Rational)
                        and k != 1
                        and k.q <= 12
                        and abs(k.p) <= 24
                        and self._equal(a, e + (k - 1) * t)
                    ):
                        r = k - 1
            if r is None:
                continue
            # in an equation a term may sit on either side: name it without its sign
            shown = -t if equation and t.could_extract_minus_sign() else t
            name = f"${self._tex(shown)}$"
            if r == -1:
                return Finding(
                    "missing-term",
                    0.5,
                    f"Almost: the term {name} is missing.",
                    f"lacks the term {name}",
                )
            if r == 1:
                return Finding(
                    "extra-term",
                    0.5,
                    f"Almost: the term {name} is there twice.",
                    f"has the term {name} twice",
                )
            if r == -2:
                return Finding(
                    "term-sign",
                    0.5,
                    f"Almost: the term {name} has the wrong sign.",
                    f"has the term {name} with the wrong sign",
                )
            factor = sp.latex(r + 1)
            return Finding(
                "term-factor",
                0.5,
                f"Almost: the term {name} has the wrong factor: yours is ${factor}$ times it.",
                f"has the term {name} with the wrong factor (${factor}$ times it)",
            )
        return None

    def _index_slip(self, a, e, same) -> tuple[sp.Symbol, sp.Symbol] | None:
        """``(wrong, right)`` when the answer is right with one symbol replaced by a
        sibling that differs only in its index (``q1`` for ``q2``, ``lc1`` for ``lc2``,
        ``q1_dot`` for ``q2_dot``): everywhere, or in one term of the answer."""
        # one sample point first (and its twin, for an equation's state-free factor):
        # most candidates fail there, and the full comparison is 12 or 24 evaluations
        probe = [self.points[0], self.twins[0]] if same == self._proportional else self.points[:1]
        ve = self._values(e, probe)
        if ve is None:
            return None
        for n, (candidate, slip) in enumerate(self._index_candidates(a)):
            if n >= MAX_INDEX_TRIES:
                break
            vc = self._values(candidate, probe)
            if vc is None:
                continue
            if same == self._proportional:
                if abs(ve[0]) < 1e-12 or abs(ve[-1]) < 1e-12:
                    continue
                k1, k2 = vc[0] / ve[0], vc[-1] / ve[-1]
                if abs(k1) < 1e-12 or abs(k1 - k2) > 1e-7 * max(abs(k1), abs(k2)):
                    continue
            elif not self._close(vc, ve):
                continue
            if same(candidate, e):
                return slip
        return None

    def _index_candidates(self, a) -> Iterator[tuple[sp.Basic, tuple[sp.Symbol, sp.Symbol]]]:
        siblings = _siblings(self.symbols.values())
        used = sorted((s for s in a.free_symbols if siblings.get(s)), key=str)
        for s in used:  # the slip everywhere: m2 lc1^2 + I2 for m2 lc2^2 + I2
            for other in siblings[s]:
                yield a.xreplace({s: other}), (s, other)
        # in one term only: lc1 in link 2's term of d11. The terms as written, not expanded:
        # the answer is the student's, and (m + g + l)^100 would expand for minutes
        terms = sp.Add.make_args(a)
        if 1 < len(terms) <= MAX_TERMS:
            for t in terms:
                for s in sorted((s for s in t.free_symbols if siblings.get(s)), key=str):
                    for other in siblings[s]:
                        yield a - t + t.xreplace({s: other}), (s, other)

    def _tex(self, e) -> str:
        return sp.latex(e, symbol_names=self.latex_names)

    def _names(self, symbols) -> str:
        """Symbols as inline math for the feedback ("$m_{2}$, $\\dot{q}_{1}$")."""
        ordered = sorted(symbols, key=str)
        return ", ".join(f"${sp.latex(s, symbol_names=self.latex_names)}$" for s in ordered)


def _rule_verdict(rule: FeedbackRule, answer) -> Verdict:
    """The verdict of a matching feedback rule or ``accept:`` entry: correct when its
    score is 1 (a right answer in another convention), partly right or wrong below."""
    correct = rule.score >= 1.0
    return Verdict(correct, 1.0 if correct else rule.score, rule.message, rule.diagnosis, answer)


_NUMBER = re.compile(r"\s*[-+]?(\d*)(?:\.(\d*))?(?:[eE][-+]?\d+)?\s*")


def significant_figures(text: str) -> int | None:
    """The significant figures of a bare decimal number as typed, or None for anything
    else: ``2.40`` → 3, ``0.0024`` → 2, ``2.4e3`` → 2, ``240`` → 2 (trailing zeros of an
    integer are not significant, as WeBWorK counts them).

    >>> [significant_figures(t) for t in ("2.397", "2.40", "0.0024", "240", "pi", "-3e2")]
    [4, 3, 2, 2, None, 1]
    """
    m = _NUMBER.fullmatch(text)
    if not m or not (m.group(1) or m.group(2)):
        return None
    mantissa = (m.group(1) or "") + (m.group(2) or "")
    digits = mantissa.lstrip("0")
    if m.group(2) is None:  # an integer: its trailing zeros only place the point
        digits = digits.rstrip("0")
    return max(len(digits), 1)


def _siblings(symbols) -> dict[sp.Symbol, list[sp.Symbol]]:
    """Symbols whose names differ only in their digits: ``q1`` → [``q2``], ``lc1`` →
    [``lc2``] (``q1_dot`` and ``q2_dot`` too; ``l1`` and ``lc1`` are not siblings)."""
    groups: dict[str, list[sp.Symbol]] = {}
    for s in symbols:
        if re.search(r"\d", s.name):
            groups.setdefault(re.sub(r"\d+", "#", s.name), []).append(s)
    return {s: [o for o in g if o != s] for g in groups.values() for s in g}


def _kind(x) -> str:
    if isinstance(x, sp.Eq):
        return "equation"
    if isinstance(x, sp.MatrixBase):
        return "matrix"
    return "expression"


def _article(kind: str) -> str:
    return {"equation": "an equation", "matrix": "a vector or matrix"}.get(kind, "an expression")
