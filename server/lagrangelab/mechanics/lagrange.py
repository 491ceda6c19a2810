"""The Lagrangian derivation: from T and V to D(q) q̈ + C(q, q̇) q̇ + g(q) = B(q) u.

``derive(spec)`` follows the lecture's order and records every step:

1. ``L = T − V`` (Spong 6.3.2)
2. ``∂L/∂q̇_k`` (6.3.3), ``d/dt ∂L/∂q̇_k`` by the chain rule on symbols (6.3.4),
   ``∂L/∂q_k`` (6.3.5) and the Euler–Lagrange equations ``d/dt ∂L/∂q̇ − ∂L/∂q = τ`` (2.11)
3. ``D(q)``, the Hessian of T in q̇ (6.3.1)
4. Christoffel symbols ``c_ijk = ½(∂d_kj/∂q_i + ∂d_ki/∂q_j − ∂d_ij/∂q_k)`` (6.3.9) and
   the Murray–Li–Sastry ``Γ_ijk = ½(∂M_ij/∂θ_k + ∂M_ik/∂θ_j − ∂M_jk/∂θ_i)`` (so Γ_kji = c_ijk)
5. ``C_kj = Σ_i c_ijk q̇_i`` (6.3.13), ``g_k = ∂V/∂q_k`` (6.3.10)
6. the checks: EL residual = D q̈ + C q̇ + g − τ, D symmetric positive definite,
   Ḋ − 2C skew-symmetric (Theorem 6.3.1)
7. the regressor ``Y(q, q̇, q̈) θ = τ`` (see :mod:`.regressor`).

Beyond that natural form: a kinetic energy with parts linear in or free of the rates
(a moving frame) is split ``T = T₂ + T₁ + T₀`` (:func:`split_by_degree`): D from T₂, the
gyroscopic ``G q̇`` from T₁, T₀ as the potential −T₀; and a Rayleigh dissipation function
R adds ``+∂R/∂q̇``. Both appear as their own steps after the matrix form, and the
equations read ``D q̈ + C q̇ + G q̇ + ∂(V − T₀)/∂q + ∂R/∂q̇ = τ``
(:attr:`~.results.Derivation.bias`). Where the spec names the time t (a driven support,
:attr:`~.spec.SystemSpec.time_dependent`), d/dt is the total derivative ``Σ ∂/∂q_i q̇_i +
Σ ∂/∂q̇_i q̈_i + ∂/∂t``: the equations gain ``∂/∂t (D q̇ + a)`` (``T₁ = aᵀ q̇``), D, g,
G and the rest may depend on t, and the drive's power on the Jacobi integral is ``−∂L/∂t``.

>>> import sympy as sp
>>> from lagrangelab.mechanics.spec import SystemSpec, Coordinate, Parameter
>>> h, h_dot, m, g = sp.symbols("h h_dot m g")
>>> spec = SystemSpec(id="drop", title="Falling mass",
...     coordinates=(Coordinate("h", "h", "m"),),
...     parameters=(Parameter("m", "m", 1.0, 0.01, 10.0, "kg", positive=True),
...                 Parameter("g", "g", 9.81, 0.0, 30.0, "m/s^2")),
...     kinetic=m * h_dot**2 / 2, potential=m * g * h)
>>> der = derive(spec, cache=False)
>>> der.mass_matrix, der.gravity.T
(Matrix([[m]]), Matrix([[g*m]]))
>>> der.checks["euler_lagrange_residual"].ok
True
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import replace

import sympy as sp

from .cache import load_or_derive
from .free_body.derivation import derive_free_body
from .kinematics import Chain, mass_matrix_body_jacobians
from .properties import run_checks
from .regressor import base_parameters, regressor, regressor_for
from .results import Check, Derivation, Step
from .simplify import collect_by, expands_small, tidy
from .spec import TIME, Body, SpecError, SystemSpec
from .steps import beyond_natural_steps, build_steps

log = logging.getLogger(__name__)

__all__ = ["Check", "Derivation", "Step", "derive", "derive_uncached"]

Progress = Callable[[str, float], None]
"""``progress(stage, fraction)`` — called as the derivation advances (0 … 1)."""


# ---------------------------------------------------------------------------------------
def derive(spec: SystemSpec, *, cache: bool = True, progress: Progress | None = None) -> Derivation:
    """Derive the equations of motion of ``spec``; cached on disk by a hash of the spec."""
    if spec.kind == "free_body":

        def build() -> Derivation:
            if progress is not None:
                progress("free body", 0.0)
            der = derive_free_body(spec)
            if progress is not None:
                progress("done", 1.0)
            return der
    else:

        def build() -> Derivation:
            return derive_uncached(spec, progress=progress)

    if cache:
        return load_or_derive(spec, build)
    return build()


def ddt(
    expr: sp.Expr,
    q: Sequence[sp.Symbol],
    q_dot: Sequence[sp.Symbol],
    q_ddot: Sequence[sp.Symbol],
    *,
    time: sp.Symbol | None = None,
) -> sp.Expr:
    """Total time derivative by the chain rule: ``Σ ∂f/∂q_i q̇_i + Σ ∂f/∂q̇_i q̈_i``, and
    ``+ ∂f/∂t`` where f names the time explicitly (``time=TIME``).

    >>> import sympy as sp
    >>> th, th_dot, th_ddot, t, W = sp.symbols("th th_dot th_ddot t W")
    >>> ddt(sp.cos(W * t) * th_dot, [th], [th_dot], [th_ddot], time=t)
    -W*th_dot*sin(W*t) + th_ddot*cos(W*t)
    """
    explicit = [sp.diff(expr, time)] if time is not None else []
    return sp.Add(
        *[sp.diff(expr, a) * b for a, b in zip(q, q_dot, strict=True)],
        *[sp.diff(expr, a) * b for a, b in zip(q_dot, q_ddot, strict=True)],
        *explicit,
    )


def diff_tree(x: sp.Symbol) -> Callable[[sp.Expr, sp.Symbol], sp.Expr]:
    """``∂/∂x`` for large unexpanded expressions (sums, products, powers, sin, cos).

    The same product and chain rules as ``sympy.diff``, memoized on the expression DAG
    and without sympy's ``is_zero`` query on every intermediate result (which dominates
    ``diff`` of a PUMA 560 inertia matrix, 10× slower). Other functions fall back to
    ``sympy.diff``. Returns ``d(expr, x)``; its memo is for this x only.
    """
    zero, one = sp.Integer(0), sp.Integer(1)
    memo: dict[int, tuple[sp.Basic, sp.Expr]] = {}  # id → (expr kept alive, derivative)

    def d(e: sp.Basic) -> sp.Expr:
        hit = memo.get(id(e))
        if hit is not None:
            return hit[1]
        if not e.args:
            r = one if e == x else zero
        elif e.is_Add:
            r = sp.Add(*[d(a) for a in e.args])
        elif e.is_Mul:
            args, terms = e.args, []
            for i, a in enumerate(args):
                da = d(a)
                if da != 0:
                    terms.append(sp.Mul(*args[:i], da, *args[i + 1 :]))
            r = sp.Add(*terms)
        elif e.is_Pow and not e.exp.has(x):
            db = d(e.base)
            r = zero if db == 0 else e.exp * e.base ** (e.exp - 1) * db
        elif isinstance(e, sp.sin | sp.cos) and len(e.args) == 1:
            u = e.args[0]
            du = d(u)
            outer = sp.cos(u) if isinstance(e, sp.sin) else -sp.sin(u)
            r = zero if du == 0 else outer * du
        else:
            r = sp.diff(e, x)
        memo[id(e)] = (e, r)
        return r

    def derivative(expr: sp.Expr, var: sp.Symbol) -> sp.Expr:
        if var != x:
            raise ValueError(f"this derivative is with respect to {x}, not {var}")
        return d(sp.sympify(expr))

    return derivative


def _body_mass_matrix(body: Body, q: Sequence[sp.Symbol], n: int) -> sp.Matrix:
    """``m Jᵥᵀ Jᵥ + J_ωᵀ R I Rᵀ J_ω`` of one body (Spong 6.2.21)."""
    pos = sp.Matrix(body.position)
    Jv = body.position_jacobian if body.position_jacobian is not None else pos.jacobian(q)
    D = body.mass * (Jv.T * Jv)
    if body.inertia is not None and body.inertia.is_zero_matrix is not True:
        R = body.rotation if body.rotation is not None else sp.eye(3)
        if body.omega_jacobian is not None:
            Jw = body.omega_jacobian
        else:
            # [ω]× = Ṙ Rᵀ = Σ (∂R/∂q_i Rᵀ) q̇_i; only the three entries of the vee are needed.
            cols = []
            for qi in q:
                dR = sp.diff(R, qi)
                cols.append([tidy((dR[r, :] * R[c, :].T)[0]) for r, c in ((2, 1), (0, 2), (1, 0))])
            Jw = sp.Matrix(cols).T if cols else sp.zeros(3, n)
        Jw_body = R.T * Jw  # body components: ω_b = Rᵀ ω_s
        D += Jw_body.T * body.inertia * Jw_body
    return D


def _energies(
    spec: SystemSpec,
) -> tuple[sp.Expr, sp.Expr, sp.Matrix, bool, tuple[sp.Expr, sp.Expr, sp.Expr] | None]:
    q, qd = spec.q, sp.Matrix(spec.q_dot)
    n = spec.n
    parts = None
    if spec.kinetic is not None:
        T = sp.sympify(spec.kinetic)
        T2, T1, T0 = split_by_degree(T, spec.q_dot, what=f"{spec.id}: the kinetic energy")
        if T1 != 0 or T0 != 0:  # a moving frame: D from T₂ alone, T₁ and T₀ go elsewhere
            parts = (T2, T1, T0)
            T = T2
        D = sp.hessian(T, spec.q_dot)
        if D.free_symbols & set(spec.q_dot):
            raise SpecError(
                f"{spec.id}: the kinetic energy is not quadratic in the velocities "
                "(its Hessian in q̇ still depends on q̇)"
            )
        rest = sp.expand(T - (qd.T * D * qd)[0] / 2)
        if rest != 0:
            raise SpecError(
                f"{spec.id}: the kinetic energy is not a quadratic form ½ q̇ᵀ D(q) q̇: "
                f"it has terms of other degree in q̇: {rest}"
            )
        V = sp.sympify(spec.potential) if spec.potential is not None else sp.Integer(0)
    else:
        D = sp.zeros(n, n)
        V = sp.Integer(0)
        up = sp.Matrix([sp.nsimplify(u) for u in spec.up])
        gsym = spec.gravity if spec.gravity is not None else sp.Integer(0)
        chain = spec.chain if isinstance(spec.chain, Chain) else None
        if chain is not None:  # D = Σ J_bᵀ 𝔐_b J_b: body-frame columns stay short (MLS 4.19)
            D = mass_matrix_body_jacobians(chain, armature=False)
        for b in spec.bodies:
            if chain is None:
                D += _body_mass_matrix(b, q, n)
            V += b.mass * gsym * (up.T * sp.Matrix(b.position))[0]
        if spec.potential is not None:
            V += sp.sympify(spec.potential)
        T = None
        if spec.time_dependent:
            parts = _moving_body_parts(spec)
    if spec.extra_mass_matrix is not None:
        D += spec.extra_mass_matrix
    small = all(expands_small(e) for e in D)
    masses = [p.symbol for p in spec.parameters if p.unit == "kg"]
    if small:  # tidy the upper triangle, mirror it (D is symmetric)
        for r in range(n):
            for c in range(r, n):
                D[r, c] = D[c, r] = collect_by(tidy(D[r, c]), masses)
        V = collect_by(tidy(V), masses)
    if T is None or spec.extra_mass_matrix is not None:
        T = (qd.T * D * qd)[0] / 2
        if small:
            T = collect_by(sp.expand(T), masses)
    if D != D.T:
        raise SpecError(f"{spec.id}: the inertia matrix D(q) is not symmetric")
    if parts is not None and spec.kinetic is not None:
        T = sp.sympify(spec.kinetic)
    elif parts is not None:  # bodies moved by the time: T₂ from D, T₁ and T₀ from ∂p/∂t
        _, T1, T0 = parts
        parts = (T, T1, T0) if (T1 != 0 or T0 != 0) else None
        T = T + T1 + T0 if parts is not None else T
    return T, V, D, small, parts


def _moving_body_parts(spec: SystemSpec) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``(0, T₁, T₀)`` of point masses whose position names the time (a driven pivot):
    ``v = J q̇ + ∂p/∂t``, so ``½ m v·v = ½ q̇ᵀ (m JᵀJ) q̇ + m (J q̇)·∂p/∂t + ½ m |∂p/∂t|²``;
    the first part is in D already. A rotation that names t is refused (its ω would
    gain a term of the time, which the engine does not derive)."""
    T1, T0 = sp.Integer(0), sp.Integer(0)
    qd = sp.Matrix(spec.q_dot)
    for b in spec.bodies:
        if b.rotation is not None and TIME in b.rotation.free_symbols:
            raise SpecError(
                f"{spec.id}: body {b.name!r}: its angle names the time t; only positions "
                "of bodies may move with t (a rotation driven in time is not derived)"
            )
        pos = sp.Matrix(b.position)
        p_t = pos.diff(TIME)
        if p_t.is_zero_matrix:
            continue
        Jv = b.position_jacobian if b.position_jacobian is not None else pos.jacobian(spec.q)
        T1 += b.mass * ((Jv * qd).T * p_t)[0]
        T0 += b.mass * (p_t.T * p_t)[0] / 2
    return sp.Integer(0), tidy(sp.expand(T1)), tidy(sp.expand(T0))


