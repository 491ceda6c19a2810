"""Requests and answers of ``/api/systems/{id}/dynamics`` and ``/simulate``: a state in,
the numbers of the compiled equations (or a sampled motion) out."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import (
    AccelerationValue,
    Coordinates,
    ForceValue,
    Params,
    Velocities,
    integer,
    real,
)

MAX_DURATION = 60.0
MAX_DT = 0.05
MIN_DT = 1e-6
MAX_STEPS = 600_000
MAX_SAMPLES = 5000

Duration = real(0.0, MAX_DURATION, "s", lo_open=True)
PhysicsStep = real(MIN_DT, MAX_DT, "s")
Samples = integer(2, MAX_SAMPLES)


class DynamicsIn(BaseModel):
    """A state (q, q̇) and optionally q̈ (→ inverse dynamics) or τ (→ forward dynamics)."""

    model_config = ConfigDict(extra="forbid")
    params: Params | None = Field(
        None, description="parameter values by name; missing ones take their defaults"
    )
    q: Coordinates = Field(description="generalized coordinates, in the system's order")
    qd: Velocities = Field(description="generalized velocities")
    qdd: list[AccelerationValue] | None = Field(
        None, description="accelerations: returns τ (inverse dynamics)"
    )
    tau: list[ForceValue] | None = Field(
        None, description="generalized forces: returns q̈ (forward)"
    )


class DynamicsOut(BaseModel):
    mass_matrix: list[list[float]]
    coriolis_matrix: list[list[float]]
    gravity: list[float]
    input_matrix: list[list[float]]
    bias: list[float] = Field(description="C(q, q̇) q̇ + g(q)")
    kinetic_energy: float
    potential_energy: float
    tau: list[float] | None = None
    qdd: list[float] | None = None


class SimulateIn(BaseModel):
    """An initial state, a duration and the integrator and input to use."""

    model_config = ConfigDict(extra="forbid")
    params: Params | None = None
    q0: Coordinates
    qd0: Velocities
    duration: Duration = Field(description="seconds, 0 < duration ≤ 60")
    dt: PhysicsStep = Field(1e-3, description="physics step, 1e-6 ≤ dt ≤ 0.05 s")
    integrator: Literal["rk4", "midpoint", "rk45"] = Field(
        "rk4", description="rk4 (fixed step), midpoint (symplectic), rk45 (adaptive)"
    )
    input: dict[str, Any] | None = Field(
        None,
        description="{type: none|constant|step|ramp|sine|pd|pd_gravity|computed_torque|lqr, …}",
    )
    samples: Samples = Field(1000, description="returned samples, 2 … 5000")


class SimulateOut(BaseModel):
    t: list[float]
    q: list[list[float]]
    qd: list[list[float]]
    kinetic_energy: list[float]
    potential_energy: list[float]
    power: list[float] = Field(description="input power τ·q̇")
    work: list[float] = Field(description="∫ power dt")
    u: list[list[float]] = Field(description="physical inputs applied")
    energy_drift: float = Field(description="max |E − E₀ − W| / max(|E₀|, max T)")
    integrator: str
    dt: float
    warning: str | None = None
