"""Requests and answers of ``/api/sessions``: a live simulation's creation, changes and
state, and the ticker's counts."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from ...simulation.playback import MAX_SAMPLES
from ...simulation.session import MAX_SPEED, MIN_SPEED
from .common import Coordinates, Params, Velocities, real

Speed = real(MIN_SPEED, MAX_SPEED)
ResumeTime = real(0.0, 1e7, "s")
"""A rebuilt session's clock: any time a page can have reached (~4 months at speed 1)."""


class ResumeIn(BaseModel):
    """Where a rebuilt session carries on (the page's last state of the one it lost)."""

    model_config = ConfigDict(extra="forbid")
    t: ResumeTime = Field(description="simulated time, s")
    q: Coordinates = Field(description="coordinates")
    qd: Velocities = Field(description="velocities")


class SessionIn(BaseModel):
    """A new live simulation."""

    model_config = ConfigDict(extra="forbid")
    system: str = Field(description="a built-in system id (GET /api/systems)")
    params: Params | None = Field(None, description="parameters by name")
    q0: Coordinates | None = Field(None, description="initial coordinates (default: zeros)")
    qd0: Velocities | None = Field(None, description="initial velocities (default: zeros)")
    integrator: Literal["rk4", "midpoint", "rk45"] = Field(
        "rk4", description="rk4 (fixed 1 ms step), midpoint (symplectic), rk45 (adaptive)"
    )
    input: dict[str, Any] | None = Field(
        None, description="{type: none|constant|step|ramp|sine|pd|pd_gravity|…, …}"
    )
    running: bool = Field(True, description="start playing at once")
    speed: Speed = Field(1.0, description="time scale, 0.01 … 10")
    resume: ResumeIn | None = Field(
        None,
        description="carry on from this state and time instead of (q0, qd0), which stay "
        "the state a reset returns to: how a page rebuilds a session the server lost",
    )


class SessionPatch(BaseModel):
    """Changes to a live simulation; every field is optional."""

    model_config = ConfigDict(extra="forbid")
    params: Params | None = Field(None, description="parameters to change")
    input: dict[str, Any] | None = Field(
        None, description="the new input ({} or {type: none} removes it)"
    )
    q0: Coordinates | None = Field(None, description="new initial coordinates: restarts")
    qd0: Velocities | None = Field(None, description="new initial velocities: restarts")
    running: bool | None = Field(None, description="play (true) or pause (false)")
    reset: bool = Field(False, description="restart from the initial state")
    speed: Speed | None = Field(None, description="0.01 … 10")


class PlaybackClock(BaseModel):
    time: float = Field(description="the playback's time (s)")
    playing: bool
    duration: float = Field(description="the last sample's time (s)")


class SessionState(BaseModel):
    id: str
    system: str
    t: float = Field(description="simulated time, s")
    q: list[float]
    qd: list[float]
    u: list[float] = Field(description="physical inputs applied now")
    power: float | None = Field(description="input power P = τᵀ q̇, τ = B(q) u (W)")
    work: float | None = Field(
        description="work of the inputs since the last restart, W = ∫ P dt (J); "
        "E(t) − E(0) = W(t) up to the integrator's error"
    )
    kinetic_energy: float | None
    potential_energy: float | None
    running: bool
    warning: str | None
    speed: float
    frame: int = Field(description="counts changes of the state")
    params_version: int = Field(
        description="counts parameter changes: the energy jumps where it moves"
    )
    playback: PlaybackClock | None = Field(
        None, description="two computed motions the 3D view shows instead (PUT …/playback)"
    )
    el_residual: float | None = Field(
        None,
        description="|D q̈ + C q̇ + g − τ| along the running motion, q̈ from the "
        "integrator's velocities over the last frame (N m or N; null: not moving, or no "
        "natural form)",
    )
    el_scale: float | None = Field(
        None, description="the size of the terms the residual balances, |D q̈|+|C q̇|+|g|+|τ|"
    )
    params: dict[str, float]
    input: dict[str, Any] | None
    integrator: str
    q0: list[float]
    qd0: list[float]
    viewers: int = Field(description="3D views attached now")
    streams: int = Field(description="state streams attached now")
    scene_updates: int = Field(description="frames drawn in the 3D views so far")


class SessionCreated(SessionState):
    viewer_url: str = Field(description="the 3D view of this session (for an iframe)")
    stream_url: str = Field(description="websocket of the state at the display rate")


class TickerOut(BaseModel):
    sessions: int = Field(description="live sessions")
    frames: int = Field(description="display frames run since start")
    late: int = Field(description="frames that ended after their deadline")
    late_fraction: float
    mean_tick_ms: float = Field(description="mean time one frame of all sessions took")
    worst_tick_ms: float
    busy_seconds: float = Field(description="time the frames took, in all")
    cpu_seconds: float = Field(description="CPU time of the ticker's thread in them")
    recent_ms: dict[str, float] = Field(
        description="the last 10 s of frames: p50, p99 and max of their time (ms), and the "
        "CPU time of the slowest"
    )


PlaybackTime = real(0.0, 1e3, "s")


class PlaybackIn(BaseModel):
    """Two motions for the session's view to play back: the true one, and a student's
    answer as a translucent ghost beside it (``POST …/motion`` computed both)."""

    model_config = ConfigDict(extra="forbid")
    t: list[PlaybackTime] = Field(
        max_length=MAX_SAMPLES,
        description="sample times, strictly increasing (s)",
        examples=[[0.0, 0.5, 1.0]],
    )
    expected: list[Coordinates] = Field(
        max_length=MAX_SAMPLES,
        description="the true motion: q at each time",
        examples=[[[0.3], [0.6], [1.2]]],  # a pendulum (one coordinate) falling
    )
    answer: list[Coordinates | None] = Field(
        max_length=MAX_SAMPLES,
        description="the answer's motion: q at each time, or null",
        examples=[[[0.3], [0.2], None]],
    )
    time: PlaybackTime = Field(0.0, description="where the playback starts (s)")
    playing: bool = Field(True, description="whether it plays (else it waits at `time`)")


class PlaybackPatch(BaseModel):
    """The overlay's play/pause and time scrubber."""

    model_config = ConfigDict(extra="forbid")
    time: PlaybackTime | None = Field(None, description="go to this time (s)")
    playing: bool | None = Field(None, description="play or pause")


class PlaybackOut(PlaybackClock):
    ghosts: int = Field(description="3D views of the session showing the answer's ghost now")
