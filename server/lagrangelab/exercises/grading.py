"""One answer check as plain data in, plain data out — what a sandboxed worker runs.

A :class:`GradeJob` holds everything a check needs and nothing else (the answer text, the
expected result as sympy objects, the sampling ranges and the instructor's feedback
rules); it pickles, so it can cross into a worker process. :func:`grade` parses the
answer with the safe parser, compares it with :class:`~.checker.Checker` and returns the
reply of ``POST /api/exercises/{id}/check``:

    {status: "correct" | "incorrect" | "invalid", score, feedback, interpreted_latex,
     diagnosis}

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
from .parser import ParseError

__all__ = ["GradeJob", "grade", "latex_of_answer"]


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
    checker = Checker(job.ranges, seed=job.seed)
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
