"""The viser server behind ``/viewer/``: one scene per browser, driven by its session.

viser runs its own websocket server, bound to 127.0.0.1 on an internal port; the web app
proxies ``/viewer/{session_id}`` to ``ws://127.0.0.1:{port}/session/{session_id}``
(:mod:`lagrangelab.viewer`). When a browser connects, the hub reads that path to learn
which session the client belongs to, builds the session's :class:`SystemView` in the
client's own ``client.scene`` (nothing is shared between clients), and from then on draws
every frame the session ticker hands it — all sessions of one system posed in one batched
evaluation.

**The poses take a shorter way than viser's.** A viewer that comes through the app's
proxy has a :class:`ViewerLink`: the proxy's end of its connection. Each tick, the hub
encodes the session's whole pose as one viser frame (:mod:`.wire`; the browser applies a
frame's messages together, as those of one ``client.atomic()`` block) and drops it on the
link; the proxy sends it to the browser, between viser's own frames. viser still builds
the scene, resizes it, sets the camera and handles the drags (the page around the view
has the controls, the numbers and the connection state: viser's panel is empty); what it is
given in a tick is held in its atomic state and flushed at once (:class:`_Batch`). The
link opens for poses only once the proxy has passed on the frame with the end of the
scene (a marker node named after the link), so a pose never reaches the browser before
its nodes; until then, and when the browser is slow, only the newest pose is kept — each
is the whole pose, so nothing is lost by skipping one. A viewer without a link (straight
to viser's port) gets everything from viser, inside ``client.atomic()``.

Everything the hub needs of viser beyond its public API — the request path, the client
buffers, the scene's owner id — comes from :mod:`.viser_backend`. With a viser that lacks
one of those, the backend says so once in the log and the hub takes the public path for
every viewer: viser draws every frame (inside ``client.atomic()``), and since viser does
not say which URL a client came by, the hub asks: a hidden node with a fresh token goes to
the new client alone (:data:`~.viser_backend.HELLO`), the proxy that sees it on its own
upstream connection names the client (:meth:`ViewerLink.watch`), and the hub builds that
session's scene.

Measured on the 2-core machine of ``bench/sessions.py``: viser's per-client path cost
about 0.6 ms of GIL time per viewer and frame (message objects, its buffer and window
timer, serialization, the proxy's second hop), which capped the live viewers at about 15;
the link's frame costs ~6 µs to encode and one send.

The camera frames the system's whole reachable workspace at the session's parameters
(:mod:`.framing`) when a viewer connects, again when a length changes enough to need it,
and on :meth:`ViewerHub.frame` (the page's Frame button).

**Playback with a ghost.** While a session plays back two computed motions ("See your
answer move", :mod:`~lagrangelab.simulation.playback`), its views show the true system
along the expected motion — through the same paths as the live one, the state replaced by
the playback's — and a ghost: a second :class:`SystemView` of the same shapes, in one
colour at opacity 0.35, posed along the answer's motion at the same time (one ghost per
view; viser draws it, inside the frame's batch). The page's play/pause and scrubber move
the playback's time; when it ends the ghost goes and the live motion resumes.

A student can grab a body (viser's scene-node drag): the session pauses, the body follows
the pointer through damped least squares on the same kinematics
(:meth:`CompiledScene.solve_drag`), and on release the pose becomes the new initial state
(at rest) and the motion restarts from it.
"""

from __future__ import annotations

import asyncio
import gc
import logging
import math
import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..numeric.model import CompiledModel
from ..simulation.manager import SessionManager
from ..simulation.session import Session
from . import viser_backend
from .compiled import CompiledScene, compile_scene
from .description import describe
from .framing import Framing, rotation_matrix
from .framing import frame as frame_workspace
from .viser_scene import ROOT, VISIBLE_DECIMALS, SystemView
from .wire import PoseEncoder, payload

log = logging.getLogger(__name__)

