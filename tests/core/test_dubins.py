"""Tests of core.dubins, the classic Dubins reference solver.

Independent references: bench/cc-dubins-reference.json (2000 queries whose
shortest lengths three independent implementations agree on) and OMPL's
``ompl.base.DubinsStateSpace`` (PyPI wheel ``ompl``, test extra).
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

import smoothpath.core.dubins as dub
from smoothpath.core.dubins import (
    CLOSURE_TOL,
    WORDS,
    DubinsPath,
    dubins_endpose,
    dubins_route,
    dubins_route_length,
    dubins_shortest,
    dubins_shortest_batch,
    dubins_words,
    dubins_words_batch,
)

REFERENCE = Path(__file__).resolve().parents[2] / "bench" / "cc-dubins-reference.json"
REF_TOL = 1e-9  # m; reference lengths at k_max = 1
TIE_TOL = 1e-9  # m; two words this close are a tie
OMPL_REL_TOL = 1e-9  # relative
SCALE_REL_TOL = 1e-12  # relative
BATCH_TOL = 1e-12  # m
EDGE_TOL = 1e-12  # m or rad
ROUTE_TOL = 1e-9  # m


def _random_pairs(rng: np.random.Generator, n: int, half_width: float = 20.0) -> np.ndarray:
    """(n, 6) array of [x0, y0, th0, x1, y1, th1] (m, m, rad)."""
    xy = rng.uniform(-half_width, half_width, size=(n, 4))
    th = rng.uniform(-math.pi, math.pi, size=(n, 2))
    return np.column_stack([xy[:, 0], xy[:, 1], th[:, 0], xy[:, 2], xy[:, 3], th[:, 1]])


def _pose_error(a, b) -> float:
    """max(position error (m), wrapped heading error (rad))."""
    dth = (a[2] - b[2] + math.pi) % (2 * math.pi) - math.pi
    return max(math.hypot(a[0] - b[0], a[1] - b[1]), abs(dth))


# ----------------------------------------------------------- references ----
def test_reference_file_lengths_and_words():
    data = json.loads(REFERENCE.read_text())
    queries, lengths, words = data["queries"], data["dubins_length"], data["dubins_word"]
    assert len(queries) == len(lengths) == len(words) == 2000
    worst = 0.0
    for q, ref_len, ref_word in zip(queries, lengths, words):
        best = dubins_shortest(q[:3], q[3:], 1.0)
        worst = max(worst, abs(best.length - ref_len))
        if best.word != ref_word:  # only a tie may pick a different word
            alt = dubins_words(q[:3], q[3:], 1.0)[ref_word]
            assert alt is not None and abs(alt.length - best.length) <= TIE_TOL, (q, ref_word)
    assert worst <= REF_TOL, worst


def test_matches_ompl_dubins_state_space():
    import ompl.base as ob  # test extra: a missing reference must fail, not skip

    rng = np.random.default_rng(20240601)
    pairs = _random_pairs(rng, 2000)
    for k in (0.2, 1.0, 4.0):
        space = ob.DubinsStateSpace(1.0 / k)
        a, b = space.allocState(), space.allocState()
        worst = 0.0
        for x0, y0, t0, x1, y1, t1 in pairs:
            a.setX(x0), a.setY(y0), a.setYaw(t0)
            b.setX(x1), b.setY(y1), b.setYaw(t1)
            ref = space.distance(a, b)
            ours = dubins_shortest((x0, y0, t0), (x1, y1, t1), k).length
            worst = max(worst, abs(ours - ref) / max(ref, 1.0))
        assert worst <= OMPL_REL_TOL, (k, worst)


#: OMPL's own tolerances (ompl/base/spaces/src/DubinsStateSpace.cpp): poses closer than
#: DUBINS_EPS turning radii with headings as close get the straight line between them, and a
#: word whose squared straight is above DUBINS_ZERO, or a turn within DUBINS_EPS / 2 of a full
#: circle, is taken as exact; there OMPL is the reference only to about those tolerances.
OMPL_DUBINS_EPS = 1e-6
OMPL_TOLERANCE_REL = 1e-6


def _near_and_degenerate_pairs(rng: np.random.Generator, k: float) -> dict:
    """Pose pairs near each other (within two turning radii) and degenerate ones: goal = start,
    the same point at another heading, straight ahead and behind, one arc of a turning circle
    (with its length r |a|), steps of 1e-12 .. 1e-3 turning radii."""
    r = 1.0 / k
    out = {}
    near = _random_pairs(rng, 3000)
    near[:, 3:5] = near[:, 0:2] + rng.uniform(-2.0 * r, 2.0 * r, size=(3000, 2))
    out["near"] = near
    base = _random_pairs(rng, 1400)
    same = base[:200].copy()
    same[:, 3:] = same[:, :3]
    out["goal = start"] = same
    turned = base[200:400].copy()
    turned[:, 3:5] = turned[:, 0:2]
    turned[100:, 5] = turned[100:, 2] + rng.choice([math.pi, -math.pi, math.pi / 2], 100)
    out["same point, another heading"] = turned
    line = base[400:700].copy()
    d = rng.uniform(-10.0 * r, 10.0 * r, 300)
    line[:, 3] = line[:, 0] + d * np.cos(line[:, 2])
    line[:, 4] = line[:, 1] + d * np.sin(line[:, 2])
    line[:, 5] = line[:, 2]
    out["straight ahead or behind"] = line
    arc = base[700:1100].copy()
    a = rng.uniform(1e-6, math.pi, 400)
    side = np.where(rng.random(400) < 0.5, 1.0, -1.0)
    cx = arc[:, 0] - side * r * np.sin(arc[:, 2])
    cy = arc[:, 1] + side * r * np.cos(arc[:, 2])
    th = arc[:, 2] + side * a
    arc[:, 3] = cx + side * r * np.sin(th)
    arc[:, 4] = cy - side * r * np.cos(th)
    arc[:, 5] = th
    out["one arc"] = (arc, r * a)
    tiny = base[1100:1400].copy()
    step = r * 10.0 ** rng.uniform(-12.0, -3.0, 300)
    ang = rng.uniform(-math.pi, math.pi, 300)
    tiny[:, 3] = tiny[:, 0] + step * np.cos(ang)
    tiny[:, 4] = tiny[:, 1] + step * np.sin(ang)
    tiny[:, 5] = tiny[:, 2] + rng.choice([0.0, 1e-9, -1e-9, 1e-3, math.pi], 300)
    out["tiny step"] = tiny
    return out


def _ompl_lengths(space, pairs: np.ndarray) -> np.ndarray:
    a, b = space.allocState(), space.allocState()
    ref = np.empty(len(pairs))
    for i, (x0, y0, t0, x1, y1, t1) in enumerate(pairs.tolist()):
        a.setX(x0), a.setY(y0), a.setYaw(t0)
        b.setX(x1), b.setY(y1), b.setYaw(t1)
        ref[i] = space.distance(a, b)
    return ref


def _vectorised_lengths(pairs: np.ndarray, k: float) -> dict:
    """The shortest length of each pair by the three vectorised paths: the six words at once
    (dubins_words_batch), dubins_shortest_batch, and core.batch_answer's Dubins reference."""
    import types

    from smoothpath.core.batch_answer import _dubins

    words = dubins_words_batch(*pairs.T, k)
    lengths = np.stack([np.where(np.isnan(words[w]).any(axis=1), np.inf, words[w].sum(axis=1)) for w in WORDS], 1)
    _, best = dubins_shortest_batch(*pairs.T, k)
    ans = types.SimpleNamespace(n=len(pairs))
    _dubins(ans, pairs[:, :3], pairs[:, 3:], k, None)
    return {"dubins_words_batch": lengths.min(axis=1), "dubins_shortest_batch": best, "batch_answer": ans.dubins_length}


