"""viser, behind one door: the only module of the app that imports it or reads its insides.

The rest of the app uses viser's public API on the objects this module hands out (a
server, its clients, ``client.scene`` and the handles it returns) and calls the functions
here for the rest. What is here beyond viser's documented API — its fast path — is five
shortcuts, each measured worth it (:mod:`.hub`, :mod:`.wire`), each listed with the
public call that would replace it in ``docs/viser-upstream.md``:

* **the request path** of a new websocket (``server._websock_server._live_connections``):
  the proxy's upstream URL names the session and the link; viser does not hand it to
  ``on_client_connect``;
* **a client's message buffer** (``client._websock_connection.get_message_buffer()`` and
  its atomic counter, lock, events and loop): a display frame of all clients held and
  released together, one wake-up of viser's loop per tick instead of one per client;
* **a handle's own message** (``handle._impl``, ``SceneApi._queue_scene_message``): a
  pose sent without the public setter's ``np.allclose`` (the view skips unchanged values
  already);
* **the scene's owner id and viser's message classes** (``SceneApi._owner_id``,
  ``viser._messages``): the hub writes the pose frames itself (:mod:`.wire`), in viser's
  own message dicts, and the proxy checks a browser's frame is one viser can read;
* **the client's build in the wheel** (``viser/client/build/index.html``): the app serves
  it under its own origin.

:func:`probe` checks that each of these is where viser 1.1 keeps it and names what is
not. The first use (:func:`fast`) runs it once: with everything found, the fast path;
otherwise one warning line names what is missing and every function here takes viser's
public API instead (``handle.position = …``, ``client.atomic()`` and ``flush()``, viser
drawing every frame, the client fetched from viser's own HTTP port). The request path has
no public stand-in: without it the hub asks each new client who it is through its scene
(:data:`HELLO`, see :class:`.hub.ViewerHub`). Nothing here raises into the live view.
"""

from __future__ import annotations

import dataclasses
import logging
import re
import urllib.request
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

log = logging.getLogger(__name__)

__all__ = [
    "HELLO",
    "HeldBuffers",
    "Probe",
    "call_soon",
    "camera_message",
    "client_buffer",
    "client_html",
    "fast",
    "hello_in",
    "node_update",
    "on_request_path",
    "pose_messages",
    "pose_sender",
    "probe",
    "readable",
    "reset",
    "scene_owner",
    "start_server",
    "version",
]

HELLO = "/lagrangelab_hello_"
"""Prefix of the hidden node the hub adds to a client it cannot place (``HELLO
{client_id}_{token}``, hex token, a top-level node so that viser makes no parents for
it): the proxy sees it on its own upstream connection and names the client (the
public-API stand-in for the request path)."""
_HELLO = re.compile(rb"/lagrangelab_hello_(\d+)_([0-9a-f]+)")

_MESSAGES = (
    "Message",
    "SetPositionMessage",
    "SetOrientationMessage",
    "SceneNodeUpdateMessage",
    "ViewerCameraMessage",
)
_BUFFER_FIELDS = ("atomic_counter", "buffer_lock", "event_loop", "message_event", "flush_event")


@dataclasses.dataclass(frozen=True)
class Probe:
    """What :func:`probe` found: viser's ``version`` and the ``missing`` private names
    (dotted, as the fast path reads them); the fast path needs none missing."""

    version: str
    missing: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.missing


def _assigns(cls: type, name: str) -> bool:
    """Whether ``cls.__init__`` sets ``self.<name>`` (an instance attribute, which a
    class-level look-up cannot see without building one)."""
    for klass in cls.__mro__:
        code = getattr(vars(klass).get("__init__"), "__code__", None)
        if code is not None and name in code.co_names:
            return True
    return False


def version() -> str:
    """The installed viser's version (``"missing"`` when it is not installed)."""
    try:
        import viser
    except ImportError:
        return "missing"
    return str(getattr(viser, "__version__", "unknown"))


