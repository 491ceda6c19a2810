"""The safe math parser: student answers and lesson expressions → sympy, without ``eval``.

A leaf of the package (it imports sympy and the standard library only): the exercises
read student answers with it, the symbolic core and the YAML systems read lesson
expressions with it, and neither has to import the other to do so.

``sympify``, ``parse_expr`` and every sympy function that accepts a string run Python code
(``parse_expr`` with an empty ``global_dict`` still reaches ``os``), and sympy's default
names collide with physics (``I`` is the imaginary unit, ``E``, ``S``, ``N``, ``Q``,
``beta``, ``gamma``, ``lambda`` are functions or constants). This module has its own
tokenizer and a Pratt (precedence-climbing) parser that builds sympy objects directly from
a whitelist:

* numbers (``2``, ``0.5``, ``1e-3``), ``pi``;
* the declared symbols only, under their name or an alias: ``theta_dot``, ``θ``,
  ``\\dot{\\theta}``, ``l_c1`` = ``l_{c1}`` = ``lc1``; an undeclared run of letters that
  splits into declared symbols in exactly one way is their product (``m2l1`` = m2·l1);
* ``+ - * / ^ **``, implicit multiplication (``2 l1 lc2 cos(q2)``), parentheses;
* the functions sin, cos, tan, cot, sec, csc, asin, acos, atan, sinh, cosh, tanh, exp,
  log/ln, sqrt, abs;
* ``=`` for an equation, ``[a, b]`` for a vector, ``[[a, b], [c, d]]`` or ``[a, b; c, d]``
  for a matrix;
* a LaTeX subset: ``\\frac{a}{b}``, ``\\sqrt{x}``, ``\\cos``, ``\\dot{q}_1``, ``\\ddot{}``,
  ``l_{c1}``, ``\\left( \\right)``, ``\\cdot``, ``\\times``, ``x^{2}``, Greek letters.

Inputs are bounded so that no answer, and no lesson file, can make the server spin: the
length, the nesting depth, the number of parts, the digits of a literal, its power of ten
(``1e999999999`` is refused before 10^999999999 is built), the exponent of a power and the
size of every number the parser computes (``9^9^9^9``, ``((10^6)^3)^3…``, ``1e300 · 1e300 ·
…`` are refused before sympy multiplies them out). Run-together names are split by dynamic
programming, in time linear in the number of declared names for each character.

A :class:`ParseError` carries the span of the offending text (``start``, ``end``: offsets
into the text as typed, in characters), so a page can highlight it.

>>> import sympy as sp
>>> q2, l1, lc2, m2 = sp.symbols("q2 l1 lc2 m2")
>>> p = Parser({"q2": q2, "l1": l1, "lc2": lc2, "m2": m2})
>>> p.parse("2 l1 lc2 cos(q2)")
2*l1*lc2*cos(q2)
>>> p.parse(r"\\frac{m_2 l_1}{2} \\cos{q_2}")
l1*m2*cos(q2)/2
>>> p.parse("I")
Traceback (most recent call last):
...
lagrangelab.mathtext.ParseError: unknown name 'I' at column 1; allowed: l1, lc2, m2, q2, pi
"""

from __future__ import annotations

import cmath
import math
import re
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass

import sympy as sp

__all__ = [
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_LENGTH",
    "MAX_NUMBER_DIGITS",
    "MAX_POWER_OF_TEN",
    "ParseError",
    "Parser",
    "parse",
]

MAX_LENGTH = 2000
MAX_DEPTH = 60
MAX_EXPONENT = 100
"""Largest |exponent| of a power with a numeric exponent (``x^100``)."""
MAX_DIGITS = 40
"""Characters of one numeric literal."""
MAX_POWER_OF_TEN = 300
"""Largest |e| of a literal ``…e±e`` (float range: ``1e300`` reads, ``1e301`` does not)."""
MAX_NUMBER_DIGITS = 400
"""Digits of the numerator or denominator of any number the parser builds (``2^100`` has
31); checked from the operands' sizes *before* the arithmetic is done."""
MAX_NODES = 1000
DOT, DDOT = "\u0307", "\u0308"  # combining dot / diaeresis: θ̇, q̈

