"""``/api/lessons``: the course — lessons from ``lessons/`` (Markdown + front matter).

Listing reads only the front matter of each file (fast, and a broken file is listed with
its error instead of failing the list); one lesson is built on first request (its system
is derived, disk-cached) in a worker thread.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from ...content.course import Course, UnknownLesson
from ...simulation.answer_motion import EQUATION_OF_MOTION, motion_piece
from ...systems.yaml_loader import ContentError
from ..deps import CourseDep
from ..errors import ContentMistake, NotFound
from ..schemas.common import ErrorOut
from ..schemas.lessons import (
    LessonOut,
    LessonSummaryOut,
)

router = APIRouter(prefix="/lessons", tags=["lessons"])


@router.get("", response_model=list[LessonSummaryOut], summary="List the lessons")
def list_lessons(course: CourseDep) -> list[dict[str, Any]]:
    """Every lesson in course order (chapter, then order), broken ones with their error."""
    return course.summaries()


def _lesson(course: Course, slug: str) -> dict[str, Any]:
    lesson = course.lesson(slug)
    out = lesson.public()
    spec = course.spec_of(lesson.meta["system"])
    for shown, exercise in zip(out["exercises"], lesson.exercises, strict=True):
        piece = motion_piece(exercise, spec, lesson.meta.get("params"))
        shown["motion"] = piece is not None
        shown["motion_opens"] = piece in EQUATION_OF_MOTION
    chapter_titles = {r["chapter"]: r["chapter_title"] for r in course.summaries()}
    out["chapter_title"] = chapter_titles.get(out["chapter"], out.get("chapter_title") or "")
    out["prev"], out["next"] = course.neighbours(slug)
    return out


@router.get(
    "/{slug}",
    response_model=LessonOut,
    responses={
        404: {"model": ErrorOut, "description": "no such lesson"},
        422: {"model": ErrorOut, "description": "the lesson file has a mistake (file:line)"},
    },
    summary="One lesson",
)
async def get_lesson(slug: str, course: CourseDep) -> dict[str, Any]:
    """The lesson's metadata, its body as HTML and its exercises (without the answers)."""
    try:
        return await run_in_threadpool(_lesson, course, slug)
    except UnknownLesson as exc:
        known = ", ".join(r["slug"] for r in course.summaries())
        raise NotFound(f"{exc}; lessons: {known}") from exc
    except ContentError as exc:
        raise ContentMistake("this lesson", exc) from exc
