"""Answer checks in a pool of worker processes with CPU, memory and wall-time limits.

The parser bounds what it accepts, but checking still does real algebra on what a student
typed: an equation answer is expanded and cancelled against the expected one, and
``(m + g + l + q)^100 = 0`` keeps sympy busy for minutes. So every check runs in a worker
process of a :class:`SandboxPool`:

* a worker limits its own address space (``RLIMIT_AS``, 512 MB by default: sympy raises
  ``MemoryError``) and the CPU time of each job (``RLIMIT_CPU``: the kernel ends it with
  SIGXCPU);
* the pool waits at most ``timeout`` seconds of wall time for a reply (3 s by default), then
  kills the worker (SIGKILL) and starts a replacement;
* the caller always gets a reply — the grading reply, or an ``invalid`` one saying what
  happened (``diagnosis``: ``timeout``, ``memory``, ``crash``, ``error``, ``busy``,
  ``closed``) — never an exception.

Workers are forked from multiprocessing's *forkserver*, a clean single-threaded process
started once, which has already imported sympy and the checker: a replacement is ready in
~10 ms instead of the ~0.8 s a spawned interpreter needs to import sympy, and the server
itself (which runs threads) is never forked. The event loop never waits: each job is one
exchange with one worker, done in one of the pool's own threads (one per worker).

**Fair queueing.** A job names its ``client`` (the API passes the address and browser id).
A client has at most one job queued or running (a second is refused at once with
``diagnosis: concurrent``, which the API answers with 429), and the pool remembers the
worker time each client used recently (seconds, decaying with a half-life of
:data:`USAGE_HALF_LIFE`). When a worker comes free it goes to the waiting job whose client
used the *least* recent worker time — not to the oldest — and a client that has used more
than its share (:data:`SHARE_SECONDS`) may not take the last ``reserve`` free workers,
which stay for clients that have not used theirs. One client sending slow answers (each a
3 s timeout) thus holds at most one worker, and another student's check still starts at
once on a reserved one (``bench/abuse.py checks`` measures it: another client's p95 went
from 13 s, with ``busy`` replies, to under 0.6 s).

>>> import asyncio
>>> import sympy as sp
>>> from lagrangelab.exercises.grading import GradeJob
>>> m, v = sp.symbols("m v")
>>> job = GradeJob("m v^2/2", m * v**2 / 2, {"m": (0.5, 2.0), "v": (-3.0, 3.0)})
>>> pool = SandboxPool(1)
>>> asyncio.run(pool.run(job))["status"]
'correct'
>>> pool.close()
>>> pool.pids()
[]
"""

from __future__ import annotations

import asyncio
import logging
import math
import multiprocessing
import os
import resource
import signal
import threading
import time
import traceback
from collections import Counter, OrderedDict
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from . import grading
from .grading import AuthoringJob, GradeJob

log = logging.getLogger(__name__)

__all__ = ["FAILURES", "MEMORY_MB", "SHARE_SECONDS", "TIMEOUT", "Outcome", "SandboxPool"]

TIMEOUT = 3.0
"""Seconds of wall time a check may take (``Settings.check_timeout``)."""
MEMORY_MB = 512
"""Address space of a worker, in MB (``RLIMIT_AS``)."""
START_TIMEOUT = 30.0
"""Seconds a new worker may take to say it is ready (the first one starts the forkserver,
which imports sympy: ~0.5 s on an idle machine, more on a loaded one)."""
MAX_JOBS = 500
"""Checks a worker runs before it is replaced (sympy's caches only grow)."""

USAGE_HALF_LIFE = 60.0
"""Seconds in which a client's remembered worker time halves."""
SHARE_SECONDS = 2.0
"""Recent worker time above which a client has used its share: it then waits for a worker
beyond the reserved ones (one timeout of the default 3 s limit is over it; a few quick
checks are not)."""
MAX_CLIENTS = 20_000
"""Clients whose worker time is remembered; the least recently charged go first."""