FUNCTIONS = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "cot": sp.cot,
    "sec": sp.sec,
    "csc": sp.csc,
    "asin": sp.asin,
    "acos": sp.acos,
    "atan": sp.atan,
    "arcsin": sp.asin,
    "arccos": sp.acos,
    "arctan": sp.atan,
    "sinh": sp.sinh,
    "cosh": sp.cosh,
    "tanh": sp.tanh,
    "exp": sp.exp,
    "log": sp.log,
    "ln": sp.log,
    "sqrt": sp.sqrt,
    "abs": sp.Abs,
}
GREEK = {
    "α": "alpha",
    "β": "beta",
    "γ": "gamma",
    "δ": "delta",
    "ε": "epsilon",
    "ζ": "zeta",
    "η": "eta",
    "θ": "theta",
    "ι": "iota",
    "κ": "kappa",
    "λ": "lambda",
    "μ": "mu",
    "ν": "nu",
    "ξ": "xi",
    "π": "pi",
    "ρ": "rho",
    "σ": "sigma",
    "τ": "tau",
    "υ": "upsilon",
    "φ": "phi",
    "ϕ": "phi",
    "χ": "chi",
    "ψ": "psi",
    "ω": "omega",
    "Δ": "Delta",
    "Θ": "Theta",
    "Φ": "Phi",
    "Ω": "Omega",
    "Γ": "Gamma",
    "Λ": "Lambda",
}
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


class ParseError(ValueError):
    """A malformed expression; the message names the problem and its column (1-based).

    ``start`` and ``end`` are the offending text's span as offsets into the text the
    student typed (0-based, ``end`` exclusive, in characters: ``text[start:end]``), or
    ``None`` when no part of the text is to blame (an empty answer). The parser fills them
    in from the tokens, in the coordinates of the original text even where it rewrote
    characters (``ẋ`` is read as ``x`` and a combining dot).
    """

    def __init__(
        self,
        message: str,
        column: int | None = None,
        allowed: str | None = None,
        *,
        end: int | None = None,
    ):
        self.message, self.allowed = message, allowed
        self.column = column
        self.start = None if column is None else column - 1
        if self.start is None:
            self.end = None
        else:  # one character when no end is given (the column's own)
            self.end = self.start + 1 if end is None else max(end, self.start)
        super().__init__(self._text())

    def _text(self) -> str:
        text = self.message
        if self.column is not None:
            text += f" at column {self.column}"
        if self.allowed:
            text += f"; allowed: {self.allowed}"
        return text

    def __str__(self) -> str:
        return self._text()

    def relocate(self, offsets: list[int]) -> ParseError:
        """Map the span from the normalized text to the original (``offsets[i]`` is where
        character ``i`` of the normalized text came from)."""
        if self.start is None or self.end is None:
            return self
        last = offsets[-1] if offsets else 0

        def at(i: int) -> int:
            return offsets[i] if i < len(offsets) else last + (i - len(offsets)) + 1

        start = at(self.start)
        end = at(self.end - 1) + 1 if self.end > self.start else start
        self.column, self.start, self.end = start + 1, start, end
        self.args = (self._text(),)
        return self

    @property
    def span(self) -> dict[str, int] | None:
        """``{"start": …, "end": …}`` for the API, or None."""
        if self.start is None or self.end is None:
            return None
        return {"start": self.start, "end": self.end}


@dataclass(frozen=True)
class Token:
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


def _digits(x: sp.Rational) -> int:
    """An upper bound on the decimal digits of the numerator or denominator of ``x``."""
    return (max(int(x.p).bit_length(), int(x.q).bit_length()) * 30103) // 100000 + 1


