"""Answer checks, the attempts of students and the instructor's view of them.

* ``POST /api/exercises/{id}/check {answer, format, student?}`` → ``{status, score,
  feedback, feedback_html, interpreted_latex, diagnosis, error_span}``; the attempt is
  committed to the database, with the student's variant, before the answer is sent (a
  worker that dies after it loses nothing). An exercise with ``variants:`` is checked
  against the student's own numbers (:mod:`..services.variants`). ``error_span``
  ``{start, end}`` marks the part of the answer that could not be read (``status:
  invalid``, ``diagnosis: parse``).
* ``POST /api/exercises/{id}/interpret {answer, format}`` → ``{ok, latex}`` or
  ``{ok: false, error, column, error_span}`` — the "we read your answer as …" line, before
  checking.
* ``POST /api/answers/check {expected, answer, symbols, format?}`` — for authors: both
  texts are untrusted and parsed by the safe parser; ``symbols`` maps every allowed name
  to its sampling range ``[low, high]``. Not recorded.
* ``GET /api/instructor/summary`` and ``GET /api/instructor/attempts.csv`` — with the
  instructor token as ``Authorization: Bearer …`` only (a ``?token=…`` is refused: a URL
  lands in the browser's history and the access logs). After
  ``Settings.token_failures`` wrong tokens from one address in ``token_window`` seconds,
  every try from it answers 429 until the window has passed. The summary lists each
  student's variant; ``POST /api/instructor/reseed {student?}`` (same token) draws a new
  seed for one student or, without ``student``, for the whole course.

Every check runs in the app's :class:`~lagrangelab.exercises.sandbox.SandboxPool` (never in
the server process: the answer is untrusted) under the client's name (address and browser
id, or the ``student`` field for a client without the cookie): one check in flight per
client (a second → 429), fair queueing among clients, and a rate limit that charges the
worker time a check used (``Settings.check_cost`` seconds a token; 429 with
``Retry-After``). A client may store ``Settings.attempts_per_day`` attempts per exercise in
24 h (then 429). The exercise comes from the app's
:class:`~lagrangelab.content.course.Course` (``app.state.course``, as for
``/api/lessons``): an unknown id is 404, a lesson file with a mistake 422 with its
``file:line``.
"""

from __future__ import annotations

import html
import logging
import time
from typing import Any

from fastapi import (
    APIRouter,
    Depends,
    Request,
    Response,
)
from fastapi.responses import StreamingResponse
from starlette.concurrency import run_in_threadpool

from ...content.course import Course
from ...content.markdown import feedback_html
from ...exercises.attempts import AttemptStore
from ...exercises.grading import AuthoringJob, GradeJob
from ..deps import AttemptsDep, CourseDep, SandboxDep
from ..errors import invalid_body
from ..schemas.common import ErrorOut
from ..schemas.exercises import (
    AuthoringCheckIn,
    CheckIn,
    CheckOut,
    InterpretIn,
    InterpretOut,
    ReseedIn,
    ReseedOut,
    SummaryOut,
)
from ..services import checks, instructor, variants
from ..services.metrics import AppMetrics

log = logging.getLogger(__name__)

router = APIRouter(tags=["exercises"])


def _exercise_job(
    course: Course,
    exercise_id: str,
    answer: str,
    fmt: str,
    attempts: AttemptStore,
    student: str,
) -> tuple[GradeJob, dict[str, float]]:
    """The job that checks ``answer`` against ``student``'s variant, and that variant."""
    exercise = variants.at_variant(attempts, course.exercise(exercise_id), student)
    return exercise.job(answer, fmt), dict(exercise.variant)


def _with_html(reply: dict[str, Any]) -> dict[str, Any]:
    """The reply plus ``feedback_html``; a parse error quotes the answer: plain text."""
    text = str(reply.get("feedback", ""))
    if reply.get("status") == "invalid":
        rendered = html.escape(text)
    else:
        rendered = feedback_html(text, markdown=reply.get("diagnosis") == "rule")
    return {**reply, "feedback_html": rendered}


def _record(
    store: AttemptStore,
    exercise_id: str,
    body: CheckIn,
    reply: dict[str, Any],
    variant: dict[str, float],
) -> bool:
    # A database problem must never cost a student the feedback: logged, not raised.
    try:
        store.record(
            exercise_id, body.student or "", body.answer, reply, fmt=body.format, variant=variant
        )
    except Exception:
        log.exception("could not record an attempt at %s", exercise_id)
        return False
    return True


CHECK_ERRORS = {
    404: {"model": ErrorOut, "description": "unknown exercise id"},
    422: {"description": "invalid request, or the lesson file has a mistake (file:line)"},
    429: {"model": ErrorOut, "description": "too many checks from this client"},
}


# --- checks ------------------------------------------------------------------------------------
@router.post(
    "/exercises/{exercise_id}/check",
    response_model=CheckOut,
    responses=CHECK_ERRORS,
    summary="Check an answer to an exercise",
)
async def check_answer(
    exercise_id: str,
    body: CheckIn,
    request: Request,
    course: CourseDep,
    sandbox: SandboxDep,
    attempts: AttemptsDep,
) -> dict[str, Any]:
    """Compare the answer with the expected one by evaluation at random points of the
    declared ranges, with specific feedback (sign, factor, a missing term, the wrong
    symbols …). Runs in a sandboxed worker; an answer that takes too long is stopped
    (`status: invalid`, `diagnosis: timeout`). The attempt is recorded."""
    start = time.perf_counter()
    who = checks.admit(request, body.student, "check")
    student = variants.student_of(request, body.student)
    job, variant = await checks.in_course(
        _exercise_job, course, exercise_id, body.answer, body.format, attempts, student
    )
    checks.attempt_quota(request, who, exercise_id)
    reply, seconds = await sandbox.run_timed(job, client=checks.sandbox_key(who, "check"))
    checks.one_at_a_time(reply.get("diagnosis"))
    checks.charge(request, who, "check", seconds)
    metrics: AppMetrics = request.app.state.metrics
    if reply.get("diagnosis") not in ("busy", "closed"):  # the server's trouble, not theirs
        stored = await run_in_threadpool(_record, attempts, exercise_id, body, reply, variant)
        (metrics.attempts_stored if stored else metrics.attempts_failed).inc()
    metrics.check_seconds.observe(time.perf_counter() - start)
    return _with_html(reply)