_PRELOAD = [
    "lagrangelab.exercises.grading",
    "lagrangelab.exercises.sandbox",
    "lagrangelab.simulation.answer_motion",  # numpy and the engine, for POST …/motion
]

FAILURES = {
    "timeout": "Checking your answer took too long, so it was stopped. Try to write it in a "
    "simpler form (for example, without large powers of sums).",
    "memory": "Checking your answer needed too much memory, so it was stopped. Try to write "
    "it in a simpler form.",
    "crash": "The checker stopped unexpectedly on this answer. Please try again, or write it "
    "in a simpler form.",
    "error": "Your answer could not be checked because of a problem in the checker. Please "
    "tell your instructor.",
    "busy": "The checker is busy right now. Please try again in a few seconds.",
    "concurrent": "Your previous answer is still being checked. Wait for its result, then "
    "try again.",
    "closed": "The server is restarting. Please try again in a moment.",
}
"""What a student reads when a check ends without a grading reply, by diagnosis."""


@dataclass(frozen=True)
class Outcome:
    """How one job ended: ``kind`` is ``ok`` (``value`` is the reply) or one of
    :data:`FAILURES`; ``seconds`` is the wall time of the exchange with the worker;
    ``limit`` says which limit ended a ``timeout``: ``"wall"`` or ``"cpu"``."""

    kind: str
    value: Any = None
    seconds: float = 0.0
    limit: str = ""


# --- the worker process ----------------------------------------------------------------------
def _limit(which: int, value: int) -> None:
    """Lower the soft limit ``which`` to ``value`` (never above the hard limit)."""
    soft, hard = resource.getrlimit(which)
    if hard != resource.RLIM_INFINITY:
        value = min(value, hard)
    resource.setrlimit(which, (value, hard))


