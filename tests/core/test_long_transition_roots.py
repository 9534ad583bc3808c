"""Near poses of tunings with long transitions: the shortest path is found both ways along it, and
it is never longer than the independent reference (tests/reference).

Driven backwards, a path from A to B is a path from B' = (B, its heading + pi) to A' = (A, its
heading + pi) of the same length: its curvature changes sign (L and R swap) and its turns come in
the reverse order, and the bump's and the ramp's transitions are symmetric in s.  So the planner's
shortest paths of (A, B) and of (B', A') have the same length, to round-off, when both are the
shortest; a pair whose lengths differ has a root that one of the two searches missed.

Where transitions are long (here L1 from 4 to 33 turning radii) the sss box of core.words.ccc_small
has more cells, each turning more: 6 seeds per chart lost the minimum of the shortest root, the
tiny-turn charts' rows (EDGE_LENGTH) did not reach a tiny turn (under an acceleration bound one of
0.072 rad is 1.5 long at L1 = 4.2), a cell's residual next to a root exceeded the seed thresholds,
and a seed whose residual stopped at round-off above DONE (3.5e-14 next to a target of 0.27) was
dropped as stalled: up to 171 pairs of 3000 differed (by up to 80 %), and 11 of 400 near answers
at L1 = 22 were longer than the reference (by up to 55 %).  Each test below but the default
tuning's fails without those four changes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference.compare import REL_TOL, Reference, near_disc_pairs

import smoothpath.core.words.ccc_small as ccc_small
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.planners.batch import _normalise, solve_batch
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.fast_csc import FAR_FACTOR

SYMMETRY_TOL = 1e-9  # relative: the two ways' lengths
PAIRS = 300
#: (limits, c, family) of full transitions 22, 33, 20 and 39 turning radii long, and one of the
#: default's 1.4 (its box is not capped: the same both ways before the change too).
TUNINGS = [
    (Limits(1.0, 1.0, 0.5), 8.0, "bump"),
    (Limits(1.0, 0.05), 0.5, "bump"),
    (Limits(1.0, 0.05, 0.5), "auto", "ramp"),
    (Limits(1.0, 0.1), 2.5, "bump"),
    (Limits(1.0, 1.0), "auto", "bump"),
]
_TABLES = PoseTableCache()


def _table(limits: Limits, c, family: str) -> PoseTable:
    return _TABLES.get(tune(limits, c, family))


def _lengths(table: PoseTable, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
    res = solve_batch(table, starts, goals)
    out = res.length.copy()
    for i in np.flatnonzero(~res.vector):
        got = res.elements(int(i))
        out[i] = got[0] if isinstance(got, tuple) else np.inf
    return out


def _near_pairs(table: PoseTable, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """n seeded near pairs: the goal in the disc of the near solver (FAR_FACTOR reaches)."""
    return near_disc_pairs(FAR_FACTOR * table.reach, n, seed)


def _backwards(starts: np.ndarray, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    turn = np.array([0.0, 0.0, math.pi])
    return goals + turn, starts + turn


@pytest.mark.parametrize(("limits", "c", "family"), TUNINGS, ids=str)
def test_the_shortest_path_is_as_long_both_ways_along_it(limits, c, family):
    table = _table(limits, c, family)
    starts, goals = _near_pairs(table, PAIRS, 31)
    there = _lengths(table, starts, goals)
    back = _lengths(table, *_backwards(starts, goals))
    assert np.isfinite(there).all() and np.isfinite(back).all()
    rel = np.abs(there - back) / np.minimum(there, back)
    worst = np.argsort(rel)[::-1][:3]
    assert rel.max() <= SYMMETRY_TOL, [(starts[i].tolist(), goals[i].tolist(), there[i], back[i]) for i in worst]


#: (limits, c, start, goal) of near pairs whose shortest root was found only one way: tiny first and
#: third turns (0.015 and 0.072 rad) under an acceleration bound, longer than the tiny-turn rows
#: (L1 = 4.2); a tiny third turn whose cell's residual was at the seed threshold (L1 = 6.8).
ONE_WAY_PAIRS = [
    (
        Limits(1.0, 1.0, 0.5),
        "auto",
        [0.0, 0.0, -2.7113804757284816],
        [-0.7314419080404827, -0.4476536239235208, 1.0588868341054178],
    ),
    (
        Limits(1.0, 1.0, 0.5),
        2.5,
        [0.0, 0.0, 2.9759605761630024],
        [-0.7114943454208742, -0.10835750951025501, -1.7935234638983661],
    ),
]


@pytest.mark.parametrize(("limits", "c", "start", "goal"), ONE_WAY_PAIRS, ids=["L1=4.2", "L1=6.8"])
def test_pairs_whose_shortest_root_was_found_one_way(limits, c, start, goal):
    table = _table(limits, c, "bump")
    starts, goals = np.array([start]), np.array([goal])
    there = _lengths(table, starts, goals)[0]
    back = _lengths(table, *_backwards(starts, goals))[0]
    assert there == pytest.approx(back, rel=SYMMETRY_TOL)


#: Near pairs (start, goal) at limits 1, 1, 0.5 and c = 8 (L1 = 22) whose answer was longer than the
#: reference's best path (by 0.01 % to 33 %).
REFERENCE_PAIRS = [
    ([0.0, 0.0, 2.906928], [-12.536879, 25.529691, 2.469674]),
    ([0.0, 0.0, -1.882214], [-8.30555, 5.251418, 0.615469]),
    ([0.0, 0.0, 1.45272], [-2.975282, 4.464894, -1.965433]),
    ([0.0, 0.0, -0.246797], [-8.41076, 4.66122, -0.185676]),
    ([0.0, 0.0, -3.049484], [-2.136694, 5.334911, -1.097285]),
    ([0.0, 0.0, 2.27272], [12.185341, 19.870452, 1.436765]),
    ([0.0, 0.0, 2.546772], [16.922749, -10.614151, 0.284663]),
    ([0.0, 0.0, 2.397947], [-10.885139, -1.088172, 3.064362]),
    ([0.0, 0.0, 1.528777], [-13.90811, 17.906101, 2.954192]),
    ([0.0, 0.0, -2.068451], [0.476335, -5.14658, 0.403021]),
    ([0.0, 0.0, 0.160221], [-19.372163, -5.495855, 2.014737]),
]


def test_near_answers_of_long_transitions_are_not_longer_than_the_reference():
    tuning = tune(Limits(1.0, 1.0, 0.5), 8.0)
    table = _TABLES.get(tuning)
    starts = np.array([s for s, _ in REFERENCE_PAIRS])
    goals = np.array([g for _, g in REFERENCE_PAIRS])
    batch = _lengths(table, starts, goals)
    single = np.array([plan_two_pose(table, s, g).path.length for s, g in zip(starts, goals)])
    np.testing.assert_allclose(single, batch, rtol=1e-12)
    best, _, _ = Reference(tuning).best(starts, goals, budget=batch / (1.0 + REL_TOL))
    longer = np.flatnonzero(batch > best * (1.0 + REL_TOL))
    assert longer.size == 0, [(REFERENCE_PAIRS[i], batch[i], best[i]) for i in longer]


def test_a_seed_that_converged_to_round_off_is_kept():
    """The sss root (5.18598, 3.3647, 0.08094) of an R L R target 0.27 from its start (limits 1, 1,
    0.5, c = 8): Newton from the box's seed next to it reaches a residual of 3.5e-14 in three steps
    and stays there (above DONE, whose scale is max(1, |p|) = 1, below ROOT_TOL): a root, not a
    seed that stalls."""
    table = _table(Limits(1.0, 1.0, 0.5), 8.0, "bump")
    goal = np.array([[0.0, 0.0, -1.3367165957038447 + math.pi]])
    start = np.array([[0.15369081485474, 0.22406456667676178, 0.5655046896086979 + math.pi]])
    p, th = _normalise(start, goal, 1.0)
    q, b = np.conj(p).astype(complex), -th  # R L R: the mirrored L R L target
    lf = np.array([[23.48309652], [6.53266181]])  # the free turns' lengths (d2, d3) at the seed
    dep = np.array([0])
    box = ccc_small.BOX_LENGTH * table.L1
    d, ok = ccc_small.solve_lengths(table, q, b, lf, dep, np.maximum(1.0, np.abs(q)), box=box)
    assert bool(ok[0])
    np.testing.assert_allclose(d[:, 0], [5.18598, 3.3647, 0.08094], atol=1e-5)
