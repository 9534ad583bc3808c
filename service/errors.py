"""The service's one set of error handlers, and the error body they share.

Every error answer is a JSON object ``{"code", "message", "field", "detail"}``
with a stable machine-readable ``code``, a human ``message`` (for input errors
it starts with the field path), ``field`` (the dotted path of the first
offending field, or null when none can be named) and ``detail`` (for 422s a
list of ``{"type", "loc", "msg", ...}`` items in pydantic's style, else null
or the HTTP error text).  No answer ever holds a stack trace or an internal
path: those go to the log, with the request that caused them.

========================  ======  ==================  ==========================================
cause                     status  code                message
========================  ======  ==================  ==========================================
request validation        422     invalid_input       ``<field path>: <msg>`` (``; ``-joined)
a server limit (caps)     422     limit_exceeded      ``<field path>: <msg>`` (``; ``-joined)
body over the size cap    413     limit_exceeded      ``body: ...`` (:mod:`service.limits`)
core ``InvalidInput``     422     invalid_input       ``<field>: <msg>``
core ``NoPath``           422     no_path             ``<field>: <what blocked it>``
core ``SolverFailure``    500     solver_failure      fixed text (the request is logged)
other ``CoreError``       500     its ``code``        fixed text (logged)
missing/wrong API key     401     unauthorized        fixed text (:mod:`service.security`)
solve over its budget     503     over_budget         the time taken and the budget
all solver slots busy     503     busy                fixed text, ``Retry-After``
not ready yet             503     not_ready           fixed text, ``Retry-After``
HTTP errors (404, 405..)  status  not_found, ...      Starlette's detail
non-finite output         500     internal_error      ``internal error`` (logged)
anything else             500     internal_error      ``internal error``, never a stack trace
========================  ======  ==================  ==========================================
"""

from __future__ import annotations

import decimal
import logging
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import orjson
from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from smoothpath.core.errors import CoreError, InvalidInput, SolverFailure

from .responses import NonFiniteOutputError, StrictJSONResponse

__all__ = [
    "LimitExceeded",
    "OverBudget",
    "ServiceBusy",
    "ServiceNotReady",
    "error_body",
    "error_code",
    "field_path",
    "install_error_handlers",
    "remember_request",
]

logger = logging.getLogger("smoothpath.service")

_REQUEST_STATE_KEY = "smoothpath_request"
_LOCATION_ROOTS = ("body", "query", "path", "header", "cookie")
#: The tags of the request models' tagged unions (the GeoJSON ``type`` of an obstacle,
#: service/obstacle_schemas.py and service/geo_schemas.py).  Pydantic puts the tag of the member
#: it validated into an error's ``loc`` (``["body", "obstacles", 0, "Polygon", "coordinates"]``),
#: a step that is no field of the request: it is left out of the answers' locations and paths.
UNION_TAGS = frozenset({"Polygon", "MultiPolygon"})
_HTTP_CODES = {
    400: "bad_request",
    404: "not_found",
    405: "method_not_allowed",
    406: "not_acceptable",
    413: "limit_exceeded",
    415: "unsupported_media_type",
}


#: Validation errors that are a server limit (a cap that protects the workers), not bad
#: input as such: (pydantic error type, field path).  A 422 whose errors are all limits
#: has the code ``limit_exceeded`` (so has one whose errors are of the type ``limit_exceeded``).
LIMIT_ERRORS = frozenset(
    {
        ("too_long", "items"),  # POST /plan/batch: MAX_BATCH_ITEMS
        ("too_long", "waypoints"),  # POST /plan: MAX_WAYPOINTS
        ("too_long", "obstacles"),  # POST /plan, /plan/batch: MAX_OBSTACLES
        ("less_than_equal", "family.count"),  # POST /profile: MAX_FAMILY_COUNT
    }
)


class ServiceNotReady(Exception):
    """A request needs the warm pose-table cache before start-up has built it."""


class LimitExceeded(InvalidInput):
    """The request is over a server limit (samples, waypoints, items, ...); names the field. 422."""

    code = "limit_exceeded"


def step_too_fine(length: float, least: float, max_samples: int) -> LimitExceeded:
    """The 422 of a ``sampling.step`` that gives more than ``max_samples`` samples on a path of
    ``length`` m: it names ``least`` (m), the least step the route accepts, rounded up to 6
    significant digits (the exact binary value rounded toward +infinity), so that the step the
    message suggests is one the server takes."""
    up = decimal.Context(prec=6, rounding=decimal.ROUND_CEILING).create_decimal(least)
    return LimitExceeded(
        "sampling.step",
        f"gives more than {max_samples} samples (the server's max_samples) on this {length:.6g} m path; "
        f"use a step of at least {float(up):.6g} m",
    )


