"""The derivation as a lesson shows it: one step per stage, LaTeX in the system's symbols.

Order (the lecture's): coordinates → T → V → L → ∂L/∂q̇ → d/dt → ∂L/∂q → equations →
matrix form → Christoffel symbols → C → g → skew-symmetry → regressor. Terms in q̇_i² are
*centrifugal* and in q̇_i q̇_j (i ≠ j) *Coriolis* (Spong, after 6.3.11).

Large expressions (the PUMA 560) are not printed in full: ``latex_of`` shows a named entry
with its size instead, so a page never receives megabytes of LaTeX.
"""

from __future__ import annotations

import sympy as sp

from .results import Step

__all__ = ["build_steps", "latex_of", "velocity_terms"]

LATEX_OPS = 600


def count_ops_fast(expr) -> int:
    """The operation count of the expression tree, like ``sympy.count_ops`` (±1 per node).

    Memoized on the DAG: a shared subexpression is counted as often as it occurs but walked
    once, so the size of a PUMA 560 entry (10⁵ operations) costs milliseconds, not seconds.
    """
    memo: dict[int, int] = {}

    def ops(e) -> int:
        hit = memo.get(id(e))
        if hit is not None:
            return hit
        args = e.args
        if not args:
            n = 0 if (e.is_Atom and not e.is_Rational) or e.is_Integer else 1
        elif e.is_Add or e.is_Mul:
            n = len(args) - 1 + sum(ops(a) for a in args)
        else:
            n = 1 + sum(ops(a) for a in args)
        memo[id(e)] = n
        return n

    return ops(sp.sympify(expr))


def is_small(expr, limit: int = LATEX_OPS) -> bool:
    """Whether an expression is small enough to print in full."""
    return count_ops_fast(expr) <= limit


def latex_of(expr, names: dict, *, label: str = "") -> str:
    """LaTeX of an expression or matrix in the system's own symbols; summaries when huge."""
    if isinstance(expr, sp.MatrixBase):
        if 0 in expr.shape:
            return r"\text{(none)}"
        if all(is_small(e, LATEX_OPS) for e in expr):
            return sp.latex(expr, symbol_names=names, mat_delim="(")
        rows = []
        for r in range(expr.rows):
            cells = []
            for c in range(expr.cols):
                e = expr[r, c]
                if is_small(e, LATEX_OPS):
                    cells.append(sp.latex(e, symbol_names=names))
                else:
                    ops = count_ops_fast(e)
                    index = f"{r + 1}" if expr.cols == 1 else f"{r + 1}{c + 1}"
                    cells.append(rf"{label}_{{{index}}}\,[{ops}\ \text{{ops}}]")
            rows.append(" & ".join(cells))
        return r"\begin{pmatrix}" + r" \\ ".join(rows) + r"\end{pmatrix}"
    if is_small(expr, LATEX_OPS):
        return sp.latex(expr, symbol_names=names)
    return rf"{label or 'f'}\,[{count_ops_fast(expr)}\ \text{{operations}}]"


def velocity_terms(expr: sp.Expr, q_dot) -> dict[str, list[sp.Expr]]:
    """Split a quadratic-in-q̇ expression into centrifugal (q̇_i²) and Coriolis (q̇_i q̇_j)."""
    out: dict[str, list[sp.Expr]] = {"centrifugal": [], "coriolis": [], "other": []}
    for term in sp.Add.make_args(sp.expand(expr)):
        powers = [term.as_powers_dict().get(v, 0) for v in q_dot]
        if sorted(powers)[-1:] == [2] and sum(powers) == 2:
            out["centrifugal"].append(term)
        elif sum(powers) == 2:
            out["coriolis"].append(term)
        elif term != 0:
            out["other"].append(term)
    return out


def _vec(entries, names, label):
    return latex_of(sp.Matrix(entries), names, label=label)