def test_the_vectorised_dubins_matches_ompl_on_far_near_and_degenerate_pairs():
    """The vectorised Dubins lengths against OMPL's DubinsStateSpace to 1e-9 of the larger of the
    length and the turning radius, on far, near and degenerate pairs; where OMPL applies its own
    tolerances (one arc, steps below DUBINS_EPS turning radii) against the exact answer instead
    (r |a|; for a step, the path of the chosen word closes on the goal), and OMPL to its tolerance."""
    import ompl.base as ob  # test extra: a missing reference must fail, not skip

    rng = np.random.default_rng(20261220)
    for k in (0.2, 1.0, 4.0):
        r = 1.0 / k
        space = ob.DubinsStateSpace(r)
        groups = {"far": _random_pairs(rng, 4000), **_near_and_degenerate_pairs(rng, k)}
        arcs, arc_length = groups.pop("one arc")
        tiny = groups.pop("tiny step")
        step = np.hypot(tiny[:, 3] - tiny[:, 0], tiny[:, 4] - tiny[:, 1]) * k
        groups["tiny step, past DUBINS_EPS"] = tiny[step >= OMPL_DUBINS_EPS]
        for name, pairs in groups.items():
            ref = _ompl_lengths(space, pairs)
            tol = OMPL_REL_TOL * np.maximum(ref, r)
            for how, ours in _vectorised_lengths(pairs, k).items():
                err = np.abs(ours - ref)
                worst = int(np.argmax(err / tol))
                assert np.all(err <= tol), (k, name, how, pairs[worst].tolist(), ours[worst], ref[worst])
        # one arc of a turning circle: r |a| (OMPL to its tolerance)
        ref = _ompl_lengths(space, arcs)
        for how, ours in _vectorised_lengths(arcs, k).items():
            assert np.all(np.abs(ours - arc_length) <= OMPL_REL_TOL * np.maximum(arc_length, r)), (k, how)
            assert np.all(np.abs(ours - ref) <= OMPL_TOLERANCE_REL * np.maximum(ref, r)), (k, how)
        # steps below OMPL's DUBINS_EPS: OMPL answers the distance; the true shortest path closes on the goal
        small = tiny[step < OMPL_DUBINS_EPS]
        lengths = _vectorised_lengths(small, k)
        for i, q in enumerate(small):
            best = dubins_shortest(q[:3], q[3:], k)
            assert all(abs(v[i] - best.length) <= BATCH_TOL * max(best.length, r) for v in lengths.values()), (k, q)
            assert _pose_error(dubins_endpose(q[:3], best, k), q[3:]) <= CLOSURE_TOL


