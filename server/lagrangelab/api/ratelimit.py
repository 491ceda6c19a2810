"""Per-client rate limits on answer checks: token buckets, in memory.

A bucket holds at most ``limit`` tokens and refills at ``limit / window`` tokens per second;
a check takes one. So a client may check ``limit`` answers in a burst, and then one every
``window / limit`` seconds — a student never notices, a script hammering the workers gets
429. A client is the pair (IP address, browser id or student name); a second, looser
bucket per IP address (``ip_factor`` times the tokens) stops one machine from rotating
browser ids, while a class behind one NAT address still works. Each ``kind`` of request
has its own buckets, ``factors[kind]`` times as large (the "we read your answer as …"
preview runs while the student types, so it may run 4× as often as a check).

>>> clock = iter([0.0, 0.0, 0.0, 0.5, 0.5]).__next__
>>> limits = RateLimiter(2, 1.0, clock=clock)
>>> [limits.hit("10.0.0.1", "ada") for _ in range(3)]
[None, None, 0.5]
>>> limits.hit("10.0.0.1", "ada"), limits.hit("10.0.0.1", "ada")
(None, 0.5)
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Callable

__all__ = ["RateLimiter"]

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

    def _take(self, key: tuple, capacity: float, now: float) -> float | None:
        """Take a token from ``key``'s bucket; None, or the seconds until one is there."""
        rate = capacity / self.window
        tokens, last = self._buckets.get(key, (capacity, now))
        tokens = min(capacity, tokens + (now - last) * rate)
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
        capacity = float(self.limit * self.factors.get(kind, 1))
        own, shared = (kind, ip, client), (kind, ip)
        with self._lock:
            now = self._clock()
            wait = self._take(own, capacity, now)
            if wait is not None:
                return wait
            wait = self._take(shared, capacity * self.ip_factor, now)
            if wait is not None:  # give the client's token back: it was not used
                tokens, last = self._buckets[own]
                self._buckets[own] = (tokens + 1.0, last)
            return wait
