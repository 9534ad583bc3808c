"""Routes crossing the via points in the middle of a turn (paper Property 1, core.planners.route_midturn)."""

import math
import time

import numpy as np
import pytest

import smoothpath.core.planners.route as route_mod
import smoothpath.core.planners.route_midturn as mt
from smoothpath.core.checks import path_checks
from smoothpath.core.dubins import dubins_route, dubins_route_length
from smoothpath.core.geometry.path import true_maxima
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.route import plan_route, waypoint_errors
from smoothpath.core.shapes.tuning import Limits, tune

POS_TOL = 1e-9  # x max(1, 1/k_max), metres: via points and goal
HEAD_TOL = 1e-9  # rad
LEN_RTOL = 1e-12  # relative: Dubins lower bound, chosen <= zero-curvature
HALF_TOL = 1e-12  # rad: turning before a via point == turning after it

LIMITS = [Limits(1.0), Limits(1.0, 1.0), Limits(0.5, 0.2, 0.1)]
_TABLES = {}


def _table(limits):
    if limits not in _TABLES:
        _TABLES[limits] = PoseTable(tune(limits))
    return _TABLES[limits]


def _spread_route(rng, n, table, side=None):
    """n via points in a box of 10-60 turning radii, consecutive points far enough
    apart for a turn to fit between them (1.5 times the reach of a turn, >= 3 radii)."""
    R = 1.0 / table.tuning.k_max
    side = R * (rng.uniform(10.0, 60.0) if side is None else side)
    dmin = R * max(3.0, 1.5 * table.reach)
    half = 0.5 * side

    def far_from(prev, extra=None):
        for _ in range(10000):
            p = tuple(rng.uniform(-half, half, 2))
            if math.dist(p, prev) >= dmin and (extra is None or math.dist(p, extra) >= dmin):
                return p
        raise AssertionError("could not place a point")

    start = (*far_from((1e9, 1e9)), rng.uniform(-math.pi, math.pi))
    goal = (*far_from((1e9, 1e9)), rng.uniform(-math.pi, math.pi))
    pts, prev = [], start[:2]
    for i in range(n):
        prev = far_from(prev, goal[:2] if i == n - 1 else None)
        pts.append(prev)
    return start, pts, goal


def _mid_turn(table, start, vias, goal):
    """(MidTurnRoute or None, RoutePlan or None, Dubins RouteResult) for distinct via points."""
    k = table.tuning.k_max
    ref = dubins_route(start, vias, goal, k, n_headings=route_mod.REF_GRID)
    r = mt.plan_mid_turn(table, start, vias, goal, ref)
    if r is None:
        return None, None, ref
    reference = (ref.length, [float(h) for h in ref.headings], "")
    plan = route_mod._mid_turn_plan(r, start, vias, goal, list(range(len(vias))), k, reference)
    return r, plan, ref


