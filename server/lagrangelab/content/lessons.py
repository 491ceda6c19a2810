"""Lessons as plain files: Markdown with YAML front matter, exercises as fenced blocks.

A lesson file ``lessons/<chapter folder>/NN-name.md`` reads::

    ---
    title: The planar elbow manipulator
    chapter: 3
    chapter_title: Robot arms
    order: 2
    summary: D(q), the Christoffel symbols and C for the two-link arm.
    objectives: [Read D(q) off the kinetic energy, …]
    system: planar_elbow          # a built-in id or a YAML system under lessons/
    params: {m2: 1.5}             # initial slider values (checked against the ranges)
    q0: [0.5, 0.3]
    steps: [kinetic_energy, matrix_form, christoffel, coriolis]   # default: all
    ---
    Text with $inline$ and $$display$$ math.

    ```{exercise}
    id: elbow-d11
    prompt: What is $d_{11}$?
    answer: derivation.mass_matrix[0][0]
    tests:
      - {answer: "m1 lc1^2 + …", outcome: correct}
    ```

Directives (fenced blocks): ``{exercise}``, ``{compare}`` (a formula as the text prints it
against the engine's, with the verdict computed here), ``{derived}`` (an engine result
shown in place: ``derivation.mass_matrix``, or ``D(q) := derivation.mass_matrix`` with a
LaTeX label), ``{widget}`` (an interactive widget of :data:`WIDGETS`), ``{try}`` and
``{note}`` (callouts). Every expression goes through the
safe parser; ``derivation.<result>[i][j]`` names a result of the engine (0-based), so an
expected answer can never drift from what the engine derives. Mistakes raise
:class:`~lagrangelab.systems.yaml_loader.ContentError` with ``file:line``; :class:`Course`
keeps a broken lesson listed with its error while the others work. See ``docs/authoring.md``.

>>> course = Course(LESSONS)
>>> "planar-elbow" in [s["slug"] for s in course.summaries()]
True
"""

from __future__ import annotations

import html
import json
import re
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import sympy as sp
import yaml
from markdown_it import MarkdownIt
from markdown_it.token import Token
from mdit_py_plugins.dollarmath import dollarmath_plugin

from ..exercises.checker import Checker, FeedbackRule
from ..exercises.grading import GradeJob, asked_quantities, grade, latex_of_answer
from ..mathtext import ParseError, Parser
from ..mechanics import cache as disk_cache
from ..mechanics import derive
from ..mechanics.cache import cache_path
from ..mechanics.results import Derivation
from ..mechanics.spec import SystemSpec
from ..simulation import answer_motion as motion
from ..simulation.start import start_problems
from ..systems import UnknownSystem, load_system
from ..systems.yaml_loader import (
    LESSONS,
    ContentError,
    _LineLoader,
    find_system_files,
    lessons_root,
    load_system_yaml,
    relative,
    yaml_id,
    yaml_problem,
)
from . import mathcheck

__all__ = [
    "LESSONS",
    "Course",
    "Exercise",
    "Lesson",
    "TestAnswer",
    "UnknownExercise",
    "UnknownLesson",
    "feedback_html",
    "lessons_root",
]

ANSWER_TYPES = ("expression", "equation", "vector", "matrix")
OUTCOMES = ("correct", "incorrect", "invalid")
CALLOUTS = {"try": "Try this", "note": "Note"}
# interactive widgets a lesson may embed with ```{widget}: name → what it shows. The one
# list of them: the page has one module per name, web/js/widgets/NAME.js, and mounts only
# what the server wrote (tests/test_widget_registry.py keeps the two together)
WIDGETS = {
    "action": "the action S[q + εδ] against ε for the true path and a perturbation",
    "identify": "least-squares identification of θ from a simulated, noisy trajectory",
    "puma-constants": "the PUMA 560's abbreviated constants computed beside the printed table",
    "grasp": "fingertip forces from joint torques, τ = Jᵀ F, and the balance of a held box",
}
FRONT_KEYS = {
    "title",
    "chapter",
    "chapter_title",
    "order",
    "slug",
    "summary",
    "objectives",
    "system",
    "params",
    "q0",
    "qd0",
    "input",
    "steps",
}
EXERCISE_KEYS = {"id", "prompt", "type", "answer", "symbols", "hints", "solution", "feedback"}
EXERCISE_KEYS |= {"tests", "accept", "tolerance", "atol", "sigfigs", "motion"}
# ``motion:`` of an exercise: where its answer moves (simulation/answer_motion.py)
MOTION_KEYS = {"q0", "qd0", "duration"}
# ``quote``: the source's own text of the formula, verbatim (OCR and all), or a list of
# such excerpts — what ``printed`` transcribes; tests/test_seed_quotes.py finds each in
# the transcripts and reads it back to check the transcription
COMPARE_KEYS = {"source", "printed", "engine", "expect", "note", "quote"}
REF = re.compile(r"derivation\.([A-Za-z_]+)((?:\[\s*\d+\s*\])*)")
# results of the engine a lesson may name: derivation.<name> → Derivation attribute
RESULTS = {
    "kinetic_energy": "kinetic_energy",
    "T": "kinetic_energy",
    "potential_energy": "potential_energy",
    "V": "potential_energy",
    "lagrangian": "lagrangian",
    "L": "lagrangian",
    "dL_dqdot": "dL_dqdot",
    "ddt_dL_dqdot": "ddt_dL_dqdot",
    "dL_dq": "dL_dq",
    "generalized_forces": "generalized_forces",
    "tau": "generalized_forces",
    "mass_matrix": "mass_matrix",
    "D": "mass_matrix",
    "christoffel": "christoffel",
    "christoffel_mls": "christoffel_mls",
    "coriolis_matrix": "coriolis_matrix",
    "C": "coriolis_matrix",
    "gravity": "gravity",
    "g": "gravity",
    "input_matrix": "input_matrix",
    "B": "input_matrix",
    "equations": "equations",
    "mass_matrix_dot": "mass_matrix_dot",
    "D_dot": "mass_matrix_dot",
    "skew_matrix": "skew_matrix",
    "N": "skew_matrix",
    "euler_lagrange": "euler_lagrange",
    "regressor": "regressor",
    "Y": "regressor",
    "theta": "theta",
    "base_regressor": "base_regressor",
    "base_theta": "base_theta",
}


class UnknownLesson(KeyError):
    def __str__(self) -> str:
        return f"no lesson {self.args[0]!r}"


