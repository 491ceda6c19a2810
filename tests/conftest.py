"""Shared fixtures: derivations are built once per test session, in a disk cache of this
run alone (a stale cache from elsewhere can never hide a regression, and the app's servers
in the browser tests reuse what the engine tests derived — the PUMA 560 once, not thrice)."""

from __future__ import annotations

import os
import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import lagrangelab as ll

# One fresh cache folder per run, for every derivation and compiled kernel of the run
# (never the user's ~/.cache/lagrangelab, never a stale one).
os.environ["LAGRANGELAB_CACHE"] = tempfile.mkdtemp(prefix="lagrangelab-cache-")

# Tests never write attempts into the user's database: one throw-away SQLite file per run.
os.environ.setdefault(
    "LAGRANGELAB_ATTEMPTS_URL",
    f"sqlite:///{tempfile.mkdtemp(prefix='lagrangelab-attempts-')}/attempts.sqlite",
)

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--enable-unsafe-swiftshader",  # WebGL on the CPU (SwiftShader) for the viser viewer
]


@pytest.fixture(scope="session")
def derived():
    """``derived(system_id)`` → the derivation of a built-in system, derived once."""
    cache: dict = {}

    def get(system_id: str):
        if system_id not in cache:
            cache[system_id] = ll.derive(ll.load_system(system_id))  # this run's cache
        return cache[system_id]

    return get


@pytest.fixture(scope="module")
def base_url(tmp_path_factory) -> Iterator[str]:
    """The whole app served by uvicorn on a free loopback port, for the browser tests."""
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    import uvicorn

    from lagrangelab.app import Settings, create_app

    app = create_app(Settings(warm=False, session_expiry=30.0))
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline, "uvicorn did not start"
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(timeout=15)
    sock.close()


@pytest.fixture(scope="module")
def browser():
    """Debian's Chromium driven by Playwright (never a downloaded browser)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()
