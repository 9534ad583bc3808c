"""smoothpath.core.batch_answer against the /plan path (plan_two_pose, Path, path_checks) on 20 000 queries.

Five thousand queries at each of four tunings -- near and far, goal = start, goal straight
ahead, and ``words``-restricted ones -- are solved by ``core.planners.batch.solve_batch`` and
answered by ``core.batch_answer.batch_answer``.  Every one of the 20 000 answers is compared
with the Plan POST /plan builds for that solution (``core.planners.two_pose.assemble``: its
Path, turns and Dubins reference): word, length, every segment and turn, the Dubins
reference, to 1e-12 relative.  A stratified sample of 300 queries per tuning (all goal =
start and straight-ahead ones, 60 near, 200 others) is also compared with what POST /plan
answers for each query alone (``core.planners.two_pose.plan_two_pose``, solved again from the
poses), including /plan's checks (``core.checks.path_checks``: its own re-integration); that
the batch solver finds the single solver's solutions is tested on many more queries in
tests/core/test_batch.py.  The comparisons are made on arrays, all queries of a tuning at once.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS, batch_answer, rise_series, transition_displacements
from smoothpath.core.checks import END_ERROR_RTOL, path_checks
from smoothpath.core.dubins import WORDS
from smoothpath.core.errors import CoreError
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.planners.batch import solve_batch
from smoothpath.core.planners.two_pose import assemble, plan_two_pose
from smoothpath.core.shapes.quadrature import transition_endposes
from smoothpath.core.shapes.shape import TanhTanShape
from smoothpath.core.shapes.tuning import Limits, tune

REL = 1e-12
CACHE = PoseTableCache()
N_QUERIES = 5000
#: Queries per tuning solved again alone by plan_two_pose: 60 near, 200 others and the 40 degenerate ones.
N_NEAR_ALONE, N_FAR_ALONE = 60, 200

TUNINGS = [
    (Limits(1.0, 1.0), "auto", None, 20.0),
    (Limits(1.0), 1.0, None, 6.0),
    (Limits(2.0, 1.0, 3.0), "auto", ["LSL", "RSR", "LRL"], 10.0),
    (Limits(0.5, None, 0.1), 3.0, ["LSR", "RSL"], 30.0),
]


def _queries(rng, n: int, scale: float, k: float) -> np.ndarray:
    xy = rng.uniform(-scale, scale, size=(n, 4))
    th = rng.uniform(-math.pi, math.pi, size=(n, 2))
    rows = np.column_stack([xy[:, 0], xy[:, 1], th[:, 0], xy[:, 2], xy[:, 3], th[:, 1]])
    near = slice(0, n // 5)  # a fifth within two turning radii
    rows[near, 3:5] = rows[near, 0:2] + rng.uniform(-2.0 / k, 2.0 / k, size=(n // 5, 2))
    rows[-20:, 3:] = rows[-20:, :3]  # goal = start
    d = rng.uniform(0.0, 10.0, 20)  # goal straight ahead
    rows[-40:-20, 3] = rows[-40:-20, 0] + d * np.cos(rows[-40:-20, 2])
    rows[-40:-20, 4] = rows[-40:-20, 1] + d * np.sin(rows[-40:-20, 2])
    rows[-40:-20, 5] = rows[-40:-20, 2]
    return rows


def _close(a, b, scale=0.0) -> np.ndarray:
    """Equal to REL relative to the larger of the values and ``scale`` (the path's length, or
    k_max: a tiny turn's transition is as exact as the solvers' angles, ~1e-16 rad)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.abs(a - b) <= REL * np.maximum(np.maximum(np.abs(a), np.abs(b)), np.maximum(scale, 1e-300))


