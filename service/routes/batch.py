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
(:mod:`service.compression`); a large list answer is sent in pieces while the next is
written (:mod:`service.streaming`).  An item with via points is refused (a per-item error
naming ``waypoints``), so the item cap bounds the work of a batch.
With ``"frame": "wgs84"`` the items are GeoPlanRequests: each is moved into the plane of its
own mission before the solve (all in one call of the projection,
:func:`service.geo_plan.to_local`), planned item by item as /plan plans it, and its answer
moved back after it.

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
from collections.abc import Iterable, Sequence
from itertools import chain
from typing import TYPE_CHECKING, Any, Literal, overload

import numpy as np
from fastapi import APIRouter, Request
from fastapi.routing import APIRoute
from pydantic import ValidationError
from starlette.responses import Response

from smoothpath.core.errors import CoreError, InvalidInput, SolverFailure

from ..batch_columns import parse_items
from ..batch_decode import DecodedItems
from ..batch_schemas import MAX_BATCH_ITEMS, BatchColumnarResponse, BatchRequest, BatchResponse
from ..batch_writer import write_columnar, write_list_pieces
from ..compression import compressed
from ..errors import (
    LimitExceeded,
    ServiceNotReady,
    _clean_errors,
    _validation_message,
    error_code,
    field_path,
    remember_request,
)
from ..gcpause import paused
from ..geo_schemas import FRAMES, GeoPlanRequest
from ..limits import Budget, documented_errors
from ..obstacle_schemas import has_world, world_from_request
from ..plan_schemas import OBSTACLE_FIELDS, PlanRequest
from ..responses import check_finite
from ..streaming import piecewise

if TYPE_CHECKING:
    from smoothpath.core.geometry.pose_table import PoseTable
    from smoothpath.core.geometry.table_cache import PoseTableCache
    from smoothpath.core.shapes.ramp_tuning import RampTuning
    from smoothpath.core.shapes.tuning import Tuning
    from smoothpath.core.world.polygons import World

    from ..batch_columns import ItemColumns
    from ..batch_planned import Planned
    from ..geo_plan import GeoMission
    from ..geo_world import GeoMap
    from ..settings import Settings

router = APIRouter(tags=["plan"])

logger = logging.getLogger("smoothpath.service")

_ERRORS: dict[int | str, dict[str, Any]] = documented_errors(
    invalid=(
        "The batch itself is invalid: `invalid_input` (not an object, `items` empty, `samples` not a boolean, "
        "an unknown field, a query parameter: the route takes none) or `limit_exceeded` (`items` longer than "
        f"{MAX_BATCH_ITEMS}). Invalid items are per-item errors instead."
    ),
    over_budget=False,  # a batch over its budget answers 200 with per-item limit_exceeded errors
)

#: Items solved by one ``solve_batch`` call (and answered by one ``batch_answer``); the solve-time
#: budget is checked between chunks (so between groups: a group is one chunk).  A call has a fixed
#: cost of about 10 ms: 256 items a chunk cost 6 times as much per item as one 10 000-item call.
CHUNK_ITEMS = MAX_BATCH_ITEMS

_OWN_WORLD = (
    "batch items share the batch's top-level obstacles, keep_in and clearance; an item may not "
    "carry its own (plan it with POST /plan)"
)
_NO_WAYPOINTS = (
    "batch items are two-pose requests (a route through via points can take seconds); plan it with POST /plan"
)
_SOLVER_FAILURE = (
    "the solver could not produce an answer that meets its accuracy checks; this is a bug and has been logged"
)


#: An item planned one by one: (index, its PlanRequest, the solved dict of routes.plan.solve).
_Assembled = tuple[int, PlanRequest, dict[str, Any]]


def _item_loc(index: int, loc: Iterable[int | str]) -> list[Any]:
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
        return {
            "index": index,
            "code": exc.code,
            "message": message,
            "field": field,
            "detail": [{"type": exc.code, "loc": loc, "msg": str(exc.message)}],
        }
    return _bug(index, exc, item)


