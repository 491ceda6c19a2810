"""Property checks of a derivation (Spong 6.3, Theorem 6.3.1).

Each check says how it was established: ``symbolic`` (the difference tidies to zero) for
systems whose expressions are small, ``numeric`` otherwise: evaluation in float64 at random
states and random parameters inside their ranges, compared with a tolerance relative to
the size of the terms that should cancel. Positive definiteness of D(q) is a statement for
*every* q, so it is always sampled: Cholesky at random configurations with the default
parameters.

The numeric evaluator walks the expression DAG once for all sample points together
(numpy arrays at every node, each shared subexpression evaluated once), so there is no
compile step: checking the PUMA 560's 6×6 D, its 126 Christoffel symbols and C takes a
fraction of a second, where ``xreplace(...).evalf(30)`` takes tens of seconds.

>>> import sympy as sp
>>> x, y = sp.symbols("x y")
>>> evaluate_many([sp.sin(x)**2 + sp.cos(x)**2, x * y], {x: [0.3, 1.2], y: [2.0, 3.0]})
array([[1. , 1. ],
       [0.6, 3.6]])
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Mapping

import numpy as np
import sympy as sp

from .results import Check
from .simplify import tidy
from .spec import TIME, SystemSpec

__all__ = ["evaluate_many", "run_checks"]

N_POINTS = 4
N_PD = 24
RTOL = 1e-9
"""Residuals count as zero below ``RTOL ×`` the largest term that should cancel (float64)."""

_UNARY = {
    sp.sin: np.sin,
    sp.cos: np.cos,
    sp.tan: np.tan,
    sp.exp: np.exp,
    sp.log: np.log,
    sp.sinh: np.sinh,
    sp.cosh: np.cosh,
    sp.tanh: np.tanh,
    sp.asin: np.arcsin,
    sp.acos: np.arccos,
    sp.atan: np.arctan,
    sp.Abs: np.abs,
    sp.sign: np.sign,
}


def evaluate_many(
    exprs: Iterable[sp.Expr], values: Mapping[sp.Symbol, Iterable[float]]
) -> np.ndarray:
    """Values of ``exprs`` at N points: ``values[s]`` holds the N values of symbol s.

    Returns an array of shape (len(exprs), N). Shared subexpressions (the same sympy
    object, as in D, ∂D/∂q and the Christoffel symbols built from them) are evaluated once.
    """
    vals = {s: np.asarray(list(v), dtype=float) for s, v in values.items()}
    n = len(next(iter(vals.values()))) if vals else 1
    memo: dict[int, np.ndarray | float] = {}
    keep: list[sp.Basic] = []  # ids are only unique while the objects live

    def ev(e: sp.Basic) -> np.ndarray | float:
        key = id(e)
        hit = memo.get(key)
        if hit is not None:
            return hit
        out: np.ndarray | float  # a constant stays a float: it broadcasts
        if e.is_Symbol:
            if e not in vals:
                raise ValueError(f"no value for the symbol {e}")
            out = vals[e]
        elif e.is_Number or e.is_NumberSymbol:
            out = float(e)
        elif e.is_Add:
            out = ev(e.args[0])
            for a in e.args[1:]:
                out = out + ev(a)
        elif e.is_Mul:
            out = ev(e.args[0])
            for a in e.args[1:]:
                out = out * ev(a)
        elif e.is_Pow:
            base, ex = ev(e.args[0]), e.args[1]
            if ex.is_Integer:
                k = int(ex)
                out = base**k if k >= 0 else 1.0 / base ** (-k)
            else:
                out = np.power(base, ev(ex))
        elif e.func in _UNARY:
            out = _UNARY[e.func](ev(e.args[0]))
        elif e.func == sp.atan2:
            out = np.arctan2(ev(e.args[0]), ev(e.args[1]))
        else:  # anything rarer: let sympy build the function of this one node
            syms = sorted(e.free_symbols, key=str)
            f = sp.lambdify(syms, e, "numpy")
            out = np.asarray(f(*(vals[s] for s in syms)), dtype=float)
        memo[key] = out
        keep.append(e)
        return out

    rows = [np.broadcast_to(np.asarray(ev(sp.sympify(e)), dtype=float), (n,)) for e in exprs]
    return np.array(rows).reshape(len(rows), n)


def random_point(
    spec: SystemSpec, rng: random.Random, *, with_params: bool = True
) -> dict[sp.Symbol, sp.Float]:
    """A random state (q, q̇, q̈, u), a random time t where the spec names it, and,
    optionally, random parameters inside their ranges."""
    pt: dict[sp.Symbol, sp.Float] = {}
    for s in (*spec.q, *spec.q_dot, *spec.q_ddot, *spec.u):
        pt[s] = sp.Float(rng.uniform(-1.5, 1.5), 30)
    if spec.time_dependent:  # a driven system's equations are checked at random times too
        pt[TIME] = sp.Float(rng.uniform(0.0, 10.0), 30)
    for p in spec.parameters:
        if with_params:
            lo, hi = p.min, p.max
            if p.positive:
                lo = max(lo, 1e-3 * max(hi, 1e-3))
            pt[p.symbol] = sp.Float(rng.uniform(lo, hi) if hi > lo else p.default, 30)
        else:
            pt[p.symbol] = sp.Float(p.default, 30)
    return pt


def _sample(spec: SystemSpec, rng: random.Random, k: int) -> dict[sp.Symbol, np.ndarray]:
    pts = [random_point(spec, rng) for _ in range(k)]
    return {s: np.array([float(p[s]) for p in pts]) for s in pts[0]}


def _zero(
    M: sp.Matrix,
    small: bool,
    spec: SystemSpec,
    rng: random.Random,
    parts: Iterable[sp.MatrixBase] = (),
) -> tuple[bool, str]:
    """Whether every entry of ``M`` vanishes: symbolically when small, else numerically.

    ``parts`` are matrices whose difference M is; their entries set the scale of "zero".
    """
    if small:
        # plain expansion first: the identities checked here are algebraic in D's entries
        bad = [e for e in M if sp.expand(e) != 0 and tidy(e) != 0]
        if not bad:
            return True, "symbolic"
    values = _sample(spec, rng, N_POINTS)
    entries = list(M)
    # the size of the largest term of each part sets the scale ("zero" relative to what)
    terms = [[sp.Add.make_args(P[k]) for P in parts] for k in range(len(entries))]
    flat = [t for per_entry in terms for ts in per_entry for t in ts]
    out = np.abs(evaluate_many(entries + flat, values))
    res, rest = out[: len(entries)], out[len(entries) :]
    scale = np.ones_like(res)
    pos = 0
    for k, per_entry in enumerate(terms):
        for ts in per_entry:
            if ts:
                scale[k] = np.maximum(scale[k], rest[pos : pos + len(ts)].max(axis=0))
            pos += len(ts)
    worst = float((res / scale).max()) if res.size else 0.0
    ok = math.isfinite(worst) and worst < RTOL
    return ok, (
        f"numeric (float64), max |residual| / scale = {worst:.1e} at {N_POINTS} random states"
    )


def _positive_definite(D: sp.Matrix, spec: SystemSpec, rng: random.Random) -> tuple[bool, str]:
    pts = []
    for _ in range(N_PD):
        pt = random_point(spec, rng, with_params=False)
        for s in spec.q:
            pt[s] = rng.uniform(-3.2, 3.2)
        pts.append(pt)
    values = {s: np.array([float(p[s]) for p in pts]) for s in pts[0]}
    n = D.rows
    Dn = evaluate_many(list(D), values).T.reshape(N_PD, n, n)
    for k in range(N_PD):
        qk = [round(float(values[s][k]), 4) for s in spec.q]
        try:
            np.linalg.cholesky(Dn[k])
        except np.linalg.LinAlgError:
            return False, f"not positive definite at q = {qk}"
        if not np.allclose(Dn[k], Dn[k].T):
            return False, f"not symmetric at q = {qk}"
    return True, f"Cholesky at {N_PD} random configurations, default parameters"


def run_checks(
    spec: SystemSpec,
    D: sp.Matrix,
    C: sp.Matrix,
    g: sp.Matrix,
    dD: sp.Matrix,
    el_lhs: sp.Matrix,
    small: bool,
) -> dict[str, Check]:
    """Euler–Lagrange residual, D symmetric positive definite, Ḋ − 2C skew."""
    rng = random.Random(hash(spec.id) & 0xFFFF)
    n = spec.n
    qd = spec.q_dot
    qdd = sp.Matrix(spec.q_ddot)
    checks: dict[str, Check] = {}
    lhs = D * qdd + C * sp.Matrix(qd) + g
    residual = el_lhs - lhs
    ok, how = _zero(residual, small, spec, rng, parts=(el_lhs, lhs))
    checks["euler_lagrange_residual"] = Check(
        "Euler–Lagrange residual d/dt ∂L/∂q̇ − ∂L/∂q − (D q̈ + C q̇ + g) = 0", ok, how
    )
    sym = all(
        D[i, j] is D[j, i] or sp.expand(D[i, j] - D[j, i]) == 0
        for i in range(n)
        for j in range(i + 1, n)
    )
    checks["mass_matrix_symmetric"] = Check("D(q) symmetric", sym, "symbolic")
    ok, how = _positive_definite(D, spec, rng)
    checks["mass_matrix_positive_definite"] = Check("D(q) positive definite", ok, how)
    Ddot = sp.zeros(n, n)
    for i in range(n):
        Ddot += dD[i] * qd[i]
    N = Ddot - 2 * C
    ok, how = _zero(N + N.T, small, spec, rng, parts=(Ddot, 2 * C))
    checks["skew_symmetry"] = Check("Ḋ − 2C skew-symmetric (Theorem 6.3.1)", ok, how)
    return checks
