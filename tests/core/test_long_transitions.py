"""Tunings whose full transition is long: refused past MAX_TRANSITION_RADII, and planned with
bounded tables and temporaries up to it.

Past about 110 turning radii under an acceleration bound (1400 under a rate bound) the near
poses' turn tables no longer hold every goal to 1e-9, and before the near solver's tables
and grids were bounded a tuning of 1e-4 (normalised rate) took 19 s and 8.5 GB for one near
/plan; these tests would fail on either.
"""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from smoothpath.core.batch_answer import batch_answer
from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.batch import solve_batch
from smoothpath.core.shapes.tuning import MAX_TRANSITION_RADII, Limits, tune
from smoothpath.core.words import ccc_bounds, ccc_words

#: (limits, family, the field named): transitions longer than the bound, each bound binding.
TOO_LONG = [
    (Limits(1.0, 0.02), "bump", "limits.max_curvature_rate"),
    (Limits(2.0, 0.02 * 4.0), "bump", "limits.max_curvature_rate"),  # the same, at k_max = 2
    (Limits(1.0, None, 0.003), "bump", "limits.max_curvature_accel"),
    (Limits(1.0, 1.0, 1e-4), "bump", "limits.max_curvature_accel"),
    (Limits(1.0, 0.01, 10.0), "bump", "limits.max_curvature_rate"),
    (Limits(1.0, 0.01), "ramp", "limits.max_curvature_rate"),
    (Limits(1.0, 1.0, 1e-4), "ramp", "limits.max_curvature_accel"),
    (Limits(1.0, 1e-9), "bump", "limits.max_curvature_rate"),
]
#: Just inside the bound: a rate bound alone and an acceleration bound alone (c auto).
AT_THE_BOUND = [Limits(1.0, 0.0285), Limits(1.0, None, 0.0036)]


@pytest.mark.parametrize(("limits", "family", "field"), TOO_LONG, ids=str)
def test_a_transition_longer_than_the_bound_is_refused_naming_its_bound(limits, family, field):
    with pytest.raises(InvalidInput) as err:
        tune(limits, "auto", family)
    assert err.value.field == field
    assert "turning radii long" in str(err.value) and f"at most {MAX_TRANSITION_RADII:g}" in str(err.value)


@pytest.mark.parametrize("limits", AT_THE_BOUND, ids=str)
def test_a_transition_at_the_bound_is_accepted(limits):
    tuning = tune(limits, "auto")
    assert 0.9 * MAX_TRANSITION_RADII < tuning.length_hat(1.0) <= MAX_TRANSITION_RADII


def _near_queries(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    d = rng.choice([0.0, 0.5, 3.0, 10.0], n)[:, None]
    starts = np.c_[np.zeros((n, 2)), rng.uniform(-3.1, 3.1, n)]
    goals = np.c_[rng.uniform(-1.0, 1.0, (n, 2)) * d, rng.uniform(-3.1, 3.1, n)]
    return starts, goals


@pytest.mark.parametrize("limits", AT_THE_BOUND, ids=str)
def test_near_poses_at_the_bound_are_planned_to_the_goal_with_bounded_tables(limits):
    """300 near queries (goal within 10 radii, a tenth of them on the start) at a tuning just
    inside the bound: every one answered and re-integrated to the goal; the near solver's tables
    and grids hold the turns up to 2 pi only (and at most their node caps), and the solve's
    temporaries peak below 120 MB (without the chunks of targets, seeds and crossings, over 350)."""
    table = PoseTable(tune(limits, "auto"))
    starts, goals = _near_queries(300, 7)
    solve_batch(table, starts[:4], goals[:4])  # the tables built
    tracemalloc.start()
    try:
        res = solve_batch(table, starts, goals)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 120e6, peak
    ans = batch_answer(table, starts, goals, res, None, (limits.max_curvature_rate is not None, True))
    assert not ans.errors and not ans.failed and ans.ok.all()
    assert float(np.max(ans.checks["end_position_error"])) <= 1e-9 * max(1.0, float(np.max(ans.length)))
    assert float(np.max(ans.checks["end_heading_error"])) <= 1e-9
    longest = table.turn_length_scalar(2 * math.pi)
    assert longest < 2 * table.L1  # transitions longer than 2 pi: the turns' range is the 2 pi turn's
    G = ccc_bounds.reach_tables(table)[0]
    assert G.shape[1] <= min(ccc_bounds.MAX_LENGTH_NODES, math.ceil(longest / ccc_bounds.DL)) + 2
    assert (
        ccc_words.grid_nodes(table) <= min(ccc_words.MAX_GRID, 2 * math.ceil(0.5 * longest / ccc_words.GRID_STEP)) + 6
    )


def test_long_turns_take_fewer_length_nodes_with_the_same_bound():
    """A table whose turns are longer than MAX_LENGTH_NODES DL (an acceleration bound at the
    limit) takes its nodes further apart, and a built path is still never out of reach of its
    own length (the margin grows with the step)."""
    table = PoseTable(tune(Limits(1.0, None, 0.0036), "auto"))
    tables = ccc_bounds._tables(table)
    assert tables["dl"] > ccc_bounds.DL and tables["all"][0].shape[1] <= ccc_bounds.MAX_LENGTH_NODES + 2
    rng = np.random.default_rng(5)
    d1, d2, d3 = rng.uniform(0.0, 2 * math.pi, (3, 20_000))

    def E(d, sign):  # a turn's end by PoseTable.chord (not the solver's chord_cs)
        return table.chord(d)[0] * np.exp(0.5j * sign * d)

    z = E(d1, 1) + np.exp(1j * d1) * E(d2, -1) + np.exp(1j * (d1 - d2)) * E(d3, 1)
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    assert not ccc_bounds.out_of_reach(table, z, d1 - d2 + d3, length).any()
