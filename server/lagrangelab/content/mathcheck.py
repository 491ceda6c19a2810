"""Every math span of a course rendered with the KaTeX the pages use, in one batch.

The pages render with ``throwOnError: false``: a mistake (``$\\frac{1}{2$``,
``$\\thetta_1$``) shows its source in red instead of the formula. ``lagrangelab lessons
check`` finds these before a student does: it collects the spans of every built lesson
(body, prompts, hints, solutions, feedback messages) and has ``node`` render all of them
with ``node_modules/katex`` in one process (``katex_check.cjs``).

Without node or KaTeX the check is skipped with a warning saying so — never silently.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["KATEX", "MathSpan", "math_spans", "render_errors"]

KATEX = Path(__file__).resolve().parents[3] / "node_modules" / "katex"
SCRIPT = Path(__file__).with_name("katex_check.cjs")
_SPAN = re.compile(r'<(span|div) class="math (inline|block)">(.*?)</\1>', re.S)
_DOLLARS = re.compile(r"\$([^$]+)\$")


@dataclass(frozen=True)
class MathSpan:
    """One formula and where it is: ``where`` is ``file:line`` (or the file)."""

    tex: str
    display: bool
    where: str


def math_spans(html_text: str, where: str) -> list[MathSpan]:
    """The math spans of rendered HTML (``<span class="math inline">…</span>``)."""
    return [
        MathSpan(html.unescape(m.group(3)), m.group(2) == "block", where)
        for m in _SPAN.finditer(html_text)
    ]


def dollar_spans(text: str, where: str) -> list[MathSpan]:
    """The ``$…$`` spans of a plain-text feedback message."""
    return [MathSpan(m.group(1), False, where) for m in _DOLLARS.finditer(text)]


def render_errors(
    spans: Sequence[MathSpan], *, katex: Path = KATEX, node: str | None = None
) -> tuple[list[str], str | None]:
    """``(errors as "where: message", warning)``: the spans KaTeX cannot render, or no
    errors and a warning when the check could not run (no node, no KaTeX, node failed)."""
    if not spans:
        return [], None
    node = node or shutil.which("node")
    if node is None:
        return [], "math not checked: node is not installed (KaTeX runs in node)"
    if not (katex / "package.json").is_file():
        return [], f"math not checked: KaTeX is not installed at {katex} (run npm ci)"
    payload = json.dumps([{"tex": s.tex, "display": s.display} for s in spans])
    try:
        done = subprocess.run(
            [node, str(SCRIPT), str(katex)],
            input=payload,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        results = json.loads(done.stdout) if done.returncode == 0 else None
    except (OSError, subprocess.TimeoutExpired, json.JSONDecodeError):
        results = None
    if not isinstance(results, list) or len(results) != len(spans):
        return [], "math not checked: node could not run KaTeX"
    errors = [
        f"{s.where}: math ${s.tex}$ does not render: {msg}"
        for s, msg in zip(spans, results, strict=True)
        if msg is not None
    ]
    return errors, None
