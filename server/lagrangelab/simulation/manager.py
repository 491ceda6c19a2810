"""All live sessions, stepped together by one ticker thread at the display rate.

Each tick (1/60 s by default) the ticker

1. advances every running session by the wall time since the previous tick, physics at
   its own fine step: the sessions of one system whose input u is constant over the frame in one
   call of the compiled batched RK4 (:meth:`Session.plan_batch`), the others one by one
   (:meth:`Session.advance`);
2. evaluates T and V of all sessions of one system in *one* batched call of the compiled
   energies (the generated code takes arrays with a leading batch dimension), and runs
   the energy part of the blow-up check;
3. hands each system's group of sessions to the frame listeners — the 3D viewers
   (:mod:`lagrangelab.scenes.hub`) and the state streams of the API — which draw or send
   the new state.

A tick that ends after its deadline counts as *late* (:attr:`SessionManager.stats`); the
ticker then skips ahead instead of trying to catch up, so a slow moment shows as one
longer frame, not as a burst.

Sessions expire when no viewer and no stream has been attached, and no request has
*changed* them, for ``expiry`` seconds: a 3D view, a state stream or a ``PATCH`` keeps a
session alive, reading it (``GET``) does not — else one client could hold every session
forever by re-reading them. :meth:`SessionManager.stop` ends the thread and drops every
session (no thread, task or memory left behind).

Each session belongs to the client that created it (``owner``: its address and browser
id); one browser id may hold ``per_client`` live sessions, one address ``per_address``
(a class behind one NAT address shares that), and all of them together ``max_sessions``.
Before these quotas one client created the 500 sessions in ~15 s and everyone else got
429.
"""

from __future__ import annotations

import gc
import logging
import secrets
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..numeric.model import CompiledModel
from .session import Session

log = logging.getLogger(__name__)

__all__ = ["FrameListener", "SessionLimit", "SessionManager", "TickStats"]

FrameListener = Callable[[CompiledModel, list[Session]], None]
"""Called on the ticker thread with one system's sessions after each tick."""


def _run_watchers(items: list[tuple[Callable, dict | None]]) -> None:
    """On a watcher's event loop: hand each its snapshot."""
    for fn, snap in items:
        try:
            fn(snap)
        except Exception:
            log.debug("a session watcher failed", exc_info=True)


def _publish(items: list[tuple[Session, dict | None]]) -> None:
    """Send the snapshots to the sessions' watchers: one call into each watcher's event
    loop for all of them (a cross-thread call makes the ticker give up the GIL and queue
    to get it back)."""
    by_loop: dict[Any, list[tuple[Callable, dict | None]]] = {}
    for session, snap in items:
        for loop, fn in tuple(session.watchers):
            by_loop.setdefault(loop, []).append((fn, snap))
    for loop, calls in by_loop.items():
        try:
            loop.call_soon_threadsafe(_run_watchers, calls)
        except RuntimeError:  # e.g. the stream's event loop has closed
            log.debug("a session watcher's loop has stopped", exc_info=True)


class SessionLimit(RuntimeError):
    """Too many live sessions (the API answers 429)."""


