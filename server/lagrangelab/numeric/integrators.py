"""Time integrators for ``ẋ = f(t, x)`` and for the Hamiltonian form of Lagrange's equations.

* ``rk4`` — classical fixed-step Runge–Kutta, 4th order. Energy error O(h⁴) per unit time,
  but it drifts secularly.
* ``midpoint`` — implicit midpoint rule on (q, p), p = D(q) q̇ = ∂L/∂q̇:
  ``z₁ = z₀ + h f((z₀ + z₁)/2)``. It is symplectic, so the energy error of a conservative
  system stays bounded for all time instead of drifting (Hairer, Lubich & Wanner, GNI VI.3);
  second order. Solved by fixed-point iteration to 1e-13.
* ``rk45`` — adaptive Dormand–Prince 5(4) with error control ``rtol``, ``atol``
  (Hairer, Nørsett & Wanner I.II.5), FSAL.

>>> import numpy as np
>>> f = lambda t, x: np.array([x[1], -x[0]])          # harmonic oscillator
>>> x = np.array([1.0, 0.0])
>>> for _ in range(1000): x = rk4_step(f, 0.0, x, 2 * np.pi / 1000)
>>> bool(np.allclose(x, [1.0, 0.0], atol=1e-10))
True
>>> x1, _ = dopri45(f, 0.0, np.array([1.0, 0.0]), np.pi, rtol=1e-10, atol=1e-12)
>>> bool(np.allclose(x1, [-1.0, 0.0], atol=1e-8))
True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["INTEGRATORS", "dopri45", "midpoint_step", "rk4_step"]

INTEGRATORS = ("rk4", "midpoint", "rk45")

Rhs = Callable[[float, np.ndarray], np.ndarray]


def rk4_step(f: Rhs, t: float, x: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge–Kutta step."""
    k1 = f(t, x)
    k2 = f(t + h / 2, x + h / 2 * k1)
    k3 = f(t + h / 2, x + h / 2 * k2)
    k4 = f(t + h, x + h * k3)
    x1: np.ndarray = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x1


def midpoint_step(
    f: Rhs, t: float, z: np.ndarray, h: float, *, tol: float = 1e-13, max_iter: int = 60
) -> np.ndarray:
    """Implicit midpoint ``z₁ = z₀ + h f(t + h/2, (z₀ + z₁)/2)``, by fixed-point iteration.

    Raises ``FloatingPointError`` when the iteration does not converge (step too large).
    """
    z1 = z + h * f(t, z)  # explicit Euler predictor
    for _ in range(max_iter):
        z_new: np.ndarray = z + h * f(t + h / 2, (z + z1) / 2)
        err = np.max(np.abs(z_new - z1)) / (1.0 + np.max(np.abs(z_new)))
        z1 = z_new
        if err < tol:
            return z1
    raise FloatingPointError("implicit midpoint iteration did not converge; reduce dt")


# Dormand–Prince 5(4) tableau
_C = np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1, 1])
_A = [
    [],
    [1 / 5],
    [3 / 40, 9 / 40],
    [44 / 45, -56 / 15, 32 / 9],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
]
_B5 = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_B4 = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


def dopri45(
    f: Rhs,
    t0: float,
    x0: np.ndarray,
    t1: float,
    *,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    h: float | None = None,
    h_max: float = np.inf,
    max_steps: int = 1_000_000,
) -> tuple[np.ndarray, float]:
    """Integrate from t0 to t1 adaptively; returns ``(x(t1), last step size)``."""
    t, x = t0, np.asarray(x0, float)
    span = t1 - t0
    if span <= 0:
        return x, h or 0.0
    h = min(h or span / 100, span, h_max)
    k: list[np.ndarray] = [f(t, x)] * 7  # stages 1 … 6 are written before they are read
    for _ in range(max_steps):
        h = min(h, t1 - t)
        for s in range(1, 7):
            xs = x + h * sum(a * k[j] for j, a in enumerate(_A[s]) if a)
            k[s] = f(t + _C[s] * h, xs)
        x5 = xs  # row 6 of A is b5: the FSAL stage point is the 5th-order solution
        x4 = x + h * sum(b * kk for b, kk in zip(_B4, k, strict=True) if b)
        scale = atol + rtol * np.maximum(np.abs(x), np.abs(x5))
        err = np.sqrt(np.mean(((x5 - x4) / scale) ** 2))
        if not np.isfinite(err):
            raise FloatingPointError("non-finite state in the adaptive integrator")
        if err <= 1.0:
            t, x = t + h, x5
            k[0] = k[6]
            if t >= t1 - 1e-15 * max(1.0, abs(t1)):
                return x, h
        factor = 0.9 * err ** (-1 / 5) if err > 0 else 5.0
        h = min(h * min(5.0, max(0.2, factor)), h_max)
        if h < 1e-14 * max(1.0, abs(t)):
            raise FloatingPointError("adaptive step size underflow: the motion is too stiff")
    raise FloatingPointError("adaptive integrator exceeded its step budget")
