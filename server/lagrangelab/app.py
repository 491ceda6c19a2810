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
  for the instructor token).

Settings come from the environment (:meth:`Settings.from_env`):

======================  ======================  ==============================================
variable                default                 meaning
======================  ======================  ==============================================
``LAGRANGELAB_HOST``    ``127.0.0.1``           interface ``lagrangelab serve`` binds to
``LAGRANGELAB_PORT``    ``8000``                its port
``LAGRANGELAB_WARM``    off (``serve``: on)     derive every built-in system at startup
``LAGRANGELAB_WEB``     the repository's web/   folder of the static pages
``LAGRANGELAB_NODE``    the repository's        ``node_modules`` folder of the pages' npm
                        node_modules/           dependencies (KaTeX, uPlot, MathLive)
``LAGRANGELAB_CACHE``   ~/.cache/lagrangelab    derivation cache (read by ``mechanics.cache``)
``LAGRANGELAB_EXPIRY``  ``60``                  seconds a live session lasts unwatched
``LAGRANGELAB_VIEWER``  on                      run the 3D viewer (viser, 127.0.0.1 only)
======================  ======================  ==============================================

Answer checks and attempts (:mod:`lagrangelab.api.routes.exercises`):

================================  ==============================  ============================
variable                          default                         meaning
================================  ==============================  ============================
``LAGRANGELAB_CHECK_WORKERS``     ``2``                           sandboxed checker processes
``LAGRANGELAB_CHECK_TIMEOUT``     ``3``                           seconds a check may take
``LAGRANGELAB_CHECK_RATE``        ``10/10``                       checks per client / seconds
``LAGRANGELAB_ATTEMPTS_URL``      SQLite file in                  where attempts are recorded
                                  ~/.local/share/lagrangelab/     (any SQLAlchemy URL)
``LAGRANGELAB_INSTRUCTOR_TOKEN``  unset: the view is off          token of ``/instructor``
``LAGRANGELAB_CHECK_COST``        ``0.25``                        worker seconds one check's
                                                                  token pays for (a 3 s
                                                                  timeout costs 12 checks)
``LAGRANGELAB_ATTEMPTS_PER_DAY``  ``200``                         stored attempts per client
                                                                  and exercise in 24 h
``LAGRANGELAB_TOKEN_FAILURES``    ``10/60``                       wrong instructor tokens per
                                                                  address / seconds, then 429
================================  ==============================  ============================

Limits against one client taking the class down (``docs/security.md`` says which client
each one counts: the address, the browser id, or both):

=====================================  =============  =========================================
variable                               default        meaning
=====================================  =============  =========================================
``LAGRANGELAB_MAX_BODY``               ``65536``      bytes of a request body (413 above)
``LAGRANGELAB_WS_MAX_SIZE``            ``262144``     bytes of one websocket message
``LAGRANGELAB_PUBLIC_ORIGINS``         none           extra origins allowed to open the
                                                      websockets (comma-separated)
``LAGRANGELAB_FORWARDED_ALLOW_IPS``    ``127.0.0.1``  proxies whose ``X-Forwarded-For`` is read
``LAGRANGELAB_SESSIONS_PER_CLIENT``    ``4``          live sessions per browser
``LAGRANGELAB_SESSIONS_PER_ADDRESS``   ``100``        live sessions per address
``LAGRANGELAB_SESSION_RATE``           ``10/60``      sessions created per client / seconds
``LAGRANGELAB_HEAVY_WORKERS``          ``2``          heavy computations at once
``LAGRANGELAB_HEAVY_QUEUE``            ``4``          more that may wait (then 503)
``LAGRANGELAB_HEAVY_RATE``             ``20/60``      heavy requests per client / seconds
``LAGRANGELAB_MAX_WORK``               ``360000``     steps × degrees of freedom of one
                                                      ``/simulate``
``LAGRANGELAB_HEADER_TIMEOUT``         ``10``         seconds to send a request's headers
``LAGRANGELAB_KEEP_ALIVE``             ``5``          seconds an idle connection stays open
``LAGRANGELAB_MAX_CONNECTIONS``        ``1000``       open connections (then 503)
=====================================  =============  =========================================

