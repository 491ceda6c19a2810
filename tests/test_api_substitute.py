"""``POST /api/systems/{id}/substitute``: the numbers put into the equations, θ evaluated.

θ is checked by meaning, not by its digits: Y(q, q̇, q̈) θ must equal the compiled inverse
dynamics at random states, for the full regressor and for the base parameters. The LaTeX
is checked for the coefficients a student would compute by hand (Spong 6.4.2:
d₁₂ = m₂(lc₂² + l₁ lc₂ cos q₂) + I₂).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from fastapi.testclient import TestClient

import lagrangelab as ll
from lagrangelab import export
from lagrangelab.app import Settings, create_app
from lagrangelab.export import substitute_to_dict


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        yield c


def _post(client, system_id, **body):
    r = client.post(f"/api/systems/{system_id}/substitute", json=body)
    assert r.status_code == 200, r.text
    return r.json()


def test_planar_elbow_numbers_in_d_c_g_and_the_equations(client):
    out = _post(client, "planar_elbow", params={"m2": 1.2})
    assert out["params"]["m2"] == 1.2 and out["params"]["l1"] == 1.0 and out["digits"] == 4
    res = out["results"]
    # d₁₂ = m₂ lc₂² + I₂ + m₂ l₁ lc₂ cos q₂ = 0.192 + 0.043 + 0.48 cos q₂
    D = res["mass_matrix"]["latex"]
    assert r"0.48 \cos{\left(q_2 \right)} + 0.235" in D, D
    assert r"0.96 \cos{\left(q_2 \right)}" in D  # d₁₁ has 2 m₂ l₁ lc₂ cos q₂
    # g₁ = (m₁ lc₁ + m₂ l₁) g cos q₁ + m₂ lc₂ g cos(q₁ + q₂) = 16.68 cos q₁ + 4.709 cos(…)
    assert r"16.68 \cos{\left(q_1 \right)}" in res["gravity"]["latex"]
    assert r"4.709 \cos{\left(q_1 + q_2 \right)}" in res["gravity"]["latex"]
    assert r"\dot{q}_2" in res["coriolis_matrix"]["latex"]
    eq = res["equations"]["latex"]
    assert eq.startswith(r"\begin{aligned}") and eq.count("&=") == 2 and r"\tau_1" in eq
    assert all(r["substituted"] == r["total"] for r in res.values())
    assert out["notes"] == []


def test_fewer_digits_and_every_number_rounded(client):
    out = _post(client, "cartpole", params={"m": 0.123456, "l": 0.7}, digits=3)
    eq = out["results"]["equations"]["latex"]
    assert r"1.12 \ddot{x}" in eq, eq  # M + m = 1.123456
    assert "0.123456" not in str(out["results"]) and "0.0864" in eq  # m l = 0.0864192
    assert out["parameter_vector"]["latex"][:3] == ["1", "0.123", "0.0864"]


@pytest.mark.parametrize("system_id", ["cartpole", "planar_elbow", "mls_3link"])
def test_theta_times_y_is_the_inverse_dynamics(client, derived, system_id):
    """Y(q, q̇, q̈) θ(p) = τ at random states, for θ and for the base parameters."""
    der = derived(system_id)
    spec = der.spec
    rng = np.random.default_rng(5)
    # somewhere inside every range, not the defaults
    p = {
        par.name: float(par.default + (par.max - par.default) * rng.uniform(0, 0.2))
        for par in spec.parameters
    }
    out = _post(client, system_id, params=p)
    model = ll.compile(der)
    args = (*der.q, *der.q_dot, *der.q_ddot)
    for Y, key in ((der.regressor.Y, "parameter_vector"), (der.base.Y, "base_parameters")):
        theta = np.array(out[key]["values"])
        Y_of = sp.lambdify(args, Y, "numpy")
        for _ in range(3):
            q, qd, qdd = rng.normal(size=(3, spec.n))
            tau = model.inverse_dynamics(q, qd, qdd, model.params_array(p))
            assert np.allclose(np.asarray(Y_of(*q, *qd, *qdd), float) @ theta, tau), key


def test_puma_gravity_and_b_substituted_d_and_c_not(derived):
    """The PUMA's D and C entries have up to ~19 000 operations: those two matrices (and so
    the equations) are left out with a note; g and B are substituted."""
    der = derived("puma560")
    out = substitute_to_dict(der, der.spec.defaults())
    res = out["results"]
    assert res["gravity"]["substituted"] == res["gravity"]["total"] == 6
    assert r"37.23 \cos{\left(q_2 \right)}" in res["gravity"]["latex"]  # (m₂ + …) a₂ g
    assert res["input_matrix"]["substituted"] == 36
    for key in ("mass_matrix", "coriolis_matrix", "equations"):
        assert res[key]["latex"] is None and res[key]["substituted"] == 0, key
        assert "not substituted" in res[key]["note"]
    assert len(out["notes"]) == 2 and "more than 600 operations" in out["notes"][0]
    assert out["parameter_vector"] is None  # the PUMA's symbolic regressor is not expanded


def test_repeats_are_cached(client, monkeypatch):
    """A slider dragged back to a value it had is answered from the cache, not substituted
    again (how fast a substitution is belongs to bench/, not here)."""
    calls = []
    substituted = export._substituted
    monkeypatch.setattr(export, "_substituted", lambda *a: calls.append(a) or substituted(*a))
    first = _post(client, "mls_3link", params={"m3": 1.3})
    again = _post(client, "mls_3link", params={"m3": 1.3})
    assert len(calls) == 1 and again == first
    _post(client, "mls_3link", params={"m3": 1.31})
    assert len(calls) == 2


@pytest.mark.parametrize(
    "body, loc, text",
    [
        ({"params": {"m2": 100}}, ["body", "params", "m2"], "m2 must be in [0.001, 50] kg"),
        ({"params": {"m2": 0}}, ["body", "params", "m2"], "and > 0"),
        ({"params": {"mass": 1}}, ["body", "params", "mass"], "unknown parameter 'mass'"),
        ({"digits": 1}, ["body", "digits"], "integer in [2, 8]"),
        ({"digits": 12}, ["body", "digits"], "integer in [2, 8]"),
        ({"q": [0, 0]}, ["body", "q"], "Extra inputs"),
    ],
)
def test_422_names_the_field_and_range(client, body, loc, text):
    r = client.post("/api/systems/planar_elbow/substitute", json=body)
    assert r.status_code == 422, r.text
    err = r.json()["detail"][0]
    assert err["loc"] == loc and text in err["msg"], err


def test_non_finite_and_unknown_system(client):
    raw = '{"params": {"m2": NaN}}'
    r = client.post(
        "/api/systems/planar_elbow/substitute",
        content=raw,
        headers={"content-type": "application/json"},
    )
    assert r.status_code == 422, r.text
    r = client.post("/api/systems/nope/substitute", json={})
    assert r.status_code == 404 and "nope" in r.text
