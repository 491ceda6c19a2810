"""Systems beyond the natural form ``D q̈ + C q̇ + g = τ`` (issue 15, part 3).

* Rayleigh dissipation ``R(q, q̇)``: the equations gain ``+∂R/∂q̇``; compared with
  ``sympy.physics.mechanics.LagrangesMethod`` whose ``forcelist`` carries the damping
  forces, and the simulated energy loses exactly ``∫ q̇ᵀ ∂R/∂q̇ dt``.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import sympy.physics.mechanics as me

import lagrangelab as ll
from lagrangelab.numeric.model import compile_model
from lagrangelab.numeric.simulate import simulate
from lagrangelab.systems.yaml_loader import ContentError, load_system_yaml

SYSTEMS = Path(__file__).resolve().parents[1] / "lessons" / "systems"


def _write(tmp_path: Path, text: str, name: str = "sys.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _at_random_states(ours: sp.Matrix, theirs: sp.Matrix, symbols, trials: int = 8) -> None:
    """Equal at random points (never by simplification)."""
    rng = random.Random(7)
    for _ in range(trials):
        point = {s: rng.uniform(0.2, 1.8) for s in symbols}
        a = np.array(ours.subs(point).evalf(), float)
        b = np.array(theirs.subs(point).evalf(), float)
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10), (a, b)


def _ours_to_symbols(expr, coords, t):
    """``th(t)``, ``th'(t)``, ``th''(t)`` → the engine's ``th``, ``th_dot``, ``th_ddot``."""
    rep = {}
    for c in coords:
        name = c.func.__name__
        rep[c.diff(t, 2)] = sp.Symbol(f"{name}_ddot")
    expr = expr.subs(rep)
    expr = expr.subs({c.diff(t): sp.Symbol(f"{c.func.__name__}_dot") for c in coords})
    return expr.subs({c: sp.Symbol(c.func.__name__) for c in coords})


# --- Rayleigh dissipation ------------------------------------------------------------------
def test_damped_pendulum_equations_equal_lagranges_method_with_forcelist():
    spec = load_system_yaml(SYSTEMS / "damped_pendulum.yaml")
    der = ll.derive(spec, cache=False)
    th = me.dynamicsymbols("th")
    t = me.dynamicsymbols._t
    m, l, b, g = sp.symbols("m l b g")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [th, N.z])  # the rod, turning with θ
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", l * sp.sin(th) * N.x - l * sp.cos(th) * N.y)
    P.set_vel(N, P.pos_from(O).dt(N))
    bob = me.Particle("bob", P, m)
    bob.potential_energy = m * g * P.pos_from(O).dot(N.y)
    L = me.Lagrangian(N, bob)
    # the damper's torque −b θ̇ on the rod: its generalized force is −∂R/∂θ̇
    lm = me.LagrangesMethod(L, [th], forcelist=[(A, -b * th.diff(t) * N.z)], frame=N)
    theirs = _ours_to_symbols(lm.form_lagranges_equations(), [th], t)
    ours = der.equations - der.generalized_forces.subs(sp.Symbol("tau"), 0)
    _at_random_states(sp.Matrix(ours), theirs, [*spec.params, *spec.q, *spec.q_dot, *spec.q_ddot])
    assert der.damping is not None and "dissipation" in [s.id for s in der.steps]


SPRING_DAMPED = """
id: spring_damped
title: Damped spring pendulum
coordinates:
  - {name: r, latex: r, unit: m}
  - {name: th, latex: '\\theta', unit: rad}
