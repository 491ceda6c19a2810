"""Requests and answers of ``/api/exercises/…``: an answer to check or read, an author's
trial, the verdict, and the instructor's summary."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StringConstraints

from .common import real

MAX_ANSWER = 4000
"""Characters of an answer (or an author's expected answer); longer → 422."""
MAX_SYMBOLS = 30

Answer = Annotated[str, Field(max_length=MAX_ANSWER, description="the answer as typed")]
Format = Annotated[
    Literal["text", "latex"],
    Field(description="`text` (plain input) or `latex` (from the math field)"),
]
Student = Annotated[
    str,
    StringConstraints(strip_whitespace=True, max_length=100, pattern=r"^[^\x00-\x1f\x7f]*$"),
    Field(description="an anonymous per-browser id or the name the student typed"),
]
SymbolName = Annotated[str, StringConstraints(pattern=r"^[A-Za-z][A-Za-z0-9_]{0,39}$")]
SymbolBound = real(-1e6, 1e6)


class CheckIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    answer: Answer
    format: Format = "text"
    student: Student | None = None


class InterpretIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    answer: Answer
    format: Format = "text"
    student: Student | None = None


class AuthoringCheckIn(BaseModel):
    """An author trying an expected answer against a test answer."""

    model_config = ConfigDict(extra="forbid")
    expected: Answer = Field(examples=["m*g*l*cos(theta)"])
    answer: Answer = Field(examples=["m g l cos(theta)"])
    symbols: dict[SymbolName, tuple[SymbolBound, SymbolBound]] = Field(
        min_length=1,
        max_length=MAX_SYMBOLS,
        examples=[{"m": [0.5, 3], "g": [9, 10], "l": [0.2, 2], "theta": [-3, 3]}],
        description=f"every allowed symbol name → its sampling range [low, high] (at most "
        f"{MAX_SYMBOLS})",
    )
    format: Format = "text"


class ErrorSpan(BaseModel):
    """Where an answer could not be read: ``answer[start:end]`` (offsets in characters —
    Unicode code points — of the answer as sent; ``start == end`` is a place between two
    characters, e.g. the end of the answer when something is missing there)."""

    start: int = Field(ge=0, description="offset of the first character (0-based)")
    end: int = Field(ge=0, description="offset just past the last character")


class CheckOut(BaseModel):
    """The verdict on an answer."""

    status: Literal["correct", "incorrect", "invalid"]
    score: float = Field(ge=0, le=1, description="1 for correct; partial for some mistakes")
    feedback: str = Field(examples=["Check the sign: your answer is the negative of …"])
    feedback_html: str = Field(
        "",
        description="the feedback as HTML for the page: its `$…$` math as "
        '`<span class="math inline">`, an instructor\'s message as inline Markdown',
    )
    interpreted_latex: str | None = Field(description="how the answer was read (LaTeX)")
    diagnosis: str = Field(
        "",
        description="what the checker found: `sign`, `factor`, `missing-term`, `symbols`, "
        "`rule`, `parse`, … or why it did not finish: `timeout`, `memory`, `crash`, `busy`",
    )
    error_span: ErrorSpan | None = Field(
        None,
        description="for an answer that could not be read (`diagnosis: parse`): the part of "
        "it to highlight, `answer[start:end]`; null otherwise",
    )


class InterpretOut(BaseModel):
    """How the answer reads, or where it cannot be read."""

    ok: bool
    latex: str | None = None
    error: str | None = None
    column: int | None = Field(None, description="1-based column of the problem")
    error_span: ErrorSpan | None = Field(
        None, description="the part of the answer that could not be read, `answer[start:end]`"
    )


class FeedbackCount(BaseModel):
    feedback: str
    count: int


class ExerciseSummary(BaseModel):
    exercise_id: str
    attempts: int
    students: int = Field(description="distinct students (attempts without a name excluded)")
    correct: int = Field(description="correct attempts")
    success_rate: float = Field(description="correct attempts / attempts")
    mean_score: float
    solved_by: int = Field(description="distinct students with a correct attempt")
    last_attempt: str | None = Field(description="ISO 8601, UTC")
    common_feedback: list[FeedbackCount] = Field(
        description="the 3 most common feedback messages of the attempts that were not correct"
    )


class StudentVariant(BaseModel):
    """One student's variant of one exercise, as their latest attempt was checked."""

    exercise_id: str
    student: str = Field(description="as sent (what `POST /api/instructor/reseed` takes)")
    shown: str = Field(description="as the CSV shows it: a typed name marked (unverified)")
    variant: dict[str, float] = Field(description="the variant's value of each name")
    attempts: int


class SummaryOut(BaseModel):
    total_attempts: int
    exercises: list[ExerciseSummary]
    variants: list[StudentVariant] = Field(
        default_factory=list, description="each student's variant of the exercises with variants"
    )


class ReseedIn(BaseModel):
    """Whose variants to draw again: one student, or (no `student`) the whole course."""

    model_config = ConfigDict(extra="forbid")
    student: Student | None = None


class ReseedOut(BaseModel):
    scope: Literal["student", "course"]
    student: str | None = None
