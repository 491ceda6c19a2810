"""The derivation checked along the running motion: the Euler–Lagrange residual.

A session's integrator steps ``q̈ = D⁻¹(τ − C q̇ − g)`` (the compiled forward dynamics).
Here the derived equation ``D(q) q̈ + C(q, q̇) q̇ + g(q) = τ`` (Spong 6.3.12) is evaluated on
what the integrator produced, by another road, so that the student sees the derivation
hold while the system moves:

* q̈ is not the integrator's: it is the finite difference of the integrator's own velocity
  samples over one display frame, ``(q̇₁ − q̇₀)/Δt`` — the mean acceleration over the frame,
  which equals q̈ at the frame's midpoint to O(Δt²) — and the equation is evaluated at the
  midpoint state ``((q₀ + q₁)/2, (q̇₀ + q̇₁)/2)``. A q̈ from the same forward dynamics
  would make the residual zero by construction whatever the model; this one measures
  whether the motion the integrator made satisfies the derived equation.
* D, C and g are the separate kernels of the derivation (C from its Christoffel symbols),
  not the fused ``dynamics`` kernel or the C code the integrator calls.

The residual is reported with the size of the terms it balances, ``|D q̈| + |C q̇| + |g|
+ |τ|``: relative to it, a correct model stays near the discretisation error (~1e-4 at
60 Hz frames), a perturbed one is off by its perturbation.

>>> import lagrangelab as ll, numpy as np
>>> from lagrangelab.simulation.session import Session
>>> model = ll.compile(ll.derive(ll.load_system("inverted_pendulum")))
>>> s = Session("demo", model, q0=[0.3])
>>> moved = s.advance(1 / 60)
>>> q0, v0, t0 = s.q.copy(), s.v.copy(), s.t
>>> moved = s.advance(1 / 60)       # one display frame of the integrator's 1 ms steps
>>> r = euler_lagrange_residual(model, s.p, q0, v0, s.q, s.v, s.t - t0, np.zeros(1))
>>> bool(r["relative"] < 1e-3), bool(r["scale"] > 1)
(True, True)
"""

from __future__ import annotations

import numpy as np

from ..numeric.model import CompiledModel

__all__ = ["checks_derivation", "euler_lagrange_residual"]


def checks_derivation(model: CompiledModel) -> bool:
    """Whether the residual is defined for this model: the natural form ``D q̈ + C q̇ + g
    = τ`` with no damper and no quaternion (a free body's Newton–Euler form is another
    equation; a damper's ∂R/∂q̇ and the terms of T linear in q̇ are not in D, C, g)."""
    return model.natural_form and not model.has_pose_map


def euler_lagrange_residual(
    model: CompiledModel,
    p: np.ndarray,
    q0: np.ndarray,
    v0: np.ndarray,
    q1: np.ndarray,
    v1: np.ndarray,
    dt: float,
    tau: np.ndarray,
) -> dict[str, float]:
    """``|D q̈ + C q̇ + g − τ|`` at the midpoint of two integrator states ``dt`` apart, with
    q̈ = (q̇₁ − q̇₀)/dt (see the module doc); ``tau`` the generalized forces over the step.
    Returns ``{"residual": |r| (N m or N), "scale": the terms' size, "relative": their
    ratio}``."""
    q = (np.asarray(q0, float) + np.asarray(q1, float)) / 2
    v = (np.asarray(v0, float) + np.asarray(v1, float)) / 2
    a = (np.asarray(v1, float) - np.asarray(v0, float)) / dt
    D_a = model.mass_matrix(q, p) @ a
    C_v = model.coriolis_matrix(q, v, p) @ v
    g = model.gravity(q, p)
    r = D_a + C_v + g - tau
    scale = sum(float(np.linalg.norm(x)) for x in (D_a, C_v, g, tau))
    residual = float(np.linalg.norm(r))
    return {"residual": residual, "scale": scale, "relative": residual / max(scale, 1e-12)}
