"""Shared fixtures: derivations are built once, in a disk cache of the test runs alone
(keyed by the engine's code, so a stale entry can never hide a regression), shared by the
workers of a parallel run and by the app's server of the browser tests — the PUMA 560 is
derived once, not once per consumer."""

from __future__ import annotations

import asyncio
import os
import socket
import tempfile
import threading
import time
from collections.abc import Iterator

import pytest
from hypothesis import HealthCheck, settings

import lagrangelab as ll
from browsing import CHROMIUM, HANG_MS, browser_missing
from fronting import NGINX_MISSING
from limits import NO_CLIENT_LIMITS
from postgres import Cluster, postgres_missing

# One cache folder for every derivation and compiled kernel of the run, never the user's
# ~/.cache/lagrangelab: the folder `make test` names (LAGRANGELAB_TEST_RUN_CACHE, kept
# between runs: its keys hash the engine's code, so an edit re-derives), else a fresh one.
# The controller of a parallel run (pytest-xdist) sets it before it starts its workers,
# which inherit it: each system is derived once, not once per worker.
os.environ.setdefault("LAGRANGELAB_TEST_RUN_CACHE", tempfile.mkdtemp(prefix="lagrangelab-cache-"))
os.environ["LAGRANGELAB_CACHE"] = os.environ["LAGRANGELAB_TEST_RUN_CACHE"]

# Tests never write attempts into the user's database: one throw-away SQLite file per run.
os.environ.setdefault(
    "LAGRANGELAB_DATABASE_URL",
    f"sqlite:///{tempfile.mkdtemp(prefix='lagrangelab-attempts-')}/attempts.sqlite",
)

# Property tests never fail on a loaded machine's timing (no deadline) and, in CI, run the
# same examples every time (derandomized: a failure there is reproducible, not a dice roll).
settings.register_profile("dev", deadline=None)
settings.register_profile(
    "ci",
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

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


@pytest.fixture(scope="session")
def base_url(tmp_path_factory) -> Iterator[str]:
    """The whole app served by uvicorn on a free loopback port, for the browser tests."""
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    import uvicorn

    from lagrangelab.app import Settings, create_app

    # One server for every browser test of the run, all from 127.0.0.1 (and scripts without
    # the browser-id cookie): the per-client limits are the security tests' to exercise, so
    # here they are out of the way (one check in flight per client still holds).
    app = create_app(Settings(warm=False, session_expiry=30.0, **NO_CLIENT_LIMITS))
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


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """The URL of a throw-away PostgreSQL cluster of this test process (``postgres.py``),
    deleted at the end; without PostgreSQL every test that asks for it skips."""
    missing = postgres_missing()
    if missing:
        pytest.skip(missing)
    with Cluster() as pg:
        yield pg.url


@pytest.fixture(scope="session")
def browser():
    """Debian's Chromium driven by Playwright (never a downloaded browser); without it, or
    without Playwright or the npm packages, every test that asks for it skips."""
    missing = browser_missing()
    if missing:
        pytest.skip(missing)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield _Guarded(b)
        b.close()


class _Guarded:
    """The browser, whose every new context and page waits up to ``HANG_MS`` by default
    (Playwright's own default is 30 s): a wait fails only when the page hangs, never
    because this machine is slower than another."""

    def __init__(self, browser) -> None:
        self._browser = browser

    def __getattr__(self, name: str):
        return getattr(self._browser, name)

    def new_context(self, **options):
        context = self._browser.new_context(**options)
        context.set_default_timeout(HANG_MS)
        return context

    def new_page(self, **options):
        page = self._browser.new_page(**options)
        page.context.set_default_timeout(HANG_MS)
        page.set_default_timeout(HANG_MS)
        return page


# --- the browser tests: marked, and skipped loudly when the browser cannot run ------------


class _EventLoopGuard:
    """A test that is not a browser test runs with no event loop marked running.

    Playwright's sync API keeps its own asyncio loop marked as running in this thread from
    the session's first browser test to its end (its calls switch greenlets into that
    loop). Tests are spread over the xdist workers, so a worker that ran a browser test
    then runs others: their ``asyncio.run`` would fail ("cannot be called from a running
    event loop"). The mark is taken off for them and put back after (Playwright is idle
    between its calls); ``_get/_set_running_loop`` are asyncio's hooks for exactly this,
    for code that runs loops of its own. Registered as a plugin (not a fixture of this
    conftest) so that it covers the doctests of ``server/`` too.
    """

    @pytest.fixture(autouse=True)
    def _no_event_loop_left_by_playwright(self, request):
        loop = asyncio._get_running_loop()
        if loop is None or "browser" in request.fixturenames:
            yield
            return
        asyncio._set_running_loop(None)
        try:
            yield
        finally:
            asyncio._set_running_loop(loop)


def pytest_configure(config) -> None:
    config.pluginmanager.register(_EventLoopGuard(), "lagrangelab-event-loop-guard")


def pytest_collection_modifyitems(config, items) -> None:
    """Every test that drives the browser carries the ``browser`` mark (``-m "not browser"``
    runs the rest) and skips at collection when Chromium, Playwright or the npm packages
    are missing (no server started, no fixture errors).

    The browser tests are spread over the xdist workers like the rest: each worker that
    runs one starts its own server and Chromium (session fixtures are per worker), and the
    two keep both cores busy where one group left the other core idle half the run."""
    missing = browser_missing()
    skip = pytest.mark.skip(reason=missing) if missing else None
    for item in items:
        if "browser" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)
            if skip is not None:
                item.add_marker(skip)
    # the same for the tests that need PostgreSQL
    pg_missing = postgres_missing()
    for item in items:
        if "postgres_url" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.postgres)
            if pg_missing:
                item.add_marker(pytest.mark.skip(reason=pg_missing))


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:
    """One loud line when browser (or PostgreSQL, or nginx) tests were skipped, saying
    why and how to run them."""
    _nginx_line(terminalreporter)
    pg_missing = postgres_missing()
    pg_skipped = [r for r in terminalreporter.stats.get("skipped", []) if "postgres" in r.keywords]
    if pg_missing and pg_skipped:
        terminalreporter.write_line(
            f"SKIPPED {len(pg_skipped)} POSTGRESQL TESTS: {pg_missing}. Install Debian's "
            "PostgreSQL (`apt-get install postgresql`; .ci/run does) to run them.",
            yellow=True,
            bold=True,
        )
    missing = browser_missing()
    if not missing:
        return
    skipped = [r for r in terminalreporter.stats.get("skipped", []) if "browser" in r.keywords]
    if skipped:
        terminalreporter.write_line(
            f"SKIPPED {len(skipped)} BROWSER TESTS: {missing}. "
            "Install Debian's Chromium (`apt-get install chromium`; .ci/run does) to run them.",
            yellow=True,
            bold=True,
        )


def _nginx_line(terminalreporter) -> None:
    """``serve --workers`` runs Debian's nginx in front (tests/fronting.py)."""
    if NGINX_MISSING is None:
        return
    skipped = [
        r
        for r in terminalreporter.stats.get("skipped", [])
        if isinstance(r.longrepr, tuple) and NGINX_MISSING in str(r.longrepr[-1])
    ]
    if skipped:
        terminalreporter.write_line(
            f"SKIPPED {len(skipped)} NGINX TESTS: {NGINX_MISSING}. "
            "Install Debian's nginx (`apt-get install nginx`; its service need not run) "
            "to run them.",
            yellow=True,
            bold=True,
        )
