"""smoothpath.core.words.ccc_bounds: a target called out of reach has no CCC root within its length budget."""

import math

import numpy as np
import pytest

import smoothpath.core.words.ccc_bounds as bounds
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.planners.near import ccc_targets
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.words.fast_csc import FAR_FACTOR

TWO_PI = 2.0 * math.pi
# short transitions, the acceleration law binding (L1 = 1.70 and 2.08), long ones (L1 = 4.69, and
# 9.30 > 2 pi with the acceleration law: small turns of up to 2 pi, longer than L1 + 2 pi)
LIMITS = [
    Limits(1.0, 1.0),
    Limits(1.0, 2.0),
    Limits(1.0, 2.0, 3.0),
    Limits(1.0, 0.3),
    Limits(2.0, 3.0),
    Limits(1.0, 1.0, 2.0),
    Limits(1.0, None, 0.1),
]


def _end(table, d1, d2, d3):
    """End position of turns d1, -d2, d3 by PoseTable.chord (not the solver's chord_cs)."""

    def E(d, sign):
        ch, _, _ = table.chord(np.asarray(d, dtype=float))
        return ch * np.exp(0.5j * sign * np.asarray(d))

    return E(d1, 1) + np.exp(1j * d1) * E(d2, -1) + np.exp(1j * (d1 - d2)) * E(d3, 1)


def _triples(n, rng):
    """Random turn triples, half of them nearly aligned (d1 = d2 = d3 = x, every chord pointing at
    x/2: where the bound is tightest)."""
    m = n // 2
    d = rng.uniform(0.0, TWO_PI, (3, n - m))
    x = rng.uniform(0.0, TWO_PI, m)
    aligned = np.clip(x + rng.normal(0.0, 0.01, (3, m)), 0.0, TWO_PI)
    return np.concatenate([d, aligned], axis=1)


def _near_targets(table, n, seed, low):
    """n L R L targets within the near radius, heading sums over (-2 pi, 2 pi) (R L R words give
    B <= 0) and length budgets uniform in [low, 14] (normalised)."""
    rng = np.random.default_rng(seed)
    r = FAR_FACTOR * table.reach * np.sqrt(rng.uniform(0.0, 1.0, n))
    Q = r * np.exp(1j * rng.uniform(-math.pi, math.pi, n))
    return Q, rng.uniform(-TWO_PI, TWO_PI, n), rng.uniform(low, 14.0, n)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_a_built_path_is_never_out_of_reach_of_its_own_length(limits):
    table = PoseTable(tune(limits))
    d1, d2, d3 = _triples(100_000, np.random.default_rng(3))
    z = _end(table, d1, d2, d3)
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    # (R L R targets are mirrored into L R L ones by the solver: the same check)
    assert not bounds.out_of_reach(table, z, d1 - d2 + d3, length).any()
    assert not bounds.out_of_reach(table, z, d1 - d2 + d3 - TWO_PI, length).any()


def test_the_check_fails_without_its_margin(monkeypatch):
    """The margin is needed: without it, some built paths (of 20 000) come out 'out of reach'
    (measured: about 0.4 % of nearly aligned ones; none with a third of the margin)."""
    table = PoseTable(tune(Limits(1.0, 1.0)))
    G, C, margin = bounds.reach_tables(table)
    table.shared["ccc_reach_tables"] = {**bounds._tables(table), "all": (G, C, 0.0)}
    d1, d2, d3 = _triples(20_000, np.random.default_rng(4))
    z = _end(table, d1, d2, d3)
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    assert bounds.out_of_reach(table, z, d1 - d2 + d3, length).any()
    assert 0.0 < margin < 0.05


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_targets_out_of_reach_have_no_root_within_their_budget(limits):
    """Against every root the solver finds (no pruning), for near targets and random budgets."""
    table = PoseTable(tune(limits))
    Q, B, budget = _near_targets(table, 1500, 11, low=0.0)
    n = Q.size
    out = bounds.out_of_reach(table, Q, B, budget)
    t, d1, d2, d3 = ccc_targets(table, Q, B, np.maximum(1.0, np.abs(Q)))
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    bad = out[t] & (length <= budget[t])
    assert not bad.any(), (t[bad], length[bad], budget[t[bad]])
    assert t.size > n // 2  # roots enough to check against
    assert 0.2 < out.mean() < 1.0  # and the check does leave targets out
    assert not bounds.out_of_reach(table, Q, B, np.full(n, np.inf)).any()


