"""Requests and answers of the PUMA 560 routes: the constants of Armstrong, Khatib and
Burdick's tables beside the engine's, and the gravity torques."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import CoordinateValue, Params, integer

MAX_POINTS = 721


class Driver(BaseModel):
    parameter: str
    engine: float
    akb: float
    effect: float = Field(
        description="change of the constant when only this parameter takes AKB's value"
    )


class ConstantOut(BaseModel):
    name: str = Field(examples=["I2"])
    latex: str = Field(examples=["I_{2}"])
    group: Literal["inertial", "motor", "gravitational"]
    printed: float = Field(description="Table A3 as the lecture prints it")
    uncertainty: float = Field(description="the printed ±")
    engine: float = Field(description="from the engine's (Corke's) link parameters")
    akb: float = Field(description="the same expression with AKB's own link data")
    difference: float = Field(description="engine − printed")
    verdict: Literal["agrees", "differs"]
    cause: str = Field(description="'', parameter set, motor inertia or not reproduced")
    explanation: str
    expression: str = Field(description="LaTeX: the constant in the engine's parameters")
    formula: str | None = Field(None, description="LaTeX: the lecture's printed formula")
    formula_value: float | None = Field(None, description="the printed formula, AKB's data")
    formula_fix: str | None = Field(
        None, description="a one-symbol change that makes the printed formula exact"
    )
    drivers: list[Driver]


class EntryOut(BaseModel):
    name: str
    latex: str


class CoriolisOut(BaseModel):
    label: str = Field(description="the transcript's label of the line (the OCR renumbered them)")
    entry: str = Field(examples=["b112"], description="the b_ijk the line is: nearest engine entry")
    distance: float = Field(description="‖printed line − engine b‖ / ‖printed line‖ (AKB's data)")
    runner_up: str = Field(description="the next-nearest entry")
    runner_up_distance: float
    term: str = Field(description="the printed term, as the transcript has it")
    factor: str = Field(description="LaTeX: the trigonometric product it multiplies")
    garbled: str = Field(description="why the factor is not the printed one ('' if it is)")
    printed: float
    printed_text: str = Field(description="the printed number as the transcript has it")
    rounding: float = Field(description="half a unit of the printed last digit")
    engine: float = Field(description="fitted from the engine's (Corke's) link data")
    akb: float = Field(description="fitted from AKB's own link data")
    verdict_engine: Literal["agrees", "differs"]
    verdict_akb: Literal["agrees", "differs"]
    left_out: float = Field(description="relative rms of b that the printed products miss")


class ConstantsOut(BaseModel):
    constants: list[ConstantOut]
    coriolis: list[CoriolisOut] = Field(
        description="Table A5's printed constants beside the engine's b_ijk"
    )
    coriolis_unread: list[str] = Field(description="what of Table A5 cannot be read")
    entries: list[EntryOut] = Field(description="the abbreviated entries that were matched")
    assumptions: list[str]
    equations: int = Field(description="coefficient equations matched with no residual")
    other_entries: dict[str, bool] = Field(
        description="the other entries of D: each a combination of the constants?"
    )
    implied_gravity: float = Field(description="g that Table A3's g1 implies with AKB's data")
    gravity: float = Field(description="g of the engine's parameter set")


Points = integer(2, MAX_POINTS)
Joint = integer(2, 3)


class GravityIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    q: list[CoordinateValue] = Field(description="the engine's joint angles q1…q6 (rad)")
    params: Params | None = None
    joint: Joint = Field(2, description="the joint swept for the plot, 2 or 3")
    points: Points = Field(181, description=f"samples of the sweep, 2 … {MAX_POINTS}")


class SweepOut(BaseModel):
    joint: int
    angle: list[float]
    engine: list[list[float]]
    abbreviated: list[list[float]]
    printed: list[list[float]]


class GravityOut(BaseModel):
    q: list[float]
    engine: list[float] = Field(description="g(q) of the engine (N m)")
    abbreviated: list[float] = Field(description="the abbreviated form, derived constants")
    printed: list[float] = Field(description="the abbreviated form, Table A3's constants")
    constants: dict[str, float] = Field(description="g1…g5 at these parameters")
    sweep: SweepOut
