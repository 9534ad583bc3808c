"""smoothpath.core.geometry.ramp_table: the ramp's turn model against direct evaluation and real paths.

References: the table's own direct evaluation (``cs_direct``, no interpolation), the
reference quadrature of core.ramp_quadrature (``ramp_endpose``: from beta alone), finite
differences, and the end poses of Paths re-integrated by core.path.reintegrate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoothpath.core.geometry.path import Path, reintegrate, true_maxima
from smoothpath.core.geometry.ramp_table import RampPoseTable
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.geometry.turn import turn_pieces
from smoothpath.core.shapes.ramp_quadrature import ramp_endpose
from smoothpath.core.shapes.tuning import Limits, tune

SEED = 5
#: Ramp tunings: the plateau binding (rho = 10), the clothoid (no rho), no plateau (rho = 1,
#: rho only), a long transition with a tiny ramp, and a short one (k_max = 2).
LIMITS = [
    Limits(1.0, 1.0, 10.0),
    Limits(1.0, 1.0),
    Limits(1.0, 1.0, 1.0),
    Limits(1.0, None, 1.0),
    Limits(1.0, 0.2, 100.0),
    Limits(2.0, 5.0, 30.0),
    Limits(1.0),
]
#: |table - direct| of C and S, and of the chord (dimensionless, normalised).
CS_TOL = 2e-14
#: Finite-difference step (rad) and agreement of the derivatives (dimensionless).
FD_STEP = 1e-6
FD_TOL = 2e-8
#: End poses of turns: chord vs the re-integrated Path (normalised length).
POSE_TOL = 1e-13


def _table(limits) -> RampPoseTable:
    return RampPoseTable(tune(limits, family="ramp"))


def _deltas(table, n=4000):
    rng = np.random.default_rng(SEED)
    d = rng.uniform(0.0, table.L1, n)
    if table.plateau:  # both sides of the switch, closely
        d = np.concatenate([d, table.d_s * (1.0 + np.array([-1e-9, -1e-13, 0.0, 1e-13, 1e-9]))])
    return d[(d > 0.0) & (d < table.L1)]


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_interpolated_cs_matches_direct_evaluation(limits):
    table = _table(limits)
    d = _deltas(table)
    C, S = table.cs(d)
    Cd, Sd = table.cs_direct(d)
    assert np.abs(C - Cd).max() < CS_TOL and np.abs(S - Sd).max() < CS_TOL
    chord, _ = table._small_chord(d)
    L, _ = table.small_law(d)
    np.testing.assert_allclose(chord, 2.0 * L * Cd, rtol=0, atol=4 * CS_TOL)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_derivatives_match_finite_differences(limits):
    table = _table(limits)
    d = _deltas(table, 800)
    d = d[(d > 10 * FD_STEP) & (d < table.L1 - 10 * FD_STEP)]
    if table.plateau:  # not across the switch, where the slope of C jumps
        d = d[np.abs(d - table.d_s) > 10 * FD_STEP]
    _, dC, _, dS = table.cs_with_derivs(d)
    Cp, Sp = table.cs_direct(d + FD_STEP)
    Cm, Sm = table.cs_direct(d - FD_STEP)
    assert np.abs(dC - (Cp - Cm) / (2 * FD_STEP)).max() < FD_TOL
    assert np.abs(dS - (Sp - Sm) / (2 * FD_STEP)).max() < FD_TOL
    d = d[d > 1e-3]  # (the chord grows like d^(1/3) or d^(1/2) at 0)
    e = np.exp(0.5j * d)
    c, dc = table.chord_cs(d, e.real, e.imag)
    cp, _, _ = table.chord(d + FD_STEP)
    cm, _, _ = table.chord(d - FD_STEP)
    assert (np.abs(dc - (cp - cm) / (2 * FD_STEP)) / np.maximum(1.0, np.abs(dc))).max() < FD_TOL * 10
    for x in d[:50]:  # the scalar branch: the same values
        cs, dcs = table.chord_scalar(float(x))
        assert cs == pytest.approx(float(table.chord(np.array([x]))[0][0]), abs=1e-15)
        assert dcs == pytest.approx(float(table.chord(np.array([x]))[1][0]), rel=1e-12)


@pytest.mark.parametrize("limits", LIMITS[:3], ids=str)
def test_small_turns_are_rises_and_falls_of_the_reference_ramp(limits):
    """The rise of a small turn is the ramp 0 -> A over L with r = min(r0, L/2), integrated by the
    reference rule: the table's rise displacement and chord agree with it."""
    table = _table(limits)
    for d in _deltas(table, 40):
        g = table.turn(float(d))
        r = min(table.r0, 0.5 * g.transition)
        x, y, h = ramp_endpose(table.shape, 0.0, g.peak, g.transition, r)
        assert abs(complex(x, y) - g.rise) < POSE_TOL
        assert h == pytest.approx(0.5 * d, rel=1e-14)
        assert g.length == pytest.approx(2.0 * g.transition, rel=1e-15)
        assert g.peak * g.transition == pytest.approx(d, rel=1e-14)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_turn_chords_are_the_end_poses_of_real_paths(limits):
    tuning = tune(limits, family="ramp")
    table = PoseTableCache().get(tuning)
    k = tuning.k_max
    rng = np.random.default_rng(SEED + 1)
    angles = list(rng.uniform(-2 * math.pi, 2 * math.pi, 30)) + [1e-9, -1e-5, table.L1, 0.5 * table.L1]
    for a in angles:
        pieces, info = turn_pieces(table, a, k)
        path = Path(pieces, heading_table=table.heading)
        assert all(g.kind in ("ramp", "arc") for g in path.segments)
        x, y, th = reintegrate(path)
        ch, _, length = table.chord(np.array([abs(a)]))
        end = ch[0] / k * complex(math.cos(0.5 * a), math.sin(0.5 * a))
        assert abs(complex(x, y) - end) < POSE_TOL * max(1.0, 1.0 / k)
        assert abs(complex(*path.end[:2]) - end) < POSE_TOL * max(1.0, 1.0 / k)
        assert th == pytest.approx(a, abs=1e-14)
        assert path.length == pytest.approx(length[0] / k, rel=1e-14)
        m = true_maxima(path)
        assert m["curvature"] <= k * (1 + 1e-12)
        assert m["curvature_rate"] <= tuning.max_curvature_rate * (1 + 1e-12)
        assert m["curvature_accel"] <= tuning.max_curvature_accel * (1 + 1e-12)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_length_variable_inverts_the_turn_length(limits):
    table = _table(limits)
    rng = np.random.default_rng(SEED + 2)
    d = np.concatenate([rng.uniform(0.0, 2 * math.pi, 2000), [0.0, table.L1]])
    l = table.turn_length(d)
    np.testing.assert_allclose(table.delta_of_length(l), d, rtol=1e-12, atol=1e-15)
    dd = table.ddelta_dlength(l, 1e-9)
    h = 1e-7
    inner = (l > 2 * h) & (np.abs(l - 2 * table.L1) > 2 * h)
    fd = (table.delta_of_length(l + h) - table.delta_of_length(l - h)) / (2 * h)
    np.testing.assert_allclose(dd[inner], fd[inner], rtol=1e-5)
    for x in d[:200]:
        assert table.turn_length_scalar(float(x)) == pytest.approx(float(table.turn_length(x)), rel=1e-15)


