"""POST /plan/batch: many /plan requests in one, answered in order, with array operations.

The items are parsed into columns and validated with vectorised tests
(:mod:`service.batch_columns`; an item they do not accept is validated alone by
``PlanRequest.model_validate``, whose error becomes the per-item error ``{index,
code, message, field, detail}``).  Valid two-pose items that share ``(limits,
shape.c, words)`` form a group: the group is tuned once, its pose table fetched
once, and its queries solved by one ``core.planners.batch.solve_batch`` call per chunk of
``CHUNK_ITEMS`` items and answered by one ``core.batch_answer.batch_answer`` (segment
tables, turns, Dubins references and checks as arrays; with ``samples: true`` the
samples and guidance by :mod:`service.batch_samples`).  The JSON is written from
the arrays (:mod:`service.batch_writer`: the ``list`` format, each result the /plan
answer of its item, or the ``columnar`` one), gzip-encoded when large and accepted
(:mod:`service.compression`).  An item with via points is refused (a per-item error
naming ``waypoints``), so the item cap bounds the work of a batch.

A plain ``def`` route: FastAPI runs it in its thread pool, so the solve never
blocks the event loop; a plain request reaches it through :mod:`service.batch_fastpath`
(orjson, in the same thread pool), and the whole of it runs with the cyclic garbage
collector paused (:mod:`service.gcpause`).  ``MAX_BATCH_ITEMS`` bounds the work of one request, and
with ``samples: true`` the samples of the whole answer are capped at the server's
``max_samples`` (an item past the budget gets a per-item error).  The solve-time
budget (``solve_budget_s``) is enforced between chunks: once it is used up, every
item not yet solved gets a per-item ``limit_exceeded`` error (field null), and the
answer is still a 200 with the items planned so far.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np
from fastapi import APIRouter, Request
from fastapi.routing import APIRoute
from pydantic import ValidationError
from starlette.responses import Response

from smoothpath.core.errors import CoreError, InvalidInput, SolverFailure

from ..batch_schemas import MAX_BATCH_ITEMS, BatchColumnarResponse, BatchRequest, BatchResponse
from ..errors import LimitExceeded, ServiceNotReady, _clean_errors, _validation_message, error_code, field_path, remember_request
from ..limits import Budget, documented_errors
from ..plan_schemas import PlanRequest
from ..batch_columns import parse_items
from ..batch_writer import write_columnar, write_list
from ..compression import compressed
from ..gcpause import paused

router = APIRouter(tags=["plan"])

logger = logging.getLogger("smoothpath.service")

_ERRORS: dict[int | str, dict[str, Any]] = documented_errors(
    invalid=("The batch itself is invalid: `invalid_input` (not an object, `items` empty, `samples` not a boolean, "
             f"an unknown field) or `limit_exceeded` (`items` longer than {MAX_BATCH_ITEMS}). Invalid items are "
             "per-item errors instead."),
    over_budget=False,  # a batch over its budget answers 200 with per-item limit_exceeded errors
)

#: Items solved by one ``solve_batch`` call (and answered by one ``batch_answer``); the solve-time
#: budget is checked between chunks (so between groups: a group is one chunk).  A call has a fixed
#: cost of about 10 ms: 256 items a chunk cost 6 times as much per item as one 10 000-item call.
CHUNK_ITEMS = MAX_BATCH_ITEMS

_NO_WAYPOINTS = ("batch items are two-pose requests (a route through via points can take seconds); "
                 "plan it with POST /plan")
_SOLVER_FAILURE = ("the solver could not produce an answer that meets its accuracy checks; "
                   "this is a bug and has been logged")


def _item_loc(index: int, loc) -> list[Any]:
    return ["body", "items", index, *loc]


def _validation_error(index: int, exc: ValidationError) -> dict[str, Any]:
    errors = _clean_errors(exc.errors())
    message = _validation_message(errors)  # field paths inside the item, as /plan would name them
    field = field_path(errors[0]["loc"]) if errors else None
    code = error_code(errors)  # limit_exceeded if every error is a server limit
    for error in errors:
        error["loc"] = _item_loc(index, error["loc"])
    return {"index": index, "code": code, "message": message, "field": field, "detail": errors}


def _core_error(index: int, exc: CoreError, item: Any) -> dict[str, Any]:
    if isinstance(exc, InvalidInput):
        field = exc.field
        message = f"{field}: {exc.message}" if field else str(exc.message)
        loc = _item_loc(index, field.split(".") if field else [])
        return {"index": index, "code": exc.code, "message": message, "field": field,
                "detail": [{"type": exc.code, "loc": loc, "msg": str(exc.message)}]}
    return _bug(index, exc, item)


def _bug(index: int, exc: Exception, item: Any, log: bool = True) -> dict[str, Any]:
    # Not a property of the input: log it with the item that hit it (as /plan logs its request).
    if log:
        logger.error("%s on POST /plan/batch, item %d: %s; item=%s", type(exc).__name__, index, exc,
                     _item_text(item), exc_info=exc)
    if isinstance(exc, SolverFailure):
        return {"index": index, "code": exc.code, "message": _SOLVER_FAILURE, "field": None, "detail": None}
    code = getattr(exc, "code", "internal_error") if isinstance(exc, CoreError) else "internal_error"
    return {"index": index, "code": code, "message": "internal error", "field": None, "detail": None}


def _item_text(item: Any) -> str:
    try:
        if hasattr(item, "model_dump_json"):
            return item.model_dump_json(exclude_unset=True)
        return repr(item)
    except Exception:  # logging must never fail the error path
        return "<unprintable>"


def _over_budget(index: int, budget: Budget) -> dict[str, Any]:
    return {"index": index, "code": "limit_exceeded", "field": None, "detail": None,
            "message": (f"the request's solve-time budget of {budget.seconds:g} s (solve_budget_s) was used up "
                        "before this item was planned; send the items from this one on in another request")}


def _limit_error(index: int, exc: LimitExceeded) -> dict[str, Any]:
    return _core_error(index, exc, None)


def _plan_items(items: list, cols, cache, budget: Budget, with_samples: bool, max_samples: int):
    """Solve every valid item (one solve_batch and one batch_answer per chunk of a group) and
    gather the planned rows in item order; returns (Planned or None, errors by index)."""
    from smoothpath.core.planners.batch import solve_batch
    from smoothpath.core.batch_answer import batch_answer
    from smoothpath.core.dubins import WORDS as DUBINS_WORDS
    from smoothpath.core.shapes.tuning import Limits, tune

    from ..batch_samples import sample_rows

    errors: dict[int, dict[str, Any]] = {}
    for i, exc in cols.errors.items():
        errors[i] = _validation_error(i, exc)
    for i in cols.waypoints:
        errors[i] = _core_error(i, InvalidInput("waypoints", _NO_WAYPOINTS), cols.models.get(i))
    chunks = []
    samples_left = [max_samples]
    order = np.argsort(cols.group, kind="stable")
    order = order[cols.group[order] >= 0]
    bounds = np.flatnonzero(np.diff(cols.group[order])) + 1
    for members in np.split(order, bounds) if order.size else []:
        key = cols.keys[int(cols.group[members[0]])]
        k, rate, accel, c, words = key
        if budget.expired():
            for i in members.tolist():
                errors[i] = _over_budget(i, budget)
            continue
        try:
            tuning = tune(Limits(k, rate, accel), c)
            table = cache.get(tuning)
        except CoreError as exc:
            for i in members.tolist():
                errors[i] = _core_error(i, exc, items[i])
            continue
        words_list = None if words is None else list(words)
        params = (tuning.c, tuning.transition_length, tuning.k_max, tuning.max_curvature_rate,
                  tuning.max_curvature_accel)
        for first in range(0, members.size, CHUNK_ITEMS):
            idx = members[first:first + CHUNK_ITEMS]
            if budget.expired():
                for i in idx.tolist():
                    errors[i] = _over_budget(i, budget)
                continue
            t0 = time.perf_counter()
            starts, goals = cols.start[idx], cols.goal[idx]
            try:
                res = solve_batch(table, starts, goals, words_list)
                ans = batch_answer(table, starts, goals, res, words_list, (rate is not None, accel is not None),
                                   displacements=with_samples)
            except Exception as exc:  # a bug in the batch solver: logged once, reported on every item of the chunk
                first_i = int(idx[0])
                logger.error("%s in the batch solver on POST /plan/batch (%d items, first item %d: %s)",
                             type(exc).__name__, idx.size, first_i, _item_text(items[first_i]), exc_info=exc)
                for i in idx.tolist():
                    errors[i] = _bug(i, exc, items[i], log=False)
                continue
            for r, exc in ans.errors.items():
                i = int(idx[r])
                errors[i] = _core_error(i, exc, items[i]) if exc is not None else \
                    _bug(i, SolverFailure(None, "no answer"), items[i])
            for r, why in ans.failed.items():
                i = int(idx[r])
                errors[i] = _bug(i, SolverFailure(None, why), items[i])
            good = ans.ok.copy()
            good[list(ans.failed)] = False
            rows = np.nonzero(good)[0]
            sampled = None
            if with_samples and rows.size:
                sampled, refused = sample_rows(ans, rows, idx, cols, table, samples_left, max_samples)
                for r, exc in refused.items():
                    i = int(idx[r])
                    errors[i] = _core_error(i, exc, items[i])
                rows = rows[np.array([r not in refused for r in rows.tolist()], dtype=bool)]
            ms = (time.perf_counter() - t0) * 1e3 / idx.size
            chunks.append((idx[rows], ans, rows, params, ms, sampled))
    return _merge(chunks, DUBINS_WORDS), errors


def _merge(chunks, dubins_words):
    """One Planned of the rows of every chunk, in item order."""
    from ..batch_writer import Planned

    if not chunks:
        return None
    index = np.concatenate([c[0] for c in chunks])
    order = np.argsort(index, kind="stable")
    ordered = bool((order == np.arange(order.size)).all())   # one group (or groups in item order)

    def cat(get):
        if len(chunks) == 1:
            got = get(chunks[0])
            return got if ordered else got[order]
        got = np.concatenate([get(c) for c in chunks])
        return got if ordered else got[order]

    def cat_list(values):
        return values if ordered else [values[j] for j in order.tolist()]

    word = cat_list([w for c in chunks for w in (c[1].word[r] for r in c[2].tolist())])
    dub = cat_list([dubins_words[j] for c in chunks for j in c[1].dubins_word[c[2]].tolist()])
    checks = {key: cat(lambda c, key=key: c[1].checks[key][c[2]]) for key in chunks[0][1].checks}
    planned = Planned(
        index=index if ordered else index[order], word=word, length=cat(lambda c: c[1].length[c[2]]),
        dubins_word=dub, dubins_length=cat(lambda c: c[1].dubins_length[c[2]]),
        params=cat(lambda c: np.broadcast_to(np.array(c[3], dtype=float), (c[2].size, 5))),
        seg_mask=cat(lambda c: c[1].seg_mask[c[2]]), seg_kind=cat(lambda c: c[1].seg_kind[c[2]]),
        seg_s0=cat(lambda c: c[1].seg_s0[c[2]]), seg_length=cat(lambda c: c[1].seg_length[c[2]]),
        seg_k0=cat(lambda c: c[1].seg_k0[c[2]]), seg_k1=cat(lambda c: c[1].seg_k1[c[2]]),
        turn_mask=cat(lambda c: c[1].turn_mask[c[2]]), turn_angle=cat(lambda c: c[1].turn_angle[c[2]]),
        turn_left=cat(lambda c: c[1].turn_left[c[2]]), turn_kind=cat(lambda c: c[1].turn_kind[c[2]]),
        turn_peak=cat(lambda c: c[1].turn_peak[c[2]]), checks=checks,
        solve_ms=cat(lambda c: np.full(c[2].size, c[4])))
    parts = [c[5] for c in chunks if c[5] is not None]
    if parts:
        from ..batch_samples import merge_samples

        merge_samples(planned, parts, order)
    return planned


@router.post(
    "/plan/batch",
    response_model=BatchResponse | BatchColumnarResponse,
    summary="Plan many two-pose requests in one call",
    description=(
        f"`items` holds 1..{MAX_BATCH_ITEMS} /plan requests (the cap also bounds the work of one call). "
        "The answer's `results` are in the order of `items`: the /plan answer of each item with its `index` "
        "(without `samples` and `guidance` unless `samples` is true), or a per-item error `{index, code, "
        "message, field, detail}` - one bad item never fails the batch. Items sharing limits, shape and "
        "words are solved together (one tuning, one pose table, one batch solve). With `samples: true` "
        "the samples of the whole answer are capped at the server's max_samples (default 100000); items "
        "past that budget get a per-item error. Items are two-pose requests: an item with `waypoints` gets a "
        "per-item error (plan routes with POST /plan). Solve-time budget (SMOOTHPATH_SOLVE_BUDGET_S, default "
        "10 s): once it is used up, the items not yet planned get a per-item `limit_exceeded` error (field "
        "null) and the answer is still a 200. The body is at most max_body_bytes (default 4 MiB; about 2 MB "
        "for 10000 compact items). `format: \"columnar\"` answers one array per field across the planned "
        "items (BatchColumnarResponse; docs/batch.md shows how to load it into numpy or pandas). A client "
        "that sends `Accept-Encoding: gzip` gets answers of 64 KiB or more gzip-encoded."
    ),
    responses=_ERRORS,
)
def plan_batch(body: BatchRequest, request: Request) -> Response:
    remember_request(request, body)
    state = request.app.state
    if not getattr(state, "ready", False) or getattr(state, "cache", None) is None:
        raise ServiceNotReady()
    budget = Budget(state.settings.solve_budget_s, route="/plan/batch")
    items = body.items
    with paused():        # the items, columns and answer hold no cycles (service.gcpause)
        cols = parse_items(items)
        planned, errors = _plan_items(items, cols, state.cache, budget, body.samples, state.settings.max_samples)
        budget.record()
        if planned is None or (body.samples and planned.samples is None):
            planned = _nothing_planned()
        write = write_columnar if body.format == "columnar" else write_list
        content = write(planned, len(items), errors, body.samples)
    return compressed(content, request.headers.get("accept-encoding"))


def _nothing_planned():
    from ..batch_writer import Planned

    z = np.zeros(0)
    return Planned(index=np.zeros(0, dtype=np.int64), word=[], length=z, dubins_word=[], dubins_length=z,
                   params=np.zeros((0, 5)), seg_mask=np.zeros((0, 1), dtype=bool), seg_kind=np.zeros((0, 1), dtype=np.int8),
                   seg_s0=np.zeros((0, 1)), seg_length=np.zeros((0, 1)), seg_k0=np.zeros((0, 1)), seg_k1=np.zeros((0, 1)),
                   turn_mask=np.zeros((0, 1), dtype=bool), turn_angle=np.zeros((0, 1)), turn_left=np.zeros((0, 1), dtype=bool),
                   turn_kind=np.zeros((0, 1), dtype=np.int8), turn_peak=np.zeros((0, 1)),
                   checks={k: z for k in ("end_position_error", "end_heading_error", "max_abs_curvature",
                                          "max_abs_curvature_rate", "max_abs_curvature_accel")} | {"within_limits": np.zeros(0, dtype=bool)},
                   solve_ms=z, samples={k: z for k in ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")},
                   guidance={k: z for k in ("speed", "duration", "t", "turn_rate", "lateral_accel", "lateral_jerk",
                                            "cost_lateral_accel_squared", "cost_lateral_jerk_squared", "cost_turn_rate_squared")},
                   sample_offsets=np.zeros(1, dtype=np.int64))


def route() -> APIRoute:
    """The APIRoute of POST /plan/batch (its endpoint is :func:`plan_batch`), for
    :class:`service.batch_fastpath.BatchFastPath`."""
    return next(r for r in router.routes if isinstance(r, APIRoute) and r.path == "/plan/batch" and "POST" in r.methods)
