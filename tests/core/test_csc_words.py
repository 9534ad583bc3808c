"""CSC words by turn pattern: both turns large in closed form (core.words.csc_words), small turns on
their own grids (core.planners.near), against the grid over all of [0, 2pi] and the Newton runs."""

import math

import numpy as np
import pytest

import smoothpath.core.planners.batch as batch
import smoothpath.core.planners.near as near
import smoothpath.core.words.csc_newton as csc_newton
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn_model import large_turn_constant
from smoothpath.core.planners.two_pose import CSC_WORDS
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.csc_words import large_csc_roots
from smoothpath.core.words.fast_csc import FAR_FACTOR

TWO_PI = 2.0 * math.pi
ROOT_TOL = 1e-12  # normalised length: the pose table's residual at a closed-form root
LEN_TOL = 1e-9  # normalised length
ANGLE_TOL = 1e-9  # rad
S1 = np.array([1.0, -1.0, 1.0, -1.0])  # CSC_WORDS
S2 = np.array([1.0, -1.0, -1.0, 1.0])
#: Tunings whose small turns take at most about half of [0, 2 pi] (the pattern solver's domain):
#: L1 = 1.41, 1.00, 0.70, 2.81.
PATTERN_LIMITS = [Limits(1.0, 1.0), Limits(1.0), Limits(1.0, 2.0), Limits(1.0, 0.5)]


def _end(table, s1, t, l, s2, q):
    """End (p, heading) of a CSC path from the origin at heading 0, from the table's chords."""
    ch, _, _ = table.chord(np.array([t, q]))
    p = ch[0] * np.exp(0.5j * s1 * t) + np.exp(1j * s1 * t) * (l + ch[1] * np.exp(0.5j * s2 * q))
    return complex(p), (s1 * t + s2 * q) % TWO_PI


@pytest.mark.parametrize("limits", PATTERN_LIMITS, ids=str)
def test_paths_built_with_two_large_turns_are_recovered(limits):
    table = PoseTable(tune(limits))
    rng = np.random.default_rng(8)
    for _ in range(100):
        k = int(rng.integers(4))
        t, q = rng.uniform(table.L1 + 0.01, TWO_PI - 0.01, 2)
        l = float(rng.uniform(0.01, 8.0))
        p, th = _end(table, S1[k], t, l, S2[k], q)
        qi, wi, tl, ql = large_csc_roots(table, np.array([p]), np.array([th]), S1, S2)
        mine = [(a, b) for w, a, b in zip(wi, tl, ql) if w == k]
        assert any(abs(a - t) < ANGLE_TOL and abs(b - q) < ANGLE_TOL for a, b in mine), (k, t, q, mine)


@pytest.mark.parametrize("limits", PATTERN_LIMITS, ids=str)
def test_closed_form_roots_solve_the_pose_tables_condition(limits):
    table = PoseTable(tune(limits))
    rng = np.random.default_rng(9)
    n = 400
    P = 3.0 * FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0, 1, n)) * np.exp(1j * rng.uniform(-3.2, 3.2, n))
    TH = rng.uniform(0.0, TWO_PI, n)
    qi, wi, t, q = large_csc_roots(table, P, TH, S1, S2)
    assert qi.size > n  # most words of most queries have one
    assert np.all((t >= table.L1) & (t < TWO_PI) & (q >= table.L1) & (q < TWO_PI))
    w = near._w_tq(table, P[qi], S1[wi], S2[wi], t, q)
    scale = np.maximum(1.0, np.abs(P[qi]))
    assert np.max(np.abs(w.imag) / scale) <= ROOT_TOL
    assert np.min(w.real / scale) >= -1e-9
    np.testing.assert_allclose(np.mod(S1[wi] * t + S2[wi] * q - TH[qi] + 1.0, TWO_PI) - 1.0, 0.0, atol=1e-12)


def _same_roots(a, b):
    """Two candidate lists hold the same roots (word, turns, length), in any order."""
    assert len(a) == len(b), (a, b)

    def key(c):
        return (c[1], c[2][0][1], c[2][2][1])

    for ca, cb in zip(sorted(a, key=key), sorted(b, key=key)):
        assert ca[1] == cb[1] and abs(ca[0] - cb[0]) <= LEN_TOL, (ca, cb)
        for ea, eb in zip(ca[2], cb[2]):
            assert ea[0] == eb[0] and abs(ea[1] - eb[1]) <= ANGLE_TOL, (ca, cb)


