"""Explicit time: a Lagrangian ``L(q, q̇, t)`` — a support driven as ``A cos(W t)`` (issue 15,
part 3).

* the equations equal ``sympy.physics.mechanics.LagrangesMethod`` of a dynamicsymbols model
  whose support moves with ``dynamicsymbols._t``, at random states *and times* (compared by
  evaluation, never by simplification): Kapitza's pendulum, a double pendulum on a pivot
  shaken sideways, and a pendulum whose length is reeled in and out (D depends on t);
* the numeric side carries t: numpy and C agree at random times, and the work the ledger
  counts balances the Jacobi integral ``h = T₂ − T₀ + V`` along a run, ``h − h₀ = W``, which
  it would not without the drive's ``−∂L/∂t``;
* physics: Kapitza's inverted pendulum stays up when shaken fast (``A² W² > 2 g l``) and
  falls when shaken slowly; a live session of it runs through the API;
* systems without t are untouched: no t in their kernels, no step of their derivation.
"""

from __future__ import annotations

import math
import random
import time
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import sympy.physics.mechanics as me
from fastapi.testclient import TestClient

import lagrangelab as ll
from lagrangelab.app import Settings, create_app
from lagrangelab.mechanics.spec import TIME
from lagrangelab.numeric.model import compile_model
from lagrangelab.numeric.simulate import simulate
from lagrangelab.simulation.session import Session, SessionError
from lagrangelab.systems.yaml_loader import ContentError, load_system_yaml

SYSTEMS = Path(__file__).resolve().parents[1] / "lessons" / "systems"
KAPITZA = SYSTEMS / "kapitza_pendulum.yaml"


def _write(tmp_path: Path, text: str, name: str = "sys.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _engine_symbols(expr: sp.Matrix, coords, t) -> sp.Matrix:
    """``th(t)``, ``th'(t)``, ``th''(t)`` → the engine's ``th``, ``th_dot``, ``th_ddot``; the
    time itself stays the engine's ``t``."""
    names = [c.func.__name__ for c in coords]
    expr = expr.subs(
        {c.diff(t, 2): sp.Symbol(f"{n}_ddot") for c, n in zip(coords, names, strict=True)}
    )
    expr = expr.subs({c.diff(t): sp.Symbol(f"{n}_dot") for c, n in zip(coords, names, strict=True)})
    expr = expr.subs({c: sp.Symbol(n) for c, n in zip(coords, names, strict=True)})
    return expr.subs(t, TIME)


def _equal_at_random_points(ours: sp.Matrix, theirs: sp.Matrix, spec, trials: int = 10) -> None:
    """Equal at random (q, q̇, q̈, parameters) and random times t ∈ [0, 20] s."""
    rng = random.Random(15)
    symbols = [*spec.params, *spec.q, *spec.q_dot, *spec.q_ddot]
    for _ in range(trials):
        point = {s: rng.uniform(0.2, 1.8) for s in symbols}
        point[TIME] = rng.uniform(0.0, 20.0)
        a = np.array(ours.subs(point).evalf(), float)
        b = np.array(theirs.subs(point).evalf(), float)
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10), (point, a, b)


def _lagranges_equations(L, coords) -> sp.Matrix:
    return me.LagrangesMethod(L, coords).form_lagranges_equations()


# --- the derivation against sympy's LagrangesMethod ------------------------------------------
def test_kapitza_pendulum_equals_lagranges_method_at_random_states_and_times():
    spec = load_system_yaml(KAPITZA)
    assert spec.time_dependent
    der = ll.derive(spec, cache=False)
    th = me.dynamicsymbols("th")
    t = me.dynamicsymbols._t
    m, l, A, W, g = sp.symbols("m l A W g")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    pivot = O.locatenew("pivot", A * sp.cos(W * t) * N.y)  # the drive: a prescribed motion
    bob_at = pivot.locatenew("bob", l * sp.sin(th) * N.x - l * sp.cos(th) * N.y)
    bob_at.set_vel(N, bob_at.pos_from(O).dt(N))
    bob = me.Particle("bob", bob_at, m)
    bob.potential_energy = m * g * bob_at.pos_from(O).dot(N.y)
    theirs = _engine_symbols(_lagranges_equations(me.Lagrangian(N, bob), [th]), [th], t)
    ours = der.equations - der.generalized_forces.subs(sp.Symbol("tau"), 0)
    _equal_at_random_points(sp.Matrix(ours), theirs, spec)
    # the drive's term is its own result and step; the mass matrix does not see t here
    assert der.explicit_time is not None and der.drive_power is not None
    assert TIME in der.explicit_time.free_symbols
    assert "explicit_time" in [s.id for s in der.steps]


