"""Answers of ``/api/lessons``: the course's list and one lesson's page data."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field


class LessonSummaryOut(BaseModel):
    slug: str
    title: str
    chapter: int
    chapter_title: str
    order: int
    system: str
    summary: str
    exercises: list[str] = Field(description="the ids of the lesson's exercises")
    broken: str | None = Field(description="null, or the error of a broken file: file:line: …")


class ExerciseSymbolOut(BaseModel):
    name: str
    latex: str


class ExerciseOut(BaseModel):
    id: str
    prompt: str = Field(description="HTML (math as .math spans for KaTeX)")
    answer_type: str = Field(description="expression, equation, vector or matrix")
    symbols: list[ExerciseSymbolOut]
    hints: list[str]
    solution: str
    motion: bool = Field(
        False, description="the answer is a piece of a model: POST …/motion can show it move"
    )
    variant: dict[str, float] = Field(
        default_factory=dict,
        description="the student's variant (`variants:`): each name's value, already shown "
        "in the prompt, hints and solution and used by the check; empty without variants",
    )
    motion_opens: bool = Field(
        False,
        description="the answer is an equation of motion or a q̈: the page opens the motion "
        "by itself after a wrong check",
    )


class NeighbourOut(BaseModel):
    slug: str
    title: str


class LessonOut(BaseModel):
    slug: str
    title: str
    chapter: int
    chapter_title: str
    order: int
    summary: str
    system: str
    objectives: list[str] = Field(description="HTML, one per objective")
    params: dict[str, float] | None = Field(
        description="the sliders' starting values: the lesson's, with the student's variant "
        "of its exercises (the first exercise naming a parameter sets it)"
    )
    q0: list[float] | None
    qd0: list[float] | None
    input: dict[str, Any] | None
    steps: list[str] | None = Field(description="derivation step ids to show; null: all")
    body: str = Field(
        description="HTML: math as <span class='math inline'> / <div class='math block'>, "
        "exercises as <div class='exercise' data-exercise='ID'>, comparisons as "
        "<figure class='compare'>, callouts as <aside class='callout try|note'>"
    )
    exercises: list[ExerciseOut]
    prev: NeighbourOut | None
    next: NeighbourOut | None