def probe(server: Any = None) -> Probe:
    """The private names the fast path relies on that this viser lacks.

    Reads classes and modules only (nothing is started); given a running ``server``, it
    also checks what lives on its instances (the websocket server's connection map, the
    scene's owner id).
    """
    missing: list[str] = []
    try:
        import viser
        from viser import _messages, infra
        from viser._scene_api import SceneApi
        from viser._scene_handles import SceneNodeHandle, _SceneNodeHandleState
        from viser._viser import ClientHandle, ViserServer
        from viser.infra._async_message_buffer import AsyncMessageBuffer
    except ImportError as exc:
        return Probe(version(), (f"import: {exc}",))

    for name in _MESSAGES:
        if not hasattr(_messages, name):
            missing.append(f"viser._messages.{name}")
    msg = getattr(_messages, "Message", None)
    for name in ("deserialize", "as_serializable_dict"):
        if msg is not None and not callable(getattr(msg, name, None)):
            missing.append(f"viser._messages.Message.{name}")
    if not callable(getattr(SceneApi, "_queue_scene_message", None)):
        missing.append("viser.SceneApi._queue_scene_message")
    if not _assigns(SceneApi, "_owner_id"):
        missing.append("viser.SceneApi._owner_id")
    if not _assigns(SceneNodeHandle, "_impl"):
        missing.append("viser.SceneNodeHandle._impl")
    state = {f.name for f in dataclasses.fields(_SceneNodeHandleState)}
    for name in ("name", "api", "position", "wxyz"):
        if name not in state:
            missing.append(f"viser.SceneNodeHandle._impl.{name}")
    if not _assigns(ClientHandle, "_websock_connection"):
        missing.append("viser.ClientHandle._websock_connection")
    if not callable(getattr(infra.WebsockClientConnection, "get_message_buffer", None)):
        missing.append("viser.infra.WebsockClientConnection.get_message_buffer")
    fields = {f.name for f in dataclasses.fields(AsyncMessageBuffer)}
    for name in _BUFFER_FIELDS:
        if name not in fields:
            missing.append(f"viser.infra.AsyncMessageBuffer.{name}")
    if not callable(getattr(AsyncMessageBuffer, "atomic_start", None)):
        missing.append("viser.infra.AsyncMessageBuffer.atomic_start")
    if not _assigns(ViserServer, "_websock_server"):
        missing.append("viser.ViserServer._websock_server")
    if not _assigns(infra.WebsockServer, "_live_connections"):
        missing.append("viser.infra.WebsockServer._live_connections")
    if not callable(getattr(infra.WebsockServer, "on_client_connect", None)):
        missing.append("viser.infra.WebsockServer.on_client_connect")
    if not _client_path().is_file():
        missing.append("viser/client/build/index.html")
    if server is not None:
        ws = getattr(server, "_websock_server", None)
        if not isinstance(getattr(ws, "_live_connections", None), dict):
            missing.append("ViserServer()._websock_server._live_connections")
        if not isinstance(getattr(server.scene, "_owner_id", None), str):
            missing.append("ViserServer().scene._owner_id")
    del viser
    return Probe(version(), tuple(dict.fromkeys(missing)))


_selected: bool | None = None


def fast() -> bool:
    """Whether the fast path is on (decided by :func:`probe` at the first call; a
    warning names what made it fall back)."""
    global _selected
    if _selected is None:
        found = probe()
        _selected = found.ok
        if not found.ok:
            log.warning(
                "viser %s lacks what the fast path reads (%s): the 3D view uses viser's "
                "public API only (slower per viewer)",
                found.version,
                ", ".join(found.missing),
            )
    return _selected


def reset() -> None:
    """Forget the choice of :func:`fast` (the next call probes again; for the tests)."""
    global _selected
    _selected = None


# --- the server -----------------------------------------------------------------------------
def start_server(host: str, port: int) -> Any:
    """A running ``viser.ViserServer`` on ``host:port`` with an empty, minimized panel
    (the page around the view has the controls and the connection state)."""
    import viser

    server = viser.ViserServer(host=host, port=port, verbose=False)
    # With no GUI element in it, viser's panel holds only its connection status;
    # minimized, without logo or share button, it is a thin rail (the viewer page's
    # style, :mod:`lagrangelab.viewer`, hides that too).
    server.gui.configure_theme(show_logo=False, show_share_button=False)
    server.gui.main_panel.minimize()
    if fast():
        late = probe(server)
        if not late.ok:  # the classes had the names, this server's objects do not
            global _selected
            _selected = False
            log.warning(
                "viser %s server lacks %s: the 3D view uses viser's public API only",
                late.version,
                ", ".join(late.missing),
            )
    return server


