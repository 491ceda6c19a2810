"""Systems written in YAML get the whole derivation; mistakes name the file and line."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import lagrangelab as ll
from lagrangelab.content.system_yaml import EXAMPLES, ContentError, load_system_yaml
from lagrangelab.numeric.simulate import simulate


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
