"""A constant physical input u through an input map B(q) that moves with the coordinates.

The generalized forces are ``τ = B(q) u`` (DESIGN.md, "Symbolic conventions"): for the
inverted pendulum pushed sideways by a constant force f, ``τ = −f l cos θ`` turns with the
pendulum. The compiled RK4 (the fast path of ``simulate`` and of the live sessions, alone
and batched) must evaluate B at every stage, as the adaptive integrator and an independent
``scipy`` integration do; holding ``B(q₀) u`` for the run sent the pendulum from θ = 0.3
through −23 rad in 3 s where the true motion ends near −5.

The systems are every registered one (built-in and lesson YAML) whose derived input map
depends on q; the kernel check runs on every system with the compiled path.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import lagrangelab as ll
from lagrangelab.numeric.integrators import rk4_step
from lagrangelab.numeric.simulate import simulate
from lagrangelab.simulation.manager import SessionManager
from lagrangelab.simulation.session import Session
from lagrangelab.systems import system_ids

ALL_IDS = system_ids()


@pytest.fixture(scope="module")
def models():
    cache: dict = {}

    def get(system_id: str):
        if system_id not in cache:
            cache[system_id] = ll.compile(ll.derive(ll.load_system(system_id)))
        return cache[system_id]

    return get


def _moving_b(model) -> bool:
    return bool(model.der.input_matrix.free_symbols & set(model.der.q))


def _compiled(models, system_id):
    """The model of a system whose B depends on q and that has the C fast path."""
    model = models(system_id)
    if not _moving_b(model):
        pytest.skip(f"{system_id}: B does not depend on q")
    if model.c is None:
        pytest.skip("no C compiler: the fast path does not exist")
    return model


def _push(model) -> tuple[np.ndarray, np.ndarray]:
    """A start q₀ off any symmetry and a constant u of alternating signs, each input
    scaled so that it accelerates the system at rest by 20/m (rad or m)/s² at most: the
    inputs together move it about as fast as gravity does (the fingers' tip forces at a
    fifth of their range would spin their 30 g links at thousands of rad/s)."""
    p = model.params_array(None)
    q0 = np.linspace(0.2, 0.5, model.nq)
    a = np.linalg.solve(model.mass_matrix(q0, p), model.input_matrix(q0, p))  # D⁻¹B
    m = a.shape[1]
    return q0, np.array([(-1.0) ** j * 20.0 / m / np.abs(a[:, j]).max() for j in range(m)])


def _reference(model, q0, u, duration):
    """(q, q̇) at ``duration`` by scipy's DOP853 on the forward dynamics, τ = B(q) u
    recomputed at every evaluation: an integration independent of ours."""
    p, nq = model.params_array(None), model.nq

    def f(_t, x):
        q, v = x[:nq], x[nq:]
        return np.concatenate([v, model.forward_dynamics(q, v, model.input_matrix(q, p) @ u, p)])

    x0 = np.concatenate([q0, np.zeros(model.n)])
    sol = solve_ivp(f, (0.0, duration), x0, method="DOP853", rtol=1e-12, atol=1e-12)
    assert sol.success, sol.message
    return sol.y[:nq, -1], sol.y[nq:, -1]


def test_some_registered_system_has_a_moving_input_map(models):
    """The parametrized checks below are not all skipped: the registry has such systems."""
    assert any(_moving_b(models(s)) for s in ALL_IDS)


@pytest.mark.parametrize("system_id", ALL_IDS)
def test_constant_input_rk4_agrees_with_rk45_and_scipy(models, system_id):
    model = _compiled(models, system_id)
    q0, u = _push(model)
    cfg = {"type": "constant", "values": u.tolist()}
    duration = 1.0
    # a fine step: the fingers swing at 60 rad/s, and RK4's own error stays below 1e-9
    fast = simulate(model, q0, np.zeros(model.n), duration, dt=1e-4, input=cfg)
    adaptive = simulate(
        model,
        q0,
        np.zeros(model.n),
        duration,
        integrator="rk45",
        rtol=1e-10,
        atol=1e-12,
        input=cfg,
    )
    q_ref, v_ref = _reference(model, q0, u, duration)
    assert fast.warning is None and adaptive.warning is None, (fast.warning, adaptive.warning)
    assert fast.t[-1] == adaptive.t[-1] == duration
    # the input matters: without it the system ends elsewhere
    unforced = simulate(model, q0, np.zeros(model.n), duration, dt=1e-4)
    assert np.abs(unforced.q[-1] - q_ref).max() > 0.1
    np.testing.assert_allclose(adaptive.q[-1], q_ref, atol=1e-8)
    np.testing.assert_allclose(fast.q[-1], q_ref, atol=1e-7)
    np.testing.assert_allclose(fast.qd[-1], v_ref, atol=1e-6)
    # the energy balance E − E₀ = W holds with the input's work along the true motion
    assert fast.energy_drift() < 1e-5, fast.energy_drift()


def test_inverted_pendulum_pushed_sideways_for_three_seconds(models):
    """The case of the report: θ₀ = 0.3, f = 5 N, 3 s (θ ≈ −5.0 rad, not −23)."""
    model = models("inverted_pendulum")
    cfg = {"type": "constant", "values": [5.0]}
    fast = simulate(model, [0.3], [0.0], 3.0, input=cfg)
    q_ref, _ = _reference(model, np.array([0.3]), np.array([5.0]), 3.0)
    assert abs(q_ref[0] + 5.0) < 0.01  # the true motion (independent of our integrators)
    assert abs(fast.q[-1, 0] - q_ref[0]) < 1e-6, (fast.q[-1], q_ref)


@pytest.mark.parametrize("system_id", ALL_IDS)
def test_c_rk4_step_evaluates_the_input_map_at_every_stage(models, system_id):
    """One compiled step from random states and times equals one Python RK4 step of
    (q, q̇, W) with τ = τ₀ + B(q) u evaluated at each stage, W' = τᵀ q̇ − q̇ᵀ ∂R/∂q̇ − ∂L/∂t
    (the inputs' power less what a damper dissipates, plus a drive's; the last two terms
    are 0 without a damper and without explicit time)."""
    model = models(system_id)
    c = model.c
    if c is None or model.has_pose_map:
        pytest.skip("no compiled RK4 for this system (no compiler, or q̇ ≠ v)")
    rng = np.random.default_rng(7)
    p, nq, n, m = model.params_array(None), model.nq, model.n, len(model.input_names)
    for _ in range(3):
        q, v = rng.uniform(-1, 1, nq), rng.uniform(-1, 1, n)
        u, tau0 = rng.uniform(-1, 1, m), rng.uniform(-1, 1, n)
        t0 = rng.uniform(0, 10)

        def f(t, x, u=u, tau0=tau0):
            qq, vv = x[:nq], x[nq : nq + n]
            tau = tau0 + (model.input_matrix(qq, p, t=t) @ u if m else 0.0)
            power = tau @ vv - model.dissipated_power(qq, vv, p) + model.drive_power(qq, vv, p, t=t)
            return np.concatenate([vv, model.forward_dynamics(qq, vv, tau, p, t=t), [power]])

        h = 1e-2
        want = rk4_step(f, t0, np.concatenate([q, v, [0.0]]), h)
        res = c.rk4(q, v, model.params_at(p, t0), h, 1, u=u, tau=tau0)
        assert res is not None
        got_q, got_v, work = res
        scale = 1 + np.abs(want).max()
        np.testing.assert_allclose(got_q, want[:nq], atol=1e-12 * scale)
        np.testing.assert_allclose(got_v, want[nq : nq + n], atol=1e-12 * scale)
        assert abs(work - want[-1]) < 1e-12 * scale


def _run_frames(model, session, frames: int) -> None:
    """What the ticker does with one system's sessions: ``frames`` frames of 1/60 s."""
    for _ in range(frames):
        SessionManager._step(model, [session], 1 / 60, session.h)