SHAKEN_DOUBLE = """
id: shaken_double
title: Double pendulum on a pivot shaken sideways
coordinates:
  - {name: a1, latex: '\\alpha_1', unit: rad}
  - {name: a2, latex: '\\alpha_2', unit: rad}
parameters:
  - {name: m1, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: m2, default: 0.5, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: l1, default: 1.0, min: 0.1, max: 3, unit: m, positive: true}
  - {name: l2, default: 0.7, min: 0.1, max: 3, unit: m, positive: true}
  - {name: A, default: 0.1, min: 0, max: 1, unit: m}
  - {name: W, default: 5, min: 0, max: 50, unit: rad/s}
  - {name: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
gravity: g
up: [0, 1, 0]
bodies:
  - {name: one, mass: m1, position: ['A sin(W t) + l1 sin(a1)', '-l1 cos(a1)']}
  - {name: two, mass: m2, position: ['A sin(W t) + l1 sin(a1) + l2 sin(a2)',
                                     '-l1 cos(a1) - l2 cos(a2)']}
"""


def test_double_pendulum_on_a_shaken_pivot_equals_lagranges_method(tmp_path):
    spec = load_system_yaml(_write(tmp_path, SHAKEN_DOUBLE))
    der = ll.derive(spec, cache=False)
    a1, a2 = me.dynamicsymbols("a1 a2")
    t = me.dynamicsymbols._t
    m1, m2, l1, l2, A, W, g = sp.symbols("m1 m2 l1 l2 A W g")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    pivot = O.locatenew("pivot", A * sp.sin(W * t) * N.x)
    P1 = pivot.locatenew("P1", l1 * sp.sin(a1) * N.x - l1 * sp.cos(a1) * N.y)
    P2 = P1.locatenew("P2", l2 * sp.sin(a2) * N.x - l2 * sp.cos(a2) * N.y)
    bodies = []
    for name, P, mass in (("one", P1, m1), ("two", P2, m2)):
        P.set_vel(N, P.pos_from(O).dt(N))
        b = me.Particle(name, P, mass)
        b.potential_energy = mass * g * P.pos_from(O).dot(N.y)
        bodies.append(b)
    L = me.Lagrangian(N, *bodies)
    theirs = _engine_symbols(_lagranges_equations(L, [a1, a2]), [a1, a2], t)
    _equal_at_random_points(sp.Matrix(der.equations), theirs, spec)
    assert der.checks["euler_lagrange_residual"].ok


REELED = """
id: reeled_pendulum
title: A pendulum whose string is reeled in and out
coordinates:
  - {name: th, latex: '\\theta', unit: rad}
parameters:
  - {name: m, default: 1.0, min: 0.01, max: 10, unit: kg, positive: true}
  - {name: l, default: 1.0, min: 0.5, max: 3, unit: m, positive: true}
  - {name: a, default: 0.2, min: 0, max: 0.4, unit: m}
  - {name: W, default: 3, min: 0, max: 50, unit: rad/s}
  - {name: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
kinetic: '1/2 m ((l + a sin(W t))^2 th_dot^2 + (a W cos(W t))^2)'
potential: '-m g (l + a sin(W t)) cos(th)'
"""