def _log10(x: sp.Basic) -> float | None:
    """log10 |x| of a numeric expression, or None if it has no finite size (0, zoo …)."""
    if isinstance(x, sp.Rational):
        if x == 0:
            return None
        # math.log10 of a Python int works at any size (it never builds a float of x)
        return math.log10(abs(int(x.p))) - math.log10(int(x.q))
    try:
        value = approximate(x)
    except OverflowError:
        return math.inf  # beyond the floats: too large for any bound here
    except (ValueError, ZeroDivisionError):
        return None
    if value == 0:
        return None
    return math.log10(abs(value))


_CMATH = {
    sp.sin: cmath.sin,
    sp.cos: cmath.cos,
    sp.tan: cmath.tan,
    sp.cot: lambda z: 1 / cmath.tan(z),
    sp.sec: lambda z: 1 / cmath.cos(z),
    sp.csc: lambda z: 1 / cmath.sin(z),
    sp.asin: cmath.asin,
    sp.acos: cmath.acos,
    sp.atan: cmath.atan,
    sp.sinh: cmath.sinh,
    sp.cosh: cmath.cosh,
    sp.tanh: cmath.tanh,
    sp.exp: cmath.exp,
    sp.log: cmath.log,
    sp.Abs: lambda z: complex(abs(z)),
}


def approximate(x: sp.Basic) -> complex:
    """The value of a numeric expression the parser built, in double precision, with work
    proportional to its size — unlike ``sp.N``, which for ``exp(exp(exp(100)))`` tries to
    build a number of 10^43 digits and never returns. ``OverflowError`` when the value (or
    a part of it) is beyond the floats, ``ValueError`` for a node it does not know, and
    ``ZeroDivisionError`` for 1/0.

    >>> approximate(sp.sin(sp.pi / 6) + sp.sqrt(2) * sp.Rational(1, 2)).real
    1.2071067811865475
    >>> approximate(sp.exp(sp.exp(sp.exp(100))))
    Traceback (most recent call last):
    ...
    OverflowError: math range error
    """
    if isinstance(x, sp.Rational):
        value = complex(int(x.p) / int(x.q))  # int / int: OverflowError beyond 1e308
    elif x is sp.pi:
        value = complex(math.pi)
    elif x is sp.E:
        value = complex(math.e)
    elif x is sp.I:
        value = 1j
    elif isinstance(x, sp.Add):
        value = sum((approximate(a) for a in x.args), 0j)
    elif isinstance(x, sp.Mul):
        value = 1 + 0j
        for a in x.args:
            value *= approximate(a)
    elif isinstance(x, sp.Pow):
        value = approximate(x.base) ** approximate(x.exp)
    elif type(x) in _CMATH:
        value = _CMATH[type(x)](approximate(x.args[0]))
    else:
        raise ValueError(f"cannot approximate {type(x).__name__}")
    if not (cmath.isfinite(value)):
        raise OverflowError("math range error")
    return value


def _normal(name: str) -> str:
    """Alias key: Greek letters spelled out, no underscores or braces, lower-cased dots."""
    for g, word in GREEK.items():
        name = name.replace(g, word)
    return name.replace("_", "").replace("{", "").replace("}", "")


