"""Optional C backend: the same CSE'd expressions compiled by the system's C compiler.

Python-level code costs ~50 ns per operation; the PUMA 560's D(q) and C q̇ + g take
thousands of operations, so single-state forward dynamics in C (D, the bias, a Cholesky
solve, all in one call) is ~50× faster, and a whole RK4 step is done in C too.
Built with ``cc -O2 -shared -fPIC`` into the per-user cache (keyed by a hash of the source
and the compiler, authenticated before use: :mod:`..mechanics.cache`); loaded with ctypes.
Where no compiler exists (``cc`` not on PATH, or ``LAGRANGELAB_NO_CC`` set)
:func:`build_c_dynamics` returns ``None`` and the numpy/math code is used.

Generated functions (n = velocities, nq = coordinates, m = inputs, P = parameters):

* ``fd(q, v, tau, p, qdd) -> int`` — q̈ = D⁻¹(τ − C v − g); returns 1 if D is not SPD;
* ``fd_batch(N, q, v, tau, p, qdd) -> int`` — the same over N contiguous states;
* ``id(q, v, qdd, p, tau)`` and ``id_batch`` — τ = D q̈ + C q̇ + g;
* ``rk4(q, v, tau0, u, p, h, steps, work) -> int`` — ``steps`` RK4 steps in place, with
  the generalized forces ``τ = τ₀ + B(q) u`` for a constant τ₀ and constant physical
  inputs u. B(q) is evaluated at every stage: holding it at the first state would push
  the inverted pendulum with the force's direction of θ₀ (τ = −f l cos θ) for the whole
  run. The inputs' work ``∫ τᵀ q̇ dt`` is one more state of the same RK4, added to
  ``*work``. Only for systems with q̇ = v. For a system that names the time t, t is the
  last entry of ``p`` (and of every function's parameters): ``rk4`` starts at that time,
  evaluates each stage at its own and adds the drive's power −∂L/∂t to the work;
* ``rk4_batch(N, q, v, u, p, P, h, steps, bad, work) -> int`` — the same (τ₀ = 0) for N
  states, each with its own u, parameters and number of steps (the live sessions of one
  system, stepped in one call per display frame).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import sympy as sp
from sympy.printing.c import C99CodePrinter

from ..mechanics import cache as disk_cache
from ..mechanics.results import Derivation

log = logging.getLogger(__name__)

__all__ = ["CDynamics", "build_c_dynamics"]

_P = ctypes.c_void_p


class _Printer(C99CodePrinter):  # type: ignore[misc]  # sympy ships no types: its printers are Any
    """C99 with integer powers as products (``pow`` is slow for x²)."""

    def _print_Pow(self, expr: sp.Pow) -> str:
        b, e = expr.as_base_exp()
        if e.is_Integer and 1 < int(e) <= 4:
            s = self.parenthesize(b, 100)
            return "(" + "*".join([s] * int(e)) + ")"
        if e.is_Integer and e == -1:
            return f"(1.0/{self.parenthesize(b, 100)})"
        printed: str = super()._print_Pow(expr)
        return printed


def _c_statements(
    lvalues: list[str],
    exprs: list[sp.Expr],
    arrays: tuple[tuple[str, Sequence[sp.Symbol]], ...],
    op: str = "=",
) -> list[str]:
    """C statements ``lvalue op expr``, the expressions CSE'd together.

    ``arrays`` says where each symbol is read from: ``("q", q)`` reads ``q[j]`` into a
    local constant for the j-th symbol of q.
    """
    rename: dict[sp.Symbol, sp.Symbol] = {}
    lines = []
    for arr, syms in arrays:
        for j, s in enumerate(syms):
            ident = f"a{len(rename)}"
            rename[s] = sp.Symbol(ident)
            lines.append(f"  const double {ident} = {arr}[{j}];")
    repl, reduced = sp.cse(
        [sp.sympify(e).xreplace(rename) for e in exprs], symbols=sp.numbered_symbols("x")
    )
    pr = _Printer()
    lines += [f"  const double {lhs} = {pr.doprint(rhs)};" for lhs, rhs in repl]
    lines += [f"  {lv} {op} {pr.doprint(e)};" for lv, e in zip(lvalues, reduced, strict=True)]
    return lines


_RK4 = """/* `steps` classical RK4 steps of (q, q̇, W), W the inputs' work ∫ τᵀ q̇ dt: with the same
   weights as q, so ΔW = τᵀ Δq exactly where τ does not move. */
