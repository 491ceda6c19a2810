"""Pages of an instructor's course: the plots of a system without inputs, and the
development-mode reload (``lagrangelab serve --reload-content``)."""

from __future__ import annotations

import json
import os
import socket
import threading
from pathlib import Path

import httpx
import pytest

from browsing import NO_WEBGL, needs_browser, needs_npm
from lagrangelab.content.course import Course


@needs_npm
@needs_browser
def test_plots_of_a_system_without_inputs_show_no_null(base_url: str, browser) -> None:
    context = browser.new_context()
    context.add_init_script(NO_WEBGL)
    page = context.new_page()
    try:
        page.goto(f"{base_url}/systems/falling_mass")
        text = page.evaluate(
            """async () => {
                const { createPlots } = await import("/static/js/plots.js");
                const box = document.createElement("div");
                document.body.append(box);
                createPlots(box, [{ name: "x", latex: "x", unit: "m" }], { inputs: false });
                return box.textContent;
            }"""
        )
        assert "T + V" in text  # the drift row is there
        assert "null" not in text
    finally:
        context.close()


# --- the development mode: serve --reload-content --------------------------------------------
LESSON = """\
---
title: A slider
chapter: 1
order: 1
summary: One line.
objectives: [Know $m$.]
system: slider
---
{text}

{filler}

```{{exercise}}
id: slider-m
prompt: What is $m$?
answer: m
tests:
  - {{answer: "m", outcome: correct}}
```
"""

SYSTEM = """\
id: slider
title: {title}
coordinates:
  - {{name: x, unit: m}}
parameters:
  - {{name: m, default: 1, min: 0.1, max: 2, positive: true}}
  - {{name: k, default: 1, min: 0.1, max: 5, positive: true}}
kinetic: '1/2 m x_dot^2'
potential: '1/2 k x^2'
"""

FILLER = "\n\n".join(f"Paragraph {k} of filler text to scroll past." for k in range(80))


def _serve(course_dir: Path, *, reload_content: bool):
    """The app on a free port for ``course_dir``; returns (base url, stop)."""
    import uvicorn

    from lagrangelab.app import Settings, create_app

    app = create_app(Settings(warm=False, viewer=False, reload_content=reload_content))
    app.state.course = Course(course_dir)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    base = f"http://127.0.0.1:{sock.getsockname()[1]}"
    for _ in range(400):  # a bound against hangs, not a stopwatch
        if server.started:
            break
        threading.Event().wait(0.05)

    def stop() -> None:
        server.should_exit = True
        thread.join(timeout=10)

    return base, stop


def _bump(f: Path, text: str) -> None:
    """Rewrite ``f`` with a surely newer mtime (filesystems with coarse stamps)."""
    st = f.stat()
    f.write_text(text, encoding="utf-8")
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))


@pytest.fixture
def course_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("LAGRANGELAB_LESSONS", str(tmp_path))
    (tmp_path / "01-slider.md").write_text(
        LESSON.format(text="First version.", filler=FILLER), encoding="utf-8"
    )
    (tmp_path / "slider.yaml").write_text(SYSTEM.format(title="A slider"), encoding="utf-8")
    return tmp_path


def _next_event(lines) -> dict:
    for line in lines:
        if line.startswith("data: "):
            return json.loads(line[6:])
    raise AssertionError("the stream ended without an event")


def test_content_events_name_the_changed_lesson_and_system(course_dir):
    base, stop = _serve(course_dir, reload_content=True)
    try:
        assert httpx.get(f"{base}/api/dev/mode").json() == {"reload_content": True}
        with httpx.stream("GET", f"{base}/api/dev/content-events", timeout=30) as r:
            assert r.headers["content-type"].startswith("text/event-stream")
            lines = r.iter_lines()
            assert next(lines).startswith("retry:")
            _bump(course_dir / "01-slider.md", LESSON.format(text="Second.", filler=""))
            event = _next_event(lines)
            assert event == {"files": ["01-slider.md"], "lessons": ["slider"], "systems": []}
            _bump(course_dir / "slider.yaml", SYSTEM.format(title="A spring slider"))
            event = _next_event(lines)
            assert event["systems"] == ["slider"] and event["lessons"] == ["slider"]
        # the system page's data follow the edit without a restart
        assert httpx.get(f"{base}/api/systems/slider").json()["title"] == "A spring slider"
    finally:
        stop()


def test_without_the_mode_there_is_no_stream(course_dir):
    base, stop = _serve(course_dir, reload_content=False)
    try:
        assert httpx.get(f"{base}/api/dev/mode").json() == {"reload_content": False}
        r = httpx.get(f"{base}/api/dev/content-events")
        assert r.status_code == 404 and "--reload-content" in r.json()["detail"]
    finally:
        stop()


@needs_npm
@needs_browser
def test_an_open_lesson_reloads_when_saved_and_keeps_its_scroll(course_dir, browser):
    base, stop = _serve(course_dir, reload_content=True)
    context = browser.new_context()
    context.add_init_script(NO_WEBGL)
    page = context.new_page()
    try:
        page.goto(f"{base}/lessons/slider")
        page.get_by_text("First version.").wait_for()
        page.wait_for_function("() => window.__devreloadWatching === true")
        page.evaluate("window.scrollTo(0, 1500)")
        y = page.evaluate("window.scrollY")
        assert y > 1000
        with page.expect_event("load"):
            _bump(course_dir / "01-slider.md", LESSON.format(text="Edited version.", filler=FILLER))
        page.get_by_text("Edited version.").wait_for()
        page.wait_for_function(f"() => Math.abs(window.scrollY - {y}) < 5")
    finally:
        context.close()
        stop()
