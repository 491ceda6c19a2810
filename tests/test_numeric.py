"""Numeric dynamics: compiled equations vs symbolic, FD/ID round trips, integrators, inputs."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.numeric.inputs import InputError, make_input
from lagrangelab.numeric.model import SingularMassMatrix
from lagrangelab.numeric.simulate import simulate
from lagrangelab.systems import module_ids

LAGRANGIAN = [
    "falling_mass",
    "inverted_pendulum",
    "cartpole",
    "cartesian2",
    "planar_elbow",
    "planar_elbow_remote",
]
CHAINS = ["mls_3link", "puma560"]
ALL = module_ids()  # every Python system of the registry


def model_of(system_id):
    return ll.compile(ll.derive(ll.load_system(system_id)))


def random_state(n, rng, batch=()):
    return (
        rng.uniform(-2, 2, (*batch, n)),
        rng.uniform(-2, 2, (*batch, n)),
        rng.uniform(-2, 2, (*batch, n)),
    )


def random_params(spec, rng):
    return {
        p.name: rng.uniform(max(p.min, 0.2 * p.max) if p.positive else p.min, p.max)
        if p.max > p.min
        else p.default
        for p in spec.parameters
    }


def random_q(model, rng, batch=()):
    q = rng.uniform(-2, 2, (*batch, model.nq))
    return model.normalize(q)  # the free body's quaternion part must be a unit quaternion


@pytest.mark.parametrize("system_id", ALL)
def test_inverse_of_forward_dynamics_is_identity(system_id):
    model = model_of(system_id)
    rng = np.random.default_rng(1)
    for _ in range(10):
        _, qd, tau = random_state(model.n, rng)
        q = random_q(model, rng)
        params = random_params(model.der.spec, rng)
        qdd = model.forward_dynamics(q, qd, tau, params)
        assert np.allclose(model.inverse_dynamics(q, qd, qdd, params), tau, atol=1e-9)
        assert np.allclose(
            model.forward_dynamics(q, qd, model.inverse_dynamics(q, qd, qdd, params), params),
            qdd,
            atol=1e-9,
        )


@pytest.mark.parametrize("system_id", [*LAGRANGIAN, "mls_3link"])
def test_compiled_equals_symbolic_substitution(system_id):
    model = model_of(system_id)
    der = model.der
    spec = der.spec
    rng = np.random.default_rng(2)
    q, qd, qdd = random_state(model.n, rng)
    params = random_params(spec, rng)
    point = dict(zip(spec.q, q, strict=True)) | dict(zip(spec.q_dot, qd, strict=True))
    point |= dict(zip(spec.q_ddot, qdd, strict=True))
    point |= {sp.Symbol(k): v for k, v in params.items()}

    def ev(M):
        return np.array(sp.Matrix(M).subs(point).evalf(), dtype=float)

    assert np.allclose(model.mass_matrix(q, params), ev(der.mass_matrix))
    assert np.allclose(model.coriolis_matrix(q, qd, params), ev(der.coriolis_matrix))
    assert np.allclose(model.gravity(q, params), ev(der.gravity).ravel())
    assert np.allclose(model.inverse_dynamics(q, qd, qdd, params), ev(der.equations).ravel())
    T, V = model.energies(q, qd, params)
    assert np.isclose(T, float(der.kinetic_energy.subs(point)))
    assert np.isclose(V, float(der.potential_energy.subs(point)))
    c = model.christoffel(q, params)
    n = model.n
    for i in range(n):
        for j in range(n):
            for k in range(n):
                assert np.isclose(
                    c[i, j, k], float(sp.sympify(der.christoffel[i][j][k]).subs(point))
                )
    Y = model.regressor(q, qd, qdd, params)
    assert np.allclose(Y @ model.theta(params), ev(der.equations).ravel())


@pytest.mark.parametrize("system_id", ALL)
def test_batched_equals_unbatched(system_id):
    model = model_of(system_id)
    rng = np.random.default_rng(3)
    _, qd, tau = random_state(model.n, rng, batch=(4, 3))
    q = random_q(model, rng, batch=(4, 3))
    qdd = model.forward_dynamics(q, qd, tau)
    assert qdd.shape == (4, 3, model.n)
    for a in range(4):
        for b in range(3):
            one = model.forward_dynamics(q[a, b], qd[a, b], tau[a, b])
            assert np.allclose(one, qdd[a, b], atol=1e-12)
    assert model.mass_matrix(q).shape == (4, 3, model.n, model.n)
    assert model.kinetic_energy(q, qd).shape == (4, 3)
    D = model.mass_matrix(q)
    assert np.allclose(model.mass_matrix(q[1, 2]), D[1, 2])
    assert np.allclose(
        model.inverse_dynamics(q, qd, qdd)[2, 1],
        model.inverse_dynamics(q[2, 1], qd[2, 1], qdd[2, 1]),
    )


def test_singular_mass_matrix_is_a_clear_error():
    model = model_of("cartesian2")
    with pytest.raises(SingularMassMatrix, match="not positive definite"):
        model.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(2), {"m1": 0.0, "m2": 0.0})


def test_unknown_parameter_is_named():
    model = model_of("cartpole")
    with pytest.raises(KeyError, match="unknown parameter 'mass'"):
        model.mass_matrix(np.zeros(2), {"mass": 1.0})


# --- integrators ------------------------------------------------------------------------------
def rel_energy_error(tr):
    E = tr.energy
    return np.max(np.abs(E - E[0])) / abs(E[0])


def test_rk4_energy_error_on_the_pendulum_at_1ms_is_below_1e_9():
    model = model_of("inverted_pendulum")
    tr = simulate(model, [2.5], [0.0], duration=10.0, dt=1e-3, integrator="rk4")
    assert tr.warning is None
    assert rel_energy_error(tr) < 1e-9


def test_rk45_energy_error_on_the_planar_elbow_is_below_1e_7():
    model = model_of("planar_elbow")
    tr = simulate(
        model,
        [0.3, 1.0],
        [1.0, -1.0],
        duration=10.0,
        dt=1e-2,
        integrator="rk45",
        rtol=1e-9,
        atol=1e-11,
    )
    assert tr.warning is None
    assert rel_energy_error(tr) < 1e-7


@pytest.mark.slow
def test_midpoint_energy_error_is_bounded_and_does_not_grow():
    """Symplectic: the error oscillates (bounded), it does not drift over 100 s."""
    model = model_of("planar_elbow")
    tr = simulate(
        model,
        [0.3, 1.0],
        [0.5, -0.5],
        duration=100.0,
        dt=1e-2,
        integrator="midpoint",
        max_samples=10001,
    )

    def err(tr):
        return np.abs(tr.energy - tr.energy[0]) / tr.kinetic_energy.max()

    e = err(tr)
    tenth = len(e) // 10
    assert e.max() < 2e-2  # 2nd order at a coarse 10 ms step on a chaotic double pendulum
    assert e[-tenth:].max() < 2 * e[:tenth].max()  # bounded: no secular growth
    # RK4 at the same large step drifts instead
    tr4 = simulate(model, [0.3, 1.0], [0.5, -0.5], duration=100.0, dt=1e-2, integrator="rk4")
    e4 = err(tr4)
    assert e4[-tenth:].max() > 2 * e4[:tenth].max()


def test_small_angle_pendulum_period_is_2pi_sqrt_l_over_g():
    model = model_of("inverted_pendulum")
    l, g = 0.7, 9.81
    tr = simulate(model, [np.pi - 0.02], [0.0], duration=10.0, dt=1e-3, params={"l": l, "g": g})
    th = tr.q[:, 0] - np.pi
    up = np.where((th[:-1] < 0) & (th[1:] >= 0))[0]
    # interpolate the zero crossings
    tc = tr.t[up] - th[up] * (tr.t[up + 1] - tr.t[up]) / (th[up + 1] - th[up])
    period = np.mean(np.diff(tc))
    assert abs(period - 2 * np.pi * np.sqrt(l / g)) / period < 1e-4


def test_cartpole_lqr_balances_from_0_2_rad():
    model = model_of("cartpole")
    tr = simulate(model, [0.0, 0.2], [0.0, 0.0], duration=8.0, dt=1e-3, input={"type": "lqr"})
    assert tr.warning is None
    assert np.max(np.abs(tr.q[:, 1])) < 0.35
    assert abs(tr.q[-1, 1]) < 1e-2 and abs(tr.q[-1, 0]) < 5e-2
    # without control it falls
    free = simulate(model, [0.0, 0.2], [0.0, 0.0], duration=3.0, dt=1e-3)
    assert np.max(np.abs(free.q[:, 1])) > 1.0


def test_controllers_saturate_to_the_input_range_and_lqr_wraps_angles():
    from lagrangelab.numeric.inputs import make_input

    model = model_of("cartpole")
    lqr = make_input(model, {"type": "lqr"})
    far = lqr(0.0, np.array([0.0, 0.6]), np.zeros(2))
    assert abs(far[0]) == 10.0  # the cart's motor gives at most ±10 N (its declared range)
    free = make_input(model, {"type": "lqr", "saturate": False})
    assert abs(free(0.0, np.array([0.0, 0.6]), np.zeros(2))[0]) > 10.0
    # a pole that has turned over once is upright again: the same force as at 0.01 rad
    once = free(0.0, np.array([0.0, 0.01 + 2 * np.pi]), np.zeros(2))
    assert np.allclose(once, free(0.0, np.array([0.0, 0.01]), np.zeros(2)))


def test_an_lqr_design_sets_no_attribute_on_the_model():
    """The model owns ∂g/∂q (a declared field, filled on first use): building a controller
    adds nothing to the compiled model from outside (it once set ``model._dg_dq``)."""
    model = ll.compile(ll.derive(ll.load_system("cartpole")), cache=False)
    before = set(vars(model))
    make_input(model, {"type": "lqr"})
    assert set(vars(model)) == before
    q = np.array([0.0, 0.3])
    m, l, g = 0.1, 0.5, 9.81  # the defaults: V = m g l cos θ, so ∂g/∂θ = −m g l cos θ
    assert np.allclose(model.gravity_jacobian(q), [[0.0, 0.0], [0.0, -m * g * l * np.cos(0.3)]])


def test_gravity_compensation_holds_the_planar_elbow_still():
    model = model_of("planar_elbow")
    target = [0.4, 0.7]
    tr = simulate(
        model,
        target,
        [0, 0],
        duration=3.0,
        dt=1e-3,
        input={"type": "pd_gravity", "kp": 0.0, "kd": 0.0, "target": target},
    )
    assert np.max(np.abs(tr.q - target)) < 1e-9


@pytest.mark.parametrize(
    "system_id, pose",
    [
        ("mls_3link", [0.4, 0.6, -0.9]),
        ("puma560", [0.3, 0.8, -1.2, 0.5, 0.7, -0.4]),
    ],
)
def test_gravity_compensation_holds_the_arms_still(system_id, pose):
    model = model_of(system_id)
    zero = np.zeros(model.n)
    tr = simulate(
        model,
        pose,
        zero,
        duration=2.0,
        dt=1e-3,
        input={"type": "pd_gravity", "kp": 0.0, "kd": 0.0, "target": pose},
    )
    assert tr.warning is None
    assert np.max(np.abs(tr.q - pose)) < 1e-9
    fall = simulate(model, pose, zero, duration=0.5, dt=1e-3)  # without it the arm falls
    assert np.max(np.abs(fall.q - pose)) > 1e-2


def test_pd_gravity_and_computed_torque_reach_the_set_point():
    model = model_of("planar_elbow")
    for kind in ("pd_gravity", "computed_torque"):
        tr = simulate(
            model,
            [0, 0],
            [0, 0],
            duration=6.0,
            dt=1e-3,
            input={"type": kind, "kp": 60, "kd": 15, "target": [0.5, -0.3]},
        )
        assert np.allclose(tr.q[-1], [0.5, -0.3], atol=1e-3), kind


def test_input_power_balances_the_energy():
    model = model_of("cartpole")
    tr = simulate(
        model,
        [0.0, 0.3],
        [0.0, 0.0],
        duration=3.0,
        dt=1e-3,
        input={"type": "sine", "amplitude": 2.0, "frequency": 1.0},
    )
    assert tr.energy_drift() < 1e-5  # E(t) − E(0) = ∫ P dt


def test_time_functions():
    model = model_of("cartpole")
    step = make_input(model, {"type": "step", "values": [3.0], "t0": 1.0})
    assert step(0.5, None, None)[0] == 0 and step(1.5, None, None)[0] == 3
    ramp = make_input(model, {"type": "ramp", "slope": [2.0], "t0": 1.0})
    assert ramp(2.0, None, None)[0] == 2.0


def test_bad_inputs_name_the_field():
    model = model_of("cartpole")
    with pytest.raises(InputError, match="fully actuated") as e:
        make_input(model, {"type": "pd"})
    assert e.value.field == "type"
    with pytest.raises(InputError, match="list of 1 numbers"):
        make_input(model, {"type": "constant", "values": [1, 2]})
    with pytest.raises(InputError, match="unknown input type"):
        make_input(model, {"type": "magic"})


def test_blow_up_stops_with_a_warning_not_an_exception():
    model = model_of("planar_elbow")
    tr = simulate(model, [0.0, 0.0], [80.0, -120.0], duration=5.0, dt=0.05)
    assert tr.warning is not None and "stopped" in tr.warning
    assert len(tr.t) >= 1 and np.all(np.isfinite(tr.q))


@pytest.mark.parametrize("system_id", [*LAGRANGIAN, *CHAINS])
def test_c_backend_equals_numpy_backend(system_id):
    model = model_of(system_id)
    if model.c is None:
        pytest.skip("no C compiler on this machine")
    py = model.with_backend("numpy")
    rng = np.random.default_rng(7)
    q, qd, tau = random_state(model.n, rng, batch=(50,))
    assert np.allclose(
        model.forward_dynamics(q, qd, tau), py.forward_dynamics(q, qd, tau), rtol=1e-12, atol=1e-12
    )
    assert np.allclose(
        model.forward_dynamics(q[0], qd[0], tau[0]),
        py.forward_dynamics(q[0], qd[0], tau[0]),
        rtol=1e-12,
        atol=1e-12,
    )
    a = simulate(model, q[0], qd[0], duration=1.0, dt=1e-3)
    b = simulate(py, q[0], qd[0], duration=1.0, dt=1e-3)
    assert np.allclose(a.q, b.q, atol=1e-9) and np.allclose(a.qd, b.qd, atol=1e-8)