@pytest.mark.parametrize("batched", [True, False], ids=["ticker", "alone"])
@pytest.mark.parametrize("system_id", ALL_IDS)
def test_live_session_with_constant_input_ends_where_rk45_says(models, system_id, batched):
    model = _compiled(models, system_id)
    q0, u = _push(model)
    cfg = {"type": "constant", "values": u.tolist()}
    s = Session("s", model, q0=q0, input=cfg, physics_dt=1e-4)
    if batched:
        # a constant u is stepped with the others in one C call, even though τ moves
        calls = []
        real = model.c.rk4_batch

        def counted(q, *args):
            calls.append(len(q))
            return real(q, *args)

        model.c.rk4_batch = counted
        try:
            _run_frames(model, s, 60)
        finally:
            del model.c.rk4_batch
        assert calls == [1] * 60
    else:
        for _ in range(60):
            s.advance(1 / 60)
    assert s.warning is None and s.running, s.warning
    assert abs(s.t - 1.0) < 2e-4  # 60 frames of 1/60 s in whole steps of 0.1 ms
    ref = simulate(
        model, q0, np.zeros(model.n), s.t, integrator="rk45", rtol=1e-10, atol=1e-12, input=cfg
    )
    np.testing.assert_allclose(s.q, ref.q[-1], atol=1e-7)
    np.testing.assert_allclose(s.v, ref.qd[-1], atol=1e-6)
    # the work carried with the integration balances the energy
    T, V = model.energies(s.q, s.v, s.p)
    T0, V0 = model.energies(q0, np.zeros(model.n), s.p)
    assert abs(float(T + V - T0 - V0) - s.work) < 1e-6 * max(1.0, abs(s.work))


@pytest.mark.parametrize("system_id", ["inverted_pendulum", "two_fingers"])
def test_fast_path_stops_at_a_duration_that_is_not_a_multiple_of_dt(models, system_id):
    """The compiled path's last step is the short one the Python loop takes (it took a
    whole dt, ending the motion later than the t it reported)."""
    model = models(system_id)
    if model.c is None:
        pytest.skip("no C compiler: the fast path does not exist")
    q0, u = _push(model)
    cfg = {"type": "constant", "values": u.tolist()}
    fast = simulate(model, q0, np.zeros(model.n), 0.0105, dt=1e-3, input=cfg)
    plain = simulate(model.with_backend("numpy"), q0, np.zeros(model.n), 0.0105, dt=1e-3, input=cfg)
    assert fast.t[-1] == plain.t[-1] == 0.0105
    np.testing.assert_allclose(fast.q[-1], plain.q[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.qd[-1], plain.qd[-1], rtol=0, atol=1e-10)
