"""Simulate a compiled model: ``simulate(model, q0, qd0, duration, dt, …) → Trajectory``.

The state is (q, q̇); the acceleration is the forward dynamics with the generalized forces
``τ = B(q) u(t, q, q̇)``. Samples are returned at most every ``duration / max_samples``
seconds (physics always runs at ``dt``; the last step is shorter when ``duration`` is not
a multiple of it). A run that blows up — a non-finite state, an overflow, a singular D, or
energy growing by more than 10 % without any input — stops and returns what it has, with
a ``warning``; it never raises for a numerical failure. Only an initial state whose energy
itself overflows a double raises (a ``ValueError``: there is no first sample to return).

A system that names the time t (a driven support, ``model.timed``) is integrated with every
stage at its own time, from t = 0; its ``power`` and ``work`` include the drive's −∂L/∂t, so
that ``energy − energy[0] = work`` balances the Jacobi integral h = T₂ − T₀ + V, which the
drive changes (``work`` is the trapezoid rule over the samples: sample finely enough for a
fast drive), and the blow-up check watches the energy beyond that work.

>>> import numpy as np, lagrangelab as ll
>>> model = ll.compile(ll.derive(ll.load_system("inverted_pendulum"), cache=False))
>>> tr = simulate(model, [3.1], [0.0], duration=1.0, dt=1e-3)
>>> tr.q.shape, tr.warning
((1001, 1), None)
>>> E = tr.kinetic_energy + tr.potential_energy
>>> bool(abs(E[-1] - E[0]) < 1e-9)
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from .inputs import make_input
from .integrators import INTEGRATORS, dopri45, midpoint_step, rk4_step
from .model import CompiledModel, Params, SingularMassMatrix

__all__ = ["Trajectory", "simulate"]

MAX_STEPS = 2_000_000


@dataclass(frozen=True)
class Trajectory:
    """Sampled motion: arrays with one row per sample time ``t``."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    kinetic_energy: np.ndarray
    potential_energy: np.ndarray
    power: np.ndarray
    work: np.ndarray
    u: np.ndarray
    integrator: str
    dt: float
    warning: str | None = None

    @property
    def energy(self) -> np.ndarray:
        E: np.ndarray = self.kinetic_energy + self.potential_energy
        return E

    def energy_drift(self) -> float:
        """max |E − E₀ − W| / max(|E₀|, max T): the relative energy balance error."""
        E = self.energy - self.work
        scale = max(abs(self.energy[0]), float(np.max(np.abs(self.kinetic_energy))), 1e-12)
        return float(np.max(np.abs(E - E[0])) / scale)