@pytest.mark.parametrize("limits", LIMITS[:4], ids=str)
def test_reversal_and_dip_pieces_match_the_reference(limits):
    tuning = tune(limits, family="ramp")
    table = _table(limits)
    r2 = min(table.r0, 0.5 * table.L2)
    x, y, h = ramp_endpose(table.shape, 1.0, -1.0, table.L2, r2)
    assert abs(complex(x, y) - table.z_rev) < 1e-15 and h == 0.0
    assert table.L2 == pytest.approx(tuning.length_hat(2.0), rel=1e-15)
    if table.r0 > 0.0:  # the direct reversal is shorter than two transitions
        assert table.L2 < 2.0 * table.L1 - 1e-3
    else:  # the clothoid's is exactly as long
        assert table.L2 == pytest.approx(2.0 * table.L1, rel=1e-15)
    # the dips 1 -> A -> 1: chord and heading change against the re-integrated two ramps
    A = np.array([0.0, 0.2, 0.55, 0.9, 0.999])
    cd, hd, La = table.dip_exact(A)
    for a, c, hh, L in zip(A, cd, hd, La):
        r = min(table.r0, 0.5 * L)
        path = Path([table.transition(L, 1.0, a, 1.0), table.transition(L, a, 1.0, 1.0)], heading_table=table.heading)
        xe, ye, he = reintegrate(path)
        assert abs(complex(xe, ye) - c * complex(math.cos(0.5 * hh), math.sin(0.5 * hh))) < POSE_TOL
        assert he == pytest.approx(hh, rel=1e-14) and path.segments[0].ramp_length == r


def test_cache_keeps_families_apart():
    cache = PoseTableCache()
    ramp = cache.get(tune(Limits(1.0, 1.0), 1.0, family="ramp"))
    bump = cache.get(tune(Limits(1.0, 1.0), 1.0))
    assert ramp.family == "ramp" and bump.family == "bump" and cache.stats()["size"] == 2
    assert cache.get(tune(Limits(1.0, 1.0), 1.0, family="ramp")) is ramp
    scaled = cache.get(tune(Limits(2.0, 4.0), 1.0, family="ramp"))  # the same normalised shape
    assert scaled.key == ramp.key and scaled.tuning.k_max == 2.0 and cache.stats()["size"] == 2
