"""The gate every answer check passes, for ``/check``, ``/interpret``, ``/answers/check``
and ``/motion`` alike (the motion of an answer is charged as a check).

A check runs under its client's name (address and browser id, or the ``student`` field for
a client without the cookie): :func:`admit` names the client and takes a token of the rate
limit (429 with ``Retry-After`` when there is none), :func:`charge` then charges the worker
time the check used beyond its first token (``Settings.check_cost`` seconds a token), and
:func:`one_at_a_time` answers 429 while the client's previous check is still in the pool.
:func:`in_course` reads the exercise a check is about from the course, off the event loop:
an unknown id is 404, a lesson file with a mistake 422 with its ``file:line``.

>>> sandbox_key(("10.0.0.1", "b1"), "interpret")
'10.0.0.1|b1|interpret'
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

from fastapi import Request
from starlette.concurrency import run_in_threadpool

from ...content.course import Course, UnknownExercise
from ...systems.yaml_loader import ContentError
from ..deps import client_of
from ..errors import ContentMistake, NotFound, TooManyRequests
from ..ratelimit import RateLimiter, retry_after

__all__ = [
    "Client",
    "admit",
    "attempt_quota",
    "charge",
    "in_course",
    "one_at_a_time",
    "sandbox_key",
]

Client = tuple[str, str]
"""``(address, browser id or student name)``: whose limits a check counts against."""

T = TypeVar("T")


def admit(request: Request, student: str | None, kind: str) -> Client:
    """The client of a check (``student`` names it when it sends no cookie: a script, an
    API client), after taking one token of its ``kind`` of the rate limit; 429 otherwise."""
    address, bid = client_of(request)
    who = (address, bid or (student or ""))
    limiter: RateLimiter = request.app.state.check_limiter
    wait = limiter.hit(*who, kind)
    if wait is not None:
        seconds = retry_after(wait)
        what = "checks" if kind == "check" else "previews"
        per = limiter.limit * limiter.factors.get(kind, 1)
        raise TooManyRequests(
            f"Too many {what}: at most {per} every {limiter.window:g} s "
            f"(a slow check counts as several). Try again in {seconds} s.",
            seconds,
        )
    return who


def charge(request: Request, who: Client, kind: str, seconds: float) -> None:
    """Charge the worker time beyond the first token: ``seconds / check_cost`` tokens."""
    cost = request.app.state.settings.check_cost
    limiter: RateLimiter = request.app.state.check_limiter
    limiter.charge(*who, kind, tokens=seconds / cost - 1.0)


def one_at_a_time(outcome: object) -> None:
    """429 when the pool says ``"concurrent"`` (the reply's ``diagnosis``, or a call's
    ``kind``): the client's previous check is still queued or running."""
    if outcome == "concurrent":
        raise TooManyRequests(
            "Your previous answer is still being checked: one check at a time. "
            "Wait for its result, then try again.",
            1,
        )


def attempt_quota(request: Request, who: Client, exercise_id: str) -> None:
    """One of the client's ``Settings.attempts_per_day`` stored attempts at the exercise;
    429 when it has sent them all in the last 24 h."""
    limiter: RateLimiter = request.app.state.attempt_limiter
    wait = limiter.hit(*who, f"attempt:{exercise_id}")
    if wait is not None:
        raise TooManyRequests(
            f"You have sent {limiter.limit} answers to this exercise in the last "
            f"24 hours, the most that are kept. Try again in {retry_after(wait)} s.",
            retry_after(wait),
        )


def sandbox_key(who: Client, kind: str) -> str:
    """The client's place in the sandbox's fair queue, one per kind: the preview runs while
    the student types, in its own place in line, so it never makes "Check" wait."""
    return f"{who[0]}|{who[1]}|{kind}"


async def in_course(make: Callable[..., T], course: Course, exercise_id: str, *args: Any) -> T:
    """``make(course, exercise_id, *args)`` in a worker thread (it may build the lesson and
    derive its system on first use: not on the event loop); an unknown exercise → 404, a
    lesson file with a mistake → 422 that names its file and line."""
    try:
        return await run_in_threadpool(make, course, exercise_id, *args)
    except UnknownExercise as exc:
        raise NotFound(str(exc)) from exc
    except ContentError as exc:
        raise ContentMistake("the lesson of this exercise", exc) from exc
