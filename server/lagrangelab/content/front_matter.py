"""The front matter of a lesson, checked: its keys, its system, its start values.

``title``, ``summary``, ``system``, ``chapter``, ``order`` and ``objectives`` are required;
``params`` must name parameters of the system inside their ranges; ``q0``/``qd0`` are
lists of numbers (``q0`` one per coordinate); ``steps`` names derivation steps (checked
once the system is derived, in :func:`~lagrangelab.content.lesson.build_lesson`).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

from ..mechanics.spec import SystemSpec
from ..systems.yaml_loader import ContentError
from .source import clean, line_of

__all__ = ["FRONT_KEYS", "check_front_matter", "slug_of"]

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


def slug_of(path: Path, meta: dict) -> str:
    slug = meta.get("slug") or re.sub(r"^\d+[-_]", "", path.stem)
    if not isinstance(slug, str) or not re.fullmatch(r"[a-z0-9][a-z0-9-]*", slug):
        raise ContentError(path, line_of(meta, "slug"), f"bad slug {slug!r} (a-z, 0-9 and -)")
    return slug


def check_front_matter(path: Path, meta: dict, spec_of: Callable[[str], SystemSpec]) -> dict:
    """Validate the front matter; returns it without line bookkeeping."""
    unknown = [k for k in meta if not k.startswith("__") and k not in FRONT_KEYS]
    if unknown:
        k = unknown[0]
        raise ContentError(
            path, line_of(meta, k), f"unknown key {k!r}; known: {', '.join(sorted(FRONT_KEYS))}"
        )
    for key, kind in (("title", str), ("summary", str), ("system", str)):
        if not isinstance(meta.get(key), kind) or not meta[key].strip():
            raise ContentError(path, line_of(meta, key), f"'{key}' is required (text)")
    for key in ("chapter", "order"):
        if not isinstance(meta.get(key), int) or isinstance(meta.get(key), bool):
            raise ContentError(path, line_of(meta, key), f"'{key}' is required (a whole number)")
    objectives = meta.get("objectives")
    if not (
        isinstance(objectives, list) and objectives and all(isinstance(o, str) for o in objectives)
    ):
        raise ContentError(
            path, line_of(meta, "objectives"), "'objectives' is a list of learning objectives"
        )
    try:
        spec = spec_of(meta["system"])
    except ContentError:
        raise
    except KeyError:
        raise ContentError(
            path, line_of(meta, "system"), f"unknown system {meta['system']!r}"
        ) from None
    params = meta.get("params") or {}
    if not isinstance(params, dict):
        raise ContentError(path, line_of(meta, "params"), "'params' maps parameter names to values")
    for name, value in clean(params).items():
        line = line_of(params, name)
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
            raise ContentError(path, line_of(meta, key), f"'{key}' is a list of numbers")
        want = spec.n if key == "q0" else None
        if want is not None and len(value) != want:
            raise ContentError(
                path, line_of(meta, key), f"'{key}' has {len(value)} entries; {spec.id} has {want}"
            )
    steps = meta.get("steps")
    if steps is not None and not (
        isinstance(steps, list) and all(isinstance(s, str) for s in steps)
    ):
        raise ContentError(path, line_of(meta, "steps"), "'steps' is a list of derivation step ids")
    if meta.get("input") is not None and not isinstance(meta["input"], dict):
        raise ContentError(path, line_of(meta, "input"), "'input' is a mapping like {type: lqr}")
    return clean(meta)