def _bug(index: int, exc: Exception, item: Any, log: bool = True) -> dict[str, Any]:
    # Not a property of the input: log it with the item that hit it (as /plan logs its request).
    if log:
        logger.error(
            "%s on POST /plan/batch, item %d: %s; item=%s",
            type(exc).__name__,
            index,
            exc,
            _item_text(item),
            exc_info=exc,
        )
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


@overload
def _validate_item(raw: Any, frame: Literal["wgs84"]) -> GeoPlanRequest: ...
@overload
def _validate_item(raw: Any, frame: str) -> PlanRequest: ...
def _validate_item(raw: Any, frame: str) -> PlanRequest:
    """An item as a PlanRequest (a GeoPlanRequest in a wgs84 batch); an item's own ``frame`` must be
    the batch's."""
    own = raw.get("frame", frame) if isinstance(raw, dict) else frame
    if own != frame and own in FRAMES:
        raise InvalidInput(
            "frame",
            f'every item takes the batch\'s frame ({frame!r}): set "frame": {own!r} '
            "on the batch, or leave it out of the item",
        )
    if frame == "wgs84":
        return GeoPlanRequest.model_validate({**raw, "frame": "wgs84"} if isinstance(raw, dict) else raw)
    return PlanRequest.model_validate(raw)


def _plan_geo(
    items: list[Any],
    cache: PoseTableCache,
    budget: Budget,
    with_samples: bool,
    max_samples: int,
    settings: Settings,
    geo_map: GeoMap | None = None,
) -> tuple[None, dict[int, dict[str, Any]], dict[int, dict[str, Any]]]:
    """A wgs84 batch: every item validated alone, moved into the plane of its mission (one
    projection call for all), planned one by one by /plan's code and moved back; returns (None,
    answers by index, errors by index).  ``geo_map``: the batch's map (service/geo_world.GeoMap),
    mapped once per frame centre and shared by the items of that centre."""
    from smoothpath.core.shapes.tuning import Limits, tune

    from ..geo_plan import to_local

    errors: dict[int, dict[str, Any]] = {}
    answers: dict[int, dict[str, Any]] = {}
    valid: list[tuple[int, GeoPlanRequest]] = []
    for index, raw in enumerate(items):
        try:
            item = _validate_item(raw, "wgs84")
        except ValidationError as exc:
            errors[index] = _validation_error(index, exc)
            continue
        except InvalidInput as exc:
            errors[index] = _core_error(index, exc, raw)
            continue
        if item.waypoints:
            errors[index] = _core_error(index, InvalidInput("waypoints", _NO_WAYPOINTS), item)
            continue
        own = [f for f in OBSTACLE_FIELDS if f in raw] if type(raw) is dict else []
        if own:
            errors[index] = _core_error(index, InvalidInput(own[0], _OWN_WORLD), raw)
            continue
        valid.append((index, item))
    missions: dict[int, GeoMission] = {}
    for (index, item), mission in zip(valid, to_local([item for _, item in valid], settings, shared=geo_map)):
        if isinstance(mission, InvalidInput):
            errors[index] = _core_error(index, mission, item)
        else:
            missions[index] = mission
    groups: dict[tuple[Any, ...], list[int]] = {}
    for index, mission in missions.items():
        local = mission.local
        lim = local.limits
        key: tuple[Any, ...] = (
            lim.max_curvature,
            lim.max_curvature_rate,
            lim.max_curvature_accel,
            local.shape.c,
            local.shape.family,
            None if local.words is None else tuple(local.words),
        )
        if geo_map is not None:  # one world per frame centre
            key = (*key, mission.frame.lat0, mission.frame.lon0)
        groups.setdefault(key, []).append(index)
    samples_left = [max_samples]
    for key, members in groups.items():
        k, rate, accel, c, family, words = key[:6]
        if budget.expired():
            for i in members:
                errors[i] = _over_budget(i, budget)
            continue
        try:
            tuning = tune(Limits(k, rate, accel), c, family)
            table = cache.get(tuning)
        except CoreError as exc:
            for i in members:
                errors[i] = _core_error(i, exc, items[i])
            continue
        bodies = {i: missions[i].local for i in members}
        world = None if geo_map is None else missions[members[0]].world(settings)
        _plan_one_by_one(
            np.array(members, dtype=np.int64),
            bodies,
            tuning,
            table,
            None if words is None else list(words),
            budget,
            with_samples,
            max_samples,
            samples_left,
            answers,
            errors,
            missions,
            world=world,
            clearance=0.0 if world is None else bodies[members[0]].clearance,
        )
    return None, answers, errors