def test_a_mass_matrix_that_depends_on_t_gains_dD_dt_qdot(tmp_path):
    """D(t) = m ℓ(t)²: d/dt (D θ̇) = D θ̈ + (∂D/∂t) θ̇, the term the chain rule on q alone
    would miss (the string's length changing makes the Coriolis-like 2 m ℓ ℓ̇ θ̇)."""
    spec = load_system_yaml(_write(tmp_path, REELED))
    der = ll.derive(spec, cache=False)
    th = me.dynamicsymbols("th")
    t = me.dynamicsymbols._t
    m, l, a, W, g = sp.symbols("m l a W g")
    ell = l + a * sp.sin(W * t)
    T = m * (ell**2 * th.diff(t) ** 2 + (ell.diff(t)) ** 2) / 2
    V = -m * g * ell * sp.cos(th)
    theirs = _engine_symbols(_lagranges_equations(T - V, [th]), [th], t)
    _equal_at_random_points(sp.Matrix(der.equations), theirs, spec)
    assert TIME in der.mass_matrix.free_symbols


# --- the numeric side carries t ---------------------------------------------------------------
@pytest.fixture(scope="module")
def kapitza():
    return compile_model(ll.derive(load_system_yaml(KAPITZA)))


def test_numpy_and_c_kernels_agree_at_random_times_and_follow_t(kapitza):
    if kapitza.c is None:
        pytest.skip("no C compiler: the C backend is not built")
    rng = np.random.default_rng(3)
    numpy_model = kapitza.with_backend("numpy")
    p = kapitza.params_array()
    for _ in range(10):
        q, v, t = rng.uniform(-3, 3, 1), rng.uniform(-3, 3, 1), rng.uniform(0, 20)
        a_c = kapitza.forward_dynamics(q, v, [0.0], p, t=t)
        a_np = numpy_model.forward_dynamics(q, v, [0.0], p, t=t)
        assert np.allclose(a_c, a_np, rtol=1e-12, atol=1e-12)
    # the drive is felt: the acceleration at the same state differs from one time to another
    l, A, W, g = (p[kapitza.parameter_names.index(k)] for k in ("l", "A", "W", "g"))
    q, v = np.array([2.0]), np.array([0.0])
    a0 = kapitza.forward_dynamics(q, v, [0.0], p, t=0.0)
    a1 = kapitza.forward_dynamics(q, v, [0.0], p, t=math.pi / 2 / W)  # cos(W t) = 0
    assert np.allclose(a0, -(g - A * W**2) / l * np.sin(q), rtol=1e-12)
    assert np.allclose(a1, -g / l * np.sin(q), rtol=1e-9)
    # batched: one time per row
    ts = np.array([0.0, math.pi / 2 / W])
    a = numpy_model.forward_dynamics(np.array([[2.0], [2.0]]), np.zeros((2, 1)), [0.0], p, t=ts)
    assert np.allclose(a[:, 0], [a0[0], a1[0]], rtol=1e-9)


@pytest.mark.parametrize("integrator", ["rk4", "rk45"])
def test_the_ledger_balances_the_jacobi_integral_with_the_drives_work(kapitza, integrator):
    tr = simulate(
        kapitza,
        [math.pi - 0.3],
        [0.0],
        duration=1.0,
        dt=2e-4,  # rk45 adapts its own steps between these samples
        integrator=integrator,
        max_samples=5001,
        rtol=1e-10,
        atol=1e-12,
    )
    assert tr.warning is None
    h = tr.energy  # the ledger's T₂ + (V − T₀)
    swing = np.ptp(h)
    assert swing > 1.0  # the drive does work: h is far from conserved ...
    # ... and the ledger's work, the drive's −∂L/∂t included, accounts for all of it
    # (W by the trapezoid rule over the samples, 0.2 ms apart)
    assert np.max(np.abs(h - h[0] - tr.work)) < 1e-3 * swing
    # without the drive's power the work would be zero (no input, no damper)
    assert np.max(np.abs(tr.power)) > 10.0


