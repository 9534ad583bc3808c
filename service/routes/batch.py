"""POST /plan/batch: many /plan requests in one, answered in order.

Each item is validated on its own (``PlanRequest.model_validate``): an invalid
item, or one the core refuses, becomes a per-item error ``{index, code,
message, field, detail}`` and the other items are still planned.  Valid
two-pose items that share ``(limits, shape.c, words)`` form a group: the group
is tuned once, its pose table fetched once and its queries solved by one
``core.planners.batch.solve_many`` call; each result is then assembled
(``core.planners.two_pose.assemble``) and answered by the same code as /plan
(:func:`service.routes.plan.build_answer`).  Items are two-pose requests: an
item with via points is refused (a per-item error naming ``waypoints``), so the
item cap bounds the work of a batch; routes go to POST /plan.

A plain ``def`` route: FastAPI runs it in its thread pool, so the solve never
blocks the event loop.  ``MAX_BATCH_ITEMS`` bounds the work of one request, and
with ``samples: true`` the samples of the whole answer are capped at the
server's ``max_samples`` (an item past the budget gets a per-item error).  The
solve-time budget (``solve_budget_s``) is enforced between chunks of
``CHUNK_ITEMS`` items (a chunk solved is assembled): once it is used up, every item not yet
solved gets a per-item ``limit_exceeded`` error (field null), and the answer
is still a 200 with the items planned so far.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from fastapi import APIRouter, Request
from pydantic import ValidationError

from smoothpath.core.errors import CoreError, InvalidInput, SolverFailure

from ..batch_schemas import MAX_BATCH_ITEMS, BatchRequest, BatchResponse
from ..errors import LimitExceeded, ServiceNotReady, _clean_errors, _validation_message, error_code, field_path, remember_request
from ..limits import Budget, documented_errors
from ..obstacle_schemas import has_world, world_from_request
from ..plan_schemas import OBSTACLE_FIELDS
from ..plan_schemas import PlanRequest
from ..responses import StrictJSONResponse, check_finite
from . import plan as plan_route

router = APIRouter(tags=["plan"])

logger = logging.getLogger("smoothpath.service")

_ERRORS: dict[int | str, dict[str, Any]] = documented_errors(
    invalid=("The batch itself is invalid: `invalid_input` (not an object, `items` empty, `samples` not a boolean, "
             f"an unknown field) or `limit_exceeded` (`items` longer than {MAX_BATCH_ITEMS}). Invalid items are "
             "per-item errors instead."),
    over_budget=False,  # a batch over its budget answers 200 with per-item limit_exceeded errors
)

#: Items solved by one ``solve_many`` call; the solve-time budget is checked between chunks.
CHUNK_ITEMS = 256

_OWN_WORLD = ("batch items share the batch's top-level obstacles, keep_in and clearance; an item may not "
              "carry its own (plan it with POST /plan)")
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


class _Batch:
    """Collects the results of one batch in order, within its samples budget and its solve-time budget."""

    def __init__(self, n: int, with_samples: bool, max_samples: int, budget: Budget, world=None,
                 clearance: float = 0.0) -> None:
        self.results: list[dict[str, Any] | None] = [None] * n
        self.world = world              # the shared core World (None: no obstacles)
        self.clearance = clearance
        self.with_samples = with_samples
        self.max_samples = max_samples
        self.samples_left = max_samples
        self.budget = budget

    def over_budget(self, index: int) -> None:
        self.results[index] = {
            "index": index, "code": "limit_exceeded", "field": None, "detail": None,
            "message": (f"the request's solve-time budget of {self.budget.seconds:g} s (solve_budget_s) was used up "
                        "before this item was planned; send the items from this one on in another request")}

    def answer(self, index: int, body: PlanRequest, solved: dict[str, Any]) -> None:
        """Build item ``index``'s /plan answer (or its error) from its solved core objects."""
        try:
            answer = plan_route.build_answer(body, solved, self.max_samples, with_samples=self.with_samples)
            if self.with_samples:
                n = len(answer["samples"]["s"])
                if n > self.samples_left:
                    raise LimitExceeded("sampling", (
                        f"the batch answer would hold more than the server's max_samples "
                        f"({self.max_samples}) samples in total at this item ({n} samples, "
                        f"{self.samples_left} left); ask for fewer samples per item, fewer items, "
                        "or \"samples\": false"))
                self.samples_left -= n
            answer["index"] = index
            self.results[index] = check_finite(answer, f"$.results[{index}]")
        except CoreError as exc:
            self.results[index] = _core_error(index, exc, body)
        except Exception as exc:  # NonFiniteOutputError or any bug: it must not lose the other items
            self.results[index] = _bug(index, exc, body)


