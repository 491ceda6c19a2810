"""Systems written in YAML get the whole derivation; mistakes name the file and line."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.numeric.simulate import simulate
from lagrangelab.systems.yaml_loader import EXAMPLES, ContentError, load_system_yaml


def test_spring_pendulum_equations_of_motion():
    der = ll.derive(load_system_yaml(EXAMPLES / "spring_pendulum.yaml"), cache=False)
    r, th, rd, thd, rdd, thdd, m, k, r0, g = sp.symbols(
        "r theta r_dot theta_dot r_ddot theta_ddot m k r0 g"
    )
    e1 = m * rdd - m * r * thd**2 - m * g * sp.cos(th) + k * (r - r0)
    e2 = m * r**2 * thdd + 2 * m * r * rd * thd + m * g * r * sp.sin(th)
    assert sp.simplify(der.equations[0] - e1) == 0
    assert sp.simplify(der.equations[1] - e2) == 0
    assert all(c.ok for c in der.checks.values())


def test_spring_pendulum_simulates_conserving_energy():
    model = ll.compile(ll.derive(load_system_yaml(EXAMPLES / "spring_pendulum.yaml")))
    tr = simulate(model, [1.2, 0.5], [0.0, 0.0], duration=5.0, dt=1e-3)
    E = tr.energy
    assert tr.warning is None and np.max(np.abs(E - E[0])) < 1e-8 * max(1, abs(E[0]))


@pytest.mark.parametrize(
    "text, line, message",
    [
        (
            "id: x\ntitle: X\ncoordinates:\n  - {name: q}\nkinetic: 'q_dot^2'\npotential: 'k2 q'\n",
            6,
            "unknown name 'k2'",
        ),
        (
            "id: x\ntitle: X\ncoordinates:\n  - {name: q}\nparameters:\n  - {name: m, default: 1}\n"
            "kinetic: 'm q_dot^2'\n",
            6,
            "needs 'min'",
        ),
        (
            "id: x\ntitle: X\ncoordinates:\n  - {name: q}\nkinetic: 'q_dot^2'\n"
            "potential: 'q_dot q'\n",
            1,
            "depends on velocities",
        ),
        ("id: x\ntitle: X\ncoordinates: [\n", 4, "not valid YAML"),
        (
            "id: x\ntitle: X\ncoordinates:\n  - {name: q}\nkinetic: '__import__(1)'\n",
            5,
            "unexpected",
        ),
        (
            "id: x\ntitle: X\ncoordinates:\n  - {name: q}\nkinetic: !!python/object:os.system x\n",
            None,
            "not valid YAML",
        ),
    ],
)
def test_mistakes_name_file_and_line(tmp_path, text, line, message):
    f = tmp_path / "broken.yaml"
    f.write_text(text)
    with pytest.raises(ContentError, match=message) as e:
        load_system_yaml(f)
    assert str(e.value).startswith("broken.yaml:")
    if line is not None:
        assert e.value.line == line, str(e.value)


def test_inputs_have_a_range_with_a_default(tmp_path):
    f = tmp_path / "pushed.yaml"
    f.write_text(
        "id: pushed\ntitle: Pushed\ncoordinates:\n  - {name: x, unit: m}\n"
        "inputs:\n  - {name: F, unit: N, min: -3, max: 5}\n  - {name: G}\n"
        "kinetic: 'x_dot^2 / 2'\npotential: '0'\npower: 'F x_dot + G x_dot'\n"
    )
    spec = load_system_yaml(f)
    assert [(i.min, i.max) for i in spec.inputs] == [(-3.0, 5.0), (-20.0, 20.0)]
    f.write_text(f.read_text().replace("min: -3", "min: 1"))
    with pytest.raises(ContentError, match="must be finite and contain 0"):
        load_system_yaml(f)


def test_yaml_system_through_the_api(tmp_path, monkeypatch):
    from fastapi.testclient import TestClient

    from lagrangelab.app import Settings, create_app

    monkeypatch.setenv("LAGRANGELAB_CACHE", str(tmp_path))
    with TestClient(create_app(Settings(warm=False))) as client:
        r = client.get("/api/systems/spring_pendulum/derivation")
        assert r.status_code == 200, r.text
        assert r.json()["checks"]["skew_symmetry"]["ok"]
        r = client.post(
            "/api/systems/spring_pendulum/simulate",
            json={"q0": [1.2, 0.4], "qd0": [0, 0], "duration": 1.0},
        )
        assert r.status_code == 200 and r.json()["warning"] is None


def test_declared_visuals_and_initial_state_reach_the_scene_and_the_session():
    from lagrangelab.scenes import compile_scene, describe
    from lagrangelab.simulation.session import Session

    spec = load_system_yaml(EXAMPLES / "spring_pendulum.yaml")
    assert spec.initial_q == (1.2, 0.6)
    der = ll.derive(spec)
    desc = describe(der)
    kinds = {sh.name: sh.kind for sh in desc.look.shapes}
    assert kinds == {"spring": "rod", "pivot": "box", "ball": "sphere"}
    params = np.array([spec.defaults()[p.name] for p in spec.parameters])
    pose = compile_scene(desc).pose(np.array(spec.initial_q), np.zeros(2), [], params).row(0)
    (ball_at,) = [p for name, (p, _w) in pose.frames.items() if name.endswith("ball")]
    assert np.allclose(ball_at[:2], [1.2 * np.sin(0.6), -1.2 * np.cos(0.6)])
    session = Session("s", ll.compile(der))
    assert np.allclose(session.q0, [1.2, 0.6])


def test_unknown_keys_are_mistakes(tmp_path):
    text = (EXAMPLES / "spring_pendulum.yaml").read_text(encoding="utf-8")
    for old, new, message in (
        ("potential:", "potental:", "unknown system key 'potental'"),
        ("positive: true}", "positve: true}", "unknown parameter key 'positve'"),
        ("    mass: m", "    mas: m", "unknown body key 'mas'"),
    ):
        f = tmp_path / "typo.yaml"
        f.write_text(text.replace(old, new, 1), encoding="utf-8")
        with pytest.raises(ContentError, match=r"typo\.yaml:[0-9]+:") as e:
            load_system_yaml(f)
        assert message in str(e.value)


@pytest.mark.parametrize(
    "visual, message",
    [
        ("  - {shape: cone, at: bob}\n", "'shape' is sphere, box or rod"),
        ("  - {shape: rod, from: [0, 0], to: nobody}\n", "'to' is a body (bob)"),
        ("  - {shape: sphere, at: bob, radius: 'k2'}\n", "unknown name 'k2'"),
        ("  - {shape: box, at: bob}\n", "a box needs 'size'"),
        ("  - {shape: sphere, at: bob, colour: red}\n", "unknown key 'colour'"),
    ],
)
def test_visual_mistakes_name_the_line(tmp_path, visual, message):
    text = (EXAMPLES / "spring_pendulum.yaml").read_text(encoding="utf-8")
    text = text.split("visual:")[0] + "visual:\n" + visual
    f = tmp_path / "bad.yaml"
    f.write_text(text, encoding="utf-8")
    line = text.count("\n")
    with pytest.raises(ContentError, match=f"bad.yaml:{line}:") as e:
        load_system_yaml(f)
    assert message in str(e.value)


def test_a_yaml_system_has_its_page_with_a_live_view(base_url, browser):
    """The whole pipeline for a system written only in YAML: derivation, session, 3D view."""
    import json
    import urllib.request

    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{base_url}/systems/spring_pendulum")
    page.wait_for_selector("body[data-ready='true']")
    page.wait_for_selector("#derivation .katex")
    session = page.evaluate("document.body.dataset.session")

    def state():
        with urllib.request.urlopen(f"{base_url}/api/sessions/{session}") as r:
            return json.load(r)

    first = state()
    assert first["q0"] == [1.2, 0.6] and first["warning"] is None
    page.wait_for_timeout(500)
    assert state()["t"] > first["t"]  # it moves
    assert page.locator("#viewer iframe").count() == 1
    assert errors == []
    page.close()
