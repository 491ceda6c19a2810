"""A lesson built from its source: the system derived, each directive rendered in place.

``{exercise}`` becomes a placeholder the page fills (:class:`~.exercise.Exercise`),
``{compare}`` a figure with its verdict (:mod:`~.compare`), ``{widget}`` an element the
page's widget module takes over, ``{derived}`` the engine's result as display math, and
``{try}``/``{note}`` a callout.
"""

from __future__ import annotations

import html
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from markdown_it.token import Token

from ..mechanics.spec import SystemSpec
from ..systems.yaml_loader import ContentError
from .compare import build_compare, compare_html
from .exercise import Exercise, build_exercise
from .expressions import Expressions
from .front_matter import check_front_matter, slug_of
from .markdown import MD, math_html, render_inline, render_markdown
from .source import CALLOUTS, LessonSource, line_of

__all__ = ["Lesson", "build_lesson"]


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
        out["objectives"] = [render_inline(o) for o in self.meta.get("objectives", [])]
        for k in ("params", "q0", "qd0", "input", "steps"):
            out[k] = self.meta.get(k)
        out["body"] = self.body
        out["exercises"] = [e.public() for e in self.exercises]
        return out


def build_lesson(source: LessonSource, spec_of: Callable[[str], SystemSpec], derive_fn) -> Lesson:
    """Resolve, parse and render a lesson (derives its system: may take a while once)."""
    path, meta = source.path, source.meta
    slug = slug_of(path, meta)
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
                    line_of(meta, "steps"),
                    f"no step {s!r} in {spec.id}; known: {', '.join(known)}",
                )
    x = Expressions(path, spec, der)
    tokens = list(source.tokens)
    exercises, comparisons = [], []
    for k, name, data, first in source.blocks:
        if name == "exercise":
            ex = build_exercise(x, slug, data, first, clean.get("params"))
            exercises.append(ex)
            content = f'<div class="exercise" data-exercise="{html.escape(ex.id)}"></div>'
        elif name == "compare":
            c = build_compare(x, data, first)
            comparisons.append(c)
            content = compare_html(c)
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
            content = f'<div class="derived">{math_html(tex)}</div>'
        else:
            content = (
                f'<aside class="callout {name}"><p class="callout-title">{CALLOUTS[name]}</p>'
                f"{render_markdown(data)}</aside>"
            )
        block = Token("html_block", "", 0)
        block.content = content + "\n"
        tokens[k] = block
    body = MD.renderer.render(tokens, MD.options, {})
    return Lesson(slug, str(path), clean, body, tuple(exercises), tuple(comparisons))