parameters:
  - {name: m, latex: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: k, latex: k, default: 40.0, min: 0.1, max: 500, unit: N/m, positive: true}
  - {name: c, latex: c, default: 0.8, min: 0, max: 5, unit: N s/m}
  - {name: b, latex: b, default: 0.2, min: 0, max: 5, unit: N m s}
  - {name: g, latex: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
gravity: g
up: [0, 1, 0]
bodies:
  - {name: bob, mass: m, position: ['r sin(th)', '-r cos(th)']}
potential: '1/2 k (r - 1)^2'
dissipation: '1/2 c r_dot^2 + 1/2 b th_dot^2 (1 + r^2)'
"""


def test_two_coordinate_damping_equals_lagranges_method(tmp_path):
    spec = load_system_yaml(_write(tmp_path, SPRING_DAMPED))
    der = ll.derive(spec, cache=False)
    r, th = me.dynamicsymbols("r th")
    t = me.dynamicsymbols._t
    m, k, c, b, g = sp.symbols("m k c b g")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [th, N.z])
    O = me.Point("O")
    O.set_vel(N, 0)
    e_r = sp.sin(th) * N.x - sp.cos(th) * N.y
    P = O.locatenew("P", r * e_r)
    P.set_vel(N, P.pos_from(O).dt(N))
    bob = me.Particle("bob", P, m)
    bob.potential_energy = m * g * P.pos_from(O).dot(N.y) + k * (r - 1) ** 2 / 2
    L = me.Lagrangian(N, bob)
    forces = [
        (P, -c * r.diff(t) * e_r),  # Q_r = −c ṙ, no share in θ (e_r ⟂ ∂P/∂θ)
        (A, -b * (1 + r**2) * th.diff(t) * N.z),  # Q_θ = −b (1 + r²) θ̇
    ]
    lm = me.LagrangesMethod(L, [r, th], forcelist=forces, frame=N)
    theirs = _ours_to_symbols(lm.form_lagranges_equations(), [r, th], t)
    _at_random_states(
        sp.Matrix(der.equations), theirs, [*spec.params, *spec.q, *spec.q_dot, *spec.q_ddot]
    )


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_damped_energy_falls_by_the_dissipated_work(backend):
    spec = load_system_yaml(SYSTEMS / "damped_pendulum.yaml")
    model = compile_model(ll.derive(spec), backend=backend, cache=False)
    if backend == "c" and model.c is None:
        pytest.skip("no C compiler")
    b = spec.parameter("b").default
    tr = simulate(model, [1.0], [0.0], duration=6.0, dt=1e-3)
    E = tr.energy
    assert np.all(np.diff(E) <= 1e-9)  # a damper never gives energy back
    assert E[-1] < 0.5 * E[0] + 0.5 * E.min()  # and it took a fair share of it
    # E(t) − E₀ = −∫ q̇ᵀ ∂R/∂q̇ dt, the integral taken here from the samples (trapezoid)
    lost = b * tr.qd[:, 0] ** 2
    integral = np.concatenate([[0.0], np.cumsum(np.diff(tr.t) * (lost[1:] + lost[:-1]) / 2)])
    scale = E[0] - E.min()
    assert np.max(np.abs((E - E[0]) + integral)) < 2e-3 * scale
    # the ledger: the recorded work (inputs less dissipation) balances the energy
    assert tr.energy_drift() < 1e-6


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_damped_session_ledger_counts_dissipation(backend):
    from lagrangelab.simulation.session import Session

    spec = load_system_yaml(SYSTEMS / "damped_pendulum.yaml")
    model = compile_model(ll.derive(spec), backend=backend, cache=False)
    if backend == "c" and model.c is None:
        pytest.skip("no C compiler")
    s = Session("s1", model, q0=[1.0], qd0=[0.0], integrator="rk4")
    T0, V0 = model.energies(s.q, s.v, s.p)
    s._steps(3000)
    T, V = model.energies(s.q, s.v, s.p)
    E0, E = float(T0 + V0), float(T + V)
    assert E < E0 - 0.1 and s.work < 0
    assert abs((E - E0) - s.work) < 1e-6 * abs(E0)


def test_midpoint_refused_for_a_damped_system():
    spec = load_system_yaml(SYSTEMS / "damped_pendulum.yaml")
    model = compile_model(ll.derive(spec), backend="numpy", cache=False)
    with pytest.raises(ValueError, match="midpoint"):
        simulate(model, [1.0], [0.0], duration=0.1, integrator="midpoint")


def test_dissipation_may_not_use_inputs(tmp_path):
    text = (
        (SYSTEMS / "damped_pendulum.yaml")
        .read_text()
        .replace("dissipation: '1/2 b th_dot^2'", "dissipation: '1/2 b th_dot^2 + tau th_dot'")
    )
    with pytest.raises(ContentError, match="dissipation"):
        load_system_yaml(_write(tmp_path, text))


# --- kinetic energy with parts linear in and free of the rates -----------------------------
def test_split_by_degree_rejects_other_degrees():
    from lagrangelab.mechanics.lagrange import split_by_degree

    x, x_dot = sp.symbols("x x_dot")
    T2, T1, T0 = split_by_degree(x_dot**2 + 3 * x * x_dot + x**2, [x_dot])
    assert (T2, T1, T0) == (x_dot**2, 3 * x * x_dot, x**2)
    for bad in (x_dot**3, sp.sin(x_dot), 1 / x_dot, sp.sqrt(x_dot)):
        with pytest.raises(ll.SpecError, match="degree 0, 1 or 2"):
            split_by_degree(x_dot**2 + bad, [x_dot])


def test_bead_on_hoop_equals_lagranges_method():
    spec = load_system_yaml(SYSTEMS / "bead_on_hoop.yaml")
    der = ll.derive(spec, cache=False)
    th = me.dynamicsymbols("th")
    t = me.dynamicsymbols._t
    m, R, w, g = sp.symbols("m R w g")
    N = me.ReferenceFrame("N")
    H = N.orientnew("H", "Axis", [w * t, N.y])  # the hoop, turning about the vertical y
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", R * sp.sin(th) * H.x - R * sp.cos(th) * H.y)
    P.set_vel(N, P.pos_from(O).dt(N))
    bead = me.Particle("bead", P, m)
    bead.potential_energy = m * g * P.pos_from(O).dot(N.y)
    lm = me.LagrangesMethod(me.Lagrangian(N, bead), [th], frame=N)
    theirs = _ours_to_symbols(lm.form_lagranges_equations(), [th], t)
    _at_random_states(
        sp.Matrix(der.equations), theirs, [*spec.params, *spec.q, *spec.q_dot, *spec.q_ddot, t]
    )
    T2, T1, T0 = der.kinetic_parts
    assert T1 == 0 and T0 != 0 and der.gyroscopic.is_zero_matrix
    ids = [s.id for s in der.steps]
    assert ids.index("kinetic_parts") == ids.index("matrix_form") + 1
    assert "Jacobi integral" in der.steps[ids.index("gyroscopic")].text
    assert all(c.ok for c in der.checks.values())


ROTATING_PLANE = """
id: rotating_plane
title: Mass on a spring seen from a turning table
coordinates:
  - {name: x, latex: x, unit: m}
  - {name: y, latex: y, unit: m}
parameters:
  - {name: m, latex: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: k, latex: k, default: 20.0, min: 0.1, max: 500, unit: N/m, positive: true}
  - {name: w, latex: '\\omega', default: 2.0, min: 0, max: 10, unit: rad/s}
kinetic: '1/2 m ((x_dot - w y)^2 + (y_dot + w x)^2)'
potential: '1/2 k (x^2 + 2 y^2)'  # not round: the table does work on the mass
"""


def test_gyroscopic_term_equals_lagranges_method(tmp_path):
    spec = load_system_yaml(_write(tmp_path, ROTATING_PLANE))
    der = ll.derive(spec, cache=False)
    x, y = me.dynamicsymbols("x y")
    t = me.dynamicsymbols._t
    m, k, w = sp.symbols("m k w")
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", [w * t, N.z])
    O = me.Point("O")
    O.set_vel(N, 0)
    P = O.locatenew("P", x * B.x + y * B.y)
    P.set_vel(N, P.pos_from(O).dt(N))
    mass = me.Particle("mass", P, m)
    mass.potential_energy = k * (x**2 + 2 * y**2) / 2
    lm = me.LagrangesMethod(me.Lagrangian(N, mass), [x, y], frame=N)
    theirs = _ours_to_symbols(lm.form_lagranges_equations(), [x, y], t)
    _at_random_states(
        sp.Matrix(der.equations), theirs, [*spec.params, *spec.q, *spec.q_dot, *spec.q_ddot, t]
    )
    G = der.gyroscopic
    assert G == -G.T and G != sp.zeros(2, 2)  # skew and present: the Coriolis force 2 m ω
    assert all(c.ok for c in der.checks.values())


@pytest.mark.parametrize("backend", ["numpy", "c"])
@pytest.mark.parametrize("source", ["bead_on_hoop", "rotating_plane"])
def test_jacobi_integral_is_conserved_not_t_plus_v(tmp_path, backend, source):
    if source == "bead_on_hoop":
        spec, q0, qd0 = load_system_yaml(SYSTEMS / "bead_on_hoop.yaml"), [0.5], [0.0]
    else:
        spec, q0, qd0 = load_system_yaml(_write(tmp_path, ROTATING_PLANE)), [0.3, 0.0], [0, 0.4]
    der = ll.derive(spec)
    model = compile_model(der, backend=backend, cache=False)
    if backend == "c" and model.c is None:
        pytest.skip("no C compiler")
    tr = simulate(model, q0, qd0, duration=4.0, dt=1e-3)
    assert tr.warning is None
    h = tr.energy  # the ledger's energy: T₂ + (V − T₀)
    assert np.max(np.abs(h - h[0])) < 1e-7 * max(1.0, np.max(np.abs(tr.kinetic_energy)))
    # T + V of the same motion is not conserved: the turning frame does work on the bead
    energy = sp.lambdify(
        (spec.q, spec.q_dot, spec.params), der.kinetic_energy + der.potential_energy
    )
    p = [pp.default for pp in spec.parameters]
    E = np.array([energy(qq, vv, p) for qq, vv in zip(tr.q, tr.qd, strict=True)])
    assert np.ptp(E) > 1e3 * np.max(np.abs(h - h[0]))


def test_bead_on_hoop_through_every_route(tmp_path, monkeypatch):
    from fastapi.testclient import TestClient

    from lagrangelab.app import Settings, create_app

    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    base = "/api/systems/bead_on_hoop"
    with TestClient(create_app(Settings(warm=False))) as client:
        assert client.get(base).status_code == 200
        r = client.get(base + "/derivation")
        assert r.status_code == 200, r.text
        assert "kinetic_parts" in [s["id"] for s in r.json()["steps"]]
        r = client.post(base + "/substitute", json={})
        assert r.status_code == 200, r.text
        r = client.post(base + "/dynamics", json={"q": [0.5], "qd": [0.1], "qdd": [0.0]})
        assert r.status_code == 200, r.text
        r = client.post(base + "/simulate", json={"q0": [0.5], "qd0": [0], "duration": 1.0})
        assert r.status_code == 200 and r.json()["warning"] is None, r.text
        r = client.post(
            base + "/simulate",
            json={"q0": [0.5], "qd0": [0], "duration": 1.0, "integrator": "midpoint"},
        )
        assert r.status_code == 422 and "midpoint" in r.text
        r = client.post(
            base + "/action",
            json={"q0": [0.5], "qd0": [0], "duration": 1.0, "amplitudes": [[0.1]]},
        )
        assert r.status_code == 422 and "no dissipation" in r.text, r.text
        r = client.post("/api/sessions", json={"system": "bead_on_hoop"})
        assert r.status_code in (200, 201), r.text


# --- what the engine cannot derive: 422 everywhere, file:line in `lessons check` ----------
CUBIC = """id: cubic
title: A kinetic energy cubic in the rate
coordinates:
  - {name: x, latex: x, unit: m}
parameters:
  - {name: m, latex: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
kinetic: '1/2 m x_dot^2 + m x_dot^3'
potential: '1/2 m x^2'
"""


def test_an_underivable_system_is_422_on_every_route_and_reported_with_its_line(
    tmp_path, monkeypatch
):
    from fastapi.testclient import TestClient

    from lagrangelab.app import Settings, create_app
    from lagrangelab.content.course import Course

    monkeypatch.setenv("LAGRANGELAB_LESSONS", str(tmp_path))
    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path / "cache"))
    (tmp_path / "systems").mkdir()
    _write(tmp_path / "systems", CUBIC, "cubic.yaml")
    _count, errors = Course(tmp_path).check(math=False)
    assert any(
        e.startswith("systems/cubic.yaml:7: the engine cannot derive") and "m*x_dot**3" in e
        for e in errors
    ), errors
    base = "/api/systems/cubic"
    with TestClient(create_app(Settings(warm=False))) as client:
        calls = [
            ("get", base, None),
            ("get", base + "/derivation", None),
            ("post", base + "/substitute", {}),
            ("post", base + "/dynamics", {"q": [0.1], "qd": [0.0]}),
            ("post", base + "/simulate", {"q0": [0.1], "qd0": [0], "duration": 0.1}),
            (
                "post",
                base + "/action",
                {"q0": [0.1], "qd0": [0], "duration": 1, "amplitudes": [[0.1]]},
            ),
            ("post", "/api/sessions", {"system": "cubic"}),
        ]
        for method, url, body in calls:
            r = client.request(method, url, json=body)
            assert r.status_code == 422, (url, r.status_code, r.text)
            assert "cubic.yaml:7" in r.text and "degree 0, 1 or 2" in r.text, (url, r.text)


def test_a_dissipation_mistake_names_its_own_line(tmp_path):
    text = (
        (SYSTEMS / "damped_pendulum.yaml")
        .read_text()
        .replace("dissipation: '1/2 b th_dot^2'", "dissipation: '1/2 b th_dot^2 + tau th_dot'")
    )
    line = 1 + text.splitlines().index("dissipation: '1/2 b th_dot^2 + tau th_dot'")
    with pytest.raises(ContentError, match=f"sys.yaml:{line}: .*dissipation"):
        load_system_yaml(_write(tmp_path, text))


@pytest.mark.parametrize("source", ["damped_pendulum", "bead_on_hoop", "rotating_plane"])
def test_linearization_beyond_the_natural_form_matches_finite_differences(tmp_path, source):
    from lagrangelab.numeric.inputs import linearize

    if source == "rotating_plane":
        spec = load_system_yaml(_write(tmp_path, ROTATING_PLANE))
    else:
        spec = load_system_yaml(SYSTEMS / f"{source}.yaml")
    model = compile_model(ll.derive(spec), backend="numpy", cache=False)
    n = model.n
    q_eq = np.zeros(n)
    A, _ = linearize(model, q_eq, None)

    def f(x):
        return np.concatenate([x[n:], model.forward_dynamics(x[:n], x[n:], np.zeros(n))])

    eps = 1e-6
    A_fd = np.column_stack([(f(eps * e) - f(-eps * e)) / (2 * eps) for e in np.eye(2 * n)])
    assert np.allclose(A, A_fd, atol=1e-6), (A, A_fd)
    assert np.any(A[n:, n:] != 0) or source == "bead_on_hoop"  # damping, or G q̇


def test_exported_results_and_substituted_equations_carry_the_damping():
    from lagrangelab.export import derivation_to_dict, substitute_to_dict

    spec = load_system_yaml(SYSTEMS / "damped_pendulum.yaml")
    der = ll.derive(spec, cache=False)
    d = derivation_to_dict(der)
    assert d["results"]["damping_force"]["expr"] == ["b*th_dot"]
    assert "dR/dq_dot" in d["results"]["equations"]["form"]
    sub = substitute_to_dict(der, {**spec.defaults(), "b": 0.5}, digits=4)
    assert r"0.5 \dot{\theta}" in sub["results"]["equations"]["latex"]


@pytest.mark.browser
def test_the_bead_on_a_hoop_page_shows_its_steps_and_runs(base_url, browser):
    """The system page of a system beyond the natural form: its own steps render, the
    simulation runs, and the page raises no error."""
    import json
    import urllib.request

    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{base_url}/systems/bead_on_hoop")
    page.wait_for_selector("body[data-ready='true']")
    page.wait_for_selector("#derivation .katex")
    text = page.inner_text("#derivation")
    assert "Kinetic energy by degree in the velocities" in text
    assert "Jacobi integral" in text
    session = page.evaluate("document.body.dataset.session")
    with urllib.request.urlopen(f"{base_url}/api/sessions/{session}") as r:
        first = json.load(r)
    page.wait_for_timeout(500)
    with urllib.request.urlopen(f"{base_url}/api/sessions/{session}") as r:
        later = json.load(r)
    assert later["t"] > first["t"] and later["warning"] is None
    assert errors == []
    page.close()
