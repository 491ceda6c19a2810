"""Requests and answers of ``/api/systems/{id}/identify``: an excitation experiment and
the least-squares estimate of θ."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import Coordinates, Params, integer, real

MAX_DURATION = 30.0
MAX_SAMPLES = 3000
MAX_POINTS = 600
"""Samples of the time series returned for plotting (the fit uses all of them)."""


Duration = real(1.0, MAX_DURATION, "s")
Rate = real(20.0, 200.0, "Hz")
Noise = real(0.0, 0.5)
Seed = integer(0, 2**31 - 1)
Amplitude = real(0.05, 1.5, "rad or m")


class IdentifyIn(BaseModel):
    """The experiment (duration, excitation) and the measurement noise."""

    model_config = ConfigDict(extra="forbid")
    params: Params | None = Field(
        None, description="the arm's true parameters; missing ones take their defaults"
    )
    form: str = Field("base", description="which θ: base, monomials or a regressor form name")
    duration: Duration = Field(10.0, description="seconds, 1 … 30")
    rate: Rate = Field(100.0, description="samples per second, 20 … 200")
    noise: Noise = Field(0.0, description="noise σ as a fraction of the channel's RMS, 0 … 0.5")
    channel: Literal["tau", "q", "qd", "qdd"] = Field(
        "tau", description="the measured channel the noise is added to"
    )
    seed: Seed = Field(0, description="seed of the noise")
    amplitude: Amplitude = Field(
        0.5, description="motion the excitation aims at (rad or m), 0.05 … 1.5"
    )
    q_star: Coordinates | None = Field(None, description="the pose the experiment moves around")


class FormOut(BaseModel):
    name: str
    title: str
    size: int


class FormsOut(BaseModel):
    system: str
    forms: list[FormOut]


class ThetaOut(BaseModel):
    latex: str = Field(description="θ_j as an expression of the physical parameters")
    expr: str = Field(description="the same, sympy str()")
    true: float
    estimate: float
    std_error: float | None = Field(
        description="standard error from the residual (as if all noise were in τ); "
        "null when θ_j is not identifiable"
    )
    identifiable: bool


class IdentifyOut(BaseModel):
    system: str
    form: str
    title: str
    theta: list[ThetaOut]
    rank: int = Field(description="rank of the stacked regressor W")
    size: int = Field(description="number of θ_j")
    singular_values: list[float] = Field(
        description="of W with unit-norm columns, descending (zeros: unidentifiable directions)"
    )
    condition: float | None = Field(description="σ_max / σ_min of the identifiable part")
    residual_rms: float = Field(description="RMS of W θ̂ − τ̃")
    relative_residual: float = Field(description="‖W θ̂ − τ̃‖ / ‖τ̃‖")
    samples: int
    relations: list[str] = Field(
        description="LaTeX sentences: which physical products share a column of Y (the "
        "reason the base set merges them)"
    )
    t: list[float] = Field(description="times of the plotted samples (at most 600)")
    tau_measured: list[list[float]]
    tau_fit: list[list[float]]
    q: list[list[float]]
    latex: dict[str, str]