def on_request_path(server: Any, callback: Callable[[int, str], None]) -> bool:
    """Call ``callback(client_id, path)`` with the request path (query included) of each
    new websocket of ``server``, before viser's ``on_client_connect`` for it (viser's
    infra callback runs when the socket opens, before the client's first message).

    False when this viser keeps the path elsewhere: then nothing is registered (the
    public API has no way to it; the hub asks the client instead, :data:`HELLO`)."""
    if not fast():
        return False
    ws = server._websock_server

    def remember(conn: Any) -> None:
        try:
            path = ws._live_connections[conn.client_id].request.path
        except (AttributeError, KeyError):
            log.error("cannot read the viewer's request path (viser %s changed?)", version())
            return
        callback(conn.client_id, path)

    ws.on_client_connect(remember)
    return True


def hello_in(payload: bytes) -> tuple[int, str] | None:
    """The ``(client_id, token)`` of a :data:`HELLO` node named in one frame's msgpack
    document, if any.

    >>> hello_in(b"\\xb6/lagrangelab_hello_7_abc\\x01")
    (7, 'abc')
    >>> hello_in(b"nothing") is None
    True
    """
    m = _HELLO.search(payload)
    return None if m is None else (int(m.group(1)), m.group(2).decode())


# --- a client's outgoing buffer -----------------------------------------------------------------
def client_buffer(client: Any) -> Any:
    """viser's outgoing message buffer of one client, or None on the public path (then
    the client is drawn inside ``client.atomic()`` and flushed)."""
    if not fast():
        return None
    try:
        buf = client._websock_connection.get_message_buffer()
        for name in ("atomic_start", *_BUFFER_FIELDS):
            getattr(buf, name)
        if not isinstance(buf.atomic_counter, int):
            return None
        return buf
    except AttributeError:
        return None


class HeldBuffers:
    """Client buffers held in viser's own atomic state while a frame is queued, then let
    go together (:meth:`release`), so viser's loop wakes once for all of them."""

    def __init__(self) -> None:
        self.held: list[Any] = []

    def hold(self, buf: Any) -> None:
        """Hold ``buf`` (a :func:`client_buffer`): what is queued now waits for
        :meth:`release`, as inside ``client.atomic()``."""
        buf.atomic_start()
        self.held.append(buf)

    def release(self) -> Callable[[], None] | None:
        """Let the held frames go; returns the call that wakes viser's loop to send them
        (any thread may make it; None if nothing was held)."""
        if not self.held:
            return None
        held, self.held = self.held, []
        for buf in held:
            with buf.buffer_lock:
                buf.atomic_counter -= 1

        def wake() -> None:
            # every client's frame goes out now, not at the end of viser's own 1/60 s
            # window timer: that timer starts after each send, so it runs a little slower
            # than the ticker and would merge every sixth frame or so into the next
            for buf in held:
                buf.message_event.set()
                buf.flush_event.set()

        loop = held[0].event_loop
        return lambda: call_soon(loop, wake)


def call_soon(loop: Any, fn: Callable, *args: Any) -> None:
    """``fn(*args)`` on ``loop``, from any thread (nothing if that loop has stopped:
    nobody is left to send to)."""
    try:
        loop.call_soon_threadsafe(fn, *args)
    except RuntimeError:
        pass