def build_steps(der) -> list:
    """The list of :class:`~.results.Step` for a derivation."""
    spec = der.spec
    names = spec.latex_names()
    q, qd, n = spec.q, spec.q_dot, spec.n
    qlat = [names[s] for s in q]
    qdlat = [names[s] for s in qd]
    steps: list[Step] = []

    def add(id_, title, latex, text):
        steps.append(Step(id_, title, latex, text))

    coords = ", ".join(f"{c.latex}\\ [\\mathrm{{{c.unit or '-'}}}]" for c in spec.coordinates)
    add(
        "coordinates",
        "Generalized coordinates",
        rf"q = ({', '.join(qlat)})^T,\quad {coords}",
        f"Choose {n} generalized coordinate{'s' if n > 1 else ''}, one per degree of freedom; "
        "velocities and accelerations are written with dots.",
    )
    add(
        "kinetic_energy",
        "Kinetic energy",
        "T = " + latex_of(der.kinetic_energy, names, label="T"),
        "Add up ½ m v·v (and ½ ωᵀ I ω for rigid bodies) over the bodies; T is quadratic "
        "in the velocities.",
    )
    add(
        "potential_energy",
        "Potential energy",
        "V = " + latex_of(der.potential_energy, names, label="V"),
        "Gravity contributes m g h for every mass, h its height; V depends on q only.",
    )
    add(
        "lagrangian",
        "Lagrangian",
        "L = T - V = " + latex_of(der.lagrangian, names, label="L"),
        "The Lagrangian is the kinetic minus the potential energy (Spong 6.3.2).",
    )
    rows = [
        rf"\frac{{\partial L}}{{\partial {v}}} &= " + latex_of(e, names, label=r"p")
        for v, e in zip(qdlat, der.dL_dqdot, strict=True)
    ]
    add(
        "dL_dqdot",
        "Partial derivatives with respect to the velocities",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "Differentiate L with respect to each velocity (the generalized momenta, 6.3.3).",
    )
    rows = [
        rf"\frac{{d}}{{dt}}\frac{{\partial L}}{{\partial {v}}} &= "
        + latex_of(e, names, label=r"\dot p")
        for v, e in zip(qdlat, der.ddt_dL_dqdot, strict=True)
    ]
    add(
        "ddt",
        "Time derivatives",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "Take d/dt by the chain rule: each q becomes q̇ and each q̇ becomes q̈ (6.3.4).",
    )
    rows = [
        rf"\frac{{\partial L}}{{\partial {v}}} &= " + latex_of(e, names, label="f")
        for v, e in zip(qlat, der.dL_dq, strict=True)
    ]
    add(
        "dL_dq",
        "Partial derivatives with respect to the coordinates",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        "Differentiate L with respect to each coordinate (6.3.5).",
    )
    tau = der.generalized_forces
    rows = []
    eqs = der.equations
    for k in range(n):
        lhs = latex_of(eqs[k], names, label="E")
        rows.append(lhs + " &= " + latex_of(tau[k], names, label=r"\tau"))
    forces = "τ = ∂P/∂q̇, found from the input power P = τᵀ q̇"
    if spec.power is not None:
        forces += f" (P = {latex_free(spec.power)})"
    add(
        "equations",
        "Euler–Lagrange equations",
        r"\begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
        f"Set d/dt ∂L/∂q̇ − ∂L/∂q equal to the generalized forces {forces}.",
    )
    add(
        "matrix_form",
        "Matrix form",
        r"D(q)\ddot q + C(q,\dot q)\dot q + g(q) = B(q)u,\quad D(q) = "
        + latex_of(der.mass_matrix, names, label="d"),
        "Collect the q̈ terms into the inertia matrix D(q), the Hessian of T in q̇ (6.3.12); "
        "it is symmetric and positive definite.",
    )
    nz = []
    for i in range(n):
        for j in range(i, n):
            for k in range(n):
                e = der.christoffel[i][j][k]
                if e != 0:
                    pair = f"c_{{{i + 1}{j + 1}{k + 1}}}"
                    if i != j:
                        pair += f" = c_{{{j + 1}{i + 1}{k + 1}}}"
                    nz.append(pair + " &= " + latex_of(e, names, label="c"))
    nz_text = (
        (r"\begin{aligned}" + r" \\ ".join(nz[:60]) + r"\end{aligned}")
        if nz
        else (r"c_{ijk} = 0 \text{ for all } i, j, k")
    )
    if len(nz) > 60:
        nz_text += rf"\quad \text{{(and {len(nz) - 60} more)}}"
    add(
        "christoffel",
        "Christoffel symbols",
        r"c_{ijk} = \tfrac12\left(\frac{\partial d_{kj}}{\partial q_i} + \frac{\partial d_{ki}}"
        r"{\partial q_j} - \frac{\partial d_{ij}}{\partial q_k}\right):\quad " + nz_text,
        "Christoffel symbols of the first kind (Spong 6.3.9), symmetric in i and j; in the "
        "Murray–Li–Sastry indexing Γ_kji = c_ijk. Only the non-zero ones are listed.",
    )
    # centrifugal / Coriolis labelling of C q̇
    Cqd = der.coriolis_matrix * sp.Matrix(qd)
    labels = []
    for k in range(n):
        if not is_small(Cqd[k], LATEX_OPS):
            labels.append(rf"(C\dot q)_{{{k + 1}}} &: [{count_ops_fast(Cqd[k])}\ \text{{ops}}]")
            continue
        parts = velocity_terms(Cqd[k], qd)
        cf = sp.Add(*parts["centrifugal"])
        co = sp.Add(*parts["coriolis"])
        labels.append(
            rf"(C\dot q)_{{{k + 1}}} &= \underbrace{{{sp.latex(cf, symbol_names=names)}}}"
            rf"_{{\text{{centrifugal}}}} + \underbrace{{{sp.latex(co, symbol_names=names)}}}"
            r"_{\text{Coriolis}}"
        )
    add(
        "coriolis",
        "Coriolis matrix",
        r"C_{kj} = \sum_i c_{ijk}\dot q_i,\quad C = "
        + latex_of(der.coriolis_matrix, names, label="C")
        + r",\quad \begin{aligned}"
        + r" \\ ".join(labels)
        + r"\end{aligned}",
        "Build C from the Christoffel symbols (6.3.13). Terms in q̇_i² are centrifugal, terms "
        "in q̇_i q̇_j with i ≠ j are Coriolis.",
    )
    add(
        "gravity",
        "Gravity vector",
        r"g(q) = \frac{\partial V}{\partial q} = " + latex_of(der.gravity, names, label="g"),
        "The potential energy gives g_k = ∂V/∂q_k (6.3.10), φ_k in Spong.",
    )
    chk = der.checks["skew_symmetry"]
    add(
        "skew_symmetry",
        "Skew-symmetry of Ḋ − 2C",
        r"N = \dot D - 2C,\quad N^T = -N \quad"
        + (r"\checkmark" if chk.ok else r"\times")
        + rf"\ \text{{({chk.method})}}",
        "Theorem 6.3.1: with C built from Christoffel symbols, Ḋ − 2C is skew-symmetric, "
        "so xᵀ(Ḋ − 2C)x = 0 for every x.",
    )
    reg = der.regressor
    if reg is not None and reg.ok:
        theta = ",\\ ".join(sp.latex(t, symbol_names=names) for t in reg.theta)
        text = (
            f"τ is linear in {len(reg.theta)} products of parameters θ_j, Y(q, q̇, q̈) "
            "holds the rest."
        )
        lat = (
            r"Y(q,\dot q,\ddot q)\,\theta = \tau,\quad \theta = ("
            + theta
            + r")^T,\quad Y = "
            + latex_of(reg.Y, names, label="y")
        )
        if der.base is not None:
            btheta = ",\\ ".join(sp.latex(t, symbol_names=names) for t in der.base.theta)
            lat += r",\quad \theta_{\text{base}} = (" + btheta + r")^T"
            text += (
                f" A minimal base set has {len(der.base.theta)} parameters"
                + (": " + "; ".join(der.base.relations) if der.base.relations else "")
                + "."
            )
        add("regressor", "Linearity in the parameters", lat, text)
    else:
        add(
            "regressor",
            "Linearity in the parameters",
            r"Y(q,\dot q,\ddot q)\,\theta = \tau",
            "The symbolic regressor of this system is not expanded here (too large); see "
            "the numeric regressor of the numeric stage.",
        )
    return steps


