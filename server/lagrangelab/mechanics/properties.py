"""Property checks of a derivation (Spong 6.3, Theorem 6.3.1).

Each check says how it was established: ``symbolic`` (the difference expands to zero) for
systems whose expressions are small, ``numeric`` (evaluation at random states, 30 digits)
otherwise. Positive definiteness of D(q) is a statement for *every* q, so it is always
sampled: Cholesky at random configurations with the default parameters.
"""

from __future__ import annotations

import random

import sympy as sp

from .simplify import tidy
from .spec import SystemSpec

__all__ = ["evaluate", "run_checks"]

N_POINTS = 4
N_PD = 24


def evaluate(M: sp.Matrix, point: dict) -> sp.Matrix:
    """Evaluate a matrix at a numeric point (a dict Symbol → Float)."""
    return M.xreplace(point).evalf(30)


def _zero(M: sp.Matrix, small: bool, spec: SystemSpec, rng: random.Random) -> tuple[bool, str]:
    from .lagrange import random_point

    if small:
        bad = [e for e in M if tidy(e) != 0]
        if not bad:
            return True, "symbolic"
    worst = 0.0
    for _ in range(N_POINTS):
        val = evaluate(M, random_point(spec, rng))
        worst = max([worst, *(abs(float(v)) for v in val)])
    return worst < 1e-12, f"numeric, max |residual| = {worst:.1e} at {N_POINTS} random states"


def _positive_definite(D: sp.Matrix, spec: SystemSpec, rng: random.Random) -> tuple[bool, str]:
    from .lagrange import random_point

    for _ in range(N_PD):
        pt = random_point(spec, rng, with_params=False)
        for s in spec.q:
            pt[s] = sp.Float(rng.uniform(-3.2, 3.2), 30)
        Dn = evaluate(D, pt)
        try:
            Dn.cholesky(hermitian=False)
        except ValueError:
            return False, f"not positive definite at q = {[float(pt[s]) for s in spec.q]}"
        if any(Dn[i, i] <= 0 for i in range(D.rows)) or Dn.det() <= 0:
            return False, f"not positive definite at q = {[float(pt[s]) for s in spec.q]}"
    return True, f"Cholesky at {N_PD} random configurations, default parameters"


def run_checks(spec: SystemSpec, D, C, g, dD, el_lhs, small: bool) -> dict:
    """Euler–Lagrange residual, D symmetric positive definite, Ḋ − 2C skew."""
    from .lagrange import Check

    rng = random.Random(hash(spec.id) & 0xFFFF)
    n = spec.n
    qd = spec.q_dot
    qdd = sp.Matrix(spec.q_ddot)
    checks = {}
    residual = el_lhs - (D * qdd + C * sp.Matrix(qd) + g)
    ok, how = _zero(residual, small, spec, rng)
    checks["euler_lagrange_residual"] = Check(
        "Euler–Lagrange residual d/dt ∂L/∂q̇ − ∂L/∂q − (D q̈ + C q̇ + g) = 0", ok, how
    )
    sym = all(sp.expand(D[i, j] - D[j, i]) == 0 for i in range(n) for j in range(i + 1, n))
    checks["mass_matrix_symmetric"] = Check("D(q) symmetric", sym, "symbolic")
    ok, how = _positive_definite(D, spec, rng)
    checks["mass_matrix_positive_definite"] = Check("D(q) positive definite", ok, how)
    Ddot = sp.zeros(n, n)
    for i in range(n):
        Ddot += dD[i] * qd[i]
    N = Ddot - 2 * C
    ok, how = _zero(N + N.T, small, spec, rng)
    checks["skew_symmetry"] = Check("Ḋ − 2C skew-symmetric (Theorem 6.3.1)", ok, how)
    return checks