class UnknownExercise(KeyError):
    def __str__(self) -> str:
        return f"no exercise {self.args[0]!r}"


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
        )

    def run_tests(self, root: Path | str | None = None) -> list[str]:
        """Run the declared test answers; the list of failures as ``file:line: message``
        (the file relative to the course folder ``root``, if given)."""
        name = relative(self.path, root) if root is not None else Path(self.path).name
        failures = []
        for t in self.tests:
            reply = grade(self.job(t.answer))
            problems = []
            if reply["status"] != t.outcome:
                problems.append(f"gives {reply['status']} ({reply['feedback']})")
            if t.score is not None and abs(reply["score"] - t.score) > 1e-6:
                problems.append(f"scores {reply['score']}, not {t.score}")
            if t.diagnosis is not None and reply["diagnosis"] != t.diagnosis:
                problems.append(f"is diagnosed {reply['diagnosis']!r}, not {t.diagnosis!r}")
            if problems:
                failures.append(
                    f"{name}:{t.line}: exercise {self.id!r}: test answer "
                    f"{t.answer!r} (declared {t.outcome}) " + "; ".join(problems)
                )
        return failures

    def public(self) -> dict[str, Any]:
        """What the page gets (no expected answer, no rules)."""
        return {
            "id": self.id,
            "prompt": self.prompt,
            "answer_type": self.answer_type,
            "symbols": [{"name": n, "latex": self.latex_names.get(n, n)} for n in self.ranges],
            "hints": list(self.hints),
            "solution": self.solution,
        }


@dataclass(frozen=True)
class Lesson:
    """A lesson ready to serve: metadata, body HTML, exercises, comparison verdicts."""

    slug: str
    path: str
    meta: dict[str, Any]
    body: str
    exercises: tuple[Exercise, ...]
    comparisons: tuple[dict[str, Any], ...] = ()

    def public(self) -> dict[str, Any]:
        keys = ("title", "chapter", "chapter_title", "order", "summary", "system")
        out = {"slug": self.slug, **{k: self.meta.get(k) for k in keys}}
        out["objectives"] = [_inline(o) for o in self.meta.get("objectives", [])]
        for k in ("params", "q0", "qd0", "input", "steps"):
            out[k] = self.meta.get(k)
        out["body"] = self.body
        out["exercises"] = [e.public() for e in self.exercises]
        return out


# --- Markdown ---------------------------------------------------------------------------
_md = (
    MarkdownIt("commonmark", {"html": False})
    .use(dollarmath_plugin, allow_space=True, double_inline=True)
    .enable("table")
)


def _markdown(text: str) -> str:
    return _md.render(text)


def _inline(text: str) -> str:
    return _md.renderInline(str(text))


_DOLLARS = re.compile(r"\$([^$]+)\$")


def feedback_html(text: str, *, markdown: bool = False) -> str:
    """A check's feedback as HTML: the instructor's own messages (``markdown``) as inline
    Markdown like the hints; the checker's sentences as plain text with their ``$…$``
    math marked (a parse error quotes the student's input, which is no Markdown)."""
    if markdown:
        return _inline(text)
    out, last = [], 0
    for m in _DOLLARS.finditer(text):
        out.append(html.escape(text[last : m.start()]))
        out.append(_math(m.group(1), display=False))
        last = m.end()
    out.append(html.escape(text[last:]))
    return "".join(out)


def _math(tex: str, *, display: bool = True) -> str:
    tag = ("div", "block") if display else ("span", "inline")
    return f'<{tag[0]} class="math {tag[1]}">{html.escape(tex)}</{tag[0]}>'


# --- reading a file -----------------------------------------------------------------------
@dataclass
class _Source:
    """The cheap part of reading a lesson: front matter, tokens, directive blocks."""

    path: Path
    meta: dict[str, Any]
    tokens: list[Token]
    blocks: list[tuple[int, str, Any, int]]  # (token index, directive, data, first line)
    exercise_ids: list[tuple[str, int]] = field(default_factory=list)