int rk4(double* q, double* v, const double* tau0, const double* u, const double* p, double h,
        long steps, double* work) {
  /* a_k: the stage accelerations; v_k, P_k: the stage velocities and input powers */
  double a1[N], a2[N], a3[N], a4[N], v2[N], v3[N], v4[N], tq[N];
  double P1, P2, P3, P4, W = 0.0;
  int bad = 0;
  for (long s = 0; s < steps && !bad; s++) {
    if ((bad = rate(q, v, tau0, u, p, a1, &P1))) break;
    for (int i = 0; i < N; i++) { tq[i] = q[i] + h / 2 * v[i]; v2[i] = v[i] + h / 2 * a1[i]; }
    if ((bad = rate(tq, v2, tau0, u, p, a2, &P2))) break;
    for (int i = 0; i < N; i++) { tq[i] = q[i] + h / 2 * v2[i]; v3[i] = v[i] + h / 2 * a2[i]; }
    if ((bad = rate(tq, v3, tau0, u, p, a3, &P3))) break;
    for (int i = 0; i < N; i++) { tq[i] = q[i] + h * v3[i]; v4[i] = v[i] + h * a3[i]; }
    if ((bad = rate(tq, v4, tau0, u, p, a4, &P4))) break;
    for (int i = 0; i < N; i++) {
      q[i] += h / 6.0 * (v[i] + 2 * v2[i] + 2 * v3[i] + v4[i]);
      v[i] += h / 6.0 * (a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]);
    }
    W += h / 6.0 * (P1 + 2 * P2 + 2 * P3 + P4);
  }
  *work += W;
  return bad;
}
"""
"""RK4 of a system without explicit time (every stage reads the same p)."""

_RK4_TIMED = """/* `steps` classical RK4 steps of (q, q̇, W) from the time t₀ = p[NP − 1] (the time
   is the last parameter): each stage is evaluated at its own time t₀ + c h, and W is the
   work ∫ P dt of the inputs and of the drive (−∂L/∂t), less the dampers'. */
