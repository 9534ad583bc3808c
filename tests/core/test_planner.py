"""Two-pose planner: exact goal, bounds, Dubins lower bound, awkward poses."""

import math

import numpy as np
import pytest

from smoothpath.core.checks import path_checks
from smoothpath.core.dubins import dubins_shortest
from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.shapes.tuning import Limits, tune

POS_TOL = 1e-9  # x max(1, 1/k_max), metres
HEAD_TOL = 1e-9  # rad
LEN_RTOL = 1e-12  # relative slack of the Dubins lower bound


def _table(limits, c="auto"):
    return PoseTable(tune(limits, c))


def _check(table, start, goal):
    plan = plan_two_pose(table, start, goal)
    k = table.tuning.k_max
    chk = path_checks(plan.path, goal, table.tuning)
    assert chk["end_position_error"] <= POS_TOL * max(1.0, 1.0 / k), (start, goal, chk)
    assert chk["end_heading_error"] <= HEAD_TOL, (start, goal, chk)
    assert chk["within_limits"], (start, goal, chk)
    dub = dubins_shortest(start, goal, k).length
    assert plan.length >= dub * (1 - LEN_RTOL) - 1e-12, (start, goal, plan.length, dub)
    assert math.isclose(plan.length, sum(g.length for g in plan.path.segments), rel_tol=1e-12)
    return plan


LIMITS = [Limits(1.0), Limits(1.0, 1.0), Limits(0.2, 0.05, 0.02), Limits(5.0, None, 200.0), Limits(2.0, 3.0, 4.0)]


@pytest.mark.parametrize("limits", LIMITS, ids=lambda l: f"{l}")
def test_random_pairs_hit_the_goal_and_meet_the_bounds(limits):
    rng = np.random.default_rng(7)
    table = _table(limits)
    scale = 1.0 / limits.max_curvature
    for _ in range(40):
        spread = scale * (rng.choice([0.5, 3.0, 25.0]))
        start = (*rng.uniform(-spread, spread, 2), rng.uniform(-math.pi, math.pi))
        goal = (*rng.uniform(-spread, spread, 2), rng.uniform(-math.pi, math.pi))
        _check(table, start, goal)


def test_paper_figure_13_lsr_turns():
    table = _table(Limits(1.0), c=1.0)
    start = (10.0, 0.0, math.radians(30))
    goal = (0.0, 10.0, math.radians(60))
    plan = plan_two_pose(table, start, goal, words=["LSR"])
    assert plan.word == "LSR"
    a1, a2 = plan.turns[0].angle / math.pi, plan.turns[1].angle / math.pi
    assert abs(a1 - 0.662) < 5e-4 and abs(a2 + 0.495) < 5e-4  # NOTES.md point 8
    assert abs(plan.length - 16.678) < 5e-4
    assert abs(plan.dubins.length - 15.516) < 5e-4
    _check(table, start, goal)


@pytest.mark.parametrize(
    "goal",
    [
        (0.0, 0.0, 0.0),  # start equal to goal
        (0.0, 0.0, math.pi),  # same point, opposite heading
        (0.0, 0.0, 1e-9),  # same point, nearly the same heading
        (-1.0, 0.0, 0.0),  # goal just behind
        (-30.0, 0.0, math.pi),  # far behind, reversed
        (0.3, 0.0, math.pi),  # hairpin
        (5.0, 0.0, 0.0),  # straight ahead
        (2.0, 2.0, math.pi / 2),  # on the left turning circle's far side
        (1e-12, -1e-12, 0.0),  # nearly coincident
    ],
)
@pytest.mark.parametrize(
    "limits", [Limits(1.0), Limits(1.0, 0.05), Limits(1.0, None, 0.01)], ids=["nobounds", "smallsigma", "smallrho"]
)
def test_awkward_poses_get_valid_paths(goal, limits):
    plan = _check(_table(limits), (0.0, 0.0, 0.0), goal)
    if goal == (0.0, 0.0, 0.0):
        assert plan.length == 0.0


def test_straight_ahead_is_a_line():
    plan = _check(_table(Limits(1.0, 1.0)), (0.0, 0.0, 0.0), (7.0, 0.0, 0.0))
    assert abs(plan.length - 7.0) < 1e-12
    assert [g.kind for g in plan.path.segments] == ["line"]


@pytest.mark.parametrize("words", [None, ["LSL"], ["RSR"], ["RSR", "LSL"], ["LSR", "LRL"]], ids=str)
def test_straight_ahead_in_any_frame_is_a_line_for_every_csc_word(words):
    """A goal straight ahead of a rotated start carries a round-off lateral offset (about 1e-15 m):
    still the straight line, whatever CSC word is allowed (LSL or RSR alone took a full loop)."""
    table = _table(Limits(1.0, 1.0))
    for heading in (0.5, -2.0, 3.0):
        for dist in (25.0, 0.3, 400.0):
            start = (1.0, -2.0, heading)
            goal = (1.0 + dist * math.cos(heading), -2.0 + dist * math.sin(heading), heading)
            plan = plan_two_pose(table, start, goal, words)
            chk = path_checks(plan.path, goal, table.tuning)
            assert chk["end_position_error"] <= POS_TOL and chk["end_heading_error"] <= HEAD_TOL, chk
            assert abs(plan.length - dist) <= 1e-12 * dist, (words, heading, dist, plan.word, plan.length)
            assert [g.kind for g in plan.path.segments] == ["line"]
            assert plan.word == (
                "LSL" if words is None else next(w for w in ("LSL", "RSR", "LSR", "RSL") if w in words)
            )