@router.post(
    "/exercises/{exercise_id}/interpret",
    response_model=InterpretOut,
    responses=CHECK_ERRORS,
    summary="Show how an answer is read",
)
async def interpret_answer(
    exercise_id: str,
    body: InterpretIn,
    request: Request,
    course: CourseDep,
    sandbox: SandboxDep,
    attempts: AttemptsDep,
) -> dict[str, Any]:
    """Parse the answer only, for the "we read your answer as …" line: its LaTeX, or the
    problem and its column. Not recorded."""
    who = checks.admit(request, body.student, "interpret")
    student = variants.student_of(request, body.student)
    job, _ = await checks.in_course(
        _exercise_job, course, exercise_id, body.answer, body.format, attempts, student
    )
    reply = await sandbox.interpret(job, client=checks.sandbox_key(who, "interpret"))
    checks.one_at_a_time(reply.get("diagnosis"))
    return reply


@router.post(
    "/answers/check",
    response_model=CheckOut,
    responses={422: CHECK_ERRORS[422], 429: CHECK_ERRORS[429]},
    summary="Check an answer against an expected answer (authoring)",
)
async def check_authoring(
    body: AuthoringCheckIn, request: Request, sandbox: SandboxDep
) -> dict[str, Any]:
    """For authors trying an exercise: `expected` and `answer` are both parsed by the safe
    parser over the declared `symbols` only, and compared as a student's answer would be.
    An `expected` that does not parse gives `diagnosis: expected`."""
    for name, (low, high) in body.symbols.items():
        if not low < high:
            msg = f"the range of {name} must have low < high; got [{low:g}, {high:g}]"
            raise invalid_body(["symbols", name], msg)
    who = checks.admit(request, None, "check")
    ranges = {name: (float(lo), float(hi)) for name, (lo, hi) in body.symbols.items()}
    job = AuthoringJob(body.expected, body.answer, ranges, body.format)
    reply, seconds = await sandbox.run_timed(job, client=checks.sandbox_key(who, "check"))
    checks.one_at_a_time(reply.get("diagnosis"))
    checks.charge(request, who, "check", seconds)
    return _with_html(reply)


# --- the instructor's view ---------------------------------------------------------------------
UNAUTHORIZED = {
    400: {"model": ErrorOut, "description": "the token was sent in the URL (refused)"},
    401: {"model": ErrorOut, "description": "no or a wrong instructor token"},
    429: {"model": ErrorOut, "description": "too many wrong tokens from this address"},
}
NO_STORE = {"Cache-Control": "no-store"}


@router.get(
    "/instructor/summary",
    response_model=SummaryOut,
    responses=UNAUTHORIZED,
    dependencies=[Depends(instructor.authorize)],
    summary="Attempts per exercise (instructor)",
)
async def instructor_summary(attempts: AttemptsDep, response: Response) -> dict[str, Any]:
    """Per exercise: attempts, distinct students, success rate, mean score, and the most
    common feedback of the attempts that were not correct; and each student's variant of
    each exercise with variants (as their latest attempt was checked)."""
    exercises = await run_in_threadpool(attempts.summary)
    shown = await run_in_threadpool(attempts.variants)
    response.headers.update(NO_STORE)
    return {
        "total_attempts": sum(e["attempts"] for e in exercises),
        "exercises": exercises,
        "variants": shown,
    }


@router.post(
    "/instructor/reseed",
    response_model=ReseedOut,
    responses=UNAUTHORIZED,
    dependencies=[Depends(instructor.authorize)],
    summary="Give one student or the whole course new variants (instructor)",
)
async def instructor_reseed(
    body: ReseedIn, attempts: AttemptsDep, response: Response
) -> dict[str, Any]:
    """Draw a new seed: for `student` only (their variants of every exercise change), or,
    without `student`, for the course (every student's change). The attempts made before
    keep the variant they were checked against."""
    student = body.student or ""
    await run_in_threadpool(attempts.reseed, variants.STANDALONE_COURSE, student)
    response.headers.update(NO_STORE)
    return {"scope": "student" if student else "course", "student": student or None}


@router.get(
    "/instructor/attempts.csv",
    responses={**UNAUTHORIZED, 200: {"content": {"text/csv": {}}, "description": "CSV"}},
    dependencies=[Depends(instructor.authorize)],
    response_class=StreamingResponse,
    summary="Every attempt as CSV (instructor)",
)
def instructor_csv(attempts: AttemptsDep) -> StreamingResponse:
    """One row per attempt, oldest first: time (ISO 8601, UTC), exercise_id, student,
    status, score, diagnosis, feedback, answer, format, variant (JSON, empty for an
    exercise without variants). Text that a spreadsheet would run
    as a formula (starting with `=`, `+`, `-`, `@`) is prefixed with `'`."""
    return StreamingResponse(
        attempts.csv_lines(),
        media_type="text/csv; charset=utf-8",
        headers={"Content-Disposition": 'attachment; filename="attempts.csv"', **NO_STORE},
    )
