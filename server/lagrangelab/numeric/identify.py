"""Identify the parameters θ of ``Y(q, q̇, q̈) θ = τ`` by least squares from a simulated,
noisy experiment (Spong 7.5 / the lecture's "linearity in the parameters").

* :func:`excite` runs the experiment: joint torques held constant between samples (a
  digital controller at ``rate`` Hz) — gravity compensation at a mid pose ``q*``, a weak PD
  pull towards it and a multisine of four frequencies per joint with fixed random phases —
  integrated by RK4 at 1 ms. It records ``q, q̇, τ`` at the samples and ``q̈`` from the
  forward dynamics (exact, as if the accelerations were measured).
* :func:`identify` adds Gaussian noise (``σ = level ×`` the channel's RMS, per coordinate)
  to one channel — ``tau``, ``q``, ``qd`` or ``qdd`` — stacks ``Y`` of the noisy samples
  into ``W`` (``M n × p``) and solves ``min ‖W θ − τ̃‖`` (the minimum-norm solution when W
  is rank deficient). Which θ: ``base`` (the minimal base set of the derivation),
  ``monomials`` (every product of parameters) or the name of one of the system's
  ``regressor_forms`` (the lecture's 9- and 6-parameter forms of the planar elbow).

A θ_j is *identifiable* when the unit vector e_j is orthogonal to the null space of W: no
motion at all can then change the fit without changing θ_j. The base set is identifiable
by construction; the lecture's 9 parameters are not (m₂ℓ₁², m₁ℓ_c1² and I₁ multiply the same
column of Y).

>>> import numpy as np, lagrangelab as ll
>>> model = ll.compile(ll.derive(ll.load_system("planar_elbow"), cache=False))
>>> data = excite(model, 5.0, q_star=[-1.2, 0.8])
>>> fit = identify(model, data, "base")
>>> bool(np.allclose(fit.estimate, fit.true, rtol=1e-6)), fit.rank, len(fit.true)
(True, 5, 5)
>>> identify(model, data, "lecture9").rank
5
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import sympy as sp

from .codegen import Kernel, build_kernel
from .integrators import rk4_step
from .model import CompiledModel, Params

__all__ = ["CHANNELS", "Experiment", "Identification", "excite", "forms_of", "identify"]

CHANNELS = ("tau", "q", "qd", "qdd")
PHYSICS_DT = 1e-3
# multisine: four frequencies (Hz) per joint, incommensurate so that no two columns of Y
# move in lockstep; amplitudes fall off with frequency (the arm is a low-pass filter)
FREQUENCIES = np.array([0.17, 0.31, 0.53, 0.87])
WEIGHTS = np.array([1.0, 0.8, 0.6, 0.45])

_Form = tuple[tuple[sp.Expr, ...], Kernel, Kernel, tuple[str, ...]]
"""(θ expressions, Y kernel, θ kernel, relations) of one parametrization."""

_KERNELS: dict[tuple[str, str, str], _Form] = {}
_LOCK = threading.Lock()


@dataclass(frozen=True)
class Experiment:
    """Samples of one experiment: ``t`` (M,), ``q``, ``qd``, ``qdd``, ``tau`` (M, n)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    params: np.ndarray


@dataclass(frozen=True)
class Identification:
    """The least-squares estimate of one θ and how good it is."""

    form: str
    theta: tuple[sp.Expr, ...]  # sympy expressions of the θ_j
    true: np.ndarray  # θ at the simulated parameters
    estimate: np.ndarray
    std_error: np.ndarray  # from the residual as if all noise were in τ; inf: unidentifiable
    identifiable: np.ndarray  # bool per θ_j
    rank: int
    singular_values: np.ndarray  # of W with unit-norm columns, descending
    residual_rms: float  # RMS of W θ̂ − τ̃ (N m)
    relative_residual: float  # ‖W θ̂ − τ̃‖ / ‖τ̃‖
    tau_measured: np.ndarray  # (M, n) τ̃
    tau_fit: np.ndarray  # (M, n) W θ̂
    relations: tuple[str, ...] = ()


def _check_actuated(model: CompiledModel) -> None:
    B = sp.Matrix(model.der.input_matrix)
    if B.shape != (model.n, model.n) or B != sp.eye(model.n):
        raise ValueError(
            f"{model.system_id}: identification needs the inputs to be the generalized forces "
            "(one torque or force per joint, B = I)"
        )


