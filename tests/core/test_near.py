"""The near-pose solver (core.planners.near): many queries at once equal one at a time, no root missed."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import smoothpath.core.planners.batch as batch
import smoothpath.core.planners.near as near
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.two_pose import CSC_WORDS, SMOOTH_WORDS, best_elements
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words import ccc_newton
from smoothpath.core.words.dip_words import dip_pair, dip_pair_many
from smoothpath.core.words.fast_csc import FAR_FACTOR
from smoothpath.core.words.reversal_words import reversal_ccc, reversal_ccc_many

LEN_TOL = 1e-9  # normalised length / m
ANGLE_TOL = 1e-9  # rad
TWO_PI = 2.0 * math.pi
LIMITS = [Limits(1.0, 1.0), Limits(0.5), Limits(2.0, 1.0, 3.0), Limits(1.0, 0.3, 0.2)]


def _near_queries(table, n, seed):
    """Normalised goals (complex) within the near radius and headings in [0, 2pi)."""
    rng = np.random.default_rng(seed)
    r = FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
    P = r * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    return P, rng.uniform(0.0, TWO_PI, n)


def _same_lists(a, b):
    assert len(a) == len(b), (a, b)
    for ca, cb in zip(sorted(a, key=lambda c: (c[1], c[0])), sorted(b, key=lambda c: (c[1], c[0]))):
        assert ca[1] == cb[1]
        assert abs(ca[0] - cb[0]) <= LEN_TOL
        for ea, eb in zip(ca[2], cb[2]):
            assert ea[0] == eb[0]
            np.testing.assert_allclose(ea[1:], eb[1:], atol=ANGLE_TOL)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_many_queries_give_what_each_query_gives_alone(limits):
    table = PoseTable(tune(limits))
    P, TH = _near_queries(table, 40, seed=1)
    together = near.near_candidates(table, P, TH, SMOOTH_WORDS)
    for i in range(P.size):
        alone = near.near_candidates(table, P[i : i + 1], TH[i : i + 1], SMOOTH_WORDS)[0]
        _same_lists(together[i], alone)
        assert together[i], "every near query has a candidate"


def _dense_roots(table, p, th, word, n=20000):
    """Valid roots of condition (15) for one CSC word by a dense scan and brentq (reference)."""
    s1, s2 = (1.0 if word[0] == "L" else -1.0), (1.0 if word[2] == "L" else -1.0)

    def w(t):
        q = (s2 * th - s1 * s2 * t) % TWO_PI
        ch1, _, _ = table.chord(np.array([t]))
        ch2, _, _ = table.chord(np.array([q]))
        z = p * np.exp(-1j * s1 * t) - ch1[0] * np.exp(-0.5j * s1 * t) - ch2[0] * np.exp(0.5j * s2 * q)
        return complex(z), q

    ts = np.linspace(0.0, TWO_PI, n + 1)
    qs = np.mod(s2 * th - s1 * s2 * ts, TWO_PI)
    ch1, _, _ = table.chord(ts)
    ch2, _, _ = table.chord(qs)
    g = (p * np.exp(-1j * s1 * ts) - ch1 * np.exp(-0.5j * s1 * ts) - ch2 * np.exp(0.5j * s2 * qs)).imag
    roots = []
    for i in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
        if abs(qs[i + 1] - qs[i]) > math.pi:  # the jump where q wraps, not a root
            continue
        t = brentq(lambda x: w(x)[0].imag, ts[i], ts[i + 1], xtol=1e-15)
        z, q = w(t)
        if z.real >= 0.0:
            roots.append((t, q, z.real))
    return roots


@pytest.mark.parametrize("limits", LIMITS[:2], ids=str)
def test_csc_grid_finds_every_root_a_dense_scan_finds(limits):
    table = PoseTable(tune(limits))
    P, TH = _near_queries(table, 12, seed=2)
    found = near.csc_candidates(table, P, TH, CSC_WORDS)
    checked = 0
    for i in range(P.size):
        for word in CSC_WORDS:
            mine = [c for c in found[i] if c[1] == word]
            for t, q, l in _dense_roots(table, complex(P[i]), float(TH[i]), word):
                if l < 1e-6:  # a straight of length ~0 is at the edge of validity: skip
                    continue
                checked += 1
                assert any(abs(abs(c[2][0][1]) - t) < 1e-7 and abs(c[2][1][1] - l) < 1e-7 for c in mine), (
                    word,
                    t,
                    q,
                    l,
                    mine,
                )
    assert checked > 20


@pytest.mark.parametrize("word", ["LRL", "RLR"])
def test_reversal_words_many_equal_one_at_a_time(word):
    table = PoseTable(tune(Limits(1.0, 1.0, 0.5)))
    P, TH = _near_queries(table, 15, seed=3)
    together = reversal_ccc_many(table, P, TH, word)
    for i in range(P.size):
        _same_lists(together[i], reversal_ccc(table, complex(P[i]), float(TH[i]), word))


@pytest.mark.parametrize("word", ["LSL", "RSR"])
def test_dip_pairs_many_equal_one_at_a_time(word):
    table = PoseTable(tune(Limits(1.0, 1.0)))
    P, TH = _near_queries(table, 150, seed=4)
    together = dip_pair_many(table, P, TH, word)
    assert sum(len(c) for c in together) > 0
    for i in range(P.size):
        _same_lists(together[i], dip_pair(table, complex(P[i]), float(TH[i]), word))


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_batch_of_near_queries_equals_the_scalar_solver(limits):
    table = PoseTable(tune(limits))
    rng = np.random.default_rng(5)
    spread = 1.5 * table.reach / limits.max_curvature  # m: almost every pair is near
    s = np.c_[rng.uniform(-spread, spread, (80, 2)), rng.uniform(-math.pi, math.pi, 80)]
    g = np.c_[rng.uniform(-spread, spread, (80, 2)), rng.uniform(-math.pi, math.pi, 80)]
    out = batch.solve_many(table, s, g)
    for i in range(len(s)):
        ref = best_elements(table, tuple(s[i]), tuple(g[i]))
        assert out[i][1] == ref[1]
        assert abs(out[i][0] - ref[0]) <= LEN_TOL
        for ea, eb in zip(out[i][2], ref[2]):
            assert ea[0] == eb[0]
            np.testing.assert_allclose(ea[1:], eb[1:], atol=ANGLE_TOL)


def test_ccc_solve_stops_a_seed_cycling_between_two_iterates(monkeypatch):
    """A measured sss seed: pinned at d1 = 0, it alternated between two values of d2 and took all
    CCC_ITERS steps (31 evaluations); the cycle ends it, and it is no root."""
    table = PoseTable(tune(Limits(1.0, 1.0)))
    calls = []
    orig = ccc_newton.ccc_pos

    def counted(*args):
        calls.append(1)
        return orig(*args)

    monkeypatch.setattr(ccc_newton, "ccc_pos", counted)
    Q = np.array([3.8126997812140586 + 0.30230578742158365j])
    with np.errstate(all="ignore"):
        d1, d2, ok, idx = ccc_newton.ccc_solve(
            table,
            Q,
            np.array([-5.250621013910675]),
            np.array([0.001373658947816191]),
            np.array([0.3969874359188792]),
            np.array([3.824665790729736]),
            box=1.5824551078842521,
        )
    assert len(calls) <= 12, len(calls)
    assert not ok.any()


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_near_best_is_the_best_of_the_candidate_lists(limits):
    from smoothpath.core.planners.two_pose import best_candidate

    table = PoseTable(tune(limits))
    P, TH = _near_queries(table, 300, seed=7)
    lists = near.near_candidates(table, P, TH, SMOOTH_WORDS)
    if limits == LIMITS[0]:  # dip pairs (extras) among them
        assert any(c[1] in ("LL", "RR") for mine in lists for c in mine)
    # the CSC roots of near_best come from Newton (core.words.csc_newton), the lists' from the grid:
    # the same roots to round-off (test_csc_roots_from_newton_are_the_grids)
    for got, c in zip(near.near_best(table, P, TH, SMOOTH_WORDS), lists):
        if not c:
            assert got is None
            continue
        _same_lists([got], [best_candidate(c)])


@pytest.mark.parametrize("prune", ["joint bound", "occupancy map"])
def test_near_best_is_the_same_without_its_batch_prunings(monkeypatch, prune):
    """smoothpath.core.words.ccc_bounds' joint bound and core.words.ccc_occupancy's map (used from JOINT_MIN_TARGETS
    and OCCUPANCY_MIN_TARGETS targets on) leave targets out of a batch's near queries, and
    near_best chooses the same as without them."""
    import smoothpath.core.words.ccc_bounds as bounds
    import smoothpath.core.words.ccc_occupancy as occupancy
    import smoothpath.core.words.ccc_words as ccc_words

    module, name, gate_module, gate, most = {
        "joint bound": (bounds, "joint_out_of_reach", near, "JOINT_MIN_TARGETS", 20),
        "occupancy map": (occupancy, "sss_unreachable", ccc_words, "OCCUPANCY_MIN_TARGETS", 50),
    }[prune]
    table = PoseTable(tune(Limits(1.0, 1.0)))
    P, TH = _near_queries(table, 400, seed=17)
    left_out = []
    orig = getattr(module, name)

    def spy(*args):
        out = orig(*args)
        left_out.append(int(out.sum()))
        return out

    monkeypatch.setattr(module, name, spy)
    with_it = near.near_best(table, P, TH, SMOOTH_WORDS)
    assert sum(left_out) > most, left_out
    monkeypatch.setattr(gate_module, gate, 10**9)
    calls = len(left_out)
    without = near.near_best(table, P, TH, SMOOTH_WORDS)
    assert len(left_out) == calls  # not consulted
    for a, b in zip(with_it, without):
        assert a[1] == b[1] and a[0] == b[0] and a[2] == b[2]


def test_near_best_ranks_rounding_ties_and_extras_as_best_candidate_does():
    """Synthetic roots: lengths that tie to 1e-12 (the earlier word in SMOOTH_WORDS wins, not the
    shorter), one root alone, extras only, nothing; and a tie with an extra."""
    from smoothpath.core.planners.two_pose import best_candidate

    words = ["LSL", "RSR", "LSR", "RSL"]
    qi = np.array([0, 0, 0, 1, 4])
    wi = np.array([1, 0, 2, 3, 1])  # RSR, LSL, LSR | RSL | RSR
    ln = np.array([5.0, 5.0 + 4e-13, 5.0 + 1e-9, 7.0, 3.0 + 1e-13])
    roots = (qi, wi, ln, np.arange(5.0), np.ones(5), -np.arange(5.0))
    extras = [[], [], [(2.0, "LL", (("D", 1.0, 0.1, 0.5, 0.2),))], [], [(3.0, "RR", (("D", -1.0, 0.3, 0.4, 0.1),))]]
    parts = [(words, roots, "TST"), (["LRL", "RLR"], near._NO_ROOTS, "TTT")]
    got = near._select(5, parts, extras)
    lists = [[] for _ in range(5)]
    near._append(lists, words, roots, "TST")
    for mine, more in zip(lists, extras):
        mine += more
    assert got == [best_candidate(c) if c else None for c in lists]
    assert got[0][1] == "LSL" and got[1][1] == "RSL" and got[2][1] == "LL" and got[3] is None
    assert got[4][1] == "RSR"  # RSR before RR, lengths tied to 1e-12


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_csc_roots_from_newton_are_the_grids(limits):
    """near_best takes each CSC (query, word) root from the vectorised Newton of core.words.csc_newton
    and only the pairs it leaves from the grid: the same roots as the grid's everywhere (a word
    of a near query has at most one), with most pairs from Newton."""
    from smoothpath.core.words.csc_newton import newton_csc

    table = PoseTable(tune(limits))
    P, TH = _near_queries(table, 1500, seed=31)
    grid = near._csc_roots(table, P, TH, list(CSC_WORDS))
    mine = near._csc_roots_newton(table, P, TH, list(CSC_WORDS))
    pairs = lambda roots: list(zip(roots[0].tolist(), roots[1].tolist()))  # noqa: E731
    assert pairs(mine) == pairs(grid)  # the same pairs, one root each, in order
    assert len(set(pairs(grid))) == len(pairs(grid))
    np.testing.assert_allclose(mine[2], grid[2], rtol=0, atol=LEN_TOL)
    for a, b in zip(mine[3:], grid[3:]):
        np.testing.assert_allclose(a, b, rtol=0, atol=ANGLE_TOL)
    assert newton_csc(table, P, TH)[0].mean() > 0.85
    # a few queries at a time: each pair by core.words.fast_csc in plain Python (SCALAR_CSC_QUERIES)
    few = near.SCALAR_CSC_QUERIES
    for c in range(0, 300, few):
        part = near._csc_roots_newton(table, P[c : c + few], TH[c : c + few], list(CSC_WORDS))
        ref = near._csc_roots(table, P[c : c + few], TH[c : c + few], list(CSC_WORDS))
        assert pairs(part) == pairs(ref)
        for a, b in zip(part[2:], ref[2:]):
            np.testing.assert_allclose(a, b, rtol=0, atol=ANGLE_TOL)


@pytest.mark.parametrize("limits", [LIMITS[0], LIMITS[3]], ids=str)
def test_the_grid_of_some_pairs_is_the_grid_of_their_queries(limits):
    """near._csc_pair_roots (each (query, word) pair a column of one grid) gives, bit for bit,
    the roots _csc_roots gives those pairs (whole grid at L1 = 4.7, patterns at 1.41)."""
    table = PoseTable(tune(limits))
    P, TH = _near_queries(table, 400, seed=32)
    words = list(CSC_WORDS)
    full = near._csc_roots(table, P, TH, words)
    rng = np.random.default_rng(3)
    pick = rng.uniform(size=(P.size, 4)) < 0.3
    qi, wi = np.nonzero(pick)
    mine = near._csc_pair_roots(table, P, TH, words, qi, wi)
    keep = pick[full[0], full[1]]
    assert keep.sum() > 200
    for a, b in zip(mine, full):
        assert np.array_equal(a, b[keep])


@pytest.mark.parametrize("limits", [LIMITS[0], Limits(1.0, 2.0, 3.0)], ids=str)
def test_goals_very_near_the_start_get_the_grids_choice_without_warnings(limits):
    """Goals 1e-9 to 1 turning radius from the start, half of them with a heading change near 0:
    near_best (CSC roots from Newton) chooses what the full candidate lists (the grid) give,
    and no numpy warning escapes (a 2-D Newton step next to a turn of 0 once overflowed)."""
    import warnings

    from smoothpath.core.planners.two_pose import best_candidate

    table = PoseTable(tune(limits))
    rng = np.random.default_rng(5)
    n = 3000
    P = 10.0 ** rng.uniform(-9.0, 0.0, n) * np.exp(1j * rng.uniform(0.0, TWO_PI, n))
    TH = np.where(rng.uniform(size=n) < 0.5, rng.uniform(0.0, TWO_PI, n), np.mod(rng.normal(0.0, 1e-3, n), TWO_PI))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        got = near.near_best(table, P, TH, SMOOTH_WORDS)
        lists = near.near_candidates(table, P, TH, SMOOTH_WORDS)
    for g, c in zip(got, lists):
        assert (g is None) == (not c)
        if c:
            _same_lists([g], [best_candidate(c)])
