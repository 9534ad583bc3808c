"""Same-direction turns joined through a curvature dip: geometry and exact solve."""

import math

import numpy as np
import pytest

from smoothpath.core.checks import path_checks
from smoothpath.core.geometry.path import Path, reintegrate
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.two_pose import assemble
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.dip_words import _dip_exact, dip_pair, dip_pieces

POS_TOL = 1e-9  # m at k_max = 1
ARC_TOL = 1e-7  # rad / dimensionless


@pytest.fixture(params=[Limits(1.0, 1.0), Limits(1.0, 1.0, 1.0), Limits(1.0)], ids=["rate", "both", "none"])
def table(request):
    return PoseTable(tune(request.param))


def test_dip_chord_and_heading_match_the_built_transitions(table):
    for A in (0.0, 0.3, 0.8, 0.97):
        pieces, _, _ = dip_pieces(table, 1.0, 0.0, A, 0.0, 1.0)
        dip = Path(pieces[2:4], heading_table=table.heading)
        cd, h, L = _dip_exact(table, A)
        x, y, th = reintegrate(dip)
        assert math.isclose(th, h[0], rel_tol=1e-12)
        np.testing.assert_allclose([x, y], [cd[0] * math.cos(h[0] / 2), cd[0] * math.sin(h[0] / 2)], atol=1e-12)


@pytest.mark.parametrize("s1", [1.0, -1.0])
def test_solver_recovers_a_built_dip_path_and_it_is_valid(table, s1):
    rng = np.random.default_rng(9)
    for _ in range(4):
        t1, A, t2 = rng.uniform(0.0, 1.0), rng.uniform(0.1, 0.9), rng.uniform(0.0, 1.0)
        pieces, angles, lengths = dip_pieces(table, s1, t1, A, t2, 1.0)
        built = Path(pieces, heading_table=table.heading)
        x, y, th = reintegrate(built)
        word = "LSL" if s1 > 0 else "RSR"
        cands = dip_pair(table, complex(x, y), th % (2 * math.pi), word)
        hit = [c for c in cands if np.allclose(c[2][0][2:], (t1, A, t2), atol=ARC_TOL)]
        assert hit, ((t1, A, t2), cands)
        length, w, elems = hit[0]
        assert math.isclose(length, built.length, rel_tol=1e-9)
        plan = assemble(table, (0.0, 0.0, 0.0), (x, y, th), w, elems)
        chk = path_checks(plan.path, (x, y, th), table.tuning)
        assert chk["end_position_error"] <= POS_TOL and chk["within_limits"]
        assert math.isclose(sum(angles), th, rel_tol=1e-12)
        assert math.isclose(sum(lengths), built.length, rel_tol=1e-12)


@pytest.mark.parametrize("word", ["LSL", "RSR"])
def test_every_built_dip_is_found_by_its_one_scalar_equation(table, word):
    """Dips with arcs in [0, pi) and amplitudes in (0, 1) (a total turning below 4 pi: the goal's
    heading, or one more full turn, as the solver tries): each is recovered (the equation
    |G(A)| = |p - K(Th)| and the argument of u), with its length."""
    s1 = 1.0 if word == "LSL" else -1.0
    rng = np.random.default_rng(31)
    n = 120
    t1, A, t2 = rng.uniform(0.0, math.pi, n), rng.uniform(0.02, 0.98, n), rng.uniform(0.0, math.pi, n)
    missed = []
    for i in range(n):
        pieces, _, _ = dip_pieces(table, s1, t1[i], A[i], t2[i], 1.0)
        built = Path(pieces, heading_table=table.heading)
        x, y, th = reintegrate(built)
        cands = dip_pair(table, complex(x, y), th % (2 * math.pi), word)
        hit = [c for c in cands if np.allclose(c[2][0][2:], (t1[i], A[i], t2[i]), atol=ARC_TOL)]
        if not hit or not math.isclose(hit[0][0], built.length, rel_tol=1e-9):
            missed.append((t1[i], A[i], t2[i]))
    assert not missed, missed[:3]


@pytest.mark.parametrize(
    "limits", [Limits(1.0, 1.0), Limits(1.0, 1.0, 1.0), Limits(1.0), Limits(1.0, 0.2, 0.05), Limits(1.0, 0.06)], ids=str
)  # the last: L1 = 23.4, near MAX_L1
def test_the_dip_rule_agrees_with_the_reference_rule_to_rounding(limits):
    """The dip's quadrature (position only: 4 graded levels, 12 nodes) against the reference
    rule of core.shapes.quadrature (14 levels, 16 nodes), up to the longest transitions it takes."""
    from smoothpath.core.shapes.quadrature import heading_nodes
    from smoothpath.core.words.dip_words import MAX_L1

    table = PoseTable(tune(limits))
    assert table.L1 <= MAX_L1  # dip_pair_many solves this tuning
    A = np.linspace(-0.99, 0.999, 41)
    cd, h, L = _dip_exact(table, A)
    v, w, H = heading_nodes(table.tuning.shape)
    u = 1.0 - A
    ref = 2.0 * L * (np.cos(np.outer(L, v) - np.outer(u * L, H) - 0.5 * h[:, None]) @ w)
    assert np.max(np.abs(cd - ref) / np.maximum(1.0, L)) <= 4e-15, table.L1