int rk4(double* q, double* v, const double* tau0, const double* u, const double* p, double h,
        long steps, double* work) {
  double a1[N], a2[N], a3[N], a4[N], v2[N], v3[N], v4[N], tq[N], pt[NP];
  double P1, P2, P3, P4, W = 0.0;
  const double t0 = p[NP - 1];
  int bad = 0;
  for (int i = 0; i < NP; i++) pt[i] = p[i];
  for (long s = 0; s < steps && !bad; s++) {
    const double ts = t0 + s * h;  /* not summed step by step: no drift of the clock */
    pt[NP - 1] = ts;
    if ((bad = rate(q, v, tau0, u, pt, a1, &P1))) break;
    pt[NP - 1] = ts + h / 2;
    for (int i = 0; i < N; i++) { tq[i] = q[i] + h / 2 * v[i]; v2[i] = v[i] + h / 2 * a1[i]; }
    if ((bad = rate(tq, v2, tau0, u, pt, a2, &P2))) break;
    for (int i = 0; i < N; i++) { tq[i] = q[i] + h / 2 * v2[i]; v3[i] = v[i] + h / 2 * a2[i]; }
    if ((bad = rate(tq, v3, tau0, u, pt, a3, &P3))) break;
    pt[NP - 1] = ts + h;
    for (int i = 0; i < N; i++) { tq[i] = q[i] + h * v3[i]; v4[i] = v[i] + h * a3[i]; }
    if ((bad = rate(tq, v4, tau0, u, pt, a4, &P4))) break;
    for (int i = 0; i < N; i++) {
      q[i] += h / 6.0 * (v[i] + 2 * v2[i] + 2 * v3[i] + v4[i]);
      v[i] += h / 6.0 * (a1[i] + 2 * a2[i] + 2 * a3[i] + a4[i]);
    }
    W += h / 6.0 * (P1 + 2 * P2 + 2 * P3 + P4);
  }
  *work += W;
  return bad;
}
"""
"""RK4 of a driven system: the time is p's last entry, set to each stage's own time."""


def _c_source(
    D: sp.MatrixBase,
    h: sp.MatrixBase,
    B: sp.MatrixBase,
    q: Sequence[sp.Symbol],
    v: Sequence[sp.Symbol],
    p: Sequence[sp.Symbol],
    damping: sp.MatrixBase | None = None,
    drive: sp.Expr | None = None,
) -> str:
    """The C source for D(q), h = C(q, q̇) q̇ + g(q) (+ the terms beyond the natural form)
    and the input map τ = B(q) u. With ``damping`` (∂R/∂q̇, already inside h) the RK4
    ledger's power is τᵀ q̇ − q̇ᵀ ∂R/∂q̇: the work of the inputs and of the dampers. With
    ``drive`` (−∂L/∂t) the system names the time, which is then the last symbol of ``p``:
    RK4 sets it to each stage's time and its power adds the drive's."""
    n, nq, m = len(v), len(q), B.cols
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    lines = _c_statements(
        [f"D[{i * n + j}]" for i, j in upper] + [f"hv[{i}]" for i in range(n)],
        [D[i, j] for i, j in upper] + list(h),
        (("q", q), ("v", v), ("p", p)),
    )
    lines += [f"  D[{j * n + i}] = D[{i * n + j}];" for i, j in upper if i != j]
    body = "\n".join(lines)
    # τ += B(q) u, only the rows of B that are not zero (a dummy u cannot clash with a name)
    u = [sp.Dummy(f"u{j}") for j in range(m)]
    Bu = [(i, sum((B[i, j] * u[j] for j in range(m)), sp.S.Zero)) for i in range(n)]
    Bu = [(i, e) for i, e in Bu if e != 0]
    force = "\n".join(
        _c_statements(
            [f"tau[{i}]" for i, _ in Bu], [e for _, e in Bu], (("q", q), ("u", u), ("p", p)), "+="
        )
        if Bu
        else ["  (void)q; (void)u; (void)p;"]
    )
    damp_fn, damp_use = "", ""
    if damping is not None:
        lost = (sp.Matrix(v).T * sp.Matrix(damping))[0]
        body_r = "\n".join(_c_statements(["*lost"], [lost], (("q", q), ("v", v), ("p", p))))
        damp_fn = (
            "/* q̇ᵀ ∂R/∂q̇: the power the dampers take out of the energy (rate() subtracts it,\n"
            "   so W below is the inputs' work less the dampers') */\n"
            "static void dissipated(const double* q, const double* v, const double* p, "
            f"double* lost) {{\n{body_r}\n}}\n"
        )
        damp_use = "  { double lost; dissipated(q, v, p, &lost); s -= lost; }\n"
    drive_fn = drive_use = np_define = ""
    if drive is not None:
        body_d = "\n".join(_c_statements(["*pd"], [drive], (("q", q), ("v", v), ("p", p))))
        drive_fn = (
            "/* −∂L/∂t: the power of the drive on the Jacobi integral (t is p[NP − 1]) */\n"
            "static void driven(const double* q, const double* v, const double* p, "
            f"double* pd) {{\n{body_d}\n}}\n"
        )
        drive_use = "  { double pd; driven(q, v, p, &pd); s += pd; }\n"
        np_define = f"#define NP {len(p)}\n"
    rk4_fn = _RK4_TIMED if drive is not None else _RK4
    dyn = (
        "static void dyn(const double* q, const double* v, const double* p, double* D, double* hv)"
    )
    return f"""#include <math.h>