class Parser:
    """Parse expressions over a fixed set of declared symbols ``{name: Symbol}``.

    ``quantities`` are names of what an exercise asks for (``F``, ``theta_ddot``) that
    the answer may not otherwise use: each may stand alone on one side of a top-level
    ``=`` (``F = m (h_ddot + g)``) and nowhere else.

    >>> import sympy as sp
    >>> F, m, g = sp.symbols("F m g")
    >>> p = Parser({"m": m, "g": g}, quantities={"F": F})
    >>> p.parse("F = m g")
    Eq(F, g*m)
    >>> try:
    ...     p.parse("F - m g = 0")
    ... except ParseError as exc:
    ...     print(exc.message, exc.span)
    F may only stand alone on one side of '=' (F = …) {'start': 0, 'end': 7}
    """

    def __init__(
        self,
        symbols: Mapping[str, sp.Symbol],
        *,
        quantities: Mapping[str, sp.Symbol] | None = None,
    ):
        self.symbols = dict(symbols)
        self.quantities = {n: s for n, s in (quantities or {}).items() if n not in self.symbols}
        self._alias: dict[str, sp.Symbol] = {}
        for name, sym in (*self.symbols.items(), *self.quantities.items()):
            for key in {name, _normal(name)}:
                self._alias.setdefault(key, sym)
            # q1_dot ↔ q1dot ↔ dot(q1): the dotted forms are reached through \dot too
        self._only_alone = set(self.quantities.values())
        self._allowed = ", ".join([*sorted(self.symbols), "pi"])
        # the names that ``_split`` may use, longest first (a run-together ``m2l1``)
        self._split_names = sorted(
            (
                k
                for k in self._alias
                if k and k == _normal(k) and self._alias[k] in self.symbols.values()
            ),
            key=len,
            reverse=True,
        )

    # --- entry point ----------------------------------------------------------------------
    def parse(self, text: str) -> sp.Basic:
        """An expression, an ``Eq`` (with ``=``) or an ``ImmutableMatrix`` (with ``[…]``).

        A :class:`ParseError`'s span is in the coordinates of ``text`` as given."""
        normal, offsets = normalize(text)
        try:
            return self._parse(normal)
        except ParseError as exc:
            raise exc.relocate(offsets) from None

    def _parse(self, text: str) -> sp.Basic:
        self.toks = tokenize(text)
        self.i = 0
        self.depth = 0
        self.nodes = 0
        self._used: list[tuple[sp.Symbol, Token]] = []  # quantities met on this side
        if self.toks[0].kind == "end":
            raise ParseError("the expression is empty")
        first = self.peek()
        lhs = self.expression()
        if self.peek().text == "=":
            self._alone(lhs, first)
            eq = self.next()
            first = self.peek()
            rhs = self.expression()
            self._alone(rhs, first)
            if isinstance(lhs, sp.MatrixBase) or isinstance(rhs, sp.MatrixBase):
                if not (isinstance(lhs, sp.MatrixBase) and isinstance(rhs, sp.MatrixBase)):
                    raise ParseError(
                        "both sides of '=' must be matrices, or neither", eq.col, end=eq.stop
                    )
                result = sp.Eq(sp.ImmutableMatrix(lhs), sp.ImmutableMatrix(rhs), evaluate=False)
            else:
                # an equation node of the two trees the parser built (no string, no sympify);
                # unevaluated, so ``F = F`` stays an equation instead of becoming ``True``
                result = sp.Eq(lhs, rhs, evaluate=False)
        else:
            if self._used:  # a quantity without '=': as unknown as any other name
                sym, tok = self._used[0]
                raise ParseError(f"unknown name {tok.text!r}", tok.col, self._allowed, end=tok.stop)
            result = lhs
        tok = self.peek()
        if tok.kind != "end":
            raise ParseError(f"unexpected {tok.text!r}", tok.col, end=tok.stop)
        return result

    def _alone(self, side, first: Token) -> None:
        """A quantity may be one side of '=' by itself, nothing more."""
        used, self._used = self._used, []
        if used and not (len(used) == 1 and side == used[0][0]):
            sym, tok = used[0]
            raise ParseError(
                f"{sym.name} may only stand alone on one side of '=' ({sym.name} = …)",
                first.col,
                end=self._last_end(),
            )

    def _symbol(self, sym: sp.Symbol, tok: Token) -> sp.Symbol:
        if sym in self._only_alone:
            self._used.append((sym, tok))
        return sym

    # --- token helpers ----------------------------------------------------------------------
    def peek(self, k: int = 0) -> Token:
        return self.toks[min(self.i + k, len(self.toks) - 1)]

    def next(self) -> Token:
        tok = self.peek()
        self.i += 1
        return tok

    def expect(self, text: str) -> Token:
        tok = self.next()
        if tok.text != text:
            found = "the end" if tok.kind == "end" else repr(tok.text)
            raise ParseError(f"expected {text!r} but found {found}", tok.col, end=tok.stop)
        return tok

    def _last_end(self) -> int:
        """The end of the last token read (for the span of an error)."""
        return self.toks[max(self.i - 1, 0)].stop

    def _count(self, col: int, *, end: int | None = None) -> None:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise ParseError(f"the expression has more than {MAX_NODES} parts", col, end=end)

    def _enter(self, col: int, *, end: int | None = None) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ParseError(f"the expression is nested deeper than {MAX_DEPTH}", col, end=end)

    # --- grammar ----------------------------------------------------------------------------
    # expression := term (('+'|'-') term)*
    # term       := unary (('*'|'/'| implicit) unary)*
    # unary      := ('-'|'+') unary | power
    # power      := atom ('^'|'**' unary)?      (right-associative, binds tighter than unary
    #                                            on its left: -x^2 = -(x^2))
    def expression(self):
        node = self.term()
        while self.peek().text in ("+", "-"):
            op = self.next()
            rhs = self.term()
            node = self._binary(op, node, rhs)
        return node

    def _starts_atom(self, tok: Token) -> bool:
        if tok.kind in ("num", "name"):
            return True
        if tok.kind == "latex":
            return tok.text not in (r"\cdot", r"\times", "\\\\", r"\end")
        return tok.text in ("(", "[", "{")

    def term(self):
        node = self.unary()
        while True:
            tok = self.peek()
            if tok.text in ("*", "/") or tok.text in (r"\cdot", r"\times"):
                self.next()
                rhs = self.unary()
                node = self._binary(
                    Token("op", "/" if tok.text == "/" else "*", tok.col, end=tok.stop), node, rhs
                )
            elif self._starts_atom(tok):  # implicit multiplication: 2 l1 cos(q2)
                rhs = self.power()
                node = self._binary(Token("op", "*", tok.col, end=tok.stop), node, rhs)
            else:
                return node

    def unary(self):
        tok = self.peek()
        if tok.text in ("-", "+"):
            self.next()
            self._enter(tok.col, end=tok.stop)
            operand = self.unary()
            self.depth -= 1
            return -operand if tok.text == "-" else operand
        return self.power()

    def power(self):
        base = self.atom()
        tok = self.peek()
        if tok.text in ("^", "**"):
            self.next()
            self._enter(tok.col, end=tok.stop)
            if self.peek().text == "{":
                self.next()
                exp = self.expression()
                self.expect("}")
            else:
                exp = self.unary()
            self.depth -= 1
            return self._pow(base, exp, tok.col, end=tok.stop)
        return base

    def _pow(self, base, exp, col: int, *, end: int | None = None):
        """``base^exp``, refused before sympy computes it when the result would be huge:
        the exponent is bounded, and a number to a numeric power may have at most
        ``MAX_NUMBER_DIGITS`` digits (``((10^6)^3)^3…`` grows as 6·3^k digits)."""
        end = self._last_end() if end is None else max(end, self._last_end())
        if isinstance(base, sp.MatrixBase) or isinstance(exp, sp.MatrixBase):
            raise ParseError("powers of vectors and matrices are not supported", col, end=end)
        if exp.is_number:
            size = _log10(exp)
            if size is not None and size > math.log10(MAX_EXPONENT) + 1e-12:
                raise ParseError(f"exponents are limited to ±{MAX_EXPONENT}", col, end=end)
        if base.is_number and exp.is_number:
            b, x = _log10(base), _log10(exp)
            if b is not None and x is not None and abs(b) * 10**x > MAX_NUMBER_DIGITS:
                raise ParseError(
                    f"this power is too large: numbers are limited to {MAX_NUMBER_DIGITS} digits",
                    col,
                    end=end,
                )
        if base.is_number and exp.free_symbols:  # 9^(9^q) explodes at the sample points
            raise ParseError(
                "a number to a symbolic power is not supported; use exp(…)", col, end=end
            )
        return sp.Pow(base, exp)

    def _check_size(self, op: Token, a, b) -> None:
        """Exact arithmetic on rationals grows their digits (``1e300 · 1e300 · …``): bound
        the result from the operands' sizes before computing it."""
        if not (isinstance(a, sp.Rational) and isinstance(b, sp.Rational)):
            return
        if op.text in ("*", "/"):
            digits = _digits(a) + _digits(b)
        else:  # p/q ± r/s = (p s ± r q) / (q s)
            digits = _digits(a) + _digits(b) + 1
        if digits > MAX_NUMBER_DIGITS:
            raise ParseError(
                f"this number is too large: numbers are limited to {MAX_NUMBER_DIGITS} digits",
                op.col,
                end=op.stop,
            )

    def _binary(self, op: Token, a, b):
        self._count(op.col, end=op.stop)
        self._check_size(op, a, b)
        try:
            if op.text == "+":
                return a + b
            if op.text == "-":
                return a - b
            if op.text == "*":
                return a * b
            if isinstance(b, sp.MatrixBase):
                raise ParseError("cannot divide by a vector or matrix", op.col, end=op.stop)
            if b == 0:
                raise ParseError("division by zero", op.col, end=op.stop)
            return a / b
        except (TypeError, ValueError, sp.ShapeError) as exc:
            if isinstance(exc, ParseError):
                raise
            raise ParseError(
                f"the sizes do not match for {op.text!r}", op.col, end=op.stop
            ) from None

    def atom(self):
        tok = self.next()
        self._count(tok.col, end=tok.stop)
        self._enter(tok.col, end=tok.stop)
        try:
            return self._atom(tok)
        finally:
            self.depth -= 1

    def _group(self, close: str):
        node = self.expression()
        self.expect(close)
        return node

    def _atom(self, tok: Token):
        if tok.kind == "num":
            return number(tok)
        if tok.text == "(":
            return self._group(")")
        if tok.text == "{":
            return self._group("}")
        if tok.text == "[":
            return self._matrix(tok)
        if tok.kind == "latex":
            return self._latex(tok)
        if tok.kind == "name":
            return self._name(tok)
        if tok.kind == "end":
            raise ParseError(
                "the expression ends too early: something is missing", tok.col, end=tok.stop
            )
        raise ParseError(f"unexpected {tok.text!r}", tok.col, end=tok.stop)

    def _call(self, fn, tok: Token):
        """``f(x)``, ``f{x}`` (LaTeX) or ``f x`` (``\\cos q_2``)."""
        nxt = self.peek()
        if nxt.text in ("^", "**"):  # \sin^2 x = (sin x)^2
            self.next()
            exp = self.atom()
            arg = self.power()
            return self._pow(self._apply(fn, arg, tok), exp, nxt.col, end=nxt.stop)
        if nxt.text == "(":
            self.next()
            arg = self._group(")")
        elif nxt.text == "{":
            self.next()
            arg = self._group("}")
        elif self._starts_atom(nxt):
            arg = self.power()
        else:
            raise ParseError(f"{tok.text.lstrip(chr(92))} needs an argument", tok.col, end=tok.stop)
        if isinstance(arg, sp.MatrixBase):
            raise ParseError(
                f"{tok.text.lstrip(chr(92))} of a vector is not supported", tok.col, end=tok.stop
            )
        return self._apply(fn, arg, tok)

    def _apply(self, fn, arg, tok: Token):
        """``fn(arg)``; of a number, only if its value is within the floats: sympy keeps
        ``exp(exp(exp(100)))`` as it is, but evaluating it (the checker does) never ends."""
        value = fn(arg)
        if value.is_number:
            try:
                approximate(value)
            except OverflowError:
                raise ParseError(
                    f"the number {tok.text.lstrip(chr(92))}(…) is too large to evaluate "
                    "(numbers are limited to about 10^308)",
                    tok.col,
                    end=self._last_end(),
                ) from None
            except (ValueError, ZeroDivisionError):
                pass  # log(0), 1/sin(0): the checker says "undefined"
        return value

    def _subscript(self) -> str:
        """After ``_``: a single character or a braced group of letters and digits."""
        nxt = self.next()
        if nxt.text == "{":
            parts = []
            while self.peek().text != "}":
                t = self.next()
                if t.kind not in ("name", "num"):
                    raise ParseError(f"unexpected {t.text!r} in a subscript", t.col, end=t.stop)
                parts.append(t.text)
            self.next()
            return "".join(parts)
        if nxt.kind in ("name", "num"):
            return nxt.text
        raise ParseError("a subscript needs a name or a number", nxt.col, end=nxt.stop)

    def _name(self, tok: Token):
        name = tok.text
        if self.peek().text == "_":  # l_{c1}, q_1 written with a separate subscript
            self.next()
            name = f"{name}_{self._subscript()}"
        if DOT in name or DDOT in name:  # θ̇ = theta_dot, q̈_1 = q1_ddot
            suffix = "_ddot" if DDOT in name or name.count(DOT) == 2 else "_dot"
            name = name.replace(DOT, "").replace(DDOT, "") + suffix
        if name.endswith("'"):
            raise ParseError("primes are not supported; write q1_dot", tok.col, end=tok.stop)
        key = _normal(name)
        if key in FUNCTIONS and name not in self.symbols:
            return self._call(FUNCTIONS[key], tok)
        sym = self._alias.get(name) or self._alias.get(key)
        if sym is not None:
            return self._symbol(sym, tok)
        if key == "pi":
            return sp.pi
        split = self._split(key)
        if split is not None:
            return sp.Mul(*split)
        raise ParseError(f"unknown name {name!r}", tok.col, self._allowed, end=self._last_end())

    def _split(self, key: str):
        """The unique way to write ``key`` as declared names in a row, or None.

        Dynamic programming from the end: ``ways[i]`` is the number of ways (counted up
        to 2: only "none", "one" and "several" matter) to write ``key[i:]``, and ``first[i]``
        the name that starts the way when there is one. Each position tries each name
        once: len(key) × len(names) comparisons, where a search of all ways takes time
        exponential in the length (``aaa…ab`` with the names ``a``, ``aa``, … ``a``×30).
        """
        if len(key) > 40:
            return None
        n = len(key)
        ways = [0] * n + [1]
        first: list[str | None] = [None] * (n + 1)
        for i in range(n - 1, -1, -1):
            for k in self._split_names:
                if ways[i] > 1:
                    break
                if ways[i + len(k)] if key.startswith(k, i) else 0:
                    ways[i] = min(2, ways[i] + ways[i + len(k)])
                    first[i] = k
        if ways[0] != 1:
            return None
        out, i = [], 0
        while i < n:
            name = first[i]
            assert name is not None  # ways[i] == 1 on the one way through: a name starts here
            out.append(self._alias[name])
            i += len(name)
        return out

    def _latex(self, tok: Token):
        cmd = tok.text[1:]
        if cmd == "frac":
            if self.peek().kind == "num" and re.fullmatch(r"\d\d", self.peek().text):
                digits = self.next().text  # \frac12: TeX reads one digit per argument
                num, den = sp.Integer(digits[0]), sp.Integer(digits[1])
            else:
                self.expect("{")
                num = self._group("}")
                self.expect("{")
                den = self._group("}")
            return self._binary(Token("op", "/", tok.col, end=tok.stop), num, den)
        if cmd == "operatorname":  # \operatorname{sin}(x)
            self.expect("{")
            name = self.next()
            self.expect("}")
            if name.kind != "name":
                raise ParseError(r"\operatorname needs a name", name.col, end=name.stop)
            return self._name(name)
        if cmd == "begin":  # \begin{bmatrix} a & b \\ c & d \end{bmatrix} (MathLive)
            return self._environment(tok)
        if cmd == "ell":  # ℓ is the letter l: \ell_{c1} = l_c1
            return self._name(Token("name", "l", tok.col, end=tok.stop))
        if cmd == "sqrt":
            if self.peek().text != "{":
                raise ParseError(r"\sqrt needs {…}", tok.col, end=tok.stop)
            self.next()
            return sp.sqrt(self._group("}"))
        if cmd in ("dot", "ddot"):
            braced = self.peek().text == "{"  # \dot{q}_1, or \dot q_1 / \dot\theta
            if braced:
                self.next()
            inner = self.next()
            if inner.kind not in ("name", "latex"):
                raise ParseError(f"\\{cmd}{{…}} needs a coordinate", inner.col, end=inner.stop)
            base = inner.text.lstrip("\\")
            base = {"θ": "theta", "ell": "l"}.get(base, base)
            if braced:
                self.expect("}")
            if self.peek().text == "_":
                self.next()
                base = f"{base}{self._subscript()}"
            suffix = "_dot" if cmd == "dot" else "_ddot"
            for key in (f"{base}{suffix}", _normal(f"{base}{suffix}")):
                sym = self._alias.get(key)
                if sym is not None:
                    return self._symbol(sym, tok)
            raise ParseError(
                f"unknown name '{base}{suffix}'", tok.col, self._allowed, end=self._last_end()
            )
        if cmd in FUNCTIONS:
            return self._call(FUNCTIONS[cmd], tok)
        if cmd == "pi" and "pi" not in self.symbols:
            return sp.pi
        if cmd in GREEK.values() or cmd in self.symbols:
            return self._name(Token("name", cmd, tok.col, end=tok.stop))
        raise ParseError(f"the LaTeX command \\{cmd} is not supported", tok.col, end=tok.stop)

    def _environment(self, tok: Token):
        self.expect("{")
        env = self.next()
        self.expect("}")
        if env.text not in ("bmatrix", "pmatrix", "matrix", "Bmatrix"):
            raise ParseError(
                f"the environment {env.text!r} is not supported", env.col, end=env.stop
            )
        rows: list[list] = [[]]
        while True:
            rows[-1].append(self.expression())
            t = self.next()
            if t.text == "&":
                continue
            if t.text == "\\\\" and self.peek().text != "\\end":
                rows.append([])
                continue
            if t.text == "\\\\":  # a trailing \\ before \end
                t = self.next()
            if t.text == "\\end":
                self.expect("{")
                close = self.next()
                self.expect("}")
                if close.text != env.text:
                    raise ParseError(
                        f"\\begin{{{env.text}}} ends with {close.text!r}", close.col, end=close.stop
                    )
                break
            raise ParseError(
                f"expected '&', '\\\\' or \\end but found {t.text!r}", t.col, end=t.stop
            )
        if len({len(r) for r in rows}) != 1:
            raise ParseError(
                "the rows of the matrix have different lengths", tok.col, end=self._last_end()
            )
        if any(isinstance(e, sp.MatrixBase) for r in rows for e in r):
            raise ParseError("matrix entries must be expressions", tok.col, end=self._last_end())
        return sp.ImmutableMatrix(rows)

    def _matrix(self, open_tok: Token):
        rows: list[list] = [[]]
        nested = self.peek().text == "["
        if nested:  # [[a, b], [c, d]]
            rows = []
            while True:
                self.expect("[")
                rows.append(self._row("]"))
                if self.peek().text == ",":
                    self.next()
                    continue
                self.expect("]")
                break
        else:  # [a, b, c] or [a, b; c, d]
            while True:
                rows[-1].append(self.expression())
                t = self.next()
                if t.text == ",":
                    continue
                if t.text == ";":
                    rows.append([])
                    continue
                if t.text == "]":
                    break
                raise ParseError(f"expected ',' ';' or ']' but found {t.text!r}", t.col, end=t.stop)
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            raise ParseError(
                "the rows of the matrix have different lengths", open_tok.col, end=self._last_end()
            )
        for r in rows:
            for e in r:
                if isinstance(e, sp.MatrixBase):
                    raise ParseError(
                        "matrix entries must be expressions", open_tok.col, end=self._last_end()
                    )
        if len(rows) == 1 and not nested:
            return sp.ImmutableMatrix([[e] for e in rows[0]])  # a column vector
        return sp.ImmutableMatrix(rows)

    def _row(self, close: str) -> list:
        row = [self.expression()]
        while self.peek().text == ",":
            self.next()
            row.append(self.expression())
        self.expect(close)
        return row


def parse(text: str, symbols: Mapping[str, sp.Symbol]) -> sp.Basic:
    """Parse ``text`` with only ``symbols`` allowed (see :class:`Parser`)."""
    return Parser(symbols).parse(text)
