"""A student's answer in motion: the model with their piece in place of the true one.

(The simulation stage: it reads the answer with the safe parser, a leaf, and compiles and
integrates with :mod:`lagrangelab.numeric`; the sandboxed worker of
:mod:`lagrangelab.exercises.sandbox` runs :func:`run` by reference, and the lessons ask it
which exercises have motion.)

When an exercise asks for a piece of a model — an Euler–Lagrange equation, a q̈, an entry
of D(q), of g(q), T, V, L, ∂L/∂q or a generalized force — this module builds the model a
student's answer implies, simulates it beside the true one from the same state, and reads
the difference in plain sentences (energy drift, a flipped restoring term, a moved rest
pose, a D that is not positive definite, when the motions part).

**Model surgery from the parsed tree.** The answer is read by the safe parser
(:mod:`lagrangelab.mathtext`) into a sympy tree over the system's symbols; every node of
that tree is checked against a whitelist (:func:`_check_tree`) before anything is built
from it. The
student's model is the true one plus a correction, in the form of Spong 6.3.12
``D(q) q̈ + C(q, q̇) q̇ + g(q) = τ`` written as ``M q̈ + r = 0`` with ``M = D`` and
``r = C q̇ + g − τ``:

* T, V or L: ΔL = L_student − L; the Euler–Lagrange equations of ΔL are linear in L, so
  ``ΔM = ∂²ΔL/∂q̇∂q̇ᵀ`` and ``Δr = (∂²ΔL/∂q̇∂qᵀ) q̇ − ∂ΔL/∂q`` (Spong 6.3.5–6.3.6);
* an entry d_ij of D: ΔL = ½ q̇ᵀ ΔD q̇ with ΔD at (i, j) and (j, i) — so the Christoffel
  terms of the student's D come along, as they would in their own derivation;
* g_i, ∂L/∂q_i or τ_i: that entry of r changes by the difference;
* a Christoffel symbol (Spong's c_ijk, in equation k times q̇_i q̇_j, or MLS's Γ_ijk, in
  equation i times q̇_j q̇_k — each with its symmetric twin) or an entry C_ij (times q̇_j):
  the velocity terms of that equation change by the difference;
* equation i (``lhs = rhs``, or ``τ_i = expr``): row i of ``M q̈ + r = 0`` is replaced by
  the student's equation, which must be linear in q̈ (any scaling of it moves alike);
* q̈_i: the forward dynamics of coordinate i is the student's expression.

The true model's D, C q̇ + g, B and energies are the engine's own compiled kernels
(:mod:`lagrangelab.numeric.model`); the correction is compiled by the project's code
generation (:func:`lagrangelab.numeric.codegen.build_kernel`), which prints a whitelisted
tree with every symbol renamed to a generated identifier. No text of the answer is ever evaluated.

**Motion.** Both models are integrated with the same fixed-step RK4 from the same state,
so a correct answer (the same model in another form) gives motion equal to rounding.
When a wrong answer moves exactly as the true model from the lesson's start — its terms
act on velocities the start does not have, or only on an input — both are run again from
a moving start, or with a constant input held, and a note says so.
The energy shown for both is the *true* system's T + V (minus the work of the inputs) along
each motion: conserved by the true model, and a witness of every wrong one.

>>> import lagrangelab as ll
>>> spec = ll.load_system("inverted_pendulum")
>>> job = MotionJob("theta_ddot = -g sin(theta)/l", "derivation.euler_lagrange[0]", spec,
...                 names=("theta", "theta_dot", "theta_ddot", "m", "l", "g", "f"),
...                 q0=(0.3,), qd0=(0.0,), duration=1.0)
>>> reply = run(job)
>>> reply["ok"], [d["kind"] for d in reply["diagnoses"]][:1]
(True, ['restoring'])
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from ..mathtext import ParseError, Parser
from ..mechanics import derive
from ..mechanics.spec import SystemSpec
from ..numeric.codegen import build_kernel
from ..numeric.model import CompiledModel, compile_model

__all__ = [
    "MAX_DURATION",
    "MotionJob",
    "NoModel",
    "Piece",
    "offers_motion",
    "piece_of",
    "run",
]

MAX_DURATION = 10.0
"""Seconds of motion a request may ask for."""
STEPS_PER_SECOND = 200
"""RK4 steps per simulated second (5 ms: the course's systems swing at a few rad/s)."""
MIN_STEPS_PER_SECOND = 20
OPERATION_BUDGET = 2e6
"""Operations of the generated dynamics code one motion may cost (~0.2 s of Python): a
system whose D and C q̇ + g take thousands (the PUMA 560) is stepped more coarsely, down to
:data:`MIN_STEPS_PER_SECOND`, so a motion fits in the sandbox's time limit."""
MAX_SAMPLES = 401
"""Samples of each motion returned (the plots need no more)."""
PROBE_INPUT = 1.0
"""The constant input (N or N m) held when the piece depends on an input, so that a
mistake in its input terms moves too (with no input it would not show)."""
ENERGY_TOLERANCE = 0.02
"""Relative change of the true energy along a motion above which it is called not
conserved (the true model keeps it to ~1e-8 at this step)."""
SAME_TOLERANCE = 1e-8
"""Relative difference of the accelerations at random states below which two models
are the same model."""


class NoModel(ValueError):
    """The answer cannot make a model of motion; ``str()`` is one sentence saying why and
    ``field`` what it is about: ``answer``, ``exercise_id`` (the exercise has no motion),
    ``duration``, ``q0``."""

    def __init__(self, message: str, field: str = "answer"):
        super().__init__(message)
        self.field = field


# --- what the exercise asks for ---------------------------------------------------------------
@dataclass(frozen=True)
class Piece:
    """Which piece of the model an exercise's answer is: ``kind`` and its indices.

    Kinds: ``equation`` (Euler–Lagrange equation i as ``lhs = rhs``), ``lhs`` (its left
    side ``(D q̈ + C q̇ + g)_i``, answering ``τ_i = …``), ``qdd`` (q̈_i), ``D`` (entry
    (i, j), or the whole matrix with no index), ``g`` and ``tau`` (entry i or the whole
    vector), ``dL_dq`` (entry i), ``T``, ``V``, ``L``, ``christoffel`` (Spong's c_ijk),
    ``christoffel_mls`` (MLS's Γ_ijk) and ``C`` (entry (i, j) of C(q, q̇)).
    """

    kind: str
    index: tuple[int, ...] = ()

    @property
    def whole(self) -> bool:
        return self.kind in ("D", "g", "tau") and not self.index


_RESULT_KIND = {
    "euler_lagrange": "equation",
    "equations": "lhs",
    "mass_matrix": "D",
    "D": "D",
    "gravity": "g",
    "g": "g",
    "generalized_forces": "tau",
    "tau": "tau",
    "dL_dq": "dL_dq",
    "kinetic_energy": "T",
    "T": "T",
    "potential_energy": "V",
    "V": "V",
    "lagrangian": "L",
    "L": "L",
    "christoffel": "christoffel",
    "christoffel_mls": "christoffel_mls",
    "coriolis_matrix": "C",
    "C": "C",
}
_INDICES = {"equation": 1, "lhs": 1, "D": 2, "g": 1, "tau": 1, "dL_dq": 1, "T": 0, "V": 0, "L": 0}
_INDICES |= {"christoffel": 3, "christoffel_mls": 3, "C": 2}
_REFERENCE = re.compile(r"\s*derivation\.([A-Za-z_]+)((?:\[\s*\d+\s*\])*)\s*")


def piece_of(expected_text: str) -> Piece | None:
    """The piece an exercise's ``answer:`` names, when it is a bare reference to a
    model result (``derivation.mass_matrix[0][1]``); None otherwise (a typed answer may
    still be a q̈: :func:`run` recognises that by value).

    >>> piece_of("derivation.euler_lagrange[1]"), piece_of("derivation.mass_matrix")
    (Piece(kind='equation', index=(1,)), Piece(kind='D', index=()))
    >>> piece_of("derivation.christoffel[0][1][0]"), piece_of("m g l") is None
    (Piece(kind='christoffel', index=(0, 1, 0)), True)
    """
    m = _REFERENCE.fullmatch(str(expected_text))
    if not m or m.group(1) not in _RESULT_KIND:
        return None
    kind = _RESULT_KIND[m.group(1)]
    index = tuple(int(i) for i in re.findall(r"\d+", m.group(2)))
    if len(index) == _INDICES[kind] or (kind in ("D", "g", "tau") and not index):
        return Piece(kind, index)
    return None


# --- the job ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MotionJob:
    """One motion to show, as plain data (it pickles into a sandboxed worker).

    ``answer`` is the untrusted text; ``expected_text`` the exercise's ``answer:`` (a
    reference such as ``derivation.gravity[1]``, or a typed expression — then
    ``expected`` holds its value); ``names`` the symbols the answer may use;
    ``quantities`` what the prompt asks for by name (``theta_ddot = …`` answers it).
    """

    answer: str
    expected_text: str
    spec: SystemSpec
    names: tuple[str, ...]
    q0: tuple[float, ...]
    qd0: tuple[float, ...]
    duration: float = 2.0
    params: Mapping[str, float] = field(default_factory=dict)
    expected: Any = None
    quantities: tuple[str, ...] = ()
    latex_names: Mapping[str, str] = field(default_factory=dict)
    steps_per_second: int = STEPS_PER_SECOND

    @classmethod
    def for_exercise(
        cls,
        exercise: Any,
        spec: SystemSpec,
        answer: str,
        *,
        lesson_meta: Mapping[str, Any] | None = None,
        q0: Sequence[float] | None = None,
        qd0: Sequence[float] | None = None,
        duration: float | None = None,
    ) -> MotionJob:
        """The job for ``answer`` to a lesson's exercise (a
        :class:`~lagrangelab.content.exercise.Exercise`): the start state and duration as
        given, else the exercise's ``motion:`` settings, else the lesson's ``q0``/``qd0``
        (zeros where it has none) and 2 s."""
        meta = dict(lesson_meta or {})
        own = getattr(exercise, "motion", None) or {}
        n = spec.n

        def lesson_state(key: str) -> list[float]:
            # a lesson's state of the wrong length is its own error (``lessons check``)
            value = meta.get(key) or []
            return list(value) if len(value) == n else [0.0] * n

        start = q0 if q0 is not None else own.get("q0", lesson_state("q0"))
        rate = qd0 if qd0 is not None else own.get("qd0", lesson_state("qd0"))
        return cls(
            answer=answer,
            expected_text=exercise.expected_text,
            spec=spec,
            names=tuple(exercise.ranges),
            q0=tuple(float(x) for x in start),
            qd0=tuple(float(x) for x in rate),
            duration=float(duration if duration is not None else own.get("duration", 2.0)),
            params=dict(meta.get("params") or {}),
            expected=exercise.expected,
            quantities=tuple(exercise.quantities),
            latex_names=dict(exercise.latex_names),
        )


# --- the tree whitelist ---------------------------------------------------------------------------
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


def _check_tree(value: sp.Basic, known: set[sp.Symbol]) -> None:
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


# --- the models --------------------------------------------------------------------------------
class _System:
    """The true model of a system: symbols, sympy results and compiled kernels."""

    def __init__(self, spec: SystemSpec):
        self.spec = spec
        self.der = derive(spec)
        self.model: CompiledModel = compile_model(self.der, backend="numpy")
        self.q, self.v, self.a = tuple(self.der.q), tuple(self.der.q_dot), tuple(self.der.q_ddot)
        self.u, self.p = tuple(spec.u), tuple(spec.params)
        self.n, self.m = len(self.q), len(self.u)
        self.by_name = {s.name: s for s in (*self.q, *self.v, *self.a, *self.u, *self.p)}
        self._dyn = self.model._kernel("dynamics").scalar
        self._energies = self.model._kernel("energies").scalar
        self._B = self.model._kernel("input_matrix").scalar if self.m else None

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


_SYSTEMS: dict[tuple[str, str], _System] = {}


def _system(spec: SystemSpec) -> _System:
    key = (spec.id, spec.fingerprint())
    if key not in _SYSTEMS:
        _SYSTEMS[key] = _System(spec)
    return _SYSTEMS[key]


@dataclass
class _Surgery:
    """The student's model as corrections to ``M q̈ + r = 0`` (see the module doc)."""

    dM: sp.Matrix
    dr: sp.Matrix
    rows: dict[int, tuple[sp.Matrix, sp.Expr]] = field(default_factory=dict)
    qdd: dict[int, sp.Expr] = field(default_factory=dict)
    lagrangian: bool = False
    """Whether M stays a Hessian of a Lagrangian (T, V, L, D answers): then D_student
    must be symmetric positive definite, and is checked."""
    asymmetric: str | None = None


class _AnswerModel:
    """The student's model, compiled: ``accel(q, v, u, p)`` and ``mass(q, v, u, p)``."""

    def __init__(self, system: _System, surgery: _Surgery):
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


def _euler_lagrange_of(dL: sp.Expr, system: _System) -> tuple[sp.Matrix, sp.Matrix]:
    """ΔM = ∂²ΔL/∂q̇∂q̇ᵀ and Δr = (∂²ΔL/∂q̇∂qᵀ) q̇ − ∂ΔL/∂q: the change of ``M q̈ + r``
    that a change ΔL of the Lagrangian makes (d/dt ∂L/∂q̇ − ∂L/∂q, Spong 6.3.6)."""
    q, v, n = system.q, system.v, system.n
    grad_v = [sp.diff(dL, vi) for vi in v]
    dM = sp.Matrix(n, n, lambda i, j: sp.diff(grad_v[i], v[j]))
    dr = sp.Matrix(
        [
            sum((sp.diff(grad_v[i], q[k]) * v[k] for k in range(n)), sp.S.Zero) - sp.diff(dL, q[i])
            for i in range(n)
        ]
    )
    return dM, dr


def _uses(value: Any, symbols: Sequence[sp.Symbol]) -> list[str]:
    free = value.free_symbols if isinstance(value, sp.Basic) else set()
    return [s.name for s in symbols if s in free]


def _tex(name: str, latex: Mapping[str, str]) -> str:
    return f"${latex.get(name, name)}$"


def _surgery(system: _System, piece: Piece, value: Any, latex: Mapping[str, str]) -> _Surgery:
    """The corrections the answer ``value`` (a parsed tree) makes to the true model."""
    n = system.n
    zM, zr = sp.zeros(n, n), sp.zeros(n, 1)
    k = piece.kind

    def refuse(symbols, what: str) -> None:
        used = _uses(value, symbols)
        if used:
            names = ", ".join(_tex(u, latex) for u in used)
            raise NoModel(f"{what} cannot depend on {names}, and your answer does")

    is_eq = isinstance(value, sp.Eq)
    is_matrix = isinstance(value, sp.MatrixBase)
    if k == "equation":
        if not is_eq:
            raise NoModel(
                "an equation of motion has an '=' sign; your answer is an expression, so it "
                "does not say how the system moves"
            )
        return _row_surgery(system, piece.index[0], value.lhs - value.rhs, latex)
    if is_eq:
        raise NoModel("this exercise asks for an expression, and your answer is an equation")
    if piece.whole:
        shape = (n, n) if k == "D" else (n, 1)
        if not is_matrix or value.shape != shape:
            want = "matrix" if k == "D" else "vector"
            raise NoModel(f"this exercise asks for a {want} of size {shape[0]}×{shape[1]}")
    elif is_matrix:
        raise NoModel("this exercise asks for one expression, and your answer is a matrix")
    if k == "lhs":
        i = piece.index[0]
        return _row_surgery(system, i, value - system.der.generalized_forces[i], latex)
    if k == "qdd":
        refuse(system.a, "an acceleration written out")
        return _Surgery(zM, zr, qdd={piece.index[0]: value})
    true = system.true_part(piece)
    delta = value - true
    if k == "D":
        refuse((*system.v, *system.a, *system.u), "the inertia matrix D(q)")
        if piece.whole:
            sym = (delta + delta.T) / 2
            asym = None
            for i in range(n):
                for j in range(i + 1, n):
                    if sp.expand(value[i, j] - value[j, i]) != 0:
                        asym = f"$d_{{{i + 1}{j + 1}}} \\ne d_{{{j + 1}{i + 1}}}$"
                        break
                if asym:
                    break
            dM = sp.Matrix(sym)
        else:
            i, j = piece.index
            dM = sp.zeros(n, n)
            dM[i, j] = delta
            dM[j, i] = delta
            asym = None
        dL = (sp.Matrix(system.v).T * dM * sp.Matrix(system.v))[0] / 2
        M, r = _euler_lagrange_of(dL, system)
        return _Surgery(M, r, lagrangian=True, asymmetric=asym)
    if k in ("T", "V", "L"):
        refuse((*system.a, *system.u), {"T": "T", "V": "V", "L": "L"}[k])
        dL = -delta if k == "V" else delta
        M, r = _euler_lagrange_of(dL, system)
        return _Surgery(M, r, lagrangian=True)
    if k == "g":
        refuse((*system.v, *system.a, *system.u), "the gravity vector g(q)")
        dr = sp.Matrix(delta) if piece.whole else _unit(n, piece.index[0]) * delta
        return _Surgery(zM, dr)
    if k == "tau":
        refuse(system.a, "a generalized force")
        dr = -(sp.Matrix(delta) if piece.whole else _unit(n, piece.index[0]) * delta)
        return _Surgery(zM, dr)
    if k == "dL_dq":
        refuse((*system.a, *system.u), "∂L/∂q")
        return _Surgery(zM, -_unit(n, piece.index[0]) * delta)
    v = system.v
    if k in ("christoffel", "christoffel_mls"):
        # Spong's c_ijk multiplies q̇_i q̇_j in equation k, the MLS Γ_ijk multiplies
        # q̇_j q̇_k in equation i; both are symmetric in the pair, which appears twice
        refuse((*system.v, *system.a, *system.u), "a Christoffel symbol")
        i, j, row = (
            (piece.index[0], piece.index[1], piece.index[2])
            if k == "christoffel"
            else (piece.index[1], piece.index[2], piece.index[0])
        )
        twice = 1 if i == j else 2
        return _Surgery(zM, _unit(n, row) * (twice * delta * v[i] * v[j]))
    if k == "C":
        refuse((*system.a, *system.u), "an entry of C(q, q̇)")
        i, j = piece.index
        return _Surgery(zM, _unit(n, i) * (delta * v[j]))
    raise NoModel(f"no motion is defined for a piece of kind {k!r}")


def _unit(n: int, i: int) -> sp.Matrix:
    e = sp.zeros(n, 1)
    e[i, 0] = 1
    return e


def _row_surgery(system: _System, i: int, residual: sp.Expr, latex) -> _Surgery:
    """Equation i replaced by ``residual = 0``, which must be linear in q̈."""
    n = system.n
    row = sp.Matrix(1, n, lambda _, j: sp.diff(residual, system.a[j]))
    for j in range(n):
        if row[0, j].free_symbols & set(system.a):
            raise NoModel(
                f"your equation is not linear in {_tex(system.a[j].name, latex)}, so it does "
                "not give one acceleration for a state: it is not an equation of motion"
            )
    if all(e == 0 for e in row):
        raise NoModel(
            "your equation has no acceleration in it, so it does not say how the system "
            "moves: it is not an equation of motion"
        )
    rest = residual.xreplace({a: 0 for a in system.a})
    return _Surgery(sp.zeros(n, n), sp.zeros(n, 1), rows={i: (row, rest)})


# --- reading the answer -----------------------------------------------------------------------
def _parse(job: MotionJob, system: _System) -> Any:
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
    _check_tree(value, known)
    return value


def _find_piece(job: MotionJob, system: _System, params: np.ndarray) -> Piece:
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


def _matching_acceleration(system: _System, value: sp.Expr, params: np.ndarray) -> int | None:
    """The coordinate whose true q̈ equals ``value`` at a few random states, if one does."""
    try:
        _check_tree(value, set(system.by_name.values()))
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


# --- motion -------------------------------------------------------------------------------------
@dataclass
class _Run:
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    energy: np.ndarray
    stopped: str | None = None
    stopped_at: float | None = None


def _simulate(
    accel, system: _System, q0, v0, u, p, duration: float, steps: int, every: int
) -> _Run:
    """Fixed-step RK4 of ``q̈ = accel(q, q̇, u, p)``; the true energy (minus the true
    inputs' work) at every ``every``-th step. Stops, saying why, on a singular M, a
    non-finite or runaway state."""
    h = duration / steps
    q, v = np.array(q0, float), np.array(v0, float)
    ts, qs, vs, es = [0.0], [q.copy()], [v.copy()], [system.energy(q, v, p)]
    work, power = 0.0, float(system.force(q, u, p) @ v)

    def f(q, v):
        return v, accel(q, v, u, p)

    stopped, at = None, None
    for k in range(1, steps + 1):
        try:
            with np.errstate(all="raise"):
                k1q, k1v = f(q, v)
                k2q, k2v = f(q + h / 2 * k1q, v + h / 2 * k1v)
                k3q, k3v = f(q + h / 2 * k2q, v + h / 2 * k2v)
                k4q, k4v = f(q + h * k3q, v + h * k3v)
                q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
                v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
                if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                    raise FloatingPointError
                if np.max(np.abs(v)) > 1e4 or np.max(np.abs(q)) > 1e6:
                    stopped, at = "runaway", (k - 1) * h
                    break
                p_new = float(system.force(q, u, p) @ v)
                work += h * (power + p_new) / 2
                power = p_new
                if k % every == 0 or k == steps:
                    e = system.energy(q, v, p) - work
        except np.linalg.LinAlgError:
            stopped, at = "singular", (k - 1) * h
            break
        except (FloatingPointError, ArithmeticError, ValueError):
            stopped, at = "runaway", (k - 1) * h
            break
        if k % every == 0 or k == steps:
            ts.append(k * h)
            qs.append(q.copy())
            vs.append(v.copy())
            es.append(e)
    return _Run(np.array(ts), np.array(qs), np.array(vs), np.array(es), stopped, at)


# --- diagnoses ----------------------------------------------------------------------------------
def _fmt(x: float) -> str:
    return f"{x:.3g}"


def _pose(system: _System, q: np.ndarray, latex, only: Sequence[int] | None = None) -> str:
    """``θ = 3.14, x = 0.2`` (angles in (−π, π], so the hanging pose reads as π)."""
    idx = range(system.n) if only is None else only
    shown = [
        math.pi if c.unit == "rad" and abs(x + math.pi) < 1e-9 else x
        for x, c in zip(q, system.spec.coordinates, strict=True)
    ]
    return ", ".join(f"{_tex(system.q[i].name, latex)} = {_fmt(shown[i])}" for i in idx)


def _wrap(dq: np.ndarray, system: _System) -> np.ndarray:
    """Differences of angles taken modulo 2π (a full turn is the same pose)."""
    out = np.array(dq, float)
    for i, c in enumerate(system.spec.coordinates):
        if c.unit == "rad":
            out[..., i] = (out[..., i] + math.pi) % (2 * math.pi) - math.pi
    return out


def _rest_accel(accel, system, u, p):
    return lambda q: accel(q, np.zeros(system.n), u, p)


def _jacobian(fun, q: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    f0 = fun(q)
    J = np.empty((len(f0), len(q)))
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = eps
        J[:, j] = (fun(q + dq) - fun(q - dq)) / (2 * eps)
    return J


def _newton(fun, q: np.ndarray, iterations: int = 30) -> np.ndarray | None:
    """A root of ``fun`` near ``q`` (None if Newton does not settle)."""
    q = np.array(q, float)
    try:
        with np.errstate(all="raise"):
            for _ in range(iterations):
                f = fun(q)
                if np.max(np.abs(f)) < 1e-10:
                    return q
                step = np.linalg.lstsq(_jacobian(fun, q), -f, rcond=None)[0]
                if np.max(np.abs(step)) > 1.0:
                    step *= 1.0 / np.max(np.abs(step))
                q = q + step
            return q if np.max(np.abs(fun(q))) < 1e-8 else None
    except (np.linalg.LinAlgError, FloatingPointError, ArithmeticError, ValueError):
        return None


def _rest_near(fun, qe: np.ndarray, system: _System) -> np.ndarray | None:
    """The root of ``fun`` nearest to ``qe``, by Newton from it and from two poses beside
    it (a root of cos θ is not reached from θ = 0, where its slope vanishes)."""
    found = []
    for offset in (0.0, 0.3, -0.3):
        r = _newton(fun, qe + offset)
        if r is not None:
            found.append(r)
        if offset == 0.0 and r is not None:
            break
    if not found:
        return None
    return min(found, key=lambda r: float(np.max(np.abs(_wrap(r - qe, system)))))


def _equilibria(system: _System, u, p, q0) -> list[np.ndarray]:
    """Rest poses of the true model (q̈ = 0 at q̇ = 0) found by Newton from the start pose
    and the poses with every angle at 0 or π (at most 16 seeds)."""
    fun = _rest_accel(system.accel, system, u, p)
    seeds = [np.array(q0, float), np.zeros(system.n)]
    # every angle at 0 or π: 2^k seeds, so only for small systems (a PUMA's Newton runs
    # would cost more than the motion)
    angles = [i for i, c in enumerate(system.spec.coordinates) if c.unit == "rad"]
    angles = angles if len(angles) <= 3 else []
    for mask in range(1, 2 ** len(angles)):
        s = np.array(q0, float)
        for b, i in enumerate(angles):
            s[i] = math.pi if mask >> b & 1 else 0.0
        seeds.append(s)
    found: list[np.ndarray] = []
    for s in seeds:
        r = _newton(fun, s)
        if r is None:
            continue
        r = _wrap(r, system)
        if all(np.max(np.abs(_wrap(r - f, system))) > 1e-4 for f in found):
            found.append(r)
    # a pose the system rests at (stable) reads better than one it balances on
    return sorted(found, key=lambda r: _stable(system.accel, system, u, p, r) is not True)


def _stable(accel, system, u, p, q) -> bool | None:
    """Whether the rest pose q is stable for ``accel`` (every eigenvalue of ∂q̈/∂q is
    negative: it swings), unstable (one is positive: it falls away), or None (neither)."""
    try:
        with np.errstate(all="raise"):
            lam = np.linalg.eigvals(_jacobian(_rest_accel(accel, system, u, p), q))
    except (np.linalg.LinAlgError, FloatingPointError, ArithmeticError, ValueError):
        return None
    scale = max(1e-9, float(np.max(np.abs(lam))))
    if np.all(lam.real < -1e-6 * scale):
        return True
    if np.any(lam.real > 1e-6 * scale):
        return False
    return None


def _diagnose(
    job: MotionJob,
    system: _System,
    answer: _AnswerModel,
    surgery: _Surgery,
    true: _Run,
    mine: _Run,
    u: np.ndarray,
    p: np.ndarray,
    same: bool,
) -> tuple[list[dict[str, str]], float | None]:
    latex = job.latex_names
    out: list[dict[str, str]] = []

    def say(kind: str, message: str) -> None:
        out.append({"kind": kind, "message": message})

    dq, limits, over = _parting(system, true, mine)
    diverges_at = float(mine.t[over[0]]) if len(over) else None
    if same:
        largest = float(np.max(dq)) if dq.size else 0.0
        say(
            "same",
            f"Your answer makes the same model as the true one: the two move as one (the "
            f"largest difference over {_fmt(job.duration)} s is {largest:.1e}).",
        )
        return out, None

    # the pull at rest: the sign of the restoring (gravity) term
    rest = _rest_accel(system.accel, system, u, p)
    rest_mine = _rest_accel(answer.accel, system, u, p)
    equilibria = _equilibria(system, u, p, job.q0)
    flipped = False
    # the pose nearest the start first: the one whose story the motion tells
    near = sorted(equilibria, key=lambda r: float(np.max(np.abs(_wrap(r - job.q0, system)))))
    for qe in near:
        try:
            if np.max(np.abs(rest_mine(qe))) > 1e-6 * (1 + np.max(np.abs(rest(qe + 0.1)))):
                continue
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            continue
        st_true = _stable(system.accel, system, u, p, qe)
        st_mine = _stable(answer.accel, system, u, p, qe)
        if st_true is None or st_mine is None or st_true == st_mine:
            continue
        pose = _pose(system, qe, latex)
        if st_true:
            say(
                "restoring",
                f"At {pose}, where the true system rests and swings about, yours falls away: "
                "the sign of the restoring (gravity) term is flipped.",
            )
        else:
            say(
                "restoring",
                f"With your answer the system swings about {pose}, the pose the true one "
                "falls away from — it falls up: the sign of the restoring (gravity) term is "
                "flipped.",
            )
        flipped = True
        break
    if not equilibria and not flipped:
        try:
            a_t, a_s = rest(np.array(job.q0, float)), rest_mine(np.array(job.q0, float))
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            a_t = a_s = None
        if a_t is not None and np.linalg.norm(a_t) > 1e-9:
            cos = float(a_t @ a_s) / (np.linalg.norm(a_t) * max(np.linalg.norm(a_s), 1e-300))
            if cos < -0.5:
                j = int(np.argmax(np.abs(a_t)))
                name = _tex(system.a[j].name, latex)
                say(
                    "restoring",
                    f"With your answer the system falls up: at rest your {name} is "
                    f"{_fmt(a_s[j])} where the true one is {_fmt(a_t[j])} — the sign of the "
                    "gravity term is flipped.",
                )
                flipped = True

    # the rest pose: where the student's model is at rest near a true one
    for qe in equilibria:
        if flipped:
            break
        found = _rest_near(rest_mine, qe, system)
        if found is None:
            say(
                "equilibrium",
                f"Your model has no rest pose near {_pose(system, qe, latex)}, where the true "
                "one can rest: its gravity term does not vanish there.",
            )
            break
        shift = _wrap(found - qe, system)
        moved = [i for i in range(system.n) if abs(shift[i]) > 0.05]
        if moved:
            say(
                "equilibrium",
                f"Your model rests at {_pose(system, _wrap(found, system), latex, moved)}, the "
                f"true one at {_pose(system, qe, latex, moved)}: the pose where your gravity "
                "term vanishes has moved.",
            )
            break

    # D symmetric and positive definite along the run
    if surgery.asymmetric:
        say(
            "mass-matrix",
            f"Your D(q) is not symmetric ({surgery.asymmetric}): no kinetic "
            "energy ½ q̇ᵀ D q̇ has such a D.",
        )
    if surgery.lagrangian:
        rng = np.random.default_rng(3)
        poses = list(mine.q) + [
            np.asarray(job.q0) + rng.uniform(-math.pi, math.pi, system.n) for _ in range(20)
        ]
        for q in poses:
            try:
                M = answer.mass(q, np.zeros(system.n), u, p)
                lam = np.linalg.eigvalsh((M + M.T) / 2)
            except (np.linalg.LinAlgError, ArithmeticError, ValueError):
                continue
            if lam[0] <= 1e-9 * max(1.0, abs(lam[-1])):
                where = _pose(system, _wrap(q, system), latex)
                say(
                    "mass-matrix",
                    f"Your D(q) is not positive definite at {where}"
                    f" (an eigenvalue is {_fmt(lam[0])}): no physical system has that — its "
                    "kinetic energy could be negative.",
                )
                break

    # energy: the true model keeps T + V (minus the inputs' work); does the answer's?
    scale = max(abs(true.energy[0]), _max_kinetic(system, true, p), 1e-9)
    true_drift = float(np.max(np.abs(true.energy - true.energy[0]))) / scale
    rel = (mine.energy - mine.energy[0]) / scale
    if true_drift < 1e-4 and len(rel) > 1 and np.max(np.abs(rel)) > ENERGY_TOLERANCE:
        j = int(np.argmax(np.abs(rel)))
        if abs(rel[-1]) < 0.5 * abs(rel[j]):  # it comes back: an exchange, not a drift
            change = f"swings by up to {abs(rel[j]) * 100:.0f} % (at {_fmt(mine.t[j])} s)"
        else:
            verb = "grows" if rel[-1] > 0 else "falls"
            change = f"{verb} by {abs(rel[-1]) * 100:.0f} % in {_fmt(mine.t[-1])} s"
        say(
            "energy",
            f"Your answer does not conserve energy: the total T + V {change}, where the "
            "true model keeps it constant.",
        )

    if mine.stopped:
        why = (
            "its equations became singular (no acceleration follows from them)"
            if mine.stopped == "singular"
            else "its state ran away to infinity"
        )
        say("stopped", f"Your model's motion stops at t = {_fmt(mine.stopped_at or 0.0)} s: {why}.")
    if diverges_at is not None:
        j = int(np.argmax(dq[over[0]] / limits))
        unit = "rad" if system.spec.coordinates[j].unit == "rad" else "of the true motion's range"
        limit = "0.1 rad" if unit == "rad" else "10 % of the true motion's range"
        say(
            "divergence",
            f"Your motion leaves the true one after {_fmt(diverges_at)} s: "
            f"{_tex(system.q[j].name, latex)} differs by more than {limit}.",
        )
    if not out:
        largest = float(np.max(dq)) if dq.size else 0.0
        say(
            "hidden",
            f"Over this run your model moves as the true one (the largest difference is "
            f"{largest:.1e}), yet it is a different model: the terms you changed do not "
            "act on this motion. Try another start state.",
        )
    return out, diverges_at


def _max_kinetic(system: _System, run: _Run, p) -> float:
    return max(system.kinetic(q, v, p) for q, v in zip(run.q, run.v, strict=True))


def _parting(system: _System, true: _Run, mine: _Run):
    """|Δq| along the run, the limits at which the motions part (0.1 rad, or 10 % of the
    true motion's range of a length), and the samples beyond them."""
    k = len(mine.t)
    dq = np.abs(_wrap(mine.q - true.q[:k], system))
    excursion = np.ptp(true.q, axis=0)
    limits = np.array(
        [
            0.1 if c.unit == "rad" else max(0.1 * excursion[i], 1e-2)
            for i, c in enumerate(system.spec.coordinates)
        ]
    )
    return dq, limits, np.nonzero(np.any(dq > limits, axis=1))[0]


def _coincide(system: _System, a: _Run, b: _Run) -> bool:
    """Whether the two motions stay together (never part, never stop)."""
    return len(a.t) == len(b.t) and not len(_parting(system, a, b)[2])


def _parameters_that_tell(
    system: _System, answer: _AnswerModel, surgery: _Surgery, u, p, q0
) -> list[int]:
    """The parameters whose value, changed alone (× 1.37), makes the answer's model
    differ from the true one — the answer coincides only at the lesson's values. Only
    the parameters the surgery touches are tried, and only if changing all of them at
    once tells the models apart."""
    used = set().union(
        *(e.free_symbols for e in (surgery.dM, surgery.dr)),
        *(row.free_symbols | rest.free_symbols for row, rest in surgery.rows.values()),
        *(e.free_symbols for e in surgery.qdd.values()),
    )
    if surgery.rows or surgery.qdd:  # the answer replaces what the true model's params shape
        used |= set(system.p)
    candidates = [i for i, s in enumerate(system.p) if s in used]
    if not candidates:
        return []
    rng = np.random.default_rng(5)
    moved = np.array(p, float)
    for i in candidates:
        moved[i] = moved[i] * rng.uniform(1.2, 1.6) if moved[i] else 0.7
    if _same_model(system, answer, u, moved, q0):
        return []
    out = []
    for i in candidates:
        other = np.array(p, float)
        other[i] = other[i] * 1.37 if other[i] else 0.7
        if not _same_model(system, answer, u, other, q0):
            out.append(i)
    return out


def _same_model(system: _System, answer: _AnswerModel, u, p, q0, *, free: bool = False) -> bool:
    """Whether the two models give the same accelerations at random states (then the
    answer is the true model in another form); ``free``: with the inputs ``u`` only (the
    free motion's model), else with random inputs too."""
    rng = np.random.default_rng(11)
    for k in range(8):
        q = np.asarray(q0, float) + rng.uniform(-1.0, 1.0, system.n)
        v = rng.uniform(-2.0, 2.0, system.n)
        uu = u if free or k % 2 == 0 else rng.uniform(-2.0, 2.0, system.m)
        try:
            a_t, a_s = system.accel(q, v, uu, p), answer.accel(q, v, uu, p)
        except (np.linalg.LinAlgError, ArithmeticError, ValueError):
            return False
        if np.max(np.abs(a_t - a_s)) > SAME_TOLERANCE * (1 + np.max(np.abs(a_t))):
            return False
    return True


_OFFERS: dict[tuple, bool] = {}


def offers_motion(
    exercise: Any, spec: SystemSpec, params: Mapping[str, float] | None = None
) -> bool:
    """Whether the page should offer "See your answer move" for a lesson's exercise: its
    answer is a piece of a model (a reference, or a typed q̈ recognised by value) and its
    lesson does not turn the motion off (``motion: false``). Trusted content only;
    remembered per exercise, system and parameters."""
    if getattr(exercise, "motion", None) is False:
        return False
    key = (spec.id, spec.fingerprint(), exercise.id, exercise.expected_text, repr(params))
    if key not in _OFFERS:
        job = MotionJob.for_exercise(exercise, spec, "", lesson_meta={"params": params or {}})
        try:
            system = _system(spec)
            if system.model.has_pose_map:
                raise NoModel("a free body", "exercise_id")
            _find_piece(job, system, system.model.params_array(dict(job.params)))
            _OFFERS[key] = True
        except NoModel:
            _OFFERS[key] = False
    return _OFFERS[key]


# --- the worker's entry point -----------------------------------------------------------------
def run(job: MotionJob) -> dict[str, Any]:
    """Build the answer's model, simulate it beside the true one, read the difference.

    ``{ok: true, t, expected: {q, energy}, answer: {q, energy}, diagnoses: [{kind,
    message}], diverges_at}`` — ``answer.q`` rows after the answer's motion stopped are
    ``None`` — or ``{ok: false, reason, field}`` when the answer makes no model (one sentence).
    """
    try:
        return _run(job)
    except NoModel as exc:
        return {"ok": False, "reason": str(exc), "field": exc.field}


def _run(job: MotionJob) -> dict[str, Any]:
    if not 0 < job.duration <= MAX_DURATION:
        raise NoModel(f"the duration must be in (0, {MAX_DURATION:g}] s", "duration")
    system = _system(job.spec)
    if system.model.has_pose_map:
        raise NoModel("the motion of a free body's answers is not shown", "exercise_id")
    n = system.n
    if len(job.q0) != n or len(job.qd0) != n:
        raise NoModel(f"the start state needs {n} values for q0 and for qd0", "q0")
    p = system.model.params_array(dict(job.params))
    piece = _find_piece(job, system, p)
    value = _parse(job, system)
    surgery = _surgery(system, piece, value, job.latex_names)
    answer = _AnswerModel(system, surgery)
    q0, v0 = np.array(job.q0, float), np.array(job.qd0, float)
    u = np.zeros(system.m)
    start = _pose(system, q0, job.latex_names)
    try:
        with np.errstate(all="raise"):
            M0 = answer.mass(q0, v0, u, p)
            a0 = answer.accel(q0, v0, u, p)
        finite = bool(np.all(np.isfinite(M0)) and np.all(np.isfinite(a0)))
    except np.linalg.LinAlgError:
        raise NoModel(
            f"your answer gives no acceleration at the start state ({start}): its equations "
            "are singular there (for an inertia matrix: D(q) cannot be inverted)"
        ) from None
    except (FloatingPointError, ArithmeticError, ValueError):
        finite = False
    if not finite:
        raise NoModel(
            f"your answer is not a finite real number at the start state ({start}): a root "
            "or logarithm of a negative number, or a division by zero"
        )
    ops = 8 * (system.model._kernel("dynamics").ops + 50)  # RK4: 4 stages, 2 models
    steps = max(
        math.ceil(job.duration * MIN_STEPS_PER_SECOND),
        min(math.ceil(job.duration * job.steps_per_second), math.ceil(OPERATION_BUDGET / ops)),
        20,
    )
    every = max(1, math.ceil(steps / (MAX_SAMPLES - 1)))

    def both(u, v0):
        true = _simulate(system.accel, system, q0, v0, u, p, job.duration, steps, every)
        mine = _simulate(answer.accel, system, q0, v0, u, p, job.duration, steps, every)
        return true, mine

    def held_input(why: str):
        """Both models pushed by a held input (for a difference no free motion shows);
        the note says ``why``, then the input held."""
        held_u = np.full(system.m, PROBE_INPUT)
        held = ", ".join(
            f"{_tex(s.name, job.latex_names)} = {_fmt(x)}"
            for s, x in zip(system.u, held_u, strict=True)
        )
        notes.append({"kind": "input", "message": f"{why} {held} held."})
        return (held_u, *both(held_u, v0))

    same = _same_model(system, answer, u, p, q0)
    told_by = [] if not same else _parameters_that_tell(system, answer, surgery, u, p, q0)
    notes: list[dict[str, str]] = []
    true, mine = both(u, v0)
    if not same and _coincide(system, true, mine):
        if system.m and _same_model(system, answer, u, p, q0, free=True):
            # only the input terms differ: no free motion shows it, so hold an input
            u, true, mine = held_input(
                "Your answer differs from the true one in how the input acts, which no "
                "free motion shows: both move with"
            )
        else:
            # the terms changed act on velocities this start does not have yet (a
            # centrifugal term from rest, a joint at rest): start every coordinate moving
            moving = v0 + 1.0
            true_m, mine_m = both(u, moving)
            if not _coincide(system, true_m, mine_m):
                true, mine, v0 = true_m, mine_m, moving
                start = ", ".join(
                    f"{_tex(s.name, job.latex_names)} = {_fmt(x)}"
                    for s, x in zip(system.v, v0, strict=True)
                )
                notes.append(
                    {
                        "kind": "velocity",
                        "message": "From the lesson's start your model moves as the true one: "
                        "the terms you changed act on velocities it does not have yet, so "
                        f"both start with {start}.",
                    }
                )
            elif system.m:
                # still alike (an inertia no force accelerates): push with a held input
                u, true, mine = held_input(
                    "Left alone your model moves as the true one: the terms you changed act "
                    "only when something accelerates it, so both move with"
                )
    diagnoses, diverges_at = _diagnose(job, system, answer, surgery, true, mine, u, p, same)
    if same and told_by:
        names = ", ".join(_tex(system.p[i].name, job.latex_names) for i in told_by)
        diagnoses = [
            {
                "kind": "parameters",
                "message": "With this lesson's parameter values your answer moves exactly as "
                "the true one, but it is a different model: for other values of "
                f"{names} the two part.",
            }
        ]
    diagnoses = notes + [d for d in diagnoses if d["kind"] != "hidden" or not notes]
    rows = [[float(x) for x in row] for row in mine.q]
    rows += [None] * (len(true.t) - len(rows))
    energy = [float(e) for e in mine.energy] + [None] * (len(true.t) - len(mine.t))
    return {
        "ok": True,
        "t": [float(t) for t in true.t],
        "coordinates": [c.name for c in system.q],
        "q0": [float(x) for x in q0],
        "qd0": [float(x) for x in v0],
        "input": [float(x) for x in u],
        "expected": {
            "q": [[float(x) for x in row] for row in true.q],
            "energy": [float(e) for e in true.energy],
        },
        "answer": {"q": rows, "energy": energy, "stopped_at": mine.stopped_at},
        "diagnoses": diagnoses,
        "diverges_at": diverges_at,
    }
