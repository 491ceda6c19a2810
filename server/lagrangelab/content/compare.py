"""``{compare}``: a formula as a text prints it against the engine's, with the verdict.

The author writes the printed formula (``printed:``), the engine's result (``engine:``,
usually a ``derivation.…`` reference) and the verdict they expect (``expect: agrees`` or
``differs``); the verdict is computed here by the answer checker and must match. When
they differ, the checker's sentence (written for a student) is rephrased to compare two
texts. The figure is rendered by :func:`compare_html`.
"""

from __future__ import annotations

import html
import json
from typing import Any

import sympy as sp

from ..exercises.checker import Checker
from ..mechanics import cache as disk_cache
from ..systems.yaml_loader import ContentError
from .expressions import Expressions
from .markdown import feedback_html, math_html, render_markdown
from .source import line_of

__all__ = ["COMPARE_KEYS", "build_compare", "compare_html"]

# ``quote``: the source's own text of the formula, verbatim (OCR and all), or a list of
# such excerpts — what ``printed`` transcribes; tests/test_seed_quotes.py finds each in
# the transcripts and reads it back to check the transcription
COMPARE_KEYS = {"source", "printed", "engine", "expect", "note", "quote"}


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


def build_compare(x: Expressions, data: dict, first: int) -> dict[str, Any]:
    path = x.path
    unknown = [k for k in data if not k.startswith("__") and k not in COMPARE_KEYS]
    if unknown:
        raise ContentError(
            path,
            line_of(data, unknown[0]),
            f"unknown key {unknown[0]!r}; known: {', '.join(sorted(COMPARE_KEYS))}",
        )
    for key in ("source", "printed", "engine", "expect"):
        if key not in data:
            raise ContentError(path, first, f"a {{compare}} block needs '{key}'")
    quote = data.get("quote", [])
    quotes = [quote] if isinstance(quote, str) else quote
    if not isinstance(quotes, list) or not all(isinstance(q, str) and q.strip() for q in quotes):
        raise ContentError(path, line_of(data, "quote"), "'quote' is a text or a list of texts")
    printed = x.parse(data["printed"], line_of(data, "printed"))
    engine = x.parse(data["engine"], line_of(data, "engine"))
    correct, message = _compare_verdict(x, printed, engine)
    found = "agrees" if correct else "differs"
    if data["expect"] not in ("agrees", "differs"):
        raise ContentError(path, line_of(data, "expect"), "'expect' is agrees or differs")
    if data["expect"] != found:
        raise ContentError(
            path,
            line_of(data, "expect"),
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
        "note": render_markdown(str(data.get("note", ""))) if data.get("note") else "",
        "line": first,
    }


def _compare_verdict(x: Expressions, printed: sp.Basic, engine: sp.Basic) -> tuple[bool, str]:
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


def compare_html(c: dict) -> str:
    verdict = (
        "The engine agrees with the text."
        if c["verdict"] == "agrees"
        else (f"They differ: {feedback_html(c['detail'])}.")
    )
    return (
        f'<figure class="compare" data-verdict="{c["verdict"]}">'
        f"<figcaption>{html.escape(c['source'])}</figcaption>"
        '<div class="compare-cols">'
        f'<div><p class="compare-label">The text prints</p>{math_html(c["printed"])}</div>'
        f'<div><p class="compare-label">The engine derives</p>{math_html(c["engine"])}</div>'
        "</div>"
        f'<p class="compare-verdict">{verdict}</p>{c["note"]}</figure>'
    )
