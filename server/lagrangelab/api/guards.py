"""ASGI middleware that guards every request before a route sees it.

* :class:`BodyLimit` refuses a request body over its route's limit with **413**, before
  reading it: a ``Content-Length`` above the limit is answered at once, and a chunked body
  is counted as it streams (the route's ``await request.body()`` fails as soon as the
  count passes the limit, so at most one chunk more than the limit is ever held).
  Without it, a 200 MB JSON body was read whole, parsed (171 → 771 MB of memory, 17 s)
  and only then refused by validation with a 422.
* :class:`PageGuard` adds the security headers to every HTTP response
  (``Content-Security-Policy`` with ``frame-ancestors 'self'``, ``X-Content-Type-Options:
  nosniff``, ``Referrer-Policy``) and gives each browser an id: a random cookie
  (``lagrangelab_bid``, HttpOnly, SameSite=Lax) set on the first response, which the
  per-client limits read (:func:`browser_id`). The viewer under ``/viewer/`` (viser's
  single-file client: inline scripts, WebAssembly, blob workers) has its own looser
  policy; ``/docs`` (Swagger UI from a CDN, inline script) only gets ``frame-ancestors``.
* :func:`origin_allowed` is the websocket's check of ``Origin``: a browser always sends
  it, and a page of another site must not drive a student's session through its stream or
  its 3D view. No ``Origin`` (a script, a test client) is allowed: such a client is not a
  victim's browser.

>>> from starlette.applications import Starlette
>>> from starlette.responses import PlainTextResponse
>>> from starlette.routing import Route
>>> from starlette.testclient import TestClient
>>> async def echo(request):
...     return PlainTextResponse(str(len(await request.body())))
>>> app = BodyLimit(Starlette(routes=[Route("/", echo, methods=["POST"])]), default=10)
>>> client = TestClient(app)
>>> client.post("/", content=b"x" * 10).text, client.post("/", content=b"x" * 11).status_code
('10', 413)
"""

from __future__ import annotations

import base64
import hashlib
import json
import re
import secrets
from collections.abc import Iterable, Sequence
from pathlib import Path
from urllib.parse import urlsplit

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from .errors import BodyTooLarge

__all__ = [
    "BROWSER_COOKIE",
    "CSP_PAGES",
    "CSP_VIEWER",
    "BodyLimit",
    "PageGuard",
    "browser_id",
    "origin_allowed",
]

BROWSER_COOKIE = "lagrangelab_bid"
"""The cookie that names a browser for the per-client limits (not a login: a new
browser, or a cleared cookie, is a new client)."""
_BID = re.compile(r"^[A-Za-z0-9_-]{16,64}$")
_SCOPE_KEY = "lagrangelab.browser_id"

CSP_PAGES = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self'; "
    "media-src 'self' data: blob:; frame-src 'self'; frame-ancestors 'self'; "
    "object-src 'none'; base-uri 'self'; form-action 'self'"
)
"""The lesson, system, home and instructor pages: every script is an ES module of
``/static`` or ``/vendor`` (no eval), and the only inline scripts, the pages' import maps,
are allowed by their hashes (:func:`inline_script_hashes`, added to ``script-src``).
Inline *styles* stay allowed: KaTeX positions its glyphs with ``style`` attributes, uPlot
and MathLive set element styles, and the instructor page has a ``<style>`` block."""
CSP_VIEWER = (
    "default-src 'self'; script-src 'self' 'unsafe-inline' 'unsafe-eval' "
    "'wasm-unsafe-eval' blob:; worker-src 'self' blob:; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; font-src 'self' data:; connect-src 'self' data: blob:; "
    "media-src 'self' data: blob:; frame-ancestors 'self'; object-src 'none'; "
    "base-uri 'self'; form-action 'self'"
)
"""viser's client: one self-contained HTML file whose scripts are inline, with
WebAssembly and blob workers; still only ever talks to this origin and may only be framed
by it."""
CSP_DOCS = "frame-ancestors 'self'; object-src 'none'; base-uri 'self'"
"""``/docs`` and ``/redoc``: FastAPI's pages load Swagger UI / ReDoc from a CDN with an
inline script; only framing is restricted."""
_DOCS = ("/docs", "/redoc")


_INLINE_SCRIPT = re.compile(r"<script(?![^>]*\bsrc=)[^>]*>(.*?)</script>", re.S)


def inline_script_hashes(pages: Iterable[Path]) -> tuple[str, ...]:
    """``'sha256-…'`` sources of the inline scripts of ``pages`` (the import maps that
    name the vendored modules), for ``script-src``.

    >>> import tempfile
    >>> page = Path(tempfile.mkdtemp()) / "p.html"
    >>> _ = page.write_text('<script type="importmap">{}</script><script src="/a.js"></script>')
    >>> inline_script_hashes([page])
    ("'sha256-RBNvo1WzZ4oRRq0W9+hknpT7T8If536DEMBg9hyq/4o='",)
    """
    found = []
    for page in pages:
        try:
            text = page.read_text(encoding="utf-8")
        except OSError:
            continue
        for body in _INLINE_SCRIPT.findall(text):
            digest = base64.b64encode(hashlib.sha256(body.encode()).digest()).decode()
            found.append(f"'sha256-{digest}'")
    return tuple(dict.fromkeys(found))