# --------------------------------------------------------------- closure ----
@pytest.mark.parametrize("k", [0.1, 1.0, 5.0])
def test_every_word_closes_on_goal(k):
    rng = np.random.default_rng(7 + int(10 * k))
    far = _random_pairs(rng, 1500)
    near = _random_pairs(rng, 500, half_width=1.5 / k)  # d of order 1: CCC words exist
    tol = CLOSURE_TOL * max(1.0, 1.0 / k)
    n_checked = 0
    for q in np.vstack([far, near]):
        start, goal = tuple(q[:3]), tuple(q[3:])
        for word, path in dubins_words(start, goal, k, check_closure=True).items():
            if path is None:
                continue
            assert path.word == word
            assert abs(sum(path.segment_lengths) - path.length) <= EDGE_TOL * max(1.0, path.length)
            assert _pose_error(dubins_endpose(start, path, k), goal) <= tol, (word, q)
            n_checked += 1
    assert n_checked > 2000 * 4  # LSL and RSR always exist, most others often


def test_check_closure_detects_a_wrong_solver(monkeypatch):
    good = dub._SOLVERS["LSR"]
    monkeypatch.setitem(dub._SOLVERS, "LSR", lambda a, b, d: (lambda r: r and (r[0] + 1e-6, r[1], r[2]))(good(a, b, d)))
    with pytest.raises(RuntimeError, match="LSR"):
        for q in _random_pairs(np.random.default_rng(3), 50):
            dubins_words(q[:3], q[3:], 1.0, check_closure=True)


def test_turn_angles_match_endpose_heading():
    rng = np.random.default_rng(11)
    for q in _random_pairs(rng, 200):
        for k in (0.5, 2.0):
            for path in filter(None, dubins_words(q[:3], q[3:], k).values()):
                turns = path.turn_angles(k)
                for c, turn, s in zip(path.word, turns, path.segment_lengths):
                    expected = {"L": s * k, "R": -s * k, "S": 0.0}[c]
                    assert turn == pytest.approx(expected, abs=EDGE_TOL)
                dth = q[2] + sum(turns) - dubins_endpose(q[:3], path, k)[2]
                assert abs((dth + math.pi) % (2 * math.pi) - math.pi) <= EDGE_TOL


