"""The safe math parser: student answers and lesson expressions → sympy, without ``eval``.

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

Inputs are bounded (length, nesting depth, size of numeric exponents) so that no answer
can make the server spin.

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
lagrangelab.exercises.parser.ParseError: unknown name 'I' at column 1; allowed: l1, lc2, m2, q2, pi
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass

import sympy as sp

__all__ = ["MAX_DEPTH", "MAX_LENGTH", "ParseError", "Parser", "parse"]

MAX_LENGTH = 2000
MAX_DEPTH = 60
MAX_EXPONENT = 100
MAX_DIGITS = 40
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
    """A malformed expression; the message names the problem and its column (1-based)."""

    def __init__(self, message: str, column: int | None = None, allowed: str | None = None):
        text = message
        if column is not None:
            text += f" at column {column}"
        if allowed:
            text += f"; allowed: {allowed}"
        super().__init__(text)
        self.column = column


@dataclass(frozen=True)
class Token:
    kind: str  # num, name, op, latex, end
    text: str
    col: int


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


def tokenize(text: str) -> list[Token]:
    """Split into tokens; anything else (quotes, dots, backticks …) is an error."""
    if len(text) > MAX_LENGTH:
        raise ParseError(f"the expression is longer than {MAX_LENGTH} characters")
    text = text.replace("ℓ", "l")  # one character for one: columns stay right
    # precomposed dotted letters (ṙ, ẋ, ÿ) as letter + combining mark, like θ̇
    text = "".join(_DECOMPOSED.get(c, c) for c in text)
    out: list[Token] = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None or m.end() == pos:
            raise ParseError(f"unexpected character {text[pos]!r}", pos + 1)
        kind = m.lastgroup
        tok = m.group()
        if kind == "num" and len(tok) > MAX_DIGITS:
            raise ParseError(f"the number {tok[:12]}… has too many digits", pos + 1)
        if kind == "op":
            tok = {"·": "*", "×": "*", "−": "-"}.get(tok, tok)
        if kind == "latex" and tok[1:] in _LATEX_SKIP:
            kind = "ws"  # \left( \right) and spacing commands carry no meaning here
        if kind != "ws":
            out.append(Token(kind, tok, pos + 1))
        pos = m.end()
    out.append(Token("end", "", len(text) + 1))
    return out


def _normal(name: str) -> str:
    """Alias key: Greek letters spelled out, no underscores or braces, lower-cased dots."""
    for g, word in GREEK.items():
        name = name.replace(g, word)
    return name.replace("_", "").replace("{", "").replace("}", "")


class Parser:
    """Parse expressions over a fixed set of declared symbols ``{name: Symbol}``."""

    def __init__(self, symbols: Mapping[str, sp.Symbol]):
        self.symbols = dict(symbols)
        self._alias: dict[str, sp.Symbol] = {}
        for name, sym in self.symbols.items():
            for key in {name, _normal(name)}:
                self._alias.setdefault(key, sym)
            # q1_dot ↔ q1dot ↔ dot(q1): the dotted forms are reached through \dot too
        self._allowed = ", ".join([*sorted(self.symbols), "pi"])

    # --- entry point ----------------------------------------------------------------------
    def parse(self, text: str) -> sp.Basic:
        """An expression, an ``Eq`` (with ``=``) or an ``ImmutableMatrix`` (with ``[…]``)."""
        self.toks = tokenize(text)
        self.i = 0
        self.depth = 0
        self.nodes = 0
        if self.toks[0].kind == "end":
            raise ParseError("the expression is empty")
        lhs = self.expression()
        if self.peek().text == "=":
            self.next()
            rhs = self.expression()
            if isinstance(lhs, sp.MatrixBase) or isinstance(rhs, sp.MatrixBase):
                if not (isinstance(lhs, sp.MatrixBase) and isinstance(rhs, sp.MatrixBase)):
                    raise ParseError("both sides of '=' must be matrices, or neither")
                result = sp.Eq(sp.ImmutableMatrix(lhs), sp.ImmutableMatrix(rhs), evaluate=False)
            else:
                result = sp.Eq(lhs, rhs, evaluate=False)
        else:
            result = lhs
        tok = self.peek()
        if tok.kind != "end":
            raise ParseError(f"unexpected {tok.text!r}", tok.col)
        return result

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
            raise ParseError(f"expected {text!r} but found {found}", tok.col)
        return tok

    def _count(self, col: int) -> None:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise ParseError(f"the expression has more than {MAX_NODES} parts", col)

    def _enter(self, col: int) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ParseError(f"the expression is nested deeper than {MAX_DEPTH}", col)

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
                    Token("op", "/" if tok.text == "/" else "*", tok.col), node, rhs
                )
            elif self._starts_atom(tok):  # implicit multiplication: 2 l1 cos(q2)
                rhs = self.power()
                node = self._binary(Token("op", "*", tok.col), node, rhs)
            else:
                return node

    def unary(self):
        tok = self.peek()
        if tok.text in ("-", "+"):
            self.next()
            self._enter(tok.col)
            operand = self.unary()
            self.depth -= 1
            return -operand if tok.text == "-" else operand
        return self.power()

    def power(self):
        base = self.atom()
        tok = self.peek()
        if tok.text in ("^", "**"):
            self.next()
            self._enter(tok.col)
            if self.peek().text == "{":
                self.next()
                exp = self.expression()
                self.expect("}")
            else:
                exp = self.unary()
            self.depth -= 1
            return self._pow(base, exp, tok.col)
        return base

    def _pow(self, base, exp, col: int):
        if isinstance(base, sp.MatrixBase) or isinstance(exp, sp.MatrixBase):
            raise ParseError("powers of vectors and matrices are not supported", col)
        if exp.is_number and abs(exp) > MAX_EXPONENT:
            raise ParseError(f"exponents are limited to ±{MAX_EXPONENT}", col)
        if base.is_number and exp.is_number and abs(base) > 10**6 and abs(exp) > 3:
            raise ParseError("this power is too large to evaluate", col)
        if base.is_number and exp.free_symbols:  # 9^(9^q) explodes at the sample points
            raise ParseError("a number to a symbolic power is not supported; use exp(…)", col)
        return sp.Pow(base, exp)

    def _binary(self, op: Token, a, b):
        self._count(op.col)
        try:
            if op.text == "+":
                return a + b
            if op.text == "-":
                return a - b
            if op.text == "*":
                return a * b
            if isinstance(b, sp.MatrixBase):
                raise ParseError("cannot divide by a vector or matrix", op.col)
            if b == 0:
                raise ParseError("division by zero", op.col)
            return a / b
        except (TypeError, ValueError, sp.ShapeError) as exc:
            if isinstance(exc, ParseError):
                raise
            raise ParseError(f"the sizes do not match for {op.text!r}", op.col) from None

    def atom(self):
        tok = self.next()
        self._count(tok.col)
        self._enter(tok.col)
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
            return (
                sp.Rational(tok.text)
                if "." in tok.text or "e" in tok.text.lower()
                else (sp.Integer(tok.text))
            )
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
            raise ParseError("the expression ends too early: something is missing", tok.col)
        raise ParseError(f"unexpected {tok.text!r}", tok.col)

    def _call(self, fn, tok: Token):
        """``f(x)``, ``f{x}`` (LaTeX) or ``f x`` (``\\cos q_2``)."""
        nxt = self.peek()
        if nxt.text in ("^", "**"):  # \sin^2 x = (sin x)^2
            self.next()
            exp = self.atom()
            arg = self.power()
            return self._pow(fn(arg), exp, nxt.col)
        if nxt.text == "(":
            self.next()
            arg = self._group(")")
        elif nxt.text == "{":
            self.next()
            arg = self._group("}")
        elif self._starts_atom(nxt):
            arg = self.power()
        else:
            raise ParseError(f"{tok.text.lstrip(chr(92))} needs an argument", tok.col)
        if isinstance(arg, sp.MatrixBase):
            raise ParseError(f"{tok.text.lstrip(chr(92))} of a vector is not supported", tok.col)
        return fn(arg)

    def _subscript(self) -> str:
        """After ``_``: a single character or a braced group of letters and digits."""
        nxt = self.next()
        if nxt.text == "{":
            parts = []
            while self.peek().text != "}":
                t = self.next()
                if t.kind not in ("name", "num"):
                    raise ParseError(f"unexpected {t.text!r} in a subscript", t.col)
                parts.append(t.text)
            self.next()
            return "".join(parts)
        if nxt.kind in ("name", "num"):
            return nxt.text
        raise ParseError("a subscript needs a name or a number", nxt.col)

    def _name(self, tok: Token):
        name = tok.text
        if self.peek().text == "_":  # l_{c1}, q_1 written with a separate subscript
            self.next()
            name = f"{name}_{self._subscript()}"
        if DOT in name or DDOT in name:  # θ̇ = theta_dot, q̈_1 = q1_ddot
            suffix = "_ddot" if DDOT in name or name.count(DOT) == 2 else "_dot"
            name = name.replace(DOT, "").replace(DDOT, "") + suffix
        if name.endswith("'"):
            raise ParseError("primes are not supported; write q1_dot", tok.col)
        key = _normal(name)
        if key in FUNCTIONS and name not in self.symbols:
            return self._call(FUNCTIONS[key], tok)
        sym = self._alias.get(name) or self._alias.get(key)
        if sym is not None:
            return sym
        if key == "pi":
            return sp.pi
        split = self._split(key)
        if split is not None:
            return sp.Mul(*split)
        raise ParseError(f"unknown name {name!r}", tok.col, self._allowed)

    def _split(self, key: str):
        """The unique way to write ``key`` as declared names in a row, or None."""
        names = sorted((k for k in self._alias if k and k == _normal(k)), key=len, reverse=True)
        ways: list[list[sp.Symbol]] = []

        def walk(rest: str, acc: list):
            if len(ways) > 1:
                return
            if not rest:
                ways.append(list(acc))
                return
            for k in names:
                if rest.startswith(k):
                    walk(rest[len(k) :], [*acc, self._alias[k]])

        if len(key) <= 40:
            walk(key, [])
        return ways[0] if len(ways) == 1 else None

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
            return self._binary(Token("op", "/", tok.col), num, den)
        if cmd == "operatorname":  # \operatorname{sin}(x)
            self.expect("{")
            name = self.next()
            self.expect("}")
            if name.kind != "name":
                raise ParseError(r"\operatorname needs a name", name.col)
            return self._name(name)
        if cmd == "begin":  # \begin{bmatrix} a & b \\ c & d \end{bmatrix} (MathLive)
            return self._environment(tok)
        if cmd == "ell":  # ℓ is the letter l: \ell_{c1} = l_c1
            return self._name(Token("name", "l", tok.col))
        if cmd == "sqrt":
            if self.peek().text != "{":
                raise ParseError(r"\sqrt needs {…}", tok.col)
            self.next()
            return sp.sqrt(self._group("}"))
        if cmd in ("dot", "ddot"):
            braced = self.peek().text == "{"  # \dot{q}_1, or \dot q_1 / \dot\theta
            if braced:
                self.next()
            inner = self.next()
            if inner.kind not in ("name", "latex"):
                raise ParseError(f"\\{cmd}{{…}} needs a coordinate", inner.col)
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
                    return sym
            raise ParseError(f"unknown name '{base}{suffix}'", tok.col, self._allowed)
        if cmd in FUNCTIONS:
            return self._call(FUNCTIONS[cmd], tok)
        if cmd == "pi" and "pi" not in self.symbols:
            return sp.pi
        if cmd in GREEK.values() or cmd in self.symbols:
            return self._name(Token("name", cmd, tok.col))
        raise ParseError(f"the LaTeX command \\{cmd} is not supported", tok.col)

    def _environment(self, tok: Token):
        self.expect("{")
        env = self.next()
        self.expect("}")
        if env.text not in ("bmatrix", "pmatrix", "matrix", "Bmatrix"):
            raise ParseError(f"the environment {env.text!r} is not supported", env.col)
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
                    raise ParseError(f"\\begin{{{env.text}}} ends with {close.text!r}", close.col)
                break
            raise ParseError(f"expected '&', '\\\\' or \\end but found {t.text!r}", t.col)
        if len({len(r) for r in rows}) != 1:
            raise ParseError("the rows of the matrix have different lengths", tok.col)
        if any(isinstance(e, sp.MatrixBase) for r in rows for e in r):
            raise ParseError("matrix entries must be expressions", tok.col)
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
                raise ParseError(f"expected ',' ';' or ']' but found {t.text!r}", t.col)
        widths = {len(r) for r in rows}
        if len(widths) != 1:
            raise ParseError("the rows of the matrix have different lengths", open_tok.col)
        for r in rows:
            for e in r:
                if isinstance(e, sp.MatrixBase):
                    raise ParseError("matrix entries must be expressions", open_tok.col)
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
