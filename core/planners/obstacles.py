"""Smooth paths that keep a clearance from obstacles and stay inside a keep-in polygon.

The planner tries, in order, and returns the first path whose *certified* clearance
(:func:`core.world.clearance.certified_clearance`, a true lower bound of the distance of the whole
path to the obstacles and to the keep-in boundary) is at least the requested one:

1. ``"free"``: the obstacle-free answer itself (:func:`core.planners.two_pose.plan_two_pose`, or the
   route through the via points of :func:`core.planners.route.plan_route`);
2. ``"word"`` (two poses): the other candidate words of the same two poses, shortest first (at
   most ``MAX_WORDS``);
3. ``"route"``: a route around the obstacles.  The free space of a point keeping ``clearance +
   margin`` is built (:class:`core.world.roadmap.Roadmap`: obstacles grown, keep-in shrunk), its
   shortest polyline through the start, the via points and the goal is found and pulled taut, and
   its corners become extra via points of a smooth route with free headings at them
   (:mod:`core.planners.route_midturn`, each corner crossed in the middle of a turn, seeded with
   the bisector of the corner; the zero-curvature construction of :mod:`core.planners.route` where
   that fails).  The route is certified; where it clips, the polyline's point nearest to the
   clipping place is added as one more via point (at most ``REPAIRS`` times), and then the next,
   larger margin of ``MARGINS`` is tried.

Everything stops at the deadline (``time.perf_counter()`` seconds) and raises
:class:`core.errors.NoPath` with what blocked the best attempt: the obstacles closing every way at
the smallest margin, or the nearest obstacle of the best route.  A start, goal or via point inside
an obstacle, outside the keep-in polygon or nearer than the clearance is an ``InvalidInput``
naming it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from ..dubins import DubinsPath, RouteResult, dubins_shortest
from ..errors import InvalidInput, NoPath
from ..geometry.pose_table import PoseTable
from ..words.candidates import Candidate
from ..words.fast_csc import FAR_FACTOR
from ..world.clearance import Clearance, certified_clearance
from ..world.polygons import World
from ..world.roadmap import Roadmap
from . import near as _near
from . import route as _route
from . import two_pose as _pl
from .route import RoutePlan
from .route_midturn import plan_mid_turn
from .two_pose import Plan

__all__ = ["WorldPlan", "plan_in_world", "MAX_WORDS", "MARGINS", "REPAIRS", "METHODS"]

TWO_PI = 2.0 * math.pi
#: Candidate words tried after the obstacle-free answer (two poses).
MAX_WORDS = 12
#: Margins (turning radii) added to the clearance when growing the obstacles, in order.
MARGINS = (0.25, 0.6, 1.2, 2.0)
#: Extra via points added to one route where it clips, before the next margin.
REPAIRS = 4
#: A clear route longer than this times the preferred (mid-turn) one is returned only when no
#: repair of the preferred one clears.
DETOUR = 1.3
#: Merges of near corners tried when the mid-turn route does not fit (core.planners.route_midturn).
MERGES = 3
#: A polyline corner turning less than this (rad) is not made a via point.
STRAIGHT_CORNER = 1e-3
#: How an answer was found (WorldPlan.method).
METHODS = ("free", "word", "route")


@dataclass(frozen=True)
class WorldPlan:
    """A path clear of the world: ``plan`` (a two-pose Plan or a RoutePlan whose via points are the
    caller's), its certified ``clearance``, the ``method`` that found it, the ``via_points`` the
    planner added (m, in path order) and the routes it ``attempts``-ed."""

    plan: Plan | RoutePlan
    clearance: Clearance
    method: str
    via_points: tuple = ()
    attempts: int = 0


def _is_clear(c: Clearance, clearance: float) -> bool:
    return c.lower >= clearance and (clearance > 0.0 or c.lower > 0.0)


def plan_in_world(
    table: PoseTable,
    start: Sequence[float],
    goal: Sequence[float],
    world: World,
    clearance: float = 0.0,
    via_points: Iterable[Iterable[float]] = (),
    words: Collection[str] | None = None,
    deadline: float | None = None,
) -> WorldPlan:
    """The shortest path found that keeps ``clearance`` (m) from ``world`` (module docstring).

    Raises
    ------
    InvalidInput
        A start, goal or via point in an obstacle, outside the keep-in polygon, or nearer than
        the clearance (field ``start``, ``goal``, ``waypoints[i]``); ``clearance`` not finite >= 0.
    NoPath
        No path found that keeps the clearance, before the deadline.
    """
    if not (math.isfinite(clearance) and clearance >= 0.0):
        raise InvalidInput("clearance", "must be a finite number >= 0 (m)")
    vias = [tuple(map(float, v)) for v in via_points]
    world.check_point(start, "start", clearance)
    world.check_point(goal, "goal", clearance)
    for i, v in enumerate(vias):
        world.check_point(v, f"waypoints[{i}]", clearance)
    plan: Plan | RoutePlan
    if vias:
        if words is not None:
            raise InvalidInput("words", "restricting words is only supported without waypoints")
        plan = _route.plan_route(table, start, vias, goal, crossing="mid_turn")
    else:
        plan = _pl.plan_two_pose(table, start, goal, words)
    best = certified_clearance(plan.path, world)
    if _is_clear(best, clearance):
        return WorldPlan(plan, best, "free")
    if not vias:
        found = _other_words(table, start, goal, world, clearance, words, plan.word)
        if found is not None:
            return found
    return _around(table, start, goal, vias, world, clearance, deadline, best)


# -- 2. other words ----------------------------------------------------------------------
def _word_candidates(
    table: PoseTable, start: Sequence[float], goal: Sequence[float], words: Collection[str] | None
) -> list[Candidate]:
    """Every candidate (length, word, elements) of the two poses the planner finds, shortest first."""
    k = table.tuning.k_max
    p, th = _pl._normalise(start, goal, k)
    allowed = _pl.SMOOTH_WORDS if words is None else tuple(words)
    if abs(p) <= FAR_FACTOR * table.reach:
        cands = _near.near_candidates(table, np.array([p]), np.array([th]), allowed)[0]
    else:
        cands = _pl._candidates(table, p, th, allowed)
    return sorted(cands, key=lambda c: c[0])


def _other_words(
    table: PoseTable,
    start: Sequence[float],
    goal: Sequence[float],
    world: World,
    clearance: float,
    words: Collection[str] | None,
    chosen: str,
) -> WorldPlan | None:
    tried = 0
    for _length, word, elems in _word_candidates(table, start, goal, words):
        if tried >= MAX_WORDS:
            break
        tried += 1
        try:
            plan = _pl.assemble(table, start, goal, word, elems, words)
        except ValueError:
            continue
        if plan.word == chosen and tried == 1:
            continue
        c = certified_clearance(plan.path, world)
        if _is_clear(c, clearance):
            return WorldPlan(plan, c, "word")
    return None


# -- 3. routes around the obstacles --------------------------------------------------------
def _bisectors(points: np.ndarray, start: Sequence[float], goal: Sequence[float]) -> list[float]:
    """Heading at each interior point of a polyline: the bisector of its two edges."""
    out = []
    for i in range(1, points.shape[0] - 1):
        a = math.atan2(*(points[i] - points[i - 1])[::-1])
        b = math.atan2(*(points[i + 1] - points[i])[::-1])
        out.append(a + 0.5 * math.remainder(b - a, TWO_PI))
    return out


def _smooth(
    table: PoseTable, start: Sequence[float], goal: Sequence[float], poly: np.ndarray, user: list[int]
) -> Iterator[tuple[RoutePlan, np.ndarray, list[int]]]:
    """The smooth route through the interior points of ``poly`` (start ... goal): mid-turn
    (seeded along the polyline, then by the Dubins route at the corners' bisectors); where it
    fails, the two nearest consecutive added corners are merged into their midpoint (at most
    ``MERGES`` times: corners nearer than a turn fits between); the zero-curvature route of the
    polyline as it came otherwise (also after a merged one).  Yields (RoutePlan, polyline, user
    indices), every interior point of the polyline a via point, the preferred first."""
    first = (poly, user)
    for _ in range(MERGES + 1):
        plan = _mid_turn(table, start, goal, poly)
        if plan is not None:
            yield plan, poly, user
            if poly is first[0]:
                return
            break
        merged = _merge_nearest(poly, user)
        if merged is None:
            break
        poly, user = merged
    yield _zero_curvature(table, start, goal, first[0]), first[0], first[1]


def _references(
    table: PoseTable, start: Sequence[float], goal: Sequence[float], poly: np.ndarray
) -> tuple[
    list[tuple[float, ...]],
    list[float],
    RouteResult,
    list[Sequence[float]],
    list[int],
    tuple[float, list[float], str],
]:
    k = table.tuning.k_max
    vias = [tuple(map(float, v)) for v in poly[1:-1]]
    heads = _bisectors(poly, start, goal)
    poses = [tuple(start)] + [(x, y, h) for (x, y), h in zip(vias, heads)] + [tuple(goal)]
    legs = [dubins_shortest(a, b, k) for a, b in zip(poses[:-1], poses[1:])]
    ref = RouteResult(float(sum(g.length for g in legs)), np.array(heads), legs)
    tol = _route.DUPLICATE_TOL * max(1.0, 1.0 / k)
    free, node_of = _route._merge(start, vias, goal, tol)
    reference = (ref.length, heads, "".join(g.word for g in legs if g.length > 0.0))
    return vias, heads, ref, free, node_of, reference


def _mid_turn(table: PoseTable, start: Sequence[float], goal: Sequence[float], poly: np.ndarray) -> RoutePlan | None:
    k = table.tuning.k_max
    vias, heads, ref, free, node_of, reference = _references(table, start, goal, poly)
    if len(free) != len(vias):
        return None
    for seed in (_polyline_seed(poly, start, goal, k), ref):
        try:
            mt = plan_mid_turn(table, start, vias, goal, seed)
        except (ValueError, FloatingPointError):
            mt = None
        if mt is not None:
            return _route._mid_turn_plan(mt, start, free, goal, node_of, k, reference)
    return None


def _zero_curvature(table: PoseTable, start: Sequence[float], goal: Sequence[float], poly: np.ndarray) -> RoutePlan:
    k = table.tuning.k_max
    vias, heads, ref, free, node_of, reference = _references(table, start, goal, poly)
    h0 = [heads[node_of.index(j)] for j in range(len(free))]
    return _route._zero_curvature_plan(table, start, free, goal, node_of, h0, False, k, reference)


def _merge_nearest(poly: np.ndarray, user: list[int]) -> tuple[np.ndarray, list[int]] | None:
    """``poly`` with its two nearest consecutive interior points that are not the caller's merged into
    their midpoint, or None when there are no such two."""
    inner = poly[1:-1]
    if inner.shape[0] < 2:
        return None
    gaps = np.hypot(*np.diff(inner, axis=0).T)
    mine = set(user)
    for j in np.argsort(gaps).tolist():
        if j in mine or j + 1 in mine:
            continue
        mid = 0.5 * (inner[j] + inner[j + 1])
        new = np.concatenate([poly[: j + 1], mid[None], poly[j + 3 :]])
        return new, [u - 1 if u > j else u for u in user]
    return None


def _polyline_seed(poly: np.ndarray, start: Sequence[float], goal: Sequence[float], k: float) -> RouteResult:
    """A seed of the mid-turn solver that follows the polyline: straights along its edges, the turn
    at each corner its corner angle (half before the corner, half after), the start and goal turns
    from their headings to the first and last edges (the smaller way round)."""
    e = np.diff(poly, axis=0)
    phi = np.arctan2(e[:, 1], e[:, 0])
    d = np.empty(phi.size + 1)
    d[0] = math.remainder(phi[0] - start[2], TWO_PI)
    d[1:-1] = [math.remainder(b - a, TWO_PI) for a, b in zip(phi[:-1], phi[1:])]
    d[-1] = math.remainder(goal[2] - phi[-1], TWO_PI)
    pre = np.concatenate([[d[0]], 0.5 * d[1:-1]])
    post = np.concatenate([0.5 * d[1:-1], [d[-1]]])
    legs = []
    for a, b, ln in zip(pre, post, np.hypot(e[:, 0], e[:, 1])):
        word = ("L" if a >= 0 else "R") + "S" + ("L" if b >= 0 else "R")
        segs = (abs(a) / k, float(ln), abs(b) / k)
        legs.append(DubinsPath(word, segs, sum(segs)))
    return RouteResult(float(sum(g.length for g in legs)), np.array(phi[:-1] + 0.5 * d[1:-1]), legs)


def _user_only(plan: RoutePlan, user: list[int]) -> RoutePlan:
    """The RoutePlan with only the caller's via points (indices ``user`` of its via points) listed."""
    return replace(
        plan,
        waypoint_s=tuple(plan.waypoint_s[i] for i in user),
        via_headings=tuple(plan.via_headings[i] for i in user),
        dubins_headings=tuple(plan.dubins_headings[i] for i in user)
        if len(plan.dubins_headings) == len(plan.waypoint_s)
        else (),
    )


def _polyline(legs: Sequence[np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """One polyline of the legs without their straight-through corners (turning less than
    ``STRAIGHT_CORNER``), and the indices (among its interior points) of the leg ends."""
    pts = [legs[0][0]]
    user = []
    for j, leg in enumerate(legs):
        leg = _drop_straight(np.asarray(leg))
        pts += list(leg[1:])
        if j < len(legs) - 1:
            user.append(len(pts) - 2)  # the leg's last point, an interior point
    return np.array(pts), user


def _drop_straight(poly: np.ndarray) -> np.ndarray:
    """``poly`` without the interior vertices where it turns by less than ``STRAIGHT_CORNER``."""
    if poly.shape[0] <= 2:
        return poly
    keep = [0]
    for i in range(1, poly.shape[0] - 1):
        a = poly[i] - poly[keep[-1]]
        b = poly[i + 1] - poly[i]
        turn = abs(math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]))
        if turn > STRAIGHT_CORNER:
            keep.append(i)
    keep.append(poly.shape[0] - 1)
    return poly[keep]


def _insert(poly: np.ndarray, user: list[int], xy: ArrayLike) -> tuple[np.ndarray, list[int]]:
    """``poly`` with the point of its edges nearest to ``xy`` added (user indices kept)."""
    a, b = poly[:-1], poly[1:]
    d = b - a
    L2 = np.maximum((d * d).sum(axis=1), 1e-300)
    t = np.clip(((np.asarray(xy) - a) * d).sum(axis=1) / L2, 0.0, 1.0)
    q = a + t[:, None] * d
    e = int(np.argmin(np.hypot(*(q - np.asarray(xy)).T)))
    if t[e] <= 1e-6 or t[e] >= 1 - 1e-6:
        return poly, user
    poly = np.insert(poly, e + 1, q[e], axis=0)
    user = [u + 1 if u >= e else u for u in user]
    return poly, user


def _around(
    table: PoseTable,
    start: Sequence[float],
    goal: Sequence[float],
    vias: Sequence[Sequence[float]],
    world: World,
    clearance: float,
    deadline: float | None,
    free_clearance: Clearance,
) -> WorldPlan:
    k = table.tuning.k_max
    r = 1.0 / k
    points = np.array([start[:2]] + [v[:2] for v in vias] + [goal[:2]], dtype=float)
    pad = 4.0 * r + clearance
    attempts = 0
    blocked_at: float | None = None
    best: tuple[Clearance, RoutePlan | None] = (free_clearance, None)  # (the free answer's clearance)
    fallback: WorldPlan | None = None
    for margin in MARGINS:
        if deadline is not None and time.perf_counter() > deadline:
            break
        inflation = clearance + margin * r
        rm = Roadmap(world, inflation, points=points, pad=pad)
        rm.carve(points, world, clearance)
        legs = rm.polyline(points)
        if legs is None:
            # a mitred corner reaches past the obstacle's true offset and can close a gap that the
            # offset leaves open: the same margin with round corners
            rm = Roadmap(world, inflation, points=points, pad=pad, join="round")
            rm.carve(points, world, clearance)
            legs = rm.polyline(points)
        last = False
        if legs is None:
            blocked_at = inflation  # (a first failure: each one ends the loop)
            if attempts > 0:
                break
            # is there a way for a point at all? The exact offset of the obstacles by the clearance
            # (round corners: a mitred one reaches past it), each point's own room carved. If so,
            # its routes are tried, without a turning margin (a start or goal nearer an obstacle's
            # corner than the clearance and the margin can leave only so); if not, no path exists.
            tight = Roadmap(world, clearance, points=points, pad=pad, join="round")
            tight.carve(points, world, clearance)
            legs = tight.polyline(points)
            if legs is None:
                blocked_at = clearance
                break
            last = True
        poly, user = _polyline(legs)
        for _ in range(REPAIRS + 1):
            if deadline is not None and time.perf_counter() > deadline:
                break
            attempts += 1
            first: tuple[Clearance, RoutePlan, np.ndarray, list[int]] | None = None
            try:
                for plan, pl, us in _smooth(table, start, goal, poly, user):
                    c = certified_clearance(plan.path, world)
                    if best[1] is None or c.lower > best[0].lower:
                        best = (c, plan)
                    if _is_clear(c, clearance):
                        added = tuple(tuple(map(float, p)) for i, p in enumerate(pl[1:-1]) if i not in set(us))
                        found = WorldPlan(_user_only(plan, us), c, "route", added, attempts)
                        if first is None or plan.length <= DETOUR * first[1].length:
                            return found
                        # clear, but a detour (loops where the corners are too near): kept while
                        # the preferred route is repaired
                        if fallback is None or plan.length < fallback.plan.length:
                            fallback = found
                    if first is None:
                        first = (c, plan, pl, us)
            except (ValueError, InvalidInput):
                break
            if first is None:
                break
            c, plan, poly, user = first
            at = plan.path.sample(np.array([c.s]))
            poly2, user = _insert(poly, user, (float(at["x"][0]), float(at["y"][0])))
            if poly2 is poly:
                break
            poly = poly2
        if last:
            break
    if fallback is not None:
        return replace(fallback, attempts=attempts)
    raise NoPath(_blocking_field(world, best[0]), _why(world, clearance, blocked_at, best[0], attempts, deadline))


def _blocking_field(world: World, c: Clearance) -> str:
    return world.name(c.owner) if c.owner >= -1 else "obstacles"


def _why(
    world: World, clearance: float, blocked_at: float | None, c: Clearance, attempts: int, deadline: float | None
) -> str:
    late = deadline is not None and time.perf_counter() > deadline
    if blocked_at is not None and attempts == 0 and blocked_at <= clearance:
        return (
            f"no path keeps {clearance:g} m from the obstacles and the keep-in boundary: grown by the "
            "clearance, they close every way between the start, the via points and the goal (not even a "
            "point could pass)"
        )
    if blocked_at is not None and attempts == 0:
        return (
            f"no path keeps {clearance:g} m from the obstacles and the keep-in boundary: grown by "
            f"{blocked_at:.3g} m (the clearance and a turning margin), they close every way between "
            "the start, the via points and the goal"
        )
    text = (
        f"no smooth path found that keeps {clearance:g} m clearance"
        f"{' within the solve-time budget' if late else ''}: the best one ({attempts} route"
        f"{'s' if attempts != 1 else ''} tried) comes {max(c.lower, 0.0):.3g} m from "
        f"{world.name(c.owner) if c.owner >= -1 else 'an obstacle'}"
    )
    if blocked_at is not None:
        text += f"; grown by {blocked_at:.3g} m the obstacles close every way"
    return text