__all__ = ["LINK_PARAM", "SESSION_PATH", "ViewerHub", "ViewerLink", "client_message_ok"]

SESSION_PATH = "/session/"
"""Upstream path prefix the proxy uses: ``/session/{session_id}``."""
LINK_PARAM = "link"
"""The proxy's upstream URL carries its link: ``/session/{session_id}?link={id}``."""
TRACE_EVERY = 6
"""Send the trace every 6th frame (10 Hz): it is the largest message, and a trace needs
no more."""
RECLAIM_AFTER = 200
"""Departed viewers between two collections of their cyclic garbage (see
:meth:`ViewerHub._reclaim`)."""


def client_message_ok(data: bytes) -> bool:
    """Whether a browser's frame is a message viser can read (the proxy drops the socket
    otherwise: passed on, a junk frame made viser log a full traceback each time). The
    frames a browser sends are small and rare (camera moves, GUI input, drags): reading
    them twice costs nothing that shows.

    >>> client_message_ok(b"junk")
    False
    """
    return viser_backend.readable(data)


class _Batch:
    """One display frame of many clients, released to viser together.

    Drawing a client inside ``client.atomic()`` wakes viser's event loop (a write to its
    self-pipe, from this thread) once per client when the block ends — the largest single
    cost of a frame with many viewers. Here each client's buffer is held in viser's own
    atomic state while its messages are queued (:class:`~.viser_backend.HeldBuffers`);
    :meth:`release` lets them all go and wakes the loop once, flushing every client: each
    tick is one update on every screen.
    """

    def __init__(self) -> None:
        self.held = viser_backend.HeldBuffers()

    def draw(self, draw: Callable[..., bool], cv: _ClientView, *args: Any) -> None:
        """``draw(cv, *args)`` queues the frame; True means it should go out at once."""
        buf = cv.buffer
        if buf is None:  # viser's public path
            with cv.client.atomic():
                urgent = draw(cv, *args)
            if urgent:
                cv.client.flush()
            return
        self.held.hold(buf)
        draw(cv, *args)

    def release(self) -> Callable[[], None] | None:
        """Let the held frames go; returns the call that wakes viser's loop to send them
        (any thread may make it; None if nothing was held)."""
        return self.held.release()


class ViewerLink:
    """The app's end of one proxied viewer connection, where the hub drops pose frames.

    Lives on the app's event loop: :meth:`offer` runs there (the ticker hands frames over
    with one ``call_soon_threadsafe`` per tick for all links). The proxy's frame pump
    waits on :attr:`event` and sends :attr:`pending`; a frame not sent yet is replaced by
    the next (each is a whole pose).
    """

    def __init__(self, loop: asyncio.AbstractEventLoop, session_id: str | None = None):
        self.id = secrets.token_urlsafe(12)
        self.loop = loop
        self.session_id = session_id
        """The session the proxy's URL names (the hub's only clue to it when viser does
        not tell the request path, :func:`~.viser_backend.on_request_path`)."""
        self.marker = f"{ROOT}/ready/{self.id}".encode()
        """Bytes of the marker node's name: the last thing viser sends of the scene."""
        self.ready = False
        self.watching = True
        self.claim: Callable[[int, str], None] | None = None
        """Set by the hub when it must ask who a client is: called with the client id
        and token of the :data:`~.viser_backend.HELLO` node seen on this connection."""
        self.pending: bytes | None = None
        self.event = asyncio.Event()

    def watch(self, frame: bytes) -> None:
        """A frame from viser on its way to the browser, read until the scene is there:
        the :data:`~.viser_backend.HELLO` node names the client (public path only), the
        marker node opens the link."""
        if self.ready or not self.watching:
            return
        body = payload(frame)
        if self.claim is not None:
            found = viser_backend.hello_in(body)
            if found is not None:
                claim, self.claim = self.claim, None
                claim(*found)
        if self.marker in body:
            self.open()

    def offer(self, frame: bytes) -> None:
        self.pending = frame
        if self.ready:
            self.event.set()

    def open(self) -> None:
        """The scene has reached the browser: poses may follow (the newest at once)."""
        self.ready = True
        if self.pending is not None:
            self.event.set()

    def take(self) -> bytes | None:
        self.event.clear()
        frame, self.pending = self.pending, None
        return frame


