"""smoothpath.core.words.ccc_occupancy: a target shown unreachable by three small turns has no sss root."""

import math

import numpy as np
import pytest

import smoothpath.core.words.ccc_occupancy as occupancy
import smoothpath.core.words.ccc_small as ccc_small
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words import ccc_newton
from smoothpath.core.words.fast_csc import FAR_FACTOR

TWO_PI = 2.0 * math.pi
#: Tunings (L1 = 1.41, 0.70, 1.70, 1.88, 1.00; 2.08 and 2.94 with the acceleration law binding).
LIMITS = [
    Limits(1.0, 1.0),
    Limits(1.0, 2.0),
    Limits(1.0, 2.0, 3.0),
    Limits(2.0, 3.0),
    Limits(1.0),
    Limits(1.0, 1.0, 2.0),
    Limits(1.0, 1.0, 1.0),
]


def _small_paths(table, n, seed):
    """End positions and heading sums of n paths of three turns up to 1.25 L1 (past the sss box's
    1.125 L1), some of them zero or at the bounds."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(0.0, 1.25 * table.L1, (3, n))
    d[:, : n // 50] = 0.0
    d[0, n // 50 : n // 25] = 1.25 * table.L1
    z, _ = ccc_newton.ccc_pos(table, d[0], d[1], d[2])
    return z, d[0] - d[1] + d[2]


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_a_path_of_three_small_turns_is_never_unreachable(limits):
    table = PoseTable(tune(limits))
    z, B = _small_paths(table, 200_000, 3)
    assert not occupancy.sss_unreachable(table, z, B).any()
    assert not occupancy.sss_unreachable(table, z, B - TWO_PI).any()  # R L R words: B <= 0


def test_the_map_needs_its_widening():
    """The nodes' own voxels miss some of the paths (about 1 % of them, measured)."""
    table = PoseTable(tune(Limits(1.0, 1.0)))
    z, B = _small_paths(table, 50_000, 4)
    table.shared["ccc_prefix_map"] = occupancy._build(table, widen=False)
    assert occupancy.sss_unreachable(table, z, B).any()
    assert occupancy._build(table)["sss"]["widen"] >= (1, 1)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_no_sss_root_the_box_finds_is_in_an_unreachable_target(limits):
    """Near targets (random headings): every root of the sss pattern (core.words.ccc_small) belongs to a
    target the map keeps, and the map leaves most of the others out."""
    table = PoseTable(tune(limits))
    rng = np.random.default_rng(5)
    n = 3000
    r = FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
    Q = r * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    B = rng.uniform(-TWO_PI, TWO_PI, n)
    out = occupancy.sss_unreachable(table, Q, B)
    with np.errstate(all="ignore"):
        roots = ccc_small.three_small(table, Q, B, np.maximum(1.0, np.abs(Q)))
    t = np.concatenate([x[0] for x in roots])
    assert t.size > 20
    assert not out[t].any()
    # (measured: 84-99 % left out up to L1 = 2.1; 65 % at L1 = 2.94, where small turns reach most of
    # the near disc)
    assert out.mean() > (0.8 if table.L1 < 2.5 else 0.6)