def _worker_main(conn: Connection, memory_bytes: int, cpu_seconds: float) -> None:
    """Serve jobs ``(fn, arg)`` from ``conn`` until it closes or sends ``None``.

    The hard limits stay as they are, so the soft CPU limit can be raised again for each
    job: ``RLIMIT_CPU`` counts the process's whole life, a job may use ``cpu_seconds`` more.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is for the server to handle
    _limit(resource.RLIMIT_CORE, 0)  # SIGXCPU would dump core
    if memory_bytes:
        _limit(resource.RLIMIT_AS, memory_bytes)
    conn.send(("ready", os.getpid()))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        fn, arg = msg
        usage = resource.getrusage(resource.RUSAGE_SELF)
        _limit(resource.RLIMIT_CPU, math.ceil(usage.ru_utime + usage.ru_stime + cpu_seconds))
        try:
            reply = ("ok", fn(arg))
        except MemoryError:
            reply = ("memory", None)
        except Exception as exc:  # a bug in the checker: report it, keep serving
            reply = ("error", "".join(traceback.format_exception(exc))[-4000:])
        try:
            conn.send(reply)
        except MemoryError:
            conn.send(("memory", None))
            return
        except (OSError, ValueError):
            return
        if reply[0] == "memory":
            return  # a process that ran out of memory is not trusted with the next job


# --- the parent's side -----------------------------------------------------------------------
class _Slot:
    """One place in the pool: a worker process (started on demand) and its pipe.

    Only the thread that took the slot from the idle queue touches it, except
    :meth:`signal_kill` (closing the pool), which only sends SIGKILL.
    """

    def __init__(self, ctx, memory_bytes: int, cpu_seconds: float):
        self._ctx = ctx
        self._memory = memory_bytes
        self._cpu = cpu_seconds
        self.process = None
        self.conn: Connection | None = None
        self.ready = False
        self.jobs = 0

    @property
    def pid(self) -> int | None:
        # Not p.exitcode: polling a forkserver child reads its exit status from a pipe,
        # which must happen in one thread only (the one that holds the slot).
        p = self.process
        return p.pid if p is not None else None

    def ensure(self) -> None:
        if self.process is not None:
            return
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(
            target=_worker_main,
            args=(child, self._memory, self._cpu),
            name="lagrangelab-check",
            daemon=True,  # never outlives the server, even if close() is not called
        )
        try:
            process.start()
        finally:
            child.close()
        self.process, self.conn, self.ready, self.jobs = process, parent, False, 0

    def wait_ready(self, timeout: float) -> bool:
        if self.ready:
            return True
        assert self.conn is not None
        if not self.conn.poll(timeout):
            return False
        msg = self.conn.recv()  # EOFError if the worker died while starting
        self.ready = msg[0] == "ready"
        return self.ready

    def signal_kill(self) -> None:
        p = self.process
        if p is not None:
            try:
                p.kill()  # no p.exitcode here: see pid
            except (OSError, AttributeError, ValueError):
                pass

    def discard(self, *, graceful: bool = False) -> int | None:
        """Stop the worker (ask it to exit if ``graceful``, else SIGKILL) and reap it."""
        p, conn = self.process, self.conn
        self.process, self.conn, self.ready = None, None, False
        if p is None:
            return None
        if graceful and conn is not None and p.exitcode is None:
            try:
                conn.send(None)
                p.join(1.0)
            except (OSError, ValueError):
                pass
        if p.exitcode is None:
            p.kill()
        p.join(5.0)
        if conn is not None:
            conn.close()
        return p.exitcode


class _Waiter:
    """A job waiting for a worker: its client, its place in line, and the future the
    slot is handed over in (resolved under the pool's lock; ``None``: the pool closed)."""

    __slots__ = ("client", "future", "seq")

    def __init__(self, client: str, seq: int):
        self.client, self.seq = client, seq
        self.future: Future[_Slot | None] = Future()


class SandboxPool:
    """``size`` worker processes that run answer checks under limits (see the module doc).

    ``await pool.run(job, client=…)`` grades a :class:`~.grading.GradeJob` or
    :class:`~.grading.AuthoringJob`; ``await pool.interpret(job, client=…)`` only parses
    the answer. Workers start on first use or with :meth:`start`; :meth:`close` stops them
    all (the pool can be used again afterwards, it starts new ones).

    ``cpu_seconds`` (default: the wall limit + 1 s, a backstop — the wall limit fires first)
    bounds the CPU time of one job; ``queue_timeout`` how long a job may wait for a free
    worker before the reply is ``busy``; ``reserve`` (default: half the workers, none of
    one) how many free workers a client over its ``share`` of worker time may not take.
    """

    def __init__(
        self,
        size: int = 2,
        *,
        timeout: float = TIMEOUT,
        memory_mb: int | None = MEMORY_MB,
        cpu_seconds: float | None = None,
        queue_timeout: float | None = None,
        max_jobs: int = MAX_JOBS,
        reserve: int | None = None,
        share: float = SHARE_SECONDS,
        half_life: float = USAGE_HALF_LIFE,
        start_method: str = "forkserver",
        clock: Callable[[], float] = time.monotonic,
    ):
        if size < 1:
            raise ValueError(f"a sandbox pool needs at least one worker, not {size}")
        if not timeout > 0:
            raise ValueError(f"the check timeout must be > 0 seconds, not {timeout}")
        self.size = size
        self.timeout = float(timeout)
        self.memory_bytes = int(memory_mb * 2**20) if memory_mb else 0
        self.cpu_seconds = float(cpu_seconds) if cpu_seconds else math.ceil(timeout) + 1.0
        self.queue_timeout = float(queue_timeout) if queue_timeout else max(10.0, 4 * timeout)
        self.max_jobs = max_jobs
        self.reserve = size // 2 if reserve is None else max(0, min(int(reserve), size - 1))
        self.share = float(share)
        self._decay = math.log(2) / float(half_life)
        self._clock = clock
        self._ctx = multiprocessing.get_context(start_method)
        if start_method == "forkserver":
            # Process-wide: the one forkserver of this interpreter imports these once.
            self._ctx.set_forkserver_preload(_PRELOAD)
        self._lock = threading.Lock()
        self._executor: ThreadPoolExecutor | None = None
        self._slots: list[_Slot] = []
        self._free: list[_Slot] = []
        self._waiting: list[_Waiter] = []
        self._seq = 0
        self._busy_clients: set[str] = set()
        self._usage: OrderedDict[str, tuple[float, float]] = OrderedDict()
        self._closing = False
        self._generation = 0
        self.counts: Counter[str] = Counter()
        """Outcomes so far by kind (``ok``, ``timeout`` …) and ``replaced`` workers."""

    # --- life cycle --------------------------------------------------------------------------
    def _open(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._executor is None:
                self._slots = [
                    _Slot(self._ctx, self.memory_bytes, self.cpu_seconds) for _ in range(self.size)
                ]
                self._free = list(self._slots)
                self._generation += 1
                # as many threads as slots: a job has its slot before it is submitted
                self._executor = ThreadPoolExecutor(self.size, thread_name_prefix="sandbox")
            return self._executor

    def start(self, *, wait: bool = True) -> None:
        """Start every worker now instead of on first use (``wait=False``: in the
        background; the first start launches the forkserver, ~0.5 s)."""
        if not wait:
            threading.Thread(target=self.start, name="sandbox-start", daemon=True).start()
            return
        self._open()
        with self._lock:
            generation, n = self._generation, len(self._slots)
        for _ in range(n):
            with self._lock:  # a free slot taken out of the list is ours for a moment
                if self._closing or self._generation != generation:
                    return
                cold = [s for s in self._free if s.process is None]
                if not cold:
                    return
                slot = cold[0]
                self._free.remove(slot)
            try:
                with self._lock:  # close() must not reap the slots while we fill them
                    if not self._closing and self._generation == generation:
                        slot.ensure()
            except OSError:
                log.exception("sandbox: could not start a check worker")
            finally:
                self._give_back(slot, generation)

    def close(self) -> None:
        """Stop every worker and reap it (blocking; jobs in flight answer ``closed``)."""
        with self._lock:
            executor, slots = self._executor, list(self._slots)
            if executor is None:
                return
            self._closing = True
            waiting, self._waiting = self._waiting, []
            for w in waiting:
                w.future.set_result(None)
        for slot in slots:
            slot.signal_kill()  # an exchange in flight sees its worker's pipe close
        executor.shutdown(wait=True)
        for slot in slots:
            slot.discard(graceful=False)
        with self._lock:
            self._executor, self._slots, self._free, self._closing = None, [], [], False

    async def aclose(self) -> None:
        """:meth:`close` without blocking the event loop."""
        await asyncio.to_thread(self.close)

    @property
    def queued(self) -> int:
        """Jobs waiting for a free worker now (the queue's depth)."""
        with self._lock:
            return len(self._waiting)

    def pids(self) -> list[int]:
        """Process ids of the running workers."""
        with self._lock:
            return [pid for s in self._slots if (pid := s.pid) is not None]

    # --- fair queueing -----------------------------------------------------------------------
    def usage(self, client: str) -> float:
        """The client's recent worker time (seconds, decayed; see the module doc)."""
        with self._lock:
            return self._usage_now(client, self._clock())

    def _usage_now(self, client: str, now: float) -> float:
        used, at = self._usage.get(client, (0.0, now))
        return used * math.exp(-self._decay * max(0.0, now - at))

    def _charge(self, client: str, seconds: float) -> None:
        """Add ``seconds`` of worker time to ``client`` (under the lock)."""
        now = self._clock()
        self._usage[client] = (self._usage_now(client, now) + seconds, now)
        self._usage.move_to_end(client)
        while len(self._usage) > MAX_CLIENTS:
            self._usage.popitem(last=False)

    def _dispatch(self) -> None:
        """Hand free slots to waiting jobs, least recent worker time first (under the
        lock). A client over its share may not take one of the last ``reserve``."""
        if self._closing:
            return
        now = self._clock()
        while self._free and self._waiting:
            ranked = sorted(self._waiting, key=lambda w: (self._usage_now(w.client, now), w.seq))
            pick = None
            for w in ranked:
                over = w.client and self._usage_now(w.client, now) > self.share
                if not over or len(self._free) > self.reserve:
                    pick = w
                    break
            if pick is None:
                return  # only clients over their share wait, and only reserved slots are free
            self._waiting.remove(pick)
            pick.future.set_result(self._free.pop())

    def _give_back(self, slot: _Slot, generation: int) -> None:
        with self._lock:
            if self._generation == generation and not self._closing:
                self._free.append(slot)
                self._dispatch()

    def _enqueue(self, client: str) -> _Waiter | None:
        """A place in line for ``client``; None if it already has a job queued or running."""
        with self._lock:
            if client:
                if client in self._busy_clients:
                    return None
                self._busy_clients.add(client)
            self._seq += 1
            waiter = _Waiter(client, self._seq)
            self._waiting.append(waiter)
            self._dispatch()
            return waiter

    def _withdraw(self, waiter: _Waiter) -> _Slot | None:
        """Leave the line: None, or the slot that was handed over meanwhile."""
        with self._lock:
            if waiter in self._waiting:
                self._waiting.remove(waiter)
                return None
        return waiter.future.result()

    def _done(self, client: str, slot: _Slot | None, seconds: float, generation: int) -> None:
        with self._lock:
            self._busy_clients.discard(client)
            if client and seconds > 0:
                self._charge(client, seconds)
        if slot is not None:
            self._give_back(slot, generation)

    # --- jobs --------------------------------------------------------------------------------
    async def call(self, fn: Callable[[Any], Any], arg: Any = None, *, client: str = "") -> Outcome:
        """Run ``fn(arg)`` in a worker for ``client`` (``""``: anonymous, no fairness);
        ``fn`` must be a module-level function (it is sent by reference). The building
        block of :meth:`run` and :meth:`interpret`."""
        loop = asyncio.get_running_loop()
        executor = self._open()
        with self._lock:
            generation = self._generation
        waiter = self._enqueue(client)
        if waiter is None:
            self._count("concurrent")
            return Outcome("concurrent")
        slot: _Slot | None = None
        try:
            wrapped = asyncio.wrap_future(waiter.future)
            # asyncio.wait, not wait_for: a timeout must not cancel a future that may have
            # just been handed a slot (the slot would be lost); _withdraw settles it
            await asyncio.wait({wrapped}, timeout=self.queue_timeout)
            slot = waiter.future.result() if waiter.future.done() else self._withdraw(waiter)
        except BaseException:  # cancelled while waiting: give the place (or slot) back
            slot = slot or self._withdraw(waiter)
            self._done(client, slot, 0.0, generation)
            raise
        if slot is None:
            self._done(client, None, 0.0, generation)
            if self._closing or waiter.future.done():
                return Outcome("closed")
            self._count("busy")
            return Outcome("busy")
        try:
            return await loop.run_in_executor(
                executor, self._exchange, slot, fn, arg, client, generation
            )
        except RuntimeError:  # the executor shut down between _open and submit
            self._done(client, slot, 0.0, generation)
            return Outcome("closed")

    async def run(self, job: GradeJob | AuthoringJob, *, client: str = "") -> dict[str, Any]:
        """Grade ``job``: the reply of :func:`~.grading.grade`, or an ``invalid`` reply
        whose ``diagnosis`` says why the check did not finish."""
        return (await self.run_timed(job, client=client))[0]

    async def run_timed(
        self, job: GradeJob | AuthoringJob, *, client: str = ""
    ) -> tuple[dict[str, Any], float]:
        """:meth:`run`, and the seconds of worker time the job took (the API charges the
        client's rate limit for them: a timeout costs as much as many quick checks)."""
        if not isinstance(job, AuthoringJob | GradeJob):
            raise TypeError(f"not a grading job: {type(job).__name__}")
        fn = grading.grade_authoring if isinstance(job, AuthoringJob) else grading.grade
        outcome = await self.call(fn, job, client=client)
        if outcome.kind == "ok":
            return outcome.value, outcome.seconds
        reply = {
            "status": "invalid",
            "score": 0.0,
            "feedback": FAILURES[outcome.kind],
            "interpreted_latex": None,
            "diagnosis": outcome.kind,
        }
        return reply, outcome.seconds

    async def interpret(self, job: GradeJob, *, client: str = "") -> dict[str, Any]:
        """Parse ``job.answer`` only: ``{ok, latex}`` or ``{ok: false, error, column}``
        (``diagnosis`` says why, when it did not run)."""
        outcome = await self.call(grading.interpret, job, client=client)
        if outcome.kind == "ok":
            return outcome.value
        return {
            "ok": False,
            "error": FAILURES[outcome.kind],
            "column": None,
            "diagnosis": outcome.kind,
        }

    def _exchange(
        self, slot: _Slot, fn: Callable[[Any], Any], arg: Any, client: str, generation: int
    ) -> Outcome:
        """One job on its slot's worker (in a pool thread); gives the slot back and
        charges the client. Never raises."""
        outcome = Outcome("closed")
        try:
            if not self._closing:
                outcome = self._on(slot, fn, arg)
        except Exception:  # e.g. fork failed (too many processes): keep the pool alive
            log.exception("sandbox: the check could not run")
            slot.discard()
            outcome = Outcome("crash")
        finally:
            self._done(client, slot, outcome.seconds, generation)
        self._count(outcome.kind)
        return outcome

    def _count(self, kind: str) -> None:
        with self._lock:
            self.counts[kind] += 1

    def _on(self, slot: _Slot, fn: Callable[[Any], Any], arg: Any) -> Outcome:
        slot.ensure()
        try:
            ready = slot.wait_ready(START_TIMEOUT)
        except (EOFError, OSError):
            ready = False
        if not ready:
            code = slot.discard()
            if self._closing:
                return Outcome("closed")
            log.error("sandbox: a check worker did not start (exit code %s)", code)
            return Outcome("crash")
        assert slot.conn is not None
        start = time.monotonic()
        try:
            slot.conn.send((fn, arg))
            finished = slot.conn.poll(self.timeout)
            kind, value = slot.conn.recv() if finished else ("timeout", None)
        except (EOFError, OSError):  # the worker died: a limit, a signal, or a crash
            kind, value = "crash", None
        seconds = time.monotonic() - start
        if kind in ("ok", "error"):  # the worker is fine (an error is the checker's bug)
            if kind == "error":
                log.error("sandbox: the checker raised on a job:\n%s", value)
            slot.jobs += 1
            if slot.jobs >= self.max_jobs:
                slot.discard(graceful=True)
                self._replace(slot, "recycled")
            return Outcome(kind, value if kind == "ok" else None, seconds)
        pid = slot.pid
        code = slot.discard()  # SIGKILL if it still runs
        if self._closing:
            return Outcome("closed", seconds=seconds)
        limit = "wall" if kind == "timeout" else ""
        if kind == "crash" and code == -signal.SIGXCPU:
            kind, limit = "timeout", "cpu"  # RLIMIT_CPU: the CPU time ran out first
        log.warning(
            "sandbox: check worker %s stopped after %.2f s (%s, exit code %s); replacing it",
            pid,
            seconds,
            kind,
            code,
        )
        self._replace(slot, kind)
        return Outcome(kind, seconds=seconds, limit=limit)

    def _replace(self, slot: _Slot, why: str) -> None:
        """Start the slot's next worker now, so it is warm for the next job."""
        self._count("replaced")
        if self._closing or slot.process is not None:
            return
        try:
            slot.ensure()
        except OSError:
            log.exception("sandbox: could not start a check worker (%s)", why)