@dataclass
class TickStats:
    """Counters of the ticker: frames run, frames late, time spent (s)."""

    frames: int = 0
    late: int = 0
    busy: float = 0.0
    cpu: float = 0.0
    """CPU time of the ticker's thread in its frames (s); ``busy`` − ``cpu`` is the time
    it waited for the GIL or a core."""
    worst: float = 0.0
    recent: deque = field(default_factory=lambda: deque(maxlen=600))
    """(wall, CPU) seconds of the last 600 frames (10 s at 60 Hz)."""

    @property
    def late_fraction(self) -> float:
        return self.late / self.frames if self.frames else 0.0

    def recent_ms(self) -> dict[str, float]:
        """p50, p99 and max of the recent frames' time (ms), and the CPU time of the
        slowest (a slow frame with little CPU waited: for the GIL, a collector's pause)."""
        ticks = list(self.recent)
        if not ticks:
            return {"p50": 0.0, "p99": 0.0, "max": 0.0, "max_cpu": 0.0}
        wall = sorted(w for w, _ in ticks)
        slowest = max(ticks)
        return {
            "p50": 1e3 * wall[len(wall) // 2],
            "p99": 1e3 * wall[min(len(wall) - 1, int(0.99 * len(wall)))],
            "max": 1e3 * slowest[0],
            "max_cpu": 1e3 * slowest[1],
        }


class SessionManager:
    """Create, find, change and delete sessions; step them at ``rate`` Hz."""

    def __init__(
        self,
        *,
        expiry: float = 60.0,
        rate: float = 60.0,
        max_sessions: int = 500,
        per_client: int | None = None,
        per_address: int | None = None,
        physics_dt: float = 1e-3,
        id_prefix: str | None = None,
    ):
        self.id_prefix = id_prefix
        """``w1``: the session ids are ``w1-…``, so that a router sends each session's
        requests to the worker process that holds it (``lagrangelab serve --workers``)."""
        self.expiry = float(expiry)
        self.period = 1.0 / float(rate)
        self.max_sessions = int(max_sessions)
        self.per_client = per_client
        self.per_address = per_address
        self._owners: dict[str, tuple[str, str]] = {}  # session id → (address, browser id)
        self.physics_dt = float(physics_dt)
        self._sessions: dict[str, Session] = {}
        self._models: set[int] = set()
        self._lock = threading.Lock()
        self._listeners: list[FrameListener] = []
        self._removed_listeners: list[Callable[[Session], None]] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.stats = TickStats()

    # --- lifecycle --------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Start the ticker thread (idempotent)."""
        with self._lock:
            if self.running:
                return
            self._stop.clear()
            self._thread = threading.Thread(
                target=self._run, name="lagrangelab-sessions", daemon=True
            )
            self._thread.start()

    def stop(self) -> None:
        """Stop the ticker and drop every session."""
        self._stop.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout=5.0)
            if thread.is_alive():
                log.warning("the session ticker did not stop within 5 s")
        self._thread = None
        for sid in list(self._sessions):
            self.delete(sid)

    def add_listener(self, fn: FrameListener) -> None:
        self._listeners.append(fn)

    def on_removed(self, fn: Callable[[Session], None]) -> None:
        """Call ``fn(session)`` when a session is deleted or expires."""
        self._removed_listeners.append(fn)

    # --- sessions ---------------------------------------------------------------------------
    def owned(self, owner: tuple[str, str]) -> tuple[int, int]:
        """Live sessions of ``owner``'s browser id and of its address."""
        with self._lock:
            return self._owned(owner)

    def _owned(self, owner: tuple[str, str]) -> tuple[int, int]:
        same_address = [o for o in self._owners.values() if o[0] == owner[0]]
        return sum(o == owner for o in same_address), len(same_address)

    def _check_quota(self, owner: tuple[str, str] | None) -> None:
        """Raise :class:`SessionLimit` if a new session would break a quota (under the
        lock)."""
        if len(self._sessions) >= self.max_sessions:
            raise SessionLimit(
                f"{len(self._sessions)} live sessions: the limit is {self.max_sessions}; "
                "delete some (DELETE /api/sessions/{id}) or wait for idle ones to expire"
            )
        if owner is None:
            return
        mine, address = self._owned(owner)
        if self.per_client is not None and mine >= self.per_client:
            raise SessionLimit(
                f"this browser has {mine} live sessions, the most one may hold; close a tab "
                "with a live view (or DELETE /api/sessions/{id}) and try again"
            )
        if self.per_address is not None and address >= self.per_address:
            raise SessionLimit(
                f"your address has {address} live sessions, the most one may hold; "
                "wait for idle ones to expire and try again"
            )

    def create(
        self, model: CompiledModel, *, owner: tuple[str, str] | None = None, **settings
    ) -> Session:
        """A new session of ``model`` for ``owner`` (settings as for :class:`Session`);
        starts the ticker if it is not running. Raises :class:`SessionLimit` when full or
        when the owner holds its quota (see the module doc)."""
        with self._lock:
            self._check_quota(owner)
            sid = secrets.token_urlsafe(12)
            if self.id_prefix:
                sid = f"{self.id_prefix}-{sid}"
        session = Session(sid, model, physics_dt=self.physics_dt, **settings)
        with self._lock:
            self._check_quota(owner)  # another request may have taken the last place
            self._sessions[sid] = session
            if owner is not None:
                self._owners[sid] = owner
            first = id(model) not in self._models
            self._models.add(id(model))
        if first:
            # The derivation behind a model is tens of thousands of long-lived sympy
            # objects (more once its lazy results are built); a full collection of the
            # garbage collector walks them all, holding the GIL for tens of milliseconds
            # (56 ms measured with three systems loaded) — a late frame for every session.
            # Objects alive now are moved out of its sight (gc.freeze; they are still freed
            # by reference count).
            gc.freeze()
        self.start()
        log.info("session %s created (%s)", sid, model.system_id)
        return session

    def get(self, session_id: str) -> Session:
        """The session with this id; ``KeyError`` if there is none (or it expired)."""
        return self._sessions[session_id]

    def find(self, session_id: str) -> Session | None:
        return self._sessions.get(session_id)

    def __len__(self) -> int:
        return len(self._sessions)

    def sessions(self) -> list[Session]:
        return list(self._sessions.values())

    def delete(self, session_id: str) -> bool:
        """Remove a session; True if it existed."""
        with self._lock:
            session = self._sessions.pop(session_id, None)
            self._owners.pop(session_id, None)
        if session is None:
            return False
        with session.lock:
            session.running = False
        for fn in tuple(self._removed_listeners):
            try:
                fn(session)
            except Exception:
                log.exception("a session-removed listener failed")
        _publish([(session, None)])  # None: the session has ended
        log.info("session %s removed", session_id)
        return True

    def expire(self, now: float | None = None) -> list[str]:
        """Delete sessions idle for more than ``expiry`` seconds; returns their ids."""
        now = time.monotonic() if now is None else now
        gone = []
        for s in self.sessions():
            if s.viewers > 0 or s.streams > 0:
                s.last_active = now
            elif now - s.last_active > self.expiry:
                gone.append(s.id)
        for sid in gone:
            self.delete(sid)
        return gone

    # --- the ticker -------------------------------------------------------------------------
    def tick(self, wall_dt: float) -> None:
        """One display frame for every session (see the module doc)."""
        groups: dict[int, tuple[CompiledModel, list[Session]]] = {}
        for s in self.sessions():
            groups.setdefault(id(s.model), (s.model, []))[1].append(s)
        for model, group in groups.values():
            self._step(model, group, wall_dt, self.physics_dt)
        listeners = tuple(self._listeners)
        changed: list[tuple[Session, dict | None]] = []
        for model, group in groups.values():
            self._energies(model, group)
            for fn in listeners:
                try:
                    fn(model, group)
                except Exception:
                    log.exception("a frame listener failed")
            for s in group:
                if s.watchers and s.frame != s.notified_frame:
                    s.notified_frame = s.frame
                    changed.append((s, s.snapshot()))  # T and V are this frame's already
        if changed:
            _publish(changed)

    @staticmethod
    def _step(model: CompiledModel, group: list[Session], wall_dt: float, h: float) -> None:
        """Advance one system's sessions: those with an input u constant over the frame
        (none, or a constant one; the C code evaluates τ = B(q) u at every stage) in one
        call of the compiled batched RK4, the others one by one."""

        def broken(s: Session) -> None:  # one broken session must not stop the others
            log.exception("session %s failed to step; pausing it", s.id)
            with s.lock:
                s.running, s.warning = False, "paused: internal error while stepping"

        batch: list[tuple[Session, int, np.ndarray]] = []
        for s in group:
            try:
                plan = s.plan_batch(wall_dt, h)
                if plan is None:
                    s.advance(wall_dt)
                elif plan[0] > 0:
                    batch.append((s, *plan))
            except Exception:
                broken(s)
        if not batch:
            return
        try:
            q, v, work, bad = model.c.rk4_batch(
                [s.q for s, _, _ in batch],
                [s.v for s, _, _ in batch],
                [u for _, _, u in batch],
                # a driven system's C code reads the session's time as its last parameter
                [model.params_at(s.p, s.t) if model.timed else s.p for s, _, _ in batch],
                h,
                [steps for _, steps, _ in batch],
            )
        except Exception:
            for s, _, _ in batch:
                s.finish_batch(0, 0.0, s.q, s.v, False)  # nothing moved
                broken(s)
            return
        for i, (s, steps, _) in enumerate(batch):
            try:
                s.finish_batch(steps, float(work[i]), q[i], v[i], bool(bad[i]))
            except Exception:
                broken(s)

    @staticmethod
    def _energies(model: CompiledModel, group: list[Session]) -> None:
        moved = [s for s in group if s.running or s._E0 is None]
        if not moved:
            return
        frames = [s.frame for s in moved]
        q = np.array([s.q for s in moved])
        v = np.array([s.v for s in moved])
        p = np.array([s.p for s in moved])
        t = np.array([s.t for s in moved])
        try:
            with np.errstate(all="ignore"):
                T, V = model.energies(q, v, p, t=t)
            T = np.broadcast_to(T, (len(moved),))
            V = np.broadcast_to(V, (len(moved),))
        except Exception:
            log.debug("batched energies failed; one by one", exc_info=True)
            for s in moved:
                s.update_energies()
            return
        for s, t_, v_, f in zip(moved, T, V, frames, strict=True):
            s.set_energies(float(t_), float(v_), frame=f)

    def _run(self) -> None:
        period = self.period
        last = time.perf_counter()
        deadline = last + period
        next_expiry = time.monotonic() + 1.0
        while not self._stop.is_set():
            now = time.perf_counter()
            if now < deadline:
                self._stop.wait(deadline - now)
                continue
            start, cpu = time.perf_counter(), time.thread_time()
            try:
                self.tick(start - last)
            except Exception:
                log.exception("session tick failed")
            last = start
            end = time.perf_counter()
            busy = end - start
            st = self.stats
            st.frames += 1
            cpu = time.thread_time() - cpu
            st.busy += busy
            st.cpu += cpu
            st.recent.append((busy, cpu))
            st.worst = max(st.worst, busy)
            deadline += period
            if end > deadline:
                st.late += 1
                deadline = end + period  # skip ahead: no burst of catch-up frames
            if time.monotonic() >= next_expiry:
                next_expiry = time.monotonic() + min(1.0, max(self.expiry / 4, 0.05))
                try:
                    self.expire()
                except Exception:
                    log.exception("session expiry failed")