# --------------------------------------------------------- scaling/batch ----
@pytest.mark.parametrize("s", [0.01, 3.7, 250.0])
def test_scaling_poses_and_radius_scales_length(s):
    rng = np.random.default_rng(5)
    for q in _random_pairs(rng, 300):
        k = 0.8
        base = dubins_shortest(q[:3], q[3:], k).length
        qs = q * np.array([s, s, 1.0, s, s, 1.0])
        scaled = dubins_shortest(qs[:3], qs[3:], k / s).length
        assert abs(scaled - s * base) <= SCALE_REL_TOL * s * base, (q, s)


def test_batch_equals_scalar():
    rng = np.random.default_rng(99)
    pairs = np.vstack([_random_pairs(rng, 900), _random_pairs(rng, 100, half_width=1.0)])
    ks = rng.choice([0.1, 1.0, 5.0], size=len(pairs))
    batch = dubins_words_batch(*pairs.T, ks)
    idx, best = dubins_shortest_batch(*pairs.T, ks)
    assert idx.shape == best.shape == (len(pairs),) and all(batch[w].shape == (len(pairs), 3) for w in WORDS)
    for i, (q, k) in enumerate(zip(pairs, ks)):
        scalar = dubins_words(q[:3], q[3:], k)
        for w in WORDS:
            if scalar[w] is None:
                assert np.all(np.isnan(batch[w][i])), (w, q)
            else:
                np.testing.assert_allclose(batch[w][i], scalar[w].segment_lengths, rtol=0, atol=BATCH_TOL)
        ref = dubins_shortest(q[:3], q[3:], k)
        assert abs(best[i] - ref.length) <= BATCH_TOL
        assert WORDS[idx[i]] == ref.word or abs(scalar[WORDS[idx[i]]].length - ref.length) <= BATCH_TOL


def test_batch_word_restriction_and_edge_rows():
    x0, y0, t0 = np.array([1.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])
    x1, y1, t1 = np.array([1.0, 0.0, 7.0]), np.array([2.0, 0.0, 0.0]), np.array([0.3, math.pi, 0.0])
    idx, length = dubins_shortest_batch(x0, y0, t0, x1, y1, t1, 1.0)
    assert WORDS[idx[0]] == "LSL" and length[0] == 0.0
    assert length[1] == pytest.approx(7 * math.pi / 3, abs=EDGE_TOL)
    assert WORDS[idx[2]] == "LSL" and length[2] == pytest.approx(7.0, abs=EDGE_TOL)
    idx, length = dubins_shortest_batch(x0, y0, t0, x1, y1, t1, 1.0, words=["RSR"])
    assert np.all(idx == WORDS.index("RSR"))
    with pytest.raises(ValueError, match="words"):
        dubins_shortest_batch(x0, y0, t0, x1, y1, t1, 1.0, words=["RLR"])


# ------------------------------------------------------------ edge cases ----
def test_coincident_start_and_goal_is_zero_length():
    rng = np.random.default_rng(1)
    for x, y, th in rng.uniform(-50, 50, size=(50, 3)):
        for goal_heading in (th, th + 2 * math.pi, th - 4 * math.pi):
            for k in (0.1, 1.0, 5.0):
                p = dubins_shortest((x, y, th), (x, y, goal_heading), k)
                assert p.word == "LSL" and p.segment_lengths == (0.0, 0.0, 0.0) and p.length == 0.0


@pytest.mark.parametrize("k", [0.25, 1.0, 3.0])
def test_opposite_heading_at_same_point(k):
    # Turning round on the spot: the CCC word with arcs pi/3, 5*pi/3, pi/3.
    for th in (0.0, 1.0, -2.5):
        p = dubins_shortest((4.0, -1.0, th), (4.0, -1.0, th + math.pi), k)
        assert p.word in ("RLR", "LRL")
        assert p.length == pytest.approx(7 * math.pi / (3 * k), rel=EDGE_TOL)
        np.testing.assert_allclose(p.segment_lengths, np.array([1, 5, 1]) * math.pi / (3 * k), atol=1e-9)
        assert _pose_error(dubins_endpose((4.0, -1.0, th), p, k), (4.0, -1.0, th + math.pi)) <= CLOSURE_TOL / k


