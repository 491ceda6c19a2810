"""``/api/lessons``: the course — lessons from ``lessons/`` (Markdown + front matter).

Listing reads only the front matter of each file (fast, and a broken file is listed with
its error instead of failing the list); one lesson is built on first request (its system
is derived, disk-cached) in a worker thread. ``GET /api/lessons/{slug}?student=…`` gives
the lesson as that student sees it: each exercise with ``variants:`` at their variant
(its numbers in the prompt, hints and solution, and in ``variant``), and the sliders'
starting ``params`` at those numbers.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request
from starlette.concurrency import run_in_threadpool

from ...content.course import Course, UnknownLesson
from ...exercises.attempts import AttemptStore
from ...simulation.answer_motion import EQUATION_OF_MOTION, motion_piece
from ...systems.yaml_loader import ContentError
from ..deps import AttemptsDep, CourseDep
from ..errors import ContentMistake, NotFound
from ..schemas.common import ErrorOut
from ..schemas.lessons import (
    LessonOut,
    LessonSummaryOut,
)
from ..services import variants

router = APIRouter(prefix="/lessons", tags=["lessons"])


@router.get("", response_model=list[LessonSummaryOut], summary="List the lessons")
def list_lessons(course: CourseDep) -> list[dict[str, Any]]:
    """Every lesson in course order (chapter, then order), broken ones with their error."""
    return course.summaries()


def _lesson(course: Course, slug: str, attempts: AttemptStore, student: str) -> dict[str, Any]:
    lesson = course.lesson(slug)
    out = lesson.public()
    spec = course.spec_of(lesson.meta["system"])
    names = {p.name for p in spec.parameters}
    start = dict(lesson.meta.get("params") or {})
    varied: set[str] = set()
    for k, exercise in enumerate(lesson.exercises):
        if exercise.variants:
            mine = variants.at_variant(attempts, exercise, student)
            out["exercises"][k] = mine.public()
            for name, value in mine.variant.items():
                if name in names and name not in varied:  # the first exercise sets it
                    start[name] = value
                    varied.add(name)
        piece = motion_piece(exercise, spec, lesson.meta.get("params"))
        out["exercises"][k]["motion"] = piece is not None
        out["exercises"][k]["motion_opens"] = piece in EQUATION_OF_MOTION
    out["params"] = start or lesson.meta.get("params")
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
async def get_lesson(
    slug: str,
    course: CourseDep,
    attempts: AttemptsDep,
    request: Request,
    student: Annotated[
        str | None,
        Query(
            max_length=100,
            pattern=r"^[^\x00-\x1f\x7f]*$",
            description="who is reading (as the check's `student`): their variants",
        ),
    ] = None,
) -> dict[str, Any]:
    """The lesson's metadata, its body as HTML and its exercises (without the answers),
    each exercise with `variants:` at the student's variant."""
    who = variants.student_of(request, (student or "").strip() or None)
    try:
        return await run_in_threadpool(_lesson, course, slug, attempts, who)
    except UnknownLesson as exc:
        known = ", ".join(r["slug"] for r in course.summaries())
        raise NotFound(f"{exc}; lessons: {known}") from exc
    except ContentError as exc:
        raise ContentMistake("this lesson", exc) from exc