class _Linked:
    """A batch of poses as plain lists, per session: what the encoder and
    :meth:`SystemView.extra_updates` take (one numpy → list conversion per batch)."""

    def __init__(self, poses):
        self.positions = np.concatenate((poses.frame_position, poses.segment_position))
        self.positions = self.positions.transpose(1, 0, 2).tolist()
        self.wxyzs = np.concatenate((poses.frame_wxyz, poses.segment_wxyz))
        self.wxyzs = self.wxyzs.transpose(1, 0, 2).tolist()
        self.lengths = poses.segment_length.T.tolist()
        ends = np.concatenate((poses.arrow_start, poses.arrow_end), axis=2)
        self.ends = ends.transpose(1, 0, 2).tolist()
        self.visible = poses.arrow_visible.T.tolist()

    def row(self, i: int) -> tuple[list, list]:
        return self.positions[i], self.wxyzs[i]

    def extras(self, i: int) -> tuple[list, list]:
        arrows = [e if vis else None for e, vis in zip(self.ends[i], self.visible[i], strict=True)]
        return self.lengths[i], arrows


def _deliver(items: list[tuple[ViewerLink, bytes]], then: Callable[[], None] | None) -> None:
    for link, frame in items:
        link.offer(frame)
    if then is not None:
        then()


@dataclass
class _ClientView:
    client: Any
    session: Session
    view: SystemView
    frame: int = -1
    geometry_version: int = 0
    count: int = 0
    drag_offset: np.ndarray | None = None
    buffer: Any = None
    link: ViewerLink | None = None
    encoder: PoseEncoder | None = None
    framing: Framing | None = None
    """The camera the hub last set (None before the first)."""
    extra: dict = field(default_factory=dict)
    ghost: SystemView | None = None
    """The translucent copy posed along a student's answer, while the session plays one
    back (:attr:`Session.playback`); built at the first frame of a playback, removed at
    the first after it."""
    ghost_version: int = -1


