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
    store: AttemptStore = app.state.attempts
    try:
        await asyncio.wait_for(run_in_threadpool(lambda: ping(store.engine)), DB_TIMEOUT)
    except TimeoutError:
        reasons.append(f"the database did not answer within {DB_TIMEOUT:g} s")
    except Exception as exc:
        reasons.append(f"the database cannot be reached: {type(exc).__name__}: {exc}")
    return reasons
