"""``/api/systems``: the built-in systems and their derivations.

Listing and describing a system never derives anything (fast); the derivation runs in a
worker thread the first time it is asked for and is then served from memory.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from ...export import system_to_dict
from ..deps import DerivationsDep, SystemDep, load_available
from ..schemas import DerivationOut, ErrorOut, SystemOut

router = APIRouter(prefix="/systems", tags=["systems"])

NOT_FOUND = {404: {"model": ErrorOut, "description": "unknown system id"}}


@router.get("", response_model=list[SystemOut], summary="List the built-in systems")
def list_systems() -> list[dict[str, Any]]:
    """Every built-in system in the order of the course: coordinates, parameters, inputs."""
    return [system_to_dict(spec) for spec in load_available()]


@router.get(
    "/{system_id}", response_model=SystemOut, responses=NOT_FOUND, summary="Describe a system"
)
def get_system(spec: SystemDep) -> dict[str, Any]:
    """One system's coordinates, parameters (default and allowed range) and inputs."""
    return system_to_dict(spec)


@router.get(
    "/{system_id}/derivation",
    response_model=DerivationOut,
    responses=NOT_FOUND,
    summary="Derive the equations of motion",
)
async def get_derivation(spec: SystemDep, derivations: DerivationsDep) -> dict[str, Any]:
    """The Lagrangian derivation step by step, D, C, g, B, the Christoffel symbols, the
    regressor and the property checks (each result as LaTeX and as sympy text).

    The first request for a large system can take a while (it is derived and cached on
    disk); concurrent requests for the same system share that one derivation.
    """
    done = derivations.peek(spec)
    if done is not None:
        return done
    return await run_in_threadpool(derivations.get, spec)
