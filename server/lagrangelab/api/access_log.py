"""The app's logs as one JSON object a line (``LAGRANGELAB_LOG_FORMAT=json``), and the
request id that ties a request's lines together.

:func:`configure_logging` sets up the root logger for ``lagrangelab serve``: the plain
text of a terminal (``text``, the default) or :class:`JsonFormatter` (``json``): one object
per line with ``time`` (UTC, ISO 8601), ``level``, ``logger`` and ``message``, the
``request_id`` of the request being served if any, and ``exc`` for a traceback — what a
log collector (Loki, Cloud Logging, Elasticsearch) reads without a parser of its own.

:class:`RequestLog` gives every HTTP request an id — the ``X-Request-ID`` the router sent
(nginx's ``$request_id``) when it looks like one, else a new one — sends it back in the
response's ``X-Request-ID`` and, in JSON mode, writes the access line itself:
``{"logger": "lagrangelab.access", "message": "GET /api/systems 200", "method": "GET",
"path": "/api/systems", "status": 200, "duration_ms": 3.1, "request_id": "…",
"client": "10.0.0.7"}`` (uvicorn's own access line is then off: one line per request; the
probes' lines, :data:`PROBES`, are DEBUG).

>>> import logging
>>> record = logging.LogRecord("lagrangelab.x", logging.INFO, "", 0, "ready", None, None)
>>> line = json.loads(JsonFormatter().format(record))
>>> line["level"], line["logger"], line["message"]
('INFO', 'lagrangelab.x', 'ready')
"""

from __future__ import annotations

import contextvars
import json
import logging
import re
import secrets
import time
from datetime import UTC, datetime
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["ACCESS_LOGGER", "JsonFormatter", "RequestLog", "configure_logging", "request_id"]

ACCESS_LOGGER = "lagrangelab.access"

TEXT_FORMAT = "%(levelname)s:     %(name)s: %(message)s"
"""The plain lines of ``serve`` (uvicorn's own look)."""

UVICORN = ("uvicorn", "uvicorn.error", "uvicorn.access", "uvicorn.asgi")
"""uvicorn's loggers (its ``log_config`` gives them handlers of their own; ``serve`` passes
none in JSON mode, and text mode's configuration comes after this one's)."""

QUIET = {"alembic": logging.WARNING}
"""Loggers whose INFO lines say nothing to an operator (a migration says so itself)."""

_request_id: contextvars.ContextVar[str | None] = contextvars.ContextVar(
    "lagrangelab_request_id", default=None
)
_GOOD_ID = re.compile(r"^[A-Za-z0-9._-]{8,64}$")
"""An incoming ``X-Request-ID`` kept as it is (anything else is replaced: it goes into logs)."""

ACCESS_FIELDS = ("method", "path", "status", "duration_ms", "client")
"""The fields of an access line besides the common ones."""

PROBES = frozenset({"/healthz", "/readyz", "/metrics"})
"""Paths polled every few seconds by the orchestrator and Prometheus: their access lines are
DEBUG, not INFO (a pod's log would be mostly probes)."""


def request_id() -> str | None:
    """The id of the request being served in this context (None outside a request)."""
    return _request_id.get()


class JsonFormatter(logging.Formatter):
    """A log record as one line of JSON (module doc)."""

    def format(self, record: logging.LogRecord) -> str:
        line: dict[str, Any] = {
            "time": datetime.fromtimestamp(record.created, UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname,
            "logger": record.name,
            "message": record.getMessage(),
        }
        rid = getattr(record, "request_id", None) or request_id()
        if rid:
            line["request_id"] = rid
        for key in ACCESS_FIELDS:
            if hasattr(record, key):
                line[key] = getattr(record, key)
        if record.exc_info:
            line["exc"] = self.formatException(record.exc_info)
        return json.dumps(line, ensure_ascii=False, default=str)


def configure_logging(fmt: str = "text", level: int = logging.INFO, *, tag: str = "") -> None:
    """The root logger writes ``fmt`` (``text`` or ``json``) lines on stderr; uvicorn's
    loggers go through it (``serve`` passes ``log_config=None`` in JSON mode). ``tag``
    starts every text line's message (``[w1] ``: the worker of ``serve --workers``)."""
    handler = logging.StreamHandler()
    text = TEXT_FORMAT.replace("%(name)s", tag + "%(name)s")
    handler.setFormatter(JsonFormatter() if fmt == "json" else logging.Formatter(text))
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level)
    for name in UVICORN:  # whatever configured them before: through the root, at its level
        logger = logging.getLogger(name)
        logger.handlers.clear()
        logger.setLevel(logging.NOTSET)
        logger.propagate = True
    for name, quiet in QUIET.items():
        logging.getLogger(name).setLevel(quiet)


class RequestLog:
    """ASGI middleware: the request id of every HTTP request, and in JSON mode
    (``access=True``) its access line (module doc)."""

    def __init__(self, app: ASGIApp, *, access: bool = False):
        self.app = app
        self.access = access
        self.log = logging.getLogger(ACCESS_LOGGER)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        incoming = dict(scope.get("headers") or ()).get(b"x-request-id", b"").decode("latin-1")
        rid = incoming if _GOOD_ID.match(incoming) else secrets.token_hex(8)
        token = _request_id.set(rid)
        start = time.perf_counter()
        status = 0

        async def send_with_id(message: Message) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
                headers = [*message.get("headers", ()), (b"x-request-id", rid.encode())]
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        finally:
            if self.access:
                client = scope.get("client")
                method = scope.get("method", "WEBSOCKET")
                self.log.log(
                    logging.DEBUG if scope.get("path") in PROBES else logging.INFO,
                    "%s %s %s",
                    method,
                    scope.get("path", ""),
                    status or "-",
                    extra={
                        "method": method,
                        "path": scope.get("path", ""),
                        "status": status or None,
                        "duration_ms": round(1e3 * (time.perf_counter() - start), 2),
                        "client": client[0] if client else None,
                    },
                )
            _request_id.reset(token)
