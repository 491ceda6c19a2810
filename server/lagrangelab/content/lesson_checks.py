"""What ``lagrangelab lessons check`` asks of a built lesson beyond building it.

Each correct test answer that is a piece of a model must move as the true model
(:func:`motion_problems`); the start state and input must be what a live session accepts
(:func:`state_problems`); every formula a student sees is collected with its line
(:func:`math_spans_of`) for KaTeX (:mod:`~.mathcheck`). Errors are ``file:line: message``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..mechanics.results import Derivation
from ..mechanics.spec import SystemSpec
from ..simulation import answer_motion as motion
from ..simulation.start import start_problems
from ..systems.yaml_loader import relative
from . import mathcheck
from .lesson import Lesson
from .markdown import render_inline
from .source import line_of

__all__ = ["Reported", "math_spans_of", "motion_problems", "state_problems"]


class Reported(list):
    """A list of errors that tells ``on_error`` about each one as it is added."""

    def __init__(self, on_error: Callable[[str], None] | None):
        super().__init__()
        self.on_error = on_error

    def append(self, item: str) -> None:
        super().append(item)
        if self.on_error is not None:
            self.on_error(item)

    def extend(self, items) -> None:
        for item in items:
            self.append(item)


def math_spans_of(path: Path, lesson: Lesson, root: Path) -> list[mathcheck.MathSpan]:
    """Every formula a student sees in this lesson, with the line it is written on
    (the first line of the file holding its source, else the file)."""
    name = relative(path, root)
    try:
        lines = path.read_text(encoding="utf-8").split("\n")
    except (OSError, UnicodeDecodeError):
        lines = []

    def where(tex: str) -> str:
        probe = tex.strip().split("\n")[0][:60]
        k = next((k for k, ln in enumerate(lines) if probe and probe in ln), None)
        return f"{name}:{k + 1}" if k is not None else name

    texts = [lesson.body, *(render_inline(o) for o in lesson.meta.get("objectives", []))]
    for ex in lesson.exercises:
        texts += [ex.prompt, *ex.hints, ex.solution]
    spans = [sp_ for t in texts for sp_ in mathcheck.math_spans(t, "")]
    for ex in lesson.exercises:
        for rule in ex.rules:
            spans += mathcheck.dollar_spans(rule.message, "")
    seen: set[tuple[str, bool]] = set()
    out = []
    for span in spans:
        if (span.tex, span.display) not in seen:
            seen.add((span.tex, span.display))
            out.append(mathcheck.MathSpan(span.tex, span.display, where(span.tex)))
    return out


def motion_problems(lesson: Lesson, spec: SystemSpec, root: Path) -> list[str]:
    """Every exercise whose answer is a piece of a model: its correct test answers
    must build a model that moves as the true model (a short run); each of its typical
    mistakes (the ``incorrect`` test answers) goes through the motion as a student's
    would — it must not fail there, and one that builds a model must move otherwise
    than the true one (else the overlay shows the student nothing; a mistake that makes
    no model says why in a sentence, which is what the student sees); an exercise with
    ``motion: {…}`` settings must be such a piece."""
    name = relative(Path(lesson.path), root)
    errors = []
    for ex in lesson.exercises:
        if ex.motion is False:
            continue
        if not motion.offers_motion(ex, spec, lesson.meta.get("params")):
            if isinstance(ex.motion, dict):
                errors.append(
                    f"{name}:{ex.line}: exercise {ex.id!r}: 'motion' is set, but its "
                    "answer is not a piece of a model of motion"
                )
            continue
        for t in ex.tests:
            if t.outcome == "invalid":  # unreadable: the check says so, no motion is offered
                continue
            job = motion.MotionJob.for_exercise(
                ex, spec, t.answer, lesson_meta=lesson.meta, duration=0.5
            )
            try:
                reply = motion.run(job)
            except Exception as exc:  # a bug of the motion, found by an author's answer
                errors.append(
                    f"{name}:{t.line}: exercise {ex.id!r}: test answer {t.answer!r}: the "
                    f"motion failed ({type(exc).__name__}: {exc})"
                )
                continue
            kinds = [d["kind"] for d in reply["diagnoses"]] if reply["ok"] else []
            if t.outcome == "correct":
                if not reply["ok"]:
                    problem = reply["reason"]
                elif kinds != ["same"]:
                    problem = reply["diagnoses"][0]["message"]
                else:
                    continue
                errors.append(
                    f"{name}:{t.line}: exercise {ex.id!r}: test answer {t.answer!r} (declared "
                    f"correct) does not move as the true model: {problem}"
                )
            elif "same" in kinds:
                errors.append(
                    f"{name}:{t.line}: exercise {ex.id!r}: typical mistake {t.answer!r} "
                    "moves exactly as the true model: its motion shows the student nothing"
                )
    return errors


def state_problems(lesson: Lesson, raw_meta: dict, der: Derivation, root: Path) -> list[str]:
    """The initial state and input against the rules of a live session (``raw_meta``:
    the front matter as read, with its line numbers)."""
    meta = lesson.meta
    name = relative(Path(lesson.path), root)
    problems = start_problems(
        der, qd0=meta.get("qd0"), input=meta.get("input"), params=meta.get("params")
    )
    return [f"{name}:{line_of(raw_meta, key)}: {message}" for key, message in problems]
