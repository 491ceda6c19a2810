"""One answer check as plain data in, plain data out — what a sandboxed worker runs.

A :class:`GradeJob` holds everything a check needs and nothing else (the answer text, the
expected result as sympy objects, the sampling ranges and the instructor's feedback
rules); it pickles, so it can cross into a worker process. :func:`grade` parses the
answer with the safe parser, compares it with :class:`~.checker.Checker` and returns the
reply of ``POST /api/exercises/{id}/check``:

    {status: "correct" | "incorrect" | "invalid", score, feedback, interpreted_latex,
     diagnosis, error_span}

``error_span`` is ``{start, end}`` when the answer could not be read: the offending part of
the text as typed (``answer[start:end]``, offsets in characters), or None.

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

import re
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from ..mathtext.errors import ParseError
from ..mathtext.parser import Parser
from .checker import Checker, FeedbackRule

__all__ = [
    "AuthoringJob",
    "GradeJob",
    "asked_quantities",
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
    quantities: tuple[str, ...] = ()
    """Names of what the exercise asks for (``F``, ``theta_ddot``): ``F = …`` answers
    ``…`` (see :func:`asked_quantities`)."""
    tolerance: float | None = None
    """A relative tolerance that accepts rounded numbers, if the exercise declares one."""
    atol: float | None = None
    """An absolute tolerance for numeric answers (``atol:``), if declared."""
    sigfigs: int | None = None
    """Significant figures a numeric answer must agree to (``sigfigs:``), if declared."""
    given: Mapping[str, str] = field(default_factory=dict)
    """Names the student's variant fixes, with their numbers as shown (``{"R": "0.45"}``):
    typed as a name, the answer is told to use the number."""


def _unreadable(exc: ParseError, given: Mapping[str, str]) -> str:
    """What to say of an answer that does not parse; a name of the student's variant is
    told its number.

    >>> _unreadable(ParseError("unknown name 'R'", 5), {"R": "0.45"})
    'R is a number of your exercise, R = 0.45: write the number instead of the name.'
    """
    m = re.fullmatch(r"unknown name '([A-Za-z][A-Za-z0-9_]*)'", exc.message)
    if m and m.group(1) in given:
        name = m.group(1)
        return (
            f"{name} is a number of your exercise, {name} = {given[name]}: write the "
            "number instead of the name."
        )
    return str(exc)


def latex_of_answer(value: Any, latex_names: Mapping[str, str]) -> str:
    """LaTeX of a parsed answer, with the system's symbol names (``\\dot{q}_{1}``)."""
    names = {sp.Symbol(k): v for k, v in latex_names.items()}
    if isinstance(value, sp.Eq):
        return (
            f"{sp.latex(value.lhs, symbol_names=names)} = {sp.latex(value.rhs, symbol_names=names)}"
        )
    return sp.latex(value, symbol_names=names)


_ASKING = re.compile(r"(?i)\b(?:which|what|write|find|compute|give|express)\b[^$.?!:;]{0,40}$")
r"""The words before a ``$…$`` that ask for it: "Which force $F$", "write the acceleration
$\ddot h$" — but not "In $\tau_1$ the term …" or "dual to $\dot\theta$"."""


def asked_quantities(
    prompt: str,
    symbols: Mapping[str, sp.Symbol],
    expected: Any,
    *,
    allowed: Collection[str],
    inputs: Collection[str] = (),
    rates: Collection[str] = (),
) -> tuple[str, ...]:
    r"""The quantities a prompt asks for by name, so that ``F = m (h_ddot + g)`` answers
    "Which force $F$ …?" with the expected ``m (h_ddot + g)``.

    A ``$…$`` fragment of the prompt names an asked quantity when all of these hold — each
    rules out a symbol the prompt only mentions, which a student must not be able to use
    as a label for anything (``tau1 = m1 lc1 + m2 l1`` for "In $\tau_1$ the term …"):

    * it is one symbol (read by the safe parser over ``symbols``, all of the system's);
    * the expected answer does not depend on it;
    * it is an input (a force or torque: "which push $f$ …"), or a rate or acceleration
      (``rates``) that the answer may not use (not ``allowed``): "write $\ddot\theta$ in
      terms of …" — never a coordinate or a parameter ("the $x$ component");
    * the words just before it ask for it (:data:`_ASKING`: which, what, write, find,
      compute, give, express, at most 40 characters before it in the same sentence).

    Only an expression can be asked for this way (an equation already is one).

    >>> F, m, g, h, hdd = sp.symbols("F m g h h_ddot")
    >>> names = {"F": F, "m": m, "g": g, "h": h, "h_ddot": hdd}
    >>> prompt = r"Which force $F$ lifts the mass at $h$ with $\ddot h$?"
    >>> asked_quantities(prompt, names, m * (hdd + g), allowed={"m", "g", "h_ddot"}, inputs={"F"})
    ('F',)
    >>> asked_quantities("In $F$ the term …", names, m * (hdd + g), allowed={"m"}, inputs={"F"})
    ()
    """
    if isinstance(expected, sp.Eq | sp.MatrixBase):
        return ()
    parser = Parser(symbols)
    found: list[str] = []
    for m in re.finditer(r"\$([^$]{1,80})\$", prompt):
        if not _ASKING.search(prompt, 0, m.start()):
            continue
        try:
            value = parser.parse(m.group(1))
        except ParseError:
            continue  # prose math such as $\partial L/\partial\theta$: not a name
        if not isinstance(value, sp.Symbol) or value in expected.free_symbols:
            continue
        name = value.name
        if (name in inputs or (name in rates and name not in allowed)) and name not in found:
            found.append(name)
    return tuple(found)


