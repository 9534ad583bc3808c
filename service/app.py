"""The FastAPI application: ``create_app(settings)``.

Start-up (lifespan) builds the pose-table cache, stores it on
``app.state.cache``, warms it for the configured shape
(:class:`~service.settings.WarmShape`) and only then sets
``app.state.ready = True`` (GET /ready turns 200).  A failing warm-up fails
start-up: a service that cannot solve its default shape must not come up.  It
also sets glibc's malloc thresholds for the worker (:mod:`service.allocator`).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import AsyncIterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI
from fastapi_offline import FastAPIOffline
from starlette.concurrency import run_in_threadpool

from . import __version__, metrics
from .allocator import set_malloc_thresholds
from .batch_fastpath import BatchFastPath
from .batch_schemas import BatchRequest
from .body_format import BodyFormat
from .errors import install_error_handlers
from .fastpath import PlanFastPath
from .head import HeadAsGet
from .limits import BodySizeLimit, SolverAdmission
from .observability import RequestContext
from .plan_schemas import PlanRequest
from .query_params import QueryParams
from .responses import StrictJSONResponse
from .routes import batch, health, page, plan, profile
from .routes import metrics as metrics_route
from .security import ApiKeyAuth, cors_options
from .settings import Settings, WarmShape, unknown_variables

__all__ = ["create_app"]

logger = logging.getLogger("smoothpath.service")
#: Where the scripts and styles of /docs and /redoc are served (fastapi-offline's files).
DOCS_ASSETS = "/docs-assets"

DESCRIPTION = (
    "Plans smooth, curvature-tunable paths for Dubins vehicles: curvature transitions of the form "
    "F(s) = a*tanh(c*tan(d*s + f)) + b tuned to bounds on curvature (1/m), its rate (1/m^2) and its "
    "acceleration (1/m^3). Lengths are in metres, angles in radians. Every number in every answer is "
    "finite. Every error is one JSON shape `{code, message, field, detail}`: a stable `code` (invalid_input, "
    "limit_exceeded, unauthorized, busy, over_budget, not_ready, solver_failure, internal_error, ...), a "
    "`message` that names the offending field, and `field`, its path (or null). Every answer carries an "
    "`X-Request-ID` header (the request's own, when it sends a valid one). Optional API keys: when the server "
    "has SMOOTHPATH_API_KEYS set, every route but GET /health, GET /ready and the planner page's static files "
    "(GET / and /web/...; the page asks for the key) needs `X-API-Key: <key>` or "
    "`Authorization: Bearer <key>` (else 401 unauthorized). The limits of each route are stated with its "
    "error answers."
)


def _warm(cache: Any, warm: WarmShape) -> None:
    from smoothpath.core.shapes.tuning import Limits, tune

    tuning = tune(Limits(warm.max_curvature, warm.max_curvature_rate, warm.max_curvature_accel), warm.c)
    cache.get(tuning)


@asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    from smoothpath.core.geometry.table_cache import PoseTableCache

    settings: Settings = app.state.settings
    # large numpy temporaries (a /plan/batch of thousands of items) stay on the heap (service.allocator)
    app.state.malloc_tuned = set_malloc_thresholds(settings.malloc_threshold_mb)
    cache = PoseTableCache(maxsize=settings.pose_table_cache_size)
    app.state.cache = cache
    # Two-pose POST /plan requests are solved by these threads, in arrival order (service.fastpath).
    executor = (
        ThreadPoolExecutor(max_workers=settings.plan_threads, thread_name_prefix="smoothpath-plan")
        if settings.plan_threads
        else None
    )  # 0: FastAPI's thread pool, as for routes
    app.state.plan_executor = executor
    await run_in_threadpool(_warm, cache, settings.warm)
    app.state.ready = True
    metrics.reap_dead_workers()  # a worker that replaces a dead one clears its live gauges
    metrics.sync_cache(cache)
    logger.info("smoothpath ready: pose-table cache warm (%s)", cache.stats())
    try:
        yield
    finally:
        app.state.ready = False
        app.state.plan_executor = None
        if executor is not None:
            executor.shutdown(wait=False)  # uvicorn has let the requests in flight finish


def create_app(settings: Settings | None = None) -> FastAPI:
    if settings is None:
        settings = Settings.from_env()
        for name, close in unknown_variables():
            hint = f"; did you mean {close}?" if close else ""
            logger.warning("ignoring %s: not a setting of the service (docs/operations.md#configuration)%s", name, hint)
    # FastAPIOffline: /docs (Swagger UI) and /redoc from the package's own copies of their scripts
    # (served under DOCS_ASSETS), not from a CDN, so that they work where the service has no
    # Internet access (a vehicle, a field site, a closed network), as the planner page does.
    app = FastAPIOffline(
        title="smoothpath",
        version=__version__,
        description=DESCRIPTION,
        default_response_class=StrictJSONResponse,
        lifespan=_lifespan,
        static_url=DOCS_ASSETS,
    )
    app.state.settings = settings
    app.state.cache = None
    app.state.plan_executor = None
    app.state.ready = False
    app.state.malloc_tuned = False
    app.state.route_slots = threading.BoundedSemaphore(settings.max_concurrent_routes)
    # Pure ASGI middlewares, the last added outermost: request id, access log and metrics; CORS;
    # the API key; solver admission; the body size limit; the body's media type and coding (service.body_format);
    # the solver routes' query parameters (service.query_params); the fast paths of POST /plan and /plan/batch;
    # HEAD answered as GET without the body.
    app.add_middleware(HeadAsGet)
    if settings.fast_path:
        app.add_middleware(PlanFastPath, route=plan.route(), model=PlanRequest)
        app.add_middleware(BatchFastPath, route=batch.route(), model=BatchRequest)
    app.add_middleware(QueryParams, routes=[*plan.router.routes, *batch.router.routes, *profile.router.routes])
    app.add_middleware(BodyFormat, max_bytes=settings.max_body_bytes)
    app.add_middleware(BodySizeLimit, max_bytes=settings.max_body_bytes)
    app.add_middleware(SolverAdmission, max_in_flight=settings.max_in_flight, on_change=metrics.set_in_flight)
    if settings.api_keys:
        app.add_middleware(ApiKeyAuth, keys=settings.api_keys)
    if settings.cors_origins:
        from starlette.middleware.cors import CORSMiddleware

        app.add_middleware(CORSMiddleware, **cors_options(settings.cors_origins))
    app.add_middleware(RequestContext)
    install_error_handlers(app)
    app.include_router(health.router)
    app.include_router(profile.router)
    app.include_router(plan.router)
    app.include_router(batch.router)
    app.include_router(metrics_route.router)
    page.install(app)  # GET / (the planner page) and its static files at /web
    return app
