"""A variant per student: the ``variants:`` of an exercise, one student's values, and the
``{{name}}`` placeholders that show them.

An exercise may declare ``variants: {m2: [0.5, 2.0, 0.1], R: [0.4, 0.5, 0.8]}`` — for each
name a range ``[low, high, step]`` (both ends included) or a list of values. A student's
variant picks one value per name, as a deterministic function of (course, student,
exercise, seeds): :func:`pick` hashes them with HMAC-SHA256, so the same student always
sees the same numbers until the instructor re-seeds. The expected answer, the accepted
answers and the feedback rules are the engine's with these values substituted, so every
variant is right by construction (:meth:`~.exercise.Exercise.at`).

The prompt, hints, solution and feedback messages write ``{{m2}}`` for the variant's
value of ``m2`` (inside ``$…$`` math too: ``$m_2 = {{m2}}\\,\\text{kg}$``); a test answer
may write it as well (it is then the text a student of that variant would type).

>>> space = {"m2": values_of([0.5, 2.0, 0.5]), "l1": values_of([0.8, 1.0])}
>>> space["m2"]
(0.5, 1.0, 1.5, 2.0)
>>> pick(space, course="local", student="ada", exercise="dp-1") == pick(
...     space, course="local", student="ada", exercise="dp-1")
True
>>> fill("m_2 = {{m2}} kg", {"m2": 1.5})
'm_2 = 1.5 kg'
>>> [(c["m2"], c["l1"]) for c in corners(space)]
[(0.5, 0.8), (0.5, 1.0), (2.0, 0.8), (2.0, 1.0)]
"""

from __future__ import annotations

import hashlib
import hmac
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from decimal import Decimal

__all__ = [
    "DEFAULT_SEED",
    "MAX_CORNERS",
    "MAX_VALUES",
    "PLACEHOLDER",
    "VariantError",
    "corners",
    "fill",
    "number_text",
    "pick",
    "placeholders",
    "values_of",
]

MAX_VALUES = 10_000
"""Values one name of ``variants:`` may take at most."""
MAX_CORNERS = 64
"""Corners ``lessons check`` runs at most: every low/high combination up to 6 names (2⁶);
beyond that the all-low and all-high corners and the ones with a single name at the other
end (2 + 2n), then the first combinations in order, up to this many."""
DEFAULT_SEED = "0"
"""The seed of a course or student nobody has re-seeded."""
PLACEHOLDER = re.compile(r"\{\{\s*([A-Za-z][A-Za-z0-9_]*)\s*\}\}")
"""``{{name}}`` in a prompt, hint, solution, feedback message or test answer."""

Space = Mapping[str, tuple[float, ...]]
"""Each name of ``variants:`` → the values it may take, in order."""


class VariantError(ValueError):
    """A ``variants:`` entry that cannot be read (the message says what is allowed)."""


def _decimals(x: float) -> int:
    exponent = Decimal(repr(float(x))).normalize().as_tuple().exponent
    return max(0, -exponent) if isinstance(exponent, int) else 0


