"""Dependencies of the routes: the system named in the path, the shared derivation store,
the course, the checker's sandbox and the attempts, who the client is and the gate of the
heavy computations.

``SystemDep`` turns ``{system_id}`` into a :class:`~lagrangelab.mechanics.spec.SystemSpec`
(or a 404 that lists the known ids); ``DerivationsDep`` is the app's
:class:`DerivationStore`, which derives each system once per process — concurrent requests
for the same system wait for that one derivation instead of starting their own.

A client is ``(address, browser id)`` (:func:`client_of`): the address as the trusted
proxy in front reports it (``X-Forwarded-For`` is read only from
``Settings.forwarded_allow_ips``, by the app's proxy-headers middleware; anyone else's
header is ignored) and the id of the browser's cookie (:mod:`.guards`). :func:`heavy_work`
runs a heavy computation (``/simulate``, ``/action``, ``/identify``, the PUMA sweeps)
under the app's :class:`HeavyGate` and the heavy rate limit.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from typing import Annotated, Any

from fastapi import Depends, FastAPI, Request
from starlette.requests import HTTPConnection

from ..content.course import Course
from ..exercises.attempts import AttemptStore
from ..exercises.sandbox import SandboxPool
from ..export import derivation_to_dict
from ..mechanics import SystemSpec, derive
from ..systems import UnknownSystem, load_system, system_ids
from ..systems.yaml_loader import ContentError
from .errors import ContentMistake, NotFound, TooManyRequests, Unavailable
from .guards import browser_id
from .ratelimit import RateLimiter, retry_after

log = logging.getLogger(__name__)

__all__ = [
    "AttemptsDep",
    "CourseDep",
    "DerivationStore",
    "DerivationsDep",
    "HeavyGate",
    "SandboxDep",
    "SystemDep",
    "client_of",
    "course_of",
    "get_attempts",
    "get_course",
    "get_derivations",
    "get_sandbox",
    "get_system",
    "heavy_work",
    "load_available",
]


def get_system(system_id: str) -> SystemSpec:
    """The system ``system_id``; 404 with the list of known ids otherwise."""
    try:
        return load_system(system_id)
    except UnknownSystem as exc:
        raise NotFound(str(exc)) from exc
    except ContentError as exc:  # an instructor's YAML system with a mistake: say where
        raise ContentMistake("the system file", exc) from exc


def load_available(ids: Iterable[str] | None = None) -> list[SystemSpec]:
    """The specs of ``ids`` in order (default: every system of the registry, the Python
    ones in the order of the course, then the YAML systems of the lessons folder),
    skipping with a warning a YAML file with a mistake (``lagrangelab lessons check``
    names its line). A Python module that fails to import or validate still raises.
    """
    specs = []
    for system_id in ids if ids is not None else system_ids():
        try:
            specs.append(load_system(system_id))
        except ContentError as exc:
            log.warning("system %r skipped: %s", system_id, exc)
    return specs


class DerivationStore:
    """Derivation dicts (:func:`lagrangelab.export.derivation_to_dict`) by system, built once.

    ``get(spec)`` blocks: call it from a worker thread (the route uses a threadpool, the
    warm-up its own thread: api/services/warmup.py). One lock per system id makes a second
    caller wait for the derivation the first one started; different systems derive in
    parallel.
    """

    def __init__(self, *, cache: bool = True, derive_fn: Callable[..., Any] | None = None):
        self.cache = cache
        self._derive = derive_fn or derive
        self._guard = threading.Lock()
        self._locks: dict[str, threading.Lock] = {}
        # spec.id → (spec, dict); the spec is kept to check identity: load_system returns
        # the same object every time, and a changed spec must not get an old answer.
        self._done: dict[str, tuple[SystemSpec, dict[str, Any]]] = {}

    def _lock(self, system_id: str) -> threading.Lock:
        with self._guard:
            return self._locks.setdefault(system_id, threading.Lock())

    def peek(self, spec: SystemSpec) -> dict[str, Any] | None:
        """The finished dict of ``spec`` if there is one (never blocks, never derives)."""
        hit = self._done.get(spec.id)
        return hit[1] if hit is not None and hit[0] is spec else None

    def get(self, spec: SystemSpec) -> dict[str, Any]:
        """The derivation dict of ``spec``, deriving it (disk-cached) on first use."""
        done = self.peek(spec)
        if done is not None:
            return done
        with self._lock(spec.id):
            done = self.peek(spec)  # another thread finished while we waited
            if done is not None:
                return done
            start = time.perf_counter()
            der = self._derive(spec, cache=self.cache)
            result = derivation_to_dict(der)
            self._done[spec.id] = (spec, result)
            log.info("derivation of %s ready in %.2f s", spec.id, time.perf_counter() - start)
            return result


def get_derivations(request: Request) -> DerivationStore:
    """The app's store (``app.state.derivations``, made by ``create_app``)."""
    return request.app.state.derivations