@pytest.mark.parametrize("limits", PATTERN_LIMITS, ids=str)
def test_patterns_find_the_roots_of_the_whole_grid(limits, monkeypatch):
    table = PoseTable(tune(limits))
    assert near._pattern_cells(table) is not None
    rng = np.random.default_rng(10)
    n = 600
    P = FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0, 1, n)) * np.exp(1j * rng.uniform(-3.2, 3.2, n))
    TH = rng.uniform(0.0, TWO_PI, n)
    mine = near.csc_candidates(table, P, TH, CSC_WORDS)
    monkeypatch.setattr(near, "_pattern_cells", lambda table: None)  # the whole grid
    whole = near.csc_candidates(table, P, TH, CSC_WORDS)
    assert sum(map(len, whole)) > 2 * n
    for a, b in zip(mine, whole):
        _same_roots(a, b)


def test_long_transitions_use_the_whole_grid():
    # L1 = 5.67: the small turns cover most of [0, 2 pi]
    assert near._pattern_cells(PoseTable(tune(Limits(2.0, 1.0, 3.0)))) is None


@pytest.mark.parametrize("limits", PATTERN_LIMITS[:2], ids=str)
def test_batch_closed_form_pairs_equal_their_newton_runs(limits, monkeypatch):
    table = PoseTable(tune(limits))
    rng = np.random.default_rng(11)
    n = 2000
    starts = np.column_stack([rng.uniform(-30, 30, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    goals = np.column_stack([rng.uniform(-30, 30, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    p, th = batch._normalise(starts, goals, table.tuning.k_max)
    far = np.abs(p) > FAR_FACTOR * table.reach
    large, seeds = csc_newton._large_roots(table, p[far], th[far])
    assert large is not None and large[0].size > 0.4 * 4 * far.sum()  # most pairs
    assert np.isfinite(seeds).mean() > 0.99
    fast = batch.solve_batch(table, starts, goals)
    # every pair by Newton from its Dubins arc (no closed form, no seed from it)
    monkeypatch.setattr(csc_newton, "_large_roots", lambda table, p, th: (None, np.full(4 * p.size, np.nan)))
    slow = batch.solve_batch(table, starts, goals)
    assert np.array_equal(fast.vector, slow.vector) and fast.vector[far].all()
    v = fast.vector
    assert np.array_equal(fast.word[v], slow.word[v])
    for a, b in ((fast.length, slow.length), (fast.t, slow.t), (fast.l, slow.l), (fast.q, slow.q)):
        np.testing.assert_allclose(a[v], b[v], rtol=0, atol=1e-12)


@pytest.mark.parametrize("limits", PATTERN_LIMITS[:2], ids=str)
def test_the_scalar_closed_form_is_the_vector_one(limits):
    """smoothpath.core.words.csc_words.closed_form_root (the scalar solver's roots and seeds) against
    large_csc_roots' roots and seeds, on 300 near and far queries."""
    from smoothpath.core.words.csc_words import closed_form_root

    table = PoseTable(tune(limits))
    rng = np.random.default_rng(12)
    n = 300
    P = 4.0 * FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0, 1, n)) * np.exp(1j * rng.uniform(-3.2, 3.2, n))
    TH = rng.uniform(0.0, TWO_PI, n)
    qi, wi, t, q, first = large_csc_roots(table, P, TH, S1, S2, seeds=True)
    roots = {(int(a), int(b)): (x, y) for a, b, x, y in zip(qi, wi, t, q)}
    seen = 0
    for i in range(n):
        for k in range(4):
            got = closed_form_root(table, complex(P[i]), float(TH[i]), S1[k], S2[k])
            if got is None:
                assert np.isnan(first[i, k])
                continue
            assert abs(got[0] - first[i, k]) < ANGLE_TOL
            if (i, k) in roots:
                seen += 1
                assert abs(got[0] - roots[i, k][0]) < ANGLE_TOL and abs(got[1] - roots[i, k][1]) < ANGLE_TOL
                assert got[0] >= table.L1 and got[1] >= table.L1
    assert seen > n


def test_the_closed_form_seed_of_a_goal_on_the_models_centre_is_none_not_a_division_by_zero():
    """D = 0 with c real (s1 = s2): every phi solves the large-turn model.  The goal below, reached
    by a dip pair, hit it exactly and raised ZeroDivisionError from POST /plan's solver."""
    from smoothpath.core.planners.two_pose import best_elements
    from smoothpath.core.words.csc_words import closed_form_root

    table = PoseTable(tune(Limits(1.0, 1.0)))
    goal = (-0.5131474243122143, 0.7000866770650731, 4.406626790696315)
    length, word, _ = best_elements(table, (0.0, 0.0, 0.0), goal)
    assert math.isfinite(length) and word
    b = large_turn_constant(table)
    th = goal[2]
    p = b.conjugate() + b * complex(math.cos(th), math.sin(th))  # D = p - conj(b) - b e^{i th} = 0
    assert closed_form_root(table, p, th, 1.0, 1.0) is None
