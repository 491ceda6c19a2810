"""Least-squares identification of θ in Y θ = τ: ``numeric.identify`` and
``/api/systems/{id}/identify``.

The reference is Spong's closed form of the planar elbow (Ex. 6.4.2): the torques of the
simulated experiment equal d₁₁q̈₁ + d₁₂q̈₂ + h-terms + φ written out by hand, and the base
parameters equal I₁ + m₁ℓc₁² + m₂ℓ₁², I₂ + m₂ℓc₂², g(m₁ℓc₁ + m₂ℓ₁), g m₂ℓc₂, m₂ℓ₁ℓc₂ at the
simulated parameters. Noise-free data give them back exactly; the lecture's nine parameters
have rank 5 and only θ₄, θ₉ identifiable; noise on τ averages out while noise on q̈ biases.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

import lagrangelab as ll
from browsing import NO_WEBGL, needs_browser, needs_npm, watch
from lagrangelab.app import Settings, create_app
from lagrangelab.numeric.identify import excite, identify

URL = "/api/systems/{}/identify"
WEB = Path(__file__).resolve().parents[1] / "web"
NAMES = ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g")
PARAMS = {"m1": 1.3, "m2": 0.6, "l1": 0.9, "lc1": 0.4, "lc2": 0.3, "I1": 0.07, "I2": 0.03}


@pytest.fixture(scope="module")
def model():
    return ll.compile(ll.derive(ll.load_system("planar_elbow")))


@pytest.fixture(scope="module")
def data(model):
    return excite(model, 8.0, params=PARAMS, q_star=[-1.2, 0.8])


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        yield c


def spong_torques(q, qd, qdd, p):
    """Spong (6.4.18)–(6.4.25), written out by hand."""
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in NAMES)
    q1, q2 = q[:, 0], q[:, 1]
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(q2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * np.cos(q2)) + I2
    d22 = m2 * lc2**2 + I2
    h = -m2 * l1 * lc2 * np.sin(q2)
    phi1 = (m1 * lc1 + m2 * l1) * g * np.cos(q1) + m2 * lc2 * g * np.cos(q1 + q2)
    phi2 = m2 * lc2 * g * np.cos(q1 + q2)
    t1 = d11 * qdd[:, 0] + d12 * qdd[:, 1] + 2 * h * qd[:, 0] * qd[:, 1] + h * qd[:, 1] ** 2 + phi1
    t2 = d12 * qdd[:, 0] + d22 * qdd[:, 1] - h * qd[:, 0] ** 2 + phi2
    return np.stack([t1, t2], axis=1)


def base_by_hand(p):
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in NAMES)
    return {
        "I1 + l1**2*m2 + lc1**2*m1": I1 + m1 * lc1**2 + m2 * l1**2,
        "I2 + lc2**2*m2": I2 + m2 * lc2**2,
        "g*l1*m2 + g*lc1*m1": g * (m1 * lc1 + m2 * l1),
        "g*lc2*m2": g * m2 * lc2,
        "l1*lc2*m2": m2 * l1 * lc2,
    }


def test_experiment_torques_are_spongs_closed_form(model, data):
    p = {**ll.load_system("planar_elbow").defaults(), **PARAMS}
    assert data.q.shape == (800, 2) and np.all(np.diff(data.t) == pytest.approx(0.01))
    assert np.ptp(data.q[:, 0]) > 0.5 and np.ptp(data.q[:, 1]) > 0.5  # a rich motion
    assert np.allclose(data.tau, spong_torques(data.q, data.qd, data.qdd, p), atol=1e-9)


def test_noise_free_data_give_the_base_parameters_back(model, data):
    p = {**ll.load_system("planar_elbow").defaults(), **PARAMS}
    fit = identify(model, data, "base")
    want = base_by_hand(p)
    got = dict(zip(map(str, fit.theta), fit.estimate, strict=True))
    assert got.keys() == want.keys()
    for k, v in want.items():
        assert got[k] == pytest.approx(v, rel=1e-8), k
    assert np.allclose(fit.true, [want[str(t)] for t in fit.theta], rtol=1e-12)
    assert fit.rank == 5 and fit.identifiable.all() and fit.relative_residual < 1e-10


def test_the_lectures_nine_parameters_are_not_identifiable(model, data):
    fit = identify(model, data, "lecture9")
    assert fit.rank == 5 and len(fit.theta) == 9
    # θ4 = m2 l1 lc2 and θ9 = m2 lc2 g are the only ones on their own
    assert np.flatnonzero(fit.identifiable).tolist() == [3, 8]
    assert np.isinf(fit.std_error[0]) and np.isfinite(fit.std_error[3])
    # the minimum-norm estimate splits each invisible sum evenly and keeps the sum right
    est, true = fit.estimate, fit.true
    assert est[0] == pytest.approx(est[1]) == pytest.approx(est[4])
    assert est[0] + est[1] + est[4] == pytest.approx(true[0] + true[1] + true[4], rel=1e-8)
    assert est[6] + est[7] == pytest.approx(true[6] + true[7], rel=1e-8)
    assert fit.relative_residual < 1e-10  # the torques are fitted exactly all the same
    six = identify(model, data, "lecture6")
    assert six.rank == 5 and six.identifiable.tolist() == [True, True, True, False, False, True]
    assert six.estimate[3] + six.estimate[4] == pytest.approx(six.true[3] + six.true[4])


def test_noise_on_tau_averages_out_noise_on_qdd_biases(model):
    long = excite(model, 24.0, q_star=[-1.2, 0.8])
    short = excite(model, 6.0, q_star=[-1.2, 0.8])
    a = identify(model, long, "base", noise=0.1, channel="tau", seed=3)
    b = identify(model, short, "base", noise=0.1, channel="tau", seed=3)
    assert np.all(np.abs(a.estimate - a.true) < 4 * a.std_error)
    ratio = b.std_error / a.std_error  # four times the data: half the error
    assert np.all((1.6 < ratio) & (ratio < 2.5)), ratio
    c = identify(model, long, "base", noise=0.2, channel="qdd", seed=3)
    # θ1 = I1 + m1 lc1² + m2 l1² multiplies q̈1: noise there pulls it towards zero
    assert c.estimate[0] < 0.96 * c.true[0]
    assert abs(c.estimate[0] - c.true[0]) > 4 * c.std_error[0]


def test_api_identifies_and_lists_the_forms(client):
    r = client.get(URL.format("planar_elbow"))
    assert r.status_code == 200, r.text
    assert [f["name"] for f in r.json()["forms"]] == ["base", "monomials", "lecture9", "lecture6"]
    assert [f["size"] for f in r.json()["forms"]] == [5, 9, 9, 6]
    r = client.post(URL.format("planar_elbow"), json={"params": PARAMS, "duration": 5})
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["rank"] == 5 and out["samples"] == 500 and out["relative_residual"] < 1e-10
    p = {**ll.load_system("planar_elbow").defaults(), **PARAMS}
    want = base_by_hand(p)
    for th in out["theta"]:
        assert th["true"] == pytest.approx(want[th["expr"]], rel=1e-12)
        assert th["estimate"] == pytest.approx(th["true"], rel=1e-8)
        assert th["identifiable"] and th["latex"]
    assert len(out["t"]) == len(out["tau_measured"]) == len(out["tau_fit"]) <= 600
    assert any("multiply the same column" in s for s in out["relations"])
    r = client.post(URL.format("planar_elbow"), json={"form": "lecture9", "noise": 0.1})
    assert r.status_code == 200, r.text
    assert [t["std_error"] is None for t in r.json()["theta"]].count(True) == 7


@pytest.mark.parametrize(
    "change, loc, words",
    [
        ({"form": "nine"}, ["body", "form"], "base, monomials, lecture9, lecture6"),
        ({"noise": 0.6}, ["body", "noise"], "0.5"),
        ({"duration": 31}, ["body", "duration"], "30"),
        ({"duration": 0.5}, ["body", "duration"], "1"),
        ({"duration": 30, "rate": 200}, ["body", "rate"], "3000"),
        ({"channel": "x"}, ["body", "channel"], "tau"),
        ({"q_star": [0.1]}, ["body", "q_star"], "2 entries"),
        ({"seed": -1}, ["body", "seed"], "0"),
        ({"amplitude": 2}, ["body", "amplitude"], "1.5"),
        ({"params": {"m2": -1}}, ["body", "params", "m2"], "> 0"),
    ],
)
def test_bad_requests_name_the_field_and_the_range(client, change, loc, words):
    r = client.post(URL.format("planar_elbow"), json=change)
    assert r.status_code == 422, r.text
    [detail] = r.json()["detail"]
    assert detail["loc"] == loc, detail
    assert words in detail["msg"], detail


def test_systems_that_cannot_be_identified(client):
    r = client.post(URL.format("cartpole"), json={})
    assert r.status_code == 422 and "B = I" in r.json()["detail"][0]["msg"]
    r = client.get(URL.format("free_body"))
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["path", "system_id"]
    assert client.post(URL.format("nope"), json={}).status_code == 404


# --- in the browser -------------------------------------------------------------------------
@needs_npm
@needs_browser
def test_identify_widget_in_the_lesson_page(base_url, browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = watch(page)
    page.add_init_script(NO_WEBGL)
    try:
        page.goto(f"{base_url}/lessons/regressor", wait_until="domcontentloaded")
        widget = page.locator(".widget[data-widget=identify]")
        rows = widget.locator(".widget-table tbody tr")
        rows.first.wait_for()
        assert rows.count() == 5 and widget.locator("tr.not-identifiable").count() == 0
        assert widget.locator("canvas").count() >= 2
        # choose the lecture's nine parameters with the keyboard-reachable radio
        widget.get_by_label("the lecture's nine parameters", exact=False).check()
        page.wait_for_function(
            "() => "
            "document.querySelectorAll('.widget[data-widget=identify] .widget-table tbody tr')"
            ".length === 9",
        )
        assert widget.locator("tr.not-identifiable").count() == 7
        assert "rank 5 of 9" in widget.locator(".widget-readout").inner_text()
        assert errors == [], errors
    finally:
        page.close()


@needs_npm
@needs_browser
def test_identify_widget_says_why_it_could_not_start(base_url, browser):
    """The widget's first request is checked like every other: an error answer stops it
    with the server's sentence (it used to read the error body as the list of forms)."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.add_init_script(NO_WEBGL)
    sentence = "the identification is resting today"

    def refuse(route):
        if route.request.method != "GET":
            return route.fallback()
        route.fulfill(
            status=503, content_type="application/json", body=f'{{"detail": "{sentence}"}}'
        )

    page.route("**/api/systems/*/identify", refuse)
    try:
        page.goto(f"{base_url}/lessons/regressor", wait_until="domcontentloaded")
        error = page.locator(".widget[data-widget=identify] .status.error")
        error.wait_for(timeout=30_000)
        assert error.inner_text() == f'The interactive part "identify" could not start: {sentence}'
        assert page.locator(".widget[data-widget=identify] .widget-table").count() == 0
    finally:
        page.close()
