"""Error responses: 422 ``{detail: [{loc, msg, type}]}`` that is always valid JSON.

FastAPI's default validation answer echoes the offending input; a ``NaN`` or ``Infinity``
in the request body (Python's JSON parser accepts them) would then make the *error
response* unserializable and turn a 422 into a 500. The handler drops the echo.
"""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

__all__ = ["install_error_handlers"]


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
