"""An exercise of a lesson: the ``{exercise}`` block read into an :class:`Exercise`.

The expected answer is parsed (or resolved from the derivation), its type checked, its
symbols and their sampling ranges fixed, the author's feedback rules and test answers
read; the further options (``accept:``, rounding, ``motion:``, ``variants:``) are
:mod:`~lagrangelab.content.exercise_options`. :meth:`Exercise.job` is what the sandboxed
checker runs; :meth:`Exercise.run_tests` runs the author's test answers through it (for
an exercise with variants, at the default values and at every corner of the ranges).
:meth:`Exercise.at` is the exercise one student sees: their variant's numbers substituted.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import sympy as sp

from ..exercises.checker import Checker, FeedbackRule
from ..exercises.grading import GradeJob, asked_quantities, grade
from ..systems.yaml_loader import ContentError, relative
from . import variants as var
from .exercise_options import (
    accepted_answers,
    convention_rules,
    motion_of,
    placeholder_problems,
    rounding_of,
    variants_of,
)
from .expressions import Expressions, kind_of
from .markdown import render_markdown
from .source import clean, line_of

__all__ = ["ANSWER_TYPES", "EXERCISE_KEYS", "OUTCOMES", "Exercise", "TestAnswer", "build_exercise"]

ANSWER_TYPES = ("expression", "equation", "vector", "matrix")
OUTCOMES = ("correct", "incorrect", "invalid")
EXERCISE_KEYS = {"id", "prompt", "type", "answer", "symbols", "hints", "solution", "feedback"}
EXERCISE_KEYS |= {"tests", "accept", "tolerance", "atol", "sigfigs", "motion", "variants"}


@dataclass(frozen=True)
class TestAnswer:
    """A test answer and the outcome the author declares for it (like STACK's tests)."""

    answer: str
    outcome: str
    line: int
    score: float | None = None
    diagnosis: str | None = None


@dataclass(frozen=True)
class Exercise:
    """One exercise, with its expected answer resolved (typed, or from the derivation)."""

    id: str
    lesson: str
    prompt: str  # HTML
    answer_type: str
    expected: Any  # sympy Expr, Eq or ImmutableMatrix over plain symbols
    expected_text: str
    ranges: Mapping[str, tuple[float, float]]
    latex_names: Mapping[str, str]
    hints: tuple[str, ...] = ()  # HTML
    solution: str = ""  # HTML
    rules: tuple[FeedbackRule, ...] = ()  # messages: plain text with $…$ math, like feedback
    state: tuple[str, ...] = ()  # q, q̇, q̈, u: an equation may be rescaled by anything else
    quantities: tuple[str, ...] = ()  # what the prompt asks for by name: "F = …" answers
    tests: tuple[TestAnswer, ...] = ()
    path: str = ""
    line: int = 0
    tolerance: float | None = None  # relative, for numeric answers (``tolerance:``)
    atol: float | None = None  # absolute, for numeric answers (``atol:``)
    sigfigs: int | None = None  # significant figures a numeric answer agrees to
    motion: Any = None  # False: no "see your answer move"; or {q0, qd0, duration} of it
    # ``variants:``: each name → the values it may take; ``defaults``: the lesson's own
    # values of those names (where the author's numbers usually are)
    variants: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    defaults: Mapping[str, float] = field(default_factory=dict)
    variant: Mapping[str, float] = field(default_factory=dict)  # the values of :meth:`at`

    def at(self, values: Mapping[str, float]) -> Exercise:
        """The exercise of one variant: ``values`` substituted into the expected answer,
        the accepted answers and the feedback rules (the engine's answer at those numbers,
        right by construction), shown in the ``{{name}}`` of the prompt, hints, solution
        and messages; those names are no longer symbols a student may use. An exercise
        without ``variants:`` is itself."""
        if not self.variants:
            return self
        numbers = {sp.Symbol(n): sp.Rational(var.number_text(v)) for n, v in values.items()}

        def sub(e: Any) -> Any:
            return e.xreplace(numbers) if isinstance(e, sp.Basic) else e

        return replace(
            self,
            prompt=var.fill(self.prompt, values),
            expected=sub(self.expected),
            ranges={n: r for n, r in self.ranges.items() if n not in values},
            latex_names={n: t for n, t in self.latex_names.items() if n not in values},
            hints=tuple(var.fill(h, values) for h in self.hints),
            solution=var.fill(self.solution, values),
            rules=tuple(
                replace(r, answer=sub(r.answer), message=var.fill(r.message, values))
                for r in self.rules
            ),
            state=tuple(n for n in self.state if n not in values),
            variants={},
            variant=dict(values),
        )

    def job(self, answer: str, fmt: str = "text") -> GradeJob:
        """The :class:`GradeJob` that checks ``answer`` (run it in a sandboxed worker)."""
        return GradeJob(
            answer,
            self.expected,
            self.ranges,
            self.rules,
            fmt,
            self.latex_names,
            seed=0,
            state=self.state,
            quantities=self.quantities,
            tolerance=self.tolerance,
            atol=self.atol,
            sigfigs=self.sigfigs,
            given={n: var.number_text(v) for n, v in self.variant.items()},
        )

    def run_tests(self, root: Path | str | None = None) -> list[str]:
        """Run the declared test answers; the list of failures as ``file:line: message``
        (the file relative to the course folder ``root``, if given)."""
        name = relative(self.path, root) if root is not None else Path(self.path).name
        if self.variants:
            return self._run_variants(name)
        failures = []
        for t in self.tests:
            problems = self._test_problems(self, t, t.answer)
            if problems:
                failures.append(
                    f"{name}:{t.line}: exercise {self.id!r}: test answer "
                    f"{t.answer!r} (declared {t.outcome}) " + "; ".join(problems)
                )
        return failures

    @staticmethod
    def _test_problems(ex: Exercise, t: TestAnswer, answer: str) -> list[str]:
        reply = grade(ex.job(answer))
        problems = []
        if reply["status"] != t.outcome:
            problems.append(f"gives {reply['status']} ({reply['feedback']})")
        if t.score is not None and abs(reply["score"] - t.score) > 1e-6:
            problems.append(f"scores {reply['score']}, not {t.score}")
        if t.diagnosis is not None and reply["diagnosis"] != t.diagnosis:
            problems.append(f"is diagnosed {reply['diagnosis']!r}, not {t.diagnosis!r}")
        return problems

    def _run_variants(self, name: str) -> list[str]:
        """The answer, every ``accept:`` entry, every feedback rule and every test answer
        at the lesson's values and at each corner of the variant ranges (at most
        :data:`~.variants.MAX_CORNERS`), as STACK runs its question tests on each deployed
        variant: the answer and accepted answers must be defined there, a feedback rule
        must not coincide with the answer (a student making that mistake would be told
        "Correct"), and each test answer (its ``{{name}}`` filled in) must give its
        declared outcome. One message per problem, naming the first variant it shows at."""
        points = [("the lesson's values", dict(self.defaults))]
        points += [("the corner", c) for c in var.corners(self.variants)]
        # (line, what is checked) → (the first problem and where, how many variants)
        found: dict[tuple[int, str], tuple[str, int]] = {}

        def note(line: int, key: str, problem: str) -> None:
            first, n = found.get((line, key), (problem, 0))
            found[(line, key)] = (first, n + 1)

        for label, values in points:
            where = f" at {label} " + ", ".join(
                f"{n} = {var.number_text(v)}" for n, v in values.items()
            )
            ex = self.at(values)
            checker = Checker(ex.ranges, state=ex.state)
            if not checker.compare(ex.expected, ex.expected).correct:
                note(
                    self.line,
                    "answer",
                    "the answer cannot be evaluated (undefined or infinite)" + where,
                )
            elif isinstance(ex.expected, sp.Expr) and not ex.expected.free_symbols:
                value = complex(sp.N(ex.expected, 15))
                if abs(value.imag) > 1e-12 * max(1.0, abs(value)):
                    note(
                        self.line,
                        "answer",
                        f"the answer is not a real number ({value:.6g})" + where,
                    )
            for k, (rule, written) in enumerate(zip(ex.rules, self.rules, strict=True)):
                text = str(written.answer)  # as written, before the numbers went in
                if rule.score >= 1 and rule.diagnosis != "accepted":
                    continue  # a rule that scores 1 is a right answer too
                if rule.diagnosis == "accepted":
                    if not checker.compare(rule.answer, rule.answer).correct:
                        note(
                            self.line,
                            f"rule {k}",
                            f"the accept: entry {text} cannot be evaluated" + where,
                        )
                elif checker.compare(rule.answer, ex.expected).correct:
                    note(
                        self.line,
                        f"rule {k}",
                        f"the feedback rule {text} equals the answer (a student making this "
                        "mistake would be told Correct)" + where,
                    )
            for k, t in enumerate(self.tests):
                problems = self._test_problems(ex, t, var.fill(t.answer, values))
                if problems:
                    note(
                        t.line,
                        f"test {k}",
                        f"test answer {t.answer!r} (declared {t.outcome}) "
                        + "; ".join(problems)
                        + where,
                    )
        out = []
        for (line, _), (first, n) in found.items():
            more = f" (and {n - 1} more of the {len(points)} checked)" if n > 1 else ""
            out.append(f"{name}:{line}: exercise {self.id!r}: {first}{more}")
        return out

    def public(self) -> dict[str, Any]:
        """What the page gets (no expected answer, no rules)."""
        return {
            "id": self.id,
            "prompt": self.prompt,
            "answer_type": self.answer_type,
            "symbols": [{"name": n, "latex": self.latex_names.get(n, n)} for n in self.ranges],
            "hints": list(self.hints),
            "solution": self.solution,
            "variant": dict(self.variant),
        }


def _str_list(path: Path, d: dict, key: str) -> list[str]:
    value = d.get(key, [])
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ContentError(path, line_of(d, key), f"'{key}' is a list of texts")
    return value


def build_exercise(
    x: Expressions, slug: str, data: dict, first: int, params: Mapping[str, float] | None = None
) -> Exercise:
    """The exercise of the block ``data`` (starting on line ``first``); ``params`` are the
    lesson's parameter values (the defaults of a variant's names)."""
    path = x.path
    unknown = [k for k in data if not k.startswith("__") and k not in EXERCISE_KEYS]
    if unknown:
        known = ", ".join(sorted(EXERCISE_KEYS))
        raise ContentError(
            path, line_of(data, unknown[0]), f"unknown key {unknown[0]!r}; known: {known}"
        )
    eid = data["id"]
    for key in ("prompt", "answer"):
        if key not in data:
            raise ContentError(path, first, f"exercise {eid!r} needs '{key}'")
    # the allowed symbols: all of the system's, a subset, or extra ones with ranges
    ranges = dict(x.ranges)
    symbols = data.get("symbols")
    if symbols is not None:
        line = line_of(data, "symbols")
        if isinstance(symbols, list):
            if not all(isinstance(s, str) and s in x.ranges for s in symbols):
                bad = next(s for s in symbols if not (isinstance(s, str) and s in x.ranges))
                raise ContentError(path, line, f"symbol {bad!r} is not a symbol of the system")
            ranges = {s: x.ranges[s] for s in symbols}
        elif isinstance(symbols, dict):
            ranges = {}
            for name, r in clean(symbols).items():
                if r is None and name in x.ranges:
                    ranges[name] = x.ranges[name]
                elif (
                    isinstance(r, list)
                    and len(r) == 2
                    and all(isinstance(v, int | float) for v in r)
                    and r[0] < r[1]
                    and re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name)
                ):
                    ranges[name] = (float(r[0]), float(r[1]))
                else:
                    raise ContentError(
                        path,
                        line_of(symbols, name, line),
                        f"symbols.{name}: give a range [low, high]",
                    )
        else:
            raise ContentError(
                path, line, "'symbols' is a list of names or a mapping name: [lo, hi]"
            )
    expected = x.parse(data["answer"], line_of(data, "answer"), names=ranges)
    kind = data.get("type") or kind_of(expected)
    if kind not in ANSWER_TYPES:
        raise ContentError(
            path, line_of(data, "type"), f"type {kind!r}; known: {', '.join(ANSWER_TYPES)}"
        )
    if (kind in ("vector", "matrix")) != isinstance(expected, sp.MatrixBase) or (
        kind == "equation"
    ) != isinstance(expected, sp.Eq):
        raise ContentError(
            path,
            line_of(data, "answer"),
            f"exercise {eid!r}: type {kind} but the answer is {kind_of(expected)}",
        )
    free = {s.name for s in expected.free_symbols}
    missing = sorted(free - set(ranges))
    if missing:
        raise ContentError(
            path, line_of(data, "answer"), f"the answer uses {', '.join(missing)}, not in 'symbols'"
        )
    rules = []
    for rule in data.get("feedback", []) or []:
        if not isinstance(rule, dict) or "answer" not in rule or "message" not in rule:
            raise ContentError(
                path, line_of(data, "feedback"), "a feedback rule has 'answer' and 'message'"
            )
        score = rule.get("score", 0.0)
        if not isinstance(score, int | float) or not 0 <= score <= 1:
            raise ContentError(path, line_of(rule, "score"), "'score' is a number in [0, 1]")
        rules.append(
            FeedbackRule(
                x.parse(rule["answer"], line_of(rule, "answer"), names=ranges),
                str(rule["message"]).strip(),
                float(score),
            )
        )
    rules[:0] = accepted_answers(x, data, ranges, kind)  # further right answers come first
    rules.extend(convention_rules(x, str(data["answer"]), ranges))
    space, defaults = variants_of(x, data, ranges, params or {})
    placeholder_problems(path, data, space)
    at_defaults = expected.xreplace(
        {sp.Symbol(n): sp.Rational(var.number_text(v)) for n, v in defaults.items()}
    )
    rounding = rounding_of(path, data, at_defaults)
    # the motion of an answer runs the lesson's model, not a variant's numbers
    motion_settings = False if space else motion_of(path, data, len(x.der.q))
    tests = []
    for t in data.get("tests", []) or []:
        if not isinstance(t, dict) or "answer" not in t or t.get("outcome") not in OUTCOMES:
            raise ContentError(
                path,
                line_of(t, None, line_of(data, "tests")),
                "a test is {answer: …, outcome: correct | incorrect | invalid}",
            )
        tests.append(
            TestAnswer(
                str(t["answer"]), t["outcome"], line_of(t), t.get("score"), t.get("diagnosis")
            )
        )
    if not tests:
        raise ContentError(path, first, f"exercise {eid!r} has no test answers ('tests:')")
    return Exercise(
        id=eid,
        lesson=slug,
        prompt=render_markdown(str(data["prompt"])),
        answer_type=kind,
        expected=expected,
        expected_text=str(data["answer"]),
        ranges=ranges,
        latex_names={n: x.latex.get(n, n) for n in ranges},
        hints=tuple(render_markdown(h) for h in _str_list(path, data, "hints")),
        solution=render_markdown(str(data.get("solution", ""))),
        rules=tuple(rules),
        state=tuple(n for n in x.state if n in ranges),
        quantities=asked_quantities(
            str(data["prompt"]),
            {n: sp.Symbol(n) for n in {**x.ranges, **ranges}},
            expected,
            allowed=ranges,
            inputs=x.inputs,
            rates=x.rates,
        ),
        tests=tuple(tests),
        path=str(path),
        line=first,
        motion=motion_settings,
        variants=space,
        defaults=defaults,
        **rounding,
    )