def _over_budget(index: int, budget: Budget) -> dict[str, Any]:
    return {
        "index": index,
        "code": "limit_exceeded",
        "field": None,
        "detail": None,
        "message": (
            f"the request's solve-time budget of {budget.seconds:g} s (solve_budget_s) was used up "
            "before this item was planned; send the items from this one on in another request"
        ),
    }


def _limit_error(index: int, exc: LimitExceeded) -> dict[str, Any]:
    return _core_error(index, exc, None)


def _own_frame_or_map(items: list[Any]) -> set[int]:
    """The indices of the (dict) items of a local batch that name another frame or carry a map of
    their own; when no item has such a field at all (one C-level pass over every item's keys), none."""
    try:
        present = set(chain.from_iterable(items))
    except TypeError:  # an item that is not iterable (a number): look at each
        present = None
    if present is not None and "frame" not in present and present.isdisjoint(OBSTACLE_FIELDS):
        return set()
    return {
        i
        for i, raw in enumerate(items)
        if type(raw) is dict
        and (
            (raw.get("frame", "local") != "local" and raw.get("frame") in FRAMES)
            or any(f in raw for f in OBSTACLE_FIELDS)
        )
    }


def _plan_items(
    items: list[Any],
    cols: ItemColumns,
    cache: PoseTableCache,
    budget: Budget,
    with_samples: bool,
    max_samples: int,
    world: World | None = None,
    clearance: float = 0.0,
) -> tuple[Planned | None, dict[int, dict[str, Any]], dict[int, dict[str, Any]]]:
    """Solve every valid item (one solve_batch and one batch_answer per chunk of a group) and
    gather the planned rows in item order; returns (Planned or None, answers by index, errors by
    index).  core.batch_answer builds bump paths in empty space: a batch with an item of another
    family, or among obstacles, is answered item by item by /plan's own code (the ``answers``)."""
    from smoothpath.core.batch_answer import batch_answer
    from smoothpath.core.dubins import WORDS as DUBINS_WORDS
    from smoothpath.core.planners.batch import solve_batch
    from smoothpath.core.shapes.tuning import Limits, tune

    from ..batch_samples import sample_rows

    errors: dict[int, dict[str, Any]] = {}
    answers: dict[int, dict[str, Any]] = {}
    for i, exc in cols.errors.items():
        errors[i] = _validation_error(i, exc)
    for i in cols.waypoints:
        errors[i] = _core_error(i, InvalidInput("waypoints", _NO_WAYPOINTS), cols.models.get(i))
    chunks = []
    samples_left = [max_samples]
    order = np.argsort(cols.group, kind="stable")
    order = order[cols.group[order] >= 0]
    bounds = np.flatnonzero(np.diff(cols.group[order])) + 1
    one_by_one = world is not None or any(key[4] != "bump" for key in cols.keys)
    for members in np.split(order, bounds) if order.size else []:
        key = cols.keys[int(cols.group[members[0]])]
        k, rate, accel, c, family, words = key
        if budget.expired():
            for i in members.tolist():
                errors[i] = _over_budget(i, budget)
            continue
        try:
            tuning = tune(Limits(k, rate, accel), c, family)
            table = cache.get(tuning)
        except CoreError as exc:
            for i in members.tolist():
                errors[i] = _core_error(i, exc, items[i])
            continue
        words_list = None if words is None else list(words)
        if one_by_one:  # /plan's own assembly and answer per item (its answers, at its cost)
            bodies = {
                i: cols.models[i] if i in cols.models else PlanRequest.model_validate(items[i])
                for i in members.tolist()
            }  # the items read as columns: their models too
            _plan_one_by_one(
                members,
                bodies,
                tuning,
                table,
                words_list,
                budget,
                with_samples,
                max_samples,
                samples_left,
                answers,
                errors,
                world=world,
                clearance=clearance,
            )
            continue
        params = (
            tuning.c,
            tuning.transition_length,
            tuning.k_max,
            tuning.max_curvature_rate,
            tuning.max_curvature_accel,
        )
        for first in range(0, members.size, CHUNK_ITEMS):
            idx = members[first : first + CHUNK_ITEMS]
            if budget.expired():
                for i in idx.tolist():
                    errors[i] = _over_budget(i, budget)
                continue
            t0 = time.perf_counter()
            starts, goals = cols.start[idx], cols.goal[idx]
            try:
                res = solve_batch(table, starts, goals, words_list)
                ans = batch_answer(
                    table,
                    starts,
                    goals,
                    res,
                    words_list,
                    (rate is not None, accel is not None),
                    displacements=with_samples,
                )
            except Exception as exc:  # a bug in the batch solver: logged once, reported on every item of the chunk
                first_i = int(idx[0])
                logger.error(
                    "%s in the batch solver on POST /plan/batch (%d items, first item %d: %s)",
                    type(exc).__name__,
                    idx.size,
                    first_i,
                    _item_text(items[first_i]),
                    exc_info=exc,
                )
                for i in idx.tolist():
                    errors[i] = _bug(i, exc, items[i], log=False)
                continue
            for r, err in ans.errors.items():
                i = int(idx[r])
                errors[i] = (
                    _core_error(i, err, items[i])
                    if err is not None
                    else _bug(i, SolverFailure(None, "no answer"), items[i])
                )
            for r, why in ans.failed.items():
                i = int(idx[r])
                errors[i] = _bug(i, SolverFailure(None, why), items[i])
            good = ans.ok.copy()
            good[list(ans.failed)] = False
            rows = np.nonzero(good)[0]
            sampled = None
            if with_samples and rows.size:
                sampled, refused = sample_rows(ans, rows, idx, cols, table, samples_left, max_samples)
                for r, why_not in refused.items():
                    i = int(idx[r])
                    errors[i] = _core_error(i, why_not, items[i])
                rows = rows[np.array([r not in refused for r in rows.tolist()], dtype=bool)]
            ms = (time.perf_counter() - t0) * 1e3 / idx.size
            chunks.append((idx[rows], ans, rows, params, ms, sampled))
    return _merge(chunks, DUBINS_WORDS), answers, errors