# --- a handle's pose ------------------------------------------------------------------------
def pose_sender(handle: Any, attr: str) -> Callable[[tuple[float, ...]], None]:
    """A function that sends a new ``position`` or ``wxyz`` (``attr``) of ``handle``.

    The public setters (``handle.position = …``) compare the new value with the old one
    by ``np.allclose`` and were most of the cost of a frame with many sessions; the view
    already skips unchanged values, so the fast path queues viser's own message directly
    (and keeps the handle's state right, e.g. for late joiners). On the public path, or
    if this handle is not laid out as the probe expects, it is the public setter.
    """

    def public(value: tuple[float, ...]) -> None:
        setattr(handle, attr, np.asarray(value, float))

    if not fast():
        return public
    try:
        from viser import _messages

        impl = handle._impl
        current = impl.position if attr == "position" else impl.wxyz
        make: Callable[[str, Any], Any] = (
            _messages.SetPositionMessage if attr == "position" else _messages.SetOrientationMessage
        )
        queue = impl.api._queue_scene_message
        if not callable(queue) or not isinstance(current, np.ndarray):
            return public
    except (AttributeError, ImportError):
        return public
    name = impl.name

    def direct(value: tuple[float, ...]) -> None:
        current[:] = value
        queue(make(name, value))

    return direct


# --- viser's messages -----------------------------------------------------------------------
def scene_owner(scene: Any) -> str | None:
    """The owner id viser stamps on the messages of a scene (``str(client_id)`` for a
    client's own scene): the browser applies a message to the node of that owner only.
    None on the public path (then the hub lets viser draw every frame)."""
    if not fast():
        return None
    owner = getattr(scene, "_owner_id", None)
    return owner if isinstance(owner, str) else None


def pose_messages(path: str, owner: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """viser's own serialized ``SetPositionMessage`` and ``SetOrientationMessage`` of the
    node ``path`` in the scene of ``owner`` (:func:`scene_owner`): the templates of a pose
    frame (:class:`.wire.PoseEncoder` puts the numbers in)."""
    from viser import _messages

    position = _messages.SetPositionMessage(path, (0.0, 0.0, 0.0))
    wxyz = _messages.SetOrientationMessage(path, (1.0, 0.0, 0.0, 0.0))
    position.owner = wxyz.owner = owner  # as SceneApi._queue_scene_message stamps them
    return position.as_serializable_dict(), wxyz.as_serializable_dict()


def node_update(path: str, props: dict[str, Any], owner: str, buffers: list) -> dict[str, Any]:
    """viser's serialized update of some properties of a node (binary arrays appended to
    ``buffers``, as viser lays them out)."""
    from viser import _messages

    update = _messages.SceneNodeUpdateMessage(path, props, owner)
    return update.as_serializable_dict(buffers)


def readable(data: bytes) -> bool:
    """Whether a browser's frame is a message viser can read.

    The fast path asks viser's own message class; the public path can only check it is
    a msgpack map with a string ``type`` (what every message of viser's client is).

    >>> readable(b"junk")
    False
    """
    if fast():
        from viser import _messages

        try:
            _messages.Message.deserialize(data)
        except Exception:  # whatever viser would have raised on it
            return False
        return True
    try:
        doc = msgspec.msgpack.decode(data)
    except (msgspec.DecodeError, TypeError, ValueError):
        return False
    return isinstance(doc, dict) and isinstance(doc.get("type"), str)


_CAMERA = {
    "wxyz": (1.0, 0.0, 0.0, 0.0),
    "position": (3.0, -3.0, 2.0),
    "fov": 1.0,
    "near": 0.01,
    "far": 100.0,
    "image_height": 480,
    "image_width": 640,
    "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}


def camera_message() -> bytes:
    """A browser's first message, its camera: viser registers a client only on it. For
    clients without a browser (the tests, ``bench/sessions.py``)."""
    if fast():
        from viser import _messages

        msg = _messages.ViewerCameraMessage(**_CAMERA)  # type: ignore[arg-type]
        return msgspec.msgpack.encode(msg.as_serializable_dict())
    return msgspec.msgpack.encode({"type": "ViewerCameraMessage", **_CAMERA})


# --- the web client -------------------------------------------------------------------------
def _client_path() -> Path:
    import viser

    return Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"


@cache
def _client_file() -> str:
    return _client_path().read_text(encoding="utf-8")


def client_html(port: int | None = None) -> str:
    """viser's built client (one self-contained HTML file, ~0.8 MB): from the installed
    wheel (read once), or, where this viser keeps it elsewhere, from what the running
    viser server on ``port`` serves at ``/``. OSError when neither is there."""
    try:
        return _client_file()
    except OSError:
        if port is None:
            raise
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5) as r:
        return r.read().decode("utf-8")