def _flat(plans: dict, rows: list) -> dict:
    """The fields of the Plans of ``rows`` (in order) as flat arrays, segments and turns in path order."""
    segs = [g for i in rows for g in plans[i].path.segments]
    turns = [t for i in rows for t in plans[i].turns]
    return {
        "word": [plans[i].word for i in rows],
        "length": np.array([plans[i].length for i in rows]),
        "n_segments": np.array([len(plans[i].path.segments) for i in rows]),
        "n_turns": np.array([len(plans[i].turns) for i in rows]),
        "seg_kind": [g.kind for g in segs],
        "seg_s0": np.array([g.s0 for g in segs]),
        "seg_length": np.array([g.length for g in segs]),
        "seg_k0": np.array([g.curvature_start for g in segs]),
        "seg_k1": np.array([g.curvature_end for g in segs]),
        "turn_angle": np.array([t.angle for t in turns]),
        "turn_direction": [t.direction for t in turns],
        "turn_kind": [t.kind for t in turns],
        "turn_peak": np.array([t.peak_curvature for t in turns]),
        "dubins_word": [plans[i].dubins.word for i in rows],
        "dubins_length": np.array([plans[i].dubins.length for i in rows]),
    }


def _assert_same(ans, plans: dict, k_max: float) -> None:
    """Every answer of ``ans`` whose query has a Plan in ``plans`` equals it (see the module docstring)."""
    rows = sorted(plans)
    r = np.array(rows, dtype=np.int64)
    ref = _flat(plans, rows)
    assert ans.ok[r].all(), r[~ans.ok[r]][:10]
    assert [ans.word[i] for i in rows] == ref["word"]
    bad = np.nonzero(~_close(ans.length[r], ref["length"]))[0]
    assert not bad.size, [(rows[j], ans.length[rows[j]], ref["length"][j]) for j in bad[:5]]
    m, tm = ans.seg_mask[r], ans.turn_mask[r]
    assert np.array_equal(m.sum(axis=1), ref["n_segments"])
    assert np.array_equal(tm.sum(axis=1), ref["n_turns"])
    # segment j of the flat list belongs to query seg_of[j] (the masked cells are in path order)
    seg_of = np.repeat(r, ref["n_segments"])
    length = ans.length[seg_of]
    assert [SEGMENT_KINDS[k] for k in ans.seg_kind[r][m].tolist()] == ref["seg_kind"]
    for key, scale in (("seg_s0", length), ("seg_length", length), ("seg_k0", k_max), ("seg_k1", k_max)):
        got = getattr(ans, key)[r][m]
        bad = np.nonzero(~_close(got, ref[key], scale))[0]
        assert not bad.size, [(key, int(seg_of[j]), got[j], ref[key][j]) for j in bad[:5]]
    assert ["L" if v else "R" for v in ans.turn_left[r][tm].tolist()] == ref["turn_direction"]
    assert [TURN_KINDS[k] for k in ans.turn_kind[r][tm].tolist()] == ref["turn_kind"]
    turn_of = np.repeat(r, ref["n_turns"])
    for key, scale in (("turn_angle", 1.0), ("turn_peak", k_max)):
        got = getattr(ans, key)[r][tm]
        bad = np.nonzero(~_close(got, ref[key], scale))[0]
        assert not bad.size, [(key, int(turn_of[j]), got[j], ref[key][j]) for j in bad[:5]]
    assert [WORDS[j] for j in ans.dubins_word[r].tolist()] == ref["dubins_word"]
    assert _close(ans.dubins_length[r], ref["dubins_length"]).all()


@cache
def _solved(case: int):
    """The batch of tuning ``case``, solved and answered once for both tests (read only)."""
    limits, c, words, scale = TUNINGS[case]
    tuning = tune(limits, c)
    table = CACHE.get(tuning)
    rows = _queries(np.random.default_rng(1700 + case), N_QUERIES, scale, limits.max_curvature)
    res = solve_batch(table, rows[:, :3], rows[:, 3:], words)
    ans = batch_answer(
        table,
        rows[:, :3],
        rows[:, 3:],
        res,
        words,
        (limits.max_curvature_rate is not None, limits.max_curvature_accel is not None),
    )
    return tuning, table, words, rows, res, ans