@pytest.mark.parametrize("k", [0.2, 1.0, 5.0])
@pytest.mark.parametrize("turn", [0.3, 1.0, 2.0, 3.0, -0.3, -1.0, -2.0, -3.0])
def test_goal_on_turning_circle_is_a_single_arc(k, turn):
    r, th0 = 1.0 / k, 0.4
    side = math.copysign(1.0, turn)
    cx, cy = 2.0 - side * r * math.sin(th0), 3.0 + side * r * math.cos(th0)  # circle centre
    goal = (cx + side * r * math.sin(th0 + turn), cy - side * r * math.cos(th0 + turn), th0 + turn)
    p = dubins_shortest((2.0, 3.0, th0), goal, k)
    assert p.length == pytest.approx(abs(turn) * r, rel=1e-9)
    assert p.word in (("LSL", "LSR") if turn > 0 else ("RSR", "RSL"))
    assert p.segment_lengths[1] <= 1e-9 * r
    assert _pose_error(dubins_endpose((2.0, 3.0, th0), p, k), goal) <= CLOSURE_TOL * max(1, r)


@pytest.mark.parametrize("word", ["LSR", "RSL", "LRL", "RLR"])
def test_words_with_touching_circles_exist(word):
    # Arcs only, built by driving: LSR/RSL with a zero straight (the circles
    # touch, p^2 = 0) and LRL/RLR with a middle arc of exactly pi (cos = -1).
    rng = np.random.default_rng(sum(map(ord, word)))
    for t, q in rng.uniform(0.2, 2.5, size=(40, 2)):
        for k in (0.2, 1.0, 5.0):
            mid = 0.0 if word[1] == "S" else math.pi / k
            path = DubinsPath(word, (t / k, mid, q / k), (t + q) / k + mid)
            start = (1.0, -2.0, t - q)
            goal = dubins_endpose(start, path, k)
            got = dubins_words(start, goal, k, check_closure=True)[word]
            assert got is not None, (word, t, q, k)
            np.testing.assert_allclose(got.segment_lengths, path.segment_lengths, atol=1e-7 / k)
            # p = sqrt(p^2) is ill-conditioned at p^2 = 0: round-off of 1e-16 in
            # p^2 moves the split of the path by ~1e-8, so batch and scalar
            # agree here only to that (the path still closes, see above).
            batch = dubins_words_batch(*start, *goal, k)[word][0]
            np.testing.assert_allclose(batch, path.segment_lengths, rtol=0, atol=1e-7 / k)


def test_straight_ahead_is_the_distance():
    rng = np.random.default_rng(4)
    for x, y, th, dist in rng.uniform([-9, -9, -math.pi, 0.01], [9, 9, math.pi, 30], size=(100, 4)):
        goal = (x + dist * math.cos(th), y + dist * math.sin(th), th)
        for k in (0.1, 1.0, 5.0):
            p = dubins_shortest((x, y, th), goal, k)
            assert p.word in ("LSL", "RSR")
            assert p.length == pytest.approx(dist, rel=EDGE_TOL)
            assert p.segment_lengths[0] <= EDGE_TOL and p.segment_lengths[2] <= EDGE_TOL


def test_word_restriction_and_input_errors():
    start, goal = (0.0, 0.0, 0.0), (10.0, 2.0, 1.0)
    allw = dubins_words(start, goal, 1.0)
    assert dubins_shortest(start, goal, 1.0, words=["LSR"]) == allw["LSR"]
    assert dubins_shortest(start, goal, 1.0, words="RSL") == allw["RSL"]
    best = min((p for p in allw.values() if p is not None), key=lambda p: p.length)
    assert dubins_shortest(start, goal, 1.0) == best
    assert allw["RLR"] is None and allw["LRL"] is None  # d = sqrt(104) > 4
    for bad in (["RLR", "LRL"], ["XYZ"], []):
        with pytest.raises(ValueError, match="words"):
            dubins_shortest(start, goal, 1.0, words=bad)
    for k in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="k_max"):
            dubins_shortest(start, goal, k)
    with pytest.raises(ValueError, match="goal"):
        dubins_shortest(start, (1.0, math.nan, 0.0), 1.0)
    with pytest.raises(ValueError, match="segment_lengths"):
        DubinsPath("LSL", (1.0, -0.5, 0.0), 0.5)


