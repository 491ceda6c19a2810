"""The course says only what the sources print: every quote is checked against the seeds.

The seeds are the OCR transcripts the course is written from (Spong's chapter 6 with the
course notes that follow it, and the slides of lecture L9). They live beside the
repository, in ``../shared/seeds``; without them these tests are skipped, loudly.

Three checks, over every lesson the course holds (found by globbing, no list):

* **compare blocks.** Every ``{compare}`` has a ``quote``: the source's text, verbatim.
  Each quote must occur in the seed the ``source`` names — inside the equation it cites,
  when it cites one such as ``(6.4.20)`` — up to whitespace, LaTeX spelling (braces,
  ``\\mathbf``, ``\\ell``) and the OCR garbles listed in :data:`OCR`. Where the quote can be
  read as a formula (the project's safe parser, the system's symbols, the source's own
  abbreviations of :data:`NOTATION`), ``printed`` must equal the quote or one of its
  parts by meaning: the transcription is faithful, misprints included.
* **"prints" sentences.** In the Markdown, the notes, hints, solutions and feedback, a
  sentence that says a source *prints* something quotes it as the first ``$…$`` after the
  verb; that formula must occur in the seed, and in every equation the sentence cites.
* **feedback rules "as printed".** A feedback rule whose message says its answer is
  printed in an equation must match a formula of that equation by meaning.

The OCR table is short and explicit on purpose: a garble is a reading of the scan, not a
licence to rewrite what the book says.
"""

from __future__ import annotations

import itertools
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.content.expressions import Expressions
from lagrangelab.content.source import read_source
from lagrangelab.exercises.checker import Checker
from lagrangelab.mathtext.errors import ParseError
from lagrangelab.mathtext.parser import Parser
from lagrangelab.systems.yaml_loader import LESSONS

ROOT = Path(__file__).resolve().parents[1]
SEEDS = Path(os.environ.get("LAGRANGELAB_SEEDS") or ROOT.parent / "shared" / "seeds")
SEED_FILES = {
    "spong": "spong-ch6-lagrange-equations.txt",
    "lecture": "lecture-L9-lagrangian-dynamics.txt",
}

# OCR garbles of the transcripts: what the scan reads → what the page prints. Each is a
# subscript the OCR split into two symbols; the same fix applies to seed and quote.
OCR = {
    # Spong (6.4.20)–(6.4.22): ℓ_{c1}, ℓ_{c2} read as "ℓ_1 c_1", "ℓ_2 c_2" (the c moved
    # out of the subscript); the V₁ line above (6.4.20) has the same ℓ_{c1} unbroken
    r"\ell_1 c_1": r"\ell_{c1}",
    r"\ell_2 c_2": r"\ell_{c2}",
}

# The sources' own abbreviations (defined in the text), as formulas of the system's
# symbols: keyed by seed and system, applied when a quote is read as a formula.
NOTATION: dict[tuple[str, str], dict[str, str]] = {
    # Spong (6.4.19): c_121 = … = −m₂ℓ₁ℓ_c2 sin q₂ =: h
    ("spong", "planar_elbow"): {"h": "-m2 l1 lc2 sin(q2)"},
    # the lecture's falling point: "a point with mass m and velocity v", h its height
    ("lecture", "falling_mass"): {"v": "h_dot", "a": "h_ddot"},
    # the lecture's simple arm: c_i = cos θ_i, s_23 = sin(θ₂ + θ₃) …
    ("lecture", "mls_3link"): {
        "c2": "cos(theta2)",
        "s2": "sin(theta2)",
        "c3": "cos(theta3)",
        "s3": "sin(theta3)",
        "c23": "cos(theta2 + theta3)",
        "s23": "sin(theta2 + theta3)",
    },
}

# Comparisons whose ``printed`` is not the quote itself but the quote put to work, as the
# block's note explains: (lesson file, start of the source) → what was done to the quote.
# Their quotes are still found in the transcript; only the reading back is left out.
TRANSCRIBED = {
    ("11-remote-elbow.md", "Spong (6.4.25)"): "the kinetic energy of the printed v_c2",
    (
        "12-regressor.md",
        "Spong transcript, notes after Example 6.4.3, 6-parameter form, the coefficient",
    ): "θ₄ + θ₅ times g, their common column y₁₄ = y₁₅ = g cos q₁",
    ("14-puma-560.md", "Lecture L9, Part II"): "g₁C₂ + g₃S₂ in the engine's frames",
    ("15-grasp.md", "Spong (6.4.13)"): "the Jacobian of the fingertip, ℓ₂ in place of ℓ_c2",
}

