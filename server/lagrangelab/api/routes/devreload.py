"""``GET /api/dev/content-events``: server-sent events when a course file is saved.

Enabled only by ``lagrangelab serve --reload-content`` (``Settings.reload_content``): a
development mode for the instructor writing lessons; otherwise the stream is a 404.
``GET /api/dev/mode`` (always there, ``{"reload_content": bool}``) lets a page ask before
it opens the stream, so that outside the mode no request fails. Every ``POLL`` seconds the course
folder's stamps are compared (:class:`~lagrangelab.content.watch.ContentWatch`); a change
is one event::

    event: change
    data: {"files": ["ch1/01-a.md"], "lessons": ["a"], "systems": ["slider"]}

``lessons`` are the slugs whose file changed or whose system's file did; ``systems`` the
ids of changed YAML systems. The page (``web/js/devreload.js``) reloads when it shows one
of them.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator

from fastapi import APIRouter, Request
from fastapi.responses import StreamingResponse

from ...content.course import Course
from ...content.watch import ContentWatch
from ...systems.yaml_loader import relative, yaml_id
from ..deps import course_of
from ..errors import NotFound

__all__ = ["POLL", "affected", "router"]

POLL = 0.5
"""Seconds between two scans of the course folder."""
HEARTBEAT = 15.0
"""Seconds between keep-alive comments (proxies close idle streams)."""

router = APIRouter(prefix="/dev", tags=["development"])


def affected(course: Course, files: list[str]) -> dict[str, list[str]]:
    """The lessons and systems that the changed ``files`` (relative paths) concern."""
    base = course.root.parent if course.root.is_file() else course.root
    systems = sorted(
        {
            sid
            for f in files
            if f.endswith((".yaml", ".yml")) and (sid := yaml_id(base / f)) is not None
        }
    )
    lessons = {slug for path, _src, slug in course.index() if relative(path, course.root) in files}
    lessons |= {row["slug"] for row in course.summaries() if row["system"] in systems}
    return {"files": files, "lessons": sorted(lessons), "systems": systems}


async def _events(request: Request, course: Course) -> AsyncIterator[str]:
    watch = await asyncio.to_thread(ContentWatch, course.root)
    yield "retry: 1000\n\n"
    idle = 0.0
    while not await request.is_disconnected():
        await asyncio.sleep(POLL)
        files = await asyncio.to_thread(watch.poll)
        if files:
            data = await asyncio.to_thread(affected, course, files)
            yield f"event: change\ndata: {json.dumps(data)}\n\n"
            idle = 0.0
        else:
            idle += POLL
            if idle >= HEARTBEAT:
                yield ": still watching\n\n"
                idle = 0.0


def _enabled(request: Request) -> bool:
    settings = getattr(request.app.state, "settings", None)
    return bool(getattr(settings, "reload_content", False))


@router.get("/mode", include_in_schema=False)
def dev_mode(request: Request) -> dict[str, bool]:
    """Whether the development mode's content events are on."""
    return {"reload_content": _enabled(request)}


@router.get("/content-events", include_in_schema=False)
async def content_events(request: Request) -> StreamingResponse:
    """Changes of the course's files as server-sent events (development mode only)."""
    if not _enabled(request):
        raise NotFound("content events need `lagrangelab serve --reload-content`")
    return StreamingResponse(
        _events(request, course_of(request.app)),
        media_type="text/event-stream",
        headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
    )