class ServiceBusy(Exception):
    """Every solver slot of this worker is taken: 503 ``busy`` with ``Retry-After``."""

    def __init__(self, message: str, retry_after_s: int = 1) -> None:
        super().__init__(message)
        self.message = message
        self.retry_after_s = retry_after_s


class OverBudget(Exception):
    """The solve took longer than the per-request solve-time budget: 503 ``over_budget``."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


def error_body(code: str, message: str, detail: Any = None, field: str | None = None) -> dict[str, Any]:
    """The one error shape: ``{"code", "message", "field", "detail"}`` (``field``, ``detail`` may be null)."""
    return {"code": code, "message": message, "field": field, "detail": detail}


def error_code(errors: Sequence[dict[str, Any]]) -> str:
    """``limit_exceeded`` if every validation error is a server limit, else ``invalid_input``."""
    if errors and all(
        (error.get("type"), field_path(error.get("loc", ()))) in LIMIT_ERRORS or error.get("type") == "limit_exceeded"
        for error in errors
    ):
        return "limit_exceeded"
    return "invalid_input"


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


def _loc(loc: Sequence[Any]) -> list[Any]:
    """An error's location as the request names it: list indices as ints, other steps as strings,
    without the tag steps of tagged unions (UNION_TAGS, after a list index)."""
    out: list[Any] = []
    for part in loc:
        if isinstance(part, int):
            out.append(part)
        elif not (part in UNION_TAGS and out and isinstance(out[-1], int)):
            out.append(str(part))
    return out


#: pydantic's error types for a value that is not an object where one is expected, whose messages speak
#: of Python ("a valid dictionary or instance of Pose", "or object to extract fields from"): said in
#: JSON's terms instead (the type, and the schema's name in ``ctx.class_name``, stay).
_NOT_AN_OBJECT = frozenset({"model_type", "model_attributes_type", "dict_type"})
NOT_AN_OBJECT_MSG = "Input should be a JSON object"


def _clean_errors(errors: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    cleaned = []
    for error in errors:
        kind = str(error.get("type", "value_error"))
        item: dict[str, Any] = {
            "type": kind,
            "loc": _loc(error.get("loc", ())),
            "msg": NOT_AN_OBJECT_MSG if kind in _NOT_AN_OBJECT else str(error.get("msg", "")),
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
    field = field_path(errors[0]["loc"]) if errors else None
    return StrictJSONResponse(
        error_body(error_code(errors), _validation_message(errors), errors, field), status_code=422
    )


async def _invalid_input(request: Request, exc: InvalidInput) -> StrictJSONResponse:
    field = exc.field
    loc: list[Any] = ["body", *field.split(".")] if field else ["body"]
    message = f"{field}: {exc.message}" if field else str(exc.message)
    detail = [{"type": exc.code, "loc": loc, "msg": str(exc.message)}]
    return StrictJSONResponse(error_body(exc.code, message, detail, field or None), status_code=422)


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
        message = (
            "the solver could not produce an answer that meets its accuracy checks; this is a bug and has been logged"
        )
    else:
        message = "internal error"
    return StrictJSONResponse(error_body(getattr(exc, "code", "internal_error"), message), status_code=500)


async def _not_ready(request: Request, exc: ServiceNotReady) -> StrictJSONResponse:
    return StrictJSONResponse(
        error_body("not_ready", "the service is starting up; retry shortly"),
        status_code=503,
        headers={"Retry-After": "1"},
    )


async def _busy(request: Request, exc: ServiceBusy) -> StrictJSONResponse:
    return StrictJSONResponse(
        error_body("busy", exc.message), status_code=503, headers={"Retry-After": str(exc.retry_after_s)}
    )


async def _over_budget(request: Request, exc: OverBudget) -> StrictJSONResponse:
    logger.warning(
        "over budget on %s %s: %s; request=%s",
        request.method,
        request.url.path,
        exc.message,
        _remembered_request(request),
    )
    return StrictJSONResponse(error_body("over_budget", exc.message), status_code=503)


async def _http_error(request: Request, exc: StarletteHTTPException) -> StrictJSONResponse:
    detail = exc.detail
    message = detail if isinstance(detail, str) else "http error"
    code = _HTTP_CODES.get(exc.status_code, "http_error")
    return StrictJSONResponse(
        error_body(code, message, detail if isinstance(detail, str) else None, getattr(exc, "field", None)),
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
    app.add_exception_handler(ServiceBusy, _busy)  # type: ignore[arg-type]
    app.add_exception_handler(OverBudget, _over_budget)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, _http_error)  # type: ignore[arg-type]
    app.add_exception_handler(NonFiniteOutputError, _non_finite)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _unhandled)
