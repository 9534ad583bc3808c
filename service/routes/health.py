"""Liveness (GET /health) and readiness (GET /ready)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from ..responses import StrictJSONResponse
from ..schemas import HealthResponse, NotReadyResponse, ReadyResponse

router = APIRouter(tags=["health"])


@router.get(
    "/health",
    response_model=HealthResponse,
    summary="Liveness",
    description="200 while the process serves requests; says nothing about the solver cache.",
)
async def health() -> StrictJSONResponse:
    return StrictJSONResponse({"status": "ok"})


@router.get(
    "/ready",
    response_model=ReadyResponse,
    summary="Readiness",
    description="200 with the pose-table cache statistics once start-up has warmed the cache, else 503.",
    responses={503: {"model": NotReadyResponse, "description": "Start-up has not finished."}},
)
async def ready(request: Request) -> StrictJSONResponse:
    state = request.app.state
    cache = getattr(state, "cache", None)
    if not getattr(state, "ready", False) or cache is None:
        return StrictJSONResponse({"status": "not_ready"}, status_code=503, headers={"Retry-After": "1"})
    stats = cache.stats()
    return StrictJSONResponse(
        {"status": "ready", **{key: int(stats[key]) for key in ("hits", "misses", "size", "maxsize")}}
    )
