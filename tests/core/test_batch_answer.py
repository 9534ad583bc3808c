"""smoothpath.core.batch_answer against the /plan path (plan_two_pose, Path, path_checks) on 20 000 queries.

Five thousand queries at each of four tunings -- near and far, goal = start, goal straight
ahead, and ``words``-restricted ones -- solved by ``core.planners.batch.solve_batch`` and answered by
``core.batch_answer.batch_answer``, compared with what POST /plan answers for each query alone
(``core.planners.two_pose.plan_two_pose``: its word, length, every segment and turn, the Dubins
reference and the checks) to 1e-12 relative.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoothpath.core.planners.batch import solve_batch
from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS, batch_answer, rise_series, transition_displacements
from smoothpath.core.checks import path_checks
from smoothpath.core.dubins import WORDS
from smoothpath.core.errors import CoreError
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.shapes.quadrature import transition_endposes
from smoothpath.core.shapes.shape import TanhTanShape
from smoothpath.core.shapes.tuning import Limits, tune

REL = 1e-12
CACHE = PoseTableCache()

TUNINGS = [
    (Limits(1.0, 1.0), "auto", None, 20.0),
    (Limits(1.0), 1.0, None, 6.0),
    (Limits(2.0, 1.0, 3.0), "auto", ["LSL", "RSR", "LRL"], 10.0),
    (Limits(0.5, None, 0.1), 3.0, ["LSR", "RSL"], 30.0),
]


def _close(a: float, b: float, scale: float = 0.0) -> bool:
    """Equal to REL relative to the larger of the values and ``scale`` (the path's length, or
    k_max: a tiny turn's transition is as exact as the solvers' angles, ~1e-16 rad)."""
    return abs(a - b) <= REL * max(abs(a), abs(b), scale, 1e-300)


def _queries(rng, n: int, scale: float, k: float) -> np.ndarray:
    xy = rng.uniform(-scale, scale, size=(n, 4))
    th = rng.uniform(-math.pi, math.pi, size=(n, 2))
    rows = np.column_stack([xy[:, 0], xy[:, 1], th[:, 0], xy[:, 2], xy[:, 3], th[:, 1]])
    near = slice(0, n // 5)                       # a fifth within two turning radii
    rows[near, 3:5] = rows[near, 0:2] + rng.uniform(-2.0 / k, 2.0 / k, size=(n // 5, 2))
    rows[-20:, 3:] = rows[-20:, :3]               # goal = start
    d = rng.uniform(0.0, 10.0, 20)                # goal straight ahead
    rows[-40:-20, 3] = rows[-40:-20, 0] + d * np.cos(rows[-40:-20, 2])
    rows[-40:-20, 4] = rows[-40:-20, 1] + d * np.sin(rows[-40:-20, 2])
    rows[-40:-20, 5] = rows[-40:-20, 2]
    return rows


@pytest.mark.parametrize("case", range(len(TUNINGS)))
def test_batch_answers_equal_the_single_plan_answers(case):
    limits, c, words, scale = TUNINGS[case]
    tuning = tune(limits, c)
    table = CACHE.get(tuning)
    rng = np.random.default_rng(1700 + case)
    n = 5000
    rows = _queries(rng, n, scale, limits.max_curvature)
    res = solve_batch(table, rows[:, :3], rows[:, 3:], words)
    ans = batch_answer(table, rows[:, :3], rows[:, 3:], res, words,
                       (limits.max_curvature_rate is not None, limits.max_curvature_accel is not None))
    assert not ans.failed
    planned = 0
    for i in range(n):
        start, goal = tuple(rows[i, :3]), tuple(rows[i, 3:])
        try:
            plan = plan_two_pose(table, start, goal, words)
        except CoreError as exc:
            assert not ans.ok[i] and type(ans.errors[i]) is type(exc), i
            assert ans.errors[i].field == exc.field
            continue
        planned += 1
        assert ans.ok[i], i
        assert plan.word == ans.word[i], i
        assert _close(plan.length, ans.length[i]), (i, plan.length, ans.length[i])
        m = ans.seg_mask[i]
        segs = plan.path.segments
        assert len(segs) == m.sum(), i
        for g, kd, s0, L, k0, k1 in zip(segs, ans.seg_kind[i][m], ans.seg_s0[i][m], ans.seg_length[i][m],
                                        ans.seg_k0[i][m], ans.seg_k1[i][m]):
            assert g.kind == SEGMENT_KINDS[kd], i
            for u, v, sc in ((g.s0, s0, plan.length), (g.length, L, plan.length),
                             (g.curvature_start, k0, tuning.k_max), (g.curvature_end, k1, tuning.k_max)):
                assert _close(u, v, sc), (i, u, v)
        tm = ans.turn_mask[i]
        assert len(plan.turns) == tm.sum(), i
        for t, a, left, kd, pk in zip(plan.turns, ans.turn_angle[i][tm], ans.turn_left[i][tm], ans.turn_kind[i][tm],
                                      ans.turn_peak[i][tm]):
            assert _close(t.angle, a, 1.0) and t.direction == ("L" if left else "R") and t.kind == TURN_KINDS[kd], i
            assert _close(t.peak_curvature, pk, tuning.k_max), i
        assert plan.dubins.word == WORDS[ans.dubins_word[i]], i
        assert _close(plan.dubins.length, ans.dubins_length[i]), i
        checks = path_checks(plan.path, goal, tuning)
        assert checks["within_limits"] == ans.checks["within_limits"][i], i
        for key in ("max_abs_curvature", "max_abs_curvature_rate", "max_abs_curvature_accel"):
            # a maximum of a tiny turn goes as 1/its angle: the solvers' round-off in that angle,
            # relative, is larger than in the segments
            assert ans.checks[key][i] == pytest.approx(checks[key], rel=1e-9), (i, key)
        # the goal to 1e-9 of the scale, as /plan's own re-integration finds it (to round-off)
        scale_i = max(1.0 / tuning.k_max, plan.length)
        for key in ("end_position_error", "end_heading_error"):
            assert ans.checks[key][i] <= 1e-9 * scale_i, (i, key)
            assert abs(ans.checks[key][i] - checks[key]) <= 1e-11 * scale_i, (i, key)
    assert planned > 0.7 * n


def test_the_rise_series_is_the_quadrature_of_h():
    rng = np.random.default_rng(5)
    for c in (0.2, 1.0, 3.0, 10.0):
        shape = TanhTanShape(c)
        a = rng.uniform(-3.0, 3.0, 500)
        L = np.minimum(rng.uniform(0.01, 8.0, 500), 8 * math.pi / np.abs(a))
        zero = np.zeros(500)
        for k0, k1 in ((zero, a), (a, zero)):
            x, y = transition_displacements(shape, k0, k1, L)
            xr, yr, _ = transition_endposes(shape, k0, k1, L, 6, 16, 32)     # a finer rule
            assert np.max(np.hypot(x - xr, y - yr) / L) < 3e-14
        beta = rng.uniform(0.0, 3.0, 100)
        g = rise_series(shape, beta)
        xr, yr, _ = transition_endposes(shape, np.zeros(100), beta, np.ones(100), 6, 16, 32)
        assert np.max(np.abs(g - (xr + 1j * yr))) < 1e-15


def test_a_wrong_segment_table_fails_the_checks():
    table = CACHE.get(tune(Limits(1.0, 1.0), "auto"))
    rows = _queries(np.random.default_rng(9), 200, 20.0, 1.0)
    res = solve_batch(table, rows[:, :3], rows[:, 3:])
    res.l[res.vector] *= 1.0 + 1e-6                # every straight a little too long
    ans = batch_answer(table, rows[:, :3], rows[:, 3:], res)
    moved = res.vector & (res.l > 1.0)
    assert np.all(ans.checks["end_position_error"][moved] > 1e-7)
    assert set(np.nonzero(moved & (ans.checks["end_position_error"] > 1e-6 * np.maximum(
        1.0, np.hypot(rows[:, 3] - rows[:, 0], rows[:, 4] - rows[:, 1]))))[0].tolist()) <= set(ans.failed)