def test_a_session_of_the_driven_pendulum_keeps_its_ledger(kapitza):
    """The live session's work comes out of the same RK4 (the C code, stage by stage at its
    own time): E − E₀ − W is the integrator's error only (RK4 at 1 ms, 16 steps per
    period of a 100 rad/s drive), small beside the drive's work."""
    s = Session("k", kapitza, q0=[math.pi - 0.3])
    E0 = s.kinetic_energy + s.potential_energy
    swing = residual = 0.0
    for _ in range(60):
        s.advance(1 / 60)
        snap = s.snapshot()  # T and V of this very state
        E = snap["kinetic_energy"] + snap["potential_energy"]
        swing = max(swing, abs(E - E0))
        residual = max(residual, abs(E - E0 - snap["work"]))
    assert s.warning is None and s.running
    assert math.isclose(s.t, 1.0, abs_tol=1e-9)
    assert swing > 1.0  # the drive moved the energy: its work is not zero ...
    assert residual < 1e-4 * swing  # ... and the ledger has all of it


def test_the_midpoint_rule_is_refused_for_a_driven_system(kapitza):
    with pytest.raises(SessionError, match="explicit time"):
        Session("k", kapitza, integrator="midpoint")
    with pytest.raises(ValueError, match="explicit time"):
        simulate(kapitza, [3.0], [0.0], duration=0.1, integrator="midpoint")


# --- physics: Kapitza's inverted pendulum -------------------------------------------------------
def _largest_tilt(model, W: float) -> float:
    """max |θ − π| over 3 s from 0.1 rad off upright, at rest, pivot shaken at W."""
    tr = simulate(model, [math.pi - 0.1], [0.0], duration=3.0, dt=2e-4, params={"W": W})
    assert tr.warning is None
    return float(np.max(np.abs(tr.q[:, 0] - math.pi)))


def test_kapitza_the_upright_is_stable_when_shaken_fast_and_falls_when_slow(kapitza):
    """The classic criterion: the upright is stable where A² W² > 2 g l (Landau & Lifshitz
    §30). Shaken at twice the critical W it stays within a few tenths of a radian; at half
    of it, it falls over."""
    p = dict(zip(kapitza.parameter_names, kapitza.params_array(), strict=True))
    W_critical = math.sqrt(2 * p["g"] * p["l"]) / p["A"]
    assert _largest_tilt(kapitza, 2 * W_critical) < 0.25
    assert _largest_tilt(kapitza, W_critical / 2) > 1.5


# --- a live session through the API -------------------------------------------------------------
def test_a_session_of_the_kapitza_pendulum_runs_through_the_api():
    app = create_app(Settings(warm=False, session_limit=100, sessions_per_client=100))
    with TestClient(app) as client:
        r = client.post("/api/sessions", json={"system": "kapitza_pendulum", "q0": [3.0]})
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        deadline = time.monotonic() + 20
        s = client.get(f"/api/sessions/{sid}").json()
        while s["t"] < 0.3 and time.monotonic() < deadline:
            time.sleep(0.05)
            s = client.get(f"/api/sessions/{sid}").json()
        # it runs (the ticker steps it with its clock), is not paused by the blow-up check
        # though its energy moves with the drive, and keeps the ledger
        assert s["t"] >= 0.3 and s["running"] and s["warning"] is None, s
        E = s["kinetic_energy"] + s["potential_energy"]
        r = client.patch(f"/api/sessions/{sid}", json={"running": False})
        assert r.status_code == 200, r.text
        s = client.get(f"/api/sessions/{sid}").json()
        E = s["kinetic_energy"] + s["potential_energy"]
        r = client.patch(f"/api/sessions/{sid}", json={"reset": True, "running": False})
        E0 = r.json()["kinetic_energy"] + r.json()["potential_energy"]
        assert abs(E - E0 - s["work"]) < 1e-5 * max(1.0, abs(s["work"])), (E, E0, s)
        r = client.get("/api/systems/kapitza_pendulum/derivation")
        assert r.status_code == 200, r.text
        assert "explicit_time" in [st["id"] for st in r.json()["steps"]]
        client.delete(f"/api/sessions/{sid}")