class ViewerHub:
    """Owns the viser server and the client → session map (see the module doc)."""

    def __init__(self, manager: SessionManager, *, host: str = "127.0.0.1", port: int = 0):
        self.manager = manager
        self.host, self._port = host, port
        self.server: Any = None
        self._lock = threading.Lock()
        self._session_of_client: dict[int, str] = {}
        self._link_of_client: dict[int, str] = {}
        self._links: dict[str, ViewerLink] = {}
        self._departed = 0
        self._views: dict[str, list[_ClientView]] = {}
        self._scenes: dict[int, CompiledScene] = {}
        self._ask = False
        self._unplaced: dict[int, tuple[Any, str, Any]] = {}
        """Clients asked who they are (public path): client id → (client, token, node)."""

    # --- lifecycle --------------------------------------------------------------------------
    @property
    def port(self) -> int:
        if self.server is None:
            raise RuntimeError("the viewer server is not running")
        return int(self.server.get_port())

    @property
    def running(self) -> bool:
        return self.server is not None

    def start(self) -> None:
        if self.server is not None:
            return
        # The page around the view has the only controls (play, reset, speed, frame) and
        # says whether the view is connected: viser's own panel would be a second set,
        # over the scene (start_server leaves it empty and minimized).
        server = viser_backend.start_server(self.host, self._port)
        self.server = server
        # The path of the upstream request names the session and the link. viser does not
        # hand it to on_client_connect; the backend reads it when the socket opens, or,
        # where it cannot, the hub asks each new client through its scene (_on_connect).
        self._ask = not viser_backend.on_request_path(server, self._remember_path)
        if self._ask:
            log.info("viewer: viser tells no request path; clients are asked who they are")
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self.manager.add_listener(self._on_frame)
        self.manager.on_removed(self._on_removed)
        log.info("viewer (viser %s) on %s:%d", viser_backend.version(), self.host, self.port)

    def _remember_path(self, client_id: int, path: str) -> None:
        path, _, query = path.partition("?")
        link = dict(kv.partition("=")[::2] for kv in query.split("&")).get(LINK_PARAM)
        if path.startswith(SESSION_PATH):
            with self._lock:
                self._session_of_client[client_id] = path[len(SESSION_PATH) :]
                if link:
                    self._link_of_client[client_id] = link

    def stop(self) -> None:
        server, self.server = self.server, None
        if server is not None:
            server.stop()
        with self._lock:
            views = [v for vs in self._views.values() for v in vs]
            self._views.clear()
            self._session_of_client.clear()
            self._link_of_client.clear()
            self._unplaced.clear()
        for v in views:
            v.session.viewer_left()

    # --- links to the proxy ------------------------------------------------------------------
    def open_link(
        self, loop: asyncio.AbstractEventLoop, session_id: str | None = None
    ) -> ViewerLink:
        """A link for a new proxied connection to ``session_id``'s view (its id goes in
        the upstream URL)."""
        link = ViewerLink(loop, session_id)
        if self._ask:
            link.claim = lambda client_id, token: self._claim_soon(link, client_id, token)
        with self._lock:
            self._links[link.id] = link
        return link

    def close_link(self, link: ViewerLink) -> None:
        with self._lock:
            self._links.pop(link.id, None)

    # --- scenes -----------------------------------------------------------------------------
    def compiled(self, model: CompiledModel) -> CompiledScene:
        """The compiled scene of a model (built once per model)."""
        key = id(model)
        scene = self._scenes.get(key)
        if scene is None:
            scene = compile_scene(describe(model.der))
            self._scenes[key] = scene
        return scene

    def _on_connect(self, client: Any) -> None:
        with self._lock:
            sid = self._session_of_client.pop(client.client_id, None)
            link_id = self._link_of_client.pop(client.client_id, None)
            link = self._links.get(link_id) if link_id else None
        if self._ask:
            # viser's public API does not say which URL this client came by: a hidden
            # node with a fresh token goes to this client alone; the proxy that sees it
            # on its upstream connection names the client (ViewerLink.watch → _claim)
            token = secrets.token_hex(8)
            name = f"{viser_backend.HELLO}{client.client_id}_{token}"
            with self._lock:  # held until it is listed: the proxy may answer at once
                node = client.scene.add_frame(name, show_axes=False, visible=False)
                self._unplaced[client.client_id] = (client, token, node)
            client.flush()
            return
        self._attach(client, sid, link)

    def _claim_soon(self, link: ViewerLink, client_id: int, token: str) -> None:
        """The proxy of ``link`` saw the hello of ``client_id`` (on the app's loop): build
        its view on a worker thread (it is many messages)."""
        link.loop.run_in_executor(None, self._claim, link, client_id, token)

    def _claim(self, link: ViewerLink, client_id: int, token: str) -> None:
        with self._lock:
            entry = self._unplaced.get(client_id)
            if entry is None or entry[1] != token:
                return
            del self._unplaced[client_id]
            known = link.id in self._links
        client, _, node = entry
        try:
            node.remove()
            self._attach(client, link.session_id, link if known else None)
        except Exception:  # a client gone meanwhile; nothing to show it
            log.debug("placing viewer %d failed", client_id, exc_info=True)

    def _attach(self, client: Any, sid: str | None, link: ViewerLink | None) -> None:
        """Build the view of session ``sid`` for ``client`` (reached through ``link``, if
        the proxy's), or say there is none."""
        session = self.manager.find(sid) if sid else None
        if session is None:
            client.gui.add_markdown(
                "**No live session here.** Open the `viewer_url` that `POST /api/sessions` "
                "returns; sessions end after a while without a viewer."
            )
            return
        compiled = self.compiled(session.model)
        with session.lock:
            p = session.scene_params()
            version = session.geometry_version
        view = SystemView(client.scene, compiled, p)
        cv = _ClientView(
            client,
            session,
            view,
            geometry_version=version,
            # viewers out of step: the trace of every sixth frame and the numbers of every
            # thirtieth are not all drawn in the same tick (with 50 viewers in phase, those
            # ticks ran late)
            count=client.client_id,
            buffer=viser_backend.client_buffer(client),
        )
        self._add_drags(cv)
        if compiled.desc.camera is not None:
            self._declared_camera(cv)  # the system declares where its view starts
        else:
            self._frame(cv, p)
        owner = viser_backend.scene_owner(client.scene)
        if link is not None and owner is not None:
            # the end of the scene: once the proxy has passed this on, poses may follow
            client.scene.add_frame(link.marker.decode(), show_axes=False, visible=False)
            trace = view.trace.name if view.trace is not None else None
            cv.link, cv.encoder = link, PoseEncoder(view.pose_paths, owner, trace)
        elif link is not None:
            link.watching = False  # viser sends it all; the proxy needs to read nothing
        with self._lock:
            self._views.setdefault(session.id, []).append(cv)
        session.viewer_joined()  # drawn at the next tick even when paused
        # A viewer's scene and viser's state for it are long-lived objects. The collector's
        # full and middle collections walk every such object, holding the GIL: with 50
        # viewers they took 50–150 ms, a stall of every session (3–9 late frames). Moved
        # out of its sight as the derivations are (gc.freeze, see SessionManager.create);
        # what a departed viewer leaves in reference cycles is collected by _reclaim.
        gc.freeze()
        log.info("viewer %d attached to session %s", client.client_id, session.id)

    def _on_disconnect(self, client: Any) -> None:
        with self._lock:
            self._session_of_client.pop(client.client_id, None)
            self._link_of_client.pop(client.client_id, None)
            self._unplaced.pop(client.client_id, None)
            found = None
            for sid, views in self._views.items():
                for cv in views:
                    if cv.client.client_id == client.client_id:
                        found = (sid, cv)
            if found is not None:
                self._views[found[0]].remove(found[1])
                if not self._views[found[0]]:
                    del self._views[found[0]]
        if found is not None:
            found[1].session.viewer_left()
            self._reclaim(1)

    def _on_removed(self, session: Session) -> None:
        with self._lock:
            views = self._views.pop(session.id, [])
        for cv in views:
            cv.view.remove()  # the page says why (its stream ends) and starts a new one
            if cv.ghost is not None:
                cv.ghost.remove()
        session.viewer_left(all_of_them=True)
        if views:
            self._reclaim(len(views))

    # --- the camera -------------------------------------------------------------------------
    @staticmethod
    def _declared_camera(cv: _ClientView) -> None:
        """Start ``cv``'s camera where the system's YAML ``camera:`` says (its author chose
        the view; the page's Frame button still frames the whole workspace)."""
        desc = cv.view.compiled.desc
        camera, declared = cv.client.camera, desc.camera
        R = rotation_matrix(desc.root_wxyz)
        if declared.fov is not None:
            camera.fov = float(np.radians(declared.fov))
        # position first: assigning it after look_at leaves viser 1.1's camera pointing
        # elsewhere (a blank view)
        camera.position = R @ np.asarray(declared.position, float)
        camera.look_at = R @ np.asarray(declared.look_at, float)

    def _frame(
        self, cv: _ClientView, p: np.ndarray, *, force: bool = True, aspect: float | None = None
    ) -> None:
        """Point ``cv``'s camera at the whole reachable workspace at parameters ``p``
        (:func:`~.framing.frame`, for the client's canvas, or one of ``aspect``); unless
        ``force``, only when the view would change noticeably (a longer link, not a
        heavier one)."""
        if aspect is None:
            try:
                aspect = float(cv.client.camera.aspect)
            except (AssertionError, ZeroDivisionError, AttributeError):  # no report yet
                aspect = 4 / 3
        framing = frame_workspace(cv.view.compiled, p, aspect=aspect)
        if not force and framing.close_to(cv.framing):
            return
        cv.framing = framing
        camera = cv.client.camera
        camera.fov = framing.fov
        # position first: assigning it after look_at leaves viser 1.1's camera pointing
        # elsewhere (a blank view)
        camera.position = framing.position
        camera.look_at = framing.look_at
        if "reframe_on_resize" not in cv.extra:
            cv.extra["reframe_on_resize"] = True
            camera.on_update(lambda cam: self._reframe_if_resized(cv, cam))

    def _reframe_if_resized(self, cv: _ClientView, camera: Any) -> None:
        """A camera report from the browser: re-frame when the canvas's shape changed by
        more than 10 % since the framing (the first report often comes before the iframe
        has its final size — on a phone the live column is laid out late — and a turned
        phone changes it). An orbit or a zoom changes no aspect: the student's view stays."""
        framing = cv.framing
        try:
            aspect = float(camera.aspect)
        except (AssertionError, ZeroDivisionError, AttributeError, TypeError, ValueError):
            return
        if framing is None or not aspect > 0 or abs(aspect - framing.aspect) <= 0.1 * aspect:
            return
        with cv.session.lock:
            p = cv.session.scene_params()
        with cv.client.atomic():
            self._frame(cv, p, aspect=aspect)
        cv.client.flush()

    def frame(self, session_id: str) -> int:
        """Re-frame every view of a session (the page's Frame button); how many."""
        with self._lock:
            views = list(self._views.get(session_id, ()))
        for cv in views:
            with cv.session.lock:
                p = cv.session.scene_params()
            with cv.client.atomic():
                self._frame(cv, p)
            cv.client.flush()
        return len(views)

    def _reclaim(self, departed: int) -> None:
        """Collect the cyclic garbage of departed viewers, which gc.freeze hid (about
        0.23 MB a viewer, measured): when the last viewer has left, so that no one sees
        the collection's stall, or after RECLAIM_AFTER departures."""
        with self._lock:
            self._departed += departed
            due = not self._views or self._departed >= RECLAIM_AFTER
            if due:
                self._departed = 0
        if due:
            gc.unfreeze()
            gc.collect()
            gc.freeze()

    def views_of(self, session_id: str) -> int:
        with self._lock:
            return len(self._views.get(session_id, ()))

    def ghosts_of(self, session_id: str) -> int:
        """How many views of a session show a ghost now (built and visible)."""
        with self._lock:
            views = list(self._views.get(session_id, ()))
        return sum(cv.ghost is not None and cv.ghost.visible for cv in views)

    # --- per-frame drawing ------------------------------------------------------------------
    def _on_frame(self, model: CompiledModel, group: list[Session]) -> None:
        with self._lock:
            todo = [(s, list(self._views.get(s.id, ()))) for s in group]
        todo = [(s, vs) for s, vs in todo if vs]
        if not todo:
            return
        # only sessions whose state changed since their views last drew
        todo = [(s, vs) for s, vs in todo if any(cv.frame != s.frame for cv in vs)]
        if not todo:
            return
        compiled = self.compiled(model)
        states = []
        ghosts: dict[int, np.ndarray | None] = {}  # session's row → the answer's q, or None
        for i, (s, _) in enumerate(todo):
            with s.lock:
                pb = s.playback
                if pb is None:
                    q_, v_, u_ = s.q.copy(), s.v.copy(), s.u.copy()
                else:  # the view shows the playback's true motion, at rest, no input
                    q_, v_, u_ = pb.expected_q(), np.zeros_like(s.v), np.zeros_like(s.u)
                    ghosts[i] = pb.answer_q()
                states.append((q_, v_, u_, s.scene_params(), s.frame, s.geometry_version))
        q = np.array([st[0] for st in states])
        v = np.array([st[1] for st in states])
        u = np.array([st[2] for st in states]).reshape(len(states), -1)
        p = np.array([st[3] for st in states])
        poses = compiled.pose(q, v, u, p).rounded(VISIBLE_DECIMALS)
        linked = _Linked(poses) if any(cv.link for _, vs in todo for cv in vs) else None
        traces = None if poses.trace is None else poses.trace.tolist()
        ghost_poses = self._ghost_poses(compiled, ghosts, v, u, p)
        batch = _Batch()
        frames: list[tuple[ViewerLink, bytes]] = []
        try:
            for i, (s, views) in enumerate(todo):
                frame, version = states[i][4], states[i][5]
                playing_back = i in ghosts  # then the trace keeps the live motion's path
                shown = None if playing_back or traces is None else traces[i]
                s.frame_shown(shown if shown and all(map(math.isfinite, shown)) else None)
                pose = segments = None
                for cv in views:
                    try:
                        if cv.link is None:  # viser draws it all
                            pose = pose or poses.row(i)
                            batch.draw(self._draw, cv, pose, p[i], frame, version, None)
                        else:
                            trace = None
                            if cv.view.trace is not None and self._trace_due(cv):
                                if segments is None:
                                    with s.lock:
                                        segments = s.trace.segments()
                                trace = segments if len(segments) else None
                            frames.append((cv.link, cv.encoder.encode(*linked.row(i), trace)))
                            extras = cv.view.extra_updates(*linked.extras(i))
                            if extras or self._due(cv, version):
                                batch.draw(self._draw, cv, None, p[i], frame, version, extras)
                            else:
                                cv.count += 1
                                cv.frame = frame
                        if playing_back or cv.ghost is not None:
                            ghost = ghost_poses.get(i) if playing_back else None
                            batch.draw(self._draw_ghost, cv, playing_back, ghost, p[i], version)
                    except Exception:
                        log.debug(
                            "drawing for client %s failed", cv.client.client_id, exc_info=True
                        )
        finally:
            self._send(frames, batch.release())

    @staticmethod
    def _ghost_poses(compiled: CompiledScene, ghosts: dict, v, u, p) -> dict[int, Any]:
        """The ghosts' poses, one batched evaluation: session row → :class:`ScenePose`."""
        rows = [i for i, qa in ghosts.items() if qa is not None]
        if not rows:
            return {}
        qa = np.array([ghosts[i] for i in rows])
        batch = compiled.pose(qa, v[rows] * 0, u[rows] * 0, p[rows]).rounded(VISIBLE_DECIMALS)
        return {i: batch.row(k) for k, i in enumerate(rows)}

    @staticmethod
    def _draw_ghost(cv: _ClientView, playing_back: bool, pose, p: np.ndarray, version: int):
        """Queue the ghost of ``cv``: built at a playback's first frame, posed at the
        answer's state (hidden where it has none), removed once the playback ended.
        Always urgent: a playback frame is one the student asked for."""
        if not playing_back:
            if cv.ghost is not None:
                cv.ghost.remove()
                cv.ghost = None
            return True
        compiled = cv.view.compiled
        if cv.ghost is None:
            cv.ghost = SystemView(cv.client.scene, compiled, p, ghost=True)
            cv.ghost_version = version
        elif cv.ghost_version != version:
            cv.ghost.set_geometry(compiled.geometry(p))
            cv.ghost_version = version
        cv.ghost.show(pose is not None)
        if pose is not None:
            cv.ghost.set_pose(pose)
        return True

    @staticmethod
    def _send(frames: list[tuple[ViewerLink, bytes]], wake: Callable[[], None] | None) -> None:
        """Hand the pose frames to their links, and ``wake`` viser's loop for the rest.

        A cross-thread call makes the ticker give up the GIL (a write to the loop's
        self-pipe) and then queue behind the busy loops to get it back, so it makes one
        per tick: the app loop wakes viser's after delivering the frames."""
        by_loop: dict[Any, list[tuple[ViewerLink, bytes]]] = {}
        for link, frame in frames:
            by_loop.setdefault(link.loop, []).append((link, frame))
        for loop, items in by_loop.items():
            viser_backend.call_soon(loop, _deliver, items, wake)
            wake = None
        if wake is not None:
            wake()

    @staticmethod
    def _trace_due(cv: _ClientView) -> bool:
        """The trace goes out every TRACE_EVERY-th frame, and with every frame while
        paused (then the frames are the student's changes)."""
        return (cv.count + 1) % TRACE_EVERY == 0 or cv.frame < 0 or not cv.session.running

    @staticmethod
    def _due(cv: _ClientView, version: int) -> bool:
        """Whether this frame of a linked ``cv`` has anything for viser (see
        :meth:`_draw`)."""
        return version != cv.geometry_version or not cv.session.running or cv.frame < 0

    def _draw(self, cv: _ClientView, pose, p: np.ndarray, frame: int, version: int, extras) -> bool:
        """Queue one frame of ``cv``'s scene in viser; True if it should go out at once.

        ``extras`` is None when viser draws the whole frame (a viewer without a link).
        Otherwise the pose and the trace went by the link, and ``extras`` are the rest of
        :meth:`SystemView.extra_updates`."""
        changed = version != cv.geometry_version
        if changed:
            cv.view.set_geometry(cv.view.compiled.geometry(p))
            cv.geometry_version = version
            if cv.framing is not None:  # a view the hub framed (not a declared camera)
                self._frame(cv, p, force=False)  # a longer l or a2 needs a wider view
        cv.count += 1
        # a paused session draws only when something changed (reset, drag, PATCH): then
        # the trace and the numbers must follow at once
        still = not cv.session.running
        # a playback hides the trace: it is the live motion's path, not the one shown
        live = cv.session.playback is None
        if extras is None:
            cv.view.set_pose(pose)
            if still or cv.count % TRACE_EVERY == 0 or cv.frame < 0:
                cv.view.set_trace(cv.session.trace.segments())
            if not live:
                cv.view.show_trace(False)
        else:
            for update in extras:
                update()
            cv.view.show_trace(live and len(cv.session.trace) > 1)
        cv.frame = frame
        # a student's change (a slider, a drag, while paused) goes out at once; the steady
        # motion rides viser's own 1/60 s send window
        return still or changed

    # --- dragging ----------------------------------------------------------------------------
    def _add_drags(self, cv: _ClientView) -> None:
        compiled = cv.view.compiled
        R = rotation_matrix(compiled.desc.root_wxyz)
        s = cv.session
        for drag in compiled.desc.look.drags:
            handle = cv.view.shape_handles.get(drag.shape)
            if handle is None or not hasattr(handle, "on_drag"):
                continue
            shape = drag.shape

            async def on_drag(event, shape=shape) -> None:
                # viser's drag positions are in its world frame; the kinematics are in the
                # system's coordinates: p_system = Rᵀ p_world
                try:
                    if event.phase == "start":
                        s.begin_drag()
                        centre = R @ compiled.drag_point(shape, s.q, s.scene_params())
                        cv.drag_offset = np.asarray(event.start_position) - centre
                    elif event.phase == "update" and cv.drag_offset is not None:
                        target = R.T @ (np.asarray(event.end_position) - cv.drag_offset)
                        with s.lock:
                            q, p = s.q.copy(), s.scene_params()
                        s.drag_to(compiled.solve_drag(shape, target, q, p))
                    elif event.phase == "end":
                        cv.drag_offset = None
                        s.end_drag()
                except Exception:  # a bad drag must not take the viewer down
                    log.exception("drag on %s failed", shape)

            handle.on_drag(on_drag)
