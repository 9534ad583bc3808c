"""POST /plan without FastAPI's per-request machinery: the route's own function, the same answers.

Around a route, FastAPI spends more CPU than the solve of a plain /plan: routing through
the included routers, reading the body through ``Request``, parsing the
Content-Type with ``email.message``, three ``AsyncExitStack`` s, the dependency
solver, telemetry checks.  For POST /plan, the service's hot route, that is a
large share of the whole answer, so :class:`PlanFastPath` -- the innermost
middleware: request ids, access log, metrics, API keys, CORS, solver admission
and the body size limit all still apply -- does the same work directly when the
request is the plain case:

* ``POST /plan`` with no query string (``?format=...`` goes to FastAPI), no
  ``root_path``, a first ``Content-Type`` of exactly ``application/json``, and
  FastAPI's native telemetry not active for the request (no
  ``fastapi.telemetry`` in the scope: with it, FastAPI keeps its spans);
* a body that parses with ``json.loads`` and validates with
  ``PlanRequest.model_validate`` -- FastAPI's own two steps (``request.json()``,
  then the body field's validator in Python mode), so a body is accepted here
  exactly when FastAPI would accept it, as the same model.  The route's body
  (``service.geo_schemas.PlanBody``) validates every body without ``"frame":
  "wgs84"`` as that PlanRequest; a wgs84 request does not validate as one and
  goes to FastAPI.

Then the route function itself (:func:`service.routes.plan.plan`, the
APIRoute's endpoint) runs where its size allows.  A two-pose request of at most
SMOOTHPATH_PLAN_INLINE_SAMPLES samples by count (default 1000; the default count
is 200) runs in the event loop itself: it holds the loop for about 0.3-2 ms, and
handing it to a thread and back costs more than that is worth (the GIL changes
threads twice).  A
bigger two-pose request (more samples, or a step) runs in the worker's plan
threads (``app.state.plan_executor``, SMOOTHPATH_PLAN_THREADS, default 1), and
one with via points in the thread pool FastAPI would run it in
(``run_in_threadpool``: a route can take seconds and has its own slots), as one with
``obstacles`` or ``keep_in`` (docs/obstacles.md), so that
neither holds the event loop.  The plan threads take the requests in arrival order: with
FastAPI's pool of 40 threads the requests in flight share the GIL, which hands
it over every 5 ms in no particular order (the event loop waiting its turn
too), so every answer takes about as long as the slowest and cores sit idle.
``scope["route"]`` and
``scope["endpoint"]`` are set as the router sets them (logs and metrics label the
request ``/plan``), and an exception it raises is answered by the application's
handler for it, found as Starlette's ExceptionMiddleware finds it (one without a
handler propagates, as it does from the router).

Anything else -- another path or method, a query string, another content type, a
body that does not parse or validate -- goes to FastAPI, with the messages
already received replayed, so every error answer is FastAPI's own (the 422
details and all).  ``tests/service/test_fastpath.py`` compares both paths.

What each saves, measured by ``make special-paths`` (bench/special_paths.py: ``make load``'s
server, 2 workers, 32 connections, /plan with 200 samples; each path off in turn,
interleaved, medians of 3 rounds; 2026-12-20, the 2-core development machine, nothing else
running), each a setting that turns it off:

* the fast path (SMOOTHPATH_FAST_PATH=off): server CPU per /plan 1.81 ms on, 3.15 ms off
  (43 % saved);
* solving in the event loop (SMOOTHPATH_PLAN_INLINE_SAMPLES=0): 1.81 against 2.19 ms per
  /plan (17 %);
* the plan threads (SMOOTHPATH_PLAN_THREADS=0, with inline solving off, so that they take
  every two-pose plan): 734 against 497 /plan requests/s (32 %).
"""

from __future__ import annotations

import asyncio
import contextvars
import functools
import inspect
import json
from typing import Any

from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.requests import Request

from .schemas import DEFAULT_SAMPLE_COUNT

__all__ = ["PlanFastPath"]

_JSON = b"application/json"


