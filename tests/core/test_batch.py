"""The vectorised batch solver equals the single-query solver, query by query."""

import math

import numpy as np
import pytest

import smoothpath.core.planners.batch as batch
import smoothpath.core.words.csc_newton as csc_newton
from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.two_pose import best_elements
from smoothpath.core.shapes.tuning import Limits, tune

LEN_TOL = 1e-9  # m
ANGLE_TOL = 1e-9  # rad


def _queries(n, seed, spread=20.0):
    rng = np.random.default_rng(seed)
    s = np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-math.pi, math.pi, n)]
    g = np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-math.pi, math.pi, n)]
    return s, g


def _same(a, b):
    assert a[1] == b[1], (a, b)
    assert abs(a[0] - b[0]) <= LEN_TOL
    assert len(a[2]) == len(b[2])
    for ea, eb in zip(a[2], b[2]):
        assert ea[0] == eb[0]
        np.testing.assert_allclose(ea[1:], eb[1:], atol=ANGLE_TOL)


@pytest.mark.parametrize("limits", [Limits(1.0, 1.0), Limits(0.5), Limits(2.0, 1.0, 3.0)], ids=str)
def test_batch_equals_scalar(limits):
    table = PoseTable(tune(limits))
    s, g = _queries(300, seed=1, spread=40.0 / limits.max_curvature)
    res = batch.solve_batch(table, s, g)
    assert res.vector.mean() > 0.7  # most queries take the vectorised path
    for i in range(len(s)):
        _same(res.elements(i), best_elements(table, tuple(s[i]), tuple(g[i])))


def test_words_restriction_is_honoured():
    table = PoseTable(tune(Limits(1.0, 1.0)))
    s, g = _queries(100, seed=2)
    out = batch.solve_many(table, s, g, words=["LSR", "RSL"])
    for i, r in enumerate(out):
        _same(r, best_elements(table, tuple(s[i]), tuple(g[i]), ["LSR", "RSL"]))
        assert r[1] in ("LSR", "RSL")


def test_non_converging_pairs_fall_back_to_the_scalar_solver(monkeypatch):
    table = PoseTable(tune(Limits(1.0, 1.0)))
    s, g = _queries(50, seed=3)
    monkeypatch.setattr(csc_newton, "NEWTON_STEPS", 1)  # too few steps to converge
    res = batch.solve_batch(table, s, g)
    assert not res.vector.all()
    for i in range(len(s)):
        _same(res.elements(i), best_elements(table, tuple(s[i]), tuple(g[i])))


def test_a_far_pair_left_to_the_grid_keeps_the_lengths_scale(monkeypatch):
    """A far (query, word) pair whose Newton and restarts fail is solved on the grid: the batch's
    lengths still divide by the curvature scale (k = 2 here), for the far queries and the near one.
    These two queries (one far LSR pair goes to the grid, with one root) once divided by that
    root's index, 0: every item of such a /plan/batch group was an internal error."""
    table = PoseTable(tune(Limits(2.0, 0.3, 5.0)))
    s = np.array(
        [
            [-1.578012703046923, -17.25611851722477, 1.9481785343358622],
            [-2.5393825231982206, -6.876815555043375, -0.26072366282259773],
        ]
    )
    g = np.array(
        [
            [-5.4825663910697475, 3.0431531460401757, -0.20945838872289402],
            [-3.1544455977320354, -12.230410755425364, 0.5575868999301199],
        ]
    )
    grids = []
    original = batch._csc_pair_roots
    monkeypatch.setattr(batch, "_csc_pair_roots", lambda *a: grids.append(a) or original(*a))
    res = batch.solve_batch(table, s, g)
    assert grids, "the far pair went to the grid"
    for i in range(len(s)):
        _same(res.elements(i), best_elements(table, tuple(s[i]), tuple(g[i])))
    assert res.vector[0] and res.length[0] == pytest.approx(res.elements(0)[0], abs=LEN_TOL)


def test_every_far_pair_on_the_grid_gives_the_scalar_solvers_answers(monkeypatch):
    table = PoseTable(tune(Limits(2.0, 1.0)))
    s, g = _queries(40, seed=9, spread=20.0)
    monkeypatch.setattr(csc_newton, "NEWTON_STEPS", 1)  # the vectorised Newton does not converge
    monkeypatch.setattr(batch, "csc_far_word", lambda *a: None)  # nor does the scalar one: the grid
    grids = []
    original = batch._csc_pair_roots
    monkeypatch.setattr(batch, "_csc_pair_roots", lambda *a: grids.append(a) or original(*a))
    res = batch.solve_batch(table, s, g)
    assert grids and grids[0][4].size > 10  # (table, p, th, words, rows, cols)
    for i in range(len(s)):
        _same(res.elements(i), best_elements(table, tuple(s[i]), tuple(g[i])))
    far = res.vector
    assert far.any() and np.allclose(
        res.length[far], [res.elements(i)[0] for i in np.flatnonzero(far)], atol=LEN_TOL, rtol=0
    )


def test_bad_query_is_an_error_in_its_slot_only():
    table = PoseTable(tune(Limits(1.0)))
    s, g = _queries(5, seed=4)
    g[2, 0] = 1e12  # too far to represent
    out = batch.solve_many(table, s, g)
    assert isinstance(out[2], InvalidInput) and out[2].field == "goal"
    for i in (0, 1, 3, 4):
        _same(out[i], best_elements(table, tuple(s[i]), tuple(g[i])))


