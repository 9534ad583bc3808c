"""POST /plan/batch without FastAPI's body handling: orjson, the route's own function, the same answers.

FastAPI reads a JSON body with the ``json`` module (``Request.json()``) and
validates it with the body model.  For a batch of 10 000 items that is the
largest part of the request after the solve itself: about 140-190 ms to decode
the 2 MB body with ``json`` and the cyclic garbage collector running (its
collections scan the hundred thousand new containers again and again), and
35-50 ms to validate ``items``, whose every entry goes through the model's
per-item validator (a Python call that returns it unchanged: items are validated
by the route).  :class:`BatchFastPath` -- an innermost middleware beside
:class:`service.fastpath.PlanFastPath`: request ids, access log, metrics, API
keys, CORS, solver admission and the body size limit all still apply -- does
this instead when the request is the plain case:

* ``POST /plan/batch`` with no query string, no ``root_path``, a first
  ``Content-Type`` of exactly ``application/json`` and FastAPI's native
  telemetry not active for the request (as for the /plan fast path);
* a body whose every item is a valid two-pose request of the common form: decoded straight into
  columns by :func:`service.batch_decode.decode_batch` (the same columns, to the bit, without the
  dicts), the items kept raw behind :class:`service.batch_decode.DecodedItems`; otherwise
* a body that ``orjson.loads`` parses (strict JSON in UTF-8: what it refuses,
  e.g. ``NaN`` or UTF-16, goes to FastAPI) as ``json`` does -- so none with an
  integer of 19 digits or more (orjson reads one past 64 bits as a float, ``json``
  as an int: :func:`long_integer`) --, with the collector paused, into a
  JSON object that :func:`batch_body` accepts: exactly the constraints of
  :class:`service.batch_schemas.BatchRequest` (no other field; ``items`` a list of
  1..MAX_BATCH_ITEMS entries of any JSON value; ``format`` the string ``list`` or
  ``columnar``; ``samples`` a boolean), built with ``model_construct`` (the same
  model, the same fields set) without the per-item validator calls.

Then the route function (:func:`service.routes.batch.plan_batch`) runs in the
thread pool FastAPI would run it in (``run_in_threadpool``), the parsing too:
neither holds the event loop.  ``scope["route"]`` and ``scope["endpoint"]`` are set as the router
sets them, and an exception the route raises is answered by the application's
handler for it (:meth:`service.fastpath.PlanFastPath._handler`).  Anything else
goes to FastAPI with the messages already received replayed, so every error
answer is FastAPI's own.  ``tests/service/test_batch_fastpath.py`` compares both
paths (an app with ``fast_path`` off answers every request through FastAPI).

What it saves (SMOOTHPATH_FAST_PATH=off turns it off with the /plan fast path): 12 % of the
server CPU of ``make load``'s 100-item batches, 21.9 against 24.9 ms per call (``make
special-paths``, medians of 3 interleaved rounds, 2026-12-20, the 2-core development
machine); the share grows with the body, which the json module decodes item by item.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import orjson
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request

from .batch_decode import decode_batch
from .batch_schemas import MAX_BATCH_ITEMS
from .fastpath import PlanFastPath, _is_async, _replay, plain_json_post, read_body
from .gcpause import paused

__all__ = ["BatchFastPath", "batch_body", "long_integer"]

_PATH = "/plan/batch"
_FIELDS = frozenset(("items", "format", "samples"))
_FORMATS = ("list", "columnar")


#: Digits in a row from which orjson may read an integer otherwise than json (past 64 bits).
LONG_DIGITS = 19
#: bytes.translate table: digits to "0", the characters that may precede a digit of a fraction or
#: an exponent ("." "e" "E" "+") to ".", everything else (a minus sign too) to " ".
_CLASSES = bytes(48 if 48 <= b <= 57 else 46 if b in b".eE+" else 32 for b in range(256))
_INTEGER_PART = b" " + b"0" * LONG_DIGITS


def long_integer(raw: bytes) -> bool:
    """Whether the JSON text ``raw`` may hold an integer of LONG_DIGITS digits or more (one orjson
    would read as a float past 64 bits): a run of that many digits that is not the fraction or
    the exponent of a number, nor followed by one (a string holding such a run counts too).

    The characters are mapped to their classes (:data:`_CLASSES`, one C pass) and searched for a
    long run of digits after a character that is not part of a number's fraction or exponent (one
    substring search); only when one is found are the runs looked at one by one (a regular
    expression would backtrack through every digit of every number)."""
    text = raw.translate(_CLASSES)
    if _INTEGER_PART not in text and not text.startswith(_INTEGER_PART[1:]):
        return False
    u = np.frombuffer(text, dtype=np.uint8)
    digit = np.zeros(u.size + 2, dtype=bool)
    np.equal(u, 48, out=digit[1:-1])
    edges = np.flatnonzero(digit[1:] != digit[:-1])  # run starts, run ends, ...
    starts, ends = edges[0::2], edges[1::2]
    for i, j in zip(*(a[ends - starts >= LONG_DIGITS].tolist() for a in (starts, ends))):
        before = raw[i - 1 : i]
        if before == b"-":
            before = raw[i - 2 : i - 1]
        if before in (b".", b"e", b"E", b"+") or raw[j : j + 1] in (b".", b"e", b"E"):
            continue  # a fraction or an exponent, or followed by one
        return True
    return False


def batch_body(raw: bytes, model: type[BaseModel], pause_gc: bool = True) -> Any:
    """``model`` (BatchRequest) built from the JSON ``raw`` when orjson parses it and it meets the
    model's constraints (see the module docstring); None otherwise (FastAPI then answers).
    ``pause_gc``: the collector paused while parsing (SMOOTHPATH_GC_PAUSE)."""
    with paused(pause_gc):  # the items hold no cycles; collections would rescan them as they are made
        decoded = decode_batch(raw)  # the common form, all items valid: straight into columns
        if decoded is not None:
            fields, items = decoded
            return model.model_construct(items=items, **fields)
        if long_integer(raw):
            return None
        try:
            obj = orjson.loads(raw)
        except orjson.JSONDecodeError:
            return None
    if type(obj) is not dict or "items" not in obj or not _FIELDS.issuperset(obj):
        return None
    items = obj["items"]
    if type(items) is not list or not 1 <= len(items) <= MAX_BATCH_ITEMS:
        return None
    fmt = obj.get("format", "list")
    if type(fmt) is not str or fmt not in _FORMATS:
        return None
    if type(obj.get("samples", False)) is not bool:
        return None
    return model.model_construct(**obj)


class BatchFastPath(PlanFastPath):
    """The plain POST /plan/batch straight to the route function (see the module docstring)."""

    def __init__(self, app: Any, route: Any, model: type[BaseModel]) -> None:
        self.app = app
        self.route = route  # the APIRoute of POST /plan/batch
        self.endpoint = route.endpoint
        self.model = model  # its body model (BatchRequest)
        self._handlers = None
        _check_signature(route, model)

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if not plain_json_post(scope, _PATH):
            await self.app(scope, receive, send)
            return
        messages, raw = await read_body(receive)
        body = None
        if raw is not None:
            try:
                body = await run_in_threadpool(batch_body, raw, self.model, scope["app"].state.settings.gc_pause)
            except Exception:  # anything unexpected while parsing: FastAPI's answer
                body = None
        if body is None:
            await self.app(scope, _replay(messages, receive), send)
            return

        scope["endpoint"] = self.endpoint
        scope["route"] = self.route
        scope.setdefault("path_params", {})
        request = Request(scope, receive, send)
        try:
            response = await run_in_threadpool(self.endpoint, body, request)
        except Exception as exc:
            handler = self._handler(scope, exc)
            if handler is None:
                raise
            if _is_async(handler):
                response = await handler(request, exc)
            else:
                response = await run_in_threadpool(handler, request, exc)
            if response is None:
                return
        await response(scope, receive, send)


def _check_signature(route: Any, model: type[BaseModel]) -> None:
    """The fast path calls ``endpoint(body, request)``: refuse a route that FastAPI would give
    anything more (a dependency, a header, a query parameter)."""
    dependant = route.dependant
    found = {
        "body": [
            (p.name, p.field_info.annotation if hasattr(p.field_info, "annotation") else None)
            for p in dependant.body_params
        ],
        "query": [p.name for p in dependant.query_params],
        "other": [p.name for p in (*dependant.header_params, *dependant.cookie_params, *dependant.path_params)],
        "dependencies": len(dependant.dependencies) + len(getattr(route, "dependencies", ()) or ()),
        "request": dependant.request_param_name,
    }
    expected = {"body": [("body", model)], "query": [], "other": [], "dependencies": 0, "request": "request"}
    if found != expected:
        raise RuntimeError(
            f"BatchFastPath: POST /plan/batch no longer has the parameters it calls the route with "
            f"(found {found}, expected {expected}): update service/batch_fastpath.py"
        )