# --- systems without t: untouched ------------------------------------------------------------
def test_a_system_without_t_takes_no_time_anywhere():
    der = ll.derive(ll.load_system("inverted_pendulum"))
    assert not der.spec.time_dependent
    assert der.explicit_time is None and der.drive_power is None
    assert "explicit_time" not in [s.id for s in der.steps]
    model = compile_model(der)
    p = model.params_array()
    assert model.params_at(p, 5.0) is p  # the very array: t is not appended, nor copied
    assert model.kernel_parameters == der.spec.params
    a = model.forward_dynamics([0.3], [0.1], [0.0], p)
    assert np.array_equal(a, model.forward_dynamics([0.3], [0.1], [0.0], p, t=123.0))


# --- the YAML side ---------------------------------------------------------------------------
def test_a_driven_support_loads_derives_and_names_its_drive(tmp_path):
    text = (SYSTEMS / "damped_pendulum.yaml").read_text()
    driven = text.replace(
        "position: ['l sin(th)', '-l cos(th)']",
        "position: ['l sin(th)', '-l cos(th) + A cos(W t)']",
    ).replace(
        "parameters:\n",
        "parameters:\n"
        "  - {name: A, default: 0.1, min: 0, max: 1}\n"
        "  - {name: W, default: 10, min: 0, max: 100}\n",
    )
    assert driven != text
    der = ll.derive(load_system_yaml(_write(tmp_path, driven), derivable=True), cache=False)
    steps = {s.id: s for s in der.steps}
    assert {"explicit_time", "dissipation"} <= set(steps)
    assert "∂/∂t" in steps["ddt"].text
    assert "drive does work" in steps["explicit_time"].text
    assert "Jacobi integral" in steps["explicit_time"].text
    # a name that is merely unknown keeps its own message
    with pytest.raises(ContentError, match="unknown name 'k2'"):
        load_system_yaml(_write(tmp_path, text.replace("'1/2 b th_dot^2'", "'1/2 k2 th_dot^2'")))


def test_a_parameter_named_t_is_refused_with_a_reason(tmp_path):
    text = (SYSTEMS / "damped_pendulum.yaml").read_text().replace("{name: b,", "{name: t,")
    text = text.replace("'1/2 b th_dot^2'", "'1/2 t th_dot^2'")
    with pytest.raises(ContentError, match="'t' is the time"):
        load_system_yaml(_write(tmp_path, text))


def test_a_body_turned_by_the_time_is_refused_with_a_reason(tmp_path):
    text = (SYSTEMS / "damped_pendulum.yaml").read_text()
    text = text.replace(
        "    position: ['l sin(th)', '-l cos(th)']",
        "    position: ['l sin(th)', '-l cos(th)']\n    angle: 'th + t'\n    inertia: '0.1'",
    )
    with pytest.raises(ContentError, match="angle names the time"):
        load_system_yaml(_write(tmp_path, text), derivable=True)


# --- the 3D view ----------------------------------------------------------------------------
def test_the_3d_view_moves_the_pivot_with_the_sessions_clock(kapitza):
    from lagrangelab.scenes import compile_scene, describe

    scene = compile_scene(describe(kapitza.der))
    s = Session("k", kapitza, q0=[math.pi], running=False)
    p0 = s.scene_params()
    s.resume([math.pi], [0.0], t=math.pi / 2 / p0[kapitza.parameter_names.index("W")])
    p1 = s.scene_params()
    assert p0[-1] == 0.0 and p1[-1] == s.t  # the time rides last, as in the kernels
    pose = scene.pose([[math.pi], [math.pi]], [[0.0], [0.0]], [[0.0], [0.0]], np.array([p0, p1]))
    A = p0[kapitza.parameter_names.index("A")]
    # the pivot (the rod's start) at A cos(W t): up by A at t = 0, at the middle a quarter
    # period later
    rod = [sg.name for sg in scene.desc.look.segments].index("seg1_rod")
    assert np.allclose(pose.segment_position[rod, :, 1], [A, 0.0], atol=1e-12)