def _number(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def values_of(raw: object) -> tuple[float, ...]:
    """The values of one ``variants:`` entry: ``[low, high, step]`` → low, low + step, …,
    high (each ``low + k·step`` rounded to the decimals written, so 0.1 steps give 0.3, not
    0.30000000000000004), or a list of two or more values as given. Three numbers
    ``[a, b, c]`` with ``a < b`` and ``0 < c ≤ b − a`` are a range; any other list is a
    list of values.

    >>> values_of([0.1, 0.4, 0.1])
    (0.1, 0.2, 0.3, 0.4)
    >>> values_of([1, 2, 5])
    (1.0, 2.0, 5.0)
    >>> values_of([0.5, 2.0, 0.4])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    lagrangelab.content.variants.VariantError: the step 0.4 does not reach 2 from 0.5 (...)
    """
    if not isinstance(raw, list) or not all(_number(v) for v in raw):
        raise VariantError("give a range [low, high, step] or a list of values [a, b, …]")
    values = [float(v) for v in raw]
    if len(values) == 3 and values[0] < values[1] and 0 < values[2] <= values[1] - values[0]:
        low, high, step = values
        steps = (high - low) / step
        n = round(steps)
        if abs(steps - n) > 1e-9 * max(1.0, steps):
            raise VariantError(
                f"the step {step:g} does not reach {high:g} from {low:g} (give a step that "
                f"divides {high - low:g}, or a list of values)"
            )
        if n + 1 > MAX_VALUES:
            raise VariantError(f"{n + 1} values; at most {MAX_VALUES}")
        digits = min(12, max(_decimals(low), _decimals(high), _decimals(step)))
        return tuple(round(low + k * step, digits) for k in range(n + 1))
    if len(values) < 2:
        raise VariantError("a list of values has two or more")
    if len(values) > MAX_VALUES:
        raise VariantError(f"{len(values)} values; at most {MAX_VALUES}")
    if len(set(values)) != len(values):
        raise VariantError("a list of values names each value once")
    return tuple(values)


def _index(key: bytes, message: str, n: int) -> int:
    digest = hmac.new(key, message.encode(), hashlib.sha256).digest()
    return int.from_bytes(digest[:8], "big") % n


def pick(
    space: Space,
    *,
    course: str,
    student: str,
    exercise: str,
    course_seed: str = DEFAULT_SEED,
    student_seed: str = DEFAULT_SEED,
) -> dict[str, float]:
    """One student's variant: for each name, the value at HMAC-SHA256(key = the course's
    seed, message = course, student, the student's seed, exercise, name) mod the number of
    values. Deterministic; a new seed of the course changes every student's variant, a
    new seed of one student only theirs.

    >>> space = {"m": values_of([1, 100, 1])}
    >>> len({pick(space, course="c", student=f"s{k}", exercise="e")["m"] for k in range(40)}) > 25
    True
    """
    key = course_seed.encode()
    out = {}
    for name, values in space.items():
        message = "\x1f".join((course, student, student_seed, exercise, name))
        out[name] = values[_index(key, message, len(values))]
    return out


def corners(space: Space, cap: int = MAX_CORNERS) -> list[dict[str, float]]:
    """Every combination of each name's lowest and highest value (2ⁿ of them), at most
    ``cap`` (see :data:`MAX_CORNERS` for which are kept beyond that)."""
    names = list(space)
    ends = [(min(space[n]), max(space[n])) for n in names]
    if 2 ** len(names) <= cap:
        combos: Sequence[tuple[int, ...]] = list(itertools.product((0, 1), repeat=len(names)))
    else:
        n = len(names)
        chosen = [tuple([0] * n), tuple([1] * n)]
        for k in range(n):
            chosen += [tuple(int(i == k) for i in range(n)), tuple(int(i != k) for i in range(n))]
        for c in itertools.product((0, 1), repeat=n):
            if len(chosen) >= cap:
                break
            if c not in chosen:
                chosen.append(c)
        combos = chosen[:cap]
    return [{n: ends[i][c[i]] for i, n in enumerate(names)} for c in combos]


def number_text(value: float) -> str:
    """A value as the prompt shows it: ``1.3``, ``2``, ``0.05`` (12 significant figures at
    most, no trailing zeros)."""
    return format(value, ".12g")


def placeholders(text: str) -> list[str]:
    """The names of the ``{{name}}`` placeholders in ``text``, in order."""
    return [m.group(1) for m in PLACEHOLDER.finditer(text)]


def fill(text: str, values: Mapping[str, float]) -> str:
    """``text`` with each ``{{name}}`` of ``values`` replaced by its number; others kept."""

    def one(m: re.Match) -> str:
        name = m.group(1)
        return number_text(values[name]) if name in values else m.group(0)

    return PLACEHOLDER.sub(one, text)