def test_far_roots_across_a_wrap_are_found_by_the_vectorised_restarts(monkeypatch):
    """From the Dubins arc, about 0.6 % of far (query, word) pairs have their root across a
    wrap of t or q: the vectorised solver starts them again on the other side (as
    core.words.fast_csc does), so almost none is left to the scalar solver, and the answers are
    the scalar ones.  (From VECTOR_RESTARTS failed pairs on; below that, each goes to the
    scalar solver.)  From the large-turn model's first turn, the seeds the solver takes,
    no pair of these 1453 far queries fails at all."""
    import smoothpath.core.words.csc_newton as csc_newton

    table = PoseTable(tune(Limits(1.0, 1.0)))
    s, g = _queries(1500, seed=8, spread=40.0)
    far = np.abs(batch._normalise(s, g, 1.0)[0]) > batch.FAR_FACTOR * table.reach
    s, g = s[far], g[far]  # far queries alone (a batch's near ones share the run)
    far = far[far]
    assert far.sum() > 1000
    real = batch.csc_far_word
    calls = []
    monkeypatch.setattr(batch, "csc_far_word", lambda *a: calls.append(a) or real(*a))
    batch.solve_batch(table, s, g)
    assert not calls
    large_roots = csc_newton._large_roots
    monkeypatch.setattr(
        csc_newton,
        "_large_roots",  # Dubins seeds for every pair
        lambda table, p, th: (large_roots(table, p, th)[0], np.full(4 * p.size, np.nan)),
    )
    for restarts_from, most in ((1, 0.001), (csc_newton.VECTOR_RESTARTS, 0.01)):
        monkeypatch.setattr(csc_newton, "VECTOR_RESTARTS", restarts_from)
        calls.clear()
        res = batch.solve_batch(table, s, g)
        assert len(calls) <= most * 4 * far.sum()
        if restarts_from > 1:
            assert 0 < len(calls) < restarts_from
        for i in np.nonzero(far)[0]:
            _same(res.elements(i), best_elements(table, tuple(s[i]), tuple(g[i])))


def test_ties_go_to_the_word_the_scalar_solver_picks_in_any_word_order():
    """Straight ahead, LSL and RSR have the same length (both turns zero): the batch picks the
    word best_candidate picks (its place in SMOOTH_WORDS), whatever order the words come in."""
    table = PoseTable(tune(Limits(1.0, 1.0)))
    s = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5]])
    g = np.array([[30.0, 0.0, 0.0], [1.0 + 25.0 * math.cos(0.5), 2.0 + 25.0 * math.sin(0.5), 0.5]])
    for words in (["RSR", "LSL"], ["LSL", "RSR"], ["RSL", "RSR", "LSR", "LSL"]):
        out = batch.solve_many(table, s, g, words=words)
        for i, r in enumerate(out):
            ref = best_elements(table, tuple(s[i]), tuple(g[i]), words)
            assert r[1] == ref[1], (words, i, r[1], ref[1])
            _same(r, ref)
        assert out[0][1] == "LSL"  # of four words of length 30 m, the first in SMOOTH_WORDS


def test_the_far_choice_is_best_candidates_on_near_ties():
    """batch._choose against core.planners.two_pose.best_candidate on rows of lengths within 1e-12 of
    one another, some at decimal rounding boundaries (where np.round(., 12) and Python's
    round differ), some invalid, in shuffled word orders."""
    from smoothpath.core.planners.two_pose import CSC_WORDS, best_candidate

    rng = np.random.default_rng(8)
    n = 4000
    base = np.round(rng.uniform(3.0, 40.0, n), 12) + 0.5e-12  # at a rounding boundary
    lens = base[:, None] + rng.choice([-3e-13, -1e-15, 0.0, 1e-15, 4e-13, 3e-12], size=(n, 4))
    ok = rng.uniform(size=(n, 4)) > 0.15
    differ = 0
    for order in (list(range(4)), [3, 1, 0, 2], [1, 0]):
        sel = batch._choose(lens, ok, order)
        for r in range(n):
            cands = [(float(lens[r, c]), CSC_WORDS[c], c) for c in order if ok[r, c]]
            if cands:
                assert sel[r] == best_candidate(cands)[2], (r, order, lens[r], ok[r])
        rounded = np.where(ok[:, order], np.round(lens[:, order], 12), np.inf)
        differ += int(np.sum(np.array(order)[np.argmin(rounded, axis=1)] != sel))
    assert differ > 0  # the rows do reach where the former rule (np.round, argmin) differs


@pytest.mark.parametrize("words", [None, ["LSL"], ["RSR", "LSL"], ["RSL"]], ids=str)
def test_straight_ahead_goals_are_the_scalar_solvers_straight_lines(words):
    """Goals straight ahead of rotated starts (round-off lateral offsets), near and far, among
    random ones: the batch gives what best_elements gives, the line of the goal's distance."""
    table = PoseTable(tune(Limits(1.0, 1.0)))
    s, g = _queries(40, seed=9)
    h = np.linspace(-3.0, 3.0, 12)
    dist = np.linspace(0.2, 60.0, 12)
    s2 = np.c_[np.full(12, 3.0), np.full(12, -1.0), h]
    g2 = np.c_[3.0 + dist * np.cos(h), -1.0 + dist * np.sin(h), h]
    S, G = np.r_[s, s2], np.r_[g, g2]
    out = batch.solve_many(table, S, G, words=words)
    for i, r in enumerate(out):
        try:
            ref = best_elements(table, tuple(S[i]), tuple(G[i]), words)
        except InvalidInput as exc:  # RSL alone does not connect every pair
            assert isinstance(r, InvalidInput) and str(r) == str(exc), (i, r)
            continue
        _same(r, ref)
    for j in range(12):
        r = out[40 + j]
        assert abs(r[0] - dist[j]) <= 1e-12 * dist[j] and [e[0] for e in r[2]] == ["T", "S", "T"]
        assert r[2][0][1] == 0.0 and r[2][2][1] == 0.0, r