class PlanFastPath:
    """The plain POST /plan straight to the route function (see the module docstring)."""

    def __init__(self, app: Any, route: Any, model: type[BaseModel]) -> None:
        self.app = app
        self.route = route  # the APIRoute of POST /plan (its endpoint is called)
        self.endpoint = route.endpoint
        self.model = model  # its body model (PlanRequest)
        self._handlers: tuple[dict, dict] | None = None
        _check_signature(route, model)

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if not plain_json_post(scope, "/plan"):
            await self.app(scope, receive, send)
            return
        messages, raw = await read_body(receive)
        body = None
        if raw is not None:
            try:
                body = self.model.model_validate(json.loads(raw))
            except Exception:  # invalid JSON or input (or JSON nested too deeply): FastAPI's answer
                body = None
        if body is None:
            await self.app(scope, _replay(messages, receive), send)
            return

        scope["endpoint"] = self.endpoint
        scope["route"] = self.route
        scope.setdefault("path_params", {})
        request = Request(scope, receive, send)
        try:
            response = await self._call(scope, body, request)
        except Exception as exc:
            handler = self._handler(scope, exc)
            if handler is None:
                raise
            response = (
                await handler(request, exc) if _is_async(handler) else await run_in_threadpool(handler, request, exc)
            )
            if response is None:
                return
        await response(scope, receive, send)

    async def _call(self, scope: dict, body: Any, request: Request) -> Any:
        """The route function: in the event loop for a small two-pose plan, else in a thread (the
        plan threads for two poses, FastAPI's pool for a route)."""
        state = scope["app"].state
        # routes and plans among obstacles can take seconds: FastAPI's pool, as for routes
        two_pose = not (body.waypoints or body.obstacles or body.keep_in is not None)
        if two_pose and _inline(body, state.settings.plan_inline_samples):
            return self.endpoint(body, request, None)
        executor = getattr(state, "plan_executor", None) if two_pose else None  # None: PLAN_THREADS=0
        if executor is not None:
            context = contextvars.copy_context()  # the request id of the log lines, as anyio copies it
            try:
                solving = asyncio.get_running_loop().run_in_executor(
                    executor, context.run, self.endpoint, body, request, None
                )
            except RuntimeError:  # shut down meanwhile (the server is stopping): the pool still takes it
                pass
            else:
                return await solving
        return await run_in_threadpool(self.endpoint, body, request, None)

    def _handler(self, scope: dict, exc: Exception) -> Any:
        """The handler Starlette's ExceptionMiddleware would call for ``exc`` (None: it propagates)."""
        if self._handlers is None:
            by_class: dict = {}
            by_status: dict = {}
            for key, handler in scope["app"].exception_handlers.items():
                if key in (500, Exception):
                    continue  # ServerErrorMiddleware's, outside the user middlewares
                (by_status if isinstance(key, int) else by_class)[key] = handler
            self._handlers = (by_class, by_status)
        by_class, by_status = self._handlers
        if isinstance(exc, HTTPException) and exc.status_code in by_status:
            return by_status[exc.status_code]
        for cls in type(exc).__mro__:
            if cls in by_class:
                return by_class[cls]
        return None


def plain_json_post(scope: dict, path: str) -> bool:
    """Whether the request is the plain case of a fast path: ``POST path`` over HTTP, no query
    string, no ``root_path``, FastAPI's telemetry not active, and a first ``Content-Type`` of
    exactly ``application/json``."""
    if (
        scope["type"] != "http"
        or scope["path"] != path
        or scope["method"] != "POST"
        or scope.get("query_string")
        or scope.get("root_path")
        or "fastapi.telemetry" in scope
    ):
        return False
    for name, value in scope["headers"]:
        if name == b"content-type":
            return value == _JSON
    return False


async def read_body(receive: Any) -> tuple[list[dict], bytes | None]:
    """The messages received and the body, read as ``Request.body()`` would (the body size limit
    outside counts a chunked one); the body is None when the client disconnected first (FastAPI
    then answers, from the replayed messages)."""
    messages: list[dict] = []
    chunks: list[bytes] = []
    while True:
        message = await receive()
        messages.append(message)
        if message["type"] != "http.request":
            return messages, None
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            break
    return messages, chunks[0] if len(chunks) == 1 else b"".join(chunks)


def _inline(body: Any, max_samples: int) -> bool:
    """Whether a two-pose plan is small enough to solve in the event loop: at most ``max_samples``
    samples by count (the default count included); a step gives a count known only once solved."""
    sampling = body.sampling
    if sampling is None:
        return DEFAULT_SAMPLE_COUNT <= max_samples
    return sampling.step is None and sampling.count is not None and sampling.count <= max_samples


def _replay(messages: list[dict], receive: Any) -> Any:
    """``receive`` that first gives back ``messages`` (already received), then the real ones."""
    pending = list(messages)

    async def replayed() -> dict:
        if pending:
            return pending.pop(0)
        return await receive()

    return replayed


def _is_async(handler: Any) -> bool:
    """As Starlette decides whether to await an exception handler or run it in the thread pool."""
    while isinstance(handler, functools.partial):
        handler = handler.func
    return inspect.iscoroutinefunction(handler) or inspect.iscoroutinefunction(getattr(handler, "__call__", None))  # noqa: B004 - its __call__ method, as Starlette inspects it


def _body_model(field_info: Any) -> Any:
    """The model a body parameter validates a plain (local) body as: its annotation, or for the
    /plan body (service.geo_schemas.PlanBody: wgs84 or local by ``frame``) the validator's
    ``local_model``, which it validates every body without ``"frame": "wgs84"`` as."""
    for meta in getattr(field_info, "metadata", ()):
        local_model = getattr(getattr(meta, "func", None), "local_model", None)
        if local_model is not None:
            return local_model
    return getattr(field_info, "annotation", None)


def _check_signature(route: Any, model: type[BaseModel]) -> None:
    """The fast path calls ``endpoint(body, request, None)``: refuse a route that FastAPI would give
    anything more (a dependency, a header, another parameter), so that no change of the route can be
    skipped silently here."""
    dependant = route.dependant
    found = {
        "body": [(p.name, _body_model(p.field_info)) for p in dependant.body_params],
        "query": [p.name for p in dependant.query_params],
        "other": [p.name for p in (*dependant.header_params, *dependant.cookie_params, *dependant.path_params)],
        "dependencies": len(dependant.dependencies) + len(getattr(route, "dependencies", ()) or ()),
        "request": dependant.request_param_name,
    }
    expected = {"body": [("body", model)], "query": ["output"], "other": [], "dependencies": 0, "request": "request"}
    if found != expected:
        raise RuntimeError(
            f"PlanFastPath: POST /plan no longer has the parameters it calls the route with "
            f"(found {found}, expected {expected}): update service/fastpath.py"
        )
