"""The viser server behind ``/viewer/``: one scene per browser, driven by its session.

viser runs its own websocket server, bound to 127.0.0.1 on an internal port; the web app
proxies ``/viewer/{session_id}`` to ``ws://127.0.0.1:{port}/session/{session_id}``
(:mod:`lagrangelab.viewer`). When a browser connects, the hub reads that path to learn
which session the client belongs to, builds the session's :class:`SystemView` in the
client's own ``client.scene`` (nothing is shared between clients), and from then on draws
every frame the session ticker hands it — all sessions of one system posed in one batched
evaluation, each client's updates inside ``client.atomic()`` and flushed at once.

A student can grab a body (viser's scene-node drag): the session pauses, the body follows
the pointer through damped least squares on the same kinematics
(:meth:`CompiledScene.solve_drag`), and on release the pose becomes the new initial state
(at rest) and the motion restarts from it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..numeric.model import CompiledModel
from ..simulation.manager import SessionManager
from ..simulation.session import Session
from .description import CompiledScene, compile_scene, describe
from .viser_scene import VISIBLE_DECIMALS, SystemView

log = logging.getLogger(__name__)

__all__ = ["SESSION_PATH", "ViewerHub"]

SESSION_PATH = "/session/"
"""Upstream path prefix the proxy uses: ``/session/{session_id}``."""
TRACE_EVERY = 6
"""Send the trace every 6th frame (10 Hz): it is the largest message, and a trace needs
no more."""
STATUS_EVERY = 30
"""Refresh the numbers twice a second (a markdown update costs as much as many frames)."""


def _rotation(wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = wxyz
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _message_buffer(client: Any) -> Any:
    """viser's outgoing message buffer of one client, or None if viser's internals are not
    those of 1.1 (then every client is drawn with the public ``client.atomic()``)."""
    try:
        buf = client._websock_connection.get_message_buffer()
        for name in ("atomic_start", "buffer_lock", "event_loop", "message_event"):
            getattr(buf, name)
        if not isinstance(buf.atomic_counter, int):
            return None
        return buf
    except AttributeError:
        return None


class _Batch:
    """One display frame of many clients, released to viser together.

    Drawing a client inside ``client.atomic()`` wakes viser's event loop (a write to its
    self-pipe, from this thread) once per client when the block ends — the largest single
    cost of a frame with many viewers. Here each client's buffer is held in viser's own
    atomic state while its messages are queued; :meth:`release` lets them all go and
    wakes the loop once, flushing every client: each tick is one update on every screen.
    """

    def __init__(self) -> None:
        self.held: list[Any] = []

    def draw(self, draw: Callable[..., bool], cv: _ClientView, *args: Any) -> None:
        """``draw(cv, *args)`` queues the frame; True means it should go out at once."""
        buf = cv.buffer
        if buf is None:  # viser's public path
            with cv.client.atomic():
                urgent = draw(cv, *args)
            if urgent:
                cv.client.flush()
            return
        buf.atomic_start()
        self.held.append(buf)
        draw(cv, *args)

    def release(self) -> None:
        if not self.held:
            return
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

        try:
            held[0].event_loop.call_soon_threadsafe(wake)
        except RuntimeError:  # viser's loop has stopped: nobody left to send to
            pass


@dataclass
class _ClientView:
    client: Any
    session: Session
    view: SystemView
    status: Any = None
    frame: int = -1
    geometry_version: int = 0
    count: int = 0
    drag_offset: np.ndarray | None = None
    buffer: Any = None
    extra: dict = field(default_factory=dict)


class ViewerHub:
    """Owns the viser server and the client → session map (see the module doc)."""

    def __init__(self, manager: SessionManager, *, host: str = "127.0.0.1", port: int = 0):
        self.manager = manager
        self.host, self._port = host, port
        self.server: Any = None
        self._lock = threading.Lock()
        self._session_of_client: dict[int, str] = {}
        self._views: dict[str, list[_ClientView]] = {}
        self._scenes: dict[int, CompiledScene] = {}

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
        import viser

        if self.server is not None:
            return
        server = viser.ViserServer(host=self.host, port=self._port, verbose=False)
        self.server = server
        server.gui.configure_theme(control_width="small", show_share_button=False)
        server.gui.main_panel.dock_right()  # beside the scene, not over it
        # The path of the upstream request names the session. viser does not hand it to
        # on_client_connect, so read it from the websocket connection when it opens (its
        # infra callback runs before the client's first message, hence before
        # on_client_connect).
        ws = server._websock_server

        def remember_path(conn: Any) -> None:
            try:
                path = ws._live_connections[conn.client_id].request.path
            except (AttributeError, KeyError):
                log.error("cannot read the viewer's request path (viser changed?)")
                return
            path = path.partition("?")[0]
            if path.startswith(SESSION_PATH):
                with self._lock:
                    self._session_of_client[conn.client_id] = path[len(SESSION_PATH) :]

        ws.on_client_connect(remember_path)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)
        self.manager.add_listener(self._on_frame)
        self.manager.on_removed(self._on_removed)
        log.info("viewer (viser) on %s:%d", self.host, self.port)

    def stop(self) -> None:
        server, self.server = self.server, None
        if server is not None:
            server.stop()
        with self._lock:
            views = [v for vs in self._views.values() for v in vs]
            self._views.clear()
            self._session_of_client.clear()
        for v in views:
            with v.session.lock:
                v.session.viewers = max(0, v.session.viewers - 1)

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
        session = self.manager.find(sid) if sid else None
        if session is None:
            client.gui.add_markdown(
                "**No live session here.** Open the `viewer_url` that `POST /api/sessions` "
                "returns; sessions end after a while without a viewer."
            )
            return
        compiled = self.compiled(session.model)
        with session.lock:
            p = session.p.copy()
            version = session.geometry_version
        view = SystemView(client.scene, compiled, p)
        cv = _ClientView(
            client, session, view, geometry_version=version, buffer=_message_buffer(client)
        )
        cv.status = client.gui.add_markdown(self._status_text(session))
        self._add_controls(cv)
        self._add_drags(cv)
        desc = compiled.desc
        R = _rotation(desc.root_wxyz)
        look = R @ np.asarray(desc.center, float)
        d = max(desc.reach, 0.8)
        offset = (0.0, -1.05 * d, 0.12 * d) if desc.planar else (0.6 * d, -0.75 * d, 0.45 * d)
        # position first: assigning it after look_at leaves viser 1.1's camera pointing
        # elsewhere (a blank view)
        client.camera.position = look + np.asarray(offset)
        client.camera.look_at = look
        with self._lock:
            self._views.setdefault(session.id, []).append(cv)
        with session.lock:
            session.viewers += 1
            session.touch()
            session.frame += 1  # draw it at the next tick even when paused
        log.info("viewer %d attached to session %s", client.client_id, session.id)

    def _on_disconnect(self, client: Any) -> None:
        with self._lock:
            self._session_of_client.pop(client.client_id, None)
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
            s = found[1].session
            with s.lock:
                s.viewers = max(0, s.viewers - 1)
                s.touch()

    def _on_removed(self, session: Session) -> None:
        with self._lock:
            views = self._views.pop(session.id, [])
        for cv in views:
            cv.view.remove()
            try:
                cv.status.content = "**This session has ended.** Start a new one to continue."
            except Exception:
                log.debug("status of a gone client", exc_info=True)
        with session.lock:
            session.viewers = 0

    def views_of(self, session_id: str) -> int:
        with self._lock:
            return len(self._views.get(session_id, ()))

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
        for s, _ in todo:
            with s.lock:
                states.append(
                    (s.q.copy(), s.v.copy(), s.u.copy(), s.p.copy(), s.frame, s.geometry_version)
                )
        q = np.array([st[0] for st in states])
        v = np.array([st[1] for st in states])
        u = np.array([st[2] for st in states]).reshape(len(states), -1)
        p = np.array([st[3] for st in states])
        poses = compiled.pose(q, v, u, p).rounded(VISIBLE_DECIMALS)
        batch = _Batch()
        try:
            for i, (s, views) in enumerate(todo):
                pose = poses.row(i)
                if pose.trace is not None and np.all(np.isfinite(pose.trace)):
                    s.trace.append(pose.trace.copy())
                frame, version = states[i][4], states[i][5]
                for cv in views:
                    try:
                        batch.draw(self._draw, cv, pose, p[i], frame, version)
                    except Exception:
                        log.debug(
                            "drawing for client %s failed", cv.client.client_id, exc_info=True
                        )
                with s.lock:
                    s.scene_updates += 1
        finally:
            batch.release()

    def _draw(self, cv: _ClientView, pose, p: np.ndarray, frame: int, version: int) -> bool:
        """Queue one frame of ``cv``'s scene; True if it should go out at once."""
        changed = version != cv.geometry_version
        if changed:
            cv.view.set_geometry(cv.view.compiled.geometry(p))
            cv.geometry_version = version
        cv.view.set_pose(pose)
        cv.count += 1
        # a paused session draws only when something changed (reset, drag, PATCH): then
        # the trace and the numbers must follow at once
        still = not cv.session.running
        if still or cv.count % TRACE_EVERY == 0 or cv.frame < 0:
            cv.view.set_trace(np.array(cv.session.trace))
        if still or cv.count % STATUS_EVERY == 0:
            cv.status.content = self._status_text(cv.session)
        cv.frame = frame
        # a student's change (a slider, a drag, while paused) goes out at once; the steady
        # motion rides viser's own 1/60 s send window
        return still or changed

    @staticmethod
    def _status_text(s: Session) -> str:
        T, V = s.kinetic_energy, s.potential_energy
        state = "running" if s.running else "paused"
        text = (
            f"**{s.spec.title}** — t = {s.t:6.2f} s, {state}  \n"
            f"T = {T:.3f} J, V = {V:.3f} J, E = {T + V:.3f} J"
        )
        if s.warning:
            text += f"  \n⚠ {s.warning}"
        return text

    # --- controls and dragging ----------------------------------------------------------------
    def _add_controls(self, cv: _ClientView) -> None:
        gui, s = cv.client.gui, cv.session
        play = gui.add_button("Play / pause")
        reset = gui.add_button("Reset")

        @play.on_click
        def _(_event) -> None:
            s.configure(running=not s.running)

        @reset.on_click
        def _(_event) -> None:
            s.configure(reset=True)

    def _add_drags(self, cv: _ClientView) -> None:
        compiled = cv.view.compiled
        R = _rotation(compiled.desc.root_wxyz)
        s = cv.session
        for drag in compiled.desc.drags:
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
                        centre = R @ compiled.drag_point(shape, s.q, s.p)
                        cv.drag_offset = np.asarray(event.start_position) - centre
                    elif event.phase == "update" and cv.drag_offset is not None:
                        target = R.T @ (np.asarray(event.end_position) - cv.drag_offset)
                        with s.lock:
                            q, p = s.q.copy(), s.p.copy()
                        s.drag_to(compiled.solve_drag(shape, target, q, p))
                    elif event.phase == "end":
                        cv.drag_offset = None
                        s.end_drag()
                except Exception:  # a bad drag must not take the viewer down
                    log.exception("drag on %s failed", shape)

            handle.on_drag(on_drag)
