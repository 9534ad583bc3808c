"""Limits that protect the workers: body size, solver admission, route slots, solve-time budget.

A worker is one uvicorn process: one event loop plus FastAPI's thread pool, in
which the CPU-bound routes (plain ``def``) run, so a solve never blocks the
event loop and GET /health keeps answering while the pool is busy.  The limits
keep the work queued in a worker bounded:

==========================  ====================================  ======================================
limit                       setting (default)                     over it
==========================  ====================================  ======================================
request body size           SMOOTHPATH_MAX_BODY_BYTES (4 MiB)     413 ``limit_exceeded``, field ``body``
solver requests admitted    SMOOTHPATH_MAX_IN_FLIGHT (64)         503 ``busy``, ``Retry-After: 1``
routes solved at once       SMOOTHPATH_MAX_CONCURRENT_ROUTES (2)  503 ``busy``, ``Retry-After: 2``
solve time of one request   SMOOTHPATH_SOLVE_BUDGET_S (10 s)      /plan, /profile: 503 ``over_budget``;
                                                                  /plan/batch: per-item ``limit_exceeded``
==========================  ====================================  ======================================

The caps on what one request may ask for (samples, via points, batch items,
family size) are checked where the request is validated; see the README's
"Limits and errors".

:class:`BodySizeLimit` and :class:`SolverAdmission` are pure ASGI middlewares:
they answer before the application reads (or the route is dispatched to the
thread pool), with the service's one error shape.  The solve-time budget is
cooperative: the solver is synchronous Python and cannot be interrupted, so a
batch stops solving items once the budget is used up, and a single /plan (or
/profile) is checked after its solve and before its samples are built.  What
bounds a single solve is the cap on its inputs (``max_waypoints``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import orjson
from fastapi import HTTPException

from .errors import OverBudget, ServiceBusy, error_body

__all__ = [
    "SOLVER_PATHS",
    "BodySizeLimit",
    "BodyTooLarge",
    "Budget",
    "SolverAdmission",
    "route_slot",
]

#: The routes that run the solver (POST only); the others (health, readiness, metrics,
#: documentation, the page) are never refused for load.
SOLVER_PATHS = frozenset({"/plan", "/plan/batch", "/profile"})


async def send_error(send: Any, status: int, body: dict[str, Any], headers: dict[str, str] | None = None) -> None:
    """Answer a raw ASGI request with the service's error shape."""
    content = orjson.dumps(body)
    raw = [(b"content-type", b"application/json"), (b"content-length", str(len(content)).encode())]
    raw += [(k.lower().encode("latin-1"), v.encode("latin-1")) for k, v in (headers or {}).items()]
    await send({"type": "http.response.start", "status": status, "headers": raw})
    await send({"type": "http.response.body", "body": content})


# ------------------------------------------------------------------ body size


class BodyTooLarge(HTTPException):
    """Raised from ``receive`` once the body has more bytes than the limit (FastAPI passes it through)."""

    def __init__(self, max_bytes: int) -> None:
        super().__init__(status_code=413, detail=_too_large_message(max_bytes))
        self.field = "body"


def _too_large_message(max_bytes: int) -> str:
    return (
        f"body: the request body is larger than the server's limit of {max_bytes} bytes "
        "(max_body_bytes); send fewer items or fewer via points per request"
    )


class BodySizeLimit:
    """413 ``limit_exceeded`` for a body over ``max_bytes``: by its Content-Length before the
    application runs, or, for a body without one (chunked), by counting bytes as they arrive.
    These are the bytes on the wire; a compressed body's inflated size is capped by
    :class:`service.body_format.BodyFormat`, inside this one."""

    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared, chunked = -1, False
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > self.max_bytes:
                    await self._refuse(send)
                    return
            elif name == b"transfer-encoding":
                chunked = True
        if declared >= 0 and not chunked:
            # The server reads exactly Content-Length bytes as the body (HTTP/1.1 framing): nothing to count.
            await self.app(scope, receive, send)
            return

        received = 0
        started = False

        async def counting_receive() -> dict:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise BodyTooLarge(self.max_bytes)
            return message

        async def watching_send(message: dict) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, watching_send)
        except BodyTooLarge:
            if started:
                raise
            await self._refuse(send)

    async def _refuse(self, send: Any) -> None:
        message = _too_large_message(self.max_bytes)
        await send_error(send, 413, error_body("limit_exceeded", message, message, "body"), {"connection": "close"})


# ------------------------------------------------------------------ admission


