"""Zero-junction CCC words by turn pattern (core.words.ccc_words): built roots are found, every root is
a root, and nothing a dense seed search finds is missed (core.planners.near.ccc_targets, as planned)."""

import math

import numpy as np
import pytest

import smoothpath.core.planners.near as near
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn_model import large_turn_constant
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words import ccc_newton
from smoothpath.core.words.ccc_words import ccc_roots

TWO_PI = 2.0 * math.pi
ANGLE_TOL = 1e-8  # rad: a built turn recovered
POS_TOL = 1e-10  # normalised length (times max(1, |p|)): a root reaches its target
LEN_TOL = 1e-9  # normalised length
# L1 = 1.41 (the default tuning), 0.70, 0.94, and 1.70 with the acceleration law binding
SHORT = [Limits(1.0, 1.0), Limits(1.0, 2.0), Limits(1.0, 1.5)]
ACCEL = Limits(1.0, 2.0, 3.0)
# and long ones: L1 = 4.69, and 2.08 with the acceleration law binding
LONG = Limits(1.0, 0.3)
LONG_ACCEL = Limits(1.0, 1.0, 2.0)
PATTERNS = ["LLL", "sLL", "LsL", "LLs", "sLs", "ssL", "Lss", "sss"]


def _end(table, d1, d2, d3):
    """End position of turns d1, -d2, d3 by core.geometry.pose_table.PoseTable.chord (not chord_cs)."""

    def E(d, sign):
        ch, _, _ = table.chord(np.asarray(d, dtype=float))
        return ch * np.exp(0.5j * sign * np.asarray(d))

    return E(d1, 1) + np.exp(1j * d1) * E(d2, -1) + np.exp(1j * (d1 - d2)) * E(d3, 1)


@pytest.mark.parametrize("limits", SHORT + [LONG, ACCEL], ids=str)
def test_a_large_turn_ends_at_the_constant_plus_a_rotation(limits):
    table = PoseTable(tune(limits))
    b = large_turn_constant(table)
    d = np.linspace(table.L1, TWO_PI, 200)
    ch, _, _ = table.chord(d)
    np.testing.assert_allclose(ch * np.exp(0.5j * d), np.conj(b) + b * np.exp(1j * d), rtol=0, atol=1e-13)


def _built(table, pattern, n, rng):
    """n turn triples of ``pattern`` (s: [0, L1), L: [L1, 2 pi)), away from the boundaries."""
    L1 = table.L1
    assert L1 < TWO_PI - 0.05, "these limits leave no room for large turns"
    return [rng.uniform(0.02, 0.98, n) * L1 if c == "s" else rng.uniform(L1 + 0.01, TWO_PI - 0.01, n) for c in pattern]


@pytest.mark.parametrize("limits", SHORT + [ACCEL, LONG_ACCEL], ids=str)
@pytest.mark.parametrize("pattern", PATTERNS)
def test_built_paths_of_every_pattern_are_found_or_beaten(limits, pattern):
    """For 200 paths built with turns of each pattern: the shortest root found for the target is
    no longer than the built path, and the built turns themselves are recovered.

    Measured exceptions, all with the acceleration law binding (ACCEL, L1 = 1.70; LONG_ACCEL,
    L1 = 2.08), where the one-small-turn equation can turn back twice within a grid cell next to
    l = 2 L1 (d(l) is only continuous there) and near-double roots (two roots 1e-3 rad apart)
    occur: up to 5 (ACCEL) and 9 (LONG_ACCEL, sss) of 200 built roots per pattern not recovered,
    and 1 of 200 with no root as short (ACCEL, LsL); at the other limits, none."""
    table = PoseTable(tune(limits))
    n = 200
    allowed_missed, allowed_beaten = {ACCEL: (5, 1), LONG_ACCEL: (9, 0)}.get(limits, (0, 0))
    d1, d2, d3 = _built(table, pattern, n, np.random.default_rng(PATTERNS.index(pattern)))
    Q = _end(table, d1, d2, d3)
    B = np.mod(d1 - d2 + d3, TWO_PI)
    t, r1, r2, r3 = ccc_roots(table, Q, B, np.maximum(1.0, np.abs(Q)))
    length = table.turn_length(r1) + table.turn_length(r2) + table.turn_length(r3)
    built = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    beaten = [i for i in range(n) if not length[t == i].min(initial=np.inf) <= built[i] + LEN_TOL]
    assert len(beaten) <= allowed_beaten, (
        f"{pattern}: shorter built paths than any root found: {[(d1[i], d2[i], d3[i]) for i in beaten[:3]]}"
    )
    missed = [
        i
        for i in range(n)
        if not np.any(
            (t == i)
            & (np.abs(r1 - d1[i]) < ANGLE_TOL)
            & (np.abs(r2 - d2[i]) < ANGLE_TOL)
            & (np.abs(r3 - d3[i]) < ANGLE_TOL)
        )
    ]
    assert len(missed) <= allowed_missed, f"{pattern}: {len(missed)} of {n} built roots not found"


