"""The live 3D view in a real browser: headless Debian Chromium driven by Playwright.

The app runs under uvicorn on a free port (one origin for the API, the viewer page and
its proxied websocket). The test opens a session's ``viewer_url``, waits for the canvas
and the viewer to attach, checks that scene updates arrive (a link's pose in the
browser's scene graph changes while the session API reports time advancing), drags the
tip of the arm to set a new initial state, and saves a screenshot as an artifact
(``$LAGRANGELAB_ARTIFACTS`` or ``<tmp>/lagrangelab-artifacts``).

Skipped when ``/usr/bin/chromium`` is missing (``.ci/run`` installs it); Playwright's own
browser downloads are never used.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from pathlib import Path

import httpx
import pytest

CHROMIUM = Path("/usr/bin/chromium")

pytestmark = pytest.mark.skipif(
    not CHROMIUM.exists(), reason="Debian's Chromium is not installed at /usr/bin/chromium"
)

# window.__viserMutable is viser's own hook for end-to-end tests (its scene graph)
JS_NODE_POSITION = """(name) => {
  const m = window.__viserMutable;
  const o = m && m.nodeRefFromName && m.nodeRefFromName[name];
  if (!o) return null;
  const v = o.getWorldPosition(o.position.clone());
  return [v.x, v.y, v.z];
}"""
JS_SCREEN_POINT = """(name) => {
  const m = window.__viserMutable;
  const o = m.nodeRefFromName[name];
  const v = o.getWorldPosition(o.position.clone());
  m.camera.updateMatrixWorld();
  v.project(m.camera);
  const canvases = Array.from(document.querySelectorAll('canvas'));
  const c = canvases.reduce((a, b) => (b.width * b.height > a.width * a.height ? b : a));
  const r = c.getBoundingClientRect();
  return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
}"""


def _artifact(name: str) -> Path:
    folder = Path(os.environ.get("LAGRANGELAB_ARTIFACTS") or tempfile.gettempdir())
    folder = (
        folder / "lagrangelab-artifacts" if "LAGRANGELAB_ARTIFACTS" not in os.environ else folder
    )
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name


def _state(base_url: str, sid: str) -> dict:
    r = httpx.get(f"{base_url}/api/sessions/{sid}", timeout=10)
    assert r.status_code == 200, r.text
    return r.json()


def _open_viewer(browser, url: str):
    page = browser.new_page(viewport={"width": 960, "height": 640})
    page.goto(url)
    page.wait_for_selector("canvas")
    return page


def _wait_attached(base_url: str, sid: str, timeout: float = 30.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        s = _state(base_url, sid)
        if s["viewers"] >= 1 and s["scene_updates"] >= 1:
            return s
        time.sleep(0.1)
    raise AssertionError(f"the viewer did not attach: {s}")


def _wait_state(base_url: str, sid: str, ok, timeout: float = 60.0) -> dict:
    """The session's state once ``ok(state)`` holds (a hang guard of ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while not ok(s := _state(base_url, sid)):
        assert time.monotonic() < deadline, f"the session never got there: {json.dumps(s)}"
        time.sleep(0.1)
    return s


def _settle_canvas(page) -> None:
    # Headless Chromium leaves viser's WebGL drawing buffer at 0×0 until the window
    # resizes once; a real browser resizes on load.
    page.set_viewport_size({"width": 1000, "height": 660})
    page.wait_for_timeout(800)


def test_viewer_shows_the_session_and_receives_scene_updates(base_url, browser):
    r = httpx.post(
        f"{base_url}/api/sessions",
        json={"system": "planar_elbow", "q0": [0.6, 0.4]},
        timeout=60,
    )
    assert r.status_code == 201, r.text
    sid, url = r.json()["id"], r.json()["viewer_url"]
    assert url == f"{base_url}/viewer/{sid}/"
    page = _open_viewer(browser, url)
    try:
        s1 = _wait_attached(base_url, sid)
        _settle_canvas(page)
        page.wait_for_function(
            f"(name) => ({JS_NODE_POSITION})(name) !== null",
            arg="/lagrangelab/link2",
        )
        p1 = page.evaluate(JS_NODE_POSITION, "/lagrangelab/link2")
        # waits on what must happen, not on a fixed sleep (a loaded machine is only slower)
        page.wait_for_function(
            f"([name, p1]) => JSON.stringify(({JS_NODE_POSITION})(name)) !== JSON.stringify(p1)",
            arg=["/lagrangelab/link2", p1],
        )  # the browser's link 2 moved
        s2 = _wait_state(base_url, sid, lambda s: s["scene_updates"] > s1["scene_updates"] + 5)
        assert s2["t"] > s1["t"] and s2["q"] != s1["q"]

        # pause on a pose, let the view settle, keep the picture
        r = httpx.patch(f"{base_url}/api/sessions/{sid}", json={"running": False, "reset": True})
        assert r.status_code == 200
        page.wait_for_timeout(1500)
        try:  # the "software WebGL" notice covers part of the scene
            page.locator("button.mantine-Notification-closeButton").first.click(timeout=3000)
        except Exception as exc:  # only cosmetic
            print(f"could not close the notice: {exc}")
        page.wait_for_timeout(800)
        shot = _artifact("viewer-planar_elbow.png")
        page.screenshot(path=str(shot))
        print(f"screenshot: {shot}")
        assert shot.stat().st_size > 10_000
    finally:
        page.close()
        httpx.delete(f"{base_url}/api/sessions/{sid}")


def test_dragging_the_tip_sets_the_initial_state(base_url, browser):
    r = httpx.post(
        f"{base_url}/api/sessions",
        json={"system": "planar_elbow", "q0": [0.3, 0.6], "running": False},
        timeout=60,
    )
    sid, url = r.json()["id"], r.json()["viewer_url"]
    page = _open_viewer(browser, url)
    try:
        _wait_attached(base_url, sid)
        _settle_canvas(page)
        x, y = page.evaluate(JS_SCREEN_POINT, "/lagrangelab/link2/tip")
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 11):  # drag the tip down and to the left in small moves
            page.mouse.move(x - 8 * k, y + 10 * k)
            page.wait_for_timeout(60)
        page.mouse.up()
        s = _wait_state(base_url, sid, lambda s: s["q0"] != [0.3, 0.6])  # the drag set q0
        assert s["qd0"] == [0.0, 0.0] and s["t"] < 0.5 and s["running"] is False
    finally:
        page.close()
        httpx.delete(f"{base_url}/api/sessions/{sid}")