def _plan_one_by_one(
    members: np.ndarray,
    bodies: dict[int, PlanRequest],
    tuning: Tuning | RampTuning,
    table: PoseTable,
    words: list[str] | None,
    budget: Budget,
    with_samples: bool,
    max_samples: int,
    samples_left: list[int],
    answers: dict[int, dict[str, Any]],
    errors: dict[int, dict[str, Any]],
    missions: dict[int, GeoMission] | None = None,
    world: World | None = None,
    clearance: float = 0.0,
) -> None:
    """Plan ``members`` (item indices of one group; ``bodies[i]`` the PlanRequest of item i) as
    /plan would, one answer dict each: one solve_many call per chunk, then /plan's assembly and
    answer per item (for a wgs84 item, ``missions[i]`` checks its path and moves its answer back)."""
    from smoothpath.core.geometry.path import prefetch_endposes
    from smoothpath.core.planners.batch import solve_many
    from smoothpath.core.planners.two_pose import assemble

    from . import plan as plan_route

    for first in range(0, members.size, CHUNK_ITEMS):
        idx = members[first : first + CHUNK_ITEMS].tolist()
        if budget.expired():
            for i in idx:
                errors[i] = _over_budget(i, budget)
            continue
        starts = [plan_route._pose(bodies[i].start) for i in idx]
        goals = [plan_route._pose(bodies[i].goal) for i in idx]
        t0 = time.perf_counter()
        try:
            solved_all = solve_many(table, starts, goals, words)
        except Exception as exc:  # a bug in the batch solver: logged once, reported on every item
            logger.error(
                "%s in solve_many on POST /plan/batch (%d items, first item %d)",
                type(exc).__name__,
                len(idx),
                idx[0],
                exc_info=exc,
            )
            for i in idx:
                errors[i] = _bug(i, exc, bodies.get(i), log=False)
            continue
        shared_ms = (time.perf_counter() - t0) * 1e3 / len(idx)
        assembled: list[_Assembled] = []
        for i, start, goal, solved in zip(idx, starts, goals, solved_all):
            body = bodies[i]
            if isinstance(solved, CoreError):
                errors[i] = _core_error(i, solved, body)
                continue
            try:
                _, word, elems = solved
                plan = assemble(table, start, goal, word, elems, words)
            except CoreError as exc:
                errors[i] = _core_error(i, exc, body)
                continue
            except Exception as exc:
                errors[i] = _bug(i, exc, body)
                continue
            assembled.append(
                (
                    i,
                    body,
                    {
                        "tuning": tuning,
                        "table": table,
                        "plan": plan,
                        "start": start,
                        "goal": goal,
                        "solve_ms": shared_ms,
                    },
                )
            )
        if world is not None:
            assembled = _in_world(world, clearance, budget, table, words, assembled, errors)
        prefetch_endposes([built["plan"].path for _, _, built in assembled])
        for i, body, built in assembled:
            try:
                mission = None if missions is None else missions[i]
                if mission is not None:
                    mission.check_path(built["plan"].path)
                answer = plan_route.build_answer(body, built, max_samples, with_samples=with_samples)
                if mission is not None:
                    mission.decorate(answer)
                if with_samples:
                    count = len(answer["samples"]["s"])
                    if count > samples_left[0]:
                        raise LimitExceeded(
                            "sampling",
                            (
                                f"the batch answer would hold more than the server's max_samples "
                                f"({max_samples}) samples in total at this item ({count} samples, "
                                f"{samples_left[0]} left); ask for fewer samples per item, fewer items, "
                                'or "samples": false'
                            ),
                        )
                    samples_left[0] -= count
                answer["index"] = i
                answers[i] = check_finite(answer, f"$.results[{i}]")
            except CoreError as exc:
                errors[i] = _core_error(i, exc, body)
            except Exception as exc:  # NonFiniteOutputError or any bug: it must not lose the other items
                errors[i] = _bug(i, exc, body)