LABEL = re.compile(r"\((\d+\.\d+\.\d+)\)")
PRINTS = re.compile(r"\b(?:print|prints|printed)\b", re.I)
PRINTED_RULE = re.compile(r"\bThat is\b[^.;]*\bprint", re.I)  # "That is the printed (6.4.22)"
MATH = re.compile(r"(?<!\$)\$([^$]+)\$(?!\$)")


def seeds_or_skip() -> Path:
    missing = [f for f in SEED_FILES.values() if not (SEEDS / f).is_file()]
    if missing:
        pytest.skip(
            f"SEED TRANSCRIPTS MISSING: {', '.join(missing)} not in {SEEDS} — the course's "
            "quotes are NOT checked (set LAGRANGELAB_SEEDS to the folder that holds them)"
        )
    return SEEDS


@cache
def seed_text(name: str) -> str:
    return (seeds_or_skip() / SEED_FILES[name]).read_text(encoding="utf-8")


# --- normalizing LaTeX for a textual match ---------------------------------------------------
_DROP = (
    r"\mathbf",
    r"\boldsymbol",
    r"\mathrm",
    r"\mathit",
    r"\operatorname",
    r"\text",
    r"\left",
    r"\right",
    r"\bigl",
    r"\bigr",
    r"\Bigl",
    r"\Bigr",
    r"\big",
    r"\Big",
    r"\displaystyle",
    r"\,",
    r"\;",
    r"\!",
    r"\quad",
)


def normal(tex: str) -> str:
    """LaTeX reduced to what is printed: OCR garbles fixed, no spaces, no braces."""
    for old, new in OCR.items():
        tex = re.sub(r"\s*".join(map(re.escape, old.split())), lambda _m, n=new: n, tex)
    tex = tex.replace("ℓ", r"\ell").replace("−", "-").replace("′", "'")
    for word in _DROP:
        tex = re.sub(re.escape(word) + (r"(?![A-Za-z])" if word[-1].isalpha() else ""), " ", tex)
    tex = re.sub(r"\\[td]frac(?![A-Za-z])", r"\\frac", tex)
    tex = re.sub(r"\\ell(?![A-Za-z])", "l", tex)
    tex = re.sub(r"\\cdot(?![A-Za-z])|\*|&", " ", tex)
    tex = re.sub(r"_\{([^}]*)\}", lambda m: "_" + m.group(1).replace("_", ""), tex)  # l_{c_1}
    tex = re.sub(r"[{}\s]", "", tex)
    return tex


# --- where a source is, and what it prints ------------------------------------------------------
def seeds_named(text: str) -> list[str]:
    """The seeds a source line or sentence names: Spong, or lecture L9 (its slides and
    tables)."""
    out = []
    if re.search(r"Spong|\(\d+\.\d+\.\d+\)", text):
        out.append("spong")
    if re.search(r"[Ll]ecture|slide|Table A\d|Part I", text):
        out.append("lecture")
    return out


def cited(text: str) -> list[str]:
    """Equation numbers a text cites, ranges such as (6.4.20)–(6.4.22) expanded."""
    out: list[str] = []
    for m in re.finditer(r"\((\d+)\.(\d+)\.(\d+)\)(?:\s*[–-]\s*\((\d+)\.(\d+)\.(\d+)\))?", text):
        a, b, c = int(m.group(1)), int(m.group(2)), int(m.group(3))
        last = (
            int(m.group(6))
            if m.group(4) and (m.group(4), m.group(5)) == (m.group(1), m.group(2))
            else c
        )
        out.extend(f"{a}.{b}.{k}" for k in range(c, last + 1))
    return out