def _solve_group(batch: _Batch, cache, key: tuple, members: list[tuple[int, PlanRequest]]) -> None:
    """Solve items sharing ``key`` = (limits, shape.c, words) with one tuning, one table, and one
    solve_many per chunk of ``CHUNK_ITEMS`` items, within the batch's solve-time budget."""
    from smoothpath.core.shapes.tuning import Limits, tune

    (k, rate, accel), c, words = key
    if batch.budget.expired():
        for index, _ in members:
            batch.over_budget(index)
        return
    try:
        tuning = tune(Limits(k, rate, accel), c)
        table = cache.get(tuning)
    except CoreError as exc:
        for index, body in members:
            batch.results[index] = _core_error(index, exc, body)
        return
    for first in range(0, len(members), CHUNK_ITEMS):
        chunk = members[first:first + CHUNK_ITEMS]
        if batch.budget.expired():
            for index, _ in chunk:
                batch.over_budget(index)
            continue
        _solve_chunk(batch, tuning, table, words, chunk)


def _solve_chunk(batch: _Batch, tuning, table, words, members: list[tuple[int, PlanRequest]]) -> None:
    from smoothpath.core.planners.batch import solve_many
    from smoothpath.core.geometry.path import prefetch_endposes
    from smoothpath.core.planners.two_pose import assemble

    starts = [plan_route._pose(body.start) for _, body in members]
    goals = [plan_route._pose(body.goal) for _, body in members]
    t0 = time.perf_counter()
    try:
        solved_all = solve_many(table, starts, goals, None if words is None else list(words))
    except Exception as exc:  # a bug in the batch solver: logged once, reported on every item of the group
        logger.error("%s in solve_many on POST /plan/batch (%d items, first item %d: %s)", type(exc).__name__,
                     len(members), members[0][0], _item_text(members[0][1]), exc_info=exc)
        for index, body in members:
            batch.results[index] = _bug(index, exc, body, log=False)
        return
    shared_ms = (time.perf_counter() - t0) * 1e3 / len(members)
    assembled = []
    for (index, body), start, goal, solved in zip(members, starts, goals, solved_all):
        if isinstance(solved, CoreError):
            batch.results[index] = _core_error(index, solved, body)
            continue
        try:
            t1 = time.perf_counter()
            _, word, elems = solved
            plan = assemble(table, start, goal, word, elems, None if words is None else list(words))
            solve_ms = shared_ms + (time.perf_counter() - t1) * 1e3
        except CoreError as exc:
            batch.results[index] = _core_error(index, exc, body)
            continue
        except Exception as exc:
            batch.results[index] = _bug(index, exc, body)
            continue
        assembled.append((index, body, {"tuning": tuning, "table": table, "plan": plan, "start": start,
                                        "goal": goal, "solve_ms": solve_ms}))
    if batch.world is not None:
        assembled = _in_world(batch, table, words, assembled)
    # the checks re-integrate every path: their transitions in one quadrature (the same bits)
    prefetch_endposes([solved["plan"].path for _, _, solved in assembled])
    for index, body, solved in assembled:
        batch.answer(index, body, solved)