@pytest.mark.browser
def test_the_kapitza_page_shows_the_drive_and_runs(base_url, browser):
    """The system page of a driven system: its explicit-time step renders, the session's
    clock runs, and neither the page nor the drive's energy pauses it."""
    import json
    import urllib.request

    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{base_url}/systems/kapitza_pendulum")
    page.wait_for_selector("body[data-ready='true']")
    page.wait_for_selector("#derivation .katex")
    text = page.inner_text("#derivation")
    assert "Explicit time: the drive" in text
    assert "∂/∂t" in text
    session = page.evaluate("document.body.dataset.session")
    with urllib.request.urlopen(f"{base_url}/api/sessions/{session}") as r:
        first = json.load(r)
    page.wait_for_timeout(800)
    with urllib.request.urlopen(f"{base_url}/api/sessions/{session}") as r:
        later = json.load(r)
    assert later["t"] > first["t"] and later["warning"] is None, later
    assert errors == []
    page.close()


def test_the_exported_and_substituted_equations_carry_the_drive():
    from lagrangelab.export import derivation_to_dict, substitute_to_dict

    der = ll.derive(load_system_yaml(KAPITZA), cache=False)
    d = derivation_to_dict(der)
    assert d["results"]["explicit_time_force"]["expr"] == [str(der.explicit_time[0])]
    assert "∂/∂t" in d["results"]["equations"]["form"]
    p = {**der.spec.defaults(), "W": 10.0}
    sub = substitute_to_dict(der, p, digits=4)
    drive = p["m"] * p["A"] * p["W"] ** 2 * p["l"]  # the pivot's m A W² l sin θ cos(W t)
    assert (
        rf"{drive:g} \sin{{\left(\theta \right)}} \cos{{\left(10 t \right)}}"
        in (sub["results"]["equations"]["latex"])
    )


def test_see_your_answer_move_is_not_offered_for_a_driven_system():
    """The lesson's equation of motion is a piece of a model, which would be offered on a
    system without t; the answer's motion does not carry the time, so it is not offered."""
    app = create_app(Settings(warm=False, viewer=False, attempts_url="sqlite://"))
    with TestClient(app) as c:
        r = c.get("/api/lessons/driven-pivot")
    app.state.sandbox.close()
    assert r.status_code == 200, r.text
    assert [(e["id"], e["motion"]) for e in r.json()["exercises"]] == [("kapitza-eom", False)]


def test_t_in_a_shape_of_a_system_not_driven_in_time_is_a_mistake_at_its_line(tmp_path):
    # a new instructor's trial: the bead's hoop drawn turning with t, its physics in the
    # turning frame (no t): every frame of the page failed with NameError 't', and the
    # checker said nothing
    f = tmp_path / "hoop.yaml"
    f.write_text(
        """id: turning_hoop
title: Bead on a turning hoop
coordinates:
  - {name: th, latex: '\\\\theta', unit: rad}
parameters:
  - {name: m, default: 0.1, min: 0.01, max: 2, unit: kg, positive: true}
  - {name: R, default: 0.5, min: 0.1, max: 2, unit: m, positive: true}
  - {name: w, default: 7, min: 0, max: 20, unit: rad/s}
  - {name: g, default: 9.81, min: 0, max: 30, unit: m/s^2}
kinetic: '1/2 m R^2 (th_dot^2 + w^2 sin(th)^2)'
potential: '-m g R cos(th)'
visual:
  - {name: axis, shape: rod, from: [0, -1, 0], to: [0, 1, 0], radius: 0.01}
  - {name: bead, shape: sphere, radius: 0.04,
     at: ['R sin(th) cos(w t)', '-R cos(th)', 'R sin(th) sin(w t)']}
""",
        encoding="utf-8",
    )
    with pytest.raises(ContentError) as caught:
        load_system_yaml(f)
    assert caught.value.line == 14 and "'bead' names the time t" in str(caught.value)
    # the same shape in the system's own coordinates is fine
    f.write_text(f.read_text().replace("cos(w t)", "1").replace("R sin(th) sin(w t)", "0"))
    assert load_system_yaml(f).id == "turning_hoop"