def _merge(chunks: list[tuple[Any, ...]], dubins_words: Sequence[str]) -> Planned | None:
    """One Planned of the rows of every chunk, in item order."""
    from ..batch_planned import Planned

    if not chunks:
        return None
    index = np.concatenate([c[0] for c in chunks])
    order = np.argsort(index, kind="stable")
    ordered = bool((order == np.arange(order.size)).all())  # one group (or groups in item order)
    # one chunk whose every row was planned (the common batch): its arrays as they are, no copies
    whole = len(chunks) == 1 and chunks[0][2].size == chunks[0][1].n and ordered

    def rows_of(arr, c):
        return arr if whole else arr[c[2]]

    def cat(get):
        if len(chunks) == 1:
            got = get(chunks[0])
            return got if ordered else got[order]
        got = np.concatenate([get(c) for c in chunks])
        return got if ordered else got[order]

    def cat_list(values):
        return values if ordered else [values[j] for j in order.tolist()]

    if whole:
        word = list(chunks[0][1].word)
    else:
        word = cat_list([w for c in chunks for w in (c[1].word[r] for r in c[2].tolist())])
    dub = cat_list([dubins_words[j] for c in chunks for j in rows_of(c[1].dubins_word, c).tolist()])
    checks = {key: cat(lambda c, key=key: rows_of(c[1].checks[key], c)) for key in chunks[0][1].checks}
    planned = Planned(
        index=index if ordered else index[order],
        word=word,
        length=cat(lambda c: rows_of(c[1].length, c)),
        dubins_word=dub,
        dubins_length=cat(lambda c: rows_of(c[1].dubins_length, c)),
        params=cat(lambda c: np.broadcast_to(np.array(c[3], dtype=float), (c[2].size, 5))),
        seg_mask=cat(lambda c: rows_of(c[1].seg_mask, c)),
        seg_kind=cat(lambda c: rows_of(c[1].seg_kind, c)),
        seg_s0=cat(lambda c: rows_of(c[1].seg_s0, c)),
        seg_length=cat(lambda c: rows_of(c[1].seg_length, c)),
        seg_k0=cat(lambda c: rows_of(c[1].seg_k0, c)),
        seg_k1=cat(lambda c: rows_of(c[1].seg_k1, c)),
        turn_mask=cat(lambda c: rows_of(c[1].turn_mask, c)),
        turn_angle=cat(lambda c: rows_of(c[1].turn_angle, c)),
        turn_left=cat(lambda c: rows_of(c[1].turn_left, c)),
        turn_kind=cat(lambda c: rows_of(c[1].turn_kind, c)),
        turn_peak=cat(lambda c: rows_of(c[1].turn_peak, c)),
        checks=checks,
        solve_ms=cat(lambda c: np.full(c[2].size, c[4])),
    )
    parts = [c[5] for c in chunks if c[5] is not None]
    if parts:
        from ..batch_samples import merge_samples

        merge_samples(planned, parts, order)
    return planned