class SolverAdmission:
    """At most ``max_in_flight`` solver requests (``SOLVER_PATHS``) inside this worker at once.

    The count covers requests being solved and those waiting for a thread of the pool, so
    the queue of a worker is bounded: one more is answered at once with 503 ``busy`` and
    ``Retry-After: 1`` instead of waiting behind the others.  Runs in the event loop (one
    thread), so a plain counter is exact.  ``on_change(n)`` is told the new count.
    """

    def __init__(self, app: Any, max_in_flight: int, on_change: Any = None) -> None:
        self.app = app
        self.max_in_flight = max_in_flight
        self.in_flight = 0
        self.on_change = on_change

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("method") != "POST" or scope.get("path") not in SOLVER_PATHS:
            await self.app(scope, receive, send)
            return
        if self.in_flight >= self.max_in_flight:
            message = (
                f"all {self.max_in_flight} solver slots of this worker are taken (max_in_flight); "
                "retry after the Retry-After delay"
            )
            await send_error(send, 503, error_body("busy", message), {"retry-after": "1"})
            return
        self.in_flight += 1
        self._changed()
        try:
            await self.app(scope, receive, send)
        finally:
            self.in_flight -= 1
            self._changed()

    def _changed(self) -> None:
        if self.on_change is not None:
            self.on_change(self.in_flight)


# ------------------------------------------------------------------ routes and budget


@contextmanager
def route_slot(semaphore: threading.BoundedSemaphore, slots: int) -> Iterator[None]:
    """Hold one of the worker's route slots (routes through via points take seconds), or 503 ``busy``."""
    if not semaphore.acquire(blocking=False):
        raise ServiceBusy(
            f"all {slots} route slots of this worker are busy (max_concurrent_routes: routes through via "
            "points can take seconds); retry after the Retry-After delay, or send two-pose requests",
            retry_after_s=2,
        )
    try:
        yield
    finally:
        semaphore.release()


class Budget:
    """The solve-time budget of one request, from its creation (the start of the route's work).

    With a ``route``, :meth:`check` (or :meth:`record`) also puts the time taken into the
    solve-time histogram (``smoothpath_solve_duration_seconds``).
    """

    def __init__(self, seconds: float, route: str | None = None) -> None:
        self.seconds = seconds
        self.route = route
        self.t0 = time.perf_counter()

    def record(self) -> float:
        elapsed = self.elapsed_s
        if self.route is not None:
            from . import metrics

            metrics.observe_solve(self.route, elapsed)
        return elapsed

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.t0

    def expired(self) -> bool:
        return self.elapsed_s > self.seconds

    def check(self, what: str, advice: str = "Retry when the server is less loaded") -> None:
        """Raise :class:`OverBudget` (503 ``over_budget``) if the budget is used up; ``advice`` (a
        sentence: what the caller can do) ends the message."""
        elapsed = self.record()
        if elapsed > self.seconds:
            raise OverBudget(
                f"{what} took {elapsed:.3g} s, over the server's solve-time budget of {self.seconds:g} s "
                f"(solve_budget_s); the answer was not built. {advice}"
            )


# ------------------------------------------------------------------ OpenAPI

#: The 401 answer, on every route but the probes (GET /health, GET /ready).
UNAUTHORIZED: dict[str, Any] = {
    "model": "ErrorResponse",
    "description": (
        "`unauthorized`: the API key is missing or wrong (only when the server has SMOOTHPATH_API_KEYS "
        "set): send `X-API-Key: <key>` or `Authorization: Bearer <key>`."
    ),
}


def documented_errors(*, invalid: str, busy: str = "", over_budget: bool = True) -> dict[int | str, dict[str, Any]]:
    """The error answers of a solver route for its OpenAPI ``responses``, every limit stated."""
    from .schemas import ErrorResponse
    from .settings import Settings

    default = Settings()
    unauthorized = {**UNAUTHORIZED, "model": ErrorResponse}
    unavailable = [
        "`not_ready`: start-up has not finished warming the cache (Retry-After: 1)",
        f"`busy`: the worker already holds max_in_flight solver requests (SMOOTHPATH_MAX_IN_FLIGHT, "
        f"default {default.max_in_flight} per worker; Retry-After: 1)",
    ]
    if busy:
        unavailable.append(busy)
    if over_budget:
        unavailable.append(
            f"`over_budget`: the solve took longer than the solve-time budget (SMOOTHPATH_SOLVE_BUDGET_S, "
            f"default {default.solve_budget_s:g} s); the answer was not built"
        )
    return {
        400: {
            "model": ErrorResponse,
            "description": (
                "`bad_request`: the body could not be parsed at all (e.g. JSON nested too deeply, or a gzip or "
                "deflate body that does not inflate)."
            ),
        },
        401: unauthorized,
        413: {
            "model": ErrorResponse,
            "description": (
                f"`limit_exceeded`, field `body`: the body is larger than max_body_bytes (SMOOTHPATH_MAX_BODY_BYTES, "
                f"default {default.max_body_bytes} bytes), as sent or, compressed, once inflated."
            ),
        },
        415: {
            "model": ErrorResponse,
            "description": (
                "`unsupported_media_type`, field `body`: the body is not sent as JSON (a Content-Type other than "
                "application/json or application/*+json, or none), or it has a Content-Encoding other than one of "
                "gzip or deflate (which are inflated) or identity."
            ),
        },
        422: {"model": ErrorResponse, "description": invalid},
        500: {
            "model": ErrorResponse,
            "description": (
                "`solver_failure` or `internal_error`: a bug, logged with the request (never a stack trace in the "
                "answer)."
            ),
        },
        503: {"model": ErrorResponse, "description": "; ".join(unavailable) + "."},
    }