def excite(
    model: CompiledModel,
    duration: float,
    *,
    params: Params = None,
    q_star: npt.ArrayLike | None = None,
    rate: float = 100.0,
    amplitude: float = 0.5,
    seed: int = 0,
) -> Experiment:
    """Simulate the excitation experiment (see module doc); ``amplitude`` is the motion
    the multisine aims at, in coordinate units (rad or m)."""
    _check_actuated(model)
    p = model.params_array(params)
    n = model.n
    q_star = np.zeros(n) if q_star is None else np.asarray(q_star, float)
    h = 1.0 / rate
    samples = round(duration * rate)
    sub = max(1, math.ceil(h / PHYSICS_DT - 1e-9))
    # gains from the inertia at q*: natural frequency 0.8 Hz, damping ratio 0.3 per joint
    d = np.diag(model.mass_matrix(q_star, p))
    wn = 2 * np.pi * 0.8
    kp, kd = d * wn**2, d * 2 * 0.3 * wn
    g_star = model.gravity(q_star, p)
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0, 2 * np.pi, (n, len(FREQUENCIES)))
    omega = 2 * np.pi * FREQUENCIES
    amp = amplitude * kp[:, None] * WEIGHTS[None, :]

    def torque(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        wave = np.sum(amp * np.sin(omega[None, :] * t + phases), axis=1)
        tau: np.ndarray = g_star + kp * (q_star - q) - kd * v + wave
        return tau

    c = model.c
    q, v = q_star.copy(), np.zeros(n)
    Q, V, U = np.empty((samples, n)), np.empty((samples, n)), np.empty((samples, n))
    for k in range(samples):
        tk = k * h
        u = torque(tk, q, v)
        Q[k], V[k], U[k] = q, v, u
        if c is not None:
            res = c.rk4(q, v, p, h / sub, sub, tau=u)  # u here is τ, the joint torques
            if res is None:
                raise FloatingPointError("D(q) became singular during the experiment")
            q, v, _ = res
        else:
            for _ in range(sub):

                def f(_t: float, x: np.ndarray, u: np.ndarray = u) -> np.ndarray:
                    return np.concatenate([x[n:], model.forward_dynamics(x[:n], x[n:], u, p)])

                x = rk4_step(f, tk, np.concatenate([q, v]), h / sub)
                q, v = x[:n], x[n:]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise FloatingPointError("the experiment blew up (non-finite state)")
    A = np.array([model.forward_dynamics(a, b, u, p) for a, b, u in zip(Q, V, U, strict=True)])
    return Experiment(np.arange(samples) * h, Q, V, A.reshape(samples, n), U, p)


def forms_of(model: CompiledModel) -> tuple[str, ...]:
    """The θ this system offers: ``base``, ``monomials`` and its ``regressor_forms``."""
    der = model.der
    out = []
    if der.base is not None:
        out.append("base")
    if der.regressor is not None and der.regressor.ok:
        out.append("monomials")
    out += [f.name for f in der.regressor_forms if f.ok]
    return tuple(out)


def _form(model: CompiledModel, form: str) -> _Form:
    """(θ expressions, Y kernel, θ kernel, relations) of one parametrization, compiled once."""
    der, spec = model.der, model.der.spec
    key = (spec.id, spec.fingerprint(), form)
    with _LOCK:
        hit = _KERNELS.get(key)
        if hit is not None:
            return hit
        relations: tuple[str, ...] = ()
        if form == "base" and der.base is not None:
            theta, Y, relations = der.base.theta, der.base.Y, der.base.relations
        elif form == "monomials" and der.regressor is not None and der.regressor.ok:
            theta, Y = der.regressor.theta, der.regressor.Y
        else:
            match = [f for f in der.regressor_forms if f.name == form and f.ok]
            if not match:
                raise KeyError(form)
            theta, Y = match[0].theta, match[0].Y
        state = (("q", spec.q), ("qd", spec.q_dot), ("qdd", spec.q_ddot), ("p", spec.params))
        y_kernel: Kernel = build_kernel(f"identify_Y_{form}", {"Y": sp.Matrix(Y)}, state)
        t_kernel: Kernel = build_kernel(
            f"identify_theta_{form}", {"theta": sp.Matrix(theta)}, (("p", spec.params),)
        )
        hit = (tuple(theta), y_kernel, t_kernel, tuple(relations))
        _KERNELS[key] = hit
        return hit


def identify(
    model: CompiledModel,
    data: Experiment,
    form: str = "base",
    *,
    noise: float = 0.0,
    channel: str = "tau",
    seed: int = 0,
) -> Identification:
    """Least-squares θ̂ from the experiment with noise on one channel (see module doc)."""
    if channel not in CHANNELS:
        raise ValueError(f"channel {channel!r}; allowed: {', '.join(CHANNELS)}")
    theta, y_kernel, t_kernel, relations = _form(model, form)
    p = data.params
    rng = np.random.default_rng(seed)
    noisy = {"q": data.q, "qd": data.qd, "qdd": data.qdd, "tau": data.tau}
    if noise > 0:
        x = noisy[channel]
        rms = np.sqrt(np.mean(x**2, axis=0))
        noisy[channel] = x + noise * rms * rng.standard_normal(x.shape)
    M, n = data.q.shape
    Y = y_kernel(noisy["q"], noisy["qd"], noisy["qdd"], p)["Y"]  # (M, n, P)
    W = Y.reshape(M * n, -1)
    b = noisy["tau"].reshape(-1)
    true = t_kernel(p)["theta"][..., 0]
    # rank and null space with unit-norm columns (the θ_j differ by orders of magnitude)
    norms = np.linalg.norm(W, axis=0)
    norms[norms == 0] = 1.0
    U, s, Vt = np.linalg.svd(W / norms, full_matrices=False)
    tol = max(W.shape) * np.finfo(float).eps * 1e3 * (s[0] if len(s) else 1.0)
    rank = int(np.sum(s > tol))
    estimate = (Vt[:rank].T @ ((U[:, :rank].T @ b) / s[:rank])) / norms  # minimum norm (scaled)
    null = Vt[rank:]  # rows span the null space (scaled coordinates)
    identifiable = np.all(np.abs(null) < 1e-6, axis=0) if len(null) else np.ones(len(true), bool)
    r = W @ estimate - b
    dof = max(1, M * n - rank)
    sigma2 = float(r @ r) / dof
    cov_scaled = (Vt[:rank].T / s[:rank] ** 2) @ Vt[:rank]
    std = np.sqrt(np.maximum(np.diag(cov_scaled) * sigma2, 0.0)) / norms
    std = np.where(identifiable, std, np.inf)
    return Identification(
        form=form,
        theta=theta,
        true=true,
        estimate=estimate,
        std_error=std,
        identifiable=identifiable,
        rank=rank,
        singular_values=s,
        residual_rms=float(np.sqrt(np.mean(r**2))),
        relative_residual=float(np.linalg.norm(r) / max(float(np.linalg.norm(b)), 1e-300)),
        tau_measured=noisy["tau"],
        tau_fit=(W @ estimate).reshape(M, n),
        relations=relations,
    )
