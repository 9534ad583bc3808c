"""POST /plan: the smooth Dubins approximation between two poses, or through via points.

A plain ``def`` route: FastAPI runs it in its thread pool, so the CPU-bound
solve never blocks the event loop.  The answer is a dict of numpy arrays
rendered by :class:`~service.responses.StrictJSONResponse` (orjson, refuses
NaN/Infinity).  A plain valid request (JSON, no query string) reaches :func:`plan`
through :class:`service.fastpath.PlanFastPath` instead of FastAPI's request
handling (same thread pool, same answers); everything else through FastAPI.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
from fastapi import APIRouter, Body, Query, Request
from fastapi.routing import APIRoute
from starlette.responses import Response

from smoothpath.core.errors import InvalidInput, SolverFailure

from .. import base64_columns, binary_columns
from .. import geojson as plan_geojson
from .. import svg as plan_svg
from ..errors import LimitExceeded, ServiceNotReady, remember_request, step_too_fine
from ..geo_schemas import GeoPlanResponse, PlanBody
from ..limits import Budget, documented_errors, route_slot
from ..obstacle_schemas import has_world, world_from_request
from ..plan_schemas import PlanRequest, PlanResponse, Pose
from ..responses import StrictJSONResponse
from ..schemas import DEFAULT_SAMPLE_COUNT

if TYPE_CHECKING:
    from smoothpath.core.geometry.path import Segment
    from smoothpath.core.geometry.table_cache import PoseTableCache
    from smoothpath.core.planners.route import RoutePlan
    from smoothpath.core.planners.two_pose import Plan
    from smoothpath.core.shapes.ramp_tuning import RampTuning
    from smoothpath.core.world.polygons import World

    from ..geo_plan import GeoMission

router = APIRouter(tags=["plan"])

UNITS = {"length": "m", "angle": "rad", "curvature": "1/m", "curvature_rate": "1/m^2", "curvature_accel": "1/m^3"}
_SAMPLED = ("x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
_ERRORS: dict[int | str, dict[str, Any]] = documented_errors(
    invalid=(
        "`invalid_input`: the input is malformed or cannot be planned with (an invalid polygon, a start, goal "
        "or via point inside an obstacle, outside keep_in or nearer than clearance; a query parameter other "
        "than `format`, or `format` given twice); `limit_exceeded`: more "
        "samples than max_samples (SMOOTHPATH_MAX_SAMPLES, default 100000), more via points than "
        "max_waypoints (SMOOTHPATH_MAX_WAYPOINTS, default 50), more obstacles than max_obstacles "
        "(SMOOTHPATH_MAX_OBSTACLES, default 1000) or more positions than max_obstacle_vertices "
        "(SMOOTHPATH_MAX_OBSTACLE_VERTICES, default 20000); `no_path`: no path keeps the clearance "
        "from the obstacles and keep_in within the solve-time budget (the message says what blocked it). "
        "`message` and `field` name the field."
    ),
    busy=(
        "`busy`: the worker is already solving max_concurrent_routes routes through via points "
        "(SMOOTHPATH_MAX_CONCURRENT_ROUTES, default 2; Retry-After: 2)"
    ),
)


def _pose(p: Pose) -> tuple[float, float, float]:
    return (p.x, p.y, p.heading)


def solve(body: PlanRequest, cache: PoseTableCache) -> dict[str, Any]:
    """Plan ``body`` with tables from ``cache``; returns the core objects and timing."""
    from smoothpath.core.planners.two_pose import plan_two_pose
    from smoothpath.core.shapes.tuning import Limits, tune

    lim = body.limits
    tuning = tune(
        Limits(lim.max_curvature, lim.max_curvature_rate, lim.max_curvature_accel), body.shape.c, body.shape.family
    )
    table = cache.get(tuning)
    t0 = time.perf_counter()
    start, goal = _pose(body.start), _pose(body.goal)
    if body.waypoints:
        if body.words is not None:
            raise InvalidInput("words", "restricting words is only supported without waypoints")
        from smoothpath.core.planners.route import plan_route

        vias = [(w.x, w.y) for w in body.waypoints]
        plan: Plan | RoutePlan = plan_route(table, start, vias, goal, crossing="mid_turn")
    else:
        plan = plan_two_pose(table, start, goal, body.words)
    return {
        "tuning": tuning,
        "table": table,
        "plan": plan,
        "start": start,
        "goal": goal,
        "solve_ms": (time.perf_counter() - t0) * 1e3,
    }


def solve_in_world(body: PlanRequest, cache: PoseTableCache, world: World, deadline: float) -> dict[str, Any]:
    """:func:`solve` with obstacles and a keep-in polygon (``world``, a core World): the path that
    keeps ``body.clearance`` (core.planners.obstacles), planned until ``deadline``
    (``time.perf_counter()`` s)."""
    from smoothpath.core.planners.obstacles import plan_in_world
    from smoothpath.core.shapes.tuning import Limits, tune

    lim = body.limits
    tuning = tune(Limits(lim.max_curvature, lim.max_curvature_rate, lim.max_curvature_accel), body.shape.c)
    table = cache.get(tuning)
    t0 = time.perf_counter()
    start, goal = _pose(body.start), _pose(body.goal)
    found = plan_in_world(
        table, start, goal, world, body.clearance, [(w.x, w.y) for w in body.waypoints], body.words, deadline=deadline
    )
    return {
        "tuning": tuning,
        "table": table,
        "plan": found.plan,
        "start": start,
        "goal": goal,
        "world": found,
        "world_map": world,
        "clearance": body.clearance,
        "solve_ms": (time.perf_counter() - t0) * 1e3,
    }


def solve_guarded(body: PlanRequest, state: Any, world: World | None = None) -> dict[str, Any]:
    """:func:`solve` within the server's limits: via points capped at max_waypoints, routes take one
    of the worker's route slots (else 503 busy), and the solve must fit the solve-time budget
    (else 503 over_budget, before any sample is built).  ``world``: the request's map already
    parsed (a wgs84 request's, in its plane), else parsed here from ``body``."""
    settings = state.settings
    budget = Budget(settings.solve_budget_s, route="/plan")
    if world is not None or has_world(body):
        if world is None:
            world = world_from_request(body.obstacles, body.keep_in, settings)
        if len(body.waypoints) > settings.max_waypoints:
            raise LimitExceeded(
                "waypoints",
                (
                    f"at most {settings.max_waypoints} via points (the server's max_waypoints: a route costs up "
                    f"to ~0.2 s of CPU per via point), got {len(body.waypoints)}; split the route"
                ),
            )
        with route_slot(state.route_slots, settings.max_concurrent_routes):
            solved = solve_in_world(body, state.cache, world, budget.t0 + settings.solve_budget_s)
        budget.check(
            "planning this request", "Send fewer via points or obstacles, or retry when the server is less loaded"
        )
        return solved
    if body.waypoints:
        if len(body.waypoints) > settings.max_waypoints:
            raise LimitExceeded(
                "waypoints",
                (
                    f"at most {settings.max_waypoints} via points (the server's max_waypoints: a route costs up "
                    f"to ~0.2 s of CPU per via point), got {len(body.waypoints)}; split the route"
                ),
            )
        with route_slot(state.route_slots, settings.max_concurrent_routes):
            solved = solve(body, state.cache)
        budget.check("planning this request", "Send fewer via points, or retry when the server is less loaded")
        return solved
    solved = solve(body, state.cache)
    budget.check("planning this request")
    return solved


def build_answer(
    body: PlanRequest, solved: dict[str, Any], max_samples: int, with_samples: bool = True
) -> dict[str, Any]:
    """The /plan answer for a solved request (samples and guidance optional)."""
    from smoothpath.core.checks import end_missed, path_checks
    from smoothpath.core.geometry.path import sample_positions
    from smoothpath.core.guidance import comfort_speed, cost_terms, guidance

    tuning, plan, goal = solved["tuning"], solved["plan"], solved["goal"]
    path = plan.path
    checks = path_checks(path, goal, tuning)
    missed = end_missed(checks, tuning.k_max, path.length)
    if missed is not None:  # a wrong answer is never sent (core.checks.END_ERROR_RTOL)
        raise SolverFailure(None, missed)
    route = hasattr(plan, "waypoint_s")  # a RoutePlan (via points, or around obstacles)
    if route:
        from smoothpath.core.planners.route import waypoint_errors

        checks["waypoint_errors"] = [float(e) for e in waypoint_errors(plan, [(w.x, w.y) for w in body.waypoints])]
        if not body.waypoints:  # a two-pose request routed around obstacles
            checks["waypoint_errors"] = []
        dubins = {
            "word": plan.dubins_word,
            "length": float(plan.dubins_length),
            "waypoint_headings": [float(h) for h in plan.dubins_headings],
        }
        waypoint_s = [float(s) for s in plan.waypoint_s]
    else:
        checks["waypoint_errors"] = []
        dubins = {"word": plan.dubins.word, "length": float(plan.dubins.length), "waypoint_headings": []}
        waypoint_s = []
    parameters = {
        "c": tuning.c,
        "transition_length": tuning.transition_length,
        "max_curvature": tuning.k_max,
        "max_curvature_rate": tuning.max_curvature_rate,
        "max_curvature_accel": tuning.max_curvature_accel,
    }
    if tuning.family == "ramp":
        segments = ramp_segments(path.segments)
        bounded = ramp_parameters(parameters, tuning)
        if not bounded or not math.isfinite(checks["max_abs_curvature_accel"]):
            checks["max_abs_curvature_accel"] = None  # strict JSON: unbounded is null, and said so
    else:
        segments = [
            {
                "kind": g.kind,
                "s0": g.s0,
                "length": g.length,
                "curvature_start": g.curvature_start,
                "curvature_end": g.curvature_end,
                "c": g.c,
            }
            for g in path.segments
        ]
    found = solved.get("world")
    if found is not None:
        checks["min_clearance"] = found.clearance.lower
        checks["min_clearance_s"] = found.clearance.s
        world = solved["world_map"]
        avoidance = {
            "method": found.method,
            "clearance": solved["clearance"],
            "via_points": [[x, y] for x, y in found.via_points],
            "nearest": world.name(found.clearance.owner) if found.clearance.owner >= -1 else None,
        }
    else:
        checks["min_clearance"] = None
        checks["min_clearance_s"] = None
        avoidance = None
    answer = {
        "word": plan.word,
        "length": float(plan.length),
        "dubins": dubins,
        "parameters": parameters,
        "segments": segments,
        "turns": [
            {"direction": t.direction, "angle": t.angle, "kind": t.kind, "peak_curvature": t.peak_curvature}
            for t in plan.turns
        ],
        "waypoint_s": waypoint_s,
        "checks": checks,
        "avoidance": avoidance,
        "solve_time_ms": solved["solve_ms"],
        "units": UNITS,
    }
    if not with_samples:
        return answer
    sampling = body.sampling
    step = sampling.step if sampling is not None else None
    count = sampling.count if sampling is not None else DEFAULT_SAMPLE_COUNT
    if step is None and count > max_samples:  # type: ignore[operator]  # Sampling sets count when not step
        raise LimitExceeded("sampling.count", f"must be at most {max_samples} (the server's max_samples)")
    if step is not None and path.length / step + 2 > max_samples:
        raise step_too_fine(path.length, path.length / max(max_samples - 2, 1), max_samples)
    s = sample_positions(path.length, step, None if step is not None else count)
    sampled = path.sample(s)
    answer["samples"] = {"s": s, **{k: sampled[k] for k in _SAMPLED}}
    comfort = body.comfort
    v = comfort_speed(
        path, body.speed, comfort.max_lateral_accel if comfort else None, comfort.max_lateral_jerk if comfort else None
    )
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # checked just below
        g = guidance(sampled, s, v)
        answer["guidance"] = {"speed": v, "duration": path.length / v, **g, "cost": cost_terms(path, v)}
    _check_guidance(answer["guidance"], body, v, path.length)
    return answer


def ramp_segments(segments: Sequence[Segment]) -> list[dict[str, Any]]:
    """A ramp path's segments as answered: a ramp also carries its ``ramp_length`` (m)."""
    out = []
    for g in segments:
        seg = {
            "kind": g.kind,
            "s0": g.s0,
            "length": g.length,
            "curvature_start": g.curvature_start,
            "curvature_end": g.curvature_end,
            "c": g.c,
        }
        if g.kind == "ramp":
            seg["ramp_length"] = g.ramp_length
        out.append(seg)
    return out


def ramp_parameters(parameters: dict[str, Any], tuning: RampTuning) -> bool:
    """Add the ramp's family, ramp length and acceleration flag to ``parameters`` (in place): an
    unbounded acceleration (the clothoid limit) is null with ``curvature_accel_bounded`` false,
    never Infinity.  Returns whether it is bounded."""
    bounded = math.isfinite(tuning.max_curvature_accel)
    parameters.update(family="ramp", ramp_length=tuning.ramp_length, curvature_accel_bounded=bounded)
    if not bounded:
        parameters["max_curvature_accel"] = None
    return bounded


def _check_guidance(g: dict[str, Any], body: PlanRequest, v: float, length: float) -> None:
    """The path is finite and checked; a non-finite guidance number can only come from an extreme
    ``speed`` (or one the ``comfort`` limits lowered that far): name that field, as a 422."""
    values = [g["speed"], g["duration"], *g["cost"].values()]
    arrays = [g[key] for key in ("t", "turn_rate", "lateral_accel", "lateral_jerk")]
    if all(math.isfinite(float(x)) for x in values) and all(np.isfinite(a).all() for a in arrays):
        return
    field = "comfort" if v < body.speed else "speed"
    raise InvalidInput(
        field,
        (
            f"gives a guidance speed of {v:.3g} m/s, at which the time law of this {length:.6g} m path "
            "overflows float64 (its travel time or a cost term is not finite); ask for a higher speed"
            + (" or looser comfort limits" if field == "comfort" else "")
        ),
    )


@router.post(
    "/plan",
    response_model=PlanResponse | GeoPlanResponse,
    summary="Plan a smooth path between two poses (optionally through via points)",
    description=(
        "Returns the shortest smooth approximation of the Dubins path found: curvature, its rate and "
        "its acceleration stay within `limits` everywhere, the path ends exactly at `goal` (and crosses "
        "every via point exactly). With `obstacles`, `keep_in` and `clearance` the path keeps the clearance "
        "from them, certified by `checks.min_clearance` (docs/obstacles.md). Lengths in m, angles in rad, "
        "curvature in 1/m. Samples are columnar "
        "arrays of equal length, at most the server's max_samples (default 100000). Limits: the body at "
        "most max_body_bytes (default 4 MiB), at most max_waypoints via points (default 50), routes "
        "through via points at most max_concurrent_routes at once per worker (default 2), and the "
        'solve within the solve-time budget (default 10 s); see the error answers. With `"frame": '
        '"wgs84"` the poses are latitude, longitude and course (deg, clockwise from true north): the path '
        "is planned in a transverse Mercator plane centred on the mission and the samples gain `lat`, `lon` "
        "and `course` columns (GeoPlanRequest, GeoPlanResponse, docs/geographic.md). With `Accept: "
        f"{base64_columns.MEDIA_TYPE}` the sample and guidance columns are base64 float64 strings, and with "
        f"`Accept: {binary_columns.MEDIA_TYPE}` raw float64 after a one-line JSON head "
        "(the same values to the bit, read without parsing decimal numbers; docs/api.md)."
    ),
    responses={
        **_ERRORS,
        200: {
            **plan_svg.OPENAPI_RESPONSES[200],
            "content": {
                **plan_svg.OPENAPI_RESPONSES[200]["content"],
                **base64_columns.OPENAPI_CONTENT,
                **binary_columns.OPENAPI_CONTENT,
            },
            "description": (
                "The plan (JSON; with base64 float64 columns when Accept asks for "
                f"{base64_columns.MEDIA_TYPE}, or raw float64 columns after a JSON head for "
                f"{binary_columns.MEDIA_TYPE}), its drawing (SVG) with `format=svg`, or GeoJSON with "
                "`format=geojson`."
            ),
        },
    },
)
def plan(
    body: Annotated[PlanBody, Body()],
    request: Request,
    output: Annotated[plan_svg.Format | None, Query(alias="format", description=plan_svg.FORMAT_DESCRIPTION)] = None,
) -> Response:
    remember_request(request, body)
    state = request.app.state
    if not getattr(state, "ready", False) or getattr(state, "cache", None) is None:
        raise ServiceNotReady()
    mission: GeoMission | None = None
    local = body
    if body.frame == "wgs84":  # planned in its plane (service/geo_plan.py)
        from ..geo_plan import to_local

        (found,) = to_local([body], state.settings)
        if isinstance(found, InvalidInput):
            raise found
        mission = found
        local = mission.local
    solved = solve_guarded(local, state, None if mission is None else mission.world(state.settings))
    if mission is not None:
        mission.check_path(solved["plan"].path)
    answer = build_answer(local, solved, state.settings.max_samples)
    if mission is not None:
        mission.decorate(answer)
    accept = request.headers.get("accept")
    # format=geojson (or Accept: application/geo+json): a FeatureCollection, see service/geojson.py
    if plan_geojson.wants_geojson(output, accept):
        return plan_geojson.geojson_response(body, local, answer)
    # format=svg (or Accept: image/svg+xml): the path drawing instead, see service/svg.py
    if plan_svg.wants_svg(output, accept):
        return plan_svg.svg_response(local, answer)
    if output is None:  # the columns as base64 strings, or after a JSON head, when Accept asks for it
        chosen = binary_columns.representation(accept)
        if chosen == "binary":
            return Response(binary_columns.render(answer), media_type=binary_columns.MEDIA_TYPE)
        if chosen == "base64":
            return Response(base64_columns.render(answer), media_type=base64_columns.MEDIA_TYPE)
    return StrictJSONResponse(answer)


def route() -> APIRoute:
    """The APIRoute of POST /plan (its endpoint is :func:`plan`), for :class:`service.fastpath.PlanFastPath`."""
    return next(
        r
        for r in router.routes
        if isinstance(r, APIRoute) and r.path == "/plan" and "POST" in r.methods  # type: ignore[operator]  # always set
    )