def test_deterministic():
    table = _table(Limits(1.0, 1.0))
    a = plan_two_pose(table, (1.0, 2.0, 0.3), (-4.0, 1.0, 2.5))
    b = plan_two_pose(table, (1.0, 2.0, 0.3), (-4.0, 1.0, 2.5))
    assert a.word == b.word and a.length == b.length
    assert [(g.kind, g.length) for g in a.path.segments] == [(g.kind, g.length) for g in b.path.segments]


def test_scaling_poses_and_curvature_scales_length():
    rng = np.random.default_rng(3)
    base = _table(Limits(1.0, 1.0, 2.0))
    for s in (0.01, 3.0, 250.0):
        scaled = _table(Limits(1.0 / s, 1.0 / s**2, 2.0 / s**3))
        for _ in range(5):
            st = (*rng.uniform(-6, 6, 2), rng.uniform(-3, 3))
            gl = (*rng.uniform(-6, 6, 2), rng.uniform(-3, 3))
            a = plan_two_pose(base, st, gl)
            b = plan_two_pose(scaled, (st[0] * s, st[1] * s, st[2]), (gl[0] * s, gl[1] * s, gl[2]))
            assert b.word == a.word
            assert math.isclose(b.length, s * a.length, rel_tol=1e-9)


def test_length_tends_to_dubins_as_transitions_shrink():
    rng = np.random.default_rng(11)
    pairs = [
        ((*rng.uniform(-10, 10, 2), rng.uniform(-3, 3)), (*rng.uniform(-10, 10, 2), rng.uniform(-3, 3)))
        for _ in range(20)
    ]
    excess = []
    for sigma in (1.0, 10.0, 100.0, 1000.0, 1e4):
        table = _table(Limits(1.0, sigma, sigma**1.5))
        ex = [plan_two_pose(table, s, g).length - dubins_shortest(s, g, 1.0).length for s, g in pairs]
        excess.append(max(ex))
        if sigma >= 10.0:  # two turns, each at most about one transition longer
            assert max(ex) <= 2.5 * table.L1, (sigma, max(ex), table.L1)
    assert all(b < a for a, b in zip(excess, excess[1:])), excess
    assert excess[-1] < 0.01


def test_words_restriction_and_unknown_word():
    table = _table(Limits(1.0, 1.0))
    plan = plan_two_pose(table, (0.0, 0.0, 0.0), (10.0, 5.0, 1.0), words=["RSR"])
    assert plan.word == "RSR"
    with pytest.raises(InvalidInput) as exc:
        plan_two_pose(table, (0.0, 0.0, 0.0), (10.0, 5.0, 1.0), words=["LXL"])
    assert exc.value.field == "words"


def test_goal_too_far_is_invalid_input():
    table = _table(Limits(1.0))
    with pytest.raises(InvalidInput) as exc:
        plan_two_pose(table, (0.0, 0.0, 0.0), (1e10, 0.0, 0.0))
    assert exc.value.field == "goal"


def test_curvature_continuous_along_the_path():
    table = _table(Limits(1.0, 0.7, 0.9))
    plan = plan_two_pose(table, (0.0, 0.0, 0.0), (-3.0, 4.0, -2.0))
    for g in plan.path.segments[1:]:
        left = plan.path.sample(np.array([g.s0 - 1e-9]))
        right = plan.path.sample(np.array([g.s0 + 1e-9]))
        for key in ("curvature", "heading", "x", "y"):
            assert abs(left[key][0] - right[key][0]) < 1e-7


def test_cache_shares_a_normalised_table_but_keeps_each_scale():
    from smoothpath.core.geometry.table_cache import PoseTableCache

    cache = PoseTableCache(4)
    one = cache.get(tune(Limits(1.0)))
    half = cache.get(tune(Limits(0.5)))  # same normalised shape, other scale
    assert cache.stats()["size"] == 1 and half.tuning.k_max == 0.5 and one.tuning.k_max == 1.0
    start, goal = (0.0, 0.0, 0.0), (3.0, 4.0, 1.0)
    a = plan_two_pose(one, start, goal)
    b = plan_two_pose(half, (0.0, 0.0, 0.0), (6.0, 8.0, 1.0))
    assert math.isclose(b.length, 2.0 * a.length, rel_tol=1e-9)
    chk = path_checks(b.path, (6.0, 8.0, 1.0), half.tuning)
    assert chk["within_limits"] and chk["max_abs_curvature"] <= 0.5 * (1 + 1e-12)


def test_best_candidate_is_the_shortest_by_rank_ties_to_the_earlier_word():
    from smoothpath.core.words.candidates import SMOOTH_WORDS, best_candidate
    from smoothpath.core.words.candidates import rank as _rank

    rng = np.random.default_rng(3)
    for _ in range(2000):
        n = int(rng.integers(1, 12))
        base = float(rng.uniform(0.5, 50.0)) * (1e4 if rng.uniform() < 0.1 else 1.0)
        # lengths that tie to 1e-12 with the shortest, or nearly: the rank's rounding decides
        lengths = base + rng.choice([0.0, 1e-13, 4e-13, 6e-13, 1e-12, 1.5e-12, 3e-12, 1e-3, 1.0], n)
        cands = [(float(x), SMOOTH_WORDS[int(rng.integers(6))], (("T", float(i)),)) for i, x in enumerate(lengths)]
        assert best_candidate(cands) is min(cands, key=_rank)
