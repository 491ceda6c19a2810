"""Who may see the instructor's view: the instructor token, as ``Authorization: Bearer …``
only (a ``?token=…`` is refused: a URL lands in the browser's history and the access
logs). After ``Settings.token_failures`` wrong tokens from one address in ``token_window``
seconds, every try from it answers 429 until the window has passed — a right token too,
which is not even compared then. The failures are counted in the database
(:mod:`lagrangelab.database.throttle`), so the throttle holds across every worker.

>>> _bearer("Bearer abc "), _bearer("Basic abc"), _bearer(None)
('abc', None, None)
"""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Header, Request

from ...database.throttle import FailureLog
from ..deps import client_of
from ..errors import ApiError, TooManyRequests, Unauthorized
from ..ratelimit import retry_after

__all__ = ["authorize"]


def _bearer(authorization: str | None) -> str | None:
    if authorization is None:
        return None
    scheme, _, value = authorization.partition(" ")
    return value.strip() if scheme.lower() == "bearer" else None


def _check(request: Request, given: str | None) -> None:
    expected = request.app.state.settings.instructor_token
    if "token" in request.query_params:
        raise ApiError(
            "The instructor token is not accepted in the URL (it would land in the "
            "browser's history and the server's logs): send it as Authorization: Bearer …."
        )
    settings = request.app.state.settings
    failures = FailureLog(request.app.state.attempts.engine)  # the app's one database
    address, _ = client_of(request)
    wait = failures.wait(address, settings.token_failures, settings.token_window)
    if wait is not None:  # throttled: not even a right token is compared now
        raise TooManyRequests(
            f"Too many wrong instructor tokens from your address. Try again in "
            f"{retry_after(wait)} s.",
            retry_after(wait),
        )
    if not expected:
        raise Unauthorized(
            "The instructor view is off on this server: start it with "
            "LAGRANGELAB_INSTRUCTOR_TOKEN set."
        )
    if not given or not secrets.compare_digest(given.encode(), expected.encode()):
        failures.record(address)
        raise Unauthorized("A valid instructor token is needed.")


def authorize(request: Request, authorization: Annotated[str | None, Header()] = None) -> None:
    """The dependency of the instructor's routes: the instructor token as
    ``Authorization: Bearer …``; 401 otherwise (400 for a token in the URL, 429 after too
    many wrong ones)."""
    _check(request, _bearer(authorization))
