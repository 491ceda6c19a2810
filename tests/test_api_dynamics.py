"""``POST /api/systems/{id}/dynamics`` and ``/simulate``: contract and validation (422)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fastapi.testclient import TestClient

from lagrangelab.app import Settings, create_app


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False))) as c:
        yield c


def test_dynamics_forward_and_inverse(client):
    body = {"q": [0.3, -0.2], "qd": [0.5, 1.0], "tau": [1.0, 0.5]}
    r = client.post("/api/systems/planar_elbow/dynamics", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    D = np.array(out["mass_matrix"])
    assert D.shape == (2, 2) and np.allclose(D, D.T)
    qdd = out["qdd"]
    r2 = client.post(
        "/api/systems/planar_elbow/dynamics", json={"q": body["q"], "qd": body["qd"], "qdd": qdd}
    )
    assert np.allclose(r2.json()["tau"], body["tau"])
    assert out["kinetic_energy"] > 0


def test_dynamics_params_change_the_numbers(client):
    base = {"q": [0.0], "qd": [1.0]}
    r1 = client.post("/api/systems/inverted_pendulum/dynamics", json=base).json()
    r2 = client.post(
        "/api/systems/inverted_pendulum/dynamics", json=base | {"params": {"m": 2.0}}
    ).json()
    assert math.isclose(r2["kinetic_energy"], 2 * r1["kinetic_energy"])


@pytest.mark.parametrize(
    "body, loc, text",
    [
        ({"q": [0.1], "qd": [0.0, 0.0]}, "q", "must have 2 entries"),
        ({"q": [0.1, 0.2], "qd": [0.0]}, "qd", "must have 2 entries"),
        (
            {"q": [0.1, 0.2], "qd": [0, 0], "params": {"m1": -1}},
            "m1",
            "m1 must be in [0.001, 50] kg",
        ),
        ({"q": [0.1, 0.2], "qd": [0, 0], "params": {"mass": 1}}, "mass", "unknown parameter"),
        ({"q": [0.1, 0.2], "qd": [0, 0], "extra": 1}, "extra", "Extra inputs"),
    ],
)
def test_dynamics_bad_input_is_422_naming_the_field(client, body, loc, text):
    r = client.post("/api/systems/planar_elbow/dynamics", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert any(loc in map(str, d["loc"]) for d in detail), detail
    assert any(text in d["msg"] for d in detail), detail


def test_non_finite_numbers_are_422(client):
    r = client.post(
        "/api/systems/planar_elbow/dynamics",
        content='{"q": [NaN, 0], "qd": [0, 0]}',
        headers={"content-type": "application/json"},
    )
    assert r.status_code == 422


def test_unknown_system_is_404_listing_known_ids(client):
    r = client.post("/api/systems/nope/dynamics", json={"q": [0], "qd": [0]})
    assert r.status_code == 404 and "cartpole" in r.json()["detail"]


def test_simulate_returns_a_trajectory(client):
    body = {
        "q0": [0.0, 0.2],
        "qd0": [0, 0],
        "duration": 2.0,
        "dt": 0.002,
        "input": {"type": "lqr"},
        "samples": 101,
    }
    r = client.post("/api/systems/cartpole/simulate", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert len(out["t"]) == 101 and len(out["q"][0]) == 2
    assert out["warning"] is None and abs(out["q"][-1][1]) < 0.1
    assert out["t"][-1] == pytest.approx(2.0)


@pytest.mark.parametrize(
    "patch, loc, text",
    [
        ({"dt": 0.1}, "dt", "in [1e-06, 0.05] (s)"),
        ({"dt": 0}, "dt", "in [1e-06, 0.05] (s)"),
        ({"duration": 100}, "duration", "in (0, 60] (s)"),
        ({"duration": 60, "dt": 1e-5}, "dt", "cap of 600000"),
        ({"samples": 10**6}, "samples", "integer in [2, 5000]"),
        ({"integrator": "euler"}, "integrator", "rk4"),
        ({"input": {"type": "pd"}}, "type", "fully actuated"),
        ({"input": {"type": "constant", "values": [1, 2]}}, "values", "list of 1 numbers"),
    ],
)
def test_simulate_bad_input_is_422(client, patch, loc, text):
    body = {"q0": [0.0, 0.2], "qd0": [0, 0], "duration": 1.0} | patch
    r = client.post("/api/systems/cartpole/simulate", json=body)
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert any(loc in map(str, d["loc"]) for d in detail), detail
    assert any(text in d["msg"] for d in detail), detail


def test_blow_up_is_a_warning_not_a_500(client):
    body = {"q0": [0, 0], "qd0": [80, -120], "duration": 5.0, "dt": 0.05}
    r = client.post("/api/systems/planar_elbow/simulate", json=body)
    assert r.status_code == 200, r.text
    assert "stopped" in r.json()["warning"]