# ---------------------------------------------------------------- routes ----
def _random_route(rng, n_via, half_width=10.0):
    start = (*rng.uniform(-half_width, half_width, 2), rng.uniform(-math.pi, math.pi))
    goal = (*rng.uniform(-half_width, half_width, 2), rng.uniform(-math.pi, math.pi))
    return start, rng.uniform(-half_width, half_width, size=(n_via, 2)), goal


def test_route_without_via_points_is_dubins_shortest():
    start, goal = (1.0, 2.0, 0.5), (-4.0, 6.0, -2.0)
    res = dubins_route(start, [], goal, 0.7)
    ref = dubins_shortest(start, goal, 0.7)
    assert res.length == ref.length and res.legs == [ref] and res.headings.shape == (0,)
    assert dubins_route_length(start, [], goal, [], 0.7) == ref.length


@pytest.mark.parametrize("n_via", [1, 2, 4])
def test_route_is_optimal_and_consistent(n_via):
    rng = np.random.default_rng(100 + n_via)
    for _ in range(2):
        k = float(rng.choice([0.5, 1.0, 2.0]))
        start, vias, goal = _random_route(rng, n_via)
        res = dubins_route(start, vias, goal, k)
        grid_only = dubins_route(start, vias, goal, k, refine=False)
        assert res.headings.shape == (n_via,) and len(res.legs) == n_via + 1
        assert np.all((res.headings >= -math.pi) & (res.headings < math.pi))
        assert res.length <= grid_only.length + 1e-12  # refinement never lengthens
        assert dubins_route_length(start, vias, goal, res.headings, k) == pytest.approx(res.length, abs=1e-12)
        pts = np.vstack([start[:2], vias, goal[:2]])
        assert res.length >= np.sum(np.hypot(*np.diff(pts, axis=0).T)) - ROUTE_TOL
        assert res.length < grid_only.length - 1e-7  # the refinement does improve here
        for h in rng.uniform(-math.pi, math.pi, size=(20, n_via)):
            assert res.length <= dubins_route_length(start, vias, goal, h, k) + ROUTE_TOL
        for i, dh in itertools.product(range(n_via), (-1e-2, -1e-3, 1e-3, 1e-2)):
            nudged = res.headings + dh * (np.arange(n_via) == i)  # local optimum per heading
            assert res.length <= dubins_route_length(start, vias, goal, nudged, k) + ROUTE_TOL
        poses = [start] + [(*v, h) for v, h in zip(vias, res.headings)] + [goal]
        for leg, p, q in zip(res.legs, poses[:-1], poses[1:]):
            assert _pose_error(dubins_endpose(p, leg, k), q) <= CLOSURE_TOL * max(1, 1 / k)


@pytest.mark.parametrize("n_via,n_headings", [(2, 8), (3, 6)])
def test_route_grid_dp_equals_brute_force(n_via, n_headings):
    rng = np.random.default_rng(n_via * 31)
    grid = np.linspace(-math.pi, math.pi, n_headings, endpoint=False)
    for _ in range(4):
        start, vias, goal = _random_route(rng, n_via, half_width=2.5)  # legs ~ radius: coupled
        res = dubins_route(start, vias, goal, 1.0, n_headings=n_headings, refine=False)
        combos = itertools.product(grid, repeat=n_via)
        brute = min(dubins_route_length(start, vias, goal, h, 1.0) for h in combos)
        assert res.length == pytest.approx(brute, abs=1e-12)
        assert all(np.any(np.abs(grid - h) < 1e-15) for h in res.headings)


def test_route_refinement_keeps_only_improvements(monkeypatch):
    # A local search that returns the far end of its bracket (a grid heading,
    # so never better than the grid optimum) must be rejected every time.
    monkeypatch.setattr(dub, "_refine_heading", lambda f, fb, h, half: (h + half, f(h + half)))
    start, vias, goal = _random_route(np.random.default_rng(21), 3)
    refined = dubins_route(start, vias, goal, 1.0, n_headings=16)
    grid_only = dubins_route(start, vias, goal, 1.0, n_headings=16, refine=False)
    assert refined.length == grid_only.length
    np.testing.assert_array_equal(refined.headings, grid_only.headings)