SystemDep = Annotated[SystemSpec, Depends(get_system)]
DerivationsDep = Annotated[DerivationStore, Depends(get_derivations)]


# --- the course, the checker's workers and the attempts -------------------------------------------
def course_of(app: FastAPI) -> Course:
    """The app's course (``app.state.course``; made from ``$LAGRANGELAB_LESSONS`` or the
    repository's ``lessons/`` on first use)."""
    course = getattr(app.state, "course", None)
    if course is None:
        course = app.state.course = Course()
    return course


def get_course(request: Request) -> Course:
    return course_of(request.app)


def get_sandbox(request: Request) -> SandboxPool:
    return request.app.state.sandbox


def get_attempts(request: Request) -> AttemptStore:
    return request.app.state.attempts


CourseDep = Annotated[Course, Depends(get_course)]
SandboxDep = Annotated[SandboxPool, Depends(get_sandbox)]
AttemptsDep = Annotated[AttemptStore, Depends(get_attempts)]


# --- clients and the heavy computations ---------------------------------------------------------
def client_of(conn: HTTPConnection) -> tuple[str, str]:
    """``(address, browser id)`` of a request or websocket (see the module doc); the id is
    ``""`` for a client that sends no cookie (a script: it shares its address's limits)."""
    address = conn.client.host if conn.client is not None else "unknown"
    return address, browser_id(conn.scope)


class HeavyGate:
    """At most ``workers`` heavy computations at once, and ``queue`` more waiting (each at
    most ``wait`` seconds); past that, 503 "busy, retry" at once.

    The routes are synchronous and run in the server's threadpool (40 threads): without a
    gate, ~40 PUMA simulations of 38 s of CPU each held every thread and the lesson pages
    stalled. With it, the heavy ones use ``workers`` threads and the rest answer.

    >>> gate = HeavyGate(1, 0)
    >>> with gate.slot():
    ...     try:
    ...         with gate.slot():
    ...             pass
    ...     except Unavailable as exc:
    ...         print(exc.status_code)
    503
    """

    def __init__(self, workers: int, queue: int, *, wait: float = 10.0):
        if workers < 1 or queue < 0:
            raise ValueError(f"a heavy gate needs workers ≥ 1 and queue ≥ 0, not {workers}/{queue}")
        self.workers, self.queue, self.wait = workers, queue, float(wait)
        self._running = threading.BoundedSemaphore(workers)
        self._lock = threading.Lock()
        self._waiting = 0

    def _busy(self) -> Unavailable:
        return Unavailable(
            f"The server is busy with {self.workers} heavy computations; "
            "try again in a few seconds.",
            retry_after=5,
        )

    @contextmanager
    def slot(self) -> Iterator[None]:
        """Hold one of the ``workers`` places while the block runs (blocks the thread)."""
        if not self._running.acquire(blocking=False):
            with self._lock:
                if self._waiting >= self.queue:
                    raise self._busy()
                self._waiting += 1
            try:
                got = self._running.acquire(timeout=self.wait)
            finally:
                with self._lock:
                    self._waiting -= 1
            if not got:
                raise self._busy()
        try:
            yield
        finally:
            self._running.release()


@contextmanager
def heavy_work(request: Request) -> Iterator[None]:
    """Rate-limit a heavy request by its client (429 with ``Retry-After``), then run the
    block under the app's :class:`HeavyGate` (503 when it is full)."""
    limiter: RateLimiter = request.app.state.heavy_limiter
    address, bid = client_of(request)
    wait = limiter.hit(address, bid, "heavy")
    if wait is not None:
        raise TooManyRequests(
            f"Too many heavy computations (simulate, action, identify): at most "
            f"{limiter.limit} every {limiter.window:g} s. Try again in {retry_after(wait)} s.",
            retry_after(wait),
        )
    gate: HeavyGate = request.app.state.heavy_gate
    with gate.slot():
        yield


def heavy_slot(request: Request) -> Iterator[None]:
    """The dependency form of :func:`heavy_work`: ``dependencies=[Depends(heavy_slot)]``
    on a heavy route holds a place of the gate while the route runs."""
    with heavy_work(request):
        yield


HeavyDep = Depends(heavy_slot)
"""Put in a heavy route's ``dependencies``."""