def latex_free(expr) -> str:
    """A short plain-text rendering (for the step sentences)."""
    return str(expr) if is_small(expr, 60) else "…"


def beyond_natural_steps(der) -> list:
    """The steps of the terms beyond ``D q̈ + C q̇ + g = τ``, shown after the matrix form:
    a kinetic energy with parts linear in or free of q̇ (a moving frame) and Rayleigh's
    dissipation. Empty for a system in the natural form."""
    spec = der.spec
    names = spec.latex_names()
    steps: list[Step] = []
    if der.kinetic_parts is not None:
        T2, T1, T0 = der.kinetic_parts
        steps.append(
            Step(
                "kinetic_parts",
                "Kinetic energy by degree in the velocities",
                r"T = T_2 + T_1 + T_0,\quad T_2 = "
                + latex_of(T2, names, label="T_2")
                + r",\quad T_1 = "
                + latex_of(T1, names, label="T_1")
                + r",\quad T_0 = "
                + latex_of(T0, names, label="T_0"),
                "Here T is not a quadratic form in q̇ (the coordinates are measured in a moving "
                "frame): T₂ is quadratic, T₁ linear and T₀ free of the velocities. D(q) is the "
                "Hessian of T₂ alone; T₁ gives a gyroscopic force and T₀ acts as a potential −T₀.",
            )
        )
        steps.append(
            Step(
                "gyroscopic",
                "Gyroscopic and rate-free terms",
                r"D\ddot q + C\dot q + G\dot q + \frac{\partial (V - T_0)}{\partial q} = \tau,"
                r"\quad G = \frac{\partial a}{\partial q} - \frac{\partial a}{\partial q}^T = "
                + latex_of(der.gyroscopic, names, label="G")
                + r",\quad -\frac{\partial T_0}{\partial q} = "
                + latex_of(der.rate_free_force, names, label="f"),
                "With T₁ = aᵀq̇, d/dt ∂T₁/∂q̇ − ∂T₁/∂q = G q̇ with G skew-symmetric: a gyroscopic "
                "force that does no work. T₀ enters like a potential, V − T₀ (the centrifugal "
                "potential of a rotating frame). The frame's motion can do work, so the energy "
                "T + V is not conserved; the Jacobi integral h = T₂ − T₀ + V is, without inputs "
                "and dissipation, and it is the energy the ledger tracks.",
            )
        )
    if der.damping is not None:
        rows = [
            rf"\frac{{\partial R}}{{\partial {names[v]}}} &= " + latex_of(e, names, label="r")
            for v, e in zip(spec.q_dot, der.damping, strict=True)
        ]
        steps.append(
            Step(
                "dissipation",
                "Rayleigh dissipation",
                r"R = "
                + latex_of(der.dissipation, names, label="R")
                + r",\quad D\ddot q + C\dot q + g + \frac{\partial R}{\partial \dot q} = \tau,"
                r"\quad \begin{aligned}" + r" \\ ".join(rows) + r"\end{aligned}",
                "Friction that grows with the velocity is given by Rayleigh's dissipation "
                "function R(q, q̇): its generalized force −∂R/∂q̇ moves to the left-hand side "
                "as +∂R/∂q̇. It takes the power q̇ᵀ ∂R/∂q̇ (2R for a quadratic R) out of the "
                "mechanical energy, which the energy ledger counts.",
            )
        )
    return steps
