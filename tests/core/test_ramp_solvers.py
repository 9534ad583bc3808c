"""Every word solver with the ramp family: exact goals, bounds, batch = scalar, prunings valid.

The solvers see the ramp only through its pose table (core.ramp_table); these tests hold
them to what they hold the bump to: goals hit to 1e-9 and the bounds met on re-integrated
paths, many queries equal to one at a time, and the prunings (core.ccc_bounds,
core.ccc_occupancy) never leaving out a root within its budget.  The clothoid limit (no
acceleration bound) is compared with the clothoid planner's lengths of the benchmark's
reference file, query by query.
"""

from __future__ import annotations

import json
import math
from pathlib import Path as FsPath

import numpy as np
import pytest

import smoothpath.core.planners.batch as batch
import smoothpath.core.planners.near as near
import smoothpath.core.words.ccc_bounds as bounds
import smoothpath.core.words.ccc_occupancy as occupancy
import smoothpath.core.words.ccc_words as ccc_words
from smoothpath.core.checks import path_checks
from smoothpath.core.dubins import dubins_shortest
from smoothpath.core.geometry.path import Path, reintegrate, true_maxima
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.planners.route import plan_route, waypoint_errors
from smoothpath.core.planners.two_pose import SMOOTH_WORDS, best_candidate, best_elements, plan_two_pose
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words import ccc_newton
from smoothpath.core.words.dip_words import dip_pair, dip_pair_many, dip_pieces
from smoothpath.core.words.fast_csc import FAR_FACTOR
from smoothpath.core.words.reversal_words import reversal_ccc_many, reversal_pieces

TWO_PI = 2.0 * math.pi
POS_TOL = 1e-9  # x max(1, 1/k_max), m
HEAD_TOL = 1e-9  # rad
LEN_TOL = 1e-9  # normalised length / m
ANGLE_TOL = 1e-9  # rad
REFERENCE = FsPath(__file__).resolve().parents[2] / "bench" / "cc-dubins-reference.json"
#: The clothoid limit against the clothoid planner: median ratio at most, and no query longer
#: by more than this (relative) on the reference queries checked here.
CLOTHOID_MEDIAN = 1.0001
CLOTHOID_LONGER = 1e-6
#: Ramp tunings: the plateau (rho = 10), the clothoid, no plateau and L1 > 2 (rho = 1: the seed
#: grid of core.near), a small scale, and both bounds at another k_max.
LIMITS = [Limits(1.0, 1.0, 10.0), Limits(1.0, 1.0), Limits(1.0, 1.0, 1.0), Limits(2.0, 3.0, 4.0), Limits(0.5, 0.3, 0.2)]
_CACHE = PoseTableCache()


def _table(limits, c="auto"):
    return _CACHE.get(tune(limits, c, family="ramp"))


def _check(table, start, goal):
    plan = plan_two_pose(table, start, goal)
    k = table.tuning.k_max
    chk = path_checks(plan.path, goal, table.tuning)
    assert chk["end_position_error"] <= POS_TOL * max(1.0, 1.0 / k), (start, goal, chk)
    assert chk["end_heading_error"] <= HEAD_TOL, (start, goal, chk)
    assert chk["within_limits"], (start, goal, chk)
    assert {g.kind for g in plan.path.segments} <= {"line", "arc", "ramp"}
    assert plan.length >= dubins_shortest(start, goal, k).length * (1 - 1e-12) - 1e-12
    return plan


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_random_pairs_hit_the_goal_and_meet_the_bounds(limits):
    rng = np.random.default_rng(7)
    table = _table(limits)
    scale = 1.0 / limits.max_curvature
    words = set()
    for _ in range(40):
        spread = scale * rng.choice([0.5, 3.0, 25.0])
        start = (*rng.uniform(-spread, spread, 2), rng.uniform(-math.pi, math.pi))
        goal = (*rng.uniform(-spread, spread, 2), rng.uniform(-math.pi, math.pi))
        words.add(_check(table, start, goal).word)
    assert len(words) >= 4


def _near_queries(table, n, seed):
    rng = np.random.default_rng(seed)
    r = FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
    return r * np.exp(1j * rng.uniform(-math.pi, math.pi, n)), rng.uniform(0.0, TWO_PI, n)


def _same(a, b):
    assert a[1] == b[1], (a, b)
    assert abs(a[0] - b[0]) <= LEN_TOL
    for ea, eb in zip(a[2], b[2]):
        assert ea[0] == eb[0]
        np.testing.assert_allclose(ea[1:], eb[1:], atol=ANGLE_TOL)


