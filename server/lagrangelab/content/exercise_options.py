"""The options of an exercise beyond its answer: further accepted answers (``accept:``),
the rounding of a numeric answer (``tolerance:``, ``atol:``, ``sigfigs:``), where its
answer moves (``motion:``), a variant per student (``variants:``, with the ``{{name}}``
placeholders that show it), and the typical mistake of a Christoffel symbol read in the
other convention (a feedback rule added without being asked).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import sympy as sp

from ..exercises.checker import FeedbackRule
from ..systems.yaml_loader import ContentError
from .expressions import Expressions, kind_of, resolve
from .source import clean, line_of
from .variants import VariantError, placeholders, values_of

__all__ = [
    "MOTION_KEYS",
    "accepted_answers",
    "convention_rules",
    "motion_of",
    "placeholder_problems",
    "rounding_of",
    "variants_of",
]

# ``motion:`` of an exercise: where its answer moves (simulation/answer_motion/)
MOTION_KEYS = {"q0", "qd0", "duration"}


def accepted_answers(x: Expressions, data: dict, ranges, kind: str) -> list[FeedbackRule]:
    """The ``accept:`` entries: further answers that count as correct (score 1), each an
    expression or reference, or ``{answer: …, feedback: …}`` with its own message."""
    raw = data.get("accept")
    if raw is None:
        return []
    path, line = x.path, line_of(data, "accept")
    entries = raw if isinstance(raw, list) else [raw]
    out = []
    for entry in entries:
        where = line_of(entry, "answer", line) if isinstance(entry, dict) else line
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
        if kind_of(value) != kind_of(
            x.parse(data["answer"], line_of(data, "answer"), names=ranges)
        ):
            raise ContentError(
                path,
                where,
                f"accept: {text!r} is {kind_of(value)}, the answer is {kind}",
            )
        free = sorted({s.name for s in value.free_symbols} - set(ranges))
        if free:
            raise ContentError(
                path, where, f"accept: {text!r} uses {', '.join(free)}, not in 'symbols'"
            )
        out.append(FeedbackRule(value, message, 1.0, "accepted"))
    return out


def rounding_of(path: Path, data: dict, expected: Any) -> dict[str, Any]:
    """``tolerance:`` (relative, in (0, 0.5)), ``atol:`` (absolute, > 0) and ``sigfigs:``
    (a whole number 1…15) of an exercise whose answer is a number."""
    out: dict[str, Any] = {}
    for key, low, high in (("tolerance", 0.0, 0.5), ("atol", 0.0, None)):
        if key not in data:
            continue
        v = data[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not v > low:
            raise ContentError(path, line_of(data, key), f"'{key}' is a number > 0, got {v!r}")
        if high is not None and v >= high:
            raise ContentError(
                path, line_of(data, key), f"'{key}' is relative (0.001 = 0.1 %): below {high}"
            )
        out[key] = float(v)
    if "sigfigs" in data:
        v = data["sigfigs"]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 15:
            raise ContentError(
                path, line_of(data, "sigfigs"), f"'sigfigs' is a whole number 1…15, got {v!r}"
            )
        out["sigfigs"] = v
    if out and not _numeric(expected):
        keys = ", ".join(sorted(out))
        raise ContentError(
            path,
            line_of(data, next(iter(out))),
            f"{keys}: only for an answer that is a number (this one has symbols; it is "
            "compared exactly at sampling points)",
        )
    return out


def motion_of(path: Path, data: dict, n: int) -> Any:
    """``motion:`` of an exercise: ``false`` (the page offers no motion of the answer), or
    ``{q0: [...], qd0: [...], duration: s}`` — where the answer's motion starts (default:
    the lesson's ``q0``/``qd0``) and how long it runs (default 2 s, at most 10)."""
    if "motion" not in data:
        return None
    raw, line = data["motion"], line_of(data, "motion")
    if raw is False or raw is True:
        return None if raw else False
    if not isinstance(raw, dict):
        raise ContentError(path, line, "'motion' is false or a mapping {q0, qd0, duration}")
    out: dict[str, Any] = {}
    for key, value in clean(raw).items():
        where = line_of(raw, key, line)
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


def convention_rules(x: Expressions, answer: str, ranges) -> list[FeedbackRule]:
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


def variants_of(
    x: Expressions, data: dict, ranges, params: dict
) -> tuple[dict[str, tuple[float, ...]], dict[str, float]]:
    """``variants:`` of an exercise: each name (a parameter of the lesson's system or a
    symbol of the exercise) → its values (:func:`~.variants.values_of`), and the lesson's
    own value of each name (``params:``, else the parameter's default, else the middle
    value of its list). A parameter's values stay inside its slider range."""
    if "variants" not in data:
        return {}, {}
    raw, line = data["variants"], line_of(data, "variants")
    spec = x.der.spec
    parameters = {p.name: p for p in spec.parameters}
    allowed = sorted(set(parameters) | set(ranges))
    if not isinstance(raw, dict) or not clean(raw):
        raise ContentError(
            x.path,
            line,
            "'variants' maps names to a range [low, high, step] or a list of values, "
            "e.g. {m2: [0.5, 2.0, 0.1], l1: [0.8, 1.0, 1.2]}",
        )
    space: dict[str, tuple[float, ...]] = {}
    defaults: dict[str, float] = {}
    for name, entry in clean(raw).items():
        where = line_of(raw, name, line)
        if name not in allowed:
            raise ContentError(
                x.path,
                where,
                f"variants.{name}: not a parameter of {spec.id} or a symbol of this "
                f"exercise; allowed: {', '.join(allowed)}",
            )
        try:
            values = values_of(entry)
        except VariantError as exc:
            raise ContentError(x.path, where, f"variants.{name}: {exc}") from None
        p = parameters.get(name)
        if p is not None:
            outside = [v for v in values if not p.min <= v <= p.max or (p.positive and v <= 0)]
            if outside:
                raise ContentError(
                    x.path,
                    where,
                    f"variants.{name}: {outside[0]:g} is outside the range of {name}, "
                    f"[{p.min:g}, {p.max:g}]",
                )
            defaults[name] = float(params.get(name, p.default))
        else:
            defaults[name] = values[len(values) // 2]
        space[name] = values
    return space, defaults


def placeholder_problems(path: Path, data: dict, space: dict) -> None:
    """Every ``{{name}}`` in the prompt, hints, solution, feedback messages and test
    answers names a variant of this exercise (ContentError at its line otherwise)."""
    texts: list[tuple[str, Any, int]] = []
    for key in ("prompt", "solution"):
        if key in data:
            texts.append((key, data[key], line_of(data, key)))
    hints = data.get("hints")
    for h in hints if isinstance(hints, list) else [hints] if hints else []:
        texts.append(("a hint", h, line_of(data, "hints")))
    for rule in data.get("feedback") or []:
        if isinstance(rule, dict):
            texts.append(("a feedback message", rule.get("message"), line_of(rule, "message")))
    for t in data.get("tests") or []:
        if isinstance(t, dict):
            texts.append(("a test answer", t.get("answer"), line_of(t)))
    for what, text, line in texts:
        for name in placeholders(str(text or "")):
            if name in space:
                continue
            declared = ", ".join(space) if space else "none: add 'variants:'"
            raise ContentError(
                path,
                line,
                f"{{{{{name}}}}} in {what}: {name} is not a variant of this exercise "
                f"(variants: {declared})",
            )
