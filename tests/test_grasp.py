"""The grasp (lesson 15): fingertip Jacobians, τ = Jᵀ F, the balance of the box, the API
and the widget in the lesson page.

References: finite differences of the declared fingertip positions for J; the engine's
own input matrix, derived from the system file's input *power*, for Jᵀ (the YAML's power
and its fingertips must agree); Newton's laws on the box for the balance.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from fastapi.testclient import TestClient

import lagrangelab as ll
from browsing import NO_WEBGL, needs_browser, needs_npm
from lagrangelab.app import Settings, create_app
from lagrangelab.mechanics.grasp import GraspError, grasp_model
from lagrangelab.numeric.grasp import analyse, balancing_forces, compile_grasp

POSE = [-2.0, 1.3, 2.0 - np.pi, -1.3]


@pytest.fixture(scope="module")
def spec():
    return ll.load_system("two_fingers")


@pytest.fixture(scope="module")
def model(spec):
    return grasp_model(spec)


@pytest.fixture(scope="module")
def grasp(model):
    return compile_grasp(model)


def test_fingertip_jacobians_are_the_derivatives_of_the_tips(spec, grasp):
    p = spec.defaults()
    rng = np.random.default_rng(15)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 4)
        J = grasp.jacobians(q, p)
        h = 1e-6
        for i, (a, b) in enumerate(grasp.joints):
            for col, k in enumerate((a, b)):
                dq = np.zeros(4)
                dq[k] = h
                fd = (grasp.tips(q + dq, p)[i] - grasp.tips(q - dq, p)[i]) / (2 * h)
                np.testing.assert_allclose(J[i][:, col], fd, atol=1e-8)


def test_system_power_gives_jt_as_the_engine_derives_it(spec, model):
    """The YAML declares fingertip forces through their power f·ṗ; the engine's input
    matrix B then holds J_1ᵀ and J_2ᵀ — the same as the Jacobians of the fingertips."""
    der = ll.derive(spec, cache=False)
    B = der.input_matrix
    assert B[:, :4] == sp.eye(4)
    for i, f in enumerate(model.fingers):
        rows = [spec.q.index(sp.Symbol(j)) for j in f.joints]
        cols = [4 + 2 * i, 5 + 2 * i]
        block = sp.Matrix([[B[r, c] for c in cols] for r in rows])
        assert sp.simplify(block - f.JT) == sp.zeros(2, 2)
    assert model.fingers[0].det == sp.Symbol("l1") * sp.Symbol("l2") * sp.sin(sp.Symbol("q2"))


def test_force_of_torque_inverts_jt(model):
    f = model.fingers[0]
    tau = sp.Matrix(f.torques)
    assert sp.simplify(f.JT * f.force_of_torque - tau) == sp.zeros(2, 1)


def test_balance_holds_the_box_and_newton_agrees(spec, grasp):
    p = spec.defaults()
    m, mu, N = 0.2, 0.5, 3.0
    bal = balancing_forces(grasp, POSE, p, box_mass=m, squeeze=N, mu=mu)
    F = np.array(bal["forces"])
    tips = grasp.tips(POSE, p)
    c = tips.mean(axis=0)
    np.testing.assert_allclose(F.sum(axis=0), [0.0, m * 9.81], atol=1e-12)
    moment = sum((tips[i] - c)[0] * F[i, 1] - (tips[i] - c)[1] * F[i, 0] for i in range(2))
    assert abs(moment) < 1e-12
    J = grasp.jacobians(POSE, p)
    np.testing.assert_allclose(bal["tau"][:2], J[0].T @ F[0], atol=1e-12)
    assert bal["squeeze_min"] == pytest.approx(m * 9.81 / (2 * mu))  # level fingertips
    r = analyse(grasp, POSE, bal["tau"], p, box_mass=m, mu=mu)
    assert r["verdict"] == "held"
    np.testing.assert_allclose(r["forces"], F, atol=1e-9)


def test_uneven_fingertips_still_balance_with_the_moment(spec, grasp):
    p = spec.defaults()
    q = [-2.0, 1.2, 2.0 - np.pi, -1.35]
    bal = balancing_forces(grasp, q, p, box_mass=0.3, squeeze=4.0, mu=0.8)
    assert analyse(grasp, q, bal["tau"], p, box_mass=0.3, mu=0.8)["verdict"] == "held"
    F = np.array(bal["forces"])
    assert abs(F[0, 1] - F[1, 1]) > 1e-3  # the lower finger carries more


def test_each_verdict(spec, grasp):
    p = spec.defaults()
    bal = balancing_forces(grasp, POSE, p, box_mass=0.2, squeeze=3.0, mu=0.5)
    zero = analyse(grasp, POSE, [0, 0, 0, 0], p, box_mass=0.2, mu=0.5)
    assert zero["verdict"] == "slips" and "does not press" in zero["reason"]
    heavy = analyse(grasp, POSE, bal["tau"], p, box_mass=0.3, mu=0.5)
    assert heavy["verdict"] == "accelerates"
    assert heavy["acceleration"][1] == pytest.approx(-0.1 * 9.81 / 0.3)
    slippery = analyse(grasp, POSE, bal["tau"], p, box_mass=0.2, mu=0.3)
    assert slippery["verdict"] == "slips" and "cone" in slippery["reason"]
    straight = analyse(grasp, [-1.5, 0.0, 2.0 - np.pi, -1.3], bal["tau"], p, box_mass=0.2, mu=0.5)
    assert straight["verdict"] == "slips" and "singular" in straight["reason"]


def test_a_system_without_fingertips_is_refused():
    with pytest.raises(GraspError, match="tip1"):
        grasp_model(ll.load_system("planar_elbow"))


def test_lesson_exercises_match_the_model(model):
    """The typed answers of lesson 15 are the model's J_1ᵀ F_1 and det J_1."""
    from lagrangelab.content.course import Course

    course = Course()
    f = model.fingers[0]
    N, mb, g = sp.symbols("N mb g")
    tau = f.JT * sp.Matrix([N, mb * g / 2])
    assert sp.simplify(course.exercise("grasp-tau2-hold").expected - tau[1]) == 0
    assert sp.simplify(course.exercise("grasp-det").expected - f.det) == 0