def _check_mid_turn(table, start, vias, goal, r, plan, ref):
    tuning = table.tuning
    k = tuning.k_max
    scale = max(1.0, 1.0 / k)
    n = len(vias)
    sol = r.solution
    assert plan.crossing == "mid_turn" and len(plan.waypoint_s) == n
    # every via point and the goal hit (re-integrated independently of the tables)
    errs = waypoint_errors(plan, vias)
    assert max(errs) <= POS_TOL * scale, max(errs)
    chk = path_checks(plan.path, goal, tuning)
    assert chk["end_position_error"] <= POS_TOL * scale, chk
    assert chk["end_heading_error"] <= HEAD_TOL, chk
    assert chk["within_limits"], chk
    # at least the n-point Dubins length (optimised, and at the route's own via headings)
    assert plan.length >= plan.dubins_length * (1 - LEN_RTOL)
    assert plan.dubins_length <= ref.length
    assert plan.dubins_length <= dubins_route_length(start, vias, goal, plan.via_headings, k) * (1 + LEN_RTOL)
    # the solver's unknowns: straights >= 0, turns chained by the straight directions
    assert np.all(sol.lines >= 0.0) and np.all(np.abs(sol.delta) < 2 * math.pi)
    assert sol.residual <= mt.ROOT_TOL * max(
        1.0, max(math.dist(a, b) * k for a, b in zip([start[:2]] + vias, vias + [goal[:2]]))
    )
    assert sol.delta[1:-1] == pytest.approx(np.diff(sol.phi), abs=1e-15 * max(1.0, np.max(np.abs(sol.phi))))
    # Property 1: the heading at the via point is phi_{i-1} + delta_i / 2 ...
    smp = plan.path.sample(np.array(plan.waypoint_s))
    for i in range(n):
        want = sol.phi[i] + 0.5 * sol.delta[i + 1]
        assert abs(math.remainder(smp["heading"][i] - want, 2 * math.pi)) <= HEAD_TOL, i
        assert abs(math.remainder(plan.via_headings[i] - want, 2 * math.pi)) <= 1e-12, i
    # ... and as much turning before the via point as after it, within the turn
    segs = plan.path.segments
    for i, s in enumerate(plan.waypoint_s):
        d = float(sol.delta[i + 1])
        if abs(d) <= mt.SNAP_TOL:
            continue
        j = [q for q, g in enumerate(segs) if g.s0 == s]
        assert len(j) == 1, (i, s)  # the via point is a segment boundary
        j = j[0]
        half = 2 if abs(d) >= table.L1 else 1  # rise (+ half arc) | (half arc +) fall

        def turn(g):
            return 0.5 * (g.curvature_start + g.curvature_end) * g.length

        before = math.fsum(turn(g) for g in segs[j - half : j])
        after = math.fsum(turn(g) for g in segs[j : j + half])
        assert abs(before - after) <= HALF_TOL, (i, before, after)
        assert abs(before + after - d) <= 1e-12 * max(1.0, abs(d)), (i, before + after, d)
        assert segs[j - half].curvature_start == 0.0 and segs[j + half - 1].curvature_end == 0.0
        # crossed at the turn's peak curvature (k_max for a large turn)
        peak = table.turn(abs(d)).peak * k
        assert abs(segs[j].curvature_start) == pytest.approx(peak, rel=1e-12)
        assert abs(segs[j].curvature_start) == max(abs(g.curvature_start) for g in segs[j - half : j + half])
        if abs(d) >= table.L1:
            assert abs(segs[j].curvature_start) == pytest.approx(k, rel=1e-12)
    # curvature and its first two derivatives continuous across the via points
    eps = 1e-7 / k
    lim = true_maxima(plan.path)
    for s in plan.waypoint_s:
        if 0.0 < s < plan.length:
            w = plan.path.sample(np.array([s - eps, s, s + eps]))
            assert np.ptp(w["curvature"]) <= 1e-6 * k
            assert np.max(np.abs(w["curvature_rate"])) <= 1e-6 * max(lim["curvature_rate"], k * k)
            assert np.max(np.abs(w["curvature_accel"])) <= 1e-6 * max(lim["curvature_accel"], k**3)
    for a, b in zip(segs[:-1], segs[1:]):  # every junction at matching curvature
        assert a.curvature_end == b.curvature_start


def _heading_jacobian_fd(sysm, phi, h=1e-6):
    m = phi.size
    J = np.zeros((m, m))
    for c in range(m):
        e = np.zeros(m)
        e[c] = h
        J[:, c] = (sysm.G(phi + e)[0].imag - sysm.G(phi - e)[0].imag) / (2 * h)
    return J


@pytest.mark.parametrize("which", range(len(LIMITS)), ids=lambda i: str(LIMITS[i]))
def test_jacobian_is_tridiagonal_and_exact(which):
    table = _table(LIMITS[which])
    rng = np.random.default_rng(70 + which)
    start, vias, goal = _spread_route(rng, 7, table)
    k = table.tuning.k_max
    Q = np.array([complex(x - start[0], y - start[1]) * k for x, y in [start[:2]] + vias + [goal[:2]]])
    phi = rng.uniform(-math.pi, math.pi, len(vias) + 1)
    off = np.zeros(len(vias) + 2)
    sysm = mt._System(table, Q, start[2], goal[2], off)
    _, d, ab = sysm.G(phi, jac=True)
    J = np.diag(ab[1]) + np.diag(ab[0, 1:], 1) + np.diag(ab[2, :-1], -1)
    fd = _heading_jacobian_fd(sysm, phi)
    assert np.max(np.abs(fd - J)) <= 1e-6 * max(1.0, np.max(np.abs(J)))
    assert np.all(np.abs(np.triu(fd, 2)) + np.abs(np.tril(fd, -2)) <= 1e-6)