def _in_world(
    world: World,
    clearance: float,
    budget: Budget,
    table: PoseTable,
    words: list[str] | None,
    assembled: list[_Assembled],
    errors: dict[int, dict[str, Any]],
) -> list[_Assembled]:
    """The items of ``assembled`` (index, body, solved) in the batch's world: their start and goal
    checked (all at once), their obstacle-free paths certified (all at once), and the items whose
    path is not clear planned around the obstacles one by one (core.planners.obstacles, until the
    batch's budget is used up); per-item errors for the others."""
    from smoothpath.core.planners.obstacles import WorldPlan, plan_in_world
    from smoothpath.core.world.clearance import certified_clearances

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
                errors[index] = _core_error(index, exc, body)
                continue
        ok.append((index, body, solved))
    found = certified_clearances([s["plan"].path for _, _, s in ok], world)
    deadline = budget.t0 + budget.seconds
    out = []
    for (index, body, solved), c in zip(ok, found):
        if c.lower >= clearance and (clearance > 0.0 or c.lower > 0.0):
            wp = WorldPlan(solved["plan"], c, "free")
        elif budget.expired():
            errors[index] = _over_budget(index, budget)
            continue
        else:
            t1 = time.perf_counter()
            try:
                wp = plan_in_world(
                    table,
                    solved["start"],
                    solved["goal"],
                    world,
                    clearance,
                    (),
                    None if words is None else list(words),
                    deadline=deadline,
                )
            except CoreError as exc:
                errors[index] = _core_error(index, exc, body)
                continue
            except Exception as exc:
                errors[index] = _bug(index, exc, body)
                continue
            solved = dict(solved, plan=wp.plan, solve_ms=solved["solve_ms"] + (time.perf_counter() - t1) * 1e3)
        out.append((index, body, dict(solved, world=wp, world_map=world, clearance=clearance)))
    return out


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
        'for 10000 compact items). `format: "columnar"` answers one array per field across the planned '
        "items (BatchColumnarResponse; docs/batch.md shows how to load it into numpy or pandas). A client "
        "that sends `Accept-Encoding: gzip` gets answers of 64 KiB or more gzip-encoded. A list answer of more "
        "than 2 MiB is sent while it is written (chunked transfer encoding, no Content-Length). `obstacles`, `keep_in` "
        "and `clearance` at the top level are shared by every "
        "item: each path keeps the clearance (certified in `checks.min_clearance`), or the item gets a per-item "
        "error (`invalid_input` for a start or goal in an obstacle, `no_path`)."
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
    with paused(state.settings.gc_pause):  # the items, columns and answer hold no cycles (service.gcpause)
        if body.frame == "wgs84":
            geo_map = None
            if has_world(body):  # the map in [lon, lat] (service/geo_world.py)
                from fastapi.exceptions import RequestValidationError

                from ..geo_schemas import GeoMapFields
                from ..geo_world import GeoMap

                try:
                    lonlat = GeoMapFields.model_validate(
                        {
                            "obstacles": None
                            if body.obstacles is None
                            else [o.model_dump(exclude_none=True) for o in body.obstacles],
                            "keep_in": None if body.keep_in is None else body.keep_in.model_dump(exclude_none=True),
                        }
                    )
                except ValidationError as exc:
                    raise RequestValidationError([{**e, "loc": ("body", *e["loc"])} for e in exc.errors()]) from None
                geo_map = GeoMap.of(lonlat.obstacles, lonlat.keep_in, body.clearance, state.settings)
            planned, answers, errors = _plan_geo(
                items, state.cache, budget, body.samples, state.settings.max_samples, state.settings, geo_map
            )
        else:
            world = world_from_request(body.obstacles, body.keep_in, state.settings) if has_world(body) else None
            # an item that names another frame than the batch's, or carries its own map: its own error
            if isinstance(items, DecodedItems):  # read into columns by the fast path (all valid, none of them)
                wrong, cols = set(), items.columns
            else:
                wrong = _own_frame_or_map(items)
                cols = parse_items([None if i in wrong else raw for i, raw in enumerate(items)] if wrong else items)
            planned, answers, errors = _plan_items(
                items, cols, state.cache, budget, body.samples, state.settings.max_samples, world, body.clearance
            )
            for i in wrong:
                raw = items[i]
                own = [f for f in OBSTACLE_FIELDS if f in raw]
                try:
                    _validate_item(raw, "local")
                    errors[i] = _core_error(i, InvalidInput(own[0], _OWN_WORLD), raw)
                except InvalidInput as exc:
                    errors[i] = _core_error(i, exc, raw)
                except ValidationError as exc:
                    errors[i] = _validation_error(i, exc)
        budget.record()
        if planned is None or (body.samples and planned.samples is None):
            planned = _nothing_planned()
        accept_encoding = request.headers.get("accept-encoding")
        if body.format == "columnar":
            return compressed(write_columnar(planned, len(items), errors, body.samples, answers), accept_encoding)
        # a large list answer is sent while its later pieces are written (service.streaming)
        # an HTTP/1.0 client (nginx's default proxy_http_version among them) reads no chunked answer
        http_1_0 = request.scope.get("http_version") == "1.0"
        piece_bytes = 0 if http_1_0 else state.settings.stream_piece_kb * 1024
        count, pieces = write_list_pieces(planned, len(items), errors, body.samples, answers, piece_bytes)
        return piecewise(count, pieces, accept_encoding, state.settings.gc_pause)


