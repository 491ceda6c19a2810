"""Start-up of the student's pages: how long after the page is ready the 3D view shows.

Runs the app under uvicorn in a child process (its disk cache warm: every lesson, its
derivation and a session of its system are asked for once before timing), opens every
lesson page and every system page in Debian's Chromium (software WebGL, as in the tests)
and records, on the page's own clock (``performance.now()``, ms from navigation):

* **ready** — ``DOMContentLoaded`` of the page: its HTML and modules are in;
* **live** — the live column is mounted (``#live[data-ready]`` or ``#viewer`` with its
  session; the session is created and its stream open);
* **canvas** — the 3D view's ``<canvas>`` exists in the viewer's iframe (viser's client
  has started; headless Chromium keeps its drawing buffer 0×0 until a resize, so its
  size says nothing here);
* **pose** — the scene has arrived (the hub's marker node, sent after every node of the
  scene) and a moving frame has been posed by the session.

The table gives the median of ``--runs`` loads of each page (after one unmeasured load),
as ``canvas − ready`` and ``pose − ready``, plus ``live − ready`` (how long the column
itself took). Goal: pose − ready ≤ 3 s on every lesson, ≤ 2 s for the PUMA live column.

    .venv/bin/python bench/pages.py [--runs 3] [--only puma,regressor] [--base URL]
"""

from __future__ import annotations

import argparse
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--enable-unsafe-swiftshader",
]

# On the top page only: poll every animation frame for the milestones (the iframe is on
# the same origin, so its document and viser's scene graph can be read from here).
PROBE = """(() => {
  if (window !== window.top) return;
  const marks = (window.__startup = {});
  const mark = (k) => { if (!(k in marks)) marks[k] = performance.now(); };
  document.addEventListener('DOMContentLoaded', () => mark('ready'));
  const tick = () => {
    const live = document.querySelector('#live[data-ready], [data-ready="true"] #viewer');
    if (live || document.body?.dataset.ready) mark('live');
    const frame = document.querySelector('iframe.viewer-frame');
    const doc = frame && frame.contentDocument;
    const canvas = doc && doc.querySelector('canvas');
    if (canvas) mark('canvas');
    const m = frame && frame.contentWindow && frame.contentWindow.__viserMutable;
    const nodes = m && m.nodeRefFromName ? Object.keys(m.nodeRefFromName) : [];
    if (nodes.some((n) => n.startsWith('/lagrangelab/ready/'))) {
      mark('scene');
      const moved = nodes.some((n) => {
        const o = m.nodeRefFromName[n];
        return /^\\/lagrangelab\\/[^/]+$/.test(n) && o && o.position &&
          (o.position.x !== 0 || o.position.y !== 0 || o.position.z !== 0 ||
           o.quaternion.w !== 1);
      });
      if (moved) mark('pose');
    }
    if (!('pose' in marks)) requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
})()"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """The app in a child process on a free port (the user's disk cache)."""

    def __init__(self) -> None:
        self.port = _free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, PYTHONUNBUFFERED="1", LAGRANGELAB_WARM="0")
        self.proc = subprocess.Popen(
            [
                sys.executable, "-m", "uvicorn", "--factory", "lagrangelab.app:create_app",
                "--host", "127.0.0.1", "--port", str(self.port), "--log-level", "warning",
            ],
            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{self.base}/api/sessions", timeout=5).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or self.proc.poll() is not None:
                raise RuntimeError("the server did not start")
            time.sleep(0.2)

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            self.proc.kill()


def pages(base: str) -> list[tuple[str, str, str]]:
    """(label, URL, system) of every lesson page, then of every system page."""
    out = []
    with httpx.Client(base_url=base, timeout=600) as http:
        for row in http.get("/api/lessons").json():
            if row.get("broken") or not row.get("system"):
                continue
            out.append((f"lesson {row['slug']}", f"/lessons/{row['slug']}", row["system"]))
        for s in http.get("/api/systems").json():
            out.append((f"system {s['id']}", f"/systems/{s['id']}", s["id"]))
    return out


def warm(base: str, todo: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
    """What the server's warm-up leaves behind: every lesson, derivation and compiled
    model built once (a session of each system, ended at once). Returns the pages that
    can be timed (a lesson the server refuses is reported and left out)."""
    ok = []
    with httpx.Client(base_url=base, timeout=900) as http:
        for label, url, system in todo:
            if label.startswith("lesson "):
                r = http.get(f"/api/lessons/{url.rsplit('/', 1)[1]}")
                if r.status_code != 200:
                    print(f"{label}: the server answers {r.status_code}, left out", flush=True)
                    continue
            http.get(f"/api/systems/{system}/derivation").raise_for_status()
            r = http.post("/api/sessions", json={"system": system})
            if r.status_code == 201:
                http.delete(f"/api/sessions/{r.json()['id']}")
            ok.append((label, url, system))
    return ok


def measure(browser, url: str, timeout_s: float = 90.0) -> dict[str, float]:
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    try:
        page.add_init_script(PROBE)
        page.goto(url, wait_until="commit")
        deadline = time.monotonic() + timeout_s
        marks: dict = {}
        while time.monotonic() < deadline:
            marks = page.evaluate("() => window.__startup || {}")
            if "pose" in marks:
                break
            time.sleep(0.1)
        return marks
    finally:
        page.close()


def _ms(marks: dict, key: str) -> float | None:
    if key not in marks or "ready" not in marks:
        return None
    return marks[key] - marks["ready"]


def _fmt(values: list[float | None]) -> str:
    got = [v for v in values if v is not None]
    if not got:
        return "     —"
    med = statistics.median(got) / 1e3
    return f"{med:6.2f}" + ("" if len(got) == len(values) else "*")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3, help="measured loads per page")
    ap.add_argument("--only", default="", help="comma-separated parts of page labels")
    ap.add_argument("--base", default="", help="an app already running (default: start one)")
    ap.add_argument("--no-systems", action="store_true", help="lesson pages only")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    server = None if args.base else Server()
    base = args.base or server.base
    try:
        todo = pages(base)
        if args.no_systems:
            todo = [t for t in todo if t[0].startswith("lesson ")]
        if args.only:
            keys = args.only.split(",")
            todo = [t for t in todo if any(k in t[0] for k in keys)]
        t0 = time.monotonic()
        todo = warm(base, todo)
        print(f"warm-up: {time.monotonic() - t0:.1f} s", flush=True)
        print(f"{'page':44s} {'live':>7s} {'canvas':>7s} {'pose':>7s}   (s after ready, median)")
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
            try:
                for label, url, _ in todo:
                    measure(browser, base + url)  # the unmeasured first load
                    runs = [measure(browser, base + url) for _ in range(args.runs)]
                    cols = [_fmt([_ms(m, k) for m in runs]) for k in ("live", "canvas", "pose")]
                    print(f"{label:44s} {cols[0]:>7s} {cols[1]:>7s} {cols[2]:>7s}", flush=True)
            finally:
                browser.close()
        print("(* some runs never reached that point within 90 s)")
    finally:
        if server is not None:
            server.close()


if __name__ == "__main__":
    main()
