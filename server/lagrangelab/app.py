"""The web application: ``create_app(settings)`` joins the API, the static pages and the warm-up.

Routes:

* ``/api/...`` — the JSON API (:mod:`lagrangelab.api`), documented at ``/docs``;
* ``/`` — ``web/index.html``, ``/static/...`` — the other files of ``web/`` (ES modules, CSS);
* ``/systems/{id}`` — ``web/system.html``, the page of one built-in system (an HTML 404 page
  for an unknown id);
* ``/lessons/{slug}`` — ``web/lesson.html``, one lesson (an HTML 404 page for an unknown
  slug; a broken lesson file's error is shown in the page);
* ``/vendor/katex/...``, ``/vendor/uplot/...``, ``/vendor/mathlive/...`` — the built files of
  the npm packages in
  ``node_modules/`` (``npm ci`` installs them from ``package-lock.json``; never committed, and
  never fetched from a CDN, so the pages work offline);
* ``/viewer/{session}/`` — the live 3D view of a session (viser's client, its websocket
  proxied to the internal viser server, :mod:`lagrangelab.viewer`);
* ``/instructor`` — ``web/instructor.html``, attempts per exercise and the CSV export (asks
  for the instructor token);
* ``/healthz``, ``/readyz``, ``/metrics`` — the probes and the Prometheus metrics of an
  operator (:mod:`lagrangelab.api.routes.health`).

Settings come from the environment (:meth:`Settings.from_env`, :mod:`lagrangelab.settings`):
every ``LAGRANGELAB_*`` variable, its default and its range are listed in the README
("Settings"), a table written from the class itself.

>>> from fastapi.testclient import TestClient
>>> client = TestClient(create_app(Settings(warm=False)))
>>> client.get("/api/systems/cartpole").json()["title"]
'Cart-pole'
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from html import escape

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.middleware.gzip import GZipMiddleware
from uvicorn.middleware.proxy_headers import ProxyHeadersMiddleware

from . import __version__
from .api.access_log import RequestLog
from .api.deps import DerivationStore, HeavyGate, get_course
from .api.errors import NotFound, install_error_handlers
from .api.guards import BodyLimit, PageGuard, inline_script_hashes
from .api.main import api_router
from .api.ratelimit import RateLimiter
from .api.routes import devreload, health
from .api.services import warmup
from .api.services.metrics import AppMetrics
from .database import default_database_url
from .exercises.attempts import AttemptStore
from .exercises.sandbox import SandboxPool
from .scenes.hub import ViewerHub
from .settings import DEFAULT_NODE_MODULES, DEFAULT_WEB_DIR, Settings
from .simulation import SessionManager
from .systems import system_ids
from .viewer import router as viewer_router

log = logging.getLogger(__name__)

__all__ = ["BODY_LIMITS", "DEFAULT_NODE_MODULES", "DEFAULT_WEB_DIR", "Settings", "create_app"]

BODY_LIMITS: tuple[tuple[str, int], ...] = ((r"^/api/sessions/[^/]+/playback$", 256 * 1024),)
"""``(path regex, bytes)`` of the routes whose bodies may be larger than
``Settings.max_body`` (64 KB): a playback's two motions (at most 512 samples of up to six
coordinates each, numbers only). Otherwise the largest body is an author's check (two
answers of at most 4,000 characters and 30 symbols)."""

VENDOR_DIRS = {"katex": "katex/dist", "uplot": "uplot/dist", "mathlive": "mathlive"}
"""``/vendor/<name>`` → the folder of ``node_modules`` it serves (only built files, except
MathLive's: it has no ``dist/``, its build, fonts and sounds sit at the top of the package)."""


def _lifespan(settings: Settings):
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        warming = None
        if settings.warm:
            # What the disk cache misses is derived by a child process at low priority;
            # a thread loads it and builds the lessons in course order, yielding to
            # requests (api/services/warmup.py).
            warming = warmup.Warmup(app, cache=settings.cache, quiet=app.state.in_flight)
            log.info("warming the derivations and lessons in the background")
            warming.start()
        sessions: SessionManager = app.state.sessions
        sessions.start()
        hub: ViewerHub = app.state.viewer
        if settings.viewer:
            hub.start()
        sandbox: SandboxPool = app.state.sandbox
        if settings.warm:  # else the checker processes start with the first check
            sandbox.start(wait=False)
        await _open_database(app.state.attempts)
        try:
            yield
        finally:
            if warming is not None:
                warming.stop()
            hub.stop()
            sessions.stop()
            await sandbox.aclose()
            app.state.attempts.close()

    return lifespan


async def _open_database(store: AttemptStore) -> None:
    """Open the database and run its migrations before the first request. One that cannot
    be reached is logged and named by ``/readyz``; the store tries again on its next use."""
    try:
        await asyncio.to_thread(lambda: store.engine)
    except Exception:
        log.exception("the database cannot be opened; /readyz answers 503 until it can")


def create_app(settings: Settings | None = None) -> FastAPI:
    """The FastAPI application (``settings`` defaults to :meth:`Settings.from_env`)."""
    settings = settings or Settings.from_env()
    app = FastAPI(
        title="Lagrange Lab",
        version=__version__,
        summary="Equations of motion of robots and mechanical systems, derived step by step "
        "with Lagrange's equations.",
        lifespan=_lifespan(settings),
    )
    app.state.settings = settings
    app.state.derivations = DerivationStore(cache=settings.cache)
    app.state.sessions = SessionManager(
        expiry=settings.session_expiry,
        per_client=settings.sessions_per_client,
        per_address=settings.sessions_per_address,
        id_prefix=settings.worker_id,
    )
    app.state.viewer = ViewerHub(app.state.sessions, port=settings.viewer_port)
    app.state.sandbox = SandboxPool(
        settings.check_workers, timeout=settings.check_timeout, memory_mb=settings.check_memory_mb
    )
    if settings.attempts_url and not settings.database_url:
        log.warning("LAGRANGELAB_ATTEMPTS_URL is deprecated: name it LAGRANGELAB_DATABASE_URL")
    app.state.attempts = AttemptStore(settings.database or default_database_url())
    app.state.check_limiter = RateLimiter(settings.check_limit, settings.check_window)
    app.state.session_limiter = RateLimiter(settings.session_limit, settings.session_window)
    app.state.heavy_limiter = RateLimiter(settings.heavy_limit, settings.heavy_window)
    app.state.heavy_gate = HeavyGate(settings.heavy_workers, settings.heavy_queue)
    app.state.metrics = AppMetrics(app.state.sessions, app.state.sandbox)
    app.state.warmed = threading.Event()  # set when the warm-up has every lesson ready
    # a class behind one address (NAT) stores many attempts: the address may hold 50×
    app.state.attempt_limiter = RateLimiter(settings.attempts_per_day, 86400.0, ip_factor=50)
    # Outermost last: the proxy headers name the client first, then the security headers
    # and the browser id, then the size limit (before any route reads a byte), then gzip.
    # The PUMA 560's derivation is ~6 MB of JSON, mostly repetitive sympy text: gzip ~10×.
    app.add_middleware(GZipMiddleware, minimum_size=2048, compresslevel=6)
    app.add_middleware(BodyLimit, default=settings.max_body, routes=BODY_LIMITS)
    # the pages' import maps are their only inline scripts: allowed by their hashes
    app.add_middleware(
        PageGuard, script_hashes=inline_script_hashes(sorted(settings.web_dir.glob("*.html")))
    )
    # every request's id (and, for JSON logs, its access line), with the client's address
    app.add_middleware(RequestLog, access=settings.log_format == "json")
    app.add_middleware(ProxyHeadersMiddleware, trusted_hosts=settings.forwarded_allow_ips)
    # requests in flight: the warm-up waits for a quiet moment between its steps
    app.state.in_flight = warmup.InFlight()
    app.add_middleware(warmup.CountRequests, counter=app.state.in_flight)
    install_error_handlers(app)
    app.include_router(api_router)
    app.include_router(devreload.router, prefix="/api")  # its stream: --reload-content only
    app.include_router(viewer_router)
    app.include_router(health.router)  # /healthz, /readyz, /metrics

    web = settings.web_dir
    if not (web / "index.html").is_file():
        log.warning("no web pages at %s (set LAGRANGELAB_WEB); serving the API only", web)

    @app.get("/", include_in_schema=False)
    def home() -> FileResponse:
        index = web / "index.html"
        if not index.is_file():
            raise NotFound(f"no web/index.html at {web}; set LAGRANGELAB_WEB")
        return FileResponse(index)

    @app.get("/systems/{system_id}", include_in_schema=False, response_model=None)
    def system_page(system_id: str) -> FileResponse | HTMLResponse:
        # The page itself is static; its modules fetch the system from the API. Checking
        # the id here gives a real 404 for a mistyped link instead of a page that fails later.
        if system_id not in system_ids():
            return HTMLResponse(_not_found_page(system_id), status_code=404)
        page = web / "system.html"
        if not page.is_file():
            raise NotFound(f"no web/system.html at {web}; set LAGRANGELAB_WEB")
        return FileResponse(page)

    @app.get("/lessons/{slug}", include_in_schema=False, response_model=None)
    def lesson_page(slug: str, request: Request) -> FileResponse | HTMLResponse:
        # One static page for every lesson: lesson.js fetches /api/lessons/{slug} (and shows
        # a broken file's error, file:line: message, in the page). The listing reads only
        # front matter, so a mistyped link gets a real 404 cheaply.
        lessons = get_course(request).summaries()
        if slug not in {lesson["slug"] for lesson in lessons}:
            return HTMLResponse(_lesson_not_found_page(slug, lessons), status_code=404)
        page = web / "lesson.html"
        if not page.is_file():
            raise NotFound(f"no web/lesson.html at {web}; set LAGRANGELAB_WEB")
        return FileResponse(page)

    @app.get("/instructor", include_in_schema=False)
    def instructor_page() -> FileResponse:
        page = web / "instructor.html"
        if not page.is_file():
            raise NotFound(f"no web/instructor.html at {web}; set LAGRANGELAB_WEB")
        return FileResponse(page)

    if not (settings.node_modules / "katex").is_dir():
        log.warning(
            "no KaTeX in %s: run `npm ci` (or `make serve`); pages will show raw LaTeX",
            settings.node_modules,
        )
    for name, sub in VENDOR_DIRS.items():
        folder = settings.node_modules / sub
        app.mount(f"/vendor/{name}", StaticFiles(directory=folder, check_dir=False), name=name)
    app.mount("/static", StaticFiles(directory=web, check_dir=False), name="static")
    return app


def _not_found_page(system_id: str) -> str:
    """A small HTML page for an unknown system id, with links to the known ones.

    >>> "cartpole" in _not_found_page("nope")
    True
    """
    ids = system_ids()
    links = "".join(f'<li><a href="/systems/{i}">{i}</a></li>' for i in ids)
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8" />'
        "<title>Unknown system · Lagrange Lab</title>"
        '<link rel="stylesheet" href="/static/css/style.css" /></head>'
        '<body><main class="wrap"><h1>No such system</h1>'
        f"<p>There is no built-in system <code>{escape(system_id)}</code>. The known ones:</p>"
        f'<ul>{links}</ul><p><a href="/">Back to Lagrange Lab</a></p></main></body></html>'
    )


def _lesson_not_found_page(slug: str, lessons: list[dict]) -> str:
    """A small HTML page for an unknown lesson slug, with links to the lessons there are.

    >>> page = _lesson_not_found_page("<x>", [{"slug": "pendulum", "title": "A & B"}])
    >>> 'href="/lessons/pendulum"' in page, "&lt;x&gt;" in page, "A &amp; B" in page
    (True, True, True)
    """
    links = "".join(
        f'<li><a href="/lessons/{escape(s["slug"])}">{escape(s["title"])}</a></li>' for s in lessons
    )
    return (
        '<!doctype html><html lang="en"><head><meta charset="utf-8" />'
        "<title>Unknown lesson · Lagrange Lab</title>"
        '<link rel="stylesheet" href="/static/css/style.css" /></head>'
        '<body><main class="wrap"><h1>No such lesson</h1>'
        f"<p>There is no lesson <code>{escape(slug)}</code>. The lessons:</p>"
        f'<ul>{links}</ul><p><a href="/">Back to Lagrange Lab</a></p></main></body></html>'
    )
