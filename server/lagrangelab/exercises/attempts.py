"""Students' attempts at exercises, kept in a database (SQLAlchemy Core).

One row per check: the exercise, the student (an anonymous per-browser id or the name the
student typed), the answer as typed, the outcome (status, score, diagnosis, feedback), the
student's variant of the exercise (its numbers as JSON, ``{"R": 0.45, "w": 7.5}``; ``""``
for an exercise without ``variants:``) and the time (UTC). The instructor view reads a
summary per exercise, each student's variant and a CSV export.

The seeds of the variants are kept here too (``variant_seeds``: one row per course with
``student = ""``, and one per student the instructor re-seeded); a course or student
without a row has the default seed. Both came with migration 0003 (a database from
before variants gets them when it is opened).

The table lives in the app's database (:mod:`lagrangelab.database`: an SQLite file of
this user by default, or PostgreSQL for several workers), whose schema the migrations
make; a column added here needs its migration there (a test compares the two). Every
method blocks: call it from a worker thread (the routes use the threadpool). The first
use opens the database and migrates it.

Names are typed by the students and not checked by anyone (until the LMS brings real
identity): the CSV shows a typed name as ``alice (unverified)``; an anonymous per-browser
id (``anon-…``) is shown as it is.

>>> store = AttemptStore("sqlite://")
>>> store.record("elbow-d11", "ada", "m1 lc1^2", {"status": "incorrect", "score": 0.0,
...     "feedback": "Not right yet.", "diagnosis": "wrong"})
>>> store.record("elbow-d11", "ada", "m1 lc1^2 + I1", {"status": "correct", "score": 1.0,
...     "feedback": "Correct.", "diagnosis": ""})
>>> s = store.summary()[0]
>>> s["attempts"], s["students"], s["success_rate"], s["common_feedback"][0]["feedback"]
(2, 1, 0.5, 'Not right yet.')
>>> store.close()
"""

from __future__ import annotations

import csv
import io
import json
import re
import secrets
import threading
from collections.abc import Iterator, Mapping
from datetime import UTC, datetime
from typing import Any

import sqlalchemy as sa

from ..database import default_database_url, open_database

__all__ = ["CSV_COLUMNS", "AttemptStore", "default_attempts_url"]

metadata = sa.MetaData()

attempts = sa.Table(
    "attempts",
    metadata,
    sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
    sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
    sa.Column("exercise_id", sa.String(200), nullable=False, index=True),
    sa.Column("student", sa.String(100), nullable=False, default=""),
    sa.Column("answer", sa.Text, nullable=False),
    sa.Column("format", sa.String(10), nullable=False, default="text"),
    sa.Column("status", sa.String(16), nullable=False),
    sa.Column("score", sa.Float, nullable=False),
    sa.Column("diagnosis", sa.String(40), nullable=False, default=""),
    sa.Column("feedback", sa.Text, nullable=False, default=""),
    # the student's variant: JSON {name: value}, "" for an exercise without variants
    sa.Column("variant", sa.Text, nullable=False, default="", server_default=""),
)

variant_seeds = sa.Table(
    "variant_seeds",
    metadata,
    sa.Column("course", sa.String(200), primary_key=True),
    sa.Column("student", sa.String(100), primary_key=True),  # "" = the course's own seed
    sa.Column("seed", sa.String(64), nullable=False),
    sa.Column("updated_at", sa.DateTime(timezone=True), nullable=False),
)

CSV_COLUMNS = (
    "time",
    "exercise_id",
    "student",
    "status",
    "score",
    "diagnosis",
    "feedback",
    "answer",
    "format",
    "variant",
)
"""Columns of :meth:`AttemptStore.csv_lines`, in order."""

TOP_FEEDBACK = 3


default_attempts_url = default_database_url
"""The old name of :func:`lagrangelab.database.default_database_url`."""


ANONYMOUS = re.compile(r"^anon-[0-9a-f]{16}$")
"""The per-browser id the lesson page sends when the student typed no name."""


