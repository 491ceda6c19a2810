"""Error responses, in one place: what a route refuses and the JSON that says so.

* :class:`ApiError` is the one hierarchy a route, a service or a dependency raises for a
  request it refuses: :class:`InvalidInput` (422 ``{detail: [{loc, msg, type}]}`` naming the
  field and the allowed range, as DESIGN.md's contract asks), :class:`ContentMistake` (422,
  the file and line), :class:`NotFound` (404), :class:`Unauthorized` (401 with its
  challenge), :class:`BodyTooLarge` (413), :class:`TooManyRequests` (429) and
  :class:`Unavailable` (503), both with ``Retry-After``; :func:`install_error_handlers`
  maps every subclass to its status code and headers. A route writes
  ``raise invalid_body(["q", 2], "…")``.
* FastAPI's own validation answer echoes the offending input; a ``NaN`` or ``Infinity``
  in the request body (Python's JSON parser accepts them) would then make the *error
  response* unserializable and turn a 422 into a 500. Its handler here drops the echo.

>>> err = invalid_body(["q", 1], "q[1] must be in [−2π, 2π] rad")
>>> err.status_code, err.detail
(422, [{'loc': ['body', 'q', 1], 'msg': 'q[1] must be in [−2π, 2π] rad', 'type': 'value_error'}])
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

__all__ = [
    "ApiError",
    "BodyTooLarge",
    "ContentMistake",
    "InvalidInput",
    "NotFound",
    "TooManyRequests",
    "Unauthorized",
    "Unavailable",
    "install_error_handlers",
    "invalid_body",
]


class ApiError(Exception):
    """A request the API refuses: ``status_code`` and the ``detail`` of its JSON answer."""

    status_code = 400

    def __init__(self, detail: Any, *, headers: dict[str, str] | None = None):
        super().__init__(detail)
        self.detail = detail
        self.headers = headers


class InvalidInput(ApiError):
    """422: one field (``loc``, as FastAPI names it: ``["body", "q", 2]``) and why."""

    status_code = 422

    def __init__(self, loc: Sequence[str | int], msg: str):
        super().__init__([{"loc": [*loc], "msg": msg, "type": "value_error"}])
        self.loc, self.msg = list(loc), msg

    def __str__(self) -> str:
        return f"{'.'.join(map(str, self.loc))}: {self.msg}"


class ContentMistake(ApiError):
    """422: the lesson or system file a request needs has a mistake; ``detail`` is the
    sentence that names the file and line (an author fixes the file, not the request)."""

    status_code = 422

    def __init__(self, what: str, exc: Exception):
        super().__init__(f"{what} has a mistake: {exc}")


class NotFound(ApiError):
    """404: no such system, lesson, exercise or session (``detail`` says which exist)."""

    status_code = 404


class Unauthorized(ApiError):
    """401: no or a wrong token; the answer carries the ``WWW-Authenticate`` challenge."""

    status_code = 401

    def __init__(self, detail: str):
        super().__init__(detail, headers={"WWW-Authenticate": "Bearer"})


class BodyTooLarge(ApiError):
    """413: a request body over its route's limit (``api/guards.BodyLimit`` raises it from
    ``receive`` while the body streams)."""

    status_code = 413

    def __init__(self, limit: int):
        super().__init__(f"The request body is larger than this route's limit of {limit} bytes.")


class TooManyRequests(ApiError):
    """429: a limit is reached; ``Retry-After`` says when to try again (seconds), where the
    limit knows it."""

    status_code = 429

    def __init__(self, detail: str, retry_after: str | int | None = None):
        super().__init__(
            detail, headers=None if retry_after is None else {"Retry-After": str(retry_after)}
        )


class Unavailable(ApiError):
    """503: the server is busy or restarting, not the request's fault."""

    status_code = 503

    def __init__(self, detail: str, retry_after: str | int | None = None):
        super().__init__(
            detail, headers=None if retry_after is None else {"Retry-After": str(retry_after)}
        )


def invalid_body(loc: Sequence[str | int], msg: str) -> InvalidInput:
    """:class:`InvalidInput` of a field of the request body (``loc`` without ``"body"``)."""
    return InvalidInput(["body", *loc], msg)


async def _api_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ApiError)
    return JSONResponse(
        status_code=exc.status_code, content={"detail": exc.detail}, headers=exc.headers
    )


async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    detail = [
        {
            "loc": [str(x) for x in e.get("loc", ())],
            "msg": e.get("msg", ""),
            "type": e.get("type", "value_error"),
        }
        for e in exc.errors()
    ]
    return JSONResponse(status_code=422, content={"detail": detail})


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(ApiError, _api_error)
