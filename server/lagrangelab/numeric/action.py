"""The action along the true motion and along perturbed paths: ``S[q + εδ]`` against ε.

:func:`action_scan` follows Hamilton's principle numerically (the formulas are in
:mod:`lagrangelab.mechanics.action`):

1. the true path ``q(t)`` on ``[0, t_f]`` is the engine's simulation (RK4 with a step of
   at most 1 ms, sampled at ``N + 1`` equally spaced times);
2. the perturbation ``δ_i(t) = Σ_k a_ik sin(kπ t / t_f)`` vanishes at both ends;
3. ``S(ε) = ∫ L(q + εδ, q̇ + εδ̇) dt`` by the composite Simpson rule, with ``L = T − V``
   from the compiled model;
4. ``dS/dε`` and ``d²S/dε²`` at ε = 0 from the first and second variation, compiled
   from the symbolic derivatives of L;
5. ``H``, the Hessian of S in all ``n K`` mode amplitudes: all eigenvalues positive means
   the true path is a minimum among these perturbations, a negative one a saddle.

:func:`discrete_action_check` is the discrete counterpart: the midpoint discrete
Lagrangian ``L_d(q_k, q_{k+1}) = h L((q_k + q_{k+1})/2, (q_{k+1} − q_k)/h)`` summed along
a path of the ``midpoint`` or ``rk4`` integrator, and the residual of its stationarity
conditions (the discrete Euler–Lagrange equations)
``D₂L_d(q_{k−1}, q_k) + D₁L_d(q_k, q_{k+1}) = 0`` (Marsden & West 2001, §1.3).
The engine's ``midpoint`` integrator — the implicit midpoint rule on ``(q, p)`` with
``p = ∂L/∂q̇`` — satisfies them to round-off: it *is* this variational integrator.

>>> import numpy as np, lagrangelab as ll
>>> model = ll.compile(ll.derive(ll.load_system("inverted_pendulum"), cache=False))
>>> scan = action_scan(model, [np.pi - 0.5], [0.0], 0.5, [[0.3]])
>>> bool(abs(scan.dS) < 1e-8 * abs(scan.S0)), scan.classification
(True, 'minimum')
>>> bool(action_scan(model, [np.pi - 0.5], [0.0], 1.5, [[0.3]]).d2S < 0)
True
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..mechanics.action import action_terms
from .codegen import Kernel, build_kernel
from .model import CompiledModel, Params
from .simulate import simulate

__all__ = ["ActionScan", "DiscreteCheck", "action_scan", "discrete_action_check", "simpson"]

FINE_DT = 1e-3
"""The true path is integrated with steps of at most this (s)."""

_KERNELS: dict[tuple[str, str], Kernel] = {}
_LOCK = threading.Lock()


def _terms_kernel(model: CompiledModel) -> Kernel:
    """∂L/∂q, ∂L/∂q̇ and the Hessian blocks of L, compiled once per system."""
    spec = model.der.spec
    key = (spec.id, spec.fingerprint())
    with _LOCK:
        k = _KERNELS.get(key)
        if k is None:
            t = action_terms(model.der)
            outputs = {"Lq": t.dL_dq, "Lv": t.dL_dqdot, "Lqq": t.L_qq, "Lqv": t.L_qv}
            outputs["Lvv"] = t.L_vv
            args = (("q", t.q), ("qd", t.q_dot), ("p", spec.params))
            k = build_kernel("action_terms", outputs, args)
            _KERNELS[key] = k
        return k


def simpson(n_intervals: int, h: float) -> np.ndarray:
    """Composite Simpson weights for ``n_intervals + 1`` equally spaced samples (even
    ``n_intervals``): ``∫ f dt ≈ w · f`` with error O(h⁴)."""
    if n_intervals < 2 or n_intervals % 2:
        raise ValueError("Simpson's rule needs an even number of intervals ≥ 2")
    w = np.ones(n_intervals + 1)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return w * (h / 3.0)


def sine_modes(t: np.ndarray, duration: float, modes: int) -> tuple[np.ndarray, np.ndarray]:
    """``sin(kπt/t_f)`` and its time derivative for k = 1 … modes: shape (modes, len(t))."""
    k = np.arange(1, modes + 1)[:, None]
    w = k * np.pi / duration
    return np.sin(w * t[None, :]), w * np.cos(w * t[None, :])


@dataclass(frozen=True)
class ActionScan:
    """The action around the true path (arrays over time have one row per sample)."""

    t: np.ndarray  # (N + 1,)
    q: np.ndarray  # (N + 1, n) the true path
    qd: np.ndarray
    delta: np.ndarray  # (N + 1, n) the perturbation δ(t)
    eps: np.ndarray  # (E,)
    S: np.ndarray  # (E,) S[q + εδ]
    S0: float
    dS: float  # dS/dε at 0, from the first variation
    d2S: float  # d²S/dε² at 0, from the second variation
    hessian: np.ndarray  # (n K, n K), amplitudes ordered coordinate-major (i, k)
    eigenvalues: np.ndarray  # ascending
    lowest: np.ndarray  # (n, K) the amplitudes of the eigenvector of the lowest eigenvalue
    classification: str  # minimum | saddle | degenerate
    negative: int  # how many independent perturbations lower S
    warning: str | None = None


def action_scan(
    model: CompiledModel,
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    duration: float,
    amplitudes: npt.ArrayLike,
    *,
    params: Params = None,
    eps: npt.ArrayLike | None = None,
    intervals: int = 400,
) -> ActionScan:
    """S[q + εδ] for the true path from (q0, q̇0) over ``[0, duration]`` (see module doc).

    ``amplitudes``: array (n, K) of the sine-mode amplitudes ``a_ik`` (coordinate units);
    ``eps``: the ε values (default 41 points in [−1, 1]); ``intervals``: even number of
    quadrature intervals.
    """
    if model.has_pose_map:
        raise ValueError("the action scan needs coordinates with q̇ = velocity (not free_body)")
    p = model.params_array(params)
    a = np.atleast_2d(np.asarray(amplitudes, float))
    n = model.n
    if a.shape[0] != n:
        raise ValueError(f"amplitudes need one row per coordinate ({n}), got {a.shape}")
    modes = a.shape[1]
    eps_ = np.linspace(-1.0, 1.0, 41) if eps is None else np.asarray(eps, float)

    sub = max(1, math.ceil(duration / intervals / FINE_DT - 1e-9))
    dt = duration / (intervals * sub)
    tr = simulate(model, q0, qd0, duration, dt, params=p, max_samples=intervals + 1)
    warning = tr.warning
    if len(tr.t) != intervals + 1:  # stopped early: report on what there is
        raise FloatingPointError(warning or "the simulation of the true path stopped early")
    t, q, qd = tr.t, tr.q, tr.qd
    h = duration / intervals
    w = simpson(intervals, h)

    phi, phid = sine_modes(t, duration, modes)  # (K, N+1)
    delta = (a @ phi).T  # (N+1, n)
    delta_d = (a @ phid).T

    Q = q[None] + eps_[:, None, None] * delta[None]
    QD = qd[None] + eps_[:, None, None] * delta_d[None]
    T, V = model.energies(Q, QD, p)
    S = (T - V) @ w
    T0, V0 = model.energies(q, qd, p)
    S0 = float((T0 - V0) @ w)

    out = _terms_kernel(model)(q, qd, p)
    Lq, Lv = out["Lq"][..., 0], out["Lv"][..., 0]  # (N+1, n)
    Lqq, Lqv, Lvv = out["Lqq"], out["Lqv"], out["Lvv"]  # (N+1, n, n)
    dS = float(w @ (np.einsum("ti,ti->t", Lq, delta) + np.einsum("ti,ti->t", Lv, delta_d)))

    # basis of perturbations: e_i sin(kπt/t_f), ordered (i, k) → index i K + k
    eye = np.eye(n)
    B = np.einsum("ij,kt->iktj", eye, phi).reshape(n * modes, len(t), n)
    Bd = np.einsum("ij,kt->iktj", eye, phid).reshape(n * modes, len(t), n)
    H = (
        np.einsum("t,atj,tjl,btl->ab", w, B, Lqq, B)
        + np.einsum("t,atj,tjl,btl->ab", w, B, Lqv, Bd)
        + np.einsum("t,atj,tlj,btl->ab", w, Bd, Lqv, B)
        + np.einsum("t,atj,tjl,btl->ab", w, Bd, Lvv, Bd)
    )
    H = (H + H.T) / 2
    flat = a.reshape(-1)
    d2S = float(flat @ H @ flat)
    evals, evecs = np.linalg.eigh(H)
    scale = max(float(np.max(np.abs(evals))), 1e-300)
    tol = 1e-9 * scale
    negative = int(np.sum(evals < -tol))
    if negative:
        classification = "saddle"
    elif evals[0] > tol:
        classification = "minimum"
    else:
        classification = "degenerate"
    v = evecs[:, 0]
    v = v / np.max(np.abs(v))
    if v[np.argmax(np.abs(v))] < 0:
        v = -v
    return ActionScan(
        t=t,
        q=q,
        qd=qd,
        delta=delta,
        eps=eps_,
        S=S,
        S0=S0,
        dS=dS,
        d2S=d2S,
        hessian=H,
        eigenvalues=evals,
        lowest=v.reshape(n, modes),
        classification=classification,
        negative=negative,
        warning=warning,
    )


@dataclass(frozen=True)
class DiscreteCheck:
    """The discrete action of one integrator's path and how stationary it is."""

    integrator: str
    dt: float
    action: float  # S_d = Σ L_d(q_k, q_{k+1})
    residual: float  # max_k |D₂L_d(q_{k−1}, q_k) + D₁L_d(q_k, q_{k+1})|
    momentum: float  # max |∂L/∂q̇| along the path: the scale of the residual
    q_end: np.ndarray