def _yaml(path: Path, text: str, offset: int) -> Any:
    try:
        return yaml.load(text, Loader=_LineLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = offset + mark.line if mark else offset
        raise ContentError(path, line, f"not valid YAML: {yaml_problem(exc)}") from None


def _shift(data: Any, offset: int) -> Any:
    """Line numbers of a YAML block inside the file (the loader counts from the block)."""
    if isinstance(data, dict):
        data["__line__"] = data.get("__line__", 1) + offset - 1
        data["__lines__"] = {k: v + offset - 1 for k, v in data.get("__lines__", {}).items()}
        for k, v in data.items():
            if not k.startswith("__"):
                _shift(v, offset)
    elif isinstance(data, list):
        for v in data:
            _shift(v, offset)
    return data


def _clean(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: _clean(v) for k, v in data.items() if not str(k).startswith("__")}
    if isinstance(data, list):
        return [_clean(v) for v in data]
    return data


def _line(d: Any, key: str | None = None, default: int = 1) -> int:
    if isinstance(d, dict):
        if key is not None and key in d.get("__lines__", {}):
            return d["__lines__"][key]
        return d.get("__line__", default)
    return default


def read_source(path: Path) -> _Source:
    """Front matter and directive blocks of a lesson file (no derivation, no parsing)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ContentError(path, None, f"cannot read: {exc}") from None
    lines = text.split("\n")
    if not lines or lines[0].strip() != "---":
        raise ContentError(path, 1, "a lesson starts with YAML front matter between '---' lines")
    try:
        end = next(k for k in range(1, len(lines)) if lines[k].strip() == "---")
    except StopIteration:
        raise ContentError(path, 1, "the front matter is not closed by a '---' line") from None
    meta = _yaml(path, "\n".join(lines[1:end]), 2)
    if not isinstance(meta, dict):
        raise ContentError(path, 2, "the front matter is a mapping (title:, chapter:, …)")
    _shift(meta, 2)
    body_offset = end + 1  # 0-based index of the first body line
    tokens = _md.parse("\n".join(lines[body_offset:]))
    source = _Source(path, meta, tokens, [])
    for k, tok in enumerate(tokens):
        if tok.type != "fence" or not tok.info.strip().startswith("{"):
            continue
        m = re.fullmatch(r"\{([a-z]+)\}\s*(.*)", tok.info.strip())
        first = body_offset + (tok.map[0] if tok.map else 0) + 1  # the fence line, 1-based
        if not m:
            raise ContentError(path, first, f"cannot read the directive {tok.info.strip()!r}")
        name = m.group(1)
        if name in ("exercise", "compare"):
            data = _yaml(path, tok.content, first + 1)
            if not isinstance(data, dict):
                raise ContentError(path, first, f"a {{{name}}} block is a YAML mapping")
            _shift(data, first + 1)
            if name == "exercise":
                if not isinstance(data.get("id"), str) or not re.fullmatch(
                    r"[A-Za-z0-9][A-Za-z0-9_.-]*", data.get("id", "")
                ):
                    raise ContentError(
                        path, first, "an exercise needs an 'id' (letters, digits, - _ .)"
                    )
                twice = next((ln for e, ln in source.exercise_ids if e == data["id"]), None)
                if twice is not None:  # the page would find only one of them
                    raise ContentError(
                        path,
                        first,
                        f"exercise id {data['id']!r} is used twice in this file "
                        f"(first at line {twice})",
                    )
                source.exercise_ids.append((data["id"], first))
        elif name == "derived":
            data = tok.content.strip()
        elif name == "widget":
            data = _yaml(path, tok.content, first + 1)
            if isinstance(data, str):
                data = {"name": data}
            if not isinstance(data, dict) or data.get("name") not in WIDGETS:
                known = ", ".join(sorted(WIDGETS))
                raise ContentError(path, first, f"a {{widget}} block names a widget: {known}")
            data = _clean(data)
        elif name in CALLOUTS:
            data = tok.content
        else:
            known = "exercise, compare, derived, widget, " + ", ".join(CALLOUTS)
            raise ContentError(path, first, f"unknown directive {{{name}}}; known: {known}")
        source.blocks.append((k, name, data, first))
    return source


def _slug(path: Path, meta: dict) -> str:
    slug = meta.get("slug") or re.sub(r"^\d+[-_]", "", path.stem)
    if not isinstance(slug, str) or not re.fullmatch(r"[a-z0-9][a-z0-9-]*", slug):
        raise ContentError(path, _line(meta, "slug"), f"bad slug {slug!r} (a-z, 0-9 and -)")
    return slug


def check_front_matter(path: Path, meta: dict, spec_of: Callable[[str], SystemSpec]) -> dict:
    """Validate the front matter; returns it without line bookkeeping."""
    unknown = [k for k in meta if not k.startswith("__") and k not in FRONT_KEYS]
    if unknown:
        k = unknown[0]
        raise ContentError(
            path, _line(meta, k), f"unknown key {k!r}; known: {', '.join(sorted(FRONT_KEYS))}"
        )
    for key, kind in (("title", str), ("summary", str), ("system", str)):
        if not isinstance(meta.get(key), kind) or not meta[key].strip():
            raise ContentError(path, _line(meta, key), f"'{key}' is required (text)")
    for key in ("chapter", "order"):
        if not isinstance(meta.get(key), int) or isinstance(meta.get(key), bool):
            raise ContentError(path, _line(meta, key), f"'{key}' is required (a whole number)")
    objectives = meta.get("objectives")
    if not (
        isinstance(objectives, list) and objectives and all(isinstance(o, str) for o in objectives)
    ):
        raise ContentError(
            path, _line(meta, "objectives"), "'objectives' is a list of learning objectives"
        )
    try:
        spec = spec_of(meta["system"])
    except ContentError:
        raise
    except KeyError:
        raise ContentError(
            path, _line(meta, "system"), f"unknown system {meta['system']!r}"
        ) from None
    params = meta.get("params") or {}
    if not isinstance(params, dict):
        raise ContentError(path, _line(meta, "params"), "'params' maps parameter names to values")
    for name, value in _clean(params).items():
        line = _line(params, name)
        try:
            p = spec.parameter(name)
        except (KeyError, ValueError):
            known = ", ".join(p.name for p in spec.parameters)
            raise ContentError(
                path, line, f"{spec.id} has no parameter {name!r}; known: {known}"
            ) from None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ContentError(path, line, f"params.{name} must be a number")
        if not p.min <= value <= p.max:
            raise ContentError(path, line, f"params.{name} = {value} is outside [{p.min}, {p.max}]")
    for key in ("q0", "qd0"):
        value = meta.get(key)
        if value is None:
            continue
        if not (
            isinstance(value, list)
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            raise ContentError(path, _line(meta, key), f"'{key}' is a list of numbers")
        want = spec.n if key == "q0" else None
        if want is not None and len(value) != want:
            raise ContentError(
                path, _line(meta, key), f"'{key}' has {len(value)} entries; {spec.id} has {want}"
            )
    steps = meta.get("steps")
    if steps is not None and not (
        isinstance(steps, list) and all(isinstance(s, str) for s in steps)
    ):
        raise ContentError(path, _line(meta, "steps"), "'steps' is a list of derivation step ids")
    if meta.get("input") is not None and not isinstance(meta["input"], dict):
        raise ContentError(path, _line(meta, "input"), "'input' is a mapping like {type: lqr}")
    return _clean(meta)


# --- symbols and expressions ----------------------------------------------------------------
def default_ranges(spec: SystemSpec, der: Derivation) -> dict[str, tuple[float, float]]:
    """Sampling ranges of every symbol of a system: physical, away from degenerate values.

    Positive parameters stay ≥ 1 % of their maximum; angles in (−π, π); lengths in (−2, 2);
    rates and accelerations in (−3, 3); inputs in (−5, 5).
    """
    out: dict[str, tuple[float, float]] = {}
    for c, q in zip(spec.coordinates, der.q, strict=True):
        out[q.name] = (
            (-3.1, 3.1) if c.unit == "rad" else (-1.0, 1.0) if c.unit == "-" else (-2.0, 2.0)
        )
    for s in (*der.q_dot, *der.q_ddot):
        out[s.name] = (-3.0, 3.0)
    for p in spec.parameters:
        lo, hi = float(p.min), float(p.max)
        if p.positive or lo > 0:
            lo = max(lo, 0.01 * hi)
        out[p.name] = (lo, hi)
    for u in spec.inputs:
        out[u.name] = (-5.0, 5.0)
    return out


def _plain(value: Any) -> Any:
    """Rename every symbol to a plain one of the same name (engine symbols may carry
    assumptions; the checker samples plain names)."""
    if isinstance(value, sp.Basic):
        return value.xreplace({s: sp.Symbol(s.name) for s in value.free_symbols})
    return value


def resolve(der: Derivation, name: str, indices: list[int]) -> Any:
    """``derivation.<name>[i][j]…`` → the engine's result (0-based indices)."""
    if name not in RESULTS:
        raise KeyError(f"unknown result {name!r}; known: {', '.join(sorted(RESULTS))}")
    attr = RESULTS[name]
    if attr == "euler_lagrange":
        lhs, rhs = der.equations, der.generalized_forces
        value: Any = tuple(sp.Eq(lhs[k], rhs[k], evaluate=False) for k in range(lhs.rows))
    elif attr in ("mass_matrix_dot", "skew_matrix"):  # Ḋ = Σ ∂D/∂q_k q̇_k, N = Ḋ − 2C
        D = der.mass_matrix
        Ddot = sum(
            (D.diff(qk) * vk for qk, vk in zip(der.q, der.q_dot, strict=True)), sp.zeros(*D.shape)
        )
        value = Ddot if attr == "mass_matrix_dot" else Ddot - 2 * der.coriolis_matrix
        value = sp.ImmutableMatrix(value)
    elif attr in ("regressor", "theta"):
        if der.regressor is None or der.regressor.Y is None:
            raise KeyError(f"{der.spec.id} has no regressor")
        value = der.regressor.Y if attr == "regressor" else sp.ImmutableMatrix(der.regressor.theta)
    elif attr in ("base_regressor", "base_theta"):
        if der.base is None:
            raise KeyError(f"{der.spec.id} has no base parameter set")
        value = der.base.Y if attr == "base_regressor" else sp.ImmutableMatrix(der.base.theta)
    else:
        value = getattr(der, attr)
    for depth, i in enumerate(indices):
        if isinstance(value, sp.MatrixBase):
            # one index left on a vector: its entry; otherwise a matrix's row (D[0][1])
            last = depth == len(indices) - 1
            if last and 1 in value.shape:
                seq = list(value)
            else:
                seq = [sp.ImmutableMatrix(value.row(r)) for r in range(value.rows)]
        elif isinstance(value, tuple | list):
            seq = list(value)
        else:
            raise KeyError(f"derivation.{name} has no index [{i}] (it is a scalar)")
        if not 0 <= i < len(seq):
            raise KeyError(f"index [{i}] of derivation.{name} is out of range 0…{len(seq) - 1}")
        value = seq[i]
    if isinstance(value, tuple):
        raise KeyError(f"derivation.{name} needs more indices")
    if isinstance(value, sp.MatrixBase):
        value = sp.ImmutableMatrix(value)
    return _plain(value)


class _Expressions:
    """Parse expressions of one lesson: the system's symbols plus references to results."""

    def __init__(self, path: Path, spec: SystemSpec, der: Derivation):
        self.path, self.der = path, der
        self.ranges = default_ranges(spec, der)
        self.state = tuple(s.name for s in (*der.q, *der.q_dot, *der.q_ddot, *spec.u))
        self.inputs = tuple(s.name for s in spec.u)
        self.rates = tuple(s.name for s in (*der.q_dot, *der.q_ddot))
        self.latex = {s.name: t for s, t in spec.latex_names().items()}
        self.latex.update({s.name: t for s, t in der.spec.latex_names().items()})
        for s in (*der.q_dot, *der.q_ddot):
            self.latex.setdefault(s.name, s.name)

    def parse(self, text: Any, line: int, *, names: Mapping[str, tuple] | None = None) -> Any:
        if isinstance(text, bool) or not isinstance(text, str | int | float):
            raise ContentError(self.path, line, f"expected an expression, got {text!r}")
        text = str(text).strip()
        names = dict(names if names is not None else self.ranges)
        refs: dict[str, Any] = {}

        def substitute(m: re.Match) -> str:
            indices = [int(i) for i in re.findall(r"\d+", m.group(2))]
            try:
                value = resolve(self.der, m.group(1), indices)
            except KeyError as exc:
                raise ContentError(self.path, line, f"{m.group(0)}: {exc.args[0]}") from None
            key = f"REF{len(refs)}"
            refs[key] = value
            return f" {key} "

        replaced = REF.sub(substitute, text)
        if len(refs) == 1 and replaced.strip() == "REF0":
            return refs["REF0"]
        for value in refs.values():
            if not isinstance(value, sp.Expr):
                raise ContentError(
                    self.path,
                    line,
                    "a matrix or equation result must stand alone, not in a formula",
                )
        symbols = {n: sp.Symbol(n) for n in names}
        symbols.update({k: sp.Symbol(k) for k in refs})
        try:
            value = Parser(symbols).parse(replaced)
        except ParseError as exc:
            raise ContentError(self.path, line, f"{text!r}: {exc}") from None
        return value.xreplace({sp.Symbol(k): v for k, v in refs.items()})

    def tex(self, value: Any) -> str:
        return latex_of_answer(value, self.latex)


def _kind_of(value: Any) -> str:
    if isinstance(value, sp.Eq):
        return "equation"
    if isinstance(value, sp.MatrixBase):
        return "vector" if value.cols == 1 else "matrix"
    return "expression"


def _str_list(path: Path, d: dict, key: str) -> list[str]:
    value = d.get(key, [])
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ContentError(path, _line(d, key), f"'{key}' is a list of texts")
    return value


def build_exercise(x: _Expressions, slug: str, data: dict, first: int) -> Exercise:
    path = x.path
    unknown = [k for k in data if not k.startswith("__") and k not in EXERCISE_KEYS]
    if unknown:
        known = ", ".join(sorted(EXERCISE_KEYS))
        raise ContentError(
            path, _line(data, unknown[0]), f"unknown key {unknown[0]!r}; known: {known}"
        )
    eid = data["id"]
    for key in ("prompt", "answer"):
        if key not in data:
            raise ContentError(path, first, f"exercise {eid!r} needs '{key}'")
    # the allowed symbols: all of the system's, a subset, or extra ones with ranges
    ranges = dict(x.ranges)
    symbols = data.get("symbols")
    if symbols is not None:
        line = _line(data, "symbols")
        if isinstance(symbols, list):
            if not all(isinstance(s, str) and s in x.ranges for s in symbols):
                bad = next(s for s in symbols if not (isinstance(s, str) and s in x.ranges))
                raise ContentError(path, line, f"symbol {bad!r} is not a symbol of the system")
            ranges = {s: x.ranges[s] for s in symbols}
        elif isinstance(symbols, dict):
            ranges = {}
            for name, r in _clean(symbols).items():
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
                        _line(symbols, name, line),
                        f"symbols.{name}: give a range [low, high]",
                    )
        else:
            raise ContentError(
                path, line, "'symbols' is a list of names or a mapping name: [lo, hi]"
            )
    expected = x.parse(data["answer"], _line(data, "answer"), names=ranges)
    kind = data.get("type") or _kind_of(expected)
    if kind not in ANSWER_TYPES:
        raise ContentError(
            path, _line(data, "type"), f"type {kind!r}; known: {', '.join(ANSWER_TYPES)}"
        )
    if (kind in ("vector", "matrix")) != isinstance(expected, sp.MatrixBase) or (
        kind == "equation"
    ) != isinstance(expected, sp.Eq):
        raise ContentError(
            path,
            _line(data, "answer"),
            f"exercise {eid!r}: type {kind} but the answer is {_kind_of(expected)}",
        )
    free = {s.name for s in expected.free_symbols}
    missing = sorted(free - set(ranges))
    if missing:
        raise ContentError(
            path, _line(data, "answer"), f"the answer uses {', '.join(missing)}, not in 'symbols'"
        )
    rules = []
    for rule in data.get("feedback", []) or []:
        if not isinstance(rule, dict) or "answer" not in rule or "message" not in rule:
            raise ContentError(
                path, _line(data, "feedback"), "a feedback rule has 'answer' and 'message'"
            )
        score = rule.get("score", 0.0)
        if not isinstance(score, int | float) or not 0 <= score <= 1:
            raise ContentError(path, _line(rule, "score"), "'score' is a number in [0, 1]")
        rules.append(
            FeedbackRule(
                x.parse(rule["answer"], _line(rule, "answer"), names=ranges),
                str(rule["message"]).strip(),
                float(score),
            )
        )
    rules[:0] = _accepted(x, data, ranges, kind)  # further right answers come first
    rules.extend(_convention_rules(x, str(data["answer"]), ranges))
    rounding = _rounding(path, data, expected)
    motion_settings = _motion_settings(path, data, len(x.der.q))
    tests = []
    for t in data.get("tests", []) or []:
        if not isinstance(t, dict) or "answer" not in t or t.get("outcome") not in OUTCOMES:
            raise ContentError(
                path,
                _line(t, None, _line(data, "tests")),
                "a test is {answer: …, outcome: correct | incorrect | invalid}",
            )
        tests.append(
            TestAnswer(str(t["answer"]), t["outcome"], _line(t), t.get("score"), t.get("diagnosis"))
        )
    if not tests:
        raise ContentError(path, first, f"exercise {eid!r} has no test answers ('tests:')")
    return Exercise(
        id=eid,
        lesson=slug,
        prompt=_markdown(str(data["prompt"])),
        answer_type=kind,
        expected=expected,
        expected_text=str(data["answer"]),
        ranges=ranges,
        latex_names={n: x.latex.get(n, n) for n in ranges},
        hints=tuple(_markdown(h) for h in _str_list(path, data, "hints")),
        solution=_markdown(str(data.get("solution", ""))),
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
        **rounding,
    )