def _near_targets(table, n, seed):
    """n targets (complex) uniform in the near disc, headings B uniform, and their scales."""
    rng = np.random.default_rng(seed)
    r = 3.0 * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
    Q = r * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    return Q, rng.uniform(0.0, TWO_PI, n), np.maximum(1.0, np.abs(Q))


@pytest.mark.parametrize("limits", SHORT + [LONG, ACCEL], ids=str)
def test_every_root_reaches_its_target(limits):
    table = PoseTable(tune(limits))
    Q, B, scale = _near_targets(table, 150, seed=7)
    t, d1, d2, d3 = near.ccc_targets(table, Q, B, scale)
    assert t.size > Q.size // 2  # near targets have CCC roots
    assert np.all((d1 >= 0) & (d2 >= 0) & (d3 >= 0) & (d1 < TWO_PI) & (d2 < TWO_PI) & (d3 < TWO_PI))
    np.testing.assert_allclose(np.mod(d1 - d2 + d3 - B[t] + math.pi, TWO_PI) - math.pi, 0.0, atol=1e-12)
    err = np.abs(_end(table, d1, d2, d3) - Q[t]) / scale[t]
    assert err.max() <= POS_TOL


def _dense_reference(table, Q, B, scale, grid=48):
    """Roots by core.planners.near's Newton from every cell of a grid x grid seed grid (slow reference)."""
    g = (np.arange(grid) + 0.5) * TWO_PI / grid
    D1, D2 = np.meshgrid(g, g, indexing="ij")
    n = Q.size
    ti = np.repeat(np.arange(n), grid * grid)
    with np.errstate(all="ignore"):
        d1, d2, ok, idx = ccc_newton.ccc_solve(
            table, Q[ti], B[ti], np.tile(D1.ravel(), n), np.tile(D2.ravel(), n), scale[ti], iters=60
        )
    t = ti[idx[ok]]
    d1, d2 = d1[ok], d2[ok]
    return t, d1, d2, np.mod(B[t] - d1 + d2, TWO_PI)


@pytest.mark.parametrize("limits", SHORT[:2] + [LONG, ACCEL], ids=str)
def test_nothing_a_dense_seed_search_finds_is_missed(limits):
    """Every root the 2-D Newton finds from 2304 seeds per target is found, or a root as short,
    by the solver the planner uses (core.planners.near.ccc_targets: by turn pattern)."""
    table = PoseTable(tune(limits))
    Q, B, scale = _near_targets(table, 24, seed=11)
    t, d1, d2, d3 = near.ccc_targets(table, Q, B, scale)
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    rt, r1, r2, r3 = _dense_reference(table, Q, B, scale)
    rlen = table.turn_length(r1) + table.turn_length(r2) + table.turn_length(r3)
    found = 0
    for i in range(Q.size):
        mine = length[t == i]
        ref = rlen[rt == i]
        if ref.size:
            assert mine.size and mine.min() <= ref.min() + LEN_TOL, (i, mine.min(initial=np.inf), ref.min())
        for k in np.nonzero(rt == i)[0]:
            found += np.any((t == i) & (np.abs(d1 - r1[k]) < 1e-7) & (np.abs(d2 - r2[k]) < 1e-7))
    assert found >= 0.98 * rt.size, f"found {found} of the reference's {rt.size} roots"