@pytest.mark.parametrize("case", range(len(TUNINGS)))
def test_every_batch_answer_is_the_plan_of_its_solution(case):
    tuning, table, words, rows, res, ans = _solved(case)
    assert not ans.failed
    plans = {}
    for i in range(N_QUERIES):
        got = res.elements(i)
        if isinstance(got, CoreError):
            assert not ans.ok[i] and ans.errors[i] is got, i
            continue
        _, word, elems = got
        plans[i] = assemble(table, tuple(rows[i, :3]), tuple(rows[i, 3:]), word, elems, words)
    assert len(plans) > 0.7 * N_QUERIES
    _assert_same(ans, plans, tuning.k_max)
    # every answer meets the goal to 1e-9 of the scale, as its checks found it
    scale = np.maximum(1.0 / tuning.k_max, ans.length)
    for key in ("end_position_error", "end_heading_error"):
        assert np.all(ans.checks[key][ans.ok] <= 1e-9 * scale[ans.ok]), key


@pytest.mark.parametrize("case", range(len(TUNINGS)))
def test_batch_answers_equal_the_single_plan_answers(case):
    tuning, table, words, rows, res, ans = _solved(case)
    rng = np.random.default_rng(900 + case)
    near = rng.choice(N_QUERIES // 5, N_NEAR_ALONE, replace=False)
    far = N_QUERIES // 5 + rng.choice(N_QUERIES - 40 - N_QUERIES // 5, N_FAR_ALONE, replace=False)
    alone = np.concatenate([near, far, np.arange(N_QUERIES - 40, N_QUERIES)])
    plans = {}
    for i in alone.tolist():
        start, goal = tuple(rows[i, :3]), tuple(rows[i, 3:])
        try:
            plans[i] = plan_two_pose(table, start, goal, words)
        except CoreError as exc:
            assert not ans.ok[i] and type(ans.errors[i]) is type(exc), i
            assert ans.errors[i].field == exc.field
    assert len(plans) > 0.7 * alone.size
    _assert_same(ans, plans, tuning.k_max)
    for i, plan in plans.items():
        checks = path_checks(plan.path, tuple(rows[i, 3:]), tuning)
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


def test_the_rise_series_is_the_quadrature_of_h():
    rng = np.random.default_rng(5)
    for c in (0.2, 1.0, 3.0, 10.0):
        shape = TanhTanShape(c)
        a = rng.uniform(-3.0, 3.0, 500)
        L = np.minimum(rng.uniform(0.01, 8.0, 500), 8 * math.pi / np.abs(a))
        zero = np.zeros(500)
        for k0, k1 in ((zero, a), (a, zero)):
            x, y = transition_displacements(shape, k0, k1, L)
            xr, yr, _ = transition_endposes(shape, k0, k1, L, 6, 16, 32)  # a finer rule
            assert np.max(np.hypot(x - xr, y - yr) / L) < 3e-14
        beta = rng.uniform(0.0, 3.0, 100)
        g = rise_series(shape, beta)
        xr, yr, _ = transition_endposes(shape, np.zeros(100), beta, np.ones(100), 6, 16, 32)
        assert np.max(np.abs(g - (xr + 1j * yr))) < 1e-15


def test_a_wrong_segment_table_fails_the_checks():
    table = CACHE.get(tune(Limits(1.0, 1.0), "auto"))
    rows = _queries(np.random.default_rng(9), 200, 20.0, 1.0)
    res = solve_batch(table, rows[:, :3], rows[:, 3:])
    res.l[res.vector] *= 1.0 + 1e-6  # every straight a little too long
    ans = batch_answer(table, rows[:, :3], rows[:, 3:], res)
    moved = res.vector & (res.l > 1.0)
    assert np.all(ans.checks["end_position_error"][moved] > 1e-7)
    # refused: exactly the answers past END_ERROR_RTOL of max(turning radius, length) (core.checks.end_missed)
    missed = ~(ans.checks["end_position_error"] <= END_ERROR_RTOL * np.maximum(1.0, ans.length)) | ~(
        ans.checks["end_heading_error"] <= END_ERROR_RTOL
    )
    assert set(np.nonzero(ans.ok & missed)[0].tolist()) == set(ans.failed)
    assert set(np.nonzero(moved)[0].tolist()) <= set(ans.failed)
