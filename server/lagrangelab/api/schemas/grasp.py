"""Requests and answers of ``/api/systems/{id}/grasp``: fingertip Jacobians, a pose with
joint torques, and whether the box is held."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import CoordinateValue, ForceValue, Params, real

MAX_TORQUE = 20.0


class FingerOut(BaseModel):
    name: str
    joints: list[str]
    tip: str = Field(description="LaTeX: p_i(q)")
    J: str = Field(description="LaTeX: J_i = ∂p_i/∂q_i")
    JT: str = Field(description="LaTeX: τ_i = J_iᵀ F_i")
    det: str
    F: str = Field(description="LaTeX: F_i = J_i^{-T} τ_i")


class GraspModelOut(BaseModel):
    fingers: list[FingerOut]
    balance: list[str] = Field(description="LaTeX: the conditions for holding the box")
    tolerance: float = Field(description="'balanced' within this fraction of the weight")


BoxMass = real(0.001, 10.0, "kg")
Friction = real(0.0, 2.0)
Squeeze = real(0.0, 100.0, "N")


class GraspIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    q: list[CoordinateValue] = Field(description="the pose, one angle per coordinate (rad)")
    tau: list[ForceValue] = Field(description="joint torques, one per coordinate (N m)")
    params: Params | None = None
    box_mass: BoxMass = Field(0.2, description="kg, 0.001 … 10")
    mu: Friction = Field(0.5, description="friction coefficient, 0 … 2")
    squeeze: Squeeze = Field(3.0, description="normal force (N) of the suggested balance, 0 … 100")


class Contact(BaseModel):
    normal: float = Field(description="F·n (N), > 0 when pressing")
    tangential: float = Field(description="F·t along the face (N)")
    limit: float = Field(description="μ F·n (N)")
    normal_dir: list[float]


class Balance(BaseModel):
    forces: list[list[float]]
    tau: list[float]
    squeeze_min: float | None = Field(
        description="least normal force that keeps both forces in their cones; null if none"
    )


class GraspOut(BaseModel):
    verdict: Literal["held", "slips", "accelerates"]
    reason: str
    tips: list[list[float]]
    jacobians: list[list[list[float]]]
    center: list[float]
    width: float
    weight: list[float]
    forces: list[list[float]] | None
    net: list[float] | None
    moment: float | None
    contacts: list[Contact] | None
    acceleration: list[float] | None
    notes: list[str]
    drawing: dict[str, Any]
    balance: Balance | None = Field(description="null when no box fits between the tips")