#define N {n}
#define NQ {nq}
#define M {m}
{np_define}{dyn} {{
{body}
}}
/* τ += B(q) u: the generalized forces of the physical inputs u */
static void force(const double* q, const double* u, const double* p, double* tau) {{
{force}
}}
/* q̈ = D⁻¹(τ − h): Cholesky D = L Lᵀ in place, then two triangular solves. */
static int solve(double* D, const double* rhs, double* x) {{
  for (int j = 0; j < N; j++) {{
    double s = D[j * N + j];
    for (int k = 0; k < j; k++) s -= D[j * N + k] * D[j * N + k];
    if (!(s > 0.0)) return 1;
    double d = sqrt(s);
    D[j * N + j] = d;
    for (int i = j + 1; i < N; i++) {{
      double t = D[i * N + j];
      for (int k = 0; k < j; k++) t -= D[i * N + k] * D[j * N + k];
      D[i * N + j] = t / d;
    }}
  }}
  double y[N];
  for (int i = 0; i < N; i++) {{
    double t = rhs[i];
    for (int k = 0; k < i; k++) t -= D[i * N + k] * y[k];
    y[i] = t / D[i * N + i];
  }}
  for (int i = N - 1; i >= 0; i--) {{
    double t = y[i];
    for (int k = i + 1; k < N; k++) t -= D[k * N + i] * x[k];
    x[i] = t / D[i * N + i];
  }}
  return 0;
}}
int fd(const double* q, const double* v, const double* tau, const double* p, double* qdd) {{
  double D[N * N], hv[N], r[N];
  dyn(q, v, p, D, hv);
  for (int i = 0; i < N; i++) r[i] = tau[i] - hv[i];
  return solve(D, r, qdd);
}}
int fd_batch(long count, const double* q, const double* v, const double* tau,
             const double* p, long p_stride, double* qdd) {{
  int bad = 0;
  for (long s = 0; s < count; s++)
    bad |= fd(q + s * NQ, v + s * N, tau + s * N, p + s * p_stride, qdd + s * N);
  return bad;
}}
/* τ = D q̈ + C q̇ + g */
int id(const double* q, const double* v, const double* a, const double* p, double* tau) {{
  double D[N * N], hv[N];
  dyn(q, v, p, D, hv);
  for (int i = 0; i < N; i++) {{
    double t = hv[i];
    for (int j = 0; j < N; j++) t += D[i * N + j] * a[j];
    tau[i] = t;
  }}
  return 0;
}}
int id_batch(long count, const double* q, const double* v, const double* a,
             const double* p, long p_stride, double* tau) {{
  for (long s = 0; s < count; s++)
    id(q + s * NQ, v + s * N, a + s * N, p + s * p_stride, tau + s * N);
  return 0;
}}
int dynamics(const double* q, const double* v, const double* p, double* D, double* hv) {{
  dyn(q, v, p, D, hv);
  return 0;
}}
{damp_fn}{drive_fn}/* The state's rate for RK4: q̈ = D⁻¹(τ − h) and the input power P = τᵀ q̇, where
   τ = τ₀ + B(q) u is evaluated at the stage's own q. */
static int rate(const double* q, const double* v, const double* tau0, const double* u,
                const double* p, double* a, double* power) {{
  double tau[N];
  for (int i = 0; i < N; i++) tau[i] = tau0[i];
  force(q, u, p, tau);
  double s = 0.0;
  for (int i = 0; i < N; i++) s += tau[i] * v[i];
{damp_use}{drive_use}  *power = s;
  return fd(q, v, tau, p, a);
}}
{rk4_fn}/* rk4 for many sessions of one system: session s takes steps[s] steps with its own u and
   parameters (τ₀ = 0); bad[s] = 1 where D(q) stopped being positive definite. */
