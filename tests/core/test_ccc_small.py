"""Tiny turns of the zero-junction CCC words: the length variable (core.geometry.turn_model), the sss
pattern in lengths (core.words.ccc_small), and built paths with tiny turns found by core.words.ccc_words."""

import math

import numpy as np
import pytest

import smoothpath.core.words.ccc_small as ccc_small
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn_model import L_FLOOR, ends_dl
from smoothpath.core.geometry.turn_model import turn_of_length as d_of_l
from smoothpath.core.geometry.turn_model import turn_slope as dd_dl
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.ccc_newton import ccc_pos
from smoothpath.core.words.ccc_words import ccc_roots

TWO_PI = 2.0 * math.pi
LEN_TOL = 1e-9  # normalised length
SLOPE_TOL = 1e-6  # dE/dl against central differences (step 1e-7)
# L1 = 1.57 and 1.41 (the rate law), 2.22 and 2.08 (the acceleration law binds), 1.0 (no rate bound)
TUNINGS = [
    (Limits(1.0, 1.0), 1.0),
    (Limits(1.0, 1.0), "auto"),
    (Limits(1.0, 1.0, 2.0), 1.0),
    (Limits(1.0, None, 2.0), "auto"),
    (Limits(1.0), 1.0),
]


@pytest.mark.parametrize("limits, c", TUNINGS, ids=str)
def test_length_is_the_inverse_of_the_turn_length(limits, c):
    table = PoseTable(tune(limits, c))
    l = np.concatenate([[0.0, 1e-12, 1e-6], np.linspace(1e-3, table.L1 + TWO_PI - 1e-3, 500)])
    np.testing.assert_allclose(table.turn_length(d_of_l(table, l)), l, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("limits, c", TUNINGS, ids=str)
def test_a_turns_end_is_smooth_in_its_length_with_slope_one_at_zero(limits, c):
    """dE/dl from core.geometry.turn_model: central differences agree (away from the kink at l = 2 L1), and
    at l = 0 the slope is 1 (a turn of length 0 goes straight on), where dE/dd is infinite."""
    table = PoseTable(tune(limits, c))
    l = np.concatenate([np.geomspace(1e-6, 0.3, 20), np.linspace(0.3, table.L1 + 6.0, 40)])
    l = l[np.abs(l - 2.0 * table.L1) > 1e-3]
    h = 1e-7
    _, E, slope = ends_dl(table, l)
    _, Ep, _ = ends_dl(table, l + h)
    _, Em, _ = ends_dl(table, l - h)
    assert np.abs((Ep - Em) / (2 * h) - slope).max() <= SLOPE_TOL
    _, _, s0 = ends_dl(table, np.array([0.0, 0.5 * L_FLOOR]))
    np.testing.assert_allclose(s0, 1.0, atol=1e-9)
    assert np.all(dd_dl(table, np.array([0.0, 0.5])) > 0.0)


def _built(table, pattern, n, rng):
    """n turn triples: t tiny (length uniform in [0, 0.3]), s small, L large."""
    L1 = table.L1
    out = []
    for ch in pattern:
        if ch == "t":
            out.append(d_of_l(table, rng.uniform(0.0, 0.3, n)))
        elif ch == "s":
            out.append(rng.uniform(0.05, 0.95, n) * L1)
        else:
            out.append(rng.uniform(L1 + 0.01, TWO_PI - 0.01, n))
    return np.array(out)


def _not_found(table, pattern, n=300):
    d = _built(table, pattern, n, np.random.default_rng([18] + [ord(ch) for ch in pattern]))
    z, _ = ccc_pos(table, d[0], d[1], d[2])
    t, r1, r2, r3 = ccc_roots(table, z, d[0] - d[1] + d[2], np.maximum(1.0, np.abs(z)))
    length = table.turn_length(r1) + table.turn_length(r2) + table.turn_length(r3)
    best = np.full(n, np.inf)
    np.minimum.at(best, t, length)
    built = table.turn_length(d[0]) + table.turn_length(d[1]) + table.turn_length(d[2])
    return np.flatnonzero(best > built + LEN_TOL), d


@pytest.mark.parametrize("limits, c", TUNINGS, ids=str)
@pytest.mark.parametrize(
    "pattern", ["tst", "stt", "tts", "sst", "tss", "sts", "tLt", "tLL", "LtL", "LLt", "Ltt", "ttL"]
)
def test_built_paths_with_tiny_turns_are_found_or_beaten(limits, c, pattern):
    """300 paths per pattern and tuning, each with one or two tiny turns (the path of issue 18 is a
    tLt): the roots found include one no longer than the built path.

    Measured: 1 of the 18 000 not found (tLt at L1 = 1.41, turns 7.6e-5, -3.068, 0.0128), one of
    two roots 0.3 % apart in length where the curves of the sLs pattern nearly touch; the other,
    longer, is found."""
    table = PoseTable(tune(limits, c))
    missed, d = _not_found(table, pattern)
    assert missed.size <= 1, f"{pattern}: {missed.size} of 300 not found, e.g. {d[:, missed[:3]].T.tolist()}"


def test_the_sss_roots_keep_their_tiny_turns_to_the_bit():
    """A root's tiny turn comes from its own length, not from the heading sum B - d1 + d2 (whose
    round-off, ~1e-15 rad, would move the end of a turn of 1e-11 rad by ~1e-8)."""
    table = PoseTable(tune(Limits(1.0, 1.0, 2.0), 1.0))
    d = np.array([[0.7], [1.3], [2e-11]])
    z, _ = ccc_pos(table, d[0], d[1], d[2])
    B = d[0] - d[1] + d[2]
    t, r1, r2, r3 = ccc_roots(table, z, B, np.array([1.0]))
    hit = (np.abs(r1 - d[0, 0]) < 1e-8) & (np.abs(r2 - d[1, 0]) < 1e-8) & (r3 < 1e-9)
    assert hit.any(), list(zip(r1, r2, r3))
    assert r3[hit][0] == pytest.approx(2e-11, rel=1e-6)


@pytest.mark.parametrize("limits, c", TUNINGS[::2], ids=str)
def test_solve_lengths_converges_from_the_box_seeds_with_any_dependent_turn(limits, c):
    """Newton in two free lengths with each of the three turns dependent: from a seed half a cell
    off, each built sss root (two of its turns tiny) is reached to 1e-12."""
    table = PoseTable(tune(limits, c))
    rng = np.random.default_rng(2)
    n = 50
    l = np.stack([rng.uniform(0.0, 0.3, n), rng.uniform(0.5, 1.8, n) * table.L1, rng.uniform(0.0, 0.3, n)])
    l = np.roll(l, rng.integers(0, 3), axis=0)
    d = d_of_l(table, l)
    z, _ = ccc_pos(table, d[0], d[1], d[2])
    B = d[0] - d[1] + d[2]
    dep = np.argmax(d, axis=0)
    free = np.take_along_axis(l, ccc_small._FREE[dep].T, axis=0)
    seed = free + rng.uniform(-0.5, 0.5, free.shape) * ccc_small._box(table)["h"]
    got, ok = ccc_small.solve_lengths(table, z, B, np.maximum(seed, 0.0), dep, np.maximum(1.0, np.abs(z)))
    assert ok.mean() > 0.9
    zz, _ = ccc_pos(table, got[0, ok], got[1, ok], got[2, ok])
    assert np.abs(zz - z[ok]).max() <= 1e-12


def test_a_tiny_first_turn_next_to_a_small_third_one_near_its_kink_is_found():
    """L R L with turns 1.1e-8, -3.750, 1.924 (lengths 0.007, 5.83, 4.05: the third just below the
    kink at 2 L1 = 4.16): the curves of the sLs pattern cross the tiny turn's tangent behind its
    polyline's first node (a chord's sagitta), and the root was missed (10.54 answered)."""
    from smoothpath.core.planners.two_pose import best_elements

    table = PoseTable(tune(Limits(1.0, 1.0, 2.0), "auto"))
    start = (2.7798613306284725, 0.23887428681383227, -0.7904293681050425)
    goal = (-1.1533124822562681, 0.8452123029722021, -2.6160851144165695)
    length, word, elems = best_elements(table, start, goal)
    assert word == "LRL" and length == pytest.approx(9.890852817922, abs=1e-9)
    assert abs(elems[0][1]) < 1e-7
