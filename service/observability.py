"""Request ids, structured JSON logs and the per-request access log and metrics.

:class:`RequestContext` is the outermost ASGI middleware: it takes the
request's ``X-Request-ID`` (when it is 1..128 characters of ``A-Z a-z 0-9 . _
: -``) or makes one (32 hex digits), puts it in a context variable for every
log line written while the request is served (also from the solver threads:
the thread pool copies the context), sends it back as ``X-Request-ID`` on
every answer (errors and refusals of the outer middlewares included), writes
one access-log line (logger ``smoothpath.access``, level INFO) and counts the
answer in the request metrics.

:class:`JsonFormatter` writes one JSON object per line: ``time`` (UTC, ISO
8601), ``level``, ``logger``, ``message``, ``request_id`` when there is one,
the access fields (``method``, ``path``, ``route``, ``status``,
``duration_ms``, ``client``) and ``exception`` (the traceback, for the log
only: no answer ever holds one).
"""

from __future__ import annotations

import copy
import datetime as _dt
import json
import logging
import os
import re
import time
from contextvars import ContextVar
from typing import Any

import orjson

from . import metrics
from .errors import error_body
from .limits import SOLVER_PATHS, send_error

__all__ = ["REQUEST_ID", "JsonFormatter", "RequestContext", "current_request_id", "log_config"]

REQUEST_ID: ContextVar[str | None] = ContextVar("smoothpath_request_id", default=None)
REQUEST_ID_HEADER = b"x-request-id"
_VALID_ID = re.compile(r"[A-Za-z0-9._:\-]{1,128}")
_ACCESS_FIELDS = ("method", "path", "route", "status", "duration_ms", "client")

access_logger = logging.getLogger("smoothpath.access")


def current_request_id() -> str | None:
    return REQUEST_ID.get()


class JsonFormatter(logging.Formatter):
    """One JSON object per log line (see the module docstring)."""

    def format(self, record: logging.LogRecord) -> str:
        entry: dict[str, Any] = {
            "time": _dt.datetime.fromtimestamp(record.created, _dt.UTC).isoformat(timespec="milliseconds"),
            "level": record.levelname.lower(),
            "logger": record.name,
            "message": record.getMessage(),
        }
        request_id = getattr(record, "request_id", None) or REQUEST_ID.get()
        if request_id:
            entry["request_id"] = request_id
        for key in _ACCESS_FIELDS:
            value = getattr(record, key, None)
            if value is not None:
                entry[key] = value
        if record.exc_info:
            entry["exception"] = self.formatException(record.exc_info)
        try:
            return orjson.dumps(entry, default=str).decode()
        except TypeError:  # e.g. an int beyond 64 bits in an extra field: the standard library takes anything
            return json.dumps(entry, default=str)


def log_config(level: str, fmt: str = "json") -> dict[str, Any]:
    """uvicorn's logging set-up with the service's loggers; ``fmt`` ``json`` (one object a line) or ``text``."""
    from uvicorn.config import LOGGING_CONFIG

    config = copy.deepcopy(LOGGING_CONFIG)
    if fmt == "json":
        for name in config["formatters"]:
            config["formatters"][name] = {"()": "smoothpath.service.observability.JsonFormatter"}
    python_level = "DEBUG" if level == "trace" else level.upper()
    config["loggers"]["smoothpath"] = {"handlers": ["default"], "level": python_level, "propagate": False}
    return config


def _route_label(scope: dict) -> str:
    """The route template of the request (``/plan``), its mount (``/web``, ``/docs-assets``: a mounted
    app's files, whose match sets the endpoint and extends ``root_path`` by the mount's path), or
    ``unmatched``."""
    route = scope.get("route")
    path = getattr(route, "path", None)
    if isinstance(path, str) and path:
        return path
    if "endpoint" in scope:  # a Mount matched: root_path is the app's own (app_root_path) and the mount's
        mount = str(scope.get("root_path", ""))[len(str(scope.get("app_root_path", ""))) :]
        if mount:
            return mount
    return "unmatched"


class RequestContext:
    """Request id, access log and request metrics for every HTTP request (see the module docstring)."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        request_id = None
        for name, value in scope.get("headers", ()):
            if name == REQUEST_ID_HEADER:
                candidate = value.decode("latin-1")
                if _VALID_ID.fullmatch(candidate):
                    request_id = candidate
                break
        if request_id is None:
            request_id = os.urandom(16).hex()  # 32 hex digits, as uuid4().hex without building a UUID
        token = REQUEST_ID.set(request_id)
        raw_id = request_id.encode("latin-1")
        status = 500
        started = False
        t0 = time.perf_counter()

        async def send_with_id(message: dict) -> None:
            nonlocal status, started
            if message["type"] == "http.response.start":
                status, started = message["status"], True
                headers = [(k, v) for k, v in message.get("headers", ()) if k.lower() != REQUEST_ID_HEADER]
                headers.append((REQUEST_ID_HEADER, raw_id))
                message = {**message, "headers": headers}
            await send(message)

        try:
            await self.app(scope, receive, send_with_id)
        except Exception as exc:
            if started:
                raise
            # A bug that no handler caught: log it (traceback, request, id) and answer in the error
            # shape, with the request id, instead of leaving it to Starlette's outermost handler.
            _log_unhandled(scope, exc)
            await send_error(send_with_id, 500, error_body("internal_error", "internal error"))
        finally:
            seconds = time.perf_counter() - t0
            route = _route_label(scope)
            method = scope.get("method", "")
            metrics.observe_request(route, method, status, seconds)
            if scope.get("path") in SOLVER_PATHS:
                app = scope.get("app")
                metrics.sync_cache(getattr(getattr(app, "state", None), "cache", None))
            if access_logger.isEnabledFor(logging.INFO):  # the line's fields are built only when it is written
                client = scope.get("client")
                access_logger.info(
                    "%s %s %d %.1f ms",
                    method,
                    scope.get("path", ""),
                    status,
                    seconds * 1e3,
                    extra={
                        "request_id": request_id,
                        "method": method,
                        "path": scope.get("path", ""),
                        "route": route,
                        "status": status,
                        "duration_ms": round(seconds * 1e3, 3),
                        "client": f"{client[0]}:{client[1]}" if client else None,
                    },
                )
        REQUEST_ID.reset(token)  # (after a re-raised error the task ends with it anyway)


def _log_unhandled(scope: dict, exc: Exception) -> None:
    from starlette.requests import Request

    from .errors import _remembered_request

    logging.getLogger("smoothpath.service").error(
        "unhandled %s on %s %s; request=%s",
        type(exc).__name__,
        scope.get("method"),
        scope.get("path"),
        _remembered_request(Request(scope)),
        exc_info=exc,
    )
