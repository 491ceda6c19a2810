"""The arithmetic grammar of the safe parser: a Pratt (precedence-climbing) reader of
tokens into sympy trees, bounded in depth and in size, with ``[…]`` vectors and matrices.

What a name or a LaTeX command means is the :class:`~lagrangelab.mathtext.parser.Parser`'s
business (its declared symbols); this module knows only operators, numbers and brackets.
"""

from __future__ import annotations

import sympy as sp

from .bounds import check_power, check_sum_or_product
from .errors import ParseError
from .tokens import Token, number, tokenize

__all__ = ["MAX_DEPTH", "MAX_NODES", "Grammar"]

MAX_DEPTH = 60
"""Nesting depth (brackets, signs, powers) of one expression."""
MAX_NODES = 1000
"""Operators and atoms of one expression."""


class Grammar:
    """The token cursor and the grammar below; a subclass gives names and LaTeX commands
    their meaning (:meth:`_name`, :meth:`_latex`)."""

    def _read(self, text: str) -> None:
        """Start on the tokens of ``text`` (normalized), the bounds' counters at zero."""
        self.toks = tokenize(text)
        self.i = 0
        self.depth = 0
        self.nodes = 0

    def _name(self, tok: Token):
        raise NotImplementedError  # the declared symbols are the subclass's

    def _latex(self, tok: Token):
        raise NotImplementedError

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
        """``base^exp``, refused before sympy computes it when the result would be huge
        (:func:`~lagrangelab.mathtext.bounds.check_power`)."""
        end = self._last_end() if end is None else max(end, self._last_end())
        check_power(base, exp, col, end)
        return sp.Pow(base, exp)

    def _binary(self, op: Token, a, b):
        self._count(op.col, end=op.stop)
        check_sum_or_product(op.text, a, b, op.col, op.stop)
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

    # --- vectors and matrices: [a, b], [a, b; c, d], [[a, b], [c, d]] ---------------------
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
