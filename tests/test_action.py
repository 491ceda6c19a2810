"""The action around the true motion: ``numeric.action`` and ``POST /api/systems/{id}/action``.

References independent of the engine's path: the falling mass, whose action along any
perturbation is an exact parabola ``S0 + ε² m π² a² / (4 t_f)`` (V is linear in h) with S0
from sympy's integral of the closed-form motion; and the pendulum at rest at the bottom,
whose Hessian in the sine modes is exactly diagonal, ``(t_f/2)(m l² (kπ/t_f)² − m g l)``,
changing sign at ``t_f = kπ√(l/g)`` (Jacobi's conjugate points). The discrete check:
the ``midpoint`` integrator's path satisfies the discrete Euler–Lagrange equations of the
midpoint discrete Lagrangian to round-off, the ``rk4`` path does not. A short browser test
drives the widget in the lesson page.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from fastapi.testclient import TestClient

import lagrangelab as ll
from browsing import NO_WEBGL, needs_browser, needs_npm, watch
from lagrangelab.app import Settings, create_app
from lagrangelab.numeric.action import action_scan, discrete_action_check, simpson

URL = "/api/systems/{}/action"
WEB = Path(__file__).resolve().parents[1] / "web"


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        yield c


def body(**kw):
    out = {"q0": [np.pi - 0.5], "qd0": [0.0], "duration": 0.8, "amplitudes": [[0.3, 0.0, 0.0]]}
    out.update(kw)
    return out


def test_simpson_integrates_cubics_exactly():
    t = np.linspace(0.0, 2.0, 11)
    w = simpson(10, 0.2)
    assert w @ (t**3 - t) == pytest.approx(2.0**4 / 4 - 2.0, rel=1e-13)
    with pytest.raises(ValueError):
        simpson(9, 0.1)


def test_falling_mass_action_is_the_closed_form_parabola(client):
    m, g, h0, v0, tf, a = 2.0, 9.81, 1.0, 3.0, 1.5, 0.4
    r = client.post(
        URL.format("falling_mass"),
        json={
            "params": {"m": m, "g": g},
            "q0": [h0],
            "qd0": [v0],
            "duration": tf,
            "amplitudes": [[a, 0.0]],
            "eps_samples": 21,
        },
    )
    assert r.status_code == 200, r.text
    out = r.json()
    t = sp.Symbol("t")
    h = h0 + v0 * t - g * t**2 / 2
    S0 = float(sp.integrate(m * sp.diff(h, t) ** 2 / 2 - m * g * h, (t, 0, tf)))
    assert out["S0"] == pytest.approx(S0, rel=1e-9)
    eps = np.array(out["eps"])
    expected = S0 + eps**2 * m * math.pi**2 * a**2 / (4 * tf)
    assert np.allclose(out["S"], expected, rtol=1e-9, atol=1e-9)
    assert abs(out["dS"]) < 1e-9 * abs(S0)
    assert out["d2S"] == pytest.approx(m * math.pi**2 * a**2 / (2 * tf), rel=1e-9)
    # modes are orthogonal: H = diag(m k² π² / (2 t_f)), a minimum for every duration
    H = np.array(out["hessian"])
    assert np.allclose(H, np.diag([m * k**2 * math.pi**2 / (2 * tf) for k in (1, 2)]), rtol=1e-8)
    assert out["classification"] == "minimum" and out["negative"] == 0


@pytest.mark.parametrize("tf, negative", [(0.8, 0), (1.2, 1), (2.2, 2)])
def test_pendulum_at_the_bottom_turns_from_minimum_to_saddle_at_conjugate_points(tf, negative):
    """θ ≡ π: δ²S for sin(kπt/t_f) is (t_f/2)(m l² (kπ/t_f)² − m g l), zero at t_f = kπ√(l/g)."""
    model = ll.compile(ll.derive(ll.load_system("inverted_pendulum")))
    m, l, g = 1.3, 0.8, 9.81
    scan = action_scan(model, [np.pi], [0.0], tf, [[0.2, 0.0, 0.0]], params={"m": m, "l": l})
    exact = [tf / 2 * (m * l**2 * (k * np.pi / tf) ** 2 - m * g * l) for k in (1, 2, 3)]
    assert np.allclose(scan.hessian, np.diag(exact), rtol=1e-7, atol=1e-9)
    assert scan.negative == negative
    assert scan.classification == ("minimum" if negative == 0 else "saddle")
    assert np.allclose(np.abs(scan.lowest), [[1.0, 0.0, 0.0]], atol=1e-9)


def test_planar_elbow_is_stationary_and_the_curve_matches_its_curvature():
    model = ll.compile(ll.derive(ll.load_system("planar_elbow")))
    a = [[0.2, -0.1], [0.0, 0.15]]
    scan = action_scan(model, [0.3, 0.4], [0.5, -0.2], 1.0, a, eps=np.linspace(-1e-2, 1e-2, 3))
    assert abs(scan.dS) < 1e-8 * abs(scan.S0)
    second = (scan.S[0] - 2 * scan.S[1] + scan.S[2]) / 1e-4  # finite difference of S(ε)
    assert second == pytest.approx(scan.d2S, rel=1e-5)
    assert np.allclose(scan.hessian, scan.hessian.T)
    assert scan.S[1] == pytest.approx(scan.S0, rel=1e-12)


def test_midpoint_path_makes_the_discrete_action_stationary_rk4_does_not():
    model = ll.compile(ll.derive(ll.load_system("inverted_pendulum")))
    mid, rk4 = discrete_action_check(model, [np.pi - 0.5], [0.0], 2.0, 100)
    assert mid.integrator == "midpoint" and rk4.integrator == "rk4" and mid.dt == 0.02
    assert mid.residual < 1e-11 * mid.momentum
    assert rk4.residual > 1e-7 * rk4.momentum
    # both discrete actions approximate the continuous one to O(h²)
    scan = action_scan(model, [np.pi - 0.5], [0.0], 2.0, [[0.0]])
    assert mid.action == pytest.approx(scan.S0, rel=1e-3)


def test_the_api_answers_with_curve_variations_and_formulas(client):
    r = client.post(URL.format("inverted_pendulum"), json=body(duration=2.5))
    assert r.status_code == 200, r.text
    out = r.json()
    assert len(out["t"]) == 401 and len(out["q"]) == 401 and len(out["delta"]) == 401
    assert len(out["eps"]) == len(out["S"]) == 41
    assert out["delta"][0] == [0.0] and abs(out["delta"][-1][0]) < 1e-12
    assert out["classification"] == "saddle" and out["negative"] == 2
    assert out["d2S"] < 0 and abs(out["dS"]) < 1e-8 * abs(out["S0"])
    assert [d["integrator"] for d in out["discrete"]] == ["midpoint", "rk4"]
    latex = out["latex"]
    assert latex["lagrangian"].startswith("L = T - V")
    assert r"\dot\delta^{2}" in latex["second_variation"] and r"\cos" in latex["second_variation"]
    assert latex["perturbation"] == r"\delta(t) = 0.3 \sin{\left(\frac{\pi t}{t_{f}} \right)}"
    # two coordinates: one δ per coordinate, named after it
    r = client.post(
        URL.format("planar_elbow"),
        json={
            "q0": [0.3, 0.4],
            "qd0": [0, 0],
            "duration": 0.5,
            "amplitudes": [[0.2], [0.1]],
            "discrete_steps": 0,
        },
    )
    assert r.status_code == 200, r.text
    assert r.json()["discrete"] == []
    assert r"\delta_{q_1}(t)" in r.json()["latex"]["perturbation"]


@pytest.mark.parametrize(
    "change, loc, words",
    [
        ({"duration": 11}, ["body", "duration"], "10"),
        ({"duration": 0}, ["body", "duration"], "in [0.01, 10] (s)"),
        ({"amplitudes": [[0.3], [0.1]]}, ["body", "amplitudes"], "1 rows"),
        ({"amplitudes": [[0.1] * 7]}, ["body", "amplitudes"], "1 … 6"),
        ({"amplitudes": [[6.0]]}, ["body", "amplitudes", "0", "0"], "5"),
        ({"intervals": 101}, ["body", "intervals"], "even"),
        ({"intervals": 5000}, ["body", "intervals"], "2000"),
        ({"eps_samples": 2}, ["body", "eps_samples"], "3"),
        ({"duration": 5, "discrete_steps": 10}, ["body", "discrete_steps"], "≥ 50"),
        ({"q0": [1.0, 2.0]}, ["body", "q0"], "1 entries"),
        ({"params": {"l": 100}}, ["body", "params", "l"], "[0.001, 3]"),
        ({"colour": "red"}, ["body", "colour"], "Extra"),
    ],
)
def test_bad_requests_name_the_field_and_the_range(client, change, loc, words):
    r = client.post(URL.format("inverted_pendulum"), json=body(**change))
    assert r.status_code == 422, r.text
    [detail] = r.json()["detail"]
    assert detail["loc"] == loc, detail
    assert words in detail["msg"], detail


def test_systems_the_action_does_not_take(client):
    r = client.post(
        URL.format("puma560"),
        json={"q0": [0] * 6, "qd0": [0] * 6, "duration": 1, "amplitudes": [[0.1]] * 6},
    )
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["path", "system_id"]
    assert "at most 3 coordinates" in r.json()["detail"][0]["msg"]
    r = client.post(URL.format("free_body"), json=body())
    assert r.status_code == 422 and "coordinates and their rates" in r.text
    assert client.post(URL.format("nope"), json=body()).status_code == 404
    r = client.post(
        URL.format("inverted_pendulum"),
        content='{"q0": [NaN], "qd0": [0], "duration": 1, "amplitudes": [[0.1]]}',
        headers={"Content-Type": "application/json"},
    )
    assert r.status_code == 422


# --- in the browser -------------------------------------------------------------------------
@needs_npm
@needs_browser
def test_action_widget_in_the_lesson_page(base_url, browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = watch(page)
    page.add_init_script(NO_WEBGL)
    try:
        page.goto(f"{base_url}/lessons/stationary-action", wait_until="domcontentloaded")
        widget = page.locator(".widget[data-widget=action]")
        verdict = widget.locator(".widget-verdict")
        verdict.wait_for()
        assert "minimum" in verdict.inner_text()
        assert widget.locator(".katex").count() >= 4  # formulas rendered with KaTeX
        assert widget.locator("canvas").count() >= 2  # the two uPlot charts
        assert widget.locator("label[for]").count() >= 5  # every slider is labelled
        # keyboard only: t_f from 0.8 s to 2.8 s, past two conjugate points
        slider = widget.locator("input[name=tf]")
        slider.focus()
        for _ in range(40):
            page.keyboard.press("ArrowRight")
        page.wait_for_function(
            "() => "
            "document.querySelector('.widget[data-widget=action] .widget-verdict')"
            ".textContent.includes('saddle')",
        )
        assert widget.locator(".widget-table tbody tr").count() == 2  # midpoint and rk4
        assert errors == [], errors
    finally:
        page.close()