# --- the API ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        yield c


def test_grasp_endpoints(client):
    r = client.get("/api/systems/two_fingers/grasp")
    assert r.status_code == 200, r.text
    data = r.json()
    assert [f["joints"] for f in data["fingers"]] == [["q1", "q2"], ["q3", "q4"]]
    assert r"\sin" in data["fingers"][0]["J"] and "J_1^T" in data["fingers"][0]["JT"]
    body = {"q": POSE, "tau": [0, 0, 0, 0], "box_mass": 0.2, "mu": 0.5, "squeeze": 3}
    r = client.post("/api/systems/two_fingers/grasp", json=body)
    assert r.status_code == 200, r.text
    first = r.json()
    assert first["verdict"] == "slips"
    body["tau"] = first["balance"]["tau"]
    held = client.post("/api/systems/two_fingers/grasp", json=body).json()
    assert held["verdict"] == "held" and held["net"] == pytest.approx([0, 0], abs=1e-9)
    assert {"tip1", "tip2", "elbow1"} <= set(held["drawing"]["points"])
    assert len(held["drawing"]["rods"]) == 4
    r = client.post("/api/systems/planar_elbow/grasp", json={"q": [0, 0], "tau": [0, 0]})
    assert r.status_code == 404 and "tip1" in r.json()["detail"]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"q": [0, 0, 0]}, "q"),
        ({"tau": [0, 0]}, "tau"),
        ({"q": [0, 9, 0, 0]}, "q"),
        ({"tau": [0, 50, 0, 0]}, "tau"),
        ({"box_mass": 0}, "box_mass"),
        ({"mu": 3}, "mu"),
        ({"squeeze": -1}, "squeeze"),
        ({"params": {"l1": 5}}, "params"),
        ({"params": {"nope": 1}}, "params"),
    ],
)
def test_grasp_rejects_bad_input(client, change, field):
    body = {"q": POSE, "tau": [0, 0, 0, 0], **change}
    r = client.post("/api/systems/two_fingers/grasp", json=body)
    assert r.status_code == 422, r.text
    assert field in str(r.json()["detail"][0]["loc"])


# --- the widget in the lesson page ------------------------------------------------------------
@needs_npm
@needs_browser
def test_grasp_widget_in_the_lesson_page(base_url, browser):
    page = browser.new_page(viewport={"width": 1300, "height": 1000})
    page.add_init_script(NO_WEBGL)  # the widget is SVG; the 3D view is not under test here
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(f"{base_url}/lessons/grasp")
        verdict = page.locator('.widget[data-widget="grasp"] .gr-verdict')
        verdict.wait_for()
        page.wait_for_function(
            "() => document.querySelector('.gr-verdict')?.textContent.startsWith('held')",
        )
        assert page.locator(".gr-picture line").count() >= 4  # links and arrows
        page.get_by_role("button", name="All torques 0").click()
        page.wait_for_function(
            "() => document.querySelector('.gr-verdict').textContent.startsWith('slips')",
        )
        page.get_by_role("button", name="Hold it: set the balancing torques").click()
        page.wait_for_function(
            "() => document.querySelector('.gr-verdict').textContent.startsWith('held')",
        )
        assert page.locator(".gr-formulas .katex").count() >= 6
        assert not errors, errors
    finally:
        page.close()
