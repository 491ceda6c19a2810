"""The probes and the metrics of an operator (Kubernetes, a load balancer, Prometheus).

* ``GET /healthz`` — the process is alive and its event loop answers (``200 {status:
  "ok"}``); it does nothing else, so a liveness probe never kills a busy worker;
* ``GET /readyz`` — ``200 {status: "ready"}`` when the worker may get students, else
  ``503 {status: "not ready", reasons: [...]}`` (:mod:`..services.health`);
* ``GET /metrics`` — Prometheus' text format (:mod:`..services.metrics`).

At the top of the site, not under ``/api``, and not in ``/docs``: they are the operator's,
not the pages'.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.responses import JSONResponse

from ..services import health
from ..services.metrics import CONTENT_TYPE_LATEST, AppMetrics

# not in the OpenAPI schema: the pages never call them (their types stay the API's)
router = APIRouter(tags=["operations"], include_in_schema=False)

NO_STORE = {"Cache-Control": "no-store"}


@router.get("/healthz", summary="Liveness: the process answers")
async def healthz() -> dict[str, Any]:
    return {"status": "ok"}


@router.get(
    "/readyz",
    summary="Readiness: derivations warm and the database reachable",
    responses={503: {"description": "not ready; `reasons` says why"}},
)
async def readyz(request: Request) -> JSONResponse:
    reasons = await health.not_ready(request.app)
    if reasons:
        body = {"status": "not ready", "reasons": reasons}
        return JSONResponse(body, status_code=503, headers=NO_STORE)
    return JSONResponse({"status": "ready"}, headers=NO_STORE)


@router.get("/metrics", summary="Prometheus metrics of this process")
def metrics(request: Request) -> Response:
    registry: AppMetrics = request.app.state.metrics
    return Response(registry.exposition(), media_type=CONTENT_TYPE_LATEST, headers=NO_STORE)
