"""Each student's variant of an exercise, from the stored seeds: what the lesson page shows
them and what their answers are checked against.

A variant is :func:`~lagrangelab.content.variants.pick` of (course, student, exercise, the
course's seed, the student's seed). Stand-alone, the course is :data:`STANDALONE_COURSE`
and the student is the ``student`` the page sends (the name typed, or its per-browser
``anon-…`` id), else the browser's cookie id; the seeds come from the attempts database
(a course or student nobody re-seeded has the default seed), so every worker process
agrees. Every function blocks on the database: call it from a worker thread.
"""

from __future__ import annotations

from fastapi import Request

from ...content.exercise import Exercise
from ...content.variants import DEFAULT_SEED, pick
from ...exercises.attempts import AttemptStore
from ..deps import client_of

__all__ = ["STANDALONE_COURSE", "at_variant", "student_of", "variant_of"]

STANDALONE_COURSE = "local"
"""The course of a server without an LMS (one course: its lessons folder)."""


def student_of(request: Request, student: str | None) -> str:
    """Whose variant a request is about: the ``student`` it sends, else its browser id."""
    return student or client_of(request)[1]


def variant_of(
    attempts: AttemptStore, exercise: Exercise, student: str, course: str = STANDALONE_COURSE
) -> dict[str, float]:
    """The values of ``student``'s variant of ``exercise`` (``{}`` without ``variants:``)."""
    if not exercise.variants:
        return {}
    return pick(
        exercise.variants,
        course=course,
        student=student,
        exercise=exercise.id,
        course_seed=attempts.seed_of(course) or DEFAULT_SEED,
        student_seed=attempts.seed_of(course, student) or DEFAULT_SEED,
    )


def at_variant(attempts: AttemptStore, exercise: Exercise, student: str) -> Exercise:
    """``exercise`` as ``student`` sees it: their variant's numbers substituted."""
    return exercise.at(variant_of(attempts, exercise, student))
