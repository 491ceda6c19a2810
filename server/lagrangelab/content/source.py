"""Reading a lesson file: its YAML front matter and its directive blocks, with line numbers.

The cheap part of loading a lesson (no derivation, no expression parsed): the front
matter between ``---`` lines, the Markdown tokens of the body and each fenced directive
(``{exercise}``, ``{compare}``, ``{derived}``, ``{widget}``, ``{try}``, ``{note}``)
with its data and the line it starts on. YAML mappings carry their line numbers
(``__line__``, ``__lines__``) so that every later mistake names ``file:line``.

>>> import tempfile, pathlib
>>> path = pathlib.Path(tempfile.mkdtemp()) / "01-a.md"
>>> _ = path.write_text("---\\ntitle: A\\n---\\n```{note}\\nLook.\\n```\\n")
>>> src = read_source(path)
>>> src.meta["title"], [(name, data, line) for _k, name, data, line in src.blocks]
('A', [('note', 'Look.\\n', 4)])
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from markdown_it.token import Token

from ..systems.yaml_loader import ContentError, _LineLoader, yaml_problem
from .markdown import MD

__all__ = ["CALLOUTS", "WIDGETS", "LessonSource", "clean", "line_of", "read_source"]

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


@dataclass
class LessonSource:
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


def clean(data: Any) -> Any:
    if isinstance(data, dict):
        return {k: clean(v) for k, v in data.items() if not str(k).startswith("__")}
    if isinstance(data, list):
        return [clean(v) for v in data]
    return data


def line_of(d: Any, key: str | None = None, default: int = 1) -> int:
    if isinstance(d, dict):
        if key is not None and key in d.get("__lines__", {}):
            return d["__lines__"][key]
        return d.get("__line__", default)
    return default


def read_source(path: Path) -> LessonSource:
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
    tokens = MD.parse("\n".join(lines[body_offset:]))
    source = LessonSource(path, meta, tokens, [])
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
            data = clean(data)
        elif name in CALLOUTS:
            data = tok.content
        else:
            known = "exercise, compare, derived, widget, " + ", ".join(CALLOUTS)
            raise ContentError(path, first, f"unknown directive {{{name}}}; known: {known}")
        source.blocks.append((k, name, data, first))
    return source