@cache
def displays(name: str) -> list[str]:
    """The seed's math, one display or inline formula each."""
    text = seed_text(name)
    out = re.findall(r"\$\$(.+?)\$\$", text, re.S)
    rest = re.sub(r"\$\$(.+?)\$\$", " ", text, flags=re.S)
    out += re.findall(r"\$([^$]+)\$", rest)
    return out


@cache
def chunk(number: str) -> str:
    """What Spong prints under one equation number: from the previous numbered display
    (exclusive) to this one (inclusive) — the unnumbered lines above a number belong to
    it, as (6.4.20)'s V₁ and V₂ lines do. The transcript repeats some pages; every copy
    counts."""
    text = seed_text("spong")
    blocks = re.findall(r"\$\$(.+?)\$\$", text, re.S)
    out, pending = [], []
    for block in blocks:
        pending.append(block)
        labels = LABEL.findall(block)
        if labels:
            if number in labels:
                out.extend(pending)
            pending = []
    return "\n".join(out)


def found(quote: str, where: str) -> bool:
    return normal(quote) in normal(where)


# --- reading a quote as a formula ------------------------------------------------------------
def _split_top(tex: str, seps: tuple[str, ...]) -> list[str]:
    parts, depth, cur, k = [], 0, [], 0
    while k < len(tex):
        ch = tex[k]
        if tex.startswith("\\begin{", k):  # a matrix environment is one item
            depth += 1
        elif tex.startswith("\\end{", k):
            depth -= 1
        if ch in "({[":
            depth += 1
        elif ch in ")}]":
            depth -= 1
        if depth == 0:
            sep = next((s for s in seps if tex.startswith(s, k)), None)
            if sep is not None and not (sep == "=" and tex[k - 1 : k] in ":<>"):
                parts.append("".join(cur))
                cur = []
                k += len(sep)
                continue
        cur.append(ch)
        k += 1
    parts.append("".join(cur))
    return [p for p in (p.strip() for p in parts) if p]


def _top(tex: str, old: str, new: str) -> str:
    """Replace ``old`` outside brackets and matrix environments only."""
    return new.join(_split_top(tex, (old,))) if old in tex else tex


def pieces(tex: str) -> list[str]:
    """A formula and its parts: the whole, each line of an aligned block, each side of
    every ``=`` (``:=`` and ``=:`` included), each item of a comma list. Matrix
    environments stay whole."""
    tex = LABEL.sub(" ", tex)
    tex = re.sub(r"\\(?:begin|end)\{(?:aligned|align\*?|array)\}(?:\{[^}]*\})?", " ", tex)
    tex = re.sub(r"\\quad|\\qquad|\\therefore|\\boxed|\\approx", " ", tex)
    tex = tex.replace(":=", "=").replace("=:", "=")
    joined = _top(_top(tex, "\\\\", " "), "&", " ")  # one entry broken over lines
    out = [tex, joined, *_split_top(joined, ("=",))]
    for line in _split_top(tex, ("\\\\",)):
        line = _top(line, "&", " ")
        out.append(line)
        for item in _split_top(line, (",", ";")):
            out.append(item)
            sides = _split_top(item, ("=",))
            out.extend(sides)
            if len(sides) > 1:  # a chain a = b = c: each adjacent equation too
                out.extend(f"{a} = {b}" for a, b in itertools.pairwise(sides))
    return list(dict.fromkeys(p for p in out if p.strip()))


def _letters(tex: str) -> str:
    """OCR LaTeX juxtaposes one-letter symbols (``mgl``, ``m_2r_1^2``); the parser would
    read ``ml^2`` as (m l)², so the letters are spaced out first. Commands (``\\cos``) and
    braced subscripts (``_{c2}``) stay as they are."""
    out, k = [], 0
    for m in re.finditer(
        r"\\(?:begin|end)\{[^}]*\}|\\[A-Za-z]+|_\{[^}]*\}|_[A-Za-z0-9]|[A-Za-z]+", tex
    ):
        out.append(tex[k : m.start()])
        tok = m.group()
        if tok[0] in "\\_":
            out.append(tok + " ")
        else:
            out.append(" " + " ".join(tok) + " ")
        k = m.end()
    out.append(tex[k:])
    return "".join(out)


def _kind(value: Any) -> str:
    if isinstance(value, sp.Eq):
        return "equation"
    if isinstance(value, sp.MatrixBase):
        return f"matrix {value.shape}"
    return "expression"


