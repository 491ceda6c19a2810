"""Linearity in the parameters: ``Y(q, q̇, q̈) θ = τ`` (Spong 7.5, the lecture's Property 2).

Three parametrizations:

* :func:`regressor` — found automatically: expand ``τ = D q̈ + C q̇ + g`` and take every
  distinct product of parameters as one θ_j (for the planar elbow these are exactly the
  lecture's θ₁ … θ₉).
* :func:`regressor_for` — a hand-chosen θ (as a lecture writes it, e.g. the 6-parameter
  form); Y is solved from the monomial regressor, and the result says whether this θ can
  express the equations at all.
* :func:`base_parameters` — the minimal base set: columns of Y that are identical or
  linearly dependent (as functions of the state) are merged, and the relations say which
  of the original parameters cannot be told apart from the motion.

>>> import sympy as sp
>>> from lagrangelab.systems import load_system
>>> from lagrangelab.mechanics.lagrange import derive
>>> der = derive(load_system("cartesian2"), cache=False)
>>> der.regressor.theta
(m1, m2, g*m1, g*m2)
>>> der.base.theta
(m1, m2, g*m1 + g*m2)
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import sympy as sp

from .properties import evaluate_many
from .results import BaseParameters, RegressorResult
from .spec import TIME, RegressorForm, SystemSpec

__all__ = ["BaseParameters", "RegressorResult", "base_parameters", "regressor", "regressor_for"]


def _split(term: sp.Expr, state: set[sp.Symbol], params: set[sp.Symbol]) -> tuple[sp.Expr, sp.Expr]:
    """``coeff * monomial``: the parameter part (without numbers) and the rest."""
    num, rest_factors, par_factors = sp.Integer(1), [], []
    for f in sp.Mul.make_args(term):
        if f.is_number:
            num *= f
        elif f.free_symbols <= params:
            par_factors.append(f)
        else:
            rest_factors.append(f)
    return sp.Mul(*par_factors), num * sp.Mul(*rest_factors)


def _columns(
    spec: SystemSpec, lhs: sp.Matrix, known: tuple[str, ...] = ()
) -> tuple[list[sp.Expr], dict[sp.Expr, list[sp.Expr]]]:
    """Monomials in the parameters and the coefficient of each in every equation."""
    params = {p.symbol for p in spec.parameters if p.name not in known}
    state = set(spec.q) | set(spec.q_dot) | set(spec.q_ddot)
    order: list[sp.Expr] = []
    coeffs: dict[sp.Expr, list[sp.Expr]] = {}
    for row in range(lhs.rows):
        for term in sp.Add.make_args(sp.expand(lhs[row])):
            mono, rest = _split(term, state, params)
            if mono not in coeffs:
                coeffs[mono] = [sp.Integer(0)] * lhs.rows
                order.append(mono)
            coeffs[mono][row] += rest
    return order, coeffs


def regressor(spec: SystemSpec, lhs: sp.Matrix) -> RegressorResult:
    """The monomial regressor of ``lhs = D q̈ + C q̇ + g`` (see module doc)."""
    order, coeffs = _columns(spec, lhs)
    order.sort(key=sp.default_sort_key)
    if sp.Integer(1) in coeffs:
        return RegressorResult(
            "monomials",
            "Y θ = τ",
            (),
            sp.ImmutableMatrix([]),
            False,
            "the equations have a term that contains no parameter",
        )
    Y = sp.Matrix(lhs.rows, len(order), lambda r, c: sp.factor_terms(coeffs[order[c]][r]))
    return RegressorResult(
        "monomials",
        "every product of parameters as one θ_j",
        tuple(order),
        sp.ImmutableMatrix(Y),
    )


def regressor_for(
    spec: SystemSpec, lhs: sp.Matrix, form: RegressorForm, full: RegressorResult
) -> RegressorResult:
    """Solve ``Y_form`` with ``Y_form θ_form = τ`` for a hand-chosen θ.

    Writes each θ_form,j as a combination of the monomials (matrix A, p×M), then looks
    for ``Y_form A = Y_full`` — it exists iff every monomial's column is covered.
    """
    order, coeffs = _columns(spec, lhs, form.known)
    params = {p.symbol for p in spec.parameters if p.name not in form.known}
    state: set[sp.Symbol] = set()
    A = sp.zeros(len(form.theta), len(order))
    index = {m: i for i, m in enumerate(order)}
    extra: list[sp.Expr] = []
    for j, th in enumerate(form.theta):
        for term in sp.Add.make_args(sp.expand(th)):
            mono, num = _split(term, state, params)
            if mono not in index:
                extra.append(mono)
                continue
            A[j, index[mono]] += num
    Yfull = sp.Matrix(lhs.rows, len(order), lambda r, c: coeffs[order[c]][r])
    # Y_form A = Y_full has a solution iff Y_full A⁺ A = Y_full (A is a small rational
    # matrix, so the pseudo-inverse is exact); Y_full A⁺ is then one solution.
    Y = (Yfull * A.pinv()).applyfunc(sp.expand)
    resid = (Y * A - Yfull).applyfunc(sp.expand)
    if any(e != 0 for e in resid):
        missing = [str(m) for m in order if all(A[j, index[m]] == 0 for j in range(A.rows))]
        msg = "this θ cannot express the equations of motion"
        if missing:
            msg += f": no θ_j contains {', '.join(missing)}"
        return RegressorResult(
            form.name, form.title, form.theta, sp.ImmutableMatrix([]), False, msg, form.source
        )
    msg = f"θ_j with no monomial of τ: {', '.join(map(str, extra))}" if extra else ""
    return RegressorResult(
        form.name, form.title, form.theta, sp.ImmutableMatrix(Y), True, msg, form.source
    )


def _rational(x: float) -> sp.Rational:
    frac = Fraction(round(float(x), 9)).limit_denominator(10**6)
    return sp.Rational(frac.numerator, frac.denominator)


def base_parameters(
    spec: SystemSpec, full: RegressorResult, *, samples: int = 40, seed: int = 0
) -> BaseParameters | None:
    """The minimal base parameter set of a regressor (see :class:`BaseParameters`).

    Columns are taken in order and kept when they raise the rank of Y stacked at random
    states; every dropped column is then an exact rational combination of kept ones,
    verified symbolically.
    """
    if not full.ok or not full.theta:
        return None
    state = (*spec.q, *spec.q_dot, *spec.q_ddot)
    rng = np.random.default_rng(seed)
    values = {s: rng.uniform(-2, 2, samples) for s in state}
    values |= {p.symbol: np.full(samples, p.default) for p in spec.parameters}
    if spec.time_dependent:
        values[TIME] = rng.uniform(0, 10, samples)
    rows, cols = full.Y.shape
    vals = evaluate_many(list(full.Y), values).reshape(rows, cols, samples)
    W = vals.transpose(2, 0, 1).reshape(samples * rows, cols)  # Y stacked at the samples
    p = W.shape[1]
    scale = np.linalg.norm(W, axis=0)
    scale[scale == 0] = 1.0
    Wn = W / scale
    kept: list[int] = []
    for j in range(p):
        trial = Wn[:, [*kept, j]]
        if np.linalg.matrix_rank(trial, tol=1e-9 * np.sqrt(W.shape[0])) > len(kept):
            kept.append(j)
    Kn, *_ = np.linalg.lstsq(W[:, kept], W, rcond=None)
    # the relations are small rationals (sums of columns); the exact check below decides
    K = sp.Matrix(len(kept), p, lambda a, b: _rational(Kn[a, b]))
    Yb = full.Y[:, kept]
    # exact check, column by column; a kept column is its own combination
    for b in range(p):
        if b in kept:
            continue
        combo = sum((K[a, b] * Yb[:, a] for a in range(len(kept))), sp.zeros(Yb.rows, 1))
        if any(sp.expand(e) != 0 for e in combo - full.Y[:, b]):
            return None
    theta = tuple(
        sp.expand(sum(K[a, b] * full.theta[b] for b in range(p))) for a in range(len(kept))
    )
    relations = []
    for b in range(p):
        if b in kept:
            continue
        combo = [(K[a, b], full.theta[kept[a]]) for a in range(len(kept)) if K[a, b] != 0]
        if len(combo) == 1 and combo[0][0] == 1:
            relations.append(
                f"{full.theta[b]} has the same column of Y as {combo[0][1]}: "
                "only their sum is identifiable"
            )
        else:
            rhs = " + ".join(f"({k})·Y[{t}]" for k, t in combo) or "0"
            relations.append(
                f"the column of {full.theta[b]} is {rhs}: it is not identifiable on its own"
            )
    return BaseParameters(
        theta, sp.ImmutableMatrix(Yb), tuple(kept), sp.ImmutableMatrix(K), tuple(relations)
    )
