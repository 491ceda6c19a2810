"""``/viewer/``: viser's web client, served by the app, and a websocket proxy to viser.

One port serves everything. ``GET /viewer/{session_id}/`` returns viser's client
(``viser/client/build/index.html`` from the installed wheel, a single self-contained
file); the client opens its websocket on its own URL without the trailing slash,
``/viewer/{session_id}``, which this module forwards to the internal viser server at
``ws://127.0.0.1:{port}/session/{session_id}``. The session id in the path is how the
viewer hub (:mod:`lagrangelab.scenes.hub`) knows whose scene to build, so a
``viewer_url`` shows that session and no other.

The proxy also carries the poses, which do not go through viser: it registers a
:class:`~lagrangelab.scenes.hub.ViewerLink` with the hub, names it in the upstream URL,
and a third task sends the pose frames the session ticker drops on it. It opens the link
once it has passed on viser's frame with the link's marker node (the end of the scene),
so every pose arrives after the nodes it moves.

The page is viser's with two things added to its head (:func:`embedded_html`): the
app's ``/static/js/embedded-viewer.js``, which tells the page around the iframe when the
view's websocket opens and closes and when the scene has arrived (the page shows the
connection in its own control row and restarts a lost session), and hides viser's
control panel and notices (the page's row has the controls and the connection state; on
a phone the panel would cover the view). ``POST /viewer/{session_id}/frame`` points the session's
views at the whole system again (the page's Frame button).

viser checks its client's version through the websocket subprotocol ``viser-v{version}``:
the proxy offers the browser's subprotocols upstream and accepts the browser with the one
viser chose (a version mismatch comes back as viser's close code 1002).

The socket is a door into a student's simulation (pause, reset, drag), so the proxy
checks it first: only a page of this app may open it (``Origin``, see
:func:`~lagrangelab.api.guards.origin_allowed`; another site's page is refused with 4403),
a browser's message may be at most ``Settings.ws_max_size`` bytes (else close 1009), and
it must be a message viser can read (:func:`~lagrangelab.scenes.hub.client_message_ok`):
anything else is logged in one line and the socket closed with 1003 — passed on, each junk
frame made viser log a full traceback. viser's own frames may be at most
:data:`UPSTREAM_MAX_SIZE` bytes.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import re
from functools import cache

from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.websockets import WebSocketDisconnect, WebSocketState

from .api.errors import NotFound, Unavailable
from .api.guards import origin_allowed

log = logging.getLogger(__name__)

__all__ = ["VIEWER_PREFIX", "client_html", "embedded_html", "router", "viewer_path"]

VIEWER_PREFIX = "/viewer"
UPSTREAM_MAX_SIZE = 16 * 2**20
"""Bytes of one frame from the internal viser server (the largest scene, the PUMA 560's
first frame, is well under a megabyte)."""
_SESSION_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")

router = APIRouter(prefix=VIEWER_PREFIX, include_in_schema=False)


def viewer_path(session_id: str) -> str:
    """The path of a session's 3D view: ``/viewer/{session_id}/``."""
    return f"{VIEWER_PREFIX}/{session_id}/"


def client_html(port: int | None = None) -> str:
    """viser's built client from the installed package (read once, ~0.8 MB), or from the
    viser server on ``port`` where the package keeps it elsewhere
    (:func:`~lagrangelab.scenes.viser_backend.client_html`)."""
    from .scenes import viser_backend

    return viser_backend.client_html(port)


EMBED_HEAD = (
    '<script src="/static/js/embedded-viewer.js"></script>'
    # what that script marks: viser's panel and notices, beside the canvas
    "<style>[data-ll-hidden] { display: none !important; }</style>"
)


@cache
def embedded_html(port: int | None = None) -> str:
    """viser's client with the page's hook and style in its head (see the module doc)."""
    html = client_html(port)
    head = html.find("<head>")
    if head < 0:
        return EMBED_HEAD + html
    return html[: head + 6] + EMBED_HEAD + html[head + 6 :]


def _page(request: Request) -> HTMLResponse:
    hub = getattr(request.app.state, "viewer", None)
    try:
        try:
            html = embedded_html()
        except OSError:  # not in the wheel where viser 1.1 has it: ask viser's own server
            if hub is None or not hub.running:
                raise
            html = embedded_html(hub.port)
    except OSError as exc:
        raise Unavailable(f"viser's web client is not installed: {exc}") from exc
    # the page is the same for every session; the URL carries the session
    return HTMLResponse(html, headers={"Cache-Control": "public, max-age=3600"})


@router.get("/")
def viewer_index(request: Request) -> HTMLResponse:
    """The viewer without a session (it says how to get one)."""
    return _page(request)


@router.get("/{session_id}/")
def viewer_page(session_id: str, request: Request) -> HTMLResponse:
    """The 3D view of one session."""
    return _page(request)


