"""The system pages ``/systems/{id}``: served by the app, and working in a real browser.

The non-browser tests check the routes (200 for every built-in id, an HTML 404 for an
unknown one, KaTeX served from ``node_modules`` at ``/vendor``). The browser tests run
the app under uvicorn and open each page in headless Debian Chromium through Playwright
(as :mod:`test_viewer_browser` does): no console errors, KaTeX rendered, one slider per
parameter; on the planar elbow, a mass slider moved with the keyboard changes the numbers
view and the energy, and the share link reopens the same parameter value. Screenshots go
to ``$LAGRANGELAB_ARTIFACTS`` (default ``<tmp>/lagrangelab-artifacts``).

Skipped when ``/usr/bin/chromium`` or ``node_modules`` (``npm ci``) is missing.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient

from browsing import HANG_MS, NO_WEBGL, artifact, needs_browser, needs_npm
from lagrangelab.app import Settings, create_app
from lagrangelab.systems import load_system, module_ids

# First visit of a system on a fresh cache derives it (the free body's export alone takes
# seconds, ~6 s when two cores are busy): a generous wait for the page to say it is ready.
READY_MS = HANG_MS  # a spatial arm derived and compiled on a cold cache, on a busy machine

# A full-page screenshot costs 2–4 s with the software-WebGL viewer on the page; these
# two cover a small system and the large one (grouped sliders, long matrices).
SCREENSHOTS = {"planar_elbow"}
SHOT_MS = HANG_MS  # a full-page capture with the 3D view drawing, on a busy machine


# --- routes, no browser -------------------------------------------------------------------


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    yield TestClient(create_app(Settings(warm=False, viewer=False)))


@pytest.mark.parametrize("system_id", module_ids())
def test_system_page_is_served(client: TestClient, system_id: str) -> None:
    r = client.get(f"/systems/{system_id}")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/html")
    assert '<script type="module" src="/static/js/system.js">' in r.text


def test_unknown_system_page_is_a_404_page(client: TestClient) -> None:
    r = client.get("/systems/no_such_robot")
    assert r.status_code == 404
    assert r.headers["content-type"].startswith("text/html")
    assert "no_such_robot" in r.text and 'href="/systems/planar_elbow"' in r.text


def test_unknown_system_page_escapes_the_id(client: TestClient) -> None:
    r = client.get("/systems/%3Cscript%3E")
    assert r.status_code == 404
    assert "<script>" not in r.text and "&lt;script&gt;" in r.text


@needs_npm
def test_katex_and_uplot_are_served_from_node_modules(client: TestClient) -> None:
    r = client.get("/vendor/katex/katex.min.js")
    assert r.status_code == 200, r.text
    assert "katex" in r.text[:2000].lower()
    for path in ("/vendor/katex/katex.mjs", "/vendor/katex/katex.min.css"):
        assert client.get(path).status_code == 200, path
    assert client.get("/vendor/uplot/uPlot.esm.js").status_code == 200
    # only the built files: package metadata and sources stay private
    assert client.get("/vendor/katex/../package.json").status_code == 404


def test_home_page_links_to_the_system_pages() -> None:
    home = (Path(__file__).resolve().parents[1] / "web" / "js" / "home.js").read_text()
    assert "systemPageUrl(system.id)" in home


# --- in the browser -----------------------------------------------------------------------


class _Page:
    """A page with its console errors collected from the start."""

    def __init__(self, browser, url: str, *, webgl: bool = False):
        self.errors: list[str] = []
        self.page = browser.new_page(viewport={"width": 1400, "height": 1000})
        if not webgl:
            self.page.add_init_script(NO_WEBGL)
        self.page.on(
            "console",
            lambda m: self.errors.append(f"console: {m.text}") if m.type == "error" else None,
        )
        self.page.on("pageerror", lambda e: self.errors.append(f"pageerror: {e}"))
        # not "load": that waits for the viewer iframe's whole WebGL client as well
        self.page.goto(url, wait_until="domcontentloaded")
        # the page says when the session, sliders and stream are up, and when the
        # equations are on screen (body data attributes set by system.js)
        self.page.wait_for_selector("body[data-ready][data-equations]", timeout=READY_MS)
        self.session = self.page.locator("body").get_attribute("data-session")
        self.base = url.split("/systems/")[0]

    def close(self) -> None:
        # page.close() fires no pagehide, so the page's own DELETE may not go out; a
        # session left running would slow every later page down.
        self.page.close()
        httpx.delete(f"{self.base}/api/sessions/{self.session}", timeout=10)


@needs_npm
@needs_browser
@pytest.mark.parametrize("system_id", module_ids())
def test_system_page_renders(base_url: str, browser, system_id: str) -> None:
    spec = load_system(system_id)
    # the 3D view in software WebGL costs a core per page: drawn for the screenshots,
    # elsewhere the page's no-WebGL path (the viewer itself: test_viewer_browser.py)
    webgl = system_id in SCREENSHOTS
    p = _Page(browser, f"{base_url}/systems/{system_id}", webgl=webgl)
    try:
        page = p.page
        n_params = len(spec.parameters)
        assert page.locator("#parameters input[type=range]").count() == n_params
        assert page.locator("#inputs input[type=range]").count() == len(spec.inputs)
        # every slider has an accessible name (its <label for=…>)
        for name in [par.name for par in spec.parameters][:5]:
            assert page.locator(f"label[for='param-{name}']").count() == 1
        if system_id == "puma560":  # 6 links × 12 (m, r, I, Jm, G), collapsed per link
            groups = page.locator("details.link-group")
            assert groups.count() == 6
            assert page.locator("details.link-group[open]").count() == 0
            assert groups.first.locator("input[type=range]").count() == 12
        n_katex = page.locator(".katex").count()
        assert n_katex >= 8 + n_params, n_katex
        assert page.locator("#checks .check").count() >= 1
        assert page.locator(".katex .katex-error, .katex-error").count() == 0
        if webgl:
            assert page.locator("#viewer iframe").count() == 1
        else:
            assert page.locator("#viewer .no-webgl").is_visible()
        # the stream reaches the plots
        page.wait_for_function("() => Number(document.getElementById('live').dataset.t) > 0")
        if system_id in SCREENSHOTS:
            page.wait_for_timeout(300)  # a few plotted frames
            shot = artifact(f"system-{system_id}.png")
            # a guard against a hang, not a speed limit: the software renderer draws the 3D
            # view on every frame, and beside another worker's browser a capture can wait
            page.screenshot(path=str(shot), full_page=True, timeout=SHOT_MS)
            assert shot.stat().st_size > 20_000
        assert p.errors == [], p.errors
    finally:
        p.close()


@needs_npm
@needs_browser
def test_mass_slider_changes_numbers_and_energy_and_share_link_round_trips(
    base_url: str, browser
) -> None:
    p = _Page(browser, f"{base_url}/systems/planar_elbow?q0=0.6,0.4")
    page = p.page
    try:
        numbers = page.locator("#numbers")
        page.wait_for_function("() => document.getElementById('numbers').dataset.d00 !== undefined")
        # pause, so that only the parameter changes what the numbers and energy show
        page.locator("#play").click()
        assert page.locator("#play").inner_text() == "Play"
        page.wait_for_timeout(800)  # the last streamed state reaches the numbers view
        d00 = float(numbers.get_attribute("data-d00"))
        energy = float(page.locator("#energy-total").inner_text())
        slider = page.locator("#param-m2")
        assert slider.get_attribute("data-value") == "0.8"  # the default, not snapped
        slider.focus()
        for _ in range(20):  # keyboard only: ArrowRight steps the range input
            page.keyboard.press("ArrowRight")
        m2 = float(slider.get_attribute("data-value"))
        assert m2 > 0.8
        page.wait_for_function(
            f"() => Number(document.getElementById('numbers').dataset.d00) > {d00} + 1e-6",
        )
        # T and V both depend on m2 (V's sign of change depends on the pose): T + V moves
        page.wait_for_function(
            "() => "
            "Math.abs(Number(document.getElementById('energy-total').textContent) - "
            f"{energy}) > 1e-3",
        )
        # D₁₁ = m1 lc1² + m2 (l1² + lc2² + 2 l1 lc2 cos q2) + I1 + I2 grows with m2 (Spong 6.4.2)
        assert float(numbers.get_attribute("data-d00")) > d00
        # the equations with the numbers in follow the slider: d₁₁ = 1.304 + 0.64 cos q₂ at
        # m2 = 0.8, and θ's entries l₁² m₂, lc₂² m₂, … (regressor and base set) move with it
        params_now = "JSON.parse(document.getElementById('substituted').dataset.params || '{}')"
        page.wait_for_function(f"() => {params_now}.m2 === {m2}")
        d_latex = page.locator("#sub-D").inner_text()
        assert f"{2 * m2 * 0.4:.4g}" in d_latex, d_latex  # 2 m₂ l₁ lc₂ cos q₂
        theta = page.locator("#theta-table .theta-value")
        values = [float(v) for v in theta.evaluate_all("cs => cs.map(c => c.dataset.value)")]
        assert m2 in values  # θ₃ = l₁² m₂ with l₁ = 1
        assert page.locator("#theta-base-table .theta-value").count() >= 4
        page.screenshot(
            path=str(artifact("system-planar_elbow-m2.png")), full_page=True, timeout=SHOT_MS
        )

        link = page.locator("#share-link").get_attribute("href")
        assert link and "m2=" in link and "q0=0.6%2C0.4" in link, link
        q = _Page(browser, link)
        try:
            assert float(q.page.locator("#param-m2").get_attribute("data-value")) == m2
            assert q.page.locator("#share-link").get_attribute("href") == link
            assert q.errors == [], q.errors
        finally:
            q.close()
        assert p.errors == [], p.errors
    finally:
        p.close()


@needs_npm
@needs_browser
def test_page_weight_and_first_render(base_url: str, browser) -> None:
    """The page's weight on a first visit, bounded: what a student's phone downloads. (The
    time to equations is written down for the notes; bench/ measures speed, not tests.)"""
    context = browser.new_context()  # a fresh HTTP cache: a first visit
    page = context.new_page()
    session = None
    try:
        page.goto(f"{base_url}/systems/planar_elbow")
        page.wait_for_selector("body[data-ready][data-equations]", timeout=READY_MS)
        session = page.locator("body").get_attribute("data-session")
        stats = page.evaluate(
            """() => {
              const nav = performance.getEntriesByType('navigation')[0];
              const res = performance.getEntriesByType('resource');
              const sum = (xs, k) => xs.reduce((s, r) => s + (r[k] || 0), 0);
              return {
                transferred: nav.transferSize + sum(res, 'transferSize'),
                decoded: nav.decodedBodySize + sum(res, 'decodedBodySize'),
                requests: res.length + 1,
                equations_ms: Number(document.body.dataset.equations),
              };
            }"""
        )
        artifact("system-planar_elbow-weight.json").write_text(json.dumps(stats, indent=1))
        print(f"planar_elbow page: {stats}")
        assert stats["equations_ms"] > 0, stats  # the page said when its equations were up
        assert stats["decoded"] < 4_000_000 and stats["requests"] < 60, stats
    finally:
        context.close()
        if session:
            httpx.delete(f"{base_url}/api/sessions/{session}", timeout=10)


@needs_npm
@needs_browser
def test_without_webgl_the_page_says_so_and_still_plots(base_url: str, browser) -> None:
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.add_init_script(NO_WEBGL)  # as a browser without WebGL: getContext answers null
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    session = None
    try:
        page.goto(f"{base_url}/systems/cartpole", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready][data-equations]", timeout=READY_MS)
        session = page.locator("body").get_attribute("data-session")
        assert page.locator("#viewer .no-webgl").is_visible()
        assert "no WebGL" in page.locator("#viewer").inner_text()
        assert page.locator("#viewer iframe").count() == 0
        # the simulation and its plots go on without the 3D view
        page.wait_for_function("() => Number(document.getElementById('live').dataset.t) > 0.2")
        assert page.locator(".katex").count() > 10
        # in place of the animation: a computed trajectory of the same system, 10 s
        page.wait_for_function(
            "() => Number(document.getElementById('live').dataset.computed) > 9.9"
        )
        assert page.locator("#computed-plot-q .u-wrap").count() == 1
        assert "Computed trajectory" in page.locator("#computed-note").inner_text()
        page.screenshot(path=str(artifact("system-cartpole-no-webgl.png")), full_page=True)
        assert errors == [], errors
    finally:
        page.close()
        if session:
            httpx.delete(f"{base_url}/api/sessions/{session}", timeout=10)


@needs_npm
@needs_browser
def test_input_slider_range_power_work_and_share_link_round_trip(base_url: str, browser) -> None:
    """Cart-pole: the force slider spans the declared [−10, 10] N; a constant force shows
    its work beside the energy, with E − E₀ − W ≈ 0; inputs and speed survive the link."""
    p = _Page(browser, f"{base_url}/systems/cartpole")
    page = p.page
    try:
        force = page.locator("#input-f")
        assert page.locator("label[for='input-f']").count() == 1
        assert force.get_attribute("data-value") == "0"
        force.focus()
        page.keyboard.press("End")
        assert force.get_attribute("data-value") == "10"
        page.keyboard.press("Home")
        assert force.get_attribute("data-value") == "-10"
        for key in ["PageUp"] * 6 + ["ArrowRight"] * 10:  # −10 + 6 × 2 + 10 × 0.1 = 3 N
            page.keyboard.press(key)
        assert float(force.get_attribute("data-value")) == 3.0
        page.locator("#speed").select_option("0.5")
        page.locator("#reset").click()  # from rest: the ±10 N presses above are forgotten
        # the session gets the force: work grows, and the balance holds to the integrator
        page.wait_for_function(
            "() => Number(document.getElementById('work-total').dataset.value) > 0.05",
        )
        balance = float(page.locator("#energy-balance").get_attribute("data-value"))
        work = float(page.locator("#work-total").get_attribute("data-value"))
        assert abs(balance) < 1e-6 * max(1.0, work), (balance, work)
        # and the derivation holds along the motion: |D q̈ + C q̇ + g − τ| from the
        # integrator's states, small beside the terms it balances
        page.wait_for_function(
            "() => document.getElementById('el-residual').dataset.relative !== undefined"
        )
        assert page.locator("#el-residual").is_visible()
        relative = float(page.locator("#el-residual").get_attribute("data-relative"))
        assert 0 <= relative < 1e-2, relative
        state = httpx.get(f"{base_url}/api/sessions/{p.session}", timeout=10).json()
        assert state["input"] == {"type": "constant", "values": [3.0]} and state["speed"] == 0.5

        link = page.locator("#share-link").get_attribute("href")
        assert link and "u=3" in link and "speed=0.5" in link, link
        q = _Page(browser, link)
        try:
            assert q.page.locator("#input-f").get_attribute("data-value") == "3"
            assert q.page.locator("#speed").input_value() == "0.5"
            assert q.page.locator("#share-link").get_attribute("href") == link
            again = httpx.get(f"{base_url}/api/sessions/{q.session}", timeout=10).json()
            assert again["input"] == {"type": "constant", "values": [3.0]}
            assert again["speed"] == 0.5
            assert q.errors == [], q.errors
        finally:
            q.close()
        page.screenshot(path=str(artifact("system-cartpole-force.png")), full_page=True)
        assert p.errors == [], p.errors
    finally:
        p.close()


@needs_npm
@needs_browser
def test_without_a_session_the_page_plots_a_computed_trajectory(base_url: str, browser) -> None:
    """The server refuses the session (as when too many are open): the page says so and
    plots a trajectory from POST /simulate, recomputed when a parameter slider moves."""
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.route(
        "**/api/sessions",
        lambda route: (
            route.fulfill(
                status=429, content_type="application/json", body='{"detail": "too many sessions"}'
            )
            if route.request.method == "POST"
            else route.continue_()
        ),
    )
    try:
        page.goto(f"{base_url}/systems/inverted_pendulum?q0=0.2", wait_until="domcontentloaded")
        page.wait_for_selector("body[data-ready][data-equations]", timeout=READY_MS)
        assert page.locator("body").get_attribute("data-session") is None
        viewer = page.locator("#viewer")
        assert "No live simulation" in viewer.inner_text()
        assert "too many sessions" in viewer.inner_text()
        page.wait_for_function(
            "() => Number(document.getElementById('live').dataset.computed) > 9.9"
        )
        first = page.locator("#computed-energy-total").inner_text()
        # the numbers view shows the initial state; the equations with the numbers in work
        page.wait_for_function("() => document.getElementById('numbers').dataset.d00 !== undefined")
        assert page.locator("#sub-g .katex").count() == 1
        slider = page.locator("#param-m")
        slider.focus()
        for _ in range(10):
            page.keyboard.press("ArrowRight")
        page.wait_for_function(
            f"() => document.getElementById('computed-energy-total').textContent !== '{first}'",
        )
        page.screenshot(path=str(artifact("system-inverted_pendulum-no-session.png")))
        assert errors == [], errors
    finally:
        page.close()
