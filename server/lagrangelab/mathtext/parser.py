"""The safe parser's entry point: :class:`Parser` over a fixed set of declared symbols.

The grammar (operators, numbers, brackets) is :class:`~lagrangelab.mathtext.grammar.Grammar`;
this class adds what names and LaTeX commands mean, the functions, ``=`` with its
quantities, and LaTeX matrices (``\\begin{bmatrix}``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import sympy as sp

from .bounds import approximate
from .errors import ParseError
from .grammar import Grammar
from .names import FUNCTIONS, GREEK, Names, alias_key
from .tokens import DDOT, DOT, Token, normalize

__all__ = ["Parser", "parse"]


class Parser(Grammar):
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
        self.names = Names(symbols, quantities)
        self.symbols, self.quantities = self.names.symbols, self.names.quantities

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
        self._read(text)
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
                raise ParseError(
                    f"unknown name {tok.text!r}", tok.col, self.names.allowed, end=tok.stop
                )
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
        if sym in self.names.only_alone:
            self._used.append((sym, tok))
        return sym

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
        key = alias_key(name)
        if key in FUNCTIONS and name not in self.symbols:
            return self._call(FUNCTIONS[key], tok)
        sym = self.names.lookup(name, key)
        if sym is not None:
            return self._symbol(sym, tok)
        if key == "pi":
            return sp.pi
        split = self.names.split(key)
        if split is not None:
            return sp.Mul(*split)
        raise ParseError(
            f"unknown name {name!r}", tok.col, self.names.allowed, end=self._last_end()
        )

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
            sym = self.names.lookup(f"{base}{suffix}", alias_key(f"{base}{suffix}"))
            if sym is not None:
                return self._symbol(sym, tok)
            raise ParseError(
                f"unknown name '{base}{suffix}'", tok.col, self.names.allowed, end=self._last_end()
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


def parse(text: str, symbols: Mapping[str, sp.Symbol]) -> sp.Basic:
    """Parse ``text`` with only ``symbols`` allowed (see :class:`Parser`)."""
    return Parser(symbols).parse(text)