def test_mod_2pi_is_numpys_mod_on_turn_sums():
    from smoothpath.core.geometry.angles import wrap_2pi as _mod_2pi  # the box's wrap of its turn sums

    rng = np.random.default_rng(12)
    x = np.concatenate(
        [
            rng.uniform(-TWO_PI, 2.0 * TWO_PI, 200_000),
            [
                -1e-300,
                -5e-17,
                -TWO_PI,
                np.nextafter(TWO_PI, 0.0),
                TWO_PI,
                np.nextafter(2.0 * TWO_PI, 0.0),
                0.0,
                np.nextafter(0.0, -1.0),
            ],
        ]
    )
    assert np.array_equal(_mod_2pi(x).view(np.int64), np.mod(x, TWO_PI).view(np.int64))
    assert _mod_2pi(np.array([-5e-17]))[0] == TWO_PI  # as np.mod rounds it, not 0


def _solved_crossings(ux, uy, vx, vy, slack):
    """Segment pairs whose lines cross within ``slack`` of both, each 2x2 system solved by
    numpy.linalg.solve (a reference independent of the formulas of _crossings)."""
    out = []
    for n in range(ux.shape[0]):
        for j in range(ux.shape[1] - 1):
            du = np.array([ux[n, j + 1] - ux[n, j], uy[n, j + 1] - uy[n, j]])
            for m in range(vx.shape[1] - 1):
                dv = np.array([vx[n, m + 1] - vx[n, m], vy[n, m + 1] - vy[n, m]])
                rhs = np.array([vx[n, m] - ux[n, j], vy[n, m] - uy[n, j]])
                try:
                    s_, r_ = np.linalg.solve(np.column_stack([du, -dv]), rhs)
                except np.linalg.LinAlgError:
                    continue
                if -slack <= s_ <= 1.0 + slack and -slack <= r_ <= 1.0 + slack:
                    out.append((n, j, m, s_, r_))
    return out


@pytest.mark.parametrize("segments", [19, 20, 9])
def test_chunked_crossings_are_all_crossings(segments):
    """_crossings by chunks (from CHUNKED_PAIRS polyline pairs on) finds what every segment pair
    does (_all_crossings), in the same order, to the bit; and _all_crossings finds the
    crossings of a reference that solves each pair's 2x2 system."""
    from smoothpath.core.words.ccc_words import CHUNKED_PAIRS, CROSS_SLACK, _all_crossings, _crossings

    rng = np.random.default_rng(segments)
    # random walks that cross each other a few times, as the two-small-turn curves do

    def steps(n):
        return np.cumsum(rng.normal(0.0, 0.3, (n, segments + 1)), axis=-1)

    n = 300
    ux, uy, vx, vy = steps(n), steps(n), steps(n) + 0.5, steps(n)
    assert n >= CHUNKED_PAIRS
    mine, every = _crossings(ux, uy, vx, vy), _all_crossings(ux, uy, vx, vy)
    assert every[0].size > n
    for a, b in zip(mine, every):
        assert np.array_equal(a, b)
    n = 12
    ux, uy, vx, vy = steps(n), steps(n), steps(n) + 0.5, steps(n)
    ref = _solved_crossings(ux, uy, vx, vy, CROSS_SLACK)
    got = _crossings(ux, uy, vx, vy)
    assert n < CHUNKED_PAIRS and len(ref) > n
    assert [tuple(map(int, h[:3])) for h in ref] == list(zip(*(a.tolist() for a in got[:3])))
    np.testing.assert_allclose(np.array([h[3:] for h in ref]), np.column_stack(got[3:]), rtol=0, atol=1e-9)
