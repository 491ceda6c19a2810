"""Wrong instructor tokens, counted in the database: the throttle holds across every worker
and machine (an address that tries tokens on N workers still gets ``limit`` tries, not N
times as many). The other rate limits stay in each worker's memory (docs/deploy.md).

A sliding window: an address that has failed ``limit`` times in the last ``window``
seconds waits until the oldest of those leaves the window. Rows older than the window are
deleted as new ones come.

>>> from lagrangelab.database import open_database
>>> log = FailureLog(open_database("sqlite://"))
>>> for s in (0, 1, 2):
...     log.record("10.0.0.1", now=100.0 + s)
>>> log.wait("10.0.0.1", limit=3, window=60.0, now=110.0), log.wait("10.0.0.2", 3, 60.0, 110.0)
(50.0, None)
>>> log.wait("10.0.0.1", limit=3, window=60.0, now=160.5)  # the first one has left
"""

from __future__ import annotations

import time

import sqlalchemy as sa

__all__ = ["FailureLog", "metadata", "token_failures"]

metadata = sa.MetaData()

token_failures = sa.Table(
    "token_failures",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("address", sa.String(64), nullable=False),
    sa.Column("failed_at", sa.Float, nullable=False),  # Unix time, s: compared, never shown
    sa.Index("ix_token_failures_address_failed_at", "address", "failed_at"),
)


class FailureLog:
    """The wrong tokens of each address, in the database of ``engine``."""

    def __init__(self, engine: sa.Engine):
        self.engine = engine

    def record(self, address: str, *, now: float | None = None) -> None:
        """One more wrong token from ``address`` (and the rows it no longer needs go)."""
        now = time.time() if now is None else now
        t = token_failures.c
        with self.engine.begin() as conn:
            conn.execute(token_failures.insert(), {"address": address[:64], "failed_at": now})
            # a day is longer than any window the settings allow to matter
            conn.execute(token_failures.delete().where(t.failed_at < now - 86400.0))

    def wait(
        self, address: str, limit: int, window: float, now: float | None = None
    ) -> float | None:
        """Seconds ``address`` must wait before its next try, or None if it may try now."""
        now = time.time() if now is None else now
        t = token_failures.c
        recent = (
            sa.select(t.failed_at)
            .where(t.address == address[:64], t.failed_at > now - window)
            .order_by(t.failed_at.desc())
            .limit(limit)
        )
        with self.engine.connect() as conn:
            times = list(conn.execute(recent).scalars())
        if len(times) < limit:
            return None
        return max(0.0, min(times) + window - now)
