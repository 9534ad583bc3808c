"""The service's one set of error handlers, and the error body they share.

Every error answer is a JSON object with a stable machine-readable ``code``
and a human ``message``; 422s also carry ``detail``, a list of
``{"type", "loc", "msg", ...}`` items in pydantic's style:

========================  ======  ==================  ==========================================
cause                     status  code                message
========================  ======  ==================  ==========================================
request validation        422     invalid_input       ``<field path>: <msg>`` (``; ``-joined)
core ``InvalidInput``     422     invalid_input       ``<field>: <msg>``
core ``SolverFailure``    500     solver_failure      fixed text (the request is logged)
other ``CoreError``       500     its ``code``        fixed text (logged)
not ready yet             503     not_ready           fixed text
HTTP errors (404, 405..)  status  not_found, ...      Starlette's detail
non-finite output         500     internal_error      ``internal error`` (logged)
anything else             500     internal_error      ``internal error``, never a stack trace
========================  ======  ==================  ==========================================
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from typing import Any

import orjson
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from core.errors import CoreError, InvalidInput, SolverFailure

from .responses import NonFiniteOutputError, StrictJSONResponse

__all__ = [
    "ServiceNotReady",
    "error_body",
    "field_path",
    "install_error_handlers",
    "remember_request",
]

logger = logging.getLogger("smoothpath.service")

_REQUEST_STATE_KEY = "smoothpath_request"
_LOCATION_ROOTS = ("body", "query", "path", "header", "cookie")
_HTTP_CODES = {
    400: "bad_request",
    404: "not_found",
    405: "method_not_allowed",
    406: "not_acceptable",
    413: "payload_too_large",
    415: "unsupported_media_type",
}


class ServiceNotReady(Exception):
    """A request needs the warm pose-table cache before start-up has built it."""


def error_body(code: str, message: str, detail: Any = None) -> dict[str, Any]:
    body: dict[str, Any] = {"code": code, "message": message}
    if detail is not None:
        body = {"detail": detail, **body}
    return body


def field_path(loc: Sequence[Any]) -> str:
    """``("body", "limits", "max_curvature")`` -> ``"limits.max_curvature"``."""
    parts = [str(part) for part in loc]
    if len(parts) > 1 and parts[0] in _LOCATION_ROOTS:
        parts = parts[1:]
    # A JSON decode error is located by character offset: name the body itself.
    if len(loc) == 2 and loc[0] == "body" and isinstance(loc[1], int):
        parts = ["body"]
    return ".".join(parts) or "body"


def remember_request(request: Request, payload: Any) -> None:
    """Keep the validated request so that a solver failure can be logged with it."""
    setattr(request.state, _REQUEST_STATE_KEY, payload)


def _remembered_request(request: Request) -> str | None:
    payload = getattr(request.state, _REQUEST_STATE_KEY, None)
    if payload is None:
        return None
    try:
        if hasattr(payload, "model_dump"):
            payload = payload.model_dump(mode="json", exclude_unset=True)
        return orjson.dumps(payload).decode()
    except Exception:  # logging must never fail the error path
        return repr(payload)


def _json_scalar(value: Any) -> Any:
    """A JSON-safe echo of an input value (non-finite floats as their names)."""
    if value is None or isinstance(value, (bool, str)):
        return value if not isinstance(value, str) or len(value) <= 200 else value[:200] + "..."
    if isinstance(value, int):
        return value if -(2**63) <= value < 2**64 else str(value)
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return None


def _ctx_value(value: Any) -> Any:
    echoed = _json_scalar(value)
    return str(value) if echoed is None and value is not None else echoed


def _clean_errors(errors: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    cleaned = []
    for error in errors:
        item: dict[str, Any] = {
            "type": str(error.get("type", "value_error")),
            "loc": [part if isinstance(part, int) else str(part) for part in error.get("loc", ())],
            "msg": str(error.get("msg", "")),
        }
        value = error.get("input")
        echoed = _json_scalar(value)
        if echoed is not None or value is None and "input" in error:
            item["input"] = echoed
        ctx = error.get("ctx")
        if ctx:
            item["ctx"] = {str(k): _ctx_value(v) for k, v in ctx.items()}
        cleaned.append(item)
    return cleaned


def _validation_message(errors: list[dict[str, Any]]) -> str:
    parts = []
    for error in errors:
        text = f"{field_path(error['loc'])}: {error['msg']}"
        if error["type"] == "json_invalid" and "ctx" in error and error["ctx"].get("error"):
            text += f" ({error['ctx']['error']})"
        parts.append(text)
    return "; ".join(parts) or "invalid input"


async def _request_validation(request: Request, exc: RequestValidationError) -> StrictJSONResponse:
    errors = _clean_errors(exc.errors())
    return StrictJSONResponse(error_body("invalid_input", _validation_message(errors), errors), status_code=422)


async def _invalid_input(request: Request, exc: InvalidInput) -> StrictJSONResponse:
    field = exc.field
    loc: list[Any] = ["body", *field.split(".")] if field else ["body"]
    message = f"{field}: {exc.message}" if field else str(exc.message)
    detail = [{"type": exc.code, "loc": loc, "msg": str(exc.message)}]
    return StrictJSONResponse(error_body(exc.code, message, detail), status_code=422)


async def _core_error(request: Request, exc: CoreError) -> StrictJSONResponse:
    # SolverFailure (and any CoreError that is not InvalidInput) is a bug in the
    # solver, never a property of the input: log it with the request that hit it.
    logger.error(
        "%s on %s %s: %s; request=%s",
        type(exc).__name__,
        request.method,
        request.url.path,
        exc,
        _remembered_request(request),
        exc_info=exc,
    )
    if isinstance(exc, SolverFailure):
        message = "the solver could not produce an answer that meets its accuracy checks; this is a bug and has been logged"
    else:
        message = "internal error"
    return StrictJSONResponse(error_body(getattr(exc, "code", "internal_error"), message), status_code=500)


async def _not_ready(request: Request, exc: ServiceNotReady) -> StrictJSONResponse:
    return StrictJSONResponse(
        error_body("not_ready", "the service is starting up; retry shortly"),
        status_code=503,
        headers={"Retry-After": "1"},
    )


async def _http_error(request: Request, exc: StarletteHTTPException) -> StrictJSONResponse:
    detail = exc.detail
    message = detail if isinstance(detail, str) else "http error"
    code = _HTTP_CODES.get(exc.status_code, "http_error")
    return StrictJSONResponse(
        error_body(code, message, detail if isinstance(detail, (str, list, dict)) else None),
        status_code=exc.status_code,
        headers=getattr(exc, "headers", None),
    )


async def _non_finite(request: Request, exc: NonFiniteOutputError) -> StrictJSONResponse:
    logger.error(
        "refused to send a non-finite value (%s) on %s %s; request=%s",
        exc.where,
        request.method,
        request.url.path,
        _remembered_request(request),
        exc_info=exc,
    )
    return StrictJSONResponse(error_body("internal_error", "internal error"), status_code=500)


async def _unhandled(request: Request, exc: Exception) -> StrictJSONResponse:
    # Starlette re-raises after this answer is sent so that the server logs the
    # traceback; here we only add the request that caused it.
    logger.error(
        "unhandled %s on %s %s; request=%s",
        type(exc).__name__,
        request.method,
        request.url.path,
        _remembered_request(request),
    )
    return StrictJSONResponse(error_body("internal_error", "internal error"), status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(RequestValidationError, _request_validation)  # type: ignore[arg-type]
    app.add_exception_handler(InvalidInput, _invalid_input)  # type: ignore[arg-type]
    app.add_exception_handler(SolverFailure, _core_error)  # type: ignore[arg-type]
    app.add_exception_handler(CoreError, _core_error)  # type: ignore[arg-type]
    app.add_exception_handler(ServiceNotReady, _not_ready)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, _http_error)  # type: ignore[arg-type]
    app.add_exception_handler(NonFiniteOutputError, _non_finite)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _unhandled)