int rk4_batch(long count, double* q, double* v, const double* u, const double* p,
              long p_stride, double h, const long* steps, int* bad, double* work) {{
  static const double zero[N];
  int any = 0;
  for (long s = 0; s < count; s++) {{
    bad[s] = rk4(q + s * NQ, v + s * N, zero, u + s * M, p + s * p_stride, h, steps[s],
                 work + s);
    any |= bad[s];
  }}
  return any;
}}
"""


class CDynamics:
    """ctypes handles of the compiled forward dynamics of one system."""

    def __init__(
        self,
        lib: ctypes.CDLL,
        n: int,
        nq: int,
        m: int,
        held: ctypes.PyDLL | None = None,
        *,
        n_params: int | None = None,
    ):
        self.lib, self.n, self.nq, self.m = lib, n, nq, m
        self.n_params = n_params
        """How many parameters the C code reads (with a driven system's time, the last):
        a shorter array would be read past its end, so it is refused."""
        # rk4_batch is the session ticker's: one short call a frame. Called through a
        # PyDLL it keeps the GIL, so the ticker does not queue for it again after each
        # call behind the event loops (a CDLL call lets it go; the others may be long).
        self._held = held if held is not None else lib
        for name in ("fd", "dynamics"):
            getattr(lib, name).argtypes = [_P] * 5
            getattr(lib, name).restype = ctypes.c_int
        for name in ("fd_batch", "id_batch"):
            getattr(lib, name).argtypes = [ctypes.c_long, _P, _P, _P, _P, ctypes.c_long, _P]
            getattr(lib, name).restype = ctypes.c_int
        lib.id.argtypes = [_P] * 5
        lib.id.restype = ctypes.c_int
        lib.rk4.argtypes = [_P, _P, _P, _P, _P, ctypes.c_double, ctypes.c_long, _P]
        lib.rk4.restype = ctypes.c_int
        batch = self._held.rk4_batch
        batch.argtypes = [ctypes.c_long, _P, _P, _P, _P, ctypes.c_long, ctypes.c_double]
        batch.argtypes += [_P, _P, _P]
        batch.restype = ctypes.c_int

    @staticmethod
    def _c(a: npt.ArrayLike) -> np.ndarray:
        return np.ascontiguousarray(a, dtype=np.float64)

    def forward_dynamics(
        self, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike, p: npt.ArrayLike
    ) -> np.ndarray | None:
        """q̈ for one state or a batch; ``None`` when D is not positive definite."""
        return self._call(self.lib.fd, self.lib.fd_batch, q, v, tau, p)

    def inverse_dynamics(
        self, q: npt.ArrayLike, v: npt.ArrayLike, qdd: npt.ArrayLike, p: npt.ArrayLike
    ) -> np.ndarray:
        """τ = D q̈ + C q̇ + g for one state or a batch."""
        tau = self._call(self.lib.id, self.lib.id_batch, q, v, qdd, p)
        assert tau is not None  # id never fails: it factors nothing (its C returns 0)
        return tau

    def _call(
        self,
        one: Callable[..., int],
        many: Callable[..., int],
        q_in: npt.ArrayLike,
        v_in: npt.ArrayLike,
        x_in: npt.ArrayLike,
        p_in: npt.ArrayLike,
    ) -> np.ndarray | None:
        q, v, x, p = self._c(q_in), self._c(v_in), self._c(x_in), self._c(p_in)
        if p.shape[-1] != self.n_params:  # (inline: this is every single-state call)
            self._check_params(p)
        if q.ndim == 1 and v.ndim == 1 and x.ndim == 1:
            out = np.empty(self.n)
            bad = one(q.ctypes.data, v.ctypes.data, x.ctypes.data, p.ctypes.data, out.ctypes.data)
            return None if bad else out
        shape = np.broadcast_shapes(q.shape[:-1], v.shape[:-1], x.shape[:-1], p.shape[:-1])
        q = self._c(np.broadcast_to(q, (*shape, self.nq)))
        v = self._c(np.broadcast_to(v, (*shape, self.n)))
        x = self._c(np.broadcast_to(x, (*shape, self.n)))
        p_stride = 0 if p.ndim == 1 else p.shape[-1]
        if p.ndim > 1:
            p = self._c(np.broadcast_to(p, (*shape, p.shape[-1])))
        out = np.empty((*shape, self.n))
        count = int(np.prod(shape)) if shape else 1
        bad = many(
            count,
            q.ctypes.data,
            v.ctypes.data,
            x.ctypes.data,
            p.ctypes.data,
            p_stride,
            out.ctypes.data,
        )
        return None if bad else out

    def _check_params(self, p: np.ndarray) -> None:
        if self.n_params is not None and p.shape[-1] != self.n_params:  # None: unchecked
            raise ValueError(
                f"p has {p.shape[-1]} entries; this system's C code reads {self.n_params} "
                "(a driven system's time is the last: CompiledModel.params_at)"
            )

    def _inputs(self, u_in: npt.ArrayLike | None, count: int | None = None) -> np.ndarray:
        """u as the C code reads it, shape (m,) or (count, m); a zero of length one
        stands in for a system without inputs (C has no arrays of length zero)."""
        shape = (self.m,) if count is None else (count, self.m)
        u = np.zeros(shape) if u_in is None else self._c(u_in)
        if u.shape != shape:
            raise ValueError(f"u has shape {u.shape}; this system's is {shape}")
        return u if self.m else np.zeros(1)

    def rk4(
        self,
        q_in: npt.ArrayLike,
        v_in: npt.ArrayLike,
        p_in: npt.ArrayLike,
        h: float,
        steps: int,
        *,
        u: npt.ArrayLike | None = None,
        tau: npt.ArrayLike | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """``steps`` RK4 steps with ``τ = τ₀ + B(q) u``: τ₀ (``tau``, shape (n,)) and the
        physical inputs u (shape (m,)) held constant, B(q) evaluated at every stage.

        Returns ``(q, v, work)``, work = ∫ τᵀ q̇ dt over the steps, or ``None`` if D went
        singular.
        """
        q, v = np.array(q_in, float), np.array(v_in, float)
        tau0 = np.zeros(self.n) if tau is None else self._c(tau)
        if tau0.shape != (self.n,):
            raise ValueError(f"tau has shape {tau0.shape}; this system's is ({self.n},)")
        u_c, p = self._inputs(u), self._c(p_in)
        self._check_params(p)
        work = ctypes.c_double(0.0)
        bad = self.lib.rk4(
            q.ctypes.data,
            v.ctypes.data,
            tau0.ctypes.data,
            u_c.ctypes.data,
            p.ctypes.data,
            float(h),
            int(steps),
            ctypes.byref(work),
        )
        return None if bad else (q, v, work.value)

    def rk4_batch(
        self,
        q_in: npt.ArrayLike,
        v_in: npt.ArrayLike,
        u_in: npt.ArrayLike | None,
        p_in: npt.ArrayLike,
        h: float,
        steps_in: npt.ArrayLike,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`rk4` (τ₀ = 0) for N states at once: q (N, nq), v (N, n), u (N, m),
        p (N, P), steps (N,). Returns (q, v, work, bad): the new states, the inputs' work
        of each and whether D went singular (that row is then left part-way)."""
        q, v = np.array(q_in, float, order="C"), np.array(v_in, float, order="C")
        u, p = self._inputs(u_in, len(q)), self._c(p_in)
        self._check_params(p)
        steps = np.ascontiguousarray(steps_in, dtype=np.int64)  # C long on LP64
        bad = np.zeros(len(q), dtype=np.intc)
        work = np.zeros(len(q))
        self._held.rk4_batch(
            len(q),
            q.ctypes.data,
            v.ctypes.data,
            u.ctypes.data,
            p.ctypes.data,
            p.shape[-1],
            float(h),
            steps.ctypes.data,
            bad.ctypes.data,
            work.ctypes.data,
        )
        return q, v, work, bad.astype(bool)


def _compiler() -> str | None:
    if os.environ.get("LAGRANGELAB_NO_CC"):
        return None
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


_FLAGS = ("-O2", "-shared", "-fPIC")


@functools.cache
def _compiler_version(cc: str) -> str:
    """The first line of ``cc --version``: part of the cache key (an upgraded compiler
    builds anew)."""
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else "?"
    except (OSError, subprocess.SubprocessError, IndexError):
        return "?"


def _compile(cc: str, src: str) -> bytes:
    """The bytes of the shared library built from ``src``."""
    with tempfile.TemporaryDirectory(prefix="lagrangelab-cc-") as tmp:
        c_file = Path(tmp) / "dyn.c"
        c_file.write_text(src)
        out = Path(tmp) / "dyn.so"
        subprocess.run(
            [cc, *_FLAGS, "-o", str(out), str(c_file), "-lm"],
            check=True,
            capture_output=True,
            timeout=300,
        )
        return out.read_bytes()


def build_c_dynamics(
    der: Derivation,
    q: Sequence[sp.Symbol],
    v: Sequence[sp.Symbol],
    p: Sequence[sp.Symbol],
    *,
    cache: bool = True,
) -> CDynamics | None:
    """Compile (or load from the cache) the C forward dynamics; ``None`` without a compiler.

    The library is a cache entry like any other (:mod:`..mechanics.cache`: keyed by the C
    source, the compiler and the engine's code, authenticated before use) and is loaded
    from a private copy of the authenticated bytes, never from the cache file itself.
    """
    cc = _compiler()
    if cc is None:
        return None
    D, hv = der.mass_matrix, der.bias
    drive = getattr(der, "drive_power", None)
    src = _c_source(
        D, hv, der.input_matrix, q, v, p, damping=getattr(der, "damping", None), drive=drive
    )
    digest = hashlib.sha256(src.encode()).hexdigest()
    try:
        if cache:
            parts = (der.spec.id, digest, cc, _compiler_version(cc), *_FLAGS)
            lib = disk_cache.get_or_build(
                disk_cache.CDYNAMICS, parts, lambda: _compile(cc, src), label=der.spec.id
            )
        else:
            lib = _compile(cc, src)
    except (OSError, subprocess.SubprocessError) as exc:
        log.warning("C backend unavailable for %s (%s); using numpy", der.spec.id, exc)
        return None
    try:
        with disk_cache.private_copy(lib, ".so") as path:
            dll, held = ctypes.CDLL(str(path)), ctypes.PyDLL(str(path))
            return CDynamics(dll, len(v), len(q), der.input_matrix.cols, held=held, n_params=len(p))
    except OSError as exc:
        log.warning("cannot load the C backend of %s (%s); using numpy", der.spec.id, exc)
        return None
