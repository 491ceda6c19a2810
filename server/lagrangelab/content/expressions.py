"""The expressions of a lesson: the system's symbols, their sampling ranges, and
``derivation.<result>[i][j]`` references to what the engine derived.

Every expression goes through the safe parser (:mod:`lagrangelab.mathtext`); a reference
is replaced by the engine's own result, so an expected answer can never drift from what
the engine derives. Indices are 0-based.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import sympy as sp

from ..exercises.grading import latex_of_answer
from ..mathtext.errors import ParseError
from ..mathtext.parser import Parser
from ..mechanics.results import Derivation
from ..mechanics.spec import SystemSpec
from ..systems.yaml_loader import ContentError

__all__ = ["REF", "RESULTS", "Expressions", "default_ranges", "kind_of", "resolve"]

REF = re.compile(r"derivation\.([A-Za-z_]+)((?:\[\s*\d+\s*\])*)")
# results of the engine a lesson may name: derivation.<name> → Derivation attribute
RESULTS = {
    "kinetic_energy": "kinetic_energy",
    "T": "kinetic_energy",
    "potential_energy": "potential_energy",
    "V": "potential_energy",
    "lagrangian": "lagrangian",
    "L": "lagrangian",
    "dL_dqdot": "dL_dqdot",
    "ddt_dL_dqdot": "ddt_dL_dqdot",
    "dL_dq": "dL_dq",
    "generalized_forces": "generalized_forces",
    "tau": "generalized_forces",
    "mass_matrix": "mass_matrix",
    "D": "mass_matrix",
    "christoffel": "christoffel",
    "christoffel_mls": "christoffel_mls",
    "coriolis_matrix": "coriolis_matrix",
    "C": "coriolis_matrix",
    "gravity": "gravity",
    "g": "gravity",
    "input_matrix": "input_matrix",
    "B": "input_matrix",
    "equations": "equations",
    "mass_matrix_dot": "mass_matrix_dot",
    "D_dot": "mass_matrix_dot",
    "skew_matrix": "skew_matrix",
    "N": "skew_matrix",
    "euler_lagrange": "euler_lagrange",
    "regressor": "regressor",
    "Y": "regressor",
    "theta": "theta",
    "base_regressor": "base_regressor",
    "base_theta": "base_theta",
}


def default_ranges(spec: SystemSpec, der: Derivation) -> dict[str, tuple[float, float]]:
    """Sampling ranges of every symbol of a system: physical, away from degenerate values.

    Positive parameters stay ≥ 1 % of their maximum; angles in (−π, π); lengths in (−2, 2);
    rates and accelerations in (−3, 3); inputs in (−5, 5).
    """
    out: dict[str, tuple[float, float]] = {}
    for c, q in zip(spec.coordinates, der.q, strict=True):
        out[q.name] = (
            (-3.1, 3.1) if c.unit == "rad" else (-1.0, 1.0) if c.unit == "-" else (-2.0, 2.0)
        )
    for s in (*der.q_dot, *der.q_ddot):
        out[s.name] = (-3.0, 3.0)
    for p in spec.parameters:
        lo, hi = float(p.min), float(p.max)
        if p.positive or lo > 0:
            lo = max(lo, 0.01 * hi)
        out[p.name] = (lo, hi)
    for u in spec.inputs:
        out[u.name] = (-5.0, 5.0)
    return out


def _plain(value: Any) -> Any:
    """Rename every symbol to a plain one of the same name (engine symbols may carry
    assumptions; the checker samples plain names)."""
    if isinstance(value, sp.Basic):
        return value.xreplace({s: sp.Symbol(s.name) for s in value.free_symbols})
    return value


def resolve(der: Derivation, name: str, indices: list[int]) -> Any:
    """``derivation.<name>[i][j]…`` → the engine's result (0-based indices)."""
    if name not in RESULTS:
        raise KeyError(f"unknown result {name!r}; known: {', '.join(sorted(RESULTS))}")
    attr = RESULTS[name]
    if attr == "euler_lagrange":
        lhs, rhs = der.equations, der.generalized_forces
        value: Any = tuple(sp.Eq(lhs[k], rhs[k], evaluate=False) for k in range(lhs.rows))
    elif attr in ("mass_matrix_dot", "skew_matrix"):  # Ḋ = Σ ∂D/∂q_k q̇_k, N = Ḋ − 2C
        D = der.mass_matrix
        Ddot = sum(
            (D.diff(qk) * vk for qk, vk in zip(der.q, der.q_dot, strict=True)), sp.zeros(*D.shape)
        )
        value = Ddot if attr == "mass_matrix_dot" else Ddot - 2 * der.coriolis_matrix
        value = sp.ImmutableMatrix(value)
    elif attr in ("regressor", "theta"):
        if der.regressor is None or der.regressor.Y is None:
            raise KeyError(f"{der.spec.id} has no regressor")
        value = der.regressor.Y if attr == "regressor" else sp.ImmutableMatrix(der.regressor.theta)
    elif attr in ("base_regressor", "base_theta"):
        if der.base is None:
            raise KeyError(f"{der.spec.id} has no base parameter set")
        value = der.base.Y if attr == "base_regressor" else sp.ImmutableMatrix(der.base.theta)
    else:
        value = getattr(der, attr)
    for depth, i in enumerate(indices):
        if isinstance(value, sp.MatrixBase):
            # one index left on a vector: its entry; otherwise a matrix's row (D[0][1])
            last = depth == len(indices) - 1
            if last and 1 in value.shape:
                seq = list(value)
            else:
                seq = [sp.ImmutableMatrix(value.row(r)) for r in range(value.rows)]
        elif isinstance(value, tuple | list):
            seq = list(value)
        else:
            raise KeyError(f"derivation.{name} has no index [{i}] (it is a scalar)")
        if not 0 <= i < len(seq):
            raise KeyError(f"index [{i}] of derivation.{name} is out of range 0…{len(seq) - 1}")
        value = seq[i]
    if isinstance(value, tuple):
        raise KeyError(f"derivation.{name} needs more indices")
    if isinstance(value, sp.MatrixBase):
        value = sp.ImmutableMatrix(value)
    return _plain(value)