def _nothing_planned() -> Planned:
    from ..batch_planned import Planned

    z = np.zeros(0)
    return Planned(
        index=np.zeros(0, dtype=np.int64),
        word=[],
        length=z,
        dubins_word=[],
        dubins_length=z,
        params=np.zeros((0, 5)),
        seg_mask=np.zeros((0, 1), dtype=bool),
        seg_kind=np.zeros((0, 1), dtype=np.int8),
        seg_s0=np.zeros((0, 1)),
        seg_length=np.zeros((0, 1)),
        seg_k0=np.zeros((0, 1)),
        seg_k1=np.zeros((0, 1)),
        turn_mask=np.zeros((0, 1), dtype=bool),
        turn_angle=np.zeros((0, 1)),
        turn_left=np.zeros((0, 1), dtype=bool),
        turn_kind=np.zeros((0, 1), dtype=np.int8),
        turn_peak=np.zeros((0, 1)),
        checks={
            k: z
            for k in (
                "end_position_error",
                "end_heading_error",
                "max_abs_curvature",
                "max_abs_curvature_rate",
                "max_abs_curvature_accel",
            )
        }
        | {"within_limits": np.zeros(0, dtype=bool)},
        solve_ms=z,
        samples={k: z for k in ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")},
        guidance={
            k: z
            for k in (
                "speed",
                "duration",
                "t",
                "turn_rate",
                "lateral_accel",
                "lateral_jerk",
                "cost_lateral_accel_squared",
                "cost_lateral_jerk_squared",
                "cost_turn_rate_squared",
            )
        },
        sample_offsets=np.zeros(1, dtype=np.int64),
    )


def route() -> APIRoute:
    """The APIRoute of POST /plan/batch (its endpoint is :func:`plan_batch`), for
    :class:`service.batch_fastpath.BatchFastPath`."""
    return next(
        r
        for r in router.routes
        if isinstance(r, APIRoute) and r.path == "/plan/batch" and "POST" in r.methods  # type: ignore[operator]  # always set
    )