@pytest.mark.parametrize("limits", LIMITS[:3], ids=str)
def test_batch_equals_scalar(limits):
    table = _table(limits)
    rng = np.random.default_rng(1)
    s = np.c_[rng.uniform(-15, 15, (300, 2)), rng.uniform(-math.pi, math.pi, 300)]
    g = np.c_[rng.uniform(-15, 15, (300, 2)), rng.uniform(-math.pi, math.pi, 300)]
    res = batch.solve_batch(table, s, g)
    assert res.vector.mean() > 0.6
    for i in range(len(s)):
        _same(res.elements(i), best_elements(table, tuple(s[i]), tuple(g[i])))


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_near_best_is_the_best_of_the_candidate_lists(limits):
    """near_best prunes (budgets, core.ccc_bounds, core.ccc_occupancy); near_candidates lists
    every candidate: the same choice, so no pruning left out a better root."""
    table = _table(limits)
    P, TH = _near_queries(table, 300, seed=7)
    lists = near.near_candidates(table, P, TH, SMOOTH_WORDS)
    kinds = {c[1] for mine in lists for c in mine}
    assert {"LRL", "RLR"} <= kinds
    for got, c in zip(near.near_best(table, P, TH, SMOOTH_WORDS), lists):
        if not c:
            assert got is None
            continue
        _same(got, best_candidate(c))


def test_near_best_is_the_same_without_its_batch_prunings(monkeypatch):
    table = _table(LIMITS[0])
    P, TH = _near_queries(table, 400, seed=17)
    with_it = near.near_best(table, P, TH, SMOOTH_WORDS)
    monkeypatch.setattr(near, "JOINT_MIN_TARGETS", 10**9)
    monkeypatch.setattr(ccc_words, "OCCUPANCY_MIN_TARGETS", 10**9)
    without = near.near_best(table, P, TH, SMOOTH_WORDS)
    for a, b in zip(with_it, without):
        assert a[1] == b[1] and a[0] == b[0] and a[2] == b[2]


def _end(table, d1, d2, d3):
    def E(d, sign):
        ch, _, _ = table.chord(np.asarray(d, dtype=float))
        return ch * np.exp(0.5j * sign * np.asarray(d))

    return E(d1, 1) + np.exp(1j * d1) * E(d2, -1) + np.exp(1j * (d1 - d2)) * E(d3, 1)


