"""A student's answer in motion, beside the true model (issue 20).

``POST /api/exercises/{id}/motion {answer, duration?, q0?, qd0?, format?, student?}`` →
``{t, expected: {q, energy}, answer: {q, energy, stopped_at}, diagnoses: [{kind, message,
message_html}], diverges_at, coordinates, q0, qd0, input}``. The answer's model is built from
its parsed tree and simulated by :func:`lagrangelab.simulation.answer_motion.run` in the app's
sandbox pool — the worker, time and memory limits, fair queue and per-client rate limit of
``/check`` (a motion is charged as a check). 422 names the field: the answer when it
makes no model (``{loc: ["body", "answer"], msg: <one sentence why>}``), the exercise when
its answer is not a piece of a model (or its lesson says ``motion: false``), the duration
or the start state when out of range.
"""

from __future__ import annotations

import logging
from typing import Any

from fastapi import APIRouter, Request

from ...content.course import Course
from ...content.markdown import feedback_html
from ...exercises.sandbox import FAILURES
from ...simulation import answer_motion as motion
from ..deps import CourseDep, SandboxDep
from ..errors import InvalidInput, Unavailable
from ..schemas.common import ErrorOut
from ..schemas.motion import (
    MotionIn,
    MotionOut,
)
from ..services import checks

log = logging.getLogger(__name__)

router = APIRouter(tags=["exercises"])


MOTION_ERRORS = {
    404: {"model": ErrorOut, "description": "unknown exercise id"},
    422: {"description": "the answer makes no model (the reason), or a field is out of range"},
    429: {"model": ErrorOut, "description": "too many checks from this client"},
    503: {"model": ErrorOut, "description": "the checker is busy or restarting"},
}


def _unprocessable(field: str, message: str) -> InvalidInput:
    return InvalidInput(["path", field] if field == "exercise_id" else ["body", field], message)


def _motion_job(course: Course, exercise_id: str, body: MotionIn) -> motion.MotionJob:
    exercise = course.exercise(exercise_id)
    lesson = course.lesson(exercise.lesson)
    if getattr(exercise, "motion", None) is False:
        raise _unprocessable("exercise_id", "this exercise shows no motion (motion: false)")
    spec = course.spec_of(lesson.meta["system"])
    for field, value in (("q0", body.q0), ("qd0", body.qd0)):
        if value is not None and len(value) != spec.n:
            raise _unprocessable(
                field, f"{field} has {len(value)} entries; {spec.id} has {spec.n} coordinates"
            )
    return motion.MotionJob.for_exercise(
        exercise,
        spec,
        body.answer,
        lesson_meta=lesson.meta,
        q0=body.q0,
        qd0=body.qd0,
        duration=body.duration,
    )


@router.post(
    "/exercises/{exercise_id}/motion",
    response_model=MotionOut,
    responses=MOTION_ERRORS,
    summary="Simulate the model an answer implies, beside the true one",
)
async def answer_motion(
    exercise_id: str, body: MotionIn, request: Request, course: CourseDep, sandbox: SandboxDep
) -> dict[str, Any]:
    """Build the model the answer implies (its piece in place of the true one), simulate
    both from the same state, and read the difference: energy drift, a flipped restoring
    term, a moved rest pose, a D that is not positive definite, when the motions part.
    Runs in a sandboxed worker under the check's limits. Not recorded."""
    who = checks.admit(request, body.student, "check")
    job = await checks.in_course(_motion_job, course, exercise_id, body)
    # its own place in the fair queue (one motion at a time per client): the motion that
    # opens by itself after a wrong check never makes the student's next check a 429
    outcome = await sandbox.call(motion.run, job, client=checks.sandbox_key(who, "motion"))
    checks.one_at_a_time(outcome.kind)
    checks.charge(request, who, "check", outcome.seconds)
    if outcome.kind in ("busy", "closed"):
        raise Unavailable(FAILURES[outcome.kind])
    if outcome.kind != "ok":  # timeout, memory, crash, error: the answer's trouble
        raise _unprocessable("answer", FAILURES[outcome.kind])
    reply = outcome.value
    if not reply["ok"]:
        raise _unprocessable(reply["field"], reply["reason"])
    reply = {k: v for k, v in reply.items() if k != "ok"}
    reply["diagnoses"] = [
        {**d, "message_html": feedback_html(d["message"])} for d in reply["diagnoses"]
    ]
    return reply