@dataclass
class Reader:
    """Reads source formulas in one lesson's symbols, as the lesson's own parser does."""

    x: Expressions
    seed: str

    def read(self, tex: str) -> Any | None:
        for old, new in OCR.items():
            tex = re.sub(r"\s*".join(map(re.escape, old.split())), lambda _m, n=new: n, tex)
        tex = tex.replace("\\mathbf", " ").replace("\\boldsymbol", " ")
        tex = re.sub(r"\\[td]frac(?![A-Za-z])", r"\\frac", tex)
        tex = _letters(tex)
        notation = NOTATION.get((self.seed, self.x.der.spec.id), {})
        names = {n: sp.Symbol(n) for n in self.x.ranges}
        names.update({n: sp.Symbol(n) for n in notation})
        try:
            value = Parser(names).parse(tex)
        except (ParseError, TypeError, ValueError, AttributeError):
            return None
        subs = {sp.Symbol(n): self.x.parse(v, 0) for n, v in notation.items()}
        return value.xreplace(subs) if subs else value

    def same(self, a: Any, b: Any) -> bool:
        if isinstance(a, sp.MatrixBase) != isinstance(b, sp.MatrixBase):
            return False
        if isinstance(a, sp.Eq) != isinstance(b, sp.Eq):
            return False
        if isinstance(a, sp.MatrixBase) and a.shape != b.shape:
            return False
        checker = Checker(self.x.ranges, state=self.x.state, latex_names=self.x.latex)
        return checker.compare(a, b).correct

    def matches(self, value: Any, tex: str) -> bool | None:
        """Does ``value`` equal the formula ``tex`` or one of its parts? None: unreadable."""
        read_any = False
        for part in pieces(tex):
            got = self.read(part)
            if got is None or _kind(got) != _kind(value):
                continue  # a formula of another kind (a side, a name) is no reading
            read_any = True
            if self.same(value, got):
                return True
        return False if read_any else None


# --- the course ------------------------------------------------------------------------------
@dataclass
class Block:
    path: Path
    line: int
    data: dict


def lesson_files() -> list[Path]:
    return sorted(p for p in LESSONS.rglob("*.md") if p.name.lower() != "readme.md")


def compare_blocks() -> Iterator[Block]:
    for path in lesson_files():
        for _k, name, data, first in read_source(path).blocks:
            if name == "compare":
                yield Block(path, first, data)


@cache
def _course():
    from lagrangelab.content.course import Course

    return Course(LESSONS)


@cache
def expressions(path: Path) -> Expressions:
    meta = read_source(path).meta
    spec = _course().spec_of(meta["system"])
    return Expressions(path, spec, ll.derive(spec))


def quotes_of(data: dict) -> list[str]:
    q = data.get("quote", [])
    return [q] if isinstance(q, str) else list(q)


def where(b: Block) -> str:
    return f"{b.path.name}:{b.line}"


def compare_problems(b: Block) -> list[str]:
    """What is wrong with one compare block's quote (empty: it is faithful)."""
    source = str(b.data["source"])
    names = seeds_named(source)
    if len(names) != 1:
        return [f"{where(b)}: source {source!r} must name one transcript (Spong or Lecture L9)"]
    seed = names[0]
    quotes = quotes_of(b.data)
    if not quotes:
        return [f"{where(b)}: no 'quote' — the transcript's text of {source!r}"]
    numbers = cited(source) if seed == "spong" else []
    problems = []
    for q in quotes:
        scope = "\n".join(chunk(n) for n in numbers) if numbers else seed_text(seed)
        if not found(q, scope):
            at = f"in {', '.join(f'({n})' for n in numbers)}" if numbers else ""
            problems.append(f"{where(b)}: the quote {q!r} is not in the {seed} transcript {at}")
    if problems:
        return problems
    if any(b.path.name == f and source.startswith(s) for f, s in TRANSCRIBED):
        return []
    x = expressions(b.path)
    printed = x.parse(b.data["printed"], b.line)
    reader = Reader(x, seed)
    verdicts = [reader.matches(printed, q) for q in quotes]
    if any(v is True for v in verdicts):
        return []
    if all(v is None for v in verdicts):
        return []  # the quote is prose or a general formula: found, not read
    if len(quotes) > 1 and reader.same(printed, _entries(reader, quotes, printed)):
        return []
    return [
        f"{where(b)}: printed {b.data['printed']!r} is not what {source!r} prints: "
        f"{' | '.join(quotes)}"
    ]


