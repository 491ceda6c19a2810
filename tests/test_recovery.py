"""A page outlives its server: after a restart it rebuilds its session and carries on.

Without a browser: ``POST /api/sessions`` takes ``resume: {t, q, qd}`` (the state a page
last had) and carries on from it, with ``q0``/``qd0`` still the state a reset returns to;
bad lengths are 422s naming ``resume.q``/``resume.qd``. The viewer page carries the hook
that reports its websocket to the page, and ``POST /viewer/{id}/frame`` answers.

In Chromium: a system page runs on an app server of this test's own (not the shared
``base_url`` one); the student pauses on a moved parameter and a state away from the
start; the server stops and a new one starts on the same port; the page says it is
reconnecting, then that the simulation restarted, with a new session holding the same
parameters, state and time; Play moves the 3D view and the plots again.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
from fastapi.testclient import TestClient

from browsing import needs_browser, needs_npm, watch
from lagrangelab.app import Settings, create_app
from lagrangelab.viewer import client_html

RESTARTED = "The simulation restarted (the server was away)."


@pytest.fixture(scope="module")
def client() -> Iterator[TestClient]:
    with TestClient(create_app(Settings(warm=False, viewer=False))) as c:
        yield c


def test_a_new_session_resumes_from_the_state_a_page_had(client: TestClient) -> None:
    r = client.post(
        "/api/sessions",
        json={
            "system": "planar_elbow",
            "q0": [0.1, 0.2],
            "running": False,
            "params": {"l1": 1.4},
            "resume": {"t": 12.5, "q": [0.7, -0.3], "qd": [0.4, 0.1]},
        },
    )
    assert r.status_code == 201, r.text
    s = r.json()
    assert s["t"] == 12.5 and s["q"] == [0.7, -0.3] and s["qd"] == [0.4, 0.1]
    assert s["q0"] == [0.1, 0.2] and s["params"]["l1"] == 1.4 and s["running"] is False
    # a reset goes back to the initial state, not to the resumed one
    r = client.patch(f"/api/sessions/{s['id']}", json={"reset": True})
    assert r.status_code == 200, r.text
    assert r.json()["q"] == [0.1, 0.2] and r.json()["t"] == 0.0


@pytest.mark.parametrize(
    ("resume", "field"),
    [
        ({"t": 1.0, "q": [0.1], "qd": [0.0, 0.0]}, "q"),
        ({"t": 1.0, "q": [0.1, 0.2], "qd": [0.0]}, "qd"),
        ({"t": -1.0, "q": [0.1, 0.2], "qd": [0.0, 0.0]}, "t"),
    ],
)
def test_a_bad_resume_is_a_422_naming_the_field(client: TestClient, resume, field) -> None:
    r = client.post("/api/sessions", json={"system": "planar_elbow", "resume": resume})
    assert r.status_code == 422, r.text
    locs = [d["loc"] for d in r.json()["detail"]]
    assert any(loc[-2:] == ["resume", field] or loc[-1] == field for loc in locs), locs


def test_the_viewer_page_reports_to_the_page_and_frame_answers(client: TestClient) -> None:
    r = client.get("/viewer/abc/")
    assert r.status_code == 200
    assert '<script src="/static/js/embedded-viewer.js"></script>' in r.text
    assert len(r.text) > len(client_html())  # viser's page, with the hook added
    assert client.get("/static/js/embedded-viewer.js").status_code == 200
    assert client.post("/viewer/no-such-session/frame").status_code == 404
    sid = client.post("/api/sessions", json={"system": "inverted_pendulum"}).json()["id"]
    assert client.post(f"/viewer/{sid}/frame").status_code == 204


# --- in a browser: the server goes away and comes back -------------------------------------


class AppServer:
    """The app under uvicorn on a fixed loopback port, started and stopped at will."""

    def __init__(self, port: int):
        self.port = port
        self.base = f"http://127.0.0.1:{port}"
        self.server = None
        self.thread: threading.Thread | None = None

    def start(self) -> None:
        import uvicorn

        app = create_app(Settings(warm=False, session_expiry=60.0))
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        deadline = time.monotonic() + 60
        while not self.server.started:
            assert time.monotonic() < deadline, "uvicorn did not start"
            assert self.thread.is_alive(), "uvicorn stopped while starting (port in use?)"
            time.sleep(0.05)

    def stop(self) -> None:
        if self.server is None:
            return
        self.server.should_exit = True
        self.thread.join(timeout=30)
        assert not self.thread.is_alive(), "uvicorn did not stop"
        self.server = None


@pytest.fixture()
def app_server() -> Iterator[AppServer]:
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = AppServer(port)
    srv.start()
    yield srv
    srv.stop()


def _session(base: str, sid: str) -> httpx.Response:
    return httpx.get(f"{base}/api/sessions/{sid}", timeout=30)


def _until(ok, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while not ok():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.2)


JS_LINK_POSITION = """() => {
  const w = document.querySelector('iframe.viewer-frame')?.contentWindow;
  const m = w && w.__viserMutable;
  const o = m && m.nodeRefFromName && m.nodeRefFromName['/lagrangelab/bob'];
  return o ? [o.position.x, o.position.y, o.position.z] : null;
}"""


@needs_npm
@needs_browser
def test_the_page_restarts_its_session_after_the_server_restarts(app_server, browser) -> None:
    base = app_server.base
    page = browser.new_page(viewport={"width": 1200, "height": 900})
    errors = watch(page)
    try:
        page.goto(f"{base}/systems/inverted_pendulum?q0=0.8")
        page.wait_for_selector("#live[data-ready='true']")
        page.wait_for_function("() => Number(document.getElementById('live').dataset.t) > 0.3")
        live = page.locator("#live")
        old = live.get_attribute("data-session")
        # a parameter moved with the slider, then paused on a state away from the start
        slider = page.locator("#param-l")
        slider.focus()
        for _ in range(10):
            page.keyboard.press("ArrowRight")
        l_new = float(slider.get_attribute("data-value"))
        assert l_new > 1.0
        _until(lambda: _session(base, old).json()["params"]["l"] == pytest.approx(l_new))
        # a click by script: hit-testing waits for frames the busy software renderer is slow
        # to give (a pointer click is what test_pages checks)
        page.evaluate("() => document.getElementById('play').click()")
        assert page.locator("#play").inner_text() == "Play"
        page.wait_for_timeout(1000)  # the paused state reaches the page
        old = live.get_attribute("data-session")  # a reconnected stream keeps the session
        before = _session(base, old).json()
        # the page has the paused state (its stream may have dropped and come back once
        # on a loaded machine: then this waits for it)
        page.wait_for_function(
            f"() => Math.abs(Number(document.getElementById('live').dataset.t) - {before['t']})"
            " < 1e-9",
        )
        assert before["running"] is False and before["t"] > 0.3

        app_server.stop()
        # the page notices (its stream and the viewer's socket close) and keeps trying
        page.wait_for_function(
            "() => /reconnecting/.test(document.getElementById('live-status')?.textContent)",
        )
        time.sleep(2)  # a few failed attempts while the server is away
        app_server.start()
        status = "() => document.getElementById('live-status')?.textContent"
        try:
            page.wait_for_function(f"() => ({status})() === {RESTARTED!r}")
        except Exception as exc:  # say where the page stood
            raise AssertionError(f"no restart line: {page.evaluate(status)!r}") from exc
        new = live.get_attribute("data-session")
        assert new and new != old
        after = _session(base, new).json()
        assert _session(base, old).status_code == 404  # the old one died with its server
        assert after["params"]["l"] == pytest.approx(l_new)
        assert after["params"] == pytest.approx(before["params"])
        assert after["q"] == pytest.approx(before["q"], abs=1e-6)
        assert after["qd"] == pytest.approx(before["qd"], abs=1e-6)
        assert after["t"] == pytest.approx(before["t"], abs=1e-6)
        assert after["q0"] == pytest.approx(before["q0"]) and after["running"] is False
        assert page.locator("#play").inner_text() == "Play"

        # the new session's view and plots move again
        page.wait_for_function(f"() => ({JS_LINK_POSITION})() !== null")
        page.evaluate("() => document.getElementById('play').click()")
        t0 = float(live.get_attribute("data-t") or "0")
        page.wait_for_function(
            f"() => Number(document.getElementById('live').dataset.t) > {t0} + 0.5",
        )
        p1 = page.evaluate(JS_LINK_POSITION)
        page.wait_for_timeout(600)
        p2 = page.evaluate(JS_LINK_POSITION)
        assert p1 != p2, "the 3D view did not move after the restart"
        assert _session(base, new).json()["viewers"] >= 1
        page.wait_for_function(  # the plots draw the new session's samples
            f"() => Number(document.getElementById('plots').dataset.drawnT) > {t0} + 0.5",
        )
        assert page.locator("#connection").get_attribute("data-state") == "connected"
        # while the server was away the browser logged its failed connections; nothing else
        unexpected = [
            e
            for e in errors
            if not any(k in e for k in ("WebSocket", "Failed to load", "ERR_CONNECTION_REFUSED"))
        ]
        assert unexpected == [], unexpected
    finally:
        page.close()