def _header(scope: Scope, name: bytes) -> bytes | None:
    for key, value in scope.get("headers", ()):
        if key == name:
            return value
    return None


def browser_id(scope: Scope) -> str:
    """The browser id of a request: its cookie's, or ``""`` (no cookie yet — a script, or a
    browser's first request — or outside the middleware). The id made for a response's
    ``Set-Cookie`` does not count for the request that got it: else a client that never
    sends the cookie back would be a new client on every request."""
    return scope.get(_SCOPE_KEY, "")


def _cookie_bid(scope: Scope) -> str | None:
    raw = _header(scope, b"cookie")
    if raw is None:
        return None
    for part in raw.decode("latin-1").split(";"):
        name, _, value = part.strip().partition("=")
        if name == BROWSER_COOKIE and _BID.match(value):
            return value
    return None


class PageGuard:
    """Security headers on every HTTP response and a browser-id cookie (module doc)."""

    def __init__(
        self, app: ASGIApp, *, viewer_prefix: str = "/viewer", script_hashes: Sequence[str] = ()
    ):
        self.app = app
        self.viewer_prefix = viewer_prefix
        extra = "".join(f" {h}" for h in script_hashes)
        self.pages = CSP_PAGES.replace("script-src 'self';", f"script-src 'self'{extra};")

    def policy(self, path: str) -> str:
        if path == self.viewer_prefix or path.startswith(self.viewer_prefix + "/"):
            return CSP_VIEWER
        if path.startswith(_DOCS):
            return CSP_DOCS
        return self.pages

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        bid = _cookie_bid(scope)
        scope[_SCOPE_KEY] = bid or ""
        fresh = bid is None
        if fresh:
            bid = secrets.token_urlsafe(16)
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        csp = self.policy(scope.get("path", "")).encode()

        async def guarded_send(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                present = {k.lower() for k, _ in headers}
                for name, value in (
                    (b"content-security-policy", csp),
                    (b"x-content-type-options", b"nosniff"),
                    (b"referrer-policy", b"same-origin"),
                ):
                    if name not in present:
                        headers.append((name, value))
                if fresh:
                    cookie = (
                        f"{BROWSER_COOKIE}={bid}; Path=/; Max-Age=31536000; HttpOnly; SameSite=Lax"
                    )
                    headers.append((b"set-cookie", cookie.encode()))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, guarded_send)


class BodyLimit:
    """413 for a request body over its route's limit (see the module doc).

    ``default`` bytes for every route; ``routes`` lists ``(regex, limit)`` pairs for the
    routes that need more (the first that matches the path wins).
    """

    def __init__(self, app: ASGIApp, *, default: int, routes: Iterable[tuple[str, int]] = ()):
        self.app = app
        self.default = int(default)
        self.routes: Sequence[tuple[re.Pattern, int]] = [
            (re.compile(pattern), int(limit)) for pattern, limit in routes
        ]

    def limit_for(self, path: str) -> int:
        for pattern, limit in self.routes:
            if pattern.match(path):
                return limit
        return self.default

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.limit_for(scope.get("path", ""))
        length = _header(scope, b"content-length")
        if length is not None:
            text = length.decode("latin-1").strip()
            if not text.isdigit():
                await _refuse(send, 400, "Content-Length is not a whole number of bytes.")
                return
            if int(text) > limit:  # refused before a byte of the body is read
                await _refuse(send, 413, BodyTooLarge(limit).detail)
                return
        seen = 0
        started = over = False

        async def counted_receive() -> Message:
            nonlocal seen, over
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    over = True
                    raise BodyTooLarge(limit)
            return message

        async def tracked_send(message: Message) -> None:
            nonlocal started
            if over and not started:
                # the app's answer to its failed read (FastAPI turns an exception from the
                # body into a 400 "error parsing the body"): the answer is the 413 below
                return
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counted_receive, tracked_send)
        except Exception:
            if not over or started:
                raise
        if over and not started:
            await _refuse(send, 413, BodyTooLarge(limit).detail)


async def _refuse(send: Send, status: int, detail: str) -> None:
    body = json.dumps({"detail": detail}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),  # the rest of the body is not read
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


def origin_allowed(scope: Scope, public_origins: Iterable[str] = ()) -> bool:
    """Whether a websocket's ``Origin`` is this app's own: the ``Host`` the request came
    to (any scheme: a TLS proxy in front changes it), or one of ``public_origins``
    (``https://lab.example.edu``). A request without ``Origin`` is not a browser's and is
    allowed.

    >>> scope = {"headers": [(b"host", b"lab:8000"), (b"origin", b"http://lab:8000")]}
    >>> origin_allowed(scope)
    True
    >>> origin_allowed({"headers": [(b"host", b"lab:8000"), (b"origin", b"http://evil.example")]})
    False
    >>> origin_allowed({"headers": [(b"host", b"lab:8000")]})
    True
    """
    raw = _header(scope, b"origin")
    if raw is None:
        return True
    origin = raw.decode("latin-1").strip().rstrip("/").lower()
    if origin in {o.strip().rstrip("/").lower() for o in public_origins}:
        return True
    host = _header(scope, b"host")
    if host is None or origin == "null":
        return False
    return urlsplit(origin).netloc == host.decode("latin-1").strip().lower()