@pytest.mark.parametrize("which", range(len(LIMITS)), ids=lambda i: str(LIMITS[i]))
def test_random_spread_routes_converge_and_meet_property_1(which):
    table = _table(LIMITS[which])
    rng = np.random.default_rng(300 + which)
    sizes = [2, 3, 5, 8, 13, 21, 34, 50, 4, 27]
    converged = 0
    for n in sizes:
        start, vias, goal = _spread_route(rng, n, table)
        r, plan, ref = _mid_turn(table, start, vias, goal)
        if r is None:
            continue
        converged += 1
        _check_mid_turn(table, start, vias, goal, r, plan, ref)
    assert converged >= 0.8 * len(sizes), (converged, len(sizes))


@pytest.mark.parametrize("which", range(len(LIMITS)), ids=lambda i: str(LIMITS[i]))
def test_plan_route_returns_the_shorter_crossing(which):
    """auto is never longer than the zero-curvature answer, and mid-turn wins when it converges
    on well spread via points; the median ratios to the Dubins reference are printed."""
    table = _table(LIMITS[which])
    rng = np.random.default_rng(500 + which)
    ratios = {"mid_turn": [], "zero_curvature": [], "auto": []}
    for n in (2, 4, 7, 11):
        start, vias, goal = _spread_route(rng, n, table)
        zero = plan_route(table, start, vias, goal, crossing="zero_curvature")
        auto = plan_route(table, start, vias, goal)
        assert zero.crossing == "zero_curvature"
        assert auto.length <= zero.length * (1 + LEN_RTOL), (auto.length, zero.length)
        for r in (zero, auto):
            errs = waypoint_errors(r, vias)
            assert max(errs) <= POS_TOL * max(1.0, 1.0 / table.tuning.k_max)
            assert path_checks(r.path, goal, table.tuning)["within_limits"]
            assert r.length >= r.dubins_length * (1 - LEN_RTOL)
        mid, plan, ref = _mid_turn(table, start, vias, goal)
        if mid is not None:
            assert auto.crossing == ("mid_turn" if mid.length <= zero.length else "zero_curvature")
            assert auto.length == min(mid.length, zero.length)
            ratios["mid_turn"].append(mid.length / ref.length)
        else:
            assert auto.crossing == "zero_curvature" and auto.length == zero.length
        ratios["zero_curvature"].append(zero.length / ref.length)
        ratios["auto"].append(auto.length / ref.length)
    print(
        f"\n{LIMITS[which]}: median length / Dubins reference: "
        + ", ".join(f"{k} {np.median(v):.4f} ({len(v)})" for k, v in ratios.items() if v)
    )
    assert len(ratios["mid_turn"]) >= 3
    assert np.median(ratios["mid_turn"]) < np.median(ratios["zero_curvature"])


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_collinear_route_crosses_on_a_line(limits):
    table = _table(limits)
    R = 1.0 / limits.max_curvature
    start, goal = (0.0, 0.0, 0.0), (15.0 * R, 0.0, 0.0)
    vias = [(5.0 * R, 0.0), (10.0 * R, 0.0)]
    r = plan_route(table, start, vias, goal)
    assert r.crossing == "mid_turn"
    assert r.length == pytest.approx(15.0 * R, rel=1e-12)
    assert all(g.kind == "line" for g in r.path.segments)
    assert r.turns == () and r.word == "S"
    assert max(waypoint_errors(r, vias)) <= POS_TOL * max(1.0, R)
    # the via points are segment boundaries: crossed between two lines
    assert r.waypoint_s == pytest.approx((5.0 * R, 10.0 * R), rel=1e-12)
    assert set(r.waypoint_s) <= {g.s0 for g in r.path.segments}
    # a diagonal collinear route whose ends turn onto the line
    start, goal = (0.0, 0.0, 2.0), (30.0 * R, 30.0 * R, -1.0)
    vias = [(10.0 * R, 10.0 * R), (20.0 * R, 20.0 * R)]
    mid, plan, ref = _mid_turn(table, start, vias, goal)
    assert mid is not None
    _check_mid_turn(table, start, vias, goal, mid, plan, ref)
    # nearly collinear (start and goal on the line, along it): small turns, still exact
    start, goal = (0.0, 0.0, math.pi / 4), (30.0 * R, 30.0 * R, math.pi / 4)
    for off in (1e-3, 1e-7):
        vias = [(10.0 * R, 10.0 * R + off * R), (20.0 * R, 20.0 * R - off * R)]
        mid, plan, ref = _mid_turn(table, start, vias, goal)
        assert mid is not None
        _check_mid_turn(table, start, vias, goal, mid, plan, ref)
        assert np.all(np.abs(mid.solution.delta) < 0.1)
        assert mid.solution.delta[1] * mid.solution.delta[2] < 0.0  # S-shaped