@pytest.mark.parametrize("limits", LIMITS[:3] + LIMITS[4:-1], ids=str)
def test_a_built_path_is_in_reach_in_its_own_pattern(limits):
    """Turn triples of each pattern (small: d < L1, large: d >= L1, boundaries included) are never
    out of reach of their own length in their pattern's row."""
    table = PoseTable(tune(limits))
    L1 = table.L1
    rng = np.random.default_rng(5)
    n = 20_000
    for row, pattern in enumerate(bounds.PATTERNS):
        d = [rng.uniform(0.0, L1, n) if c == "s" else rng.uniform(L1, TWO_PI, n) for c in pattern]
        for x, c in zip(d, pattern):  # some turns right at the boundary
            x[: n // 10] = np.nextafter(L1, 0.0) if c == "s" else L1
            x[n // 10 : n // 5] = 0.0 if c == "s" else TWO_PI
            rng.shuffle(x)
        z = _end(table, *d)
        length = sum(table.turn_length(x) for x in d)
        masks = bounds.patterns_out_of_reach(table, z, d[0] - d[1] + d[2], length)
        assert not masks[row].any(), (pattern, int(masks[row].sum()))


@pytest.mark.parametrize("limits", LIMITS[:3] + LIMITS[4:-1], ids=str)
def test_a_budget_leaves_out_only_roots_longer_than_it(limits):
    """smoothpath.core.words.ccc_words.ccc_roots with budgets against it without: every root within its target's
    budget is still found, and some longer ones are not (the patterns were left out)."""
    from smoothpath.core.words.ccc_words import ccc_roots

    table = PoseTable(tune(limits))
    Q, B, budget = _near_targets(table, 1500, 21, low=2.0)
    scale = np.maximum(1.0, np.abs(Q))
    full = ccc_roots(table, Q, B, scale)
    cut = ccc_roots(table, Q, B, scale, budget)
    length = lambda roots: sum(table.turn_length(x) for x in roots[1:])  # noqa: E731
    lf, lc = length(full), length(cut)
    within = lf <= budget[full[0]]
    found = 0
    for t, a, b, ln in zip(full[0][within], full[1][within], full[2][within], lf[within]):
        hit = (cut[0] == t) & (np.abs(cut[1] - a) < 1e-9) & (np.abs(cut[2] - b) < 1e-9)
        assert hit.any(), (t, a, b, ln, budget[t])
        found += 1
    assert found > 100
    assert cut[0].size < full[0].size  # longer roots were left out
    assert np.sum(lc > budget[cut[0]]) < np.sum(lf > budget[full[0]])


def _joint_triples(table, n, rng):
    """:func:`_triples` and as many shorter ones (turns up to L1 + 2, most of them short): the
    budgets the joint bound's table covers (JOINT_MAX_BUDGET)."""
    short = rng.uniform(0.0, 1.0, (3, n)) ** 2 * (table.L1 + 2.0)
    return np.concatenate([_triples(n, rng), short], axis=1)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_a_built_path_is_never_jointly_out_of_reach_of_its_own_length(limits):
    table = PoseTable(tune(limits))
    d1, d2, d3 = _joint_triples(table, 100_000, np.random.default_rng(3))
    z = _end(table, d1, d2, d3)
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    assert np.sum(length <= bounds.JOINT_MAX_BUDGET) > 1000  # the table is consulted
    assert not bounds.joint_out_of_reach(table, z, d1 - d2 + d3, length).any()
    assert not bounds.joint_out_of_reach(table, z, d1 - d2 + d3 - TWO_PI, length).any()


def test_the_joint_check_fails_without_its_margin():
    """Without its margin, about 1.6 % of 200 000 built paths come out jointly out of reach
    (measured; none with a third of the margin)."""
    table = PoseTable(tune(Limits(1.0, 1.0)))
    d1, d2, d3 = _joint_triples(table, 20_000, np.random.default_rng(4))
    z = _end(table, d1, d2, d3)
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    H, margin, dl = bounds.joint_table(table)
    table.shared["ccc_joint_table"] = (H, 0.0, dl)
    assert bounds.joint_out_of_reach(table, z, d1 - d2 + d3, length).any()
    assert 0.0 < margin < 0.1


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_targets_jointly_out_of_reach_have_no_root_within_their_budget(limits):
    """Against every root the solver finds; the joint bound also leaves out targets the first
    bound keeps, and none with a budget above JOINT_MAX_BUDGET."""
    table = PoseTable(tune(limits))
    Q, B, budget = _near_targets(table, 1500, 11, low=0.0)
    out = bounds.joint_out_of_reach(table, Q, B, budget)
    t, d1, d2, d3 = ccc_targets(table, Q, B, np.maximum(1.0, np.abs(Q)))
    length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
    bad = out[t] & (length <= budget[t])
    assert not bad.any(), (t[bad], length[bad], budget[t[bad]])
    assert t.size > Q.size // 2
    assert (out & ~bounds.out_of_reach(table, Q, B, budget)).sum() > 10
    assert not out[budget > bounds.JOINT_MAX_BUDGET].any()
    assert not bounds.joint_out_of_reach(table, Q, B, np.full(Q.size, np.inf)).any()
