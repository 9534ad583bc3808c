"""The far-pose CSC fast path equals the grid-bracketing solver word by word."""

import math

import numpy as np
import pytest

import smoothpath.core.planners.two_pose as pl
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.fast_csc import FAR_FACTOR, csc_far_word

LEN_TOL = 1e-9  # normalised length
ANGLE_TOL = 1e-9  # rad


@pytest.mark.parametrize(
    "limits", [Limits(1.0, 1.0), Limits(1.0), Limits(1.0, 0.2, 0.1), Limits(1.0, None, 1.0)], ids=str
)
def test_fast_path_matches_the_grid_solver_on_far_pairs(limits):
    table = PoseTable(tune(limits))
    rng = np.random.default_rng(21)
    n = fallbacks = 0
    while n < 400:
        goal = (*rng.uniform(-40, 40, 2), rng.uniform(-math.pi, math.pi))
        p, th = pl._normalise((0.0, 0.0, 0.0), goal, 1.0)
        if abs(p) <= FAR_FACTOR * table.reach:
            continue
        n += 1
        ref = {c[1]: c for c in pl._csc_words(table, p, th, pl.CSC_WORDS)}
        assert set(ref) == set(pl.CSC_WORDS)  # one valid root for every word
        for w in pl.CSC_WORDS:
            fast = csc_far_word(table, p, th, w)
            if fast is None:
                fallbacks += 1
                continue
            assert abs(fast[0] - ref[w][0]) <= LEN_TOL
            for (ka, va), (kb, vb) in zip(fast[2], ref[w][2]):
                assert ka == kb and abs(va - vb) <= ANGLE_TOL
    # the fast path does the work, also where the root is across a wrap of t or q from the Dubins
    # arc (about 1.5% of the words, measured; it then restarts on the other side): at most 0.25%
    # of the words are left to the grid
    assert fallbacks <= 0.0025 * 4 * n


def test_planner_answer_unchanged_by_the_fast_path(monkeypatch):
    table = PoseTable(tune(Limits(1.0, 1.0)))
    rng = np.random.default_rng(4)
    pairs = [
        ((*rng.uniform(-20, 20, 2), rng.uniform(-3, 3)), (*rng.uniform(-20, 20, 2), rng.uniform(-3, 3)))
        for _ in range(60)
    ]
    fast = [pl.best_elements(table, a, b) for a, b in pairs]
    monkeypatch.setattr(pl, "csc_far_word", lambda *args: None)  # force the grid method
    slow = [pl.best_elements(table, a, b) for a, b in pairs]
    for f, s in zip(fast, slow):
        assert f[1] == s[1] and abs(f[0] - s[0]) <= 1e-9