def shown_name(student: str) -> str:
    """A student as the instructor view shows it: a typed name is marked unverified.

    >>> shown_name("alice"), shown_name("anon-0123456789abcdef"), shown_name("")
    ('alice (unverified)', 'anon-0123456789abcdef', '')
    """
    if not student or ANONYMOUS.match(student):
        return student
    return f"{student} (unverified)"


def _csv_cell(value: Any) -> Any:
    """Text a spreadsheet would run as a formula (``=…``, ``+…``, ``-…``, ``@…``) gets a
    leading ``'`` — answers like ``-m g l`` and names are typed by students (OWASP CSV
    injection)."""
    if isinstance(value, str) and value[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + value
    return value


def variant_text(variant: Mapping[str, float] | None) -> str:
    """A variant as the ``variant`` column keeps it (JSON, keys sorted; ``""`` for none).

    >>> variant_text({"w": 7.5, "R": 0.45}), variant_text(None)
    ('{"R": 0.45, "w": 7.5}', '')
    """
    return json.dumps(dict(sorted(variant.items()))) if variant else ""


class AttemptStore:
    """The attempts table of the database at ``url`` (:mod:`lagrangelab.database`)."""

    def __init__(self, url: str):
        self.url = url
        self._engine: sa.Engine | None = None
        self._lock = threading.Lock()

    @property
    def engine(self) -> sa.Engine:
        with self._lock:
            if self._engine is None:
                self._engine = open_database(self.url)
            return self._engine

    def close(self) -> None:
        with self._lock:
            if self._engine is not None:
                self._engine.dispose()
                self._engine = None

    def record(
        self,
        exercise_id: str,
        student: str,
        answer: str,
        reply: Mapping[str, Any],
        *,
        fmt: str = "text",
        when: datetime | None = None,
        variant: Mapping[str, float] | None = None,
    ) -> None:
        """Store one check: ``reply`` is the check's reply (status, score, feedback, …),
        ``variant`` the numbers of the student's variant it was checked against."""
        row = {
            "created_at": when or datetime.now(UTC),
            "exercise_id": exercise_id,
            "student": student or "",
            "answer": answer,
            "format": fmt,
            "status": reply["status"],
            "score": float(reply.get("score") or 0.0),
            "diagnosis": reply.get("diagnosis") or "",
            "feedback": reply.get("feedback") or "",
            "variant": variant_text(variant),
        }
        with self.engine.begin() as conn:
            conn.execute(attempts.insert(), row)

    # --- the seeds of the variants ---------------------------------------------------------
    def seed_of(self, course: str, student: str = "") -> str | None:
        """The stored seed of ``course`` (``student = ""``) or of one of its students;
        ``None`` when nobody re-seeded it."""
        s = variant_seeds.c
        query = sa.select(s.seed).where(s.course == course, s.student == student)
        with self.engine.connect() as conn:
            return conn.execute(query).scalar()

    def reseed(self, course: str, student: str = "") -> str:
        """Draw a new seed for ``course`` (every student's variants change) or for one
        ``student`` of it (only theirs); the new seed."""
        seed = secrets.token_hex(8)
        s = variant_seeds.c
        with self.engine.begin() as conn:
            conn.execute(variant_seeds.delete().where(s.course == course, s.student == student))
            conn.execute(
                variant_seeds.insert(),
                {
                    "course": course,
                    "student": student,
                    "seed": seed,
                    "updated_at": datetime.now(UTC),
                },
            )
        return seed

    def variants(self) -> list[dict[str, Any]]:
        """Each student's variant of each exercise with variants, as their latest attempt
        was checked against: ``[{exercise_id, student, variant, attempts}]`` by exercise,
        then student (``student`` as :func:`shown_name` shows it; ``variant`` the dict)."""
        t = attempts.c
        latest = (
            sa.select(
                t.exercise_id,
                t.student,
                sa.func.max(t.id).label("last"),
                sa.func.count().label("attempts"),
            )
            .where(t.variant != "")
            .group_by(t.exercise_id, t.student)
            .subquery()
        )
        query = (
            sa.select(latest.c.exercise_id, latest.c.student, latest.c.attempts, t.variant)
            .join(attempts, attempts.c.id == latest.c.last)
            .order_by(latest.c.exercise_id, latest.c.student)
        )
        with self.engine.connect() as conn:
            rows = conn.execute(query).mappings().all()
        return [
            {
                "exercise_id": r["exercise_id"],
                "student": r["student"],
                "shown": shown_name(r["student"]),
                "variant": json.loads(r["variant"]),
                "attempts": int(r["attempts"]),
            }
            for r in rows
        ]

    def summary(self) -> list[dict[str, Any]]:
        """Per exercise (by id): attempts, distinct students, correct attempts, success
        rate (correct / attempts), mean score, students who solved it, and the
        ``TOP_FEEDBACK`` most common feedback messages of the attempts that were not
        correct."""
        t = attempts.c
        correct = sa.case((t.status == "correct", 1), else_=0)
        named = sa.case((t.student != "", t.student), else_=None)
        solved = sa.case((t.status == "correct", named), else_=None)
        per_exercise = (
            sa.select(
                t.exercise_id,
                sa.func.count().label("attempts"),
                sa.func.count(sa.distinct(named)).label("students"),
                sa.func.sum(correct).label("correct"),
                sa.func.avg(t.score).label("mean_score"),
                sa.func.count(sa.distinct(solved)).label("solved_by"),
                sa.func.max(t.created_at).label("last_attempt"),
            )
            .group_by(t.exercise_id)
            .order_by(t.exercise_id)
        )
        feedback = (
            sa.select(t.exercise_id, t.feedback, sa.func.count().label("count"))
            .where(t.status != "correct")
            .group_by(t.exercise_id, t.feedback)
            .order_by(t.exercise_id, sa.func.count().desc(), t.feedback)
        )
        with self.engine.connect() as conn:
            rows = conn.execute(per_exercise).mappings().all()
            common: dict[str, list[dict[str, Any]]] = {}
            for r in conn.execute(feedback).mappings():
                top = common.setdefault(r["exercise_id"], [])
                if len(top) < TOP_FEEDBACK:
                    top.append({"feedback": r["feedback"], "count": int(r["count"])})
        out = []
        for r in rows:
            n = int(r["attempts"])
            last = r["last_attempt"]
            if last is not None and last.tzinfo is None:  # SQLite keeps no time zone
                last = last.replace(tzinfo=UTC)
            out.append(
                {
                    "exercise_id": r["exercise_id"],
                    "attempts": n,
                    "students": int(r["students"]),
                    "correct": int(r["correct"] or 0),
                    "success_rate": round(int(r["correct"] or 0) / n, 4) if n else 0.0,
                    "mean_score": round(float(r["mean_score"] or 0.0), 4),
                    "solved_by": int(r["solved_by"]),
                    "last_attempt": last.isoformat() if last is not None else None,
                    "common_feedback": common.get(r["exercise_id"], []),
                }
            )
        return out

    def count(self) -> int:
        with self.engine.connect() as conn:
            return int(conn.execute(sa.select(sa.func.count()).select_from(attempts)).scalar())

    def csv_lines(self, *, batch: int = 500) -> Iterator[str]:
        """The attempts as CSV text, header first, oldest first, a few lines at a time."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\r\n")

        def flush() -> str:
            text = buf.getvalue()
            buf.seek(0)
            buf.truncate()
            return text

        writer.writerow(CSV_COLUMNS)
        yield flush()
        t = attempts.c
        query = sa.select(
            t.created_at,
            t.exercise_id,
            t.student,
            t.status,
            t.score,
            t.diagnosis,
            t.feedback,
            t.answer,
            t.format,
            t.variant,
        ).order_by(t.id)
        with self.engine.connect() as conn:
            result = conn.execution_options(yield_per=batch).execute(query)
            for rows in result.partitions():
                for row in rows:
                    when = row[0]
                    if when.tzinfo is None:
                        when = when.replace(tzinfo=UTC)
                    cells = [row[1], shown_name(row[2]), *row[3:]]
                    writer.writerow([when.isoformat(), *(_csv_cell(v) for v in cells)])
                yield flush()