@pytest.mark.parametrize("limits", LIMITS[:3] + LIMITS[4:], ids=str)
def test_the_bounds_never_leave_out_a_built_path(limits):
    """smoothpath.core.words.ccc_bounds' bound, its joint bound and its pattern rows, and the occupancy map of three
    small turns, on turn triples built from the ramp's own chords (upper bounds: never out of
    reach of their own length)."""
    table = _table(limits)
    rng = np.random.default_rng(3)
    n = 40_000
    d = rng.uniform(0.0, TWO_PI, (3, n))
    d[:, : n // 2] = rng.uniform(0.0, 1.0, (3, n // 2)) ** 2 * (table.L1 + 2.0)  # short ones
    z = _end(table, *d)
    length = sum(table.turn_length(x) for x in d)
    B = d[0] - d[1] + d[2]
    for b in (B, B - TWO_PI):
        assert not bounds.out_of_reach(table, z, b, length).any()
        assert not bounds.joint_out_of_reach(table, z, b, length).any()
    L1 = table.L1
    for row, pattern in enumerate(bounds.PATTERNS):
        dd = [rng.uniform(0.0, L1, 5000) if c == "s" else rng.uniform(L1, TWO_PI, 5000) for c in pattern]
        zz = _end(table, *dd)
        masks = bounds.patterns_out_of_reach(table, zz, dd[0] - dd[1] + dd[2], sum(table.turn_length(x) for x in dd))
        assert not masks[row].any(), pattern
    small = rng.uniform(0.0, 1.25 * L1, (3, n))  # the pattern solver takes every tuning
    zs, _ = ccc_newton.ccc_pos(table, *small)
    assert not occupancy.sss_unreachable(table, zs, small[0] - small[1] + small[2]).any()


@pytest.mark.parametrize("limits", LIMITS[:3], ids=str)
def test_targets_out_of_reach_have_no_root_within_their_budget(limits):
    table = _table(limits)
    rng = np.random.default_rng(11)
    n = 1200
    r = FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
    Q = r * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    B, budget = rng.uniform(-TWO_PI, TWO_PI, n), rng.uniform(0.0, 14.0, n)
    t, d1, d2, d3 = near.ccc_targets(table, Q, B, np.maximum(1.0, np.abs(Q)))
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    assert t.size > n // 2
    for out in (bounds.out_of_reach(table, Q, B, budget), bounds.joint_out_of_reach(table, Q, B, budget)):
        assert not (out[t] & (length <= budget[t])).any()
        assert out.mean() > 0.1


@pytest.mark.parametrize("limits", LIMITS[:3], ids=str)
def test_dip_pairs_and_reversal_words_are_exact(limits):
    """Many at once equal one at a time, and the assembled pieces end at the goal (re-integrated)."""
    table = _table(limits)
    k = table.tuning.k_max
    P, TH = _near_queries(table, 200, seed=13)
    found = {"dip": 0, "reversal": 0}
    for word in ("LSL", "RSR"):
        many = dip_pair_many(table, P, TH, word)
        for i in range(P.size):
            one = dip_pair(table, P[i], TH[i], word)
            assert len(one) == len(many[i])
            for length, _w, elems in many[i]:
                _, s1, t1, A, t2 = elems[0]
                pieces, _, _ = dip_pieces(table, s1, t1, A, t2, k)
                path = Path(pieces, heading_table=table.heading)
                x, y, th = reintegrate(path)
                assert abs(complex(x, y) - P[i] / k) < POS_TOL and abs(math.remainder(th - TH[i], TWO_PI)) < HEAD_TOL
                assert path.length == pytest.approx(length / k, rel=1e-12)
                m = true_maxima(path)
                assert m["curvature_rate"] <= table.tuning.max_curvature_rate * (1 + 1e-9)
                found["dip"] += 1
    for word in ("LRL", "RLR"):
        for i, cands in enumerate(reversal_ccc_many(table, P, TH, word)):
            for length, _w, elems in cands:
                _, s1, *arcs = elems[0]
                pieces, _, _ = reversal_pieces(table, s1, arcs, k)
                path = Path(pieces, heading_table=table.heading)
                x, y, th = reintegrate(path)
                assert abs(complex(x, y) - P[i] / k) < POS_TOL and abs(math.remainder(th - TH[i], TWO_PI)) < HEAD_TOL
                assert path.length == pytest.approx(length / k, rel=1e-12)
                assert any(g.kind == "ramp" and g.curvature_start == -g.curvature_end != 0.0 for g in path.segments)
                found["reversal"] += 1
    assert found["dip"] > 5 and found["reversal"] > 5, found


@pytest.mark.parametrize("crossing", ["mid_turn", "zero_curvature"])
def test_routes_cross_every_via_point(crossing):
    limits = Limits(1.0, 1.0, 10.0)
    tuning = tune(limits, family="ramp")
    table = _table(limits)
    rng = np.random.default_rng(19)
    for _ in range(2):
        pts = rng.uniform(-12, 12, (5, 2))
        start = (pts[0, 0], pts[0, 1], float(rng.uniform(-3, 3)))
        goal = (pts[-1, 0], pts[-1, 1], float(rng.uniform(-3, 3)))
        vias = [tuple(p) for p in pts[1:-1]]
        route = plan_route(table, start, vias, goal, crossing=crossing)
        chk = path_checks(route.path, goal, tuning)
        assert chk["end_position_error"] <= POS_TOL and chk["end_heading_error"] <= HEAD_TOL
        assert chk["within_limits"]
        assert max(waypoint_errors(route, vias)) <= POS_TOL
        assert {g.kind for g in route.path.segments} <= {"line", "arc", "ramp"}


def test_clothoid_limit_matches_the_clothoid_planner():
    """No acceleration bound: the ramp is the clothoid, and the lengths are the clothoid planner's
    (bench/cc-dubins-reference.json, k_max = 1, sigma = 1) or shorter, query by query."""
    ref = json.loads(REFERENCE.read_text())
    queries = np.asarray(ref["queries"], dtype=float)[:150]
    cc = np.asarray(ref["cc_dubins_length"]["1.0"], dtype=float)[:150]
    table = _table(Limits(1.0, 1.0))
    ratio = np.array([plan_two_pose(table, tuple(q[:3]), tuple(q[3:])).length for q in queries]) / cc
    assert np.median(ratio) <= CLOTHOID_MEDIAN
    assert not (ratio > 1.0 + CLOTHOID_LONGER).any(), np.flatnonzero(ratio > 1.0 + CLOTHOID_LONGER)
    assert (ratio < 1.0 - 1e-3).any()  # some are shorter: CCC, dips, small turns