def _entries(reader: Reader, quotes: list[str], printed: Any) -> Any:
    """Several quotes, one entry each (``M_{22} = …``, ``M_{23} = …``): the matrix of
    their right-hand sides, in the shape of ``printed`` (row by row)."""
    if not isinstance(printed, sp.MatrixBase) or len(printed) != len(quotes):
        return None
    parts = [reader.read(_split_top(LABEL.sub(" ", q), ("=",))[-1]) for q in quotes]
    if any(p is None or isinstance(p, sp.MatrixBase | sp.Eq) for p in parts):
        return None
    return sp.ImmutableMatrix(printed.rows, printed.cols, parts)


# --- prose --------------------------------------------------------------------------------------
def _strings(data: Any) -> Iterator[str]:
    if isinstance(data, str):
        yield data
    elif isinstance(data, dict):
        for k, v in data.items():
            if not str(k).startswith("__") and k not in ("source", "printed", "engine", "quote"):
                yield from _strings(v)
    elif isinstance(data, list):
        for v in data:
            yield from _strings(v)


def prose(path: Path) -> Iterator[tuple[str, str]]:
    """``(text, context)`` for every piece of text a student reads in a lesson: the body
    outside the fences, and the texts inside directives (context: a compare's source)."""
    text = path.read_text(encoding="utf-8")
    body = re.sub(r"^```\{[a-z]+\}.*?^```", " ", text.split("\n---\n", 1)[1], flags=re.S | re.M)
    yield body, ""
    for _k, name, data, _first in read_source(path).blocks:
        context = str(data.get("source", "")) if isinstance(data, dict) else ""
        if name in ("exercise", "compare"):
            for s in _strings(data):
                yield s, context
        elif name in ("try", "note"):
            yield str(data), ""


def sentences(text: str) -> list[str]:
    out = []
    for para in re.split(r"\n\s*\n|\n(?=#|\* |- |\|)", text):  # paragraphs, headings, items
        para = re.sub(r"\s+", " ", para)
        out.extend(re.split(r"(?<=[.!?:])\s+(?=[A-Z*(\"'`])", para))
    return out


def print_claims(path: Path) -> Iterator[tuple[str, str, str]]:
    """``(sentence, quoted formula, context)`` for every sentence that says a source
    prints something: the first ``$…$`` after the verb."""
    for text, context in prose(path):
        for s in sentences(text):
            m = PRINTS.search(s)
            if not m:
                continue
            math = MATH.search(s, m.end())
            if math:
                yield s, math.group(1), context


def claim_problems(path: Path) -> list[str]:
    lesson_seeds = sorted(
        {n for b in compare_blocks() if b.path == path for n in seeds_named(str(b.data["source"]))}
    )
    problems = []
    for s, tex, context in print_claims(path):
        names = seeds_named(s) or seeds_named(context) or lesson_seeds or list(SEED_FILES)
        numbers = cited(s)
        if numbers:
            missing = [n for n in numbers if not found(tex, chunk(n))]
            if missing:
                problems.append(
                    f"{path.name}: {s!r} — ${tex}$ is not printed in "
                    + ", ".join(f"({n})" for n in missing)
                )
        elif not any(found(tex, seed_text(n)) for n in names):
            problems.append(
                f"{path.name}: {s!r} — ${tex}$ is not in the {'/'.join(names)} transcript"
            )
    return problems


def feedback_problems(path: Path) -> list[str]:
    """Feedback rules that say their answer is the printed formula of an equation."""
    problems = []
    for _k, name, data, first in read_source(path).blocks:
        if name != "exercise":
            continue
        for rule in data.get("feedback", []) or []:
            message = str(rule.get("message", ""))
            numbers = cited(message)
            if not (PRINTED_RULE.search(message) and numbers):
                continue
            x = expressions(path)
            value = x.parse(rule["answer"], first)
            reader = Reader(x, "spong")
            text = "\n".join(chunk(n) for n in numbers)
            hits = [reader.matches(value, d) for d in re.findall(r"(.+)", text)]
            if not any(h is True for h in hits):
                problems.append(
                    f"{path.name}:{first}: exercise {data['id']!r}: the rule {rule['answer']!r} "
                    f"is said to be printed in {', '.join(f'({n})' for n in numbers)}, and is not"
                )
    return problems