def discrete_action_check(
    model: CompiledModel,
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    duration: float,
    steps: int,
    *,
    params: Params = None,
) -> list[DiscreteCheck]:
    """The midpoint discrete action along the ``midpoint`` and the ``rk4`` path of
    ``steps`` equal steps (see module doc)."""
    p = model.params_array(params)
    h = duration / steps
    kernel = _terms_kernel(model)
    out = []
    for integrator in ("midpoint", "rk4"):
        tr = simulate(
            model, q0, qd0, duration, h, params=p, integrator=integrator, max_samples=steps + 1
        )
        if len(tr.t) != steps + 1:
            raise FloatingPointError(tr.warning or f"the {integrator} path stopped early")
        q = tr.q
        qm, vm = (q[1:] + q[:-1]) / 2, (q[1:] - q[:-1]) / h
        T, V = model.energies(qm, vm, p)
        k = kernel(qm, vm, p)
        Lq, Lv = k["Lq"][..., 0], k["Lv"][..., 0]  # at the midpoints k + ½
        # D₂L_d(q_{k−1}, q_k) = h/2 L_q + L_q̇ at k − ½; D₁L_d(q_k, q_{k+1}) = h/2 L_q − L_q̇
        # at k + ½
        r = h / 2 * (Lq[:-1] + Lq[1:]) + (Lv[:-1] - Lv[1:])
        out.append(
            DiscreteCheck(
                integrator=integrator,
                dt=h,
                action=float(h * np.sum(T - V)),
                residual=float(np.max(np.abs(r))) if len(r) else 0.0,
                momentum=float(np.max(np.abs(Lv))),
                q_end=q[-1].copy(),
            )
        )
    return out