def _accepted(x: _Expressions, data: dict, ranges, kind: str) -> list[FeedbackRule]:
    """The ``accept:`` entries: further answers that count as correct (score 1), each an
    expression or reference, or ``{answer: …, feedback: …}`` with its own message."""
    raw = data.get("accept")
    if raw is None:
        return []
    path, line = x.path, _line(data, "accept")
    entries = raw if isinstance(raw, list) else [raw]
    out = []
    for entry in entries:
        where = _line(entry, "answer", line) if isinstance(entry, dict) else line
        if isinstance(entry, dict):
            extra = [k for k in entry if not k.startswith("__") and k not in ("answer", "feedback")]
            if "answer" not in entry or extra:
                raise ContentError(
                    path, where, "an accept: entry is an answer or {answer: …, feedback: …}"
                )
            text, message = entry["answer"], str(entry.get("feedback") or "Correct.").strip()
        else:
            text, message = entry, "Correct."
        value = x.parse(text, where, names=ranges)
        if _kind_of(value) != _kind_of(
            x.parse(data["answer"], _line(data, "answer"), names=ranges)
        ):
            raise ContentError(
                path,
                where,
                f"accept: {text!r} is {_kind_of(value)}, the answer is {kind}",
            )
        free = sorted({s.name for s in value.free_symbols} - set(ranges))
        if free:
            raise ContentError(
                path, where, f"accept: {text!r} uses {', '.join(free)}, not in 'symbols'"
            )
        out.append(FeedbackRule(value, message, 1.0, "accepted"))
    return out


