"""``/api/systems``: the built-in systems and their derivations.

Listing and describing a system never derives anything (fast); the derivation runs in a
worker thread the first time it is asked for and is then served from memory.
``POST /api/systems/{id}/substitute {params?, digits?}`` puts parameter values into D, C,
g, B and the equations (LaTeX) and evaluates θ; parameters are checked as by
``/dynamics`` (422 naming the parameter and its range).
"""

from __future__ import annotations

import threading
from typing import Any

from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from ...export import substitute_to_dict, system_to_dict
from ...mechanics import Derivation, SystemSpec, derive
from ..deps import DerivationsDep, SystemDep, load_available
from ..schemas.common import ErrorOut
from ..schemas.systems import DerivationOut, SubstituteIn, SubstituteOut, SystemOut
from ..services.validation import check_params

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


_DERIVED: dict[str, Derivation] = {}
_DERIVED_LOCK = threading.Lock()


def _derivation(spec: SystemSpec) -> Derivation:
    """The sympy derivation of ``spec``, kept in memory (the disk cache loads it once)."""
    der = _DERIVED.get(spec.id)
    if der is None or der.spec is not spec:
        with _DERIVED_LOCK:
            der = _DERIVED.get(spec.id)
            if der is None or der.spec is not spec:
                der = derive(spec)
                _DERIVED[spec.id] = der
    return der


@router.post(
    "/{system_id}/substitute",
    response_model=SubstituteOut,
    responses={**NOT_FOUND, 422: {"description": "unknown parameter or value out of range"}},
    summary="Put parameter values into the equations",
)
def substitute(spec: SystemDep, body: SubstituteIn) -> dict[str, Any]:
    """D(q), C(q, q̇), g(q), B and the equations of motion with the parameter values put
    in (sympy ``xreplace``, no simplification), as LaTeX in the system's symbols, and θ of
    the regressor and of the base parameters evaluated. Entries of more than 600
    operations (``SUBSTITUTE_OPS``: the PUMA 560's D and C) are not substituted and
    ``notes`` says so. A few ms for the textbook systems; answers are cached per parameter set."""
    values = check_params(spec, body.params)
    return substitute_to_dict(_derivation(spec), values, digits=body.digits)
