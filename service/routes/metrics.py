"""GET /metrics: Prometheus text format (see :mod:`service.metrics`)."""

from __future__ import annotations

from fastapi import APIRouter, Request
from starlette.concurrency import run_in_threadpool
from starlette.responses import Response

from .. import metrics
from ..limits import UNAUTHORIZED
from ..schemas import ErrorResponse

router = APIRouter(tags=["health"])


@router.get(
    "/metrics",
    summary="Prometheus metrics",
    description=(
        "Prometheus text exposition format 0.0.4: `smoothpath_requests_total` and "
        "`smoothpath_request_duration_seconds` (histogram) by route template, method and status; "
        "`smoothpath_solve_duration_seconds` (histogram) by route; `smoothpath_pose_table_cache_hits_total`, "
        "`_misses_total`, `_size` and `_maxsize`; `smoothpath_solver_requests_in_flight`. With several workers "
        "the figures are summed over all of them. Needs the API key when keys are configured."
    ),
    response_class=Response,
    responses={
        200: {"description": "The metrics.", "content": {metrics.CONTENT_TYPE: {"schema": {"type": "string"}}}},
        401: {**UNAUTHORIZED, "model": ErrorResponse},
    },
)
async def get_metrics(request: Request) -> Response:
    metrics.sync_cache(getattr(request.app.state, "cache", None))
    body = await run_in_threadpool(metrics.render)  # reads the workers' files in multiprocess mode
    return Response(body, media_type=metrics.CONTENT_TYPE)
