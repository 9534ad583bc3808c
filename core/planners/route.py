"""Smooth routes through via points with free headings (POST /plan with waypoints).

A route goes from a start pose through via points ``(x, y)`` -- crossed
exactly, in order, heading free -- to a goal pose.  Two constructions are
computed and the shorter valid one is returned (``RoutePlan.crossing``):

- ``"mid_turn"`` (:mod:`core.planners.route_midturn`, the paper's Property 1): every via
  point is crossed in the middle of a symmetric turn, at the turn's peak
  curvature, with equal turning before and after it; a via point on a straight
  is crossed on a line.  The straight directions are solved by Newton with a
  tridiagonal Jacobian, seeded by the Dubins route.  It is close to the Dubins
  reference when consecutive points are a few turns apart, and it fails (then
  only the other construction is used) when the turns do not fit between the
  via points.
- ``"zero_curvature"``, below: smooth two-pose legs joined at the via points.

The zero-curvature construction is built from smooth
two-pose legs (:func:`core.planners.two_pose.plan_two_pose`) joined at the via points:

- **Junctions at zero curvature.**  Every leg starts and ends with
  ``k = k' = k'' = 0`` (it begins and ends with a line or a transition from or
  to zero), so joining legs keeps the curvature and its first two derivatives
  continuous, and every bound holds on the whole route because it holds on
  every leg.  The via points are therefore crossed at zero curvature, *not*
  in the middle of a turn at full curvature as the paper's Property 1
  suggests for the optimum: a route whose Dubins reference turns at a via
  point pays for a full rise and fall of the curvature there.  The cost is
  small for sparse via points (a few per cent over the Dubins reference) and
  large for via points denser than a turn (there the mid-turn construction
  is the shorter one).
- **Via headings.**  The initial headings are those of the near-optimal
  n-point Dubins route (:func:`core.dubins.dubins_route`, dynamic programming
  over a grid of ``REF_GRID`` headings plus refinement).  Then, unless
  ``refine=False``, cyclic coordinate descent shortens the smooth total:
  via heading i moves by a bounded local search (in the first sweep the
  directions to and from its neighbours are tried too -- exact for
  collinear points; then for each of ``SEARCH_STEPS`` the two neighbours and
  the vertex of the parabola through the three points), which re-plans only
  legs i and i+1.  The search runs on a
  fast surrogate of the leg length (the planner's CSC words, plus a CCC
  solution continued by Newton from the leg's current one); the point it
  picks is then re-planned exactly and kept only if the exact total
  decreases.  A fixed number of sweeps (``REFINE_SWEEPS``), a via point is
  skipped when neither it nor its neighbours changed since its last search,
  and a total budget of ``EVAL_BUDGET_PER_VIA`` surrogate evaluations per via
  point bound the cost linearly in the number of via points.
- **Repeated points.**  A via point equal (to ``DUPLICATE_TOL``) to the
  previous point -- the start or the previous via point -- is merged into it,
  and so is a last via point equal to the goal: the leg between identical
  positions with a free heading has zero length and takes the fixed
  heading.  Merged via points still get their ``waypoint_s`` (the same s as
  the point they repeat).
- **Reference.**  ``dubins_length`` is the shorter of the optimised Dubins
  route and the n-point Dubins length at the smooth path's own via headings;
  each smooth leg is at least as long as the Dubins path between its poses,
  so ``length >= dubins_length`` always.  For a mid-turn route the own
  reference is taken at the headings in the middle of the via turns.

The leg lengths are evaluated with the planner's internal word solvers
(``best_elements``, ``_normalise``, ``_csc_words``, ``_ccc_newton``,
``_assemble``) so that a trial heading costs a length solve, not
the assembly of a path; :func:`_leg_exact` chooses exactly the candidate
:func:`plan_two_pose` chooses (the tests check that).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..dubins import dubins_route, dubins_shortest
from ..errors import InvalidInput
from ..geometry.path import Path, reintegrate, segment_piece
from ..geometry.pose_table import PoseTable
from ..geometry.turn import TurnInfo
from ..words.candidates import Candidate, Element
from ..words.fast_csc import FAR_FACTOR
from . import two_pose as _pl
from .route_midturn import MidTurnRoute, plan_mid_turn
from .two_pose import Plan, plan_two_pose

__all__ = [
    "RoutePlan",
    "plan_route",
    "waypoint_errors",
    "MAX_VIA",
    "REF_GRID",
    "DUPLICATE_TOL",
    "SEARCH_STEPS",
    "REFINE_SWEEPS",
    "EVAL_BUDGET_PER_VIA",
    "CROSSINGS",
]

TWO_PI = 2.0 * math.pi
#: Default cap on the number of via points.
MAX_VIA = 1000
#: Headings per via point of the Dubins route's grid (initial headings and reference).
REF_GRID = 36
#: Via points this close (m, times max(1, 1/k_max)) to the previous point are merged.
DUPLICATE_TOL = 1e-12
#: Step sizes (rad) of the local heading search, in order.
SEARCH_STEPS = (0.4, 0.12, 0.03)
#: Most coordinate-descent sweeps over the via points.
REFINE_SWEEPS = 2
#: Newton iterations of the CCC continued from a leg's current solution.
CCC_WARM_ITERS = 8
#: Total surrogate evaluations allowed per via point (over all sweeps).
EVAL_BUDGET_PER_VIA = 32
#: A sweep gaining less than this (relative to the total) ends the refinement.
REFINE_GAIN_RTOL = 1e-9

#: Values of plan_route's ``crossing`` argument.
CROSSINGS = ("auto", "mid_turn", "zero_curvature")

_START, _GOAL = -1, -2

_Pose = tuple[float, float, float]
#: A via point (x, y), m.
_Point = Sequence[float]
#: A leg's CCC solution to continue: (word, d1, d2), normalised.
_Seed = tuple[str, float, float]
#: The optimised Dubins route: (length m, via headings rad, word).
_Reference = tuple[float, Sequence[float], str]


@dataclass(frozen=True)
class RoutePlan:
    """A smooth route through via points (lengths m, angles rad).

    ``crossing`` says how the via points are crossed: ``"zero_curvature"`` --
    ``legs`` are the two-pose plans between consecutive distinct points (a via
    point merged with its predecessor has no leg of its own), ``path`` is one
    Path from the start over all the legs' pieces and ``word`` their words
    joined; or ``"mid_turn"`` -- each via point is the middle of a turn (at its
    peak curvature), ``turns`` are the route's whole turns (start turn, the via
    turns, goal turn; those of zero amount left out), ``word`` is their letters
    with an S for each line, and ``legs`` is empty (neighbouring sub-problems
    share the via turns).
    """

    word: str
    length: float
    path: Path
    turns: tuple
    waypoint_s: tuple
    via_headings: tuple
    dubins_length: float
    dubins_headings: tuple
    legs: tuple
    dubins_word: str = ""
    crossing: str = "zero_curvature"


def _wrap(x: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (x + math.pi) % TWO_PI - math.pi


# -- input -----------------------------------------------------------------------------
def _pose(p: Iterable[float], name: str) -> _Pose:
    try:
        vals = tuple(float(v) for v in p)
    except (TypeError, ValueError):
        raise InvalidInput(name, "must be a pose (x, y, heading) of three finite numbers") from None
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise InvalidInput(name, "must be a pose (x, y, heading) of three finite numbers")
    return vals


def _via_list(via_points: Iterable[Iterable[float]] | None, max_via: int) -> list[tuple[float, float]]:
    if via_points is None:
        return []
    try:
        n = len(via_points)  # type: ignore[arg-type]  # an iterable without a length: TypeError, below
    except TypeError:
        via_points = list(via_points)
        n = len(via_points)
    if n > max_via:
        raise InvalidInput("waypoints", f"has {n} via points; at most {max_via} are allowed")
    out = []
    for i, p in enumerate(via_points):
        try:
            vals = tuple(float(v) for v in p)
        except (TypeError, ValueError):
            vals = ()
        if len(vals) != 2 or not all(math.isfinite(v) for v in vals):
            raise InvalidInput(f"waypoints[{i}]", "must be a point (x, y) of two finite numbers (m)")
        out.append(vals)
    return out


def _check_distances(points: Sequence[Sequence[float]], names: Sequence[str], k: float) -> None:
    for (a, b), name in zip(zip(points[:-1], points[1:]), names[1:]):
        d = math.hypot(b[0] - a[0], b[1] - a[1]) * k
        if not d <= _pl.MAX_NORMALISED_DISTANCE:
            raise InvalidInput(
                name,
                f"is too far from the previous point: the distance exceeds "
                f"{_pl.MAX_NORMALISED_DISTANCE:g} turning radii",
            )


def _merge(
    start: Sequence[float], vias: Sequence[_Point], goal: Sequence[float], tol: float
) -> tuple[list[_Point], list[int]]:
    """Distinct free via points and, for each via point, its node (index, _START or _GOAL)."""
    free: list[_Point] = []
    node_of: list[int] = []
    prev = start[:2]
    for v in vias:
        if math.hypot(v[0] - prev[0], v[1] - prev[1]) <= tol:
            node_of.append(node_of[-1] if node_of else _START)
        else:
            free.append(v)
            node_of.append(len(free) - 1)
            prev = v
    if free and math.hypot(free[-1][0] - goal[0], free[-1][1] - goal[1]) <= tol:
        last = len(free) - 1
        free.pop()
        node_of = [_GOAL if j == last else j for j in node_of]
    return free, node_of


# -- leg lengths -----------------------------------------------------------------------
def _leg_exact(table: PoseTable, a: Sequence[float], b: Sequence[float]) -> Candidate:
    """(length m, word, normalised elements) of the leg plan_two_pose(table, a, b) returns."""
    return _pl.best_elements(table, a, b)


def _leg_fast(table: PoseTable, a: Sequence[float], b: Sequence[float], ccc_seed: _Seed | None) -> float:
    """Surrogate leg length (m): best CSC, and a CCC continued from ``ccc_seed``.

    Every value is the length of a real solution; inf when it finds none (or
    when the planner's solvers raise for this trial, which the caller skips).
    """
    k = table.tuning.k_max
    p, th = _pl._normalise(a, b, k)
    best = math.inf
    try:
        # far legs: one root per word from the Dubins arc (the planner's own far path)
        cands = (
            _pl._candidates(table, p, th, _pl.CSC_WORDS)
            if abs(p) > FAR_FACTOR * _pl._reach(table)
            else _pl._csc_words(table, p, th, _pl.CSC_WORDS)
        )
        for length, _, _ in cands:
            best = min(best, length)
    except ValueError:  # the planner's root bracketing failed here: skip this trial
        return math.inf
    if ccc_seed is not None and abs(p) <= 3.0 * _pl._reach(table):
        word, d1, d2 = ccc_seed
        s1 = _pl._SIGN[word[0]]
        base = s1 * th
        try:
            with np.errstate(all="ignore"):
                r1, r2, ok = _pl._ccc_newton(table, p, s1, base, np.array([d1]), np.array([d2]), iters=CCC_WARM_ITERS)
        except (TypeError, ValueError):  # the planner's internals changed: CSC only
            ok = np.zeros(0, dtype=bool)
        if len(ok) and ok[0]:
            t1, t2 = float(r1[0]), float(r2[0])
            t3 = (base - t1 + t2) % TWO_PI
            best = min(best, table.turn(t1).length + table.turn(t2).length + table.turn(t3).length)
    return best / k


def _ccc_seed(word: str, elems: Sequence[Element]) -> _Seed | None:
    if word not in _pl.CCC_WORDS or elems[0][0] != "T":
        return None
    return word, abs(elems[0][1]), abs(elems[1][1])


# -- refinement ------------------------------------------------------------------------
class _Route:
    """Mutable state of the coordinate descent: headings and exact legs."""

    def __init__(
        self,
        table: PoseTable,
        start: Sequence[float],
        free: Sequence[_Point],
        goal: Sequence[float],
        headings: Iterable[float],
    ) -> None:
        self.table = table
        self.start, self.goal = start, goal
        self.free = free
        self.h = [float(v) for v in headings]
        self.legs = [_leg_exact(table, self.pose(j), self.pose(j + 1)) for j in range(len(free) + 1)]

    def pose(self, j: int, heading: float | None = None) -> Sequence[float]:
        """Pose of point j: 0 start, 1..m via points, m+1 goal."""
        if j == 0:
            return self.start
        if j == len(self.free) + 1:
            return self.goal
        x, y = self.free[j - 1]
        return (x, y, self.h[j - 1] if heading is None else heading)

    @property
    def total(self) -> float:
        return math.fsum(leg[0] for leg in self.legs)


def _local_search(
    f: Callable[[float], float], x: float, fx: float, budget: int, scan: Sequence[float] = ()
) -> tuple[float, float, int]:
    """Scan of the headings ``scan``, then a pattern search with parabolic steps.

    Returns (x, f(x), evaluations used); only moves to better values.
    """
    used = 0
    for xc in scan:
        if used + 1 > budget:
            break
        fc = f(xc)
        used += 1
        if fc < fx:
            x, fx = xc, fc
    for step in SEARCH_STEPS:
        if used + 2 > budget:
            break
        fl, fr = f(x - step), f(x + step)
        used += 2
        best = min(((fl, x - step), (fx, x), (fr, x + step)))
        denom = fl - 2.0 * fx + fr
        if used < budget and math.isfinite(denom) and denom > 0.0:
            t = 0.5 * (fl - fr) / denom
            t = min(1.5, max(-1.5, t))
            if abs(t) > 1e-3 and abs(abs(t) - 1.0) > 1e-3:
                xc = x + t * step
                fc = f(xc)
                used += 1
                best = min(best, (fc, xc))
        fx, x = best
    return x, fx, used


def _refine(state: _Route) -> None:
    table, m = state.table, len(state.free)
    budget = EVAL_BUDGET_PER_VIA * m
    searched: list[tuple[float | None, float, float | None] | None] = [None] * m  # (h_prev, h, h_next) last searched
    for sweep in range(REFINE_SWEEPS):
        gain = 0.0
        for i in range(m):
            key = (state.h[i - 1] if i > 0 else None, state.h[i], state.h[i + 1] if i + 1 < m else None)
            if searched[i] == key or budget < 2:
                continue
            searched[i] = key
            a, b = state.pose(i), state.pose(i + 2)
            seed_in, seed_out = (_ccc_seed(*state.legs[i][1:]), _ccc_seed(*state.legs[i + 1][1:]))
            vx, vy = state.free[i]

            def f(
                hc: float,
                a: Sequence[float] = a,
                b: Sequence[float] = b,
                vx: float = vx,
                vy: float = vy,
                s_in: _Seed | None = seed_in,
                s_out: _Seed | None = seed_out,
            ) -> float:
                me = (vx, vy, hc)
                return _leg_fast(table, a, me, s_in) + _leg_fast(table, me, b, s_out)

            h0 = state.h[i]
            scan: tuple[float, ...] = ()
            if sweep == 0:  # the straight-through headings (exact on collinear points)
                dirs = (
                    math.atan2(vy - a[1], vx - a[0]),
                    math.atan2(b[1] - vy, b[0] - vx),
                    math.atan2(b[1] - a[1], b[0] - a[0]),
                )
                scan = tuple(h0 + math.remainder(d - h0, TWO_PI) for d in dirs)
            f0 = f(h0)
            budget -= 1
            x, fx, used = _local_search(f, h0, f0, budget, scan)
            budget -= used
            if x == h0 or not fx < f0:
                continue
            me = (vx, vy, x)
            try:
                leg_in, leg_out = _leg_exact(table, a, me), _leg_exact(table, me, b)
            except ValueError:  # the planner failed at this trial heading: keep the old one
                continue
            old = state.legs[i][0] + state.legs[i + 1][0]
            new = leg_in[0] + leg_out[0]
            if new < old:
                state.h[i] = x
                state.legs[i], state.legs[i + 1] = leg_in, leg_out
                gain += old - new
        if gain <= REFINE_GAIN_RTOL * state.total or budget < 2:
            break


# -- assembling ------------------------------------------------------------------------
def _single(plan: Plan) -> RoutePlan:
    """The route without via points: the two-pose plan itself."""
    dub = plan.dubins
    assert dub is not None  # plan_two_pose gives every plan its Dubins reference
    return RoutePlan(
        word=plan.word,
        length=plan.length,
        path=plan.path,
        turns=plan.turns,
        waypoint_s=(),
        via_headings=(),
        dubins_length=dub.length,
        dubins_headings=(),
        legs=(plan,),
        dubins_word=dub.word,
    )


def plan_route(
    table: PoseTable,
    start: Iterable[float],
    via_points: Iterable[Iterable[float]] | None,
    goal: Iterable[float],
    *,
    max_via: int = MAX_VIA,
    refine: bool = True,
    crossing: str = "auto",
) -> RoutePlan:
    """Smooth route from ``start`` through ``via_points`` (in order) to ``goal``.

    Parameters
    ----------
    table : PoseTable
        Pose table of the tuned transition (limits in force).
    start, goal : (x, y, heading)
        Poses (m, m, rad); the route starts and ends there exactly with zero curvature.
    via_points : sequence of (x, y)
        Via points (m), headings free; crossed exactly.
    max_via : int
        Most via points accepted.
    refine : bool
        Improve the via headings of the zero-curvature construction for the
        smooth length (default True); otherwise they are the Dubins route's.
    crossing : str
        ``"auto"`` (default): both constructions, the shorter returned (the
        mid-turn one on a tie); ``"mid_turn"``: the mid-turn construction, the
        zero-curvature one only when it fails; ``"zero_curvature"``: only the
        zero-curvature construction.  ``RoutePlan.crossing`` says which was returned.

    Raises
    ------
    InvalidInput
        For a non-finite coordinate (field ``start``, ``goal`` or
        ``waypoints[i]``), more than ``max_via`` via points (``waypoints``), or
        consecutive points too far apart to be represented.
    """
    if crossing not in CROSSINGS:
        raise ValueError(f"crossing: must be one of {CROSSINGS}, got {crossing!r}")
    start, goal = _pose(start, "start"), _pose(goal, "goal")
    vias = _via_list(via_points, max_via)
    k = table.tuning.k_max
    names = ["start"] + [f"waypoints[{i}]" for i in range(len(vias))] + ["goal"]
    _check_distances([start[:2]] + vias + [goal[:2]], names, k)
    if not vias:
        return _single(plan_two_pose(table, start, goal))

    tol = DUPLICATE_TOL * max(1.0, 1.0 / k)
    free, node_of = _merge(start, vias, goal, tol)
    m = len(free)
    ref = None
    if m:
        ref = dubins_route(start, free, goal, k, n_headings=REF_GRID)
        h0 = [float(v) for v in ref.headings]
        ref_len, ref_h = ref.length, h0
        ref_word = "".join(leg.word for leg in ref.legs if leg.length > 0.0)
    else:
        d = dubins_shortest(start, goal, k)
        h0, ref_len, ref_h, ref_word = [], d.length, [], d.word
    reference = (ref_len, ref_h, ref_word)

    mid = None
    if ref is not None and crossing != "zero_curvature":  # (ref: there are free via points)
        mt = plan_mid_turn(table, start, free, goal, ref)
        if mt is not None:
            mid = _mid_turn_plan(mt, start, free, goal, node_of, k, reference)
            if crossing == "mid_turn":
                return mid
    zero = _zero_curvature_plan(table, start, free, goal, node_of, h0, refine, k, reference)
    if mid is not None and mid.length <= zero.length:
        return mid
    return zero


def _node_heading(n: int, start: Sequence[float], goal: Sequence[float], hs: Sequence[float]) -> float:
    return start[2] if n == _START else goal[2] if n == _GOAL else hs[n]


def _dubins_reference(
    start: Sequence[float],
    free: Sequence[_Point],
    goal: Sequence[float],
    node_of: Sequence[int],
    via_h: tuple[float, ...],
    k: float,
    reference: _Reference,
) -> tuple[float, tuple[float, ...], str]:
    """(length, headings, word) of the reported Dubins reference of a route.

    The shorter of the optimised Dubins route and the Dubins route at the
    smooth path's own via headings ``via_h`` (one per input via point).
    """
    ref_len, ref_h, ref_word = reference
    # the reference through the via points as merged (identical for exact repeats)
    snapped = [start[:2] if n == _START else goal[:2] if n == _GOAL else free[n] for n in node_of]
    poses = [start] + [(x, y, h) for (x, y), h in zip(snapped, via_h)] + [goal]
    own_legs = [dubins_shortest(p, q, k) for p, q in zip(poses[:-1], poses[1:])]
    own = float(sum(leg.length for leg in own_legs))  # = dubins_route_length(...)
    if own < ref_len:
        return own, via_h, "".join(leg.word for leg in own_legs if leg.length > 0.0)
    return (ref_len, tuple(_wrap(_node_heading(n, start, goal, ref_h)) for n in node_of), ref_word)


def _mid_turn_plan(
    mt: MidTurnRoute,
    start: Sequence[float],
    free: Sequence[_Point],
    goal: Sequence[float],
    node_of: Sequence[int],
    k: float,
    reference: _Reference,
) -> RoutePlan:
    """The RoutePlan of a mid-turn route (:func:`core.planners.route_midturn.plan_mid_turn`)."""
    path = mt.path
    via_h = tuple(_wrap(_node_heading(n, start, goal, mt.via_headings)) for n in node_of)
    waypoint_s = tuple(0.0 if n == _START else path.length if n == _GOAL else mt.waypoint_s[n] for n in node_of)
    dub_len, dub_h, dub_word = _dubins_reference(start, free, goal, node_of, via_h, k, reference)
    return RoutePlan(
        word=mt.word,
        length=path.length,
        path=path,
        turns=mt.turns,
        waypoint_s=waypoint_s,
        via_headings=via_h,
        dubins_length=float(dub_len),
        dubins_headings=dub_h,
        legs=(),
        dubins_word=dub_word,
        crossing="mid_turn",
    )


def _zero_curvature_plan(
    table: PoseTable,
    start: Sequence[float],
    free: Sequence[_Point],
    goal: Sequence[float],
    node_of: Sequence[int],
    h0: Sequence[float],
    refine: bool,
    k: float,
    reference: _Reference,
) -> RoutePlan:
    """The route of two-pose legs joined at the via points at zero curvature."""
    state = _Route(table, start, free, goal, h0)
    if refine and free:
        _refine(state)

    legs: list[Plan] = []
    pieces: list[tuple] = []
    turns: list[TurnInfo] = []
    ends: list[float] = []
    s = 0.0
    for j, (_, word, elems) in enumerate(state.legs):
        a, b = state.pose(j), state.pose(j + 1)
        plan = _pl._assemble(table, a, b, word, elems, None)
        legs.append(plan)
        turns += plan.turns
        for g in plan.path.segments:
            pieces.append(segment_piece(g))
            if g.length > 0.0:
                s += float(g.length)  # the same sum Path forms for its s0
        ends.append(s)
    path = Path(pieces, start=start, heading_table=table.heading)

    via_h = tuple(_wrap(_node_heading(n, start, goal, state.h)) for n in node_of)
    waypoint_s = tuple(0.0 if n == _START else path.length if n == _GOAL else ends[n] for n in node_of)
    dub_len, dub_h, dub_word = _dubins_reference(start, free, goal, node_of, via_h, k, reference)
    return RoutePlan(
        word="".join(p.word for p in legs if p.length > 0.0),
        length=path.length,
        path=path,
        turns=tuple(turns),
        waypoint_s=waypoint_s,
        via_headings=via_h,
        dubins_length=float(dub_len),
        dubins_headings=dub_h,
        legs=tuple(legs),
        dubins_word=dub_word,
        crossing="zero_curvature",
    )


def waypoint_errors(route: RoutePlan, via_points: Iterable[Iterable[float]]) -> list[float]:
    """Distance (m) from each via point to the route's pose at its ``waypoint_s``.

    The pose is re-integrated from the segment list alone (:func:`core.geometry.path.reintegrate`,
    no interpolation table): for via point j it is the end of the Path of the
    segments before ``waypoint_s[j]``.  The segments are re-integrated leg by
    leg, each Path starting where the previous re-integration ended, which
    gives the same floating-point result as one Path of all the segments up
    to the via point (reintegrate is one sequential pass) at linear cost.
    """
    vias = [tuple(float(c) for c in v) for v in via_points]
    if len(vias) != len(route.waypoint_s):
        raise ValueError(f"via_points: need {len(route.waypoint_s)} points, got {len(vias)}")
    path = route.path
    segs = path.segments
    sx, sy = path.start[0], path.start[1]
    order = sorted(range(len(vias)), key=lambda j: route.waypoint_s[j])
    # in the frame of the start, as core.checks.path_checks: no rounding of large coordinates
    pose, i, out = (0.0, 0.0, path.start[2]), 0, [0.0] * len(vias)
    for j in order:
        target = route.waypoint_s[j]
        chunk = []
        while i < len(segs) and segs[i].s0 < target:
            g = segs[i]
            chunk.append(segment_piece(g))
            i += 1
        if chunk:
            pose = reintegrate(Path(chunk, start=pose, heading_table=path.heading_table))
        vx, vy = vias[j]
        out[j] = math.hypot(pose[0] - (vx - sx), pose[1] - (vy - sy))
    return out