def test_route_uses_one_grid_batch_per_leg(monkeypatch):
    calls = []
    real = dub.dubins_shortest_batch

    def counting(*args, **kwargs):
        calls.append(np.size(args[2]))
        return real(*args, **kwargs)

    monkeypatch.setattr(dub, "dubins_shortest_batch", counting)
    start, vias, goal = _random_route(np.random.default_rng(8), 5)
    dubins_route(start, vias, goal, 1.0, n_headings=12, refine=False)
    assert calls == [12] + [144] * 4 + [12]


def test_route_input_errors():
    with pytest.raises(ValueError, match="headings"):
        dubins_route_length((0, 0, 0), [(1, 1), (2, 2)], (3, 3, 0), [0.0], 1.0)
    with pytest.raises(ValueError, match="via_points"):
        dubins_route((0, 0, 0), [(1, 1, 0)], (3, 3, 0), 1.0)
    with pytest.raises(ValueError, match="n_headings"):
        dubins_route((0, 0, 0), [(1, 1)], (3, 3, 0), 1.0, n_headings=0)


def test_csc_first_arcs_are_the_batch_words_first_arcs_bit_for_bit():
    from smoothpath.core.dubins import csc_first_arcs_batch, dubins_words_batch

    rng = np.random.default_rng(17)
    n = 20000
    x, y = rng.uniform(-30.0, 30.0, (2, n))
    th = rng.uniform(0.0, 2.0 * math.pi, n)
    x[:4], y[:4], th[:2] = 0.0, 0.0, 0.0  # coincident poses, a pure rotation
    x[4:8], y[4:8] = 2.0, 0.0  # tangent circles of the opposite words
    ref = dubins_words_batch(np.zeros(n), np.zeros(n), np.zeros(n), x, y, th, 1.0)
    ref = np.stack([ref[w][:, 0] for w in ("LSL", "RSR", "LSR", "RSL")], axis=1)
    mine = csc_first_arcs_batch(x, y, th)
    assert np.isnan(ref).any() and np.array_equal(np.isnan(mine), np.isnan(ref))
    assert np.array_equal(np.nan_to_num(mine, nan=-1.0).view(np.int64), np.nan_to_num(ref, nan=-1.0).view(np.int64))


def test_the_batch_words_fast_wraps_give_np_mods_bits(monkeypatch):
    """dubins_words_batch wraps its inner angles with the fast wrap (core.geometry.angles.wrap_2pi,
    exact in (-4 pi, 4 pi)): every segment of every word has the bits np.mod's wrap gives, on
    random poses and at the edges of the angles' ranges (headings at 0, just below 2 pi and at
    pi, coincident and tangent poses, far goals)."""
    import smoothpath.core.dubins as dubins

    rng = np.random.default_rng(29)
    n = 20000
    x0, y0, x1, y1 = rng.uniform(-30.0, 30.0, (4, n))
    th0, th1 = rng.uniform(-4.0 * math.pi, 4.0 * math.pi, (2, n))
    edge = np.array([0.0, math.pi, -math.pi, np.nextafter(2.0 * math.pi, 0.0), 2.0 * math.pi, 1e-17, -1e-17])
    th0[: edge.size**2], th1[: edge.size**2] = np.repeat(edge, edge.size), np.tile(edge, edge.size)
    x1[:100], y1[:100] = x0[:100], y0[:100]  # coincident
    x1[100:200], y1[100:200] = x0[100:200] + 2.0, y0[100:200]  # tangent circles
    x1[200:300] = x0[200:300] + 1e6  # far
    got = dubins.dubins_words_batch(x0, y0, th0, x1, y1, th1, 1.0)
    monkeypatch.setattr(dubins, "_wrap_inner_v", dubins._mod2pi_v)
    ref = dubins.dubins_words_batch(x0, y0, th0, x1, y1, th1, 1.0)
    for word in dubins.WORDS:
        a, b = np.nan_to_num(got[word], nan=-1.0), np.nan_to_num(ref[word], nan=-1.0)
        assert np.array_equal(a.view(np.int64), b.view(np.int64)), word
    assert any(np.isnan(ref[w]).any() for w in dubins.WORDS)
