"""CSC words with both turns tiny (core.words.csc_tiny): a goal almost straight ahead, reached by two
turns of lengths below 0.3 (heading changes down to 1e-10 rad) and a straight."""

import math

import numpy as np
import pytest

from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn_model import turn_of_length as d_of_l
from smoothpath.core.planners.near import near_best, near_candidates
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.csc_tiny import tiny_csc_roots

TWO_PI = 2.0 * math.pi
LEN_TOL = 1e-9  # normalised length
TUNINGS = [
    (Limits(1.0, 1.0), 1.0),
    (Limits(1.0, 1.0), "auto"),
    (Limits(1.0, 1.0, 2.0), 1.0),
    (Limits(1.0, None, 2.0), "auto"),
    (Limits(1.0), 1.0),
]


def _built(table, word, n, seed):
    s1, s2 = (1.0 if word[0] == "L" else -1.0), (1.0 if word[2] == "L" else -1.0)
    rng = np.random.default_rng(seed)
    lt, lq, l = rng.uniform(0.0, 0.3, n), rng.uniform(0.0, 0.3, n), rng.uniform(0.0, 2.0, n)
    t, q = d_of_l(table, lt), d_of_l(table, lq)
    end = lambda d, s: table.chord(d)[0] * np.exp(0.5j * s * d)  # noqa: E731
    P = end(t, s1) + np.exp(1j * s1 * t) * (l + end(q, s2))
    return P, np.mod(s1 * t + s2 * q, TWO_PI), lt + lq + l, s1, s2


@pytest.mark.parametrize("limits, c", TUNINGS, ids=str)
@pytest.mark.parametrize("word", ["LSL", "RSR", "LSR", "RSL"])
def test_built_csc_paths_with_two_tiny_turns_are_found(limits, c, word):
    """By the candidate lists (every CSC root) and by near_best, which takes the grid only where the
    large-turn Newton finds no root: a root no longer than the built path, for each of 200."""
    table = PoseTable(tune(limits, c))
    P, TH, built, _, _ = _built(table, word, 200, seed=sum(map(ord, word)))
    listed = np.array([min((x[0] for x in cl), default=np.inf) for cl in near_candidates(table, P, TH, [word])])
    chosen = np.array([x[0] if x else np.inf for x in near_best(table, P, TH, [word])])
    assert np.sum(listed > built + LEN_TOL) == 0 and np.sum(chosen > built + LEN_TOL) == 0


def test_only_headings_that_allow_two_tiny_turns_are_tried():
    table = PoseTable(tune(Limits(1.0, 1.0, 2.0), 1.0))
    P = np.array([2.0 + 0.01j, 2.0 + 0.01j, 2.0 + 0.01j, -2.0 + 0.0j])
    TH = np.array([0.5, 0.01, TWO_PI - 0.01, 0.0])
    k, t, q, l = tiny_csc_roots(table, P, TH, np.ones(4), -np.ones(4))
    assert set(k.tolist()) <= {1, 2}  # heading 0.5: too much; a goal behind: no
    assert np.all((t <= 0.1) & (q <= 0.1) & (l >= -1e-12))


def test_a_root_reaches_the_goals_heading_too():
    """Position and heading are solved together here (the grid takes the heading by construction):
    a run stopped at l = 0 with the heading off (a straight line to (1, 0) for a goal heading of
    -0.03 rad) passed the position check of core.planners.near and broke a route through close via points."""
    from smoothpath.core.checks import path_checks
    from smoothpath.core.planners.two_pose import plan_two_pose

    table = PoseTable(tune(Limits(1.0, 1.0)))
    P, TH = np.array([1.0 + 0.0j]), np.array([TWO_PI - 0.03])
    for s1, s2 in ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)):
        k, t, q, _ = tiny_csc_roots(table, P, TH, np.array([s1]), np.array([s2]))
        assert np.all(np.abs(np.mod(s1 * t + s2 * q - TH[k] + math.pi, TWO_PI) - math.pi) <= 1e-12)
    plan = plan_two_pose(table, (0.0, 0.0, 0.0), (1.0, 0.0, -0.03))
    chk = path_checks(plan.path, (1.0, 0.0, -0.03), table.tuning)
    assert chk["end_position_error"] <= 1e-9 and chk["end_heading_error"] <= 1e-9, (plan.word, chk)
