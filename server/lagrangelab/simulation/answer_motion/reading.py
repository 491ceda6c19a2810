"""Reading the answer: the safe parser's tree over the system's symbols, every node
checked against a whitelist (:func:`check_tree`, the second lock on the door), and the
piece of the model the exercise asks for (:func:`find_piece`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sympy as sp

from ...mathtext.errors import ParseError
from ...mathtext.parser import Parser
from ...numeric.codegen import build_kernel
from .job import MotionJob, NoModel, Piece, piece_of
from .models import TrueSystem

__all__ = ["check_tree", "find_piece", "parse_answer"]


_ALLOWED_NODES = (
    sp.Add,
    sp.Mul,
    sp.Pow,
    sp.Symbol,
    sp.Integer,
    sp.Rational,
    sp.Float,
    sp.sin,
    sp.cos,
    sp.tan,
    sp.cot,
    sp.sec,
    sp.csc,
    sp.asin,
    sp.acos,
    sp.atan,
    sp.sinh,
    sp.cosh,
    sp.tanh,
    sp.exp,
    sp.log,
    sp.Abs,
)
_ALLOWED_ATOMS = (sp.core.numbers.Pi, sp.core.numbers.Exp1, sp.core.numbers.Half)


def check_tree(value: sp.Basic, known: set[sp.Symbol]) -> None:
    """Refuse any node the code generation should not see: only arithmetic, the parser's
    functions, numbers and the system's own symbols (the parser builds nothing else; this
    is the second lock on the door). An equation or a matrix is checked part by part."""
    if value is sp.true:  # sympy decides "θ̈ = θ̈" on the spot
        raise NoModel(
            "your equation holds for any motion (its two sides are the same), so it does not "
            "say how the system moves"
        )
    if value is sp.false:
        raise NoModel("your equation can never hold (its two sides always differ)")
    if isinstance(value, sp.Eq):
        parts: list[Any] = [value.lhs, value.rhs]
    elif isinstance(value, sp.MatrixBase):
        parts = list(value)
    else:
        parts = [value]
    for node in (node for part in parts for node in sp.preorder_traversal(part)):
        if isinstance(node, sp.Symbol):
            if node not in known:
                raise NoModel(f"your answer uses {node.name}, which is not a symbol of the system")
        elif isinstance(node, sp.Number):
            if not node.is_finite:
                raise NoModel("your answer contains an infinite or undefined number")
        elif isinstance(node, sp.core.numbers.ImaginaryUnit):
            raise NoModel(
                "your answer is a complex number (a logarithm or root of a negative number?), "
                "which no model of motion can use"
            )
        elif not isinstance(node, _ALLOWED_NODES + _ALLOWED_ATOMS):
            raise NoModel(f"your answer contains {type(node).__name__}, which a model cannot use")


def parse_answer(job: MotionJob, system: TrueSystem) -> Any:
    symbols = {name: sp.Symbol(name) for name in job.names}
    quantities = {name: sp.Symbol(name) for name in job.quantities}
    try:
        value = Parser(symbols, quantities=quantities).parse(job.answer)
    except ParseError as exc:
        raise NoModel(f"I could not read your answer: {exc}") from None
    # "theta_ddot = …" answers the quantity the prompt asks for by name
    if isinstance(value, sp.Eq) and value.lhs.is_Symbol and value.lhs.name in job.quantities:
        value = value.rhs
    known = set(system.by_name.values())
    # the parser's plain symbols are the system's (same names, no assumptions)
    value = value.xreplace(
        {s: system.by_name[s.name] for s in value.free_symbols if s.name in system.by_name}
    )
    check_tree(value, known)
    return value


def find_piece(job: MotionJob, system: TrueSystem, params: np.ndarray) -> Piece:
    """The exercise's piece: a bare reference, or a typed answer equal to some q̈_i."""
    piece = piece_of(job.expected_text)
    if piece is not None:
        if any(i >= system.n for i in piece.index):
            raise NoModel(
                "this exercise's answer is not a piece of this system's model", "exercise_id"
            )
        return piece
    expected = job.expected
    if isinstance(expected, sp.Expr) and not isinstance(expected, sp.Eq):
        value = expected.xreplace(
            {s: system.by_name[s.name] for s in expected.free_symbols if s.name in system.by_name}
        )
        state = set(system.q) | set(system.v) | set(system.u)
        if value.free_symbols & state and not value.free_symbols & set(system.a):
            i = _matching_acceleration(system, value, params)
            if i is not None:
                return Piece("qdd", (i,))
    raise NoModel("this exercise's answer is not a piece of a model of motion", "exercise_id")


def _matching_acceleration(system: TrueSystem, value: sp.Expr, params: np.ndarray) -> int | None:
    """The coordinate whose true q̈ equals ``value`` at a few random states, if one does."""
    try:
        check_tree(value, set(system.by_name.values()))
        kernel = build_kernel(
            "expected",
            {"x": sp.Matrix([[value]])},
            (("q", system.q), ("qd", system.v), ("u", system.u), ("p", system.p)),
        ).scalar
    except (NoModel, ValueError):
        return None
    rng = np.random.default_rng(7)
    candidates = set(range(system.n))
    for _ in range(4):
        q = rng.uniform(-1.5, 1.5, system.n)
        v = rng.uniform(-1.5, 1.5, system.n)
        u = rng.uniform(-2.0, 2.0, system.m)
        try:
            a = system.accel(q, v, u, params)
            x = float(kernel(q, v, u, params)["x"][0, 0])
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            return None
        candidates = {i for i in candidates if abs(a[i] - x) <= 1e-9 * (1 + abs(x))}
    return min(candidates) if len(candidates) == 1 else None
