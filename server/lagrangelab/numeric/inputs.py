"""Inputs that a lesson's sliders drive: time functions and controllers.

An input returns the physical inputs ``u`` (one per ``spec.inputs``) at ``(t, q, q̇)``;
the simulation applies the generalized forces ``τ = B(q) u``.

Time functions (per input): ``constant``, ``step`` (0 before ``t0``), ``ramp``
(``slope (t − t0)``), ``sine`` (``offset + amplitude sin(2π f t + phase)``).

Controllers (set point ``target``, gains per coordinate):

* ``pd``: τ = K_p (q* − q) − K_d q̇
* ``pd_gravity``: τ = K_p (q* − q) − K_d q̇ + g(q) (exact gravity compensation)
* ``computed_torque``: τ = D(q)(K_p e − K_d q̇) + C(q, q̇) q̇ + g(q)
* ``lqr``: u = −K (x − x*), K from the continuous Riccati equation of the symbolic
  linearization about the equilibrium q* (the cart-pole upright), x = (q, q̇).

The first three need the inputs to *be* the generalized forces (B = I); ``lqr`` works
through B. A controller's output is saturated to the inputs' declared ranges (a motor
cannot push harder than it can; ``saturate: false`` turns that off), and ``lqr`` measures
angle errors the short way round (a pole that has turned over once is upright again).

>>> import numpy as np, lagrangelab as ll
>>> model = ll.compile(ll.derive(ll.load_system("planar_elbow"), cache=False))
>>> ctrl = make_input(model, {"type": "pd_gravity", "kp": 50, "kd": 10, "target": [0.5, 0]})
>>> q = np.array([0.5, 0.0])
>>> bool(np.allclose(ctrl(0.0, q, np.zeros(2)), model.gravity(q)))
True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import sympy as sp

if TYPE_CHECKING:
    from .model import CompiledModel, Params

__all__ = ["INPUT_TYPES", "InputError", "make_input"]

TIME_FUNCTIONS = ("none", "constant", "step", "ramp", "sine")
CONTROLLERS = ("pd", "pd_gravity", "computed_torque", "lqr")
INPUT_TYPES = TIME_FUNCTIONS + CONTROLLERS


INPUT_LIMIT = 1e9
"""Every number of an input description is finite and at most this in size (forces,
gains, times, frequencies alike): wide, but nothing downstream overflows a double."""


MIN_R = 1e-6


class InputError(ValueError):
    """An input description is malformed; ``field`` names the offending key."""

    def __init__(self, field: str, message: str):
        super().__init__(message)
        self.field = field


def _out_of_range(key: str, what: str) -> InputError:
    return InputError(
        key, f"'{key}' must be {what} in [{-INPUT_LIMIT:g}, {INPUT_LIMIT:g}] (finite)"
    )


def _vector(
    cfg: Mapping[str, Any], key: str, size: int, default: float | None = None
) -> np.ndarray:
    if key not in cfg:
        if default is None:
            raise InputError(key, f"'{key}' is required")
        return np.full(size, float(default))
    raw = cfg[key]
    try:
        scalar = np.isscalar(raw)  # a number, or text such as "2.5"
        arr = np.full(size, float(raw)) if scalar else np.asarray(raw, float)
    except OverflowError:  # an integer too large for a float
        raise _out_of_range(key, f"a number or a list of {size} numbers") from None
    except (TypeError, ValueError):
        raise InputError(key, f"'{key}' must be a number or a list of {size} numbers") from None
    if arr.shape != (size,):
        raise InputError(key, f"'{key}' must be a number or a list of {size} numbers")
    if not np.all(np.isfinite(arr) & (np.abs(arr) <= INPUT_LIMIT)):
        raise _out_of_range(key, f"a number or a list of {size} numbers")
    return arr


def _scalar(cfg: Mapping[str, Any], key: str, default: float) -> float:
    try:
        v = float(cfg.get(key, default))
    except OverflowError:
        raise _out_of_range(key, "a number") from None
    except (TypeError, ValueError):
        raise InputError(key, f"'{key}' must be a number") from None
    if not (np.isfinite(v) and abs(v) <= INPUT_LIMIT):
        raise _out_of_range(key, "a number")
    return v


class _Input:
    """Base: ``u = input(t, q, qd)`` (physical inputs, shape (m,))."""

    kind = "none"
    uses_state = False

    def __init__(self, model: CompiledModel, params: np.ndarray) -> None:
        self.model, self.params, self.m = model, params, len(model.input_names)

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.zeros(self.m)


class _TimeFunction(_Input):
    def __init__(self, model: CompiledModel, params: np.ndarray, cfg: Mapping[str, Any]) -> None:
        super().__init__(model, params)
        self.kind = cfg.get("type", "none")
        m = self.m
        if self.kind == "constant":
            self.values = _vector(cfg, "values", m)
        elif self.kind == "step":
            self.values = _vector(cfg, "values", m)
            self.t0 = _scalar(cfg, "t0", 0.0)
        elif self.kind == "ramp":
            self.slope = _vector(cfg, "slope", m)
            self.t0 = _scalar(cfg, "t0", 0.0)
        elif self.kind == "sine":
            self.amplitude = _vector(cfg, "amplitude", m)
            self.offset = _vector(cfg, "offset", m, 0.0)
            self.frequency = _scalar(cfg, "frequency", 1.0)
            self.phase = _scalar(cfg, "phase", 0.0)

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        k = self.kind
        if k == "constant":
            return self.values
        if k == "step":
            return self.values if t >= self.t0 else np.zeros(self.m)
        if k == "ramp":
            ramp: np.ndarray = self.slope * max(0.0, t - self.t0)
            return ramp
        if k == "sine":
            w = 2 * np.pi * self.frequency
            u: np.ndarray = self.offset + self.amplitude * np.sin(w * t + self.phase)
            return u
        return np.zeros(self.m)


def _fully_actuated(model: CompiledModel) -> bool:
    B = sp.Matrix(model.der.input_matrix)
    return bool(B.shape == (model.n, model.n) and B == sp.eye(model.n))


class _Controller(_Input):
    """A feedback law ``law(t, q, q̇)``, saturated to the inputs' ranges."""

    uses_state = True

    def __init__(self, model: CompiledModel, params: np.ndarray, cfg: Mapping[str, Any]) -> None:
        super().__init__(model, params)
        inputs = model.der.spec.inputs
        saturate = cfg.get("saturate", True)
        if not isinstance(saturate, bool):
            raise InputError("saturate", "'saturate' is true or false")
        self.lo = np.array([i.min for i in inputs], float) if saturate else None
        self.hi = np.array([i.max for i in inputs], float) if saturate else None

    # every controller overrides it
    def law(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        u = self.law(t, q, qd)
        return u if self.lo is None else np.clip(u, self.lo, self.hi)


class _Joint(_Controller):
    def __init__(self, model: CompiledModel, params: np.ndarray, cfg: Mapping[str, Any]) -> None:
        super().__init__(model, params, cfg)
        self.kind = cfg["type"]
        if not _fully_actuated(model):
            raise InputError(
                "type",
                f"controller '{self.kind}' needs a fully actuated system whose inputs are "
                f"its generalized forces (B = I); {model.system_id} is not — use 'lqr' or a "
                "time function",
            )
        n = model.n
        self.kp = _vector(cfg, "kp", n, 25.0)
        self.kd = _vector(cfg, "kd", n, 10.0)
        self.target = _vector(cfg, "target", n, 0.0)
        if np.any(self.kp < 0) or np.any(self.kd < 0):
            raise InputError("kp", "gains kp and kd must be ≥ 0")

    def law(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        e = self.target - q
        pd: np.ndarray = self.kp * e - self.kd * qd
        if self.kind == "pd":
            return pd
        if self.kind == "pd_gravity":
            with_gravity: np.ndarray = pd + self.model.gravity(q, self.params)
            return with_gravity
        D = self.model.mass_matrix(q, self.params)
        u: np.ndarray = D @ (self.kp * e - self.kd * qd) + self.model.bias(q, qd, self.params)
        return u


class _LQR(_Controller):
    """u = −K (x − x*) about an equilibrium of g(q*) = B(q*) u* with u* = 0."""

    kind = "lqr"

    def __init__(self, model: CompiledModel, params: np.ndarray, cfg: Mapping[str, Any]) -> None:
        super().__init__(model, params, cfg)
        self.angles = np.array([c.unit == "rad" for c in model.der.spec.coordinates])
        from scipy.linalg import solve_continuous_are

        n, m = model.n, self.m
        if m == 0:
            raise InputError("type", f"{model.system_id} has no inputs to control")
        self.target = _vector(cfg, "target", n, 0.0)
        Qd = _vector(cfg, "Q", 2 * n, 1.0)
        Rd = _vector(cfg, "R", m, 1.0)
        if np.any(Qd < 0):
            raise InputError("Q", "LQR weights Q must be ≥ 0")
        if np.any(Rd < MIN_R):
            # a tinier R leaves the Riccati equation too ill-conditioned to solve
            raise InputError("R", f"LQR weights R must be in [{MIN_R:g}, {INPUT_LIMIT:g}]")
        A, Bl = linearize(model, self.target, params)
        try:
            P = solve_continuous_are(A, Bl, np.diag(Qd), np.diag(Rd))
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise InputError("target", f"no stabilizing LQR gain about this state: {exc}") from exc
        self.K = np.linalg.solve(np.diag(Rd), Bl.T @ P)
        self.A, self.B = A, Bl

    def law(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        e = q - self.target
        if len(self.angles) == len(e):  # the short way round: θ − θ* in (−π, π]
            e = np.where(self.angles, (e + np.pi) % (2 * np.pi) - np.pi, e)
        u: np.ndarray = -self.K @ np.concatenate([e, qd])
        return u


def linearize(
    model: CompiledModel, q_eq: np.ndarray, params: Params
) -> tuple[np.ndarray, np.ndarray]:
    """A, B of ẋ = A x + B u about (q*, 0) from the symbolic ∂g/∂q (C q̇ is 2nd order).

    Beyond the natural form the whole bias h is linearized: a damper and a gyroscopic
    G q̇ are first order in q̇ (A's lower right block −D⁻¹ ∂h/∂q̇), and a rate-free T₀
    adds −∂²T₀/∂q² to the stiffness.
    """
    p = model.params_array(params)
    D = model.mass_matrix(q_eq, p)
    Bq = model.input_matrix(q_eq, p)
    n = model.n
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    if model.natural_form:
        A[n:, :n] = -np.linalg.solve(D, model.gravity_jacobian(q_eq, p))
    else:
        dh_dq, dh_dv = model.bias_jacobians(q_eq, p)
        A[n:, :n] = -np.linalg.solve(D, dh_dq)
        A[n:, n:] = -np.linalg.solve(D, dh_dv)
    Bl = np.zeros((2 * n, Bq.shape[1]))
    Bl[n:] = np.linalg.solve(D, Bq)
    return A, Bl


def make_input(
    model: CompiledModel, cfg: Mapping[str, Any] | None, params: Params = None
) -> _Input:
    """Build an input from its description (see module doc); raises InputError."""
    p = model.params_array(params)
    if not cfg:
        return _Input(model, p)
    kind = cfg.get("type", "none")
    if kind not in INPUT_TYPES:
        raise InputError("type", f"unknown input type {kind!r}; allowed: {', '.join(INPUT_TYPES)}")
    if kind in TIME_FUNCTIONS:
        return _TimeFunction(model, p, cfg)
    if kind == "lqr":
        return _LQR(model, p, cfg)
    return _Joint(model, p, cfg)
