"""Tests of core.geometry.pose_table: the interpolated C/S tables, turn chords, H(v) and the cache.

References: the table's own direct quadrature (cs_direct), scipy.integrate.quad of
shape.h, finite differences of the chord, and the end poses of real Paths.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from smoothpath.core.geometry.path import Path
from smoothpath.core.geometry.pose_table import BETA_MAX, HeadingTable, PoseTable
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.geometry.turn import turn_pieces
from smoothpath.core.shapes.shape import TanhTanShape, bend_factor
from smoothpath.core.shapes.tuning import Limits, tune

SEED = 7
#: Tunings with very different normalised shapes: (limits, c).
TUNINGS = [
    (Limits(1.0), 1.0),
    (Limits(1.0), 0.2),
    (Limits(1.0), 10.0),
    (Limits(1.0, 1.0), "auto"),
    (Limits(1.0, None, 1.0), "auto"),
    (Limits(1.0, 0.1, 0.01), "auto"),  # long transition: table up to BETA_MAX
    (Limits(1.0, 30.0, 0.05), 3.0),
    (Limits(1.0, 0.05, 30.0), 0.5),
]
IDS = [f"{lim.max_curvature_rate}-{lim.max_curvature_accel}-c{c}" for lim, c in TUNINGS]
#: Random points per tuning for the table-vs-direct comparison.
N_BETA = 5000
#: Max |table - direct quadrature| of C and S (dimensionless).
CS_TOL = 1e-12
#: Max |H_table(v) - quad| (dimensionless).
H_TOL = 1e-13
#: scipy quad tolerances for the H(v) reference.
QUAD_EPS = 1e-14
#: Step (rad) and agreement (relative to max(1, |dchord|)) of the chord derivative check.
CHORD_FD_STEP = 1e-5
CHORD_FD_TOL = 1e-8
#: chord(delta) vs |end position| of the real Path (m at k_max = 1), relative to the length.
CHORD_PATH_TOL = 1e-12


def _table(limits, c):
    return PoseTable(tune(limits, c))


@pytest.mark.parametrize("limits, c", TUNINGS, ids=IDS)
def test_interpolated_cs_matches_direct_quadrature(limits, c):
    table = _table(limits, c)
    assert 0.0 < table.beta_max <= BETA_MAX
    rng = np.random.default_rng(SEED)
    beta = np.concatenate([rng.uniform(0.0, table.beta_max, N_BETA), [0.0, table.beta_max]])
    C, S = table.cs(beta)
    Cd, Sd = table.cs_direct(beta)
    assert C.shape == beta.shape and S.shape == beta.shape
    assert np.abs(C - Cd).max() < CS_TOL
    assert np.abs(S - Sd).max() < CS_TOL


def test_cs_at_zero_is_one_and_zero():
    table = _table(Limits(1.0), 1.0)
    C, S = table.cs_direct(0.0)
    assert C[0] == pytest.approx(1.0, abs=1e-15)
    assert S[0] == pytest.approx(0.0, abs=1e-15)


def _chord_fd(table, d, h):
    f = lambda x: table.chord(x)[0]  # noqa: E731
    return (f(d - 2 * h) - 8 * f(d - h) + 8 * f(d + h) - f(d + 2 * h)) / (12 * h)


def _law_switch(table):
    """delta where the binding small-turn law switches (sqrt(d/p) = (d/q)^(2/3))."""
    if table.p > 0 and table.q > 0:
        return table.q**4 / table.p**3
    return None


@pytest.mark.parametrize("limits, c", TUNINGS, ids=IDS)
def test_chord_derivative_matches_finite_differences(limits, c):
    table = _table(limits, c)
    L1 = table.L1
    rng = np.random.default_rng(SEED + 1)
    small = rng.uniform(0.05 * L1, 0.95 * L1, 200)
    large = L1 + rng.uniform(0.05, 2 * math.pi, 200)
    d = np.concatenate([small, large])
    switch = _law_switch(table)
    if switch is not None:
        d = d[np.abs(d - switch) > 10 * CHORD_FD_STEP * max(1.0, L1)]
    h = CHORD_FD_STEP * max(1.0, L1)
    _, dchord, _ = table.chord(d)
    fd = _chord_fd(table, d, h)
    assert np.all(np.abs(fd - dchord) <= CHORD_FD_TOL * np.maximum(1.0, np.abs(dchord)))


@pytest.mark.parametrize("limits, c", TUNINGS[:6], ids=IDS[:6])
def test_chord_and_length_match_the_built_path(limits, c):
    table = _table(limits, c)
    rng = np.random.default_rng(SEED + 2)
    deltas = np.concatenate([rng.uniform(0.0, table.L1, 6), table.L1 + rng.uniform(0, 6, 6)])
    chord, _, length = table.chord(deltas)
    for i, delta in enumerate(deltas):
        pieces, _ = turn_pieces(table, float(delta), 1.0)
        path = Path(pieces, heading_table=table.heading)
        tol = CHORD_PATH_TOL * max(1.0, path.length)
        # the end displacement is chord * exp(i delta/2) (chord is signed)
        assert abs(path.end[0] - chord[i] * math.cos(0.5 * delta)) <= tol
        assert abs(path.end[1] - chord[i] * math.sin(0.5 * delta)) <= tol
        assert path.length == pytest.approx(length[i], rel=1e-13)
        assert path.length == pytest.approx(float(table.turn_length(delta)), rel=1e-13)
        assert path.length == pytest.approx(table.turn_length_scalar(float(delta)), rel=1e-13)
        geo = table.turn(float(delta))
        assert geo.chord == pytest.approx(chord[i], abs=tol)


@pytest.mark.parametrize("c", [0.2, 1.0, 10.0])
def test_heading_table_matches_quad_of_h(c):
    shape = TanhTanShape(c)
    H = HeadingTable(shape)
    rng = np.random.default_rng(SEED + 3)
    v = np.concatenate([rng.uniform(0.0, 1.0, 40), [0.0, 1e-6, 0.5, 1.0 - 1e-6, 1.0]])
    got = H(v)
    assert got.shape == v.shape
    for vi, gi in zip(v, got):
        ref, _ = quad(lambda x: float(shape.h(x)), 0.0, vi, epsabs=QUAD_EPS, epsrel=QUAD_EPS, limit=200)
        assert abs(gi - ref) <= H_TOL, (c, vi)


@pytest.mark.parametrize("c", [0.2, 1.0, 10.0])
def test_heading_table_ends_are_zero_and_half(c):
    """H(0) = 0 and, h being odd about (1/2, 1/2), H(1) = 1/2."""
    H = HeadingTable(TanhTanShape(c))
    assert abs(float(H(0.0))) <= H_TOL
    assert abs(float(H(1.0)) - 0.5) <= H_TOL


def test_tables_of_one_shape_share_its_heading_table_while_one_holds_it():
    """The heading table depends on the shape alone: tunings that differ only in their bounds share
    it (the same values as one built alone, bit for bit), and it goes when no table holds it."""
    import gc

    from smoothpath.core.geometry import pose_table

    c = 0.61803
    a = PoseTable(tune(Limits(1.0, 0.4), c))
    b = PoseTable(tune(Limits(1.0, 0.9, 2.5), c))
    assert a.heading is b.heading and a.key != b.key
    alone = HeadingTable(TanhTanShape(c))
    v = np.random.default_rng(SEED).uniform(0.0, 1.0, 1000)
    assert np.array_equal(alone(v), a.heading(v)) and np.array_equal(alone.coef, a.heading.coef)
    other = PoseTable(tune(Limits(1.0, 0.4), 0.7))
    assert other.heading is not a.heading and other.heading.shape.c == 0.7
    del a, b
    gc.collect()
    assert c not in pose_table._HEADING_TABLES and 0.7 in pose_table._HEADING_TABLES


def test_a_shapes_curvature_acceleration_factor_is_computed_when_first_read():
    shape = TanhTanShape(0.9)
    assert shape._max_d2h is None  # the c search of tune reads max_dh alone without an acceleration bound
    assert shape.max_d2h == 0.5 * math.pi**2 * bend_factor(0.9) and shape._max_d2h == shape.max_d2h


def test_cache_counts_hits_and_misses():
    cache = PoseTableCache(maxsize=4)
    a = tune(Limits(1.0, 1.0))
    b = tune(Limits(1.0, None, 1.0))
    cache.get(a)
    cache.get(a)
    cache.get(b)
    cache.get(a)
    assert (cache.hits, cache.misses) == (2, 2)
    assert cache.stats() == {"hits": 2, "misses": 2, "size": 2, "maxsize": 4}


def test_cache_returns_same_object_for_same_key():
    cache = PoseTableCache(maxsize=4)
    t1 = cache.get(tune(Limits(1.0, 1.0, 1.0)))
    t2 = cache.get(tune(Limits(1.0, 1.0, 1.0)))
    t3 = cache.get(tune(Limits(2.0, 4.0, 8.0)))  # same normalised shape, other scale
    assert t1 is t2
    assert t3.key == t1.key and t3.heading is t1.heading and t3._C is t1._C  # arrays shared
    assert t3.tuning.k_max == 2.0 and t1.tuning.k_max == 1.0  # scale kept
    assert cache.misses == 1 and cache.hits == 2


def test_cache_evicts_least_recently_used_at_maxsize():
    cache = PoseTableCache(maxsize=2)
    ta, tb, tc = (tune(Limits(1.0, s)) for s in (0.5, 1.0, 2.0))
    A = cache.get(ta)
    B = cache.get(tb)
    assert cache.get(ta) is A  # A is now most recent
    cache.get(tc)  # evicts B
    assert cache.stats()["size"] == 2
    assert cache.get(ta) is A  # still cached
    misses = cache.misses
    B2 = cache.get(tb)  # B was evicted: rebuilt
    assert cache.misses == misses + 1
    assert B2 is not B
    assert cache.stats()["size"] == 2


def test_cache_rejects_nonpositive_maxsize():
    with pytest.raises(ValueError):
        PoseTableCache(maxsize=0)


def test_table_arrays_are_read_only():
    table = PoseTableCache(maxsize=1).get(tune(Limits(1.0, 1.0)))
    for arr in (table.heading.coef, table.heading.edges):
        assert not arr.flags.writeable
        with pytest.raises(ValueError):
            arr[(0,) * arr.ndim] = 0.0
        with pytest.raises(ValueError):
            arr.fill(0.0)


def test_turn_classification_against_L1():
    table = _table(Limits(1.0, 1.0, 1.0), "auto")
    L1 = table.L1
    assert table.turn(0.0).kind == "small" and table.turn(0.0).length == 0.0
    assert table.turn(0.5 * L1).kind == "small"
    assert table.turn(0.5 * L1).peak < 1.0
    assert table.turn(L1).kind == "large"
    assert table.turn(L1).peak == 1.0 and table.turn(L1).arc == 0.0
    g = table.turn(L1 + 1.0)
    assert g.kind == "large" and g.arc == pytest.approx(1.0, rel=1e-15)


@pytest.mark.parametrize(
    "limits, c",
    [(Limits(1.0, 0.1, 0.01), "auto"), (Limits(1.0, 0.05), "auto"), (Limits(1.0, 0.05, 30.0), 0.5)],
    ids=["both-auto", "sigma-auto", "both-c0.5"],
)
def test_chord_of_small_turns_beyond_beta_max_matches_turn_geometry(limits, c):
    """Small turns with BETA_MAX < delta < L1 (L1 > 8 pi for slow rate bounds)."""
    table = _table(limits, c)
    assert table.L1 > BETA_MAX
    deltas = np.linspace(BETA_MAX, table.L1, 7)[1:-1]
    chord, _, length = table.chord(deltas)
    for i, delta in enumerate(deltas):
        geo = table.turn(float(delta))
        assert geo.kind == "small"
        assert chord[i] == pytest.approx(geo.chord, abs=CHORD_PATH_TOL * max(1.0, geo.length))
        assert length[i] == pytest.approx(geo.length, rel=1e-13)


@pytest.mark.parametrize("limits, c", TUNINGS, ids=IDS)
def test_chord_cs_of_a_few_turns_is_bit_for_bit_its_numpy_branches(limits, c):
    """chord_cs evaluates a few turns one by one in plain Python (FEW_CHORDS, FEW_MIXED_CHORDS):
    the same values, bit for bit, as the same turns among many (its numpy branches), and
    within the table's accuracy of chord (which works from the length law's other form)."""
    table = _table(limits, c)
    rng = np.random.default_rng(SEED)
    # small and large turns mixed, the ends of both ranges, and the L1 boundary itself
    top = max(2.0 * math.pi, table.L1 + 1.0)  # some transitions are longer than 2 pi
    d = np.concatenate(
        [
            rng.uniform(0.0, table.L1, 300),
            rng.uniform(table.L1, top, 300),
            [0.0, 1e-300, 1e-12, table.L1, np.nextafter(table.L1, 0.0), top],
        ]
    )
    rng.shuffle(d)
    e = np.exp(0.5j * d)
    many_c, many_d = table.chord_cs(d, e.real, e.imag)  # numpy branches
    sizes = [n for n in range(1, 45)] + [3, 7, 12]
    start = 0
    for n in sizes:
        part = slice(start, start + n)
        start = (start + n) % (d.size - 50)
        few_c, few_d = table.chord_cs(d[part], e.real[part], e.imag[part])
        assert few_c.shape == few_d.shape == (n,)
        assert np.array_equal(few_c, many_c[part]) and np.array_equal(few_d, many_d[part]), n
    # shaped like the input, e.g. (3, n) as core.words.ccc_newton.ccc_pos asks
    block = d[:12].reshape(3, 4)
    eb = np.exp(0.5j * block)
    bc, bd = table.chord_cs(block, eb.real, eb.imag)
    assert bc.shape == (3, 4) and np.array_equal(bc.ravel(), many_c[:12]) and np.array_equal(bd.ravel(), many_d[:12])
    # and against chord (the vectorised reference) where the table covers the small turns
    inside = (d >= table.L1) | (d <= table.beta_max)
    ref_c, ref_d, _ = table.chord(d[inside])
    assert np.max(np.abs(many_c[inside] - ref_c)) <= CS_TOL * 10


@pytest.mark.parametrize("limits, c", TUNINGS, ids=IDS)
def test_chord_value_is_the_chord_of_chord_cs_bit_for_bit(limits, c):
    """chord_value (no slope) gives chord_cs's chord to the bit, whatever mix of small and
    large turns (each numpy branch) and however many (the few-turn path)."""
    table = _table(limits, c)
    rng = np.random.default_rng(SEED + 1)
    top = max(2.0 * math.pi, table.L1 + 1.0)
    for small, n in [(1.0, 500), (0.0, 500), (0.5, 500), (0.1, 500), (0.5, 30), (1.0, 7)]:
        d = np.where(rng.uniform(size=n) < small, rng.uniform(0.0, table.L1, n), rng.uniform(table.L1, top, n))
        d[:2] = [0.0, table.L1]
        e = np.exp(0.5j * d)
        ref, _ = table.chord_cs(d, e.real, e.imag)
        assert np.array_equal(table.chord_value(d, e.real, e.imag).view(np.int64), ref.view(np.int64)), (small, n)
    block = rng.uniform(0.0, top, (3, 40))
    eb = np.exp(0.5j * block)
    assert np.array_equal(table.chord_value(block, eb.real, eb.imag), table.chord_cs(block, eb.real, eb.imag)[0])


def test_cs_with_derivs_is_the_table_inside_and_direct_quadrature_beyond():
    table = _table(Limits(1.0, 0.1, 0.01), "auto")  # a long transition: the table ends at BETA_MAX
    beta = np.concatenate([np.linspace(0.0, table.beta_max, 7), table.beta_max * np.array([1.1, 1.5])])
    C, dC, S, dS = table.cs_with_derivs(beta)
    inside = beta <= table.beta_max
    Ct, St = table.cs(beta[inside])
    assert np.array_equal(C[inside], Ct) and np.array_equal(S[inside], St)
    Cd, Sd = table.cs_direct(beta[~inside])
    assert np.array_equal(C[~inside], Cd) and np.array_equal(S[~inside], Sd)
    # derivatives against central differences of the same representation
    h = 1e-6
    for b in (0.3, 0.5 * table.beta_max, 1.3 * table.beta_max):
        lo, _, slo, _ = table.cs_with_derivs(np.array([b - h]))
        hi, _, shi, _ = table.cs_with_derivs(np.array([b + h]))
        _, d_c, _, d_s = table.cs_with_derivs(np.array([b]))
        assert abs((hi[0] - lo[0]) / (2 * h) - d_c[0]) <= 1e-7 and abs((shi[0] - slo[0]) / (2 * h) - d_s[0]) <= 1e-7
