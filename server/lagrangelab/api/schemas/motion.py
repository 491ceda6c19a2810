"""Request and answer of ``/api/exercises/{id}/motion``: an answer that is a piece of a
model, moved beside the true system, and what differs."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from ...simulation import answer_motion as motion
from .common import real
from .exercises import (
    Answer,
    Format,
    Student,
)

START_LIMIT = 100.0
"""|q0| and |q̇0| a motion may start from (rad or m, rad/s or m/s)."""

Duration = real(0.0, motion.MAX_DURATION, "s", lo_open=True)
StartValue = real(-START_LIMIT, START_LIMIT, "rad or m")
StartRate = real(-START_LIMIT, START_LIMIT, "rad/s or m/s")


class MotionIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    answer: Answer = Field(
        examples=["m l^2 theta_ddot - m g l sin(theta) = -f l cos(theta)"]  # pendulum-eom
    )
    format: Format = "text"
    duration: Duration | None = Field(
        None, description=f"seconds of motion, in (0, {motion.MAX_DURATION:g}]; default 2 s"
    )
    q0: list[StartValue] | None = Field(
        None, max_length=50, description="start pose (default: the exercise's or lesson's)"
    )
    qd0: list[StartRate] | None = Field(
        None, max_length=50, description="start velocities (default: the exercise's or lesson's)"
    )
    student: Student | None = None


class MotionOfModel(BaseModel):
    model_config = ConfigDict(extra="allow")
    q: list[list[float] | None] = Field(
        description="q at each sample, in the order of `coordinates` (null after the answer's "
        "motion stopped)"
    )
    energy: list[float | None] = Field(
        description="the true system's T + V minus the inputs' work along this motion (J)"
    )


class Diagnosis(BaseModel):
    kind: str = Field(
        description="`same`, `parameters`, `restoring`, `equilibrium`, `mass-matrix`, "
        "`energy`, `stopped`, `divergence`, `input`, `velocity` or `hidden`"
    )
    message: str = Field(description="one plain sentence, with `$…$` math")
    message_html: str = Field("", description="the message with its math marked for KaTeX")


class MotionOut(BaseModel):
    model_config = ConfigDict(extra="allow")
    t: list[float] = Field(description="sample times (s)")
    coordinates: list[str]
    q0: list[float]
    qd0: list[float]
    input: list[float] = Field(description="the constant input both models moved with")
    expected: MotionOfModel
    answer: MotionOfModel
    diagnoses: list[Diagnosis]
    diverges_at: float | None = Field(
        description="first time |q_answer − q_true| exceeds 0.1 rad (or 10 % of the true "
        "motion's range of a length), or null"
    )
