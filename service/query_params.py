"""Query parameters of the solver routes: the ones a route declares, each at most once.

FastAPI reads the query parameters a route declares and passes over any other: ``POST
/plan/batch?format=columnar`` (the batch's format is the body's ``"format"`` field) answered the
list format, and ``/plan?fromat=svg`` JSON, with nothing to say the parameter went unread; and of a
parameter given twice (``?format=svg&format=json``) it took the last.  The bodies are strict
(unknown fields are refused, ``extra_forbidden``), and so are the query strings here:
:class:`QueryParams`, a pure ASGI middleware, answers a solver route's request (POST /plan,
/plan/batch, /profile) that names a parameter the route does not declare, or one it declares
more than once, with a 422 ``invalid_input`` in the one error shape, ``field`` the parameter's
name and ``detail`` as a body field's error has it (``loc`` ``["query", name]``).  The declared
names are read from the routes themselves (their FastAPI dependants, from the routers of
:mod:`service.routes`), so a parameter added to a route is accepted with it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterable
from typing import Any, get_args
from urllib.parse import parse_qsl

from fastapi.routing import APIRoute
from pydantic import BaseModel

from .errors import error_body
from .limits import SOLVER_PATHS, send_error

__all__ = ["QueryParams", "body_fields", "declared_query_params"]


def _by_path(
    routes: Iterable[Any], paths: Iterable[str], names_of: Callable[[APIRoute], Iterable[str]]
) -> dict[str, frozenset[str]]:
    """path -> the union of ``names_of(route)`` over the API routes at ``paths``."""
    wanted = set(paths)
    out: dict[str, set[str]] = {}
    for route in routes:
        if isinstance(route, APIRoute) and route.path in wanted:
            out.setdefault(route.path, set()).update(names_of(route))
    return {path: frozenset(names) for path, names in out.items()}


def declared_query_params(routes: Iterable[Any], paths: Iterable[str] = SOLVER_PATHS) -> dict[str, frozenset[str]]:
    """path -> the query parameters (as sent: their aliases) of the API routes at ``paths``."""
    return _by_path(routes, paths, lambda route: (p.alias for p in route.dependant.query_params))


def body_fields(routes: Iterable[Any], paths: Iterable[str] = SOLVER_PATHS) -> dict[str, frozenset[str]]:
    """path -> the top-level fields of the request bodies the API routes at ``paths`` take (of every
    model a body may be: /plan's is a local or a wgs84 request), to name a field sent in the query."""
    return _by_path(routes, paths, _body_field_names)


def _body_field_names(route: APIRoute) -> Iterable[str]:
    for param in route.dependant.body_params:
        info = param.field_info
        kinds = [info.annotation, *(getattr(m, "json_schema_input_type", None) for m in info.metadata)]
        for model in _models(kinds):
            yield from (f.alias or name for name, f in model.model_fields.items())


def _models(kinds: Iterable[Any]) -> Iterable[type[BaseModel]]:
    """The pydantic models among ``kinds`` and the types they are made of (unions, Annotated)."""
    for kind in kinds:
        if isinstance(kind, type) and issubclass(kind, BaseModel):
            yield kind
        elif kind is not None:
            yield from _models(get_args(kind))


def _refusal(
    path: str, name: str, value: str, count: int, declared: frozenset[str], fields: frozenset[str]
) -> dict[str, Any]:
    if count > 1:
        kind, msg, why = "invalid_input", f"Given {count} times; give it once", ""
    else:
        kind, msg = "extra_forbidden", "Extra inputs are not permitted"
        takes = ", ".join(sorted(declared)) or "none"
        why = f" (the query parameters of {path}: {takes}" + (
            f"; {name} is a field of the body)" if name in fields else ")"
        )
    detail = [{"type": kind, "loc": ["query", name], "msg": msg, "input": value}]
    return error_body("invalid_input", f"{name}: {msg}{why}", detail, name)


class QueryParams:
    """Refuse (422) a solver route's query parameter that the route does not declare, or gives twice."""

    def __init__(self, app: Any, routes: Iterable[Any]) -> None:
        self.app = app
        routes = list(routes)
        self.declared = declared_query_params(routes)
        self.fields = body_fields(routes)

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if (
            scope["type"] != "http"
            or not scope.get("query_string")
            or scope["path"] not in SOLVER_PATHS
            or scope["method"] != "POST"  # another method is a 405 (or CORS's preflight) as before
        ):
            await self.app(scope, receive, send)
            return
        path = scope["path"]
        declared = self.declared.get(path)
        if declared is None:  # not one of this app's routes (a 404 follows)
            await self.app(scope, receive, send)
            return
        pairs = [  # as Starlette reads them; a pair without a name (``?=x``, ``?&``) names nothing
            (name, value)
            for name, value in parse_qsl(scope["query_string"].decode("latin-1"), keep_blank_values=True)
            if name
        ]
        counts = Counter(name for name, _ in pairs)
        for name, value in pairs:
            if name not in declared or counts[name] > 1:
                refusal = _refusal(path, name, value, counts[name], declared, self.fields.get(path, frozenset()))
                await send_error(send, 422, refusal)
                return
        await self.app(scope, receive, send)