def test_regula_falsi_stops_once_the_secant_lands_on_its_bracket_end():
    """At a root found to round-off, the secant point is the bracket's end itself: that ends the
    bracket (it used to bisect towards it: 30 rounds of calls here, against 11)."""
    from smoothpath.core.words.dip_words import _illinois

    calls = []

    def g(x):
        return np.sin(3.0 * x) - 0.4

    def f(x, i):
        calls.append(i.size)
        return g(x)

    a = np.linspace(0.0, 0.6, 40)
    b = a + 0.9
    has = g(a) * g(b) <= 0.0
    a, b = a[has], b[has]
    s = _illinois(f, a, b, g(a), g(b))
    root = np.arcsin(0.4) / 3.0
    assert a.size > 20 and np.max(np.abs(s - np.where(s < 0.5, root, (np.pi - 3.0 * root) / 3.0))) <= 1e-15
    assert len(calls) <= 15, calls


@pytest.mark.parametrize("word", ["LSL", "RSR"])
def test_a_budget_leaves_out_only_pairs_longer_than_it(table, word):
    """dip_pair_many with a length budget per query: every pair within it is still found (the
    same), and only longer ones are left out (a pair is at least L1 + its total turning)."""
    from smoothpath.core.words.dip_words import dip_pair_many

    rng = np.random.default_rng(17)
    n = 1500
    P = 2.0 * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n)) * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    TH = rng.uniform(0.0, 2.0 * math.pi, n)
    full = dip_pair_many(table, P, TH, word)
    assert sum(map(len, full)) > 80
    budget = np.array([min([c[0] for c in f], default=8.0) for f in full]) + rng.uniform(-1.0, 3.0, n)
    cut = dip_pair_many(table, P, TH, word, budget)

    def same(a, b):  # to round-off: the quadrature's sums depend on the batch's shape
        return a[1] == b[1] and abs(a[0] - b[0]) <= 1e-12 and np.allclose(a[2][0][1:], b[2][0][1:], rtol=0, atol=1e-12)

    left_out = 0
    for f, c, b in zip(full, cut, budget):
        kept = [x for x in c if x[0] <= b + 1e-12]
        within = [x for x in f if x[0] <= b - 1e-12]
        assert all(any(same(x, y) for y in kept) for x in within)
        assert all(any(same(x, y) for y in f) for x in c)
        left_out += len(f) - len(c)
    assert left_out > 0


@pytest.mark.parametrize("word", ["LSL", "RSR"])
def test_the_polished_roots_are_those_of_regula_falsi_on_quadrature(table, word, monkeypatch):
    """The dip's roots come from the table's cubic interpolants and one Newton step on direct
    quadrature; with every bracket sent to the former solver instead (regula falsi on direct
    quadrature), the same pairs to 1e-12."""
    import smoothpath.core.words.dip_words as dw

    rng = np.random.default_rng(23)
    n = 1500
    P = 2.0 * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n)) * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    TH = rng.uniform(0.0, 2.0 * math.pi, n)
    fast = dw.dip_pair_many(table, P, TH, word)
    calls = []
    real = dw._illinois
    monkeypatch.setattr(dw, "_illinois", lambda f, a, *r: calls.append(a.size) or real(f, a, *r))
    monkeypatch.setattr(dw, "POLISH_TOL", -1.0)  # no polished root counts
    slow = dw.dip_pair_many(table, P, TH, word)
    assert len(calls) == 2 and calls[0] == calls[1] > 20  # the cubic's run, then every bracket
    assert sum(map(len, fast)) > 40
    for a, b in zip(fast, slow):
        assert len(a) == len(b)
        for x in a:
            assert any(
                x[1] == y[1] and abs(x[0] - y[0]) <= 1e-12 and np.allclose(x[2][0][1:], y[2][0][1:], rtol=0, atol=1e-12)
                for y in b
            ), (x, b)


@pytest.mark.parametrize("word", ["LSL", "RSR"])
def test_tiny_dips_and_arcs_of_zero_are_found(table, word):
    """Dips of amplitude down to 1e-6 (s = 1e-3) and first or second arcs of 0, 1e-9 and 1e-6:
    each built pair is found, or one no longer.  A tiny dip leaves the arcs' split nearly unseen
    at the end (t1 was off by ~eps / |G|, the second arc slightly negative), and an arc of 0 came
    out just below 2 pi: both answered with a full extra loop before."""
    s1 = 1.0 if word == "LSL" else -1.0
    missed = []
    for t1, t2 in ((0.0, 1.0), (1e-9, 0.5), (1e-6, 2.0), (0.5, 0.0), (2.0, 1e-9), (1.0, 1e-6)):
        for s in (1e-3, 1e-2, 0.05, 0.3):
            pieces, _, _ = dip_pieces(table, s1, t1, 1.0 - s * s, t2, 1.0)
            built = Path(pieces, heading_table=table.heading)
            x, y, th = reintegrate(built)
            cands = dip_pair(table, complex(x, y), th % (2 * math.pi), word)
            if not min((c[0] for c in cands), default=math.inf) <= built.length * (1.0 + 1e-9):
                missed.append((t1, s, t2))
    assert not missed, missed
