"""One answer check as plain data in, plain data out — what a sandboxed worker runs.

A :class:`GradeJob` holds everything a check needs and nothing else (the answer text, the
expected result as sympy objects, the sampling ranges and the instructor's feedback
rules); it pickles, so it can cross into a worker process. :func:`grade` parses the
answer with the safe parser, compares it with :class:`~.checker.Checker` and returns the
reply of ``POST /api/exercises/{id}/check``:

    {status: "correct" | "incorrect" | "invalid", score, feedback, interpreted_latex,
     diagnosis}

:func:`interpret` only parses (the "we read your answer as …" line); :func:`grade_authoring`
checks an :class:`AuthoringJob`, whose expected answer is untrusted text too
(``POST /api/answers/check``).

>>> import sympy as sp
>>> m, v = sp.symbols("m v")
>>> job = GradeJob("m v^2", m * v**2 / 2, {"m": (0.5, 2.0), "v": (-3.0, 3.0)})
>>> reply = grade(job)
>>> reply["status"], reply["score"], reply["interpreted_latex"]
('incorrect', 0.0, 'm v^{2}')
>>> grade(GradeJob("m v^", m * v**2 / 2, {"m": (0.5, 2.0), "v": (-3.0, 3.0)}))["status"]
'invalid'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from .checker import Checker, FeedbackRule
from .parser import ParseError, Parser

__all__ = [
    "AuthoringJob",
    "GradeJob",
    "grade",
    "grade_authoring",
    "interpret",
    "latex_name",
    "latex_of_answer",
]


@dataclass(frozen=True)
class GradeJob:
    """A check to run: ``answer`` (untrusted text) against ``expected`` (sympy).

    ``ranges`` maps every allowed symbol name to its sampling range; ``latex_names`` maps
    a symbol name to how it is typeset (``lc1`` → ``\\ell_{c1}``) for the "we read your
    answer as …" line.
    """

    answer: str
    expected: Any
    ranges: Mapping[str, tuple[float, float]]
    rules: tuple[FeedbackRule, ...] = ()
    format: str = "text"
    latex_names: Mapping[str, str] = field(default_factory=dict)
    seed: int = 0
    state: tuple[str, ...] = ()
    """Names of q, q̇, q̈ and the inputs: equations may differ by a factor free of them."""


def latex_of_answer(value: Any, latex_names: Mapping[str, str]) -> str:
    """LaTeX of a parsed answer, with the system's symbol names (``\\dot{q}_{1}``)."""
    names = {sp.Symbol(k): v for k, v in latex_names.items()}
    if isinstance(value, sp.Eq):
        return (
            f"{sp.latex(value.lhs, symbol_names=names)} = {sp.latex(value.rhs, symbol_names=names)}"
        )
    return sp.latex(value, symbol_names=names)


def grade(job: GradeJob) -> dict[str, Any]:
    """Parse and check ``job.answer``; the reply of the check endpoint (see module doc)."""
    checker = Checker(job.ranges, seed=job.seed, state=job.state, latex_names=job.latex_names)
    try:
        parsed = checker.parser.parse(job.answer)
    except ParseError as exc:
        return {
            "status": "invalid",
            "score": 0.0,
            "feedback": f"I could not read your answer: {exc}",
            "interpreted_latex": None,
            "diagnosis": "parse",
        }
    verdict = checker.compare(parsed, job.expected, rules=job.rules)
    return {
        "status": "correct" if verdict.correct else "incorrect",
        "score": float(verdict.score),
        "feedback": verdict.message,
        "interpreted_latex": latex_of_answer(parsed, job.latex_names),
        "diagnosis": verdict.diagnosis,
    }


def interpret(job: GradeJob) -> dict[str, Any]:
    r"""Only parse ``job.answer``: ``{ok, latex}``, or ``{ok: false, error, column}``.

    >>> import sympy as sp
    >>> job = GradeJob("m v^2/2", sp.Integer(0), {"m": (1.0, 2.0), "v": (-1.0, 1.0)})
    >>> interpret(job)
    {'ok': True, 'latex': '\\frac{m v^{2}}{2}'}
    >>> interpret(GradeJob("m v^", sp.Integer(0), {"m": (1.0, 2.0), "v": (-1.0, 1.0)}))["column"]
    5
    """
    parser = Parser({name: sp.Symbol(name) for name in job.ranges})
    try:
        parsed = parser.parse(job.answer)
    except ParseError as exc:
        return {"ok": False, "error": str(exc), "column": exc.column}
    return {"ok": True, "latex": latex_of_answer(parsed, job.latex_names)}


@dataclass(frozen=True)
class AuthoringJob:
    """A check where the expected answer is text as well (an author trying an exercise).

    Both ``expected`` and ``answer`` are untrusted: they are parsed by the same safe parser,
    over the symbols of ``ranges`` only.
    """

    expected: str
    answer: str
    ranges: Mapping[str, tuple[float, float]]
    format: str = "text"
    seed: int = 0


def latex_name(name: str) -> str:
    r"""How a bare symbol name is typeset: ``theta_dot`` → ``\dot{\theta}``.

    sympy would print ``theta_dot`` as ``\theta_{dot}``; the dots are what a textbook writes.

    >>> print(latex_name("q1_ddot"), latex_name("l_c1"), latex_name("theta_dot"))
    \ddot{q}_{1} l_{c1} \dot{\theta}
    """
    for suffix, accent in (("_ddot", r"\ddot"), ("_dot", r"\dot")):
        if name.endswith(suffix) and len(name) > len(suffix):
            base = sp.latex(sp.Symbol(name[: -len(suffix)]))
            head, sep, sub = base.partition("_")
            return f"{accent}{{{head}}}{sep}{sub}"
    return sp.latex(sp.Symbol(name))


def grade_authoring(job: AuthoringJob) -> dict[str, Any]:
    """Parse ``job.expected`` and grade ``job.answer`` against it (same reply as :func:`grade`).

    An expected answer that does not parse is the author's mistake: the reply says so
    (``diagnosis: "expected"``) instead of blaming the answer.

    >>> ranges = {"m": (0.5, 2.0), "g": (9.0, 10.0), "h": (0.0, 5.0)}
    >>> grade_authoring(AuthoringJob("m g h", "g h m", ranges))["status"]
    'correct'
    >>> print(grade_authoring(AuthoringJob("m g )", "m", ranges))["feedback"])
    The expected answer could not be read: unexpected ')' at column 5
    """
    parser = Parser({name: sp.Symbol(name) for name in job.ranges})
    try:
        expected = parser.parse(job.expected)
    except ParseError as exc:
        return {
            "status": "invalid",
            "score": 0.0,
            "feedback": f"The expected answer could not be read: {exc}",
            "interpreted_latex": None,
            "diagnosis": "expected",
        }
    names = {name: latex_name(name) for name in job.ranges}
    return grade(GradeJob(job.answer, expected, job.ranges, (), job.format, names, job.seed))
