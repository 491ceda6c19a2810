"""Per-client rate limits: token buckets, in memory.

A bucket holds at most ``limit`` tokens and refills at ``limit / window`` tokens per second;
a check takes one. So a client may check ``limit`` answers in a burst, and then one every
``window / limit`` seconds — a student never notices, a script hammering the workers gets
429. A client is the pair (IP address, browser id or student name); a second, looser
bucket per IP address (``ip_factor`` times the tokens) stops one machine from rotating
browser ids, while a class behind one NAT address still works. Each ``kind`` of request
has its own buckets, ``factors[kind]`` times as large (the "we read your answer as …"
preview runs while the student types, so it may run 4× as often as a check).

A request may cost more than one token: :meth:`RateLimiter.charge` takes the rest once its
cost is known — an answer check pays for the worker time it used, so a check that ran into
the 3 s timeout costs as much as a dozen quick ones. A bucket may go into debt (down to
minus its capacity): the client then waits until it has paid it back.

The app keeps one limiter per purpose (``app.state.check_limiter``, ``session_limiter``,
``heavy_limiter``, ``attempt_limiter``): answer checks, session creation, the heavy
computations and stored attempts — in each worker's memory (docs/deploy.md). The failed
instructor tokens are counted in the database instead (:mod:`lagrangelab.database.throttle`).

>>> clock = iter([0.0, 0.0, 0.0, 0.5, 0.5]).__next__
>>> limits = RateLimiter(2, 1.0, clock=clock)
>>> [limits.hit("10.0.0.1", "ada") for _ in range(3)]
[None, None, 0.5]
>>> limits.hit("10.0.0.1", "ada"), limits.hit("10.0.0.1", "ada")
(None, 0.5)
"""

from __future__ import annotations

import math
import threading
import time
from collections import OrderedDict
from collections.abc import Callable

__all__ = ["RateLimiter", "retry_after"]

MAX_CLIENTS = 20_000
"""Buckets kept; the least recently seen go first (a missing bucket is a full one)."""


class RateLimiter:
    """``limit`` checks per ``window`` seconds per client (see the module doc)."""

    def __init__(
        self,
        limit: int,
        window: float,
        *,
        ip_factor: int = 10,
        factors: dict[str, int] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        if limit < 1 or not window > 0:
            raise ValueError(f"a rate limit needs limit ≥ 1 and window > 0, not {limit}/{window}")
        self.limit, self.window, self.ip_factor = limit, float(window), ip_factor
        self.factors = {"check": 1, "interpret": 4, **(factors or {})}
        self._clock = clock
        self._lock = threading.Lock()
        self._buckets: OrderedDict[tuple, tuple[float, float]] = OrderedDict()

    def _buckets_of(self, ip: str, client: str, kind: str) -> tuple[tuple[tuple, float], ...]:
        """The two buckets a request of ``kind`` draws on, with their capacities: the
        client's own, and the looser one of its address."""
        capacity = float(self.limit * self.factors.get(kind, 1))
        return ((kind, ip, client), capacity), ((kind, ip), capacity * self.ip_factor)

    def _refilled(self, key: tuple, capacity: float, now: float) -> float:
        """The tokens in ``key``'s bucket at ``now`` (refilled at ``capacity / window``)."""
        tokens, last = self._buckets.get(key, (capacity, now))
        return min(capacity, tokens + (now - last) * capacity / self.window)

    def _take(self, key: tuple, capacity: float, now: float) -> float | None:
        """Take a token from ``key``'s bucket; None, or the seconds until one is there."""
        rate = capacity / self.window
        tokens = self._refilled(key, capacity, now)
        if tokens < 1.0:
            self._buckets[key] = (tokens, now)
            self._buckets.move_to_end(key)
            return (1.0 - tokens) / rate
        self._buckets[key] = (tokens - 1.0, now)
        self._buckets.move_to_end(key)
        while len(self._buckets) > MAX_CLIENTS:
            self._buckets.popitem(last=False)
        return None

    def hit(self, ip: str, client: str = "", kind: str = "check") -> float | None:
        """Count one request of ``kind`` by ``client`` at ``ip``: None if allowed, else the
        seconds to wait (for the ``Retry-After`` header)."""
        (own, capacity), (shared, shared_capacity) = self._buckets_of(ip, client, kind)
        with self._lock:
            now = self._clock()
            wait = self._take(own, capacity, now)
            if wait is not None:
                return wait
            wait = self._take(shared, shared_capacity, now)
            if wait is not None:  # give the client's token back: it was not used
                tokens, last = self._buckets[own]
                self._buckets[own] = (tokens + 1.0, last)
            return wait

    def peek(self, ip: str, client: str = "", kind: str = "check") -> float | None:
        """Like :meth:`hit` without taking a token: None if a request would be allowed,
        else the seconds to wait."""
        with self._lock:
            now = self._clock()
            for key, cap in self._buckets_of(ip, client, kind):
                have = self._refilled(key, cap, now)
                if have < 1.0:
                    return (1.0 - have) / (cap / self.window)
        return None

    def charge(self, ip: str, client: str = "", kind: str = "check", tokens: float = 0.0) -> None:
        """Take ``tokens`` more from the buckets :meth:`hit` used (the rest of a request's
        cost, known after it ran). A bucket may fall to minus its capacity, no lower.

        >>> limits = RateLimiter(10, 10.0, clock=lambda: 0.0)
        >>> limits.hit("10.0.0.1", "ada"), limits.charge("10.0.0.1", "ada", tokens=11)
        (None, None)
        >>> limits.hit("10.0.0.1", "ada")  # 2 tokens in debt: 3 s until one is there
        3.0
        """
        if not tokens > 0:
            return
        with self._lock:
            now = self._clock()
            for key, cap in self._buckets_of(ip, client, kind):
                have = self._refilled(key, cap, now)
                self._buckets[key] = (max(-cap, have - tokens), now)
                self._buckets.move_to_end(key)


def retry_after(wait: float) -> str:
    """The ``Retry-After`` header for a wait in seconds (whole seconds, at least 1).

    >>> retry_after(0.2), retry_after(3.4)
    ('1', '4')
    """
    return str(max(1, math.ceil(wait)))
