"""Is this process ready for students? What ``/readyz`` answers.

Ready means: the built-in derivations are warm (when the app warms them: ``serve`` does,
and a lesson's first student must not wait a minute for the PUMA 560), and the database
answers a ``SELECT 1`` within :data:`DB_TIMEOUT` seconds. Each thing that is not so is one
reason in the answer.
"""

from __future__ import annotations

import asyncio

from fastapi import FastAPI
from starlette.concurrency import run_in_threadpool

from ...database import ping
from ...exercises.attempts import AttemptStore

__all__ = ["DB_TIMEOUT", "not_ready"]

DB_TIMEOUT = 2.0
"""Seconds the database has to answer (a probe is polled every few seconds)."""


async def not_ready(app: FastAPI) -> list[str]:
    """Why the app is not ready (empty: it is)."""
    reasons = []
    warmed = app.state.warmed
    if app.state.settings.warm and not warmed.is_set():
        reasons.append("the built-in derivations are still being derived (warm-up)")
    database = await _database_problem(app)
    if database:
        reasons.append(database)
    return reasons


async def _database_problem(app: FastAPI) -> str | None:
    """Why the database does not answer, or None. One ping at a time: a database that hangs
    holds one thread of the pool, not one per probe (a thread cannot be interrupted)."""
    store: AttemptStore = app.state.attempts
    pending: asyncio.Future | None = getattr(app.state, "database_ping", None)
    if pending is None or pending.done():
        pending = asyncio.ensure_future(run_in_threadpool(lambda: ping(store.engine)))
        pending.add_done_callback(lambda f: f.cancelled() or f.exception())  # retrieved
        app.state.database_ping = pending
    try:
        await asyncio.wait_for(asyncio.shield(pending), DB_TIMEOUT)
    except TimeoutError:
        return f"the database did not answer within {DB_TIMEOUT:g} s"
    except Exception as exc:
        return f"the database cannot be reached: {type(exc).__name__}: {exc}"
    return None
