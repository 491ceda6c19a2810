"""Request and answer of ``/api/systems/{id}/action``: a true path, a sine perturbation
of it, and the action S[q + εδ] with its variations."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from .common import Coordinates, Params, Velocities, integer, real

MAX_COORDINATES = 3
MAX_DURATION = 10.0
MAX_MODES = 6
MAX_AMPLITUDE = 5.0
MAX_DISCRETE_DT = 0.1

Amplitude = real(-MAX_AMPLITUDE, MAX_AMPLITUDE, "the coordinate's unit")
MIN_DURATION = 0.01
Duration = real(MIN_DURATION, MAX_DURATION, "s")
EpsMax = real(0.0, 10.0, lo_open=True)
EpsSamples = integer(3, 201)
Intervals = integer(20, 2000)
DiscreteSteps = integer(0, 500)


class ActionIn(BaseModel):
    """The true motion (initial state, duration) and the shape of the perturbation."""

    model_config = ConfigDict(extra="forbid")
    params: Params | None = Field(
        None, description="parameter values by name; missing ones take their defaults"
    )
    q0: Coordinates = Field(description="initial coordinates of the true path")
    qd0: Velocities = Field(description="initial velocities of the true path")
    duration: Duration = Field(description="t_f in seconds, 0.01 ≤ t_f ≤ 10")
    amplitudes: list[list[Amplitude]] = Field(
        description="a_ik: one row per coordinate, one column per sine mode sin(kπt/t_f) "
        "(1 … 6 modes, |a| ≤ 5, in the coordinate's unit)",
        examples=[[[0.3, 0.0, 0.0]]],
    )
    eps_max: EpsMax = Field(1.0, description="ε runs over [−ε_max, ε_max], 0 < ε_max ≤ 10")
    eps_samples: EpsSamples = Field(41, description="values of ε, 3 … 201")
    intervals: Intervals = Field(400, description="Simpson intervals of the time integral (even)")
    discrete_steps: DiscreteSteps = Field(
        100,
        description="steps of the discrete check (midpoint and rk4 paths); 0 skips it",
    )


class DiscreteOut(BaseModel):
    integrator: str
    dt: float
    action: float = Field(description="S_d = Σ h L((q_k + q_{k+1})/2, (q_{k+1} − q_k)/h)")
    residual: float = Field(
        description="max |D₂L_d(q_{k−1}, q_k) + D₁L_d(q_k, q_{k+1})|: 0 on a path that makes "
        "the discrete action stationary"
    )
    momentum: float = Field(description="max |∂L/∂q̇| along the path (the residual's scale)")


class ActionLatex(BaseModel):
    lagrangian: str
    action: str
    perturbation: str
    first_variation: str
    second_variation: str
    discrete_lagrangian: str


class ActionOut(BaseModel):
    system: str
    coordinates: list[str]
    t: list[float]
    q: list[list[float]] = Field(description="the true path q(t), one row per sample")
    delta: list[list[float]] = Field(description="the perturbation δ(t), one row per sample")
    eps: list[float]
    S: list[float] = Field(description="S[q + εδ] for each ε")
    S0: float = Field(description="S along the true path")
    dS: float = Field(description="dS/dε at ε = 0 (first variation): 0 up to round-off")
    d2S: float = Field(description="d²S/dε² at ε = 0 (second variation along δ)")
    modes: int
    hessian: list[list[float]] = Field(
        description="Hessian of S in the amplitudes a_ik, ordered (coordinate, mode)"
    )
    eigenvalues: list[float] = Field(description="of the Hessian, ascending")
    lowest: list[list[float]] = Field(
        description="amplitudes (like `amplitudes`) of the eigenvector of the lowest "
        "eigenvalue, scaled to a largest entry of 1"
    )
    classification: str = Field(description="minimum | saddle | degenerate among these modes")
    negative: int = Field(description="independent perturbations (of these modes) that lower S")
    discrete: list[DiscreteOut]
    latex: ActionLatex
    warning: str | None = None
