"""Smooth routes through via points: exact crossings, bounds, continuity, Dubins lower bound."""

import math

import numpy as np
import pytest

import smoothpath.core.planners.route as route_mod
from smoothpath.core.checks import path_checks
from smoothpath.core.dubins import dubins_route_length
from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.path import Path, reintegrate
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.route import plan_route, waypoint_errors
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.shapes.tuning import Limits, tune

POS_TOL = 1e-9  # x max(1, 1/k_max), metres: via points and goal
HEAD_TOL = 1e-9  # rad: goal heading, reported via headings
LEN_RTOL = 1e-12  # relative: Dubins lower bound, refined <= unrefined
CURV_TOL = 1e-9  # x k_max: |k| just before and after a via point
EPS_S = 1e-6  # x 1/k_max, metres: "just before / after" a via point

LIMITS = [Limits(1.0), Limits(1.0, 1.0), Limits(0.5, 0.2, 0.1)]
_TABLES = {}


def _table(limits):
    if limits not in _TABLES:
        _TABLES[limits] = PoseTable(tune(limits))
    return _TABLES[limits]


def _random_route(rng, n, radius):
    """n via points in a box of a few to ~40 turning radii, with awkward features."""
    half = radius * float(rng.choice([2.0, 8.0, 40.0]))
    start = (*rng.uniform(-half, half, 2), rng.uniform(-math.pi, math.pi))
    goal = (*rng.uniform(-half, half, 2), rng.uniform(-math.pi, math.pi))
    pts = [tuple(p) for p in rng.uniform(-half, half, (n, 2))]

    def prev(i):
        return start[:2] if i == 0 else pts[i - 1]

    features = ["close", "behind", "collinear", "duplicate", "hairpin", "start", "goal"]
    rng.shuffle(features)
    for feat in features[: max(1, n // 3)]:
        i = int(rng.integers(0, n))
        p = prev(i)
        if feat == "close":  # closer than a turn needs
            a = rng.uniform(-math.pi, math.pi)
            pts[i] = (p[0] + 0.05 * radius * math.cos(a), p[1] + 0.05 * radius * math.sin(a))
        elif feat == "behind" and i >= 1:  # behind the previous point
            q = prev(i - 1)
            pts[i] = (p[0] - 0.5 * (p[0] - q[0]), p[1] - 0.5 * (p[1] - q[1]))
        elif feat == "collinear" and i + 1 < n:
            d = rng.uniform(0.3, 3.0) * radius
            a = rng.uniform(-math.pi, math.pi)
            pts[i] = (p[0] + d * math.cos(a), p[1] + d * math.sin(a))
            pts[i + 1] = (p[0] + 2 * d * math.cos(a), p[1] + 2 * d * math.sin(a))
        elif feat == "duplicate":
            pts[i] = p
        elif feat == "hairpin" and i + 1 < n:  # out and straight back
            pts[i + 1] = (p[0] + 0.1 * radius, p[1])
        elif feat == "start":
            pts[0] = start[:2]
        elif feat == "goal":
            pts[-1] = goal[:2]
    return start, pts, goal


def _check_route(table, start, vias, goal, r):
    tuning = table.tuning
    k = tuning.k_max
    scale = max(1.0, 1.0 / k)
    n = len(vias)
    assert len(r.waypoint_s) == len(r.via_headings) == len(r.dubins_headings) == n
    # via points crossed exactly (re-integrated independently of the tables)
    errs = waypoint_errors(r, vias)
    assert max(errs, default=0.0) <= POS_TOL * scale, errs
    chk = path_checks(r.path, goal, tuning)
    assert chk["end_position_error"] <= POS_TOL * scale, chk
    assert chk["end_heading_error"] <= HEAD_TOL, chk
    assert chk["within_limits"], chk
    assert all(a <= b for a, b in zip(r.waypoint_s[:-1], r.waypoint_s[1:]))
    assert all(0.0 <= s <= r.length for s in r.waypoint_s)
    # the reported via headings are the path's
    if n:
        smp = r.path.sample(np.array(r.waypoint_s))
        dh = [abs(math.remainder(a - b, 2 * math.pi)) for a, b in zip(smp["heading"], r.via_headings)]
        assert max(dh) <= HEAD_TOL * max(1.0, r.length * k), dh
    assert r.crossing in ("zero_curvature", "mid_turn")
    eps = EPS_S / k
    if r.crossing == "zero_curvature":
        # curvature continuous (and zero) at every via point
        for s in r.waypoint_s:
            if 0.0 < s < r.length:
                ks = r.path.sample(np.array([max(s - eps, 0.0), s, min(s + eps, r.length)]))["curvature"]
                assert np.all(np.abs(ks) <= CURV_TOL * k), (s, ks)
                for g in r.path.segments:  # exact: the junction segments
                    if g.s0 == s:
                        assert g.curvature_start == 0.0
                    if g.s0 + g.length == s:
                        assert abs(g.curvature_end) == 0.0
    else:
        # continuous at every via point, where it is the peak of the via turn
        segs = r.path.segments
        for s in r.waypoint_s:
            if 0.0 < s < r.length:
                ks = r.path.sample(np.array([max(s - eps, 0.0), s, min(s + eps, r.length)]))["curvature"]
                assert np.ptp(ks) <= 1e-4 * k, (s, ks)
                i = [j for j, g in enumerate(segs) if g.s0 == s]
                assert len(i) == 1, s  # the via point is a segment boundary
                g = segs[i[0]]
                if g.kind != "line":  # the turn's peak
                    assert abs(g.curvature_start) == max(abs(g.curvature_start), abs(g.curvature_end))
        # k, k', k'' continuous everywhere: every segment joins its neighbour's curvature
        for a, b in zip(segs[:-1], segs[1:]):
            assert a.curvature_end == b.curvature_start
    # Dubins lower bound and its definition
    assert r.length >= r.dubins_length * (1 - LEN_RTOL), (r.length, r.dubins_length)
    own = dubins_route_length(start, vias, goal, r.via_headings, k)
    assert r.dubins_length <= own * (1 + LEN_RTOL) + 1e-12
    assert r.dubins_length == pytest.approx(
        dubins_route_length(start, vias, goal, r.dubins_headings, k), rel=1e-9, abs=1e-9 * scale
    )
    if r.crossing == "zero_curvature":
        assert math.isclose(r.length, math.fsum(leg.length for leg in r.legs), rel_tol=1e-12)
        assert r.word == "".join(leg.word for leg in r.legs if leg.length > 0)
        assert len(r.turns) == sum(len(leg.turns) for leg in r.legs)
    else:
        assert r.legs == ()
        assert r.word.replace("S", "") == "".join(t.direction for t in r.turns)
        assert "SS" not in r.word
        assert math.isclose(
            r.length,
            math.fsum(t.length for t in r.turns) + math.fsum(g.length for g in r.path.segments if g.kind == "line"),
            rel_tol=1e-12,
        )


SIZES = {0: (2, 3, 4, 6, 9, 14, 50), 1: (2, 3, 5, 7, 12, 20), 2: (2, 3, 4, 6, 10, 16)}


@pytest.mark.parametrize("which", range(len(LIMITS)), ids=lambda i: str(LIMITS[i]))
def test_random_routes_are_valid_and_refinement_only_helps(which):
    limits = LIMITS[which]
    table = _table(limits)
    rng = np.random.default_rng(100 + which)
    radius = 1.0 / limits.max_curvature
    n_valid = n_improved = 0
    for n in SIZES[which]:
        start, vias, goal = _random_route(rng, n, radius)
        refined = plan_route(table, start, vias, goal, crossing="zero_curvature")
        plain = plan_route(table, start, vias, goal, refine=False, crossing="zero_curvature")
        mid = plan_route(table, start, vias, goal, crossing="mid_turn")  # falls back when it fails
        _check_route(table, start, vias, goal, refined)
        _check_route(table, start, vias, goal, plain)
        _check_route(table, start, vias, goal, mid)
        assert refined.crossing == plain.crossing == "zero_curvature"
        assert refined.length <= plain.length * (1 + LEN_RTOL), (n, refined.length, plain.length)
        n_valid += 1
        n_improved += refined.length < plain.length * (1 - 1e-6)
    assert n_valid == len(SIZES[which])
    assert n_improved >= 1  # the refinement is not a no-op


@pytest.mark.parametrize("limits", LIMITS[:2], ids=str)
def test_no_via_points_equals_the_two_pose_plan(limits):
    table = _table(limits)
    rng = np.random.default_rng(5)
    for _ in range(4):
        start = (*rng.uniform(-6, 6, 2), rng.uniform(-3, 3))
        goal = (*rng.uniform(-6, 6, 2), rng.uniform(-3, 3))
        r = plan_route(table, start, [], goal)
        p = plan_two_pose(table, start, goal)
        assert r.length == p.length and r.word == p.word
        assert r.dubins_length == p.dubins.length
        assert r.waypoint_s == () and r.via_headings == ()
        assert [(g.kind, g.length) for g in r.path.segments] == [(g.kind, g.length) for g in p.path.segments]


def test_exact_leg_evaluation_matches_plan_two_pose():
    """The refinement's leg length is exactly the length plan_two_pose returns."""
    rng = np.random.default_rng(9)
    for limits in LIMITS:
        table = _table(limits)
        r = 1.0 / limits.max_curvature
        for _ in range(6):
            spread = r * float(rng.choice([0.5, 3.0, 20.0]))
            a = (*rng.uniform(-spread, spread, 2), rng.uniform(-3, 3))
            b = (*rng.uniform(-spread, spread, 2), rng.uniform(-3, 3))
            length, word, _ = route_mod._leg_exact(table, a, b)
            p = plan_two_pose(table, a, b)
            assert word == p.word
            assert math.isclose(length, p.length, rel_tol=1e-12, abs_tol=1e-12)


def test_fast_surrogate_continues_a_ccc_leg():
    """Seeded with a CCC leg's own solution the surrogate finds that leg's length."""
    table = _table(Limits(1.0, 1.0))
    a, b = (0.0, 0.0, 0.0), (0.4, 0.2, math.pi)  # a hairpin: CCC is best
    length, word, elems = route_mod._leg_exact(table, a, b)
    assert word in ("LRL", "RLR")
    seed = route_mod._ccc_seed(word, elems)
    assert route_mod._leg_fast(table, a, b, seed) == pytest.approx(length, rel=1e-9)
    assert route_mod._leg_fast(table, a, b, None) > length * (1 + 1e-6)  # CSC alone is longer


@pytest.mark.parametrize("crossing", ["zero_curvature", "mid_turn"])
def test_repeated_points_are_merged_and_keep_their_s(crossing):
    table = _table(Limits(1.0, 1.0))
    start, goal = (0.0, 0.0, 0.3), (9.0, 1.0, -1.0)
    A, B = (4.0, 3.0), (6.0, -2.0)
    vias = [start[:2], A, A, A, B, goal[:2]]
    r = plan_route(table, start, vias, goal, crossing=crossing)
    assert r.crossing == crossing
    _check_route(table, start, vias, goal, r)
    ref = plan_route(table, start, [A, B], goal, crossing=crossing)
    assert len(r.legs) == (3 if crossing == "zero_curvature" else 0)
    assert r.length == ref.length and r.word == ref.word
    ws = r.waypoint_s
    assert ws[0] == 0.0 and ws[1] == ws[2] == ws[3] == ref.waypoint_s[0]
    assert ws[4] == ref.waypoint_s[1] and ws[5] == r.length
    assert r.via_headings[0] == pytest.approx(start[2]) and r.via_headings[5] == pytest.approx(goal[2])
    assert r.via_headings[1] == r.via_headings[2] == r.via_headings[3]
    # every via point on the start: one leg, the two-pose plan
    r1 = plan_route(table, start, [start[:2]] * 3, goal, crossing=crossing)
    assert r1.crossing == "zero_curvature"
    assert r1.length == plan_two_pose(table, start, goal).length and r1.waypoint_s == (0.0,) * 3


@pytest.mark.parametrize("limits", LIMITS, ids=str)
@pytest.mark.parametrize("case", ["collinear", "behind", "hairpin", "close", "loop_back", "same_spot"])
def test_awkward_routes(limits, case):
    table = _table(limits)
    R = 1.0 / limits.max_curvature
    start, goal = (0.0, 0.0, 0.0), (15.0 * R, 0.0, 0.0)
    vias = {
        "collinear": [(5.0 * R, 0.0), (10.0 * R, 0.0)],
        "behind": [(3.0 * R, 0.0), (2.0 * R, 0.0), (8.0 * R, 0.1 * R)],
        "hairpin": [(6.0 * R, 0.0), (0.5 * R, 0.05 * R), (6.0 * R, 0.1 * R)],
        "close": [(1.0 * R, 0.0), (1.02 * R, 0.01 * R), (1.0 * R, 0.02 * R)],
        "loop_back": [(4.0 * R, 0.0), (0.0, 0.0), (15.0 * R, 0.0)],
        "same_spot": [(7.0 * R, 3.0 * R), (7.0 * R, 3.0 * R), (7.0 * R, 3.0 * R)],
    }[case]
    r = plan_route(table, start, vias, goal)
    _check_route(table, start, vias, goal, r)
    if case == "collinear":  # a straight line through the via points
        assert r.length == pytest.approx(15.0 * R, rel=1e-12)
        assert r.dubins_length == pytest.approx(15.0 * R, rel=1e-12)
        assert all(g.kind == "line" for g in r.path.segments)


def test_near_duplicates_are_merged_within_their_tolerance():
    """A via point 1e-13 radii from the previous one is merged, not reached by a loop."""
    table = _table(Limits(1.0, 1.0))
    start, goal = (0.0, 0.0, 0.0), (10.0, 0.0, 0.0)
    A = (5.0, 2.0)
    near = (5.0, 2.0 + 1e-13)
    r = plan_route(table, start, [A, near], goal)
    single = plan_route(table, start, [A], goal)
    assert r.length == single.length and r.waypoint_s[0] == r.waypoint_s[1]
    errs = waypoint_errors(r, [A, near])
    assert errs[1] <= route_mod.DUPLICATE_TOL + errs[0]


def test_waypoint_errors_equal_one_reintegration_per_via_point():
    """The leg-by-leg re-integration equals reintegrate on the Path of all segments up to the via,
    both in the frame of the start (the displacement from the origin against the via's from the start)."""
    table = _table(Limits(0.5, 0.2, 0.1))
    start, vias, goal = _random_route(np.random.default_rng(4), 5, 2.0)
    r = plan_route(table, start, vias, goal, refine=False)
    errs = waypoint_errors(r, vias)
    for j, s in enumerate(r.waypoint_s):
        pieces = [(g.kind, g.length, g.curvature_start, g.curvature_end) for g in r.path.segments if g.s0 < s]
        dx, dy, _ = reintegrate(Path(pieces, start=start, heading_table=table.heading), (0.0, 0.0, start[2]))
        sx, sy = start[0], start[1]
        assert errs[j] == math.hypot(dx - (vias[j][0] - sx), dy - (vias[j][1] - sy))


def test_cost_is_linear_in_the_number_of_via_points(monkeypatch):
    """The refinement's leg solves are bounded by a fixed budget per via point."""
    counts = {"fast": 0, "exact": 0}
    fast, exact = route_mod._leg_fast, route_mod._leg_exact

    def count_fast(*a):
        counts["fast"] += 1
        return fast(*a)

    def count_exact(*a):
        counts["exact"] += 1
        return exact(*a)

    monkeypatch.setattr(route_mod, "_leg_fast", count_fast)
    monkeypatch.setattr(route_mod, "_leg_exact", count_exact)
    table = _table(Limits(1.0))
    rng = np.random.default_rng(12)
    for n in (4, 12):
        counts.update(fast=0, exact=0)
        vias = [tuple(p) for p in rng.uniform(-6, 6, (n, 2))]
        plan_route(table, (0.0, 0.0, 0.0), vias, (3.0, 1.0, 2.0))
        assert counts["fast"] <= 2 * route_mod.EVAL_BUDGET_PER_VIA * n
        assert counts["exact"] <= (n + 1) + 2 * route_mod.REFINE_SWEEPS * n


def test_invalid_input_names_the_field():
    table = _table(Limits(1.0))
    s, g = (0.0, 0.0, 0.0), (5.0, 0.0, 0.0)
    cases = [
        ([(1.0, 1.0), (2.0, 2.0), (3.0, 3.0), (float("nan"), 4.0)], "waypoints[3]"),
        ([(1.0, float("inf"))], "waypoints[0]"),
        ([(1.0, 1.0), (1.0, 2.0, 3.0)], "waypoints[1]"),
        ([(1.0, 1.0), "ab"], "waypoints[1]"),
        ([(1.0, 1.0), (2e7, 0.0)], "waypoints[1]"),  # too far to represent
        ([(0.0, 0.0)] * 1001, "waypoints"),
    ]
    for vias, field in cases:
        with pytest.raises(InvalidInput) as exc:
            plan_route(table, s, vias, g)
        assert exc.value.field == field and exc.value.message
    with pytest.raises(InvalidInput) as exc:
        plan_route(table, s, [(1.0, 1.0)] * 6, g, max_via=5)
    assert exc.value.field == "waypoints" and "5" in exc.value.message
    with pytest.raises(InvalidInput) as exc:
        plan_route(table, (0.0, float("nan"), 0.0), [(1.0, 1.0)], g)
    assert exc.value.field == "start"
    with pytest.raises(InvalidInput) as exc:
        plan_route(table, s, [(1.0, 1.0)], (1.0, 2.0))
    assert exc.value.field == "goal"


def test_deterministic():
    table = _table(Limits(1.0, 1.0))
    start, vias, goal = _random_route(np.random.default_rng(3), 6, 1.0)
    a = plan_route(table, start, vias, goal)
    b = plan_route(table, start, vias, goal)
    assert a.length == b.length and a.word == b.word and a.via_headings == b.via_headings