# --- the tests --------------------------------------------------------------------------------
def test_the_ocr_table_only_names_garbles_that_occur():
    """Each entry of the OCR table is in the transcripts (an unused fix would hide nothing)."""
    text = seed_text("spong") + seed_text("lecture")
    for garble in OCR:
        assert re.search(r"\s*".join(map(re.escape, garble.split())), text), garble


def test_every_compare_block_quotes_what_the_transcript_prints():
    blocks = list(compare_blocks())
    assert len(blocks) > 40  # the course's comparisons, found by globbing the lessons
    problems = [p for b in blocks for p in compare_problems(b)]
    assert not problems, "\n".join(problems)


def test_most_quotes_are_read_back_as_formulas():
    """The meaning check is not vacuous: most quotes are formulas the parser reads."""
    read = total = 0
    for b in compare_blocks():
        names = seeds_named(str(b.data["source"]))
        if len(names) != 1:
            continue
        reader = Reader(expressions(b.path), names[0])
        total += 1
        read += any(reader.read(p) is not None for q in quotes_of(b.data) for p in pieces(q))
    assert total and read / total > 0.6, f"{read} of {total} quotes read as formulas"


def test_every_prints_sentence_quotes_the_transcript():
    problems = [p for path in lesson_files() for p in claim_problems(path)]
    assert not problems, "\n".join(problems)


def test_feedback_said_to_be_printed_is_printed():
    problems = [p for path in lesson_files() for p in feedback_problems(path)]
    assert not problems, "\n".join(problems)


def test_the_checks_catch_a_false_quote():
    """The three checks on a known misquote: (6.4.20) with ℓ₂ where the page has ℓ_c2."""
    path = next(p for p in lesson_files() if read_source(p).meta.get("system") == "planar_elbow")
    bad = Block(
        path,
        1,
        {
            "source": "Spong (6.4.20), the potential energy",
            "printed": "(m1 lc1 + m2 l1) g sin(q1) + m2 l2 g sin(q1 + q2)",
            "quote": r"(m_1 \ell_1 c_1 + m_2 \ell_1) g \sin q_1 + m_2 \ell_2 c_2 g \sin(q_1 + q_2)",
        },
    )
    assert compare_problems(bad)
    good = Block(
        path, 1, {**bad.data, "printed": "(m1 lc1 + m2 l1) g sin(q1) + m2 lc2 g sin(q1 + q2)"}
    )
    assert compare_problems(good) == []
    assert not found(r"\ell_2", chunk("6.4.21"))  # "(6.4.21) prints ℓ₂" is caught
    assert found(r"\ell_2 \sin(q_1 + q_2)", chunk("6.4.20"))  # the V₂ line does print it


LESSON = """\
---
title: A pendulum
chapter: 1
order: 1
summary: One line.
objectives: [Derive it.]
system: inverted_pendulum
---
```{compare}
source: Lecture L9, "Inverted Pendulum"
quote: QUOTE
printed: m g l cos(theta)
engine: derivation.potential_energy
expect: agrees
```
"""


def test_a_quote_is_kept_with_its_comparison_and_must_be_text(tmp_path):
    from lagrangelab.content.course import Course
    from lagrangelab.systems.yaml_loader import ContentError

    f = tmp_path / "01-pendulum.md"
    f.write_text(LESSON.replace("QUOTE", "'V = mgl \\cos \\theta'"), encoding="utf-8")
    lesson = Course(tmp_path).lesson("pendulum")
    assert lesson.comparisons[0]["quote"] == [r"V = mgl \cos \theta"]
    f.write_text(LESSON.replace("QUOTE", "3"), encoding="utf-8")
    with pytest.raises(ContentError, match="'quote' is a text or a list of texts"):
        Course(tmp_path).lesson("pendulum")