def split_by_degree(
    expr: sp.Expr, q_dot: Sequence[sp.Symbol], *, what: str = "the expression"
) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``(E₂, E₁, E₀)``: the parts of ``expr`` of degree 2, 1 and 0 in the velocities.

    A kinetic energy in a moving frame has all three (Goldstein 2.7, Lanczos V.2); anything
    else in q̇ — a cube, ``sin(θ̇)``, ``1/θ̇`` — is a :class:`SpecError` naming the term.

    >>> import sympy as sp
    >>> th, th_dot, w = sp.symbols("th th_dot w")
    >>> split_by_degree(th_dot**2/2 + w*th_dot*sp.cos(th) + w**2/2, [th_dot])
    (th_dot**2/2, th_dot*w*cos(th), w**2/2)
    """
    rates = set(q_dot)
    out = [sp.Integer(0)] * 3
    for term in sp.Add.make_args(sp.expand(expr)):
        powers = term.as_powers_dict()
        degree = sum(powers.get(v, 0) for v in q_dot)
        rest = term / sp.Mul(*[v ** powers.get(v, 0) for v in q_dot])
        if rest.free_symbols & rates or degree not in (0, 1, 2):
            raise SpecError(
                f"{what} is not quadratic, linear or free of the velocities: its term {term} "
                "is not of degree 0, 1 or 2 in q̇ (the engine derives T = T₂ + T₁ + T₀ only)"
            )
        out[int(degree)] += term
    return out[2], out[1], out[0]


def _input_matrix(spec: SystemSpec) -> tuple[sp.Matrix, sp.Matrix]:
    """``τ = ∂P/∂q̇`` and ``B = ∂τ/∂u`` from the input power ``P = τᵀ q̇``."""
    n, m = spec.n, len(spec.inputs)
    if spec.power is None:
        if m == n:  # inputs are the generalized forces themselves
            B = sp.eye(n)
            return B * sp.Matrix(spec.u), B
        if m == 0:
            return sp.zeros(n, 1), sp.zeros(n, 0)
        raise SpecError(f"{spec.id}: {m} inputs for {n} coordinates need an input power P")
    P = sp.expand(sp.sympify(spec.power))
    tau = sp.Matrix([sp.diff(P, v) for v in spec.q_dot])
    if tau.free_symbols & set(spec.q_dot):
        raise SpecError(f"{spec.id}: the input power must be linear in the velocities q̇")
    if sp.expand(P - (tau.T * sp.Matrix(spec.q_dot))[0]) != 0:
        raise SpecError(f"{spec.id}: the input power has terms without a velocity")
    B = tau.jacobian(spec.u) if m else sp.zeros(n, 0)
    if m and B.free_symbols & set(spec.u):
        raise SpecError(f"{spec.id}: the input power must be linear in the inputs")
    return tau.applyfunc(sp.factor_terms), B


def _damping(spec: SystemSpec) -> sp.Matrix | None:
    """``∂R/∂q̇`` of Rayleigh's dissipation function (Goldstein 1.70), or None without one.

    The generalized force of the dissipation is ``Q = −∂R/∂q̇``; on the left-hand side of
    ``… = τ`` it is ``+∂R/∂q̇``. Its power ``q̇ᵀ ∂R/∂q̇`` (= 2R for a quadratic R) leaves
    the mechanical energy.
    """
    if spec.dissipation is None:
        return None
    R = sp.sympify(spec.dissipation)
    if R == 0:
        return None
    return sp.Matrix([sp.factor_terms(sp.expand(sp.diff(R, v))) for v in spec.q_dot])


def derive_uncached(spec: SystemSpec, *, progress: Progress | None = None) -> Derivation:
    """Derive without the disk cache (see :func:`derive`)."""
    say = progress or (lambda stage, frac: None)
    q, qd, qdd = spec.q, spec.q_dot, spec.q_ddot
    n = spec.n
    say("energies", 0.0)
    T, V, D, small, parts = _energies(spec)
    L = T - V
    tau, B = _input_matrix(spec)
    damping = _damping(spec)

    say("Euler–Lagrange", 0.1)
    # ∂D/∂q_i, once per unique entry (D symmetric): all later steps are sums of these.
    dD = []
    for qi in q:
        M = sp.zeros(n, n)
        d = sp.diff if small else diff_tree(qi)  # one memo per q_i: D's entries share terms
        for row in range(n):
            for col in range(row, n):
                M[row, col] = M[col, row] = d(D[row, col], qi)
        dD.append(M)
    # ∂L/∂q̇ = D q̇ (6.3.3), d/dt(D q̇) = D q̈ + Ḋ q̇ with Ḋ = Σ ∂D/∂q_i q̇_i (the chain rule,
    # 6.3.4), ∂L/∂q_k = ½ q̇ᵀ ∂D/∂q_k q̇ − ∂V/∂q_k (6.3.5): the same derivatives of L, taken
    # through the ∂D/∂q_i that the Christoffel symbols need anyway. (An independent
    # differentiation of L itself is in the tests.)
    qd_v = sp.Matrix(qd)
    Ddot = sp.zeros(n, n)
    for i in range(n):
        Ddot += dD[i] * qd[i]
    dL_dqd = D * qd_v
    ddt_dL = D * sp.Matrix(qdd) + Ddot * qd_v
    dL_dq = sp.Matrix([(qd_v.T * dD[k] * qd_v)[0] / 2 - sp.diff(V, q[k]) for k in range(n)])
    G = t0_force = time_force = drive = None
    timed = spec.time_dependent
    a = sp.zeros(n, 1)
    if parts is not None:
        # T₁ = aᵀ q̇ adds d/dt ∂T₁/∂q̇ − ∂T₁/∂q = (∂a/∂q − (∂a/∂q)ᵀ) q̇ = G q̇, and T₀ acts as
        # the potential −T₀; ∂L/∂q̇, d/dt and ∂L/∂q of the whole L show the same sum.
        _, T1, T0 = parts
        a = sp.Matrix([sp.diff(T1, v) for v in qd])
        Ja = a.jacobian(q)
        G = (Ja - Ja.T).applyfunc(lambda e: sp.factor_terms(sp.expand(e)))
        t0_force = sp.Matrix([-sp.diff(T0, qi) for qi in q]).applyfunc(sp.factor_terms)
    if timed:
        # L(q, q̇, t): d/dt ∂L/∂q̇ = d/dt (D q̇ + a) gains the explicit ∂/∂t (D q̇ + a), and
        # the drive does the work −∂L/∂t on the Jacobi integral (dh/dt = τᵀq̇ − ∂L/∂t).
        time_force = (sp.diff(D, TIME) * qd_v + sp.diff(a, TIME)).applyfunc(
            lambda e: sp.factor_terms(sp.expand(e))
        )
        drive = sp.factor_terms(sp.expand(-sp.diff(L, TIME)))
    if parts is not None or timed:
        dL_dqd = sp.Matrix([sp.diff(L, v) for v in qd])
        ddt_dL = sp.Matrix([ddt(e, q, qd, qdd, time=TIME if timed else None) for e in dL_dqd])
        dL_dq = sp.Matrix([sp.diff(L, qi) for qi in q])
    if small:
        dL_dqd, ddt_dL, dL_dq = (M.applyfunc(sp.expand) for M in (dL_dqd, ddt_dL, dL_dq))

    say("Christoffel symbols", 0.3)
    c = [[[sp.Integer(0)] * n for _ in range(n)] for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            for k in range(n):
                e = (dD[i][k, j] + dD[j][k, i] - dD[k][i, j]) / 2
                if small:  # D is tidy already, so are its derivatives: expand suffices
                    e = sp.expand(e)
                c[i][j][k] = c[j][i][k] = e
    gamma = [[[c[k][j][i] for k in range(n)] for j in range(n)] for i in range(n)]
    C = sp.zeros(n, n)
    for k in range(n):
        for j in range(n):
            C[k, j] = sp.Add(*[c[i][j][k] * qd[i] for i in range(n)])
            if small:
                C[k, j] = sp.factor_terms(sp.expand(C[k, j]))
    g = sp.Matrix([sp.diff(V, qi) for qi in q])
    if small:
        g = g.applyfunc(lambda e: sp.factor_terms(sp.expand(e)))

    say("checks", 0.5)
    extra = sp.zeros(n, 1)  # the terms of the EL equations beyond D q̈ + C q̇ + g
    if G is not None:
        extra = G * qd_v + t0_force
    if time_force is not None:
        extra = extra + time_force
    checks = run_checks(spec, D, C, g + extra, dD, ddt_dL - dL_dq, small)

    say("regressor", 0.7)
    lhs = D * sp.Matrix(qdd) + C * qd_v + g
    if parts is not None or damping is not None or timed:
        lhs = lhs + extra + (damping if damping is not None else sp.zeros(n, 1))
    reg = forms = base = None
    if small:
        reg = regressor(spec, lhs)
        base = base_parameters(spec, reg)
        forms = tuple(regressor_for(spec, lhs, f, reg) for f in spec.regressor_forms)
    say("steps", 0.9)
    der = Derivation(
        spec=spec,
        kinetic_energy=T,
        potential_energy=V,
        lagrangian=L,
        dL_dqdot=sp.ImmutableMatrix(dL_dqd),
        ddt_dL_dqdot=sp.ImmutableMatrix(ddt_dL),
        dL_dq=sp.ImmutableMatrix(dL_dq),
        generalized_forces=sp.ImmutableMatrix(tau),
        mass_matrix=sp.ImmutableMatrix(D),
        christoffel=tuple(tuple(tuple(r) for r in m) for m in c),
        christoffel_mls=tuple(tuple(tuple(r) for r in m) for m in gamma),
        coriolis_matrix=sp.ImmutableMatrix(C),
        gravity=sp.ImmutableMatrix(g),
        input_matrix=sp.ImmutableMatrix(B),
        regressor=reg,
        regressor_forms=forms or (),
        base=base,
        checks=checks,
        steps=(),
        kinetic_parts=parts,
        gyroscopic=None if G is None else sp.ImmutableMatrix(G),
        rate_free_force=None if t0_force is None else sp.ImmutableMatrix(t0_force),
        dissipation=None if damping is None else sp.sympify(spec.dissipation),
        damping=None if damping is None else sp.ImmutableMatrix(damping),
        explicit_time=None if time_force is None else sp.ImmutableMatrix(time_force),
        drive_power=drive,
    )
    steps = build_steps(der)  # the steps quote the results
    extra_steps = beyond_natural_steps(der)
    if extra_steps:  # right after the matrix form they extend
        at = next((i + 1 for i, st in enumerate(steps) if st.id == "matrix_form"), len(steps))
        steps[at:at] = extra_steps
    der = replace(der, steps=tuple(steps))
    say("done", 1.0)
    return der
