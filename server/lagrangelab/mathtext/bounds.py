"""Bounds on the numbers the parser builds: their size is estimated from the operands
*before* sympy computes them (``9^9^9^9``, ``((10^6)^3)^3…``, ``1e300 · 1e300 · …``), and a
numeric expression is evaluated in double precision with work proportional to its size.
"""

from __future__ import annotations

import cmath
import math

import sympy as sp

from .errors import ParseError

__all__ = [
    "MAX_EXPONENT",
    "MAX_NUMBER_DIGITS",
    "approximate",
    "check_power",
    "check_sum_or_product",
]

MAX_EXPONENT = 100
"""Largest |exponent| of a power with a numeric exponent (``x^100``)."""
MAX_NUMBER_DIGITS = 400
"""Digits of the numerator or denominator of any number the parser builds (``2^100`` has
31); checked from the operands' sizes *before* the arithmetic is done."""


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


def check_power(base: sp.Basic, exp: sp.Basic, col: int, end: int) -> None:
    """Refuse ``base^exp`` before sympy computes it when the result would be huge: the
    exponent is bounded, and a number to a numeric power may have at most
    ``MAX_NUMBER_DIGITS`` digits (``((10^6)^3)^3…`` grows as 6·3^k digits).

    >>> check_power(sp.Integer(10), sp.Integer(6), 1, 2)  # a million: fine
    >>> try:
    ...     check_power(sp.Integer(10), sp.Integer(401), 3, 4)
    ... except ParseError as exc:
    ...     print(exc.message)
    exponents are limited to ±100
    """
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
        raise ParseError("a number to a symbolic power is not supported; use exp(…)", col, end=end)


def check_sum_or_product(op: str, a: object, b: object, col: int, end: int) -> None:
    """Exact arithmetic on rationals grows their digits (``1e300 · 1e300 · …``): bound the
    result of ``a op b`` from the operands' sizes before computing it."""
    if not (isinstance(a, sp.Rational) and isinstance(b, sp.Rational)):
        return
    if op in ("*", "/"):
        digits = _digits(a) + _digits(b)
    else:  # p/q ± r/s = (p s ± r q) / (q s)
        digits = _digits(a) + _digits(b) + 1
    if digits > MAX_NUMBER_DIGITS:
        raise ParseError(
            f"this number is too large: numbers are limited to {MAX_NUMBER_DIGITS} digits",
            col,
            end=end,
        )
