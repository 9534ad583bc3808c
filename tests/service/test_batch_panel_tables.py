"""The panel tables of a batch's transitions (service.batch_samples.panel_tables): the rises of a
small heading change by the power series of the rule's edge moments, the others by a cos and sin
at every node; both against the rule's sums written out here."""

from __future__ import annotations

import numpy as np
import pytest

from smoothpath.core.geometry.pose_table import EDGE_MOMENTS
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.service import batch_samples
from smoothpath.service.batch_samples import (
    MIN_UNIFORM_PANELS,
    PANEL_GRADED_LEVELS,
    PANEL_NODES,
    PANEL_TURN,
    SERIES_PANEL_BETA,
    panel_tables,
)


@pytest.fixture(scope="module")
def heading():
    return PoseTableCache().get(tune(Limits(1.0, 1.0), "auto", "bump")).heading


def _rule_sums(heading, k0: float, k1: float, L: float) -> tuple[np.ndarray, np.ndarray]:
    """(edges in m, cumulative displacements) of one transition by the rule itself: at every node
    w L exp(i (k0 L v + (k1 - k0) L H(v))), summed panel by panel."""
    n = max(MIN_UNIFORM_PANELS, int(np.ceil((abs(k0) + abs(k1)) * L / PANEL_TURN)))
    e01, v, w, H = heading.at_nodes(n, PANEL_GRADED_LEVELS, PANEL_NODES)
    z = (w * L * np.exp(1j * (k0 * L * v + (k1 - k0) * L * H))).sum(axis=1)
    return e01 * L, np.concatenate([[0j], np.cumsum(z)])


def test_edge_moments_are_the_rules_integrals_of_powers_of_h(heading):
    e01, v, w, H = heading.at_nodes(MIN_UNIFORM_PANELS, PANEL_GRADED_LEVELS, PANEL_NODES)
    S = heading.edge_moments(MIN_UNIFORM_PANELS, PANEL_GRADED_LEVELS, PANEL_NODES)
    assert S.shape == (EDGE_MOMENTS + 1, e01.size) and not S.flags.writeable
    assert S is heading.edge_moments(MIN_UNIFORM_PANELS, PANEL_GRADED_LEVELS, PANEL_NODES)  # cached
    assert np.allclose(S[0], e01, rtol=0, atol=1e-15)  # the integral of 1 up to each edge
    for m in (1, 2, 7):
        ref = np.concatenate([[0.0], np.cumsum((w * (H - 0.25) ** m).sum(axis=1))])
        assert np.allclose(S[m], ref, rtol=1e-14, atol=1e-17)
    assert np.abs(H - 0.25).max() <= 0.25 + 1e-15  # a rise's H in [0, 1/2]: the series' terms shrink


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_rises_and_falls_by_the_series_are_the_rule_sums(heading, sign, monkeypatch):
    """Rises 0 -> a and falls a -> 0 (mirrored and run backwards from the rises) with heading
    changes from 1e-9 to SERIES_PANEL_BETA by the series, a few just past it and a dip (k0 and k1
    both non-zero) by the nodes: every edge's displacement the rule's to 2e-15 of the length."""
    calls = []
    series = batch_samples._rise_cums
    monkeypatch.setattr(batch_samples, "_rise_cums", lambda *a: calls.append(a[1].size) or series(*a))
    rng = np.random.default_rng(5 if sign > 0 else 6)
    L = rng.uniform(0.2, 3.0, 60)
    beta = np.concatenate([[1e-9, 1e-4, SERIES_PANEL_BETA], rng.uniform(0.0, SERIES_PANEL_BETA, 45)])
    beta = np.concatenate([beta, SERIES_PANEL_BETA * (1 + rng.uniform(1e-6, 0.5, 60 - beta.size))])
    a = sign * beta / L
    k0 = np.concatenate([np.zeros(60), a, [0.7 * sign]])
    k1 = np.concatenate([a, np.zeros(60), [-0.4 * sign]])
    Ls = np.concatenate([L, L, [1.3]])
    got = panel_tables(heading, k0, k1, Ls)
    assert sum(calls) == 48  # the rises up to SERIES_PANEL_BETA (their falls share them)
    for t in range(Ls.size):
        edges, cum = _rule_sums(heading, float(k0[t]), float(k1[t]), float(Ls[t]))
        mine = slice(got.start[t], got.start[t + 1])
        assert np.array_equal(got.edge[mine], edges)
        assert np.abs(got.cum[mine] - cum).max() <= 2e-15 * Ls[t], (t, k0[t], k1[t], Ls[t])