def _in_world(batch: _Batch, table, words, assembled: list) -> list:
    """The items of ``assembled`` (index, body, solved) in the batch's world: their start and goal
    checked (all at once), their obstacle-free paths certified (all at once), and the items whose
    path is not clear planned around the obstacles one by one (core.planners.obstacles, until the
    batch's budget is used up); per-item errors for the others."""
    from smoothpath.core.planners.obstacles import WorldPlan, plan_in_world
    from smoothpath.core.world.clearance import certified_clearances

    world, clearance = batch.world, batch.clearance
    if not assembled:
        return assembled
    ends = np.array([[s["start"][0], s["start"][1], s["goal"][0], s["goal"][1]] for _, _, s in assembled])
    ds, _ = world.point_distances(ends[:, 0], ends[:, 1])
    dg, _ = world.point_distances(ends[:, 2], ends[:, 3])
    ok = []
    for (index, body, solved), a, b in zip(assembled, ds.tolist(), dg.tolist()):
        if min(a, b) < clearance or min(a, b) == 0.0:
            try:
                world.check_point(solved["start"], "start", clearance)
                world.check_point(solved["goal"], "goal", clearance)
            except CoreError as exc:
                batch.results[index] = _core_error(index, exc, body)
                continue
        ok.append((index, body, solved))
    found = certified_clearances([s["plan"].path for _, _, s in ok], world)
    deadline = batch.budget.t0 + batch.budget.seconds
    out = []
    for (index, body, solved), c in zip(ok, found):
        if c.lower >= clearance and (clearance > 0.0 or c.lower > 0.0):
            wp = WorldPlan(solved["plan"], c, "free")
        elif batch.budget.expired():
            batch.over_budget(index)
            continue
        else:
            t1 = time.perf_counter()
            try:
                wp = plan_in_world(table, solved["start"], solved["goal"], world, clearance, (),
                                   None if words is None else list(words), deadline=deadline)
            except CoreError as exc:
                batch.results[index] = _core_error(index, exc, body)
                continue
            except Exception as exc:
                batch.results[index] = _bug(index, exc, body)
                continue
            solved = dict(solved, plan=wp.plan, solve_ms=solved["solve_ms"] + (time.perf_counter() - t1) * 1e3)
        out.append((index, body, dict(solved, world=wp, world_map=world, clearance=clearance)))
    return out


@router.post(
    "/plan/batch",
    response_model=BatchResponse,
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
        "for 10000 compact items). `obstacles`, `keep_in` and `clearance` at the top level are shared by every "
        "item: each path keeps the clearance (certified in `checks.min_clearance`), or the item gets a per-item "
        "error (`invalid_input` for a start or goal in an obstacle, `no_path`)."
    ),
    responses=_ERRORS,
)
def plan_batch(body: BatchRequest, request: Request) -> StrictJSONResponse:
    remember_request(request, body)
    state = request.app.state
    if not getattr(state, "ready", False) or getattr(state, "cache", None) is None:
        raise ServiceNotReady()
    cache = state.cache
    budget = Budget(state.settings.solve_budget_s, route="/plan/batch")
    world = world_from_request(body.obstacles, body.keep_in, state.settings) if has_world(body) else None
    batch = _Batch(len(body.items), body.samples, state.settings.max_samples, budget, world, body.clearance)
    groups: dict[tuple, list[tuple[int, PlanRequest]]] = {}
    for index, raw in enumerate(body.items):
        try:
            item = PlanRequest.model_validate(raw)
        except ValidationError as exc:
            batch.results[index] = _validation_error(index, exc)
            continue
        if item.waypoints:
            batch.results[index] = _core_error(index, InvalidInput("waypoints", _NO_WAYPOINTS), item)
            continue
        own = [f for f in OBSTACLE_FIELDS if f in item.model_fields_set]
        if own:
            batch.results[index] = _core_error(index, InvalidInput(own[0], _OWN_WORLD), item)
            continue
        lim = item.limits
        key = ((lim.max_curvature, lim.max_curvature_rate, lim.max_curvature_accel), item.shape.c,
               None if item.words is None else tuple(item.words))
        groups.setdefault(key, []).append((index, item))
    for key, members in groups.items():
        _solve_group(batch, cache, key, members)
    budget.record()
    results = batch.results
    n_errors = sum(1 for r in results if r is not None and "code" in r)
    return StrictJSONResponse({"results": results, "count": len(results), "errors": n_errors})