>>> from fastapi.testclient import TestClient
>>> client = TestClient(create_app(Settings(warm=False)))
>>> client.get("/api/systems/cartpole").json()["title"]
'Cart-pole'
"""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import AsyncIterator, Mapping
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from html import escape
from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles
from starlette.middleware.gzip import GZipMiddleware
from uvicorn.middleware.proxy_headers import ProxyHeadersMiddleware

from . import __version__
from .api.deps import DerivationStore, HeavyGate, load_available
from .api.errors import install_error_handlers
from .api.guards import BodyLimit, PageGuard, inline_script_hashes
from .api.main import api_router
from .api.ratelimit import RateLimiter
from .api.routes import devreload
from .api.routes.lessons import get_course
from .exercises.attempts import AttemptStore, default_attempts_url
from .exercises.sandbox import SandboxPool
from .scenes.hub import ViewerHub
from .simulation import SessionManager
from .systems import SYSTEM_IDS, content_systems
from .viewer import router as viewer_router

log = logging.getLogger(__name__)

__all__ = ["BODY_LIMITS", "DEFAULT_NODE_MODULES", "DEFAULT_WEB_DIR", "Settings", "create_app"]

BODY_LIMITS: tuple[tuple[str, int], ...] = ()
"""``(path regex, bytes)`` of the routes whose bodies may be larger than
``Settings.max_body`` (64 KB). None needs more today: the largest body is an author's
check (two answers of at most 4,000 characters and 30 symbols). A route that takes a
file would be listed here."""

DEFAULT_WEB_DIR = Path(__file__).resolve().parents[2] / "web"
"""``web/`` at the top of the repository (``server/lagrangelab/app.py`` → ``../../web``)."""

DEFAULT_NODE_MODULES = Path(__file__).resolve().parents[2] / "node_modules"
"""``node_modules/`` next to ``package.json`` at the top of the repository."""

VENDOR_DIRS = {"katex": "katex/dist", "uplot": "uplot/dist", "mathlive": "mathlive"}
"""``/vendor/<name>`` → the folder of ``node_modules`` it serves (only built files, except
MathLive's: it has no ``dist/``, its build, fonts and sounds sit at the top of the package)."""

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off", ""}


def _env_bool(env: Mapping[str, str], name: str, default: bool) -> bool:
    """``1/true/yes/on`` or ``0/false/no/off`` (any case); ``default`` when unset.

    >>> _env_bool({"X": "Off"}, "X", True), _env_bool({}, "X", True)
    (False, True)
    """
    raw = env.get(name)
    if raw is None:
        return default
    value = raw.strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise ValueError(f"{name}={raw!r}: expected one of 1, true, yes, on, 0, false, no, off")


def _check_settings(env: Mapping[str, str]) -> dict:
    """The answer-check fields of :class:`Settings` from ``LAGRANGELAB_CHECK_*`` and co.

    >>> _check_settings({"LAGRANGELAB_CHECK_RATE": "5/60"})["check_window"]
    60.0
    """
    out: dict = {}
    raw = env.get("LAGRANGELAB_CHECK_WORKERS", "2")
    if not raw.strip().isdigit() or not 1 <= int(raw) <= 64:
        raise ValueError(f"LAGRANGELAB_CHECK_WORKERS={raw!r}: expected a whole number 1 … 64")
    out["check_workers"] = int(raw)
    raw = env.get("LAGRANGELAB_CHECK_TIMEOUT", "3")
    try:
        out["check_timeout"] = float(raw)
    except ValueError:
        raise ValueError(f"LAGRANGELAB_CHECK_TIMEOUT={raw!r} is not a number") from None
    if not 0 < out["check_timeout"] <= 600:
        raise ValueError(f"LAGRANGELAB_CHECK_TIMEOUT={raw} must be in (0, 600] seconds")
    raw = env.get("LAGRANGELAB_CHECK_RATE", "10/10")
    count, _, seconds = raw.partition("/")
    try:
        out["check_limit"], out["check_window"] = int(count), float(seconds or "10")
    except ValueError:
        raise ValueError(f"LAGRANGELAB_CHECK_RATE={raw!r}: expected checks/seconds") from None
    if out["check_limit"] < 1 or not out["check_window"] > 0:
        raise ValueError(f"LAGRANGELAB_CHECK_RATE={raw!r}: both numbers must be > 0")
    out["attempts_url"] = env.get("LAGRANGELAB_ATTEMPTS_URL") or None
    out["instructor_token"] = env.get("LAGRANGELAB_INSTRUCTOR_TOKEN") or None
    out["check_cost"] = _number(env, "LAGRANGELAB_CHECK_COST", 0.25, 0.001, 60.0)
    out["attempts_per_day"] = int(_number(env, "LAGRANGELAB_ATTEMPTS_PER_DAY", 200, 1, 10**6))
    out["token_failures"], out["token_window"] = _rate(env, "LAGRANGELAB_TOKEN_FAILURES", "10/60")
    return out


def _number(env: Mapping[str, str], name: str, default: float, low: float, high: float) -> float:
    """A number from ``env[name]`` in ``[low, high]`` (``default`` when unset).

    >>> _number({"N": "4"}, "N", 1, 1, 10), _number({}, "N", 1, 1, 10)
    (4.0, 1.0)
    """
    raw = env.get(name)
    if raw is None or not raw.strip():
        return float(default)
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{name}={raw!r} is not a number") from None
    if not low <= value <= high:
        raise ValueError(f"{name}={raw} must be in [{low:g}, {high:g}]")
    return value


def _rate(env: Mapping[str, str], name: str, default: str) -> tuple[int, float]:
    """``count/seconds`` from ``env[name]``.

    >>> _rate({"R": "5/60"}, "R", "1/1")
    (5, 60.0)
    """
    raw = env.get(name) or default
    count, _, seconds = raw.partition("/")
    try:
        out = int(count), float(seconds)
    except ValueError:
        raise ValueError(f"{name}={raw!r}: expected count/seconds, like {default}") from None
    if out[0] < 1 or not out[1] > 0:
        raise ValueError(f"{name}={raw!r}: both numbers must be > 0")
    return out


def _limit_settings(env: Mapping[str, str]) -> dict:
    """The fields of :class:`Settings` that keep one client from taking the class down.

    >>> _limit_settings({"LAGRANGELAB_PUBLIC_ORIGINS": "https://a.edu, https://b.edu"})[
    ...     "public_origins"]
    ('https://a.edu', 'https://b.edu')
    """
    out: dict = {}
    for field_name, var, default, low, high in (
        ("max_body", "MAX_BODY", 65536, 1024, 2**30),
        ("ws_max_size", "WS_MAX_SIZE", 262144, 1024, 2**30),
        ("sessions_per_client", "SESSIONS_PER_CLIENT", 4, 1, 10_000),
        ("sessions_per_address", "SESSIONS_PER_ADDRESS", 100, 1, 100_000),
        ("heavy_workers", "HEAVY_WORKERS", 2, 1, 64),
        ("heavy_queue", "HEAVY_QUEUE", 4, 0, 1000),
        ("max_work", "MAX_WORK", 360_000, 1, 10**9),
        ("max_connections", "MAX_CONNECTIONS", 1000, 1, 10**6),
    ):
        out[field_name] = int(_number(env, f"LAGRANGELAB_{var}", default, low, high))
    out["header_timeout"] = _number(env, "LAGRANGELAB_HEADER_TIMEOUT", 10.0, 0.1, 3600)
    out["keep_alive"] = _number(env, "LAGRANGELAB_KEEP_ALIVE", 5.0, 0.1, 3600)
    out["session_limit"], out["session_window"] = _rate(env, "LAGRANGELAB_SESSION_RATE", "10/60")
    out["heavy_limit"], out["heavy_window"] = _rate(env, "LAGRANGELAB_HEAVY_RATE", "20/60")
    origins = env.get("LAGRANGELAB_PUBLIC_ORIGINS", "")
    out["public_origins"] = tuple(o.strip() for o in origins.split(",") if o.strip())
    out["forwarded_allow_ips"] = env.get("LAGRANGELAB_FORWARDED_ALLOW_IPS") or "127.0.0.1"
    return out


@dataclass(frozen=True)
class Settings:
    """How the app runs. Immutable; build one with :meth:`from_env` or directly.

    ``warm`` derives every built-in system in a background thread at startup, so the first
    student to open the PUMA 560 does not wait; ``cache`` uses the disk cache of
    derivations (off only for benchmarks and tests of the engine itself).
    """

    host: str = "127.0.0.1"
    port: int = 8000
    warm: bool = False
    web_dir: Path = field(default=DEFAULT_WEB_DIR)
    node_modules: Path = field(default=DEFAULT_NODE_MODULES)
    """Where ``npm ci`` put KaTeX and uPlot (served at ``/vendor/...``)."""
    cache: bool = True
    session_expiry: float = 60.0
    """Seconds a live session survives with no viewer, no stream and no API call."""
    viewer: bool = True
    """Run the viser server of the 3D views (on 127.0.0.1, an internal port)."""
    viewer_port: int = 0
    """Its port (0: any free port; only the app's proxy talks to it)."""
    check_workers: int = 2
    """Worker processes that check answers (:class:`~.exercises.sandbox.SandboxPool`)."""
    check_timeout: float = 3.0
    """Seconds of wall time one check may take; then its worker is killed and replaced."""
    check_memory_mb: int = 512
    """Address space of a checker process (``RLIMIT_AS``)."""
    check_limit: int = 10
    check_window: float = 10.0
    """At most ``check_limit`` checks per client in ``check_window`` seconds (then 429)."""
    attempts_url: str | None = None
    """SQLAlchemy URL of the attempts database (None: :func:`default_attempts_url`)."""
    instructor_token: str | None = field(default=None, repr=False)
    """Token of the instructor view (None: the view answers 401)."""
    check_cost: float = 0.25
    """Worker seconds one token of the check rate limit pays for: a check is charged
    ``seconds / check_cost`` tokens (at least one), so a 3 s timeout costs 12 checks."""
    attempts_per_day: int = 200
    """Attempts one client may store per exercise in 24 h (then 429)."""
    token_failures: int = 10
    token_window: float = 60.0
    """Wrong instructor tokens per address in ``token_window`` seconds (then 429)."""
    max_body: int = 65536
    """Bytes of a request body (413 above; :data:`BODY_LIMITS` lists the larger ones)."""
    ws_max_size: int = 262144
    """Bytes of one websocket message from a browser (the socket closes with 1009)."""
    public_origins: tuple[str, ...] = ()
    """Origins (``https://lab.example.edu``) allowed to open the websockets besides the
    ``Host`` the request came to."""
    forwarded_allow_ips: str = "127.0.0.1"
    """Proxies whose ``X-Forwarded-For`` names the client (comma-separated addresses or
    networks, or ``*``); anyone else's header is ignored."""
    sessions_per_client: int = 4
    sessions_per_address: int = 100
    """Live sessions one browser id / one address may hold (then 429)."""
    session_limit: int = 10
    session_window: float = 60.0
    """Sessions one client may create per ``session_window`` seconds."""
    heavy_workers: int = 2
    heavy_queue: int = 4
    """Heavy computations at once, and how many more may wait (then 503)."""
    heavy_limit: int = 20
    heavy_window: float = 60.0
    """Heavy requests one client may send per ``heavy_window`` seconds."""
    max_work: int = 360_000
    """Steps × degrees of freedom of one ``/simulate`` (a PUMA 560's 60 s at 1 ms)."""
    header_timeout: float = 10.0
    keep_alive: float = 5.0
    max_connections: int = 1000
    """``lagrangelab serve``: seconds a client has to send its headers, seconds an idle
    connection stays open, and open connections at most (then 503)."""
    reload_content: bool = False
    """Development mode (``serve --reload-content``): ``GET /api/dev/content-events``
    streams the course's file changes, and open pages reload when theirs is saved."""

    @classmethod
    def from_env(
        cls, env: Mapping[str, str] | None = None, *, warm_default: bool = False
    ) -> Settings:
        """Settings from ``LAGRANGELAB_*`` variables (see the module doc).

        >>> s = Settings.from_env({"LAGRANGELAB_PORT": "9000", "LAGRANGELAB_WARM": "1"})
        >>> s.host, s.port, s.warm
        ('127.0.0.1', 9000, True)
        """
        env = os.environ if env is None else env
        port_raw = env.get("LAGRANGELAB_PORT", "8000")
        try:
            port = int(port_raw)
        except ValueError:
            raise ValueError(f"LAGRANGELAB_PORT={port_raw!r} is not a port number") from None
        if not 0 <= port <= 65535:
            raise ValueError(f"LAGRANGELAB_PORT={port} is outside 0 … 65535")
        web = env.get("LAGRANGELAB_WEB")
        node = env.get("LAGRANGELAB_NODE")
        expiry_raw = env.get("LAGRANGELAB_EXPIRY", "60")
        try:
            expiry = float(expiry_raw)
        except ValueError:
            raise ValueError(f"LAGRANGELAB_EXPIRY={expiry_raw!r} is not a number") from None
        if not expiry > 0:
            raise ValueError(f"LAGRANGELAB_EXPIRY={expiry} must be > 0 seconds")
        return cls(
            host=env.get("LAGRANGELAB_HOST", "127.0.0.1"),
            port=port,
            warm=_env_bool(env, "LAGRANGELAB_WARM", warm_default),
            web_dir=Path(web).expanduser().resolve() if web else DEFAULT_WEB_DIR,
            node_modules=Path(node).expanduser().resolve() if node else DEFAULT_NODE_MODULES,
            session_expiry=expiry,
            viewer=_env_bool(env, "LAGRANGELAB_VIEWER", True),
            reload_content=_env_bool(env, "LAGRANGELAB_RELOAD_CONTENT", False),
            **_check_settings(env),
            **_limit_settings(env),
        )


def _warm_lessons(app: FastAPI, stop: threading.Event) -> None:
    """Build every lesson once (derivations are warm by now), so that the first student
    does not wait and ``GET /api/lessons`` lists the lessons broken beyond their front
    matter too. A broken lesson is logged and kept with its error."""
    from .api.routes.lessons import course_of
    from .systems.yaml_loader import ContentError

    course = course_of(app)
    for row in course.summaries():
        if stop.is_set():
            return
        if row["broken"] is None:
            try:
                course.lesson(row["slug"])
            except ContentError as exc:
                log.warning("lesson %s is broken: %s", row["slug"], exc)
            except Exception:  # one bad lesson must not stop the others
                log.exception("lesson %s failed to build", row["slug"])
    log.info("lessons ready")
    if stop.is_set():
        return
    try:  # the PUMA lesson's table of constants: ~15 s the first time, then disk-cached
        from .mechanics import derive
        from .mechanics.puma_constants import puma_constants
        from .systems import load_system

        puma_constants(derive(load_system("puma560")))
        log.info("PUMA 560 constants ready")
    except Exception:
        log.exception("the PUMA 560 constants could not be computed")


def _lifespan(settings: Settings):
    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        stop = threading.Event()
        thread = None
        if settings.warm:
            # A daemon thread: a derivation cannot be interrupted, and a long one (PUMA)
            # must not keep the process alive after Ctrl-C.
            store: DerivationStore = app.state.derivations

            def warm() -> None:
                store.warm(load_available(), stop)
                _warm_lessons(app, stop)  # the list then shows every broken lesson

            thread = threading.Thread(target=warm, name="lagrangelab-warm", daemon=True)
            log.info("warming the derivation cache in the background")
            thread.start()
        sessions: SessionManager = app.state.sessions
        sessions.start()
        hub: ViewerHub = app.state.viewer
        if settings.viewer:
            hub.start()
        sandbox: SandboxPool = app.state.sandbox
        if settings.warm:  # else the checker processes start with the first check
            sandbox.start(wait=False)
        try:
            yield
        finally:
            stop.set()
            hub.stop()
            sessions.stop()
            await sandbox.aclose()
            app.state.attempts.close()

    return lifespan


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
    )
    app.state.viewer = ViewerHub(app.state.sessions, port=settings.viewer_port)
    app.state.sandbox = SandboxPool(
        settings.check_workers, timeout=settings.check_timeout, memory_mb=settings.check_memory_mb
    )
    app.state.attempts = AttemptStore(settings.attempts_url or default_attempts_url())
    app.state.check_limiter = RateLimiter(settings.check_limit, settings.check_window)
    app.state.session_limiter = RateLimiter(settings.session_limit, settings.session_window)
    app.state.heavy_limiter = RateLimiter(settings.heavy_limit, settings.heavy_window)
    app.state.heavy_gate = HeavyGate(settings.heavy_workers, settings.heavy_queue)
    # a class behind one address (NAT) stores many attempts: the address may hold 50×
    app.state.attempt_limiter = RateLimiter(settings.attempts_per_day, 86400.0, ip_factor=50)
    app.state.token_limiter = RateLimiter(
        settings.token_failures, settings.token_window, ip_factor=1
    )
    # Outermost last: the proxy headers name the client first, then the security headers
    # and the browser id, then the size limit (before any route reads a byte), then gzip.
    # The PUMA 560's derivation is ~6 MB of JSON, mostly repetitive sympy text: gzip ~10×.
    app.add_middleware(GZipMiddleware, minimum_size=2048, compresslevel=6)
    app.add_middleware(BodyLimit, default=settings.max_body, routes=BODY_LIMITS)
    # the pages' import maps are their only inline scripts: allowed by their hashes
    app.add_middleware(
        PageGuard, script_hashes=inline_script_hashes(sorted(settings.web_dir.glob("*.html")))
    )
    app.add_middleware(ProxyHeadersMiddleware, trusted_hosts=settings.forwarded_allow_ips)
    install_error_handlers(app)
    app.include_router(api_router)
    app.include_router(devreload.router, prefix="/api")  # its stream: --reload-content only
    app.include_router(viewer_router)

    web = settings.web_dir
    if not (web / "index.html").is_file():
        log.warning("no web pages at %s (set LAGRANGELAB_WEB); serving the API only", web)

    @app.get("/", include_in_schema=False)
    def home() -> FileResponse:
        index = web / "index.html"
        if not index.is_file():
            raise HTTPException(404, f"no web/index.html at {web}; set LAGRANGELAB_WEB")
        return FileResponse(index)

    @app.get("/systems/{system_id}", include_in_schema=False, response_model=None)
    def system_page(system_id: str) -> FileResponse | HTMLResponse:
        # The page itself is static; its modules fetch the system from the API. Checking
        # the id here gives a real 404 for a mistyped link instead of a page that fails later.
        if system_id not in SYSTEM_IDS and system_id not in content_systems():
            return HTMLResponse(_not_found_page(system_id), status_code=404)
        page = web / "system.html"
        if not page.is_file():
            raise HTTPException(404, f"no web/system.html at {web}; set LAGRANGELAB_WEB")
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
            raise HTTPException(404, f"no web/lesson.html at {web}; set LAGRANGELAB_WEB")
        return FileResponse(page)

    @app.get("/instructor", include_in_schema=False)
    def instructor_page() -> FileResponse:
        page = web / "instructor.html"
        if not page.is_file():
            raise HTTPException(404, f"no web/instructor.html at {web}; set LAGRANGELAB_WEB")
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
    ids = [*SYSTEM_IDS, *sorted(content_systems())]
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