def _rounding(path: Path, data: dict, expected: Any) -> dict[str, Any]:
    """``tolerance:`` (relative, in (0, 0.5)), ``atol:`` (absolute, > 0) and ``sigfigs:``
    (a whole number 1…15) of an exercise whose answer is a number."""
    out: dict[str, Any] = {}
    for key, low, high in (("tolerance", 0.0, 0.5), ("atol", 0.0, None)):
        if key not in data:
            continue
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not v > low:
            raise ContentError(path, _line(data, key), f"'{key}' is a number > 0, got {v!r}")
        if high is not None and v >= high:
            raise ContentError(
                path, _line(data, key), f"'{key}' is relative (0.001 = 0.1 %): below {high}"
            )
        out[key] = float(v)
    if "sigfigs" in data:
        v = data["sigfigs"]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 15:
            raise ContentError(
                path, _line(data, "sigfigs"), f"'sigfigs' is a whole number 1…15, got {v!r}"
            )
        out["sigfigs"] = v
    if out and not _numeric(expected):
        keys = ", ".join(sorted(out))
        raise ContentError(
            path,
            _line(data, next(iter(out))),
            f"{keys}: only for an answer that is a number (this one has symbols; it is "
            "compared exactly at sampling points)",
        )
    return out


def _motion_settings(path: Path, data: dict, n: int) -> Any:
    """``motion:`` of an exercise: ``false`` (the page offers no motion of the answer), or
    ``{q0: [...], qd0: [...], duration: s}`` — where the answer's motion starts (default:
    the lesson's ``q0``/``qd0``) and how long it runs (default 2 s, at most 10)."""
    if "motion" not in data:
        return None
    raw, line = data["motion"], _line(data, "motion")
    if raw is False or raw is True:
        return None if raw else False
    if not isinstance(raw, dict):
        raise ContentError(path, line, "'motion' is false or a mapping {q0, qd0, duration}")
    out: dict[str, Any] = {}
    for key, value in _clean(raw).items():
        where = _line(raw, key, line)
        if key not in MOTION_KEYS:
            known = ", ".join(sorted(MOTION_KEYS))
            raise ContentError(path, where, f"unknown key motion.{key}; known: {known}")
        if key == "duration":
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= 10:
                raise ContentError(
                    path, where, f"motion.duration is seconds in (0, 10], got {value!r}"
                )
            out[key] = float(value)
            continue
        if not (
            isinstance(value, list)
            and len(value) == n
            and all(
                isinstance(v, int | float) and not isinstance(v, bool) and abs(v) <= 100
                for v in value
            )
        ):
            raise ContentError(path, where, f"motion.{key} is a list of {n} numbers in [-100, 100]")
        out[key] = [float(v) for v in value]
    return out


def _numeric(value: Any) -> bool:
    if isinstance(value, sp.MatrixBase):
        return all(not e.free_symbols for e in value)
    return isinstance(value, sp.Expr) and not value.free_symbols


def _convention_rules(x: _Expressions, answer: str, ranges) -> list[FeedbackRule]:
    """For a Christoffel symbol, the same indices in the other convention are a typical
    mistake (Spong's c_ijk multiplies q̇_i q̇_j in row k; MLS's Γ_ijk is in row i)."""
    m = re.fullmatch(
        r"\s*derivation\.(christoffel|christoffel_mls)((?:\[\s*\d+\s*\]){3})\s*", answer
    )
    if not m:
        return []
    other = "christoffel_mls" if m.group(1) == "christoffel" else "christoffel"
    value = resolve(x.der, other, [int(i) for i in re.findall(r"\d+", m.group(2))])
    if not {s.name for s in value.free_symbols} <= set(ranges):
        return []
    message = (
        "That is the symbol with these indices in the other convention: Spong's "
        "$c_{ijk}$ multiplies $\\dot q_i \\dot q_j$ in equation $k$, the MLS "
        "$\\Gamma_{ijk}$ multiplies $\\dot\\theta_j \\dot\\theta_k$ in equation $i$."
    )
    return [FeedbackRule(value, message, 0.0)]


