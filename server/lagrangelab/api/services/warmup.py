"""The server's warm-up: what the lessons need first, and never at a student's expense.

A course server is opened by a class at once, often right after it (re)started. Two
things make the first minute slow, and the warm-up avoids both:

* **Derivations missing from the disk cache** (a new install, or a new version of the
  engine: the cache keys hash its code). Deriving the PUMA 560 takes ~35 s of sympy; in the
  server's process that would hold the interpreter's lock away from every request for as
  long. :func:`prederive` runs the missing ones in a **child process at low priority**
  (``nice`` 10), in the order of the course; the server loads each entry from disk when it
  is there (the cache's per-entry lock makes a request that needs one sooner wait for the
  child's result instead of deriving it a second time).
* **Work in the server's own process** (loading derivations, building lessons: parsing,
  expected answers, typesetting). The warm-up thread does it lesson by lesson in course
  order — each lesson right after its system, so lesson 1 is ready first — and before each
  step waits until no request has been in flight for a moment (:class:`InFlight`), at most
  ``longest`` seconds, so a steady stream of requests delays the warm-up but never stops it.

``python -m lagrangelab.api.services.warmup ID …`` is the child: it derives the systems
named (built-in or the lessons folder's YAML ones) into the disk cache, and the PUMA 560's
table of constants if it is among them.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI

from ...mechanics import SystemSpec, derive
from ...mechanics.cache import cache_path, refusal
from ..deps import course_of, load_available

log = logging.getLogger(__name__)

__all__ = ["CountRequests", "InFlight", "Warmup", "prederive"]


class InFlight:
    """The HTTP requests in flight, and a wait for a quiet moment (for a background
    thread). :class:`CountRequests` keeps the count.

    >>> q = InFlight()
    >>> q.wait(quiet=0.0, longest=1.0)  # nothing in flight: no wait
    True
    >>> q.enter(); q.wait(quiet=0.0, longest=0.01)  # busy: waits ``longest``, then goes on
    False
    """

    def __init__(self) -> None:
        self._busy = 0
        self._since = time.monotonic()  # when the count last went to 0
        self._cond = threading.Condition()

    def enter(self) -> None:
        with self._cond:
            self._busy += 1

    def leave(self) -> None:
        with self._cond:
            self._busy -= 1
            if self._busy == 0:
                self._since = time.monotonic()
                self._cond.notify_all()

    def wait(self, *, quiet: float = 0.05, longest: float = 1.0) -> bool:
        """Block until no request has been in flight for ``quiet`` s, or ``longest`` s
        passed; True if it was quiet."""
        end = time.monotonic() + longest
        with self._cond:
            while True:
                now = time.monotonic()
                if self._busy == 0 and now - self._since >= quiet:
                    return True
                if now >= end:
                    return False
                wait = end - now if self._busy else min(end - now, quiet - (now - self._since))
                self._cond.wait(max(wait, 0.001))


class CountRequests:
    """ASGI middleware: counts the app's HTTP requests in an :class:`InFlight`.

    Long-lived connections are not counted: websockets (the 3D view) and event streams
    (``Accept: text/event-stream``, the development reload), which would otherwise keep
    the server "busy" for as long as a page is open.
    """

    def __init__(self, app: Any, counter: InFlight):
        self.app = app
        self.counter = counter

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or _is_stream(scope):
            await self.app(scope, receive, send)
            return
        self.counter.enter()
        try:
            await self.app(scope, receive, send)
        finally:
            self.counter.leave()


def _is_stream(scope: dict) -> bool:
    for name, value in scope.get("headers", ()):
        if name == b"accept" and b"text/event-stream" in value:
            return True
    return False


def _course_order(app: FastAPI, specs: Sequence[SystemSpec]) -> list[tuple[SystemSpec, str | None]]:
    """``(spec, lesson slug or None)``: each lesson after its system, in course order,
    then the systems no lesson uses (smallest first)."""
    by_id = {s.id: s for s in specs}
    out: list[tuple[SystemSpec, str | None]] = []
    seen: set[str] = set()
    for row in course_of(app).summaries():
        spec = by_id.get(row["system"])
        if spec is None or row["broken"] is not None:
            continue
        out.append((spec, row["slug"]))
        seen.add(spec.id)
    rest = sorted((s for s in specs if s.id not in seen), key=lambda s: (len(s.parameters), s.n))
    out += [(s, None) for s in rest]
    return out


class _Child:
    """The deriving child as the warm-up thread sees it: which systems it has done."""

    def __init__(self, proc: subprocess.Popen | None, ids: Sequence[str]):
        self.proc = proc
        self.pending = set(ids) if proc is not None else set()

    def wait_for(self, system_id: str, stop: threading.Event) -> None:
        """Block until the child has derived ``system_id`` (or ended): the thread then
        loads it from disk instead of deriving it in the server's process."""
        while system_id in self.pending and self.proc is not None and not stop.is_set():
            line = self.proc.stdout.readline() if self.proc.stdout else ""
            if not line:  # the child ended (or failed): whatever is left is derived here
                self.pending.clear()
                return
            self.pending.discard(line.strip())

    def close(self) -> None:
        """Wait for the child (it ends by itself, or by :meth:`stop`)."""
        if self.proc is not None:
            self.proc.wait()

    def stop(self) -> None:
        """End the child now (the server stops): its half-written entry is never used."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()


def prederive(specs: Sequence[SystemSpec], *, cache: bool = True) -> _Child:
    """Start the child that derives the specs missing from the disk cache (in the order
    given); none when none is missing or the cache is off (``cache``: the app's setting)."""
    if not cache or refusal() is not None:
        return _Child(None, ())
    missing = list(dict.fromkeys(s.id for s in specs if not cache_path(s).exists()))
    if not missing:
        return _Child(None, ())
    log.info("deriving %d systems in a background process: %s", len(missing), ", ".join(missing))
    proc = subprocess.Popen(
        [sys.executable, "-m", __name__, *missing],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,  # a line per system done
        text=True,
    )
    return _Child(proc, missing)


class Warmup:
    """The warm-up of one app: :meth:`start` at startup, :meth:`stop` at shutdown.

    A daemon thread: a lesson build cannot be interrupted and must not keep the process
    alive after Ctrl-C. The thread itself works out the plan (reading the course's front
    matter and systems takes a moment), so the server answers at once.
    """

    def __init__(self, app: FastAPI, *, cache: bool, quiet: InFlight | None):
        self.app = app
        self.cache = cache
        self.quiet = quiet
        self._stop = threading.Event()
        self._child = _Child(None, ())
        self._thread = threading.Thread(target=self._run, name="lagrangelab-warm", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._child.stop()

    def _pause(self) -> bool:
        """Wait for a quiet moment; True when the server stops."""
        if self.quiet is not None:
            self.quiet.wait()
        return self._stop.is_set()

    def _run(self) -> None:
        """Lessons in course order, each after its system, the other systems, the
        lessons outside the registry, then the PUMA 560's constants; before each step
        it yields to requests, and it loads what the child derives instead of deriving
        it here."""
        store = self.app.state.derivations
        course = course_of(self.app)
        start = time.perf_counter()
        steps = _course_order(self.app, load_available())
        if self.cache:
            self._child = prederive([spec for spec, _ in steps])
        try:
            for spec, slug in steps:
                self._child.wait_for(spec.id, self._stop)
                if self._pause():
                    return
                try:
                    store.get(spec)
                except Exception:  # one broken system must not stop the others
                    log.exception("warm-up: derivation of %s failed", spec.id)
                    continue
                if slug is not None and not self._pause():
                    _build(course, slug)
            log.info("warm-up: lessons ready in %.1f s", time.perf_counter() - start)
            self.app.state.warmed.set()  # /readyz: ready for a class
            for row in course.summaries():  # lessons of systems outside the registry
                if row["broken"] is None and not self._pause():
                    _build(course, row["slug"])
            if any(spec.id == "puma560" for spec, _ in steps) and not self._pause():
                _puma_constants()
            log.info("warm-up done in %.1f s", time.perf_counter() - start)
        finally:
            self._child.close()


def _build(course: Any, slug: str) -> None:
    try:
        course.lesson(slug)
    except Exception as exc:  # a broken lesson is listed with its error
        log.warning("warm-up: lesson %s is broken: %s", slug, exc)


def _puma_constants() -> None:
    """The PUMA lesson's table of constants (~15 s the first time, then disk-cached)."""
    try:
        from ...mechanics.puma_constants import puma_constants
        from ...systems import load_system

        puma_constants(derive(load_system("puma560")))
        log.info("PUMA 560 constants ready")
    except Exception:
        log.exception("the PUMA 560 constants could not be computed")


def _child(ids: Sequence[str]) -> int:
    os.nice(10)  # the students' requests come first
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # Ctrl-C of the terminal: end, no traceback
    from ...export import derivation_to_dict

    parent = os.getppid()
    for spec in load_available(ids):
        if os.getppid() != parent:  # the server was killed: nobody needs the rest
            return 0
        derivation_to_dict(derive(spec))  # the derivation and its export, both disk-cached
        print(spec.id, flush=True)
    if "puma560" in ids:
        _puma_constants()
    return 0


if __name__ == "__main__":
    sys.exit(_child(sys.argv[1:]))
