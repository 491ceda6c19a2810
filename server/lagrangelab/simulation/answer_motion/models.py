"""The two models side by side: the true one (the engine's compiled kernels) and the
student's, compiled from the corrections their answer makes (a :class:`Surgery`, built by
:mod:`~.surgery`) to ``M q̈ + r = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from ...mechanics import derive
from ...mechanics.spec import SystemSpec
from ...numeric.codegen import build_kernel
from ...numeric.model import CompiledModel, compile_model
from .job import Piece

__all__ = ["AnswerModel", "Surgery", "TrueSystem", "system_of"]


class TrueSystem:
    """The true model of a system: symbols, sympy results and compiled kernels."""

    def __init__(self, spec: SystemSpec):
        self.spec = spec
        self.der = derive(spec)
        self.model: CompiledModel = compile_model(self.der, backend="numpy")
        self.q, self.v, self.a = tuple(self.der.q), tuple(self.der.q_dot), tuple(self.der.q_ddot)
        self.u, self.p = tuple(spec.u), tuple(spec.params)
        self.n, self.m = len(self.q), len(self.u)
        self.by_name = {s.name: s for s in (*self.q, *self.v, *self.a, *self.u, *self.p)}
        self._dyn = self.model.kernel("dynamics").scalar
        self._energies = self.model.kernel("energies").scalar
        self._B = self.model.kernel("input_matrix").scalar if self.m else None

    def true_part(self, piece: Piece) -> Any:
        """The engine's value of ``piece`` (plain sympy over the system's symbols)."""
        der, k = self.der, piece.kind
        i = piece.index
        if k == "D":
            return der.mass_matrix[i[0], i[1]] if i else sp.Matrix(der.mass_matrix)
        if k == "g":
            return der.gravity[i[0]] if i else sp.Matrix(der.gravity)
        if k == "tau":
            return der.generalized_forces[i[0]] if i else sp.Matrix(der.generalized_forces)
        if k == "dL_dq":
            return der.dL_dq[i[0]]
        if k == "christoffel":
            return der.christoffel[i[0]][i[1]][i[2]]
        if k == "christoffel_mls":
            return der.christoffel_mls[i[0]][i[1]][i[2]]
        if k == "C":
            return der.coriolis_matrix[i[0], i[1]]
        return {"T": der.kinetic_energy, "V": der.potential_energy, "L": der.lagrangian}[k]

    def dynamics(self, q, v, p) -> tuple[np.ndarray, np.ndarray]:
        out = self._dyn(q, v, p)
        return out["D"], out["h"][:, 0]

    def force(self, q, u, p) -> np.ndarray:
        """τ = B(q) u."""
        if self._B is None:
            return np.zeros(self.n)
        return self._B(q, p)["B"][:, : self.m] @ u

    def energy(self, q, v, p) -> float:
        out = self._energies(q, v, p)
        return float(out["T"]) + float(out["V"])

    def kinetic(self, q, v, p) -> float:
        return float(self._energies(q, v, p)["T"])

    def accel(self, q, v, u, p) -> np.ndarray:
        D, h = self.dynamics(q, v, p)
        return np.linalg.solve(D, self.force(q, u, p) - h)


_SYSTEMS: dict[tuple[str, str], TrueSystem] = {}


def system_of(spec: SystemSpec) -> TrueSystem:
    key = (spec.id, spec.fingerprint())
    if key not in _SYSTEMS:
        _SYSTEMS[key] = TrueSystem(spec)
    return _SYSTEMS[key]


@dataclass
class Surgery:
    """The student's model as corrections to ``M q̈ + r = 0`` (see the module doc)."""

    dM: sp.Matrix
    dr: sp.Matrix
    rows: dict[int, tuple[sp.Matrix, sp.Expr]] = field(default_factory=dict)
    qdd: dict[int, sp.Expr] = field(default_factory=dict)
    lagrangian: bool = False
    """Whether M stays a Hessian of a Lagrangian (T, V, L, D answers): then D_student
    must be symmetric positive definite, and is checked."""
    asymmetric: str | None = None


class AnswerModel:
    """The student's model, compiled: ``accel(q, v, u, p)`` and ``mass(q, v, u, p)``."""

    def __init__(self, system: TrueSystem, surgery: Surgery):
        self.system, self.s = system, surgery
        n = system.n
        A = sp.zeros(n, n)
        b = sp.zeros(n, 1)
        for i, (row, rest) in surgery.rows.items():
            A[i, :] = row
            b[i, 0] = rest
        override = sp.zeros(n, 1)
        for i, e in surgery.qdd.items():
            override[i, 0] = e
        args = (("q", system.q), ("qd", system.v), ("u", system.u), ("p", system.p))
        self.kernel = build_kernel(
            "answer", {"dM": surgery.dM, "dr": surgery.dr, "A": A, "b": b, "qdd": override}, args
        ).scalar
        self.rows = sorted(surgery.rows)
        self.overrides = sorted(surgery.qdd)

    def _parts(self, q, v, u, p):
        D, h = self.system.dynamics(q, v, p)
        k = self.kernel(q, v, u, p)
        M = D + k["dM"]
        r = h - self.system.force(q, u, p) + k["dr"][:, 0]
        for i in self.rows:
            M[i, :] = k["A"][i, :]
            r[i] = k["b"][i, 0]
        return M, r, k

    def mass(self, q, v, u, p) -> np.ndarray:
        return self._parts(q, v, u, p)[0]

    def accel(self, q, v, u, p) -> np.ndarray:
        M, r, k = self._parts(q, v, u, p)
        a = np.linalg.solve(M, -r)
        for i in self.overrides:
            a[i] = k["qdd"][i, 0]
        return a