_REPHRASE = (
    ("Off by a constant factor: your answer", "the printed formula"),
    ("Check the sign: your answer is", "the printed formula is"),
    ("Almost: the term", "in the printed formula the term"),
    ("Check the indices: you wrote", "the printed formula has"),
    ("These entries are not right", "these entries differ"),
    (
        "Your matrix is the transpose of the expected one",
        "the printed matrix is the transpose of the derived one",
    ),
    ("Your answer", "the printed formula"),
    ("yours is", "the printed one is"),
    ("yours", "the printed one"),
    ("The expected answer", "the derived one"),
    ("the expected one", "the derived one"),
    ("Not right yet", "they are not equal"),
)


def build_compare(x: _Expressions, data: dict, first: int) -> dict[str, Any]:
    path = x.path
    unknown = [k for k in data if not k.startswith("__") and k not in COMPARE_KEYS]
    if unknown:
        raise ContentError(
            path,
            _line(data, unknown[0]),
            f"unknown key {unknown[0]!r}; known: {', '.join(sorted(COMPARE_KEYS))}",
        )
    for key in ("source", "printed", "engine", "expect"):
        if key not in data:
            raise ContentError(path, first, f"a {{compare}} block needs '{key}'")
    quote = data.get("quote", [])
    quotes = [quote] if isinstance(quote, str) else quote
    if not isinstance(quotes, list) or not all(isinstance(q, str) and q.strip() for q in quotes):
        raise ContentError(path, _line(data, "quote"), "'quote' is a text or a list of texts")
    printed = x.parse(data["printed"], _line(data, "printed"))
    engine = x.parse(data["engine"], _line(data, "engine"))
    correct, message = _compare_verdict(x, printed, engine)
    found = "agrees" if correct else "differs"
    if data["expect"] not in ("agrees", "differs"):
        raise ContentError(path, _line(data, "expect"), "'expect' is agrees or differs")
    if data["expect"] != found:
        raise ContentError(
            path,
            _line(data, "expect"),
            f"the comparison {found} ({message}), but 'expect' says {data['expect']}",
        )
    detail = ""
    if not correct:  # the checker speaks to a student; here it compares two texts
        detail = message
        for old, new in _REPHRASE:
            detail = detail.replace(old, new)
    return {
        "source": str(data["source"]),
        "quote": [q.strip() for q in quotes],
        "printed": x.tex(printed),
        "engine": x.tex(engine),
        "verdict": found,
        "detail": detail.rstrip("."),
        "note": _markdown(str(data.get("note", ""))) if data.get("note") else "",
        "line": first,
    }


def _compare_verdict(x: _Expressions, printed: sp.Basic, engine: sp.Basic) -> tuple[bool, str]:
    """(agrees, the checker's message) for a printed formula against the engine's.

    The comparison samples both at many points and, when they differ, searches for why
    (a sign, a factor, a missing term): most of the time a lesson takes to build. Its
    verdict depends only on the two trees, the sampling ranges and the checker's code,
    so it is kept in the disk cache under exactly those (a changed checker re-compares).
    """

    def build() -> tuple[bool, str]:
        verdict = Checker(x.ranges, state=x.state, latex_names=x.latex).compare(printed, engine)
        return bool(verdict.correct), verdict.message

    def load(payload: bytes) -> tuple[bool, str]:
        correct, message = json.loads(payload)
        if not isinstance(correct, bool) or not isinstance(message, str):
            raise TypeError("not a compare verdict")
        return correct, message

    key = (
        sp.srepr(printed),
        sp.srepr(engine),
        sorted((k, tuple(map(float, v))) for k, v in x.ranges.items()),
        tuple(x.state),
        sorted(x.latex.items()),
    )
    return disk_cache.get_or_build(
        disk_cache.COMPARES,
        key,
        build,
        serialize=lambda verdict: json.dumps(verdict).encode(),
        deserialize=load,
        label="compare",
    )


def _compare_html(c: dict) -> str:
    verdict = (
        "The engine agrees with the text."
        if c["verdict"] == "agrees"
        else (f"They differ: {feedback_html(c['detail'])}.")
    )
    return (
        f'<figure class="compare" data-verdict="{c["verdict"]}">'
        f"<figcaption>{html.escape(c['source'])}</figcaption>"
        '<div class="compare-cols">'
        f'<div><p class="compare-label">The text prints</p>{_math(c["printed"])}</div>'
        f'<div><p class="compare-label">The engine derives</p>{_math(c["engine"])}</div>'
        "</div>"
        f'<p class="compare-verdict">{verdict}</p>{c["note"]}</figure>'
    )


def build_lesson(source: _Source, spec_of: Callable[[str], SystemSpec], derive_fn) -> Lesson:
    """Resolve, parse and render a lesson (derives its system: may take a while once)."""
    path, meta = source.path, source.meta
    slug = _slug(path, meta)
    clean = check_front_matter(path, meta, spec_of)
    spec = spec_of(clean["system"])
    der = derive_fn(spec)
    steps = clean.get("steps")
    if steps:
        known = [s.id for s in der.steps]
        for s in steps:
            if s not in known:
                raise ContentError(
                    path,
                    _line(meta, "steps"),
                    f"no step {s!r} in {spec.id}; known: {', '.join(known)}",
                )
    x = _Expressions(path, spec, der)
    tokens = list(source.tokens)
    exercises, comparisons = [], []
    for k, name, data, first in source.blocks:
        if name == "exercise":
            ex = build_exercise(x, slug, data, first)
            exercises.append(ex)
            content = f'<div class="exercise" data-exercise="{html.escape(ex.id)}"></div>'
        elif name == "compare":
            c = build_compare(x, data, first)
            comparisons.append(c)
            content = _compare_html(c)
        elif name == "widget":
            options = {k: v for k, v in data.items() if k != "name"}
            content = (
                f'<div class="widget" data-widget="{html.escape(data["name"])}" '
                f'data-options="{html.escape(json.dumps(options))}" '
                f'data-system="{html.escape(spec.id)}"></div>'
            )
        elif name == "derived":
            label, _, ref = data.rpartition(":=") if ":=" in data else ("", "", data)
            value = x.parse(ref.strip(), first + 1)
            tex = x.tex(value)
            if label.strip():
                tex = f"{label.strip()} = {tex}"
            content = f'<div class="derived">{_math(tex)}</div>'
        else:
            content = (
                f'<aside class="callout {name}"><p class="callout-title">{CALLOUTS[name]}</p>'
                f"{_markdown(data)}</aside>"
            )
        block = Token("html_block", "", 0)
        block.content = content + "\n"
        tokens[k] = block
    body = _md.renderer.render(tokens, _md.options, {})
    return Lesson(slug, str(path), clean, body, tuple(exercises), tuple(comparisons))