def _invalid(feedback: str, diagnosis: str, exc: ParseError | None = None) -> dict[str, Any]:
    return {
        "status": "invalid",
        "score": 0.0,
        "feedback": feedback,
        "interpreted_latex": None,
        "diagnosis": diagnosis,
        "error_span": exc.span if exc is not None else None,
    }


def grade(job: GradeJob) -> dict[str, Any]:
    """Parse and check ``job.answer``; the reply of the check endpoint (see module doc).

    >>> F, m, g, hdd = sp.symbols("F m g h_ddot")
    >>> ranges = {"m": (0.5, 2.0), "g": (9.0, 10.0), "h_ddot": (-3.0, 3.0)}
    >>> job = GradeJob("F = m (h_ddot + g)", m * (hdd + g), ranges, quantities=("F",))
    >>> grade(job)["status"]
    'correct'
    >>> grade(GradeJob("m (h_ddot + g", m * (hdd + g), ranges))["error_span"]
    {'start': 13, 'end': 13}
    """
    checker = Checker(
        job.ranges,
        seed=job.seed,
        state=job.state,
        latex_names=job.latex_names,
        quantities=job.quantities,
        tolerance=job.tolerance,
        atol=job.atol,
        sigfigs=job.sigfigs,
    )
    try:
        parsed = checker.parser.parse(job.answer)
    except ParseError as exc:
        if job.given and _unreadable(exc, job.given) != str(exc):
            return _invalid(_unreadable(exc, job.given), "parse", exc)
        return _invalid(f"I could not read your answer: {exc}", "parse", exc)
    verdict = checker.compare(parsed, job.expected, rules=job.rules, text=job.answer)
    return {
        "status": "correct" if verdict.correct else "incorrect",
        "score": float(verdict.score),
        "feedback": verdict.message,
        "interpreted_latex": latex_of_answer(parsed, job.latex_names),
        "diagnosis": verdict.diagnosis,
        "error_span": None,
    }


def interpret(job: GradeJob) -> dict[str, Any]:
    r"""Only parse ``job.answer``: ``{ok, latex}``, or ``{ok: false, error, column,
    error_span}`` (``error_span``: ``{start, end}`` offsets into the answer, see above).

    >>> import sympy as sp
    >>> job = GradeJob("m v^2/2", sp.Integer(0), {"m": (1.0, 2.0), "v": (-1.0, 1.0)})
    >>> interpret(job)
    {'ok': True, 'latex': '\\frac{m v^{2}}{2}'}
    >>> interpret(GradeJob("m v^", sp.Integer(0), {"m": (1.0, 2.0), "v": (-1.0, 1.0)}))["column"]
    5
    """
    quantities = {name: sp.Symbol(name) for name in job.quantities}
    parser = Parser({name: sp.Symbol(name) for name in job.ranges}, quantities=quantities)
    try:
        parsed = parser.parse(job.answer)
    except ParseError as exc:
        error = _unreadable(exc, job.given)
        return {"ok": False, "error": error, "column": exc.column, "error_span": exc.span}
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
        # the span is in the expected text, not in the answer: the page must not mark it
        return _invalid(f"The expected answer could not be read: {exc}", "expected")
    names = {name: latex_name(name) for name in job.ranges}
    return grade(GradeJob(job.answer, expected, job.ranges, (), job.format, names, job.seed))