@pytest.mark.parametrize("limits", LIMITS[1:], ids=str)
def test_turns_that_do_not_fit_fall_back_to_zero_curvature(limits):
    """Via points closer than a turn: no mid-turn route; plan_route crosses at zero curvature."""
    table = _table(limits)
    R = 1.0 / limits.max_curvature
    start, goal = (0.0, 0.0, 0.0), (15.0 * R, 0.0, 0.0)
    vias = [(1.0 * R, 0.0), (1.02 * R, 0.01 * R), (1.0 * R, 0.02 * R)]
    mid, _, _ = _mid_turn(table, start, vias, goal)
    assert mid is None
    r = plan_route(table, start, vias, goal, crossing="mid_turn")
    assert r.crossing == "zero_curvature"
    assert max(waypoint_errors(r, vias)) <= POS_TOL * max(1.0, R)
    assert path_checks(r.path, goal, table.tuning)["within_limits"]


def test_plan_route_maps_merged_via_points():
    table = _table(Limits(1.0, 1.0))
    rng = np.random.default_rng(8)
    start, vias, goal = _spread_route(rng, 4, table, side=40.0)
    dup = [start[:2], vias[0], vias[0], vias[1], vias[2], vias[3], vias[3], goal[:2]]
    r = plan_route(table, start, dup, goal, crossing="mid_turn")
    single = plan_route(table, start, vias, goal, crossing="mid_turn")
    assert r.crossing == single.crossing == "mid_turn"
    assert r.length == single.length
    ws = r.waypoint_s
    assert ws[0] == 0.0 and ws[-1] == r.length
    assert ws[1] == ws[2] == single.waypoint_s[0] and ws[5] == ws[6] == single.waypoint_s[3]
    assert max(waypoint_errors(r, dup)) <= POS_TOL
    assert r.dubins_length == pytest.approx(dubins_route_length(start, dup, goal, r.dubins_headings, 1.0), rel=1e-9)
    with pytest.raises(ValueError):
        plan_route(table, start, vias, goal, crossing="sideways")


def test_timing_grows_about_linearly():
    """Mid-turn solve + assembly for 10 / 50 / 200 via points (reported, not asserted)."""
    table = _table(Limits(1.0, 1.0))
    rng = np.random.default_rng(21)
    out = []
    for n in (10, 50, 200):
        start, vias, goal = _spread_route(rng, n, table, side=60.0)
        k = table.tuning.k_max
        t0 = time.perf_counter()
        ref = dubins_route(start, vias, goal, k, n_headings=route_mod.REF_GRID)
        t1 = time.perf_counter()
        sol = mt.solve_mid_turn(table, start, vias, goal, ref)
        t2 = time.perf_counter()
        r = mt.build_mid_turn(table, start, vias, goal, sol) if sol is not None else None
        t3 = time.perf_counter()
        out.append((n, t1 - t0, t2 - t1, t3 - t2, None if sol is None else sol.iterations))
        if r is not None:
            plan = route_mod._mid_turn_plan(
                r, start, vias, goal, list(range(n)), k, (ref.length, list(ref.headings), "")
            )
            assert max(waypoint_errors(plan, vias)) <= POS_TOL
    print("\nmid-turn timing (n, dubins seed s, newton s, assembly s, iterations):")
    for row in out:
        print("  {:4d}  {:.4f}  {:.4f}  {:.4f}  {}".format(*row))
    assert sum(row[4] is not None for row in out) >= 2