# --- the course ---------------------------------------------------------------------------
class _Reported(list):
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


def _default_spec_of(system_id: str) -> SystemSpec:
    try:
        return load_system(system_id)
    except UnknownSystem as exc:
        raise KeyError(system_id) from exc


def _default_derive(spec: SystemSpec) -> Derivation:
    return derive(spec)


class Course:
    """All lessons under ``root``, re-read when a file changes; a broken one keeps its error.

    ``summaries()`` is cheap (front matter only); ``lesson(slug)`` and ``exercise(id)``
    build the lesson on first use (deriving its system, disk-cached) — call them from a
    worker thread.
    """

    def __init__(
        self,
        root: Path | str | None = None,
        *,
        spec_of: Callable[[str], SystemSpec] = _default_spec_of,
        derive_fn: Callable[[SystemSpec], Derivation] = _default_derive,
    ):
        self.root = Path(root) if root is not None else lessons_root()
        self.derive_fn = derive_fn
        self._spec_of = spec_of
        self._lock = threading.RLock()
        self._sources: dict[Path, tuple[tuple[int, int], _Source | ContentError]] = {}
        # path → ((mtime, the system's spec it was built with), lesson or its error)
        self._built: dict[Path, tuple[tuple[tuple[int, int], Any], Lesson | ContentError]] = {}
        # the course's own YAML systems: path → ((mtime_ns, size), spec or its error)
        self._systems: dict[Path, tuple[tuple[int, int], SystemSpec | ContentError]] = {}

    def files(self) -> list[Path]:
        """The lesson files: ``root`` itself if it is a file, else every ``*.md`` under it
        (except READMEs)."""
        if self.root.is_file():
            return [self.root]
        if not self.root.is_dir():
            return []
        return sorted(p for p in self.root.rglob("*.md") if p.name.lower() != "readme.md")

    def system_files(self) -> list[Path]:
        """The YAML system files under the course folder (``lessons check`` validates them)."""
        folder = self.root.parent if self.root.is_file() else self.root
        return find_system_files(folder) if folder.is_dir() else []

    def spec_of(self, system_id: str) -> SystemSpec:
        """A system by id: built-in, under the default lessons folder, or in this course."""
        try:
            return self._spec_of(system_id)
        except KeyError:
            for f in self.system_files():
                if yaml_id(f) == system_id:
                    return self._system(f)
            raise

    def _system(self, path: Path) -> SystemSpec:
        """A YAML system file of this course, validated and derived (a system the engine
        cannot derive is a ContentError at its line), read again when it changes."""
        st = path.stat()
        stamp = (st.st_mtime_ns, st.st_size)
        with self._lock:
            hit = self._systems.get(path)
        if hit is None or hit[0] != stamp:
            try:
                spec: SystemSpec | ContentError = load_system_yaml(path, derivable=True)
            except ContentError as exc:
                spec = exc
            hit = (stamp, spec)
            with self._lock:
                self._systems[path] = hit
        if isinstance(hit[1], ContentError):
            raise hit[1]
        return hit[1]

    def _source(self, path: Path) -> _Source | ContentError:
        st = path.stat()
        mtime = (st.st_mtime_ns, st.st_size)  # a save within one clock tick changes the size
        hit = self._sources.get(path)
        if hit is None or hit[0] != mtime:
            try:
                src: _Source | ContentError = read_source(path)
            except ContentError as exc:
                src = exc
            hit = (mtime, src)
            self._sources[path] = hit
            self._built.pop(path, None)
        return hit[1]

    def _index(self) -> list[tuple[Path, _Source | ContentError, str | None]]:
        """Every file with its source (or error) and slug, duplicates marked broken."""
        out = []
        seen_slugs: dict[str, Path] = {}
        seen_ids: dict[str, tuple[Path, int]] = {}
        with self._lock:
            for path in self.files():
                src = self._source(path)
                slug = None
                if isinstance(src, _Source):
                    try:
                        slug = _slug(path, src.meta)
                        check_front_matter(path, src.meta, self.spec_of)
                        if slug in seen_slugs:
                            raise ContentError(
                                path,
                                1,
                                f"slug {slug!r} is also used by "
                                f"{relative(seen_slugs[slug], self.root)}",
                            )
                        for eid, line in src.exercise_ids:
                            if eid in seen_ids:
                                other, oline = seen_ids[eid]
                                raise ContentError(
                                    path,
                                    line,
                                    f"exercise id {eid!r} is also used in "
                                    f"{relative(other, self.root)}:{oline}",
                                )
                        seen_slugs[slug] = path
                        seen_ids.update({eid: (path, line) for eid, line in src.exercise_ids})
                    except ContentError as exc:
                        src = exc
                        slug = slug or re.sub(r"^\d+[-_]", "", path.stem)
                else:
                    slug = re.sub(r"^\d+[-_]", "", path.stem)
                out.append((path, src, slug))
        return out

    def summaries(self) -> list[dict[str, Any]]:
        """``[{slug, title, chapter, chapter_title, order, system, summary, exercises,
        broken}]`` in course order (``exercises``: the ids); ``broken`` is ``None`` or the
        error ``file:line: message``."""
        rows = []
        for path, src, slug in self._index():
            meta = src.meta if isinstance(src, _Source) else {}
            if isinstance(src, _Source) and self._cheap(src):
                self._build(path, src)  # a broken body is listed broken, before anyone opens it
            built = self._built.get(path)
            broken = src if isinstance(src, ContentError) else None
            if broken is None and built is not None and isinstance(built[1], ContentError):
                broken = built[1]
            rows.append(
                {
                    "slug": slug,
                    "title": str(meta.get("title") or path.stem),
                    "chapter": meta.get("chapter") if isinstance(meta.get("chapter"), int) else 999,
                    "chapter_title": str(meta.get("chapter_title") or ""),
                    "order": meta.get("order") if isinstance(meta.get("order"), int) else 999,
                    "system": str(meta.get("system") or ""),
                    "summary": str(meta.get("summary") or ""),
                    "exercises": [e for e, _ in src.exercise_ids]
                    if isinstance(src, _Source)
                    else [],
                    "broken": str(broken) if broken is not None else None,
                }
            )
        rows.sort(key=lambda r: (r["chapter"], r["order"], r["slug"]))
        titles: dict[int, str] = {}
        for r in rows:  # a chapter's title may be given by any of its lessons
            if r["chapter_title"]:
                titles.setdefault(r["chapter"], r["chapter_title"])
        for r in rows:
            r["chapter_title"] = titles.get(r["chapter"], f"Chapter {r['chapter']}")
        return rows

    def lesson(self, slug: str) -> Lesson:
        """The built lesson ``slug``; ``UnknownLesson`` or the lesson's ``ContentError``."""
        for path, src, s in self._index():
            if s != slug:
                continue
            if isinstance(src, ContentError):
                raise src
            built = self._build(path, src)
            if isinstance(built, ContentError):
                raise built
            return built
        raise UnknownLesson(slug)

    def _build(self, path: Path, src: _Source) -> Lesson | ContentError:
        """The built lesson of ``path`` (or its error), built again when the file changed
        or its system did (a YAML system's spec is a new object after an edit)."""
        try:
            spec: SystemSpec | None = self.spec_of(str(src.meta.get("system")))
        except (ContentError, KeyError):
            spec = None  # build_lesson names the mistake
        with self._lock:
            mtime = self._sources[path][0]
            hit = self._built.get(path)
            if hit is None or hit[0][0] != mtime or hit[0][1] is not spec:
                try:
                    built: Lesson | ContentError = build_lesson(src, self.spec_of, self.derive_fn)
                except ContentError as exc:
                    built = exc
                hit = ((mtime, spec), built)
                self._built[path] = hit
        return hit[1]

    def _cheap(self, src: _Source) -> bool:
        """Whether building this lesson needs no long derivation: its system's is on
        disk already (a course's own YAML systems are derived when they are read; the
        built-in ones by the server's warm-up), or the course derives by its own
        function (tests). Such lessons are built when the course is listed."""
        if self.derive_fn is not _default_derive:
            return True
        try:
            return cache_path(self.spec_of(str(src.meta.get("system")))).exists()
        except (ContentError, KeyError, ValueError, OSError):
            return False  # the front matter check names this mistake

    def exercise(self, exercise_id: str) -> Exercise:
        """The exercise ``exercise_id`` of whichever lesson declares it."""
        for _path, src, slug in self._index():
            if isinstance(src, _Source) and any(e == exercise_id for e, _ in src.exercise_ids):
                lesson = self.lesson(slug)
                return next(e for e in lesson.exercises if e.id == exercise_id)
        raise UnknownExercise(exercise_id)

    def _sources_ok(self) -> list[_Source]:
        return [src for _p, src, _s in self._index() if isinstance(src, _Source)]

    def neighbours(self, slug: str) -> tuple[dict | None, dict | None]:
        rows = [r for r in self.summaries() if r["broken"] is None or r["slug"] == slug]
        slugs = [r["slug"] for r in rows]
        if slug not in slugs:
            return None, None
        k = slugs.index(slug)
        pick = lambda r: {"slug": r["slug"], "title": r["title"]}  # noqa: E731
        return (
            pick(rows[k - 1]) if k > 0 else None,
            pick(rows[k + 1]) if k + 1 < len(rows) else None,
        )

    def check(
        self,
        progress: Callable[[str], None] | None = None,
        *,
        warn: Callable[[str], None] | None = None,
        on_error: Callable[[str], None] | None = None,
        math: bool = True,
    ) -> tuple[int, list[str]]:
        """Validate and derive every YAML system, build every lesson, run every
        exercise's test answers and render every math span with KaTeX (``math``):
        ``(number of files, errors as file:line: message)``, files relative to the
        course folder. ``warn`` hears what could not be checked (no node for KaTeX);
        ``on_error`` hears each error as it is found (after the ``progress`` of its file)."""
        errors = _Reported(on_error)
        count = 0
        root = self.root
        spans: list[mathcheck.MathSpan] = []
        for f in self.system_files():
            count += 1
            if progress is not None:
                progress(f"system: {relative(f, root)}")
            try:
                self._system(f)
            except ContentError as exc:
                errors.append(exc.relative_to(root))
        for path, src, slug in self._index():
            count += 1
            if progress is not None:
                progress(slug)
            if isinstance(src, ContentError):
                errors.append(src.relative_to(root))
                continue
            try:
                lesson = self.lesson(slug)
            except ContentError as exc:
                errors.append(exc.relative_to(root))
                continue
            for ex in lesson.exercises:
                errors.extend(ex.run_tests(root))
            errors.extend(self._check_motion(lesson))
            errors.extend(self._check_state(lesson))
            spans.extend(self._math_of(path, lesson))
        if math:
            if progress is not None:
                progress(f"math: {len(spans)} formulas rendered with KaTeX")
            found, warning = mathcheck.render_errors(spans)
            errors.extend(found)
            if warning is not None and warn is not None:
                warn(warning)
        return count, list(errors)

    def _math_of(self, path: Path, lesson: Lesson) -> list[mathcheck.MathSpan]:
        """Every formula a student sees in this lesson, with the line it is written on
        (the first line of the file holding its source, else the file)."""
        name = relative(path, self.root)
        try:
            lines = path.read_text(encoding="utf-8").split("\n")
        except (OSError, UnicodeDecodeError):
            lines = []

        def where(tex: str) -> str:
            probe = tex.strip().split("\n")[0][:60]
            k = next((k for k, ln in enumerate(lines) if probe and probe in ln), None)
            return f"{name}:{k + 1}" if k is not None else name

        texts = [lesson.body, *(_inline(o) for o in lesson.meta.get("objectives", []))]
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

    def _check_motion(self, lesson: Lesson) -> list[str]:
        """Every exercise whose answer is a piece of a model: its correct test answers
        must build a model that moves as the true one (a short run); an exercise with
        ``motion: {…}`` settings must be such a piece."""
        name = relative(Path(lesson.path), self.root)
        spec = self.spec_of(lesson.meta["system"])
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
                if t.outcome != "correct":
                    continue
                job = motion.MotionJob.for_exercise(
                    ex, spec, t.answer, lesson_meta=lesson.meta, duration=0.5
                )
                reply = motion.run(job)
                if not reply["ok"]:
                    problem = reply["reason"]
                elif [d["kind"] for d in reply["diagnoses"]] != ["same"]:
                    problem = reply["diagnoses"][0]["message"]
                else:
                    continue
                errors.append(
                    f"{name}:{t.line}: exercise {ex.id!r}: test answer {t.answer!r} (declared "
                    f"correct) does not move as the true model: {problem}"
                )
        return errors

    def _check_state(self, lesson: Lesson) -> list[str]:
        """The initial state and input against the rules of a live session."""
        meta, path = lesson.meta, Path(lesson.path)
        name = relative(path, self.root)
        src = self._sources[path][1]
        raw = src.meta if isinstance(src, _Source) else {}
        der = self.derive_fn(self.spec_of(meta["system"]))
        problems = start_problems(
            der, qd0=meta.get("qd0"), input=meta.get("input"), params=meta.get("params")
        )
        return [f"{name}:{_line(raw, key)}: {message}" for key, message in problems]