def simulate(
    model: CompiledModel,
    q0: npt.ArrayLike,
    qd0: npt.ArrayLike,
    duration: float,
    dt: float = 1e-3,
    params: Params = None,
    integrator: str = "rk4",
    input: Mapping[str, Any] | None = None,
    *,
    max_samples: int = 5000,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    progress: Callable[[float], None] | None = None,
) -> Trajectory:
    """Integrate from (q0, q̇0) for ``duration`` seconds (see module doc)."""
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; allowed: {', '.join(INTEGRATORS)}")
    p = model.params_array(params)
    ctrl = make_input(model, input, p)
    n, nq = model.n, model.nq
    q = np.asarray(q0, float).copy()
    v = np.asarray(qd0, float).copy()
    steps = max(1, math.ceil(round(duration / dt, 9)))
    if steps > MAX_STEPS:
        raise ValueError(f"duration / dt = {steps} steps exceeds the cap of {MAX_STEPS}")
    every = max(1, math.ceil(steps / max(1, max_samples - 1)))
    dt_user = dt
    if integrator == "rk45":  # adaptive: step from sample to sample
        dt, steps, every = dt * every, math.ceil(round(steps / every, 9)), 1
    # free body: q̇ = J(q) ξ and the quaternion is renormalised after every step
    rate: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    if model.has_pose_map:
        rate = lambda qq, vv: model.position_rate(qq, vv, p)  # noqa: E731
    renorm = model.normalize if model.has_pose_map else None
    no_input = not input or input.get("type", "none") == "none"

    B_const = model.input_matrix(q, p) if model.constant_input_matrix else None

    def tau_of(t: float, qq: np.ndarray, vv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = ctrl(t, qq, vv)
        if not model.input_names:
            return np.zeros(n), u
        B = B_const if B_const is not None else model.input_matrix(qq, p, t=t)
        return B @ u, u

    def f(t: float, x: np.ndarray) -> np.ndarray:
        qq, vv = x[:nq], x[nq:]
        tau, _ = tau_of(t, qq, vv)
        a = model.forward_dynamics(qq, vv, tau, p, t=t)  # a driven system's stage time
        return np.concatenate([rate(qq, vv) if rate else vv, a])

    def f_hamilton(t: float, z: np.ndarray) -> np.ndarray:
        # z = (q, p_mom), p_mom = D(q) q̇; ṗ = ∂L/∂q + τ
        qq, mom = z[:nq], z[nq:]
        D = model.mass_matrix(qq, p)
        vv = np.linalg.solve(D, mom)
        tau, _ = tau_of(t, qq, vv)
        return np.concatenate([vv, model.dL_dq(qq, vv, p) + tau])

    ts: list[float] = []
    qs: list[np.ndarray] = []
    vs: list[np.ndarray] = []
    us: list[np.ndarray] = []
    Ts: list[float] = []
    Vs: list[float] = []
    Ps: list[float] = []
    Ws: list[float] = [0.0]
    T_max = [-math.inf]

    def record(t: float) -> bool:
        """Append the sample at t; False (and nothing appended) where T, V or the power
        overflow: the state is finite but too large for its energy to be."""
        try:
            with np.errstate(over="raise", invalid="raise"):
                T, V = model.energies(q, v, p, t=t)
                tau, u = tau_of(t, q, v)
                P = float(tau @ v)  # the inputs' power, less what the dampers dissipate
                if model.dissipates:
                    P -= float(model.dissipated_power(q, v, p))
                if model.timed:  # and the drive's, −∂L/∂t, on the Jacobi integral
                    P += float(model.drive_power(q, v, p, t=t))
        except (ArithmeticError, ValueError):  # math's overflow and domain errors too
            return False
        if not (math.isfinite(T) and math.isfinite(V) and math.isfinite(P)):
            return False
        ts.append(t)
        qs.append(q.copy())
        vs.append(v.copy())
        us.append(np.asarray(u, float).copy())
        if ts[:-1]:  # the work so far, by the trapezoid rule over the samples
            Ws.append(Ws[-1] + (ts[-1] - ts[-2]) * (Ps[-1] + P) / 2)
        Ts.append(float(T))
        Vs.append(float(V))
        Ps.append(P)
        T_max[0] = max(T_max[0], float(T))  # kept, not recomputed: max(Ts) is O(samples)
        return True

    def energy_warning(t: float) -> str | None:
        """A conservative run whose energy grew by > 10 % has gone unstable; a driven one
        whose energy grew by > 10 % more than the drive's work."""
        E, scale = Ts[-1] + Vs[-1], max(abs(E0), T_max[0], 1e-9)
        gain = E - E0 - (Ws[-1] if model.timed else 0.0)
        if gain <= 0.1 * scale:
            return None
        return (
            f"stopped at t = {t:.4g} s: the energy grew by {gain / scale:.0%} "
            + ("more than the drive's work" if model.timed else "without any input")
            + " — the motion is too fast for this dt; reduce dt or use 'rk45'"
        )

    if integrator == "midpoint" and rate is not None:
        raise ValueError("the midpoint integrator needs q̇ = v (not free_body)")
    if integrator == "midpoint" and not model.natural_form:
        raise ValueError(model.MIDPOINT_REFUSAL)
    warning = None
    if not record(0.0):
        raise ValueError(
            "the initial state is too large: its energy is not a finite double "
            f"(|q0| = {np.abs(q).max():g}, |qd0| = {np.abs(v).max():g})"
        )
    E0 = Ts[0] + Vs[0]
    blown = "the state became non-finite (blow-up)"
    too_large = "the state became too large for its energy to be finite (blow-up)"
    h_adapt = None
    t = 0.0
    # Fast path: a whole run of RK4 steps inside C when the input u is constant. The C code
    # evaluates τ = B(q) u at every stage, as f does: B moves with q (the inverted
    # pendulum's τ = −f l cos θ), so τ is not constant even where u is.
    c = model.c if integrator == "rk4" and not model.has_pose_map else None
    const_u = no_input or (input is not None and input.get("type") == "constant")
    if c is not None and const_u:
        lib = c  # (named again so that the closure below sees it is not None)
        u_c = np.asarray(ctrl(0.0, q, v), float)
        h_last = duration - (steps - 1) * dt  # ≤ dt, as the Python loop's last step

        def run(
            q: np.ndarray, v: np.ndarray, count: int, last: bool, t0: float
        ) -> tuple[np.ndarray, np.ndarray, float] | None:
            """``count`` steps of dt from the time t0, the last of them h_last if ``last``
            (a driven system's C code reads t0 as its last parameter)."""
            n_full = count - 1 if last else count
            res = lib.rk4(q, v, model.params_at(p, t0) if model.timed else p, dt, n_full, u=u_c)
            if res is not None and last:
                pt = model.params_at(p, t0 + n_full * dt)
                res = lib.rk4(res[0], res[1], pt, h_last, 1, u=u_c)
            return res

        k = 0
        while k < steps:
            m = min(every, steps - k)
            res = run(q, v, m, k + m == steps, k * dt)
            if res is None:
                warning = f"stopped at t = {k * dt:.4g} s: D(q) became singular"
                break
            q, v, _ = res
            k += m
            t = k * dt if k < steps else duration
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
                warning = f"stopped at t = {t:.4g} s: {blown}"
                break
            if not record(t):
                warning = f"stopped at t = {t:.4g} s: {too_large}"
                break
            warning = energy_warning(t) if no_input else None
            if warning:
                break
            if progress is not None:
                progress(k / steps)
        steps = 0  # skip the Python loop
    for k in range(1, steps + 1):
        t_next = min(k * dt, duration) if k < steps else duration
        h = t_next - t
        try:
            with np.errstate(over="raise", invalid="raise"):
                if integrator == "rk4":
                    x = rk4_step(f, t, np.concatenate([q, v]), h)
                    q, v = x[:nq], x[nq:]
                elif integrator == "rk45":
                    x, h_adapt = dopri45(
                        f, t, np.concatenate([q, v]), t_next, rtol=rtol, atol=atol, h=h_adapt
                    )
                    q, v = x[:nq], x[nq:]
                else:
                    z = np.concatenate([q, model.mass_matrix(q, p) @ v])
                    z = midpoint_step(f_hamilton, t, z, h)
                    q = z[:nq]
                    v = np.linalg.solve(model.mass_matrix(q, p), z[nq:])
        except (SingularMassMatrix, np.linalg.LinAlgError) as exc:
            warning = f"stopped at t = {t:.4g} s: {exc}"
            break
        except (ArithmeticError, ValueError) as exc:  # numpy's and math's overflow, domain
            warning = f"stopped at t = {t:.4g} s: {too_large} ({exc})"
            break
        if renorm is not None:
            q = renorm(q)
        t = t_next
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            warning = f"stopped at t = {t:.4g} s: {blown}"
            break
        if k % every == 0 or k == steps:
            if not record(t):
                warning = f"stopped at t = {t:.4g} s: {too_large}"
                break
            warning = energy_warning(t) if no_input else None
            if warning:
                break
            if progress is not None:
                progress(k / steps)
    P = np.array(Ps)
    tt = np.array(ts)
    work = np.concatenate([[0.0], np.cumsum(np.diff(tt) * (P[1:] + P[:-1]) / 2)])
    return Trajectory(
        t=tt,
        q=np.array(qs),
        qd=np.array(vs),
        kinetic_energy=np.array(Ts),
        potential_energy=np.array(Vs),
        power=P,
        work=work,
        u=np.array(us).reshape(len(ts), -1),
        integrator=integrator,
        dt=dt_user,
        warning=warning,
    )