@router.post("/{session_id}/frame", status_code=204)
def frame_views(session_id: str, request: Request) -> Response:
    """Point the session's 3D views at the whole system (its reachable workspace at the
    current parameters). 404 when there is no such session."""
    hub = getattr(request.app.state, "viewer", None)
    sessions = getattr(request.app.state, "sessions", None)
    if hub is None or sessions is None or sessions.find(session_id) is None:
        raise NotFound(f"no session {session_id!r} (it may have expired)")
    if hub.running:
        hub.frame(session_id)
    return Response(status_code=204)


@router.get("/{session_id}")
def viewer_redirect(session_id: str) -> RedirectResponse:
    # the websocket URL is the page URL without the slash, so the page needs the slash
    return RedirectResponse(viewer_path(session_id))


async def _pump_browser_to_viser(ws: WebSocket, upstream, max_size: int) -> None:
    from .scenes.hub import client_message_ok

    while True:
        msg = await ws.receive()
        if msg["type"] == "websocket.disconnect":
            return
        data = msg.get("bytes")
        if data is not None and len(data) > max_size:
            await ws.close(code=1009, reason="message too big")
            return
        if data is None or not client_message_ok(data):  # viser's client sends msgpack
            size = len(data) if data is not None else len(msg.get("text") or "")
            log.warning(
                "viewer proxy: closed a socket from %s after a frame viser cannot read (%d bytes)",
                ws.client.host if ws.client else "?",
                size,
            )
            await ws.close(code=1003, reason="not a viser message")
            return
        await upstream.send(data)


async def _pump_viser_to_browser(ws: WebSocket, upstream, link) -> None:
    async for data in upstream:
        if isinstance(data, bytes):
            await ws.send_bytes(data)
            link.watch(data)
        else:
            await ws.send_text(data)


async def _pump_poses_to_browser(ws: WebSocket, link) -> None:
    while True:
        await link.event.wait()
        frame = link.take()
        if frame is not None:
            await ws.send_bytes(frame)


async def _proxy(ws: WebSocket, upstream_path: str, session_id: str | None = None) -> None:
    from .scenes.hub import LINK_PARAM

    settings = ws.app.state.settings
    if not origin_allowed(ws.scope, settings.public_origins):
        await ws.close(code=4403, reason="another site's page may not open this viewer")
        return
    hub = getattr(ws.app.state, "viewer", None)
    if hub is None or not hub.running:
        await ws.close(code=1013, reason="the 3D viewer is not running")
        return
    offered = [p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")]
    link = hub.open_link(asyncio.get_running_loop(), session_id)
    url = f"ws://127.0.0.1:{hub.port}{upstream_path}?{LINK_PARAM}={link.id}"
    try:
        await _relay(ws, url, offered, link, settings.ws_max_size)
    finally:
        hub.close_link(link)


async def _relay(ws: WebSocket, url: str, offered: list[str], link, max_size: int) -> None:
    import websockets
    from websockets.asyncio.client import connect

    try:
        upstream = await connect(
            url,
            subprotocols=offered or None,  # type: ignore[arg-type]
            max_size=UPSTREAM_MAX_SIZE,
            compression=None,
            open_timeout=5,
            ping_interval=None,  # viser does not ping; the browser side keeps it alive
        )
    except (OSError, websockets.exceptions.WebSocketException, TimeoutError) as exc:
        log.warning("viewer proxy: cannot reach viser at %s: %s", url, exc)
        await ws.close(code=1011, reason="the 3D viewer is not reachable")
        return
    try:
        await ws.accept(subprotocol=upstream.subprotocol)
        tasks = [
            asyncio.create_task(_pump_browser_to_viser(ws, upstream, max_size)),
            asyncio.create_task(_pump_viser_to_browser(ws, upstream, link)),
            asyncio.create_task(_pump_poses_to_browser(ws, link)),
        ]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            for t in tasks:
                with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, Exception):
                    await t
    finally:
        code = upstream.close_code
        await upstream.close()
        if ws.application_state == WebSocketState.CONNECTED:
            with contextlib.suppress(Exception):
                # pass viser's close code on (1002 = client and server versions differ)
                await ws.close(code=code if code and code != 1006 else 1000)


@router.websocket("/{session_id}")
async def viewer_socket(ws: WebSocket, session_id: str) -> None:
    """The viewer's websocket, forwarded to viser (see the module doc)."""
    if not _SESSION_ID.match(session_id):
        await ws.close(code=1008, reason="malformed session id")
        return
    from .scenes.hub import SESSION_PATH

    await _proxy(ws, f"{SESSION_PATH}{session_id}", session_id)


@router.websocket("")
async def viewer_socket_no_session(ws: WebSocket) -> None:
    """``/viewer/`` without a session: viser shows how to get one."""
    await _proxy(ws, "/")


def viewer_url(request: Request, session_id: str) -> str:
    """The absolute URL of a session's view, on the origin the request came to."""
    return str(request.base_url).rstrip("/") + viewer_path(session_id)