class Expressions:
    """Parse expressions of one lesson: the system's symbols plus references to results."""

    def __init__(self, path: Path, spec: SystemSpec, der: Derivation):
        self.path, self.der = path, der
        self.ranges = default_ranges(spec, der)
        self.state = tuple(s.name for s in (*der.q, *der.q_dot, *der.q_ddot, *spec.u))
        self.inputs = tuple(s.name for s in spec.u)
        self.rates = tuple(s.name for s in (*der.q_dot, *der.q_ddot))
        self.latex = {s.name: t for s, t in spec.latex_names().items()}
        self.latex.update({s.name: t for s, t in der.spec.latex_names().items()})
        for s in (*der.q_dot, *der.q_ddot):
            self.latex.setdefault(s.name, s.name)

    def parse(self, text: Any, line: int, *, names: Mapping[str, tuple] | None = None) -> Any:
        if isinstance(text, bool) or not isinstance(text, str | int | float):
            raise ContentError(self.path, line, f"expected an expression, got {text!r}")
        text = str(text).strip()
        names = dict(names if names is not None else self.ranges)
        refs: dict[str, Any] = {}

        def substitute(m: re.Match) -> str:
            indices = [int(i) for i in re.findall(r"\d+", m.group(2))]
            try:
                value = resolve(self.der, m.group(1), indices)
            except KeyError as exc:
                raise ContentError(self.path, line, f"{m.group(0)}: {exc.args[0]}") from None
            key = f"REF{len(refs)}"
            refs[key] = value
            return f" {key} "

        replaced = REF.sub(substitute, text)
        if len(refs) == 1 and replaced.strip() == "REF0":
            return refs["REF0"]
        for value in refs.values():
            if not isinstance(value, sp.Expr):
                raise ContentError(
                    self.path,
                    line,
                    "a matrix or equation result must stand alone, not in a formula",
                )
        symbols = {n: sp.Symbol(n) for n in names}
        symbols.update({k: sp.Symbol(k) for k in refs})
        try:
            value = Parser(symbols).parse(replaced)
        except ParseError as exc:
            raise ContentError(self.path, line, f"{text!r}: {exc}") from None
        return value.xreplace({sp.Symbol(k): v for k, v in refs.items()})

    def tex(self, value: Any) -> str:
        return latex_of_answer(value, self.latex)


def kind_of(value: Any) -> str:
    if isinstance(value, sp.Eq):
        return "equation"
    if isinstance(value, sp.MatrixBase):
        return "vector" if value.cols == 1 else "matrix"
    return "expression"
