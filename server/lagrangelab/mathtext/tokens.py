"""The tokenizer of the safe parser: the text as typed → normalized characters → tokens,
and a numeric literal → an exact rational, each bounded before any work is done.

Columns are those of the normalized text (:func:`normalize`); a :class:`ParseError` raised
here is mapped back to the text as typed by :meth:`lagrangelab.mathtext.parser.Parser.parse`.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass

import sympy as sp

from .errors import ParseError

__all__ = [
    "DDOT",
    "DOT",
    "MAX_DIGITS",
    "MAX_LENGTH",
    "MAX_POWER_OF_TEN",
    "Token",
    "normalize",
    "number",
    "tokenize",
]

MAX_LENGTH = 2000
MAX_DIGITS = 40
"""Characters of one numeric literal."""
MAX_POWER_OF_TEN = 300
"""Largest |e| of a literal ``…e±e`` (float range: ``1e300`` reads, ``1e301`` does not)."""
DOT, DDOT = "\u0307", "\u0308"  # combining dot / diaeresis: θ̇, q̈

_LATEX_SKIP = {
    "left",
    "right",
    "mleft",  # MathLive writes \mleft( … \mright)
    "mright",
    "displaystyle",
    "mathrm",
    "mathit",
    ",",
    ";",
    "!",
    "quad",
}


@dataclass(frozen=True)
class Token:
    """One token: its kind, its text (operators normalized: ``·`` → ``*``) and its span."""

    kind: str  # num, name, op, latex, end
    text: str
    col: int  # 1-based column of the first character (in the normalized text)
    end: int = 0  # 0-based offset just past the last character

    @property
    def stop(self) -> int:
        return self.end or self.col


_TOKEN = re.compile(
    r"""(?P<ws>\s+)
      | (?P<num>\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)
      | (?P<latex>\\[A-Za-z]+|\\[,;!{}]|\\\\)
      | (?P<name>[A-Za-z\u0370-\u03ff][\u0307\u0308]*
                 (?:[A-Za-z0-9\u0307\u0308]|_(?=[A-Za-z0-9]))*(?:'*))
      | (?P<op>\*\*|[-+*/^()=\[\],;{}_&]|·|×|−)
    """,
    re.VERBOSE,
)


_DECOMPOSED = {
    chr(c): unicodedata.normalize("NFD", chr(c))
    for c in range(0x00C0, 0x1F00)
    if unicodedata.normalize("NFD", chr(c))[1:] in (DOT, DDOT)
}


def normalize(text: str) -> tuple[str, list[int]]:
    """The text the tokenizer reads, and for each of its characters the offset in ``text``
    it came from: ``ℓ`` → ``l``, precomposed dotted letters (``ṙ``, ``ẋ``, ``ÿ``) → letter
    + combining mark, like ``θ̇``.

    >>> text, offsets = normalize("\u1e8b + \u2113")  # ẋ + ℓ
    >>> [hex(ord(c)) for c in text[:2]], text[2:], offsets
    (['0x78', '0x307'], ' + l', [0, 0, 1, 2, 3, 4])
    """
    chars: list[str] = []
    offsets: list[int] = []
    for i, c in enumerate(text.replace("ℓ", "l")):
        for piece in _DECOMPOSED.get(c, c):
            chars.append(piece)
            offsets.append(i)
    return "".join(chars), offsets


def tokenize(text: str) -> list[Token]:
    """Split into tokens; anything else (quotes, dots, backticks …) is an error.

    The columns are those of the normalized text (:func:`normalize`): :meth:`Parser.parse`
    maps a :class:`ParseError`'s span back to the text as typed."""
    if len(text) > MAX_LENGTH:
        raise ParseError(
            f"the expression is longer than {MAX_LENGTH} characters",
            MAX_LENGTH + 1,
            end=len(text),
        )
    out: list[Token] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise ParseError(f"unexpected character {text[pos]!r}", pos + 1)
        kind = m.lastgroup or ""  # every alternative of _TOKEN is a named group
        tok = m.group()
        if kind == "num" and len(tok) > MAX_DIGITS:
            raise ParseError(
                f"the number {tok[:12]}… has too many digits (at most {MAX_DIGITS})",
                pos + 1,
                end=m.end(),
            )
        if kind == "op":
            tok = {"·": "*", "×": "*", "−": "-"}.get(tok, tok)
        if kind == "latex" and tok[1:] in _LATEX_SKIP:
            kind = "ws"  # \left( \right) and spacing commands carry no meaning here
        if kind != "ws":
            out.append(Token(kind, tok, pos + 1, m.end()))
        pos = m.end()
    out.append(Token("end", "", len(text) + 1, len(text)))
    return out


_NUMBER = re.compile(r"(\d*)(?:\.(\d*))?(?:[eE]([+-]?\d+))?")


def number(tok: Token) -> sp.Rational:
    """A literal as an exact rational, its power of ten bounded *before* it is built
    (``sp.Rational("1e999999999")`` would compute 10^999999999).

    >>> number(Token("num", "2.5e-3", 1, 6))
    1/400
    >>> try:
    ...     number(Token("num", "1e999999999", 1, 11))
    ... except ParseError as exc:
    ...     print(exc.start, exc.end, exc.message)
    0 11 the number 1e999999999 is out of range: powers of ten are limited to ±300
    """
    match = _NUMBER.fullmatch(tok.text)
    if match is None:  # the tokenizer only makes "num" tokens this pattern matches
        raise ParseError(f"{tok.text!r} is not a number", tok.col, end=tok.stop)
    whole, frac, exp = match.groups()
    frac = frac or ""
    power = int(exp or 0)  # at most MAX_DIGITS digits: cheap
    if abs(power) > MAX_POWER_OF_TEN:
        raise ParseError(
            f"the number {tok.text} is out of range: powers of ten are limited to "
            f"±{MAX_POWER_OF_TEN}",
            tok.col,
            end=tok.stop,
        )
    mantissa = int(whole + frac or "0")
    power -= len(frac)
    return sp.Rational(mantissa * 10**power) if power >= 0 else sp.Rational(mantissa, 10**-power)
