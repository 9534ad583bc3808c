"""Ramp segments of paths (core.ramp_path, core.path): samples, joins, maxima, checks, costs.

The reference for ramp samples uses neither core.path nor core.ramp_path's tables: the
heading is core.ramp_shape's closed form with the reference J (quadrature of beta), and
the position is scipy.integrate.quad of (cos, sin) of it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from smoothpath.core.geometry.path import Path, reintegrate, segment_piece, true_maxima
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.guidance import cost_terms
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.shapes.ramp_shape import integrals_at, ramp_phase
from smoothpath.core.shapes.tuning import Limits, tune

pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")

SEED = 29
#: Samples against the quad reference (m, rad), relative to max(1 m, L).
REF_TOL = 1e-11
#: Poses on both sides of a join and at the end (m, rad), relative to max(1 m, length).
POSE_TOL = 1e-12
#: Curvature and its derivatives on both sides of a join, relative to the path's maxima.
JOIN_TOL = 1e-9
LIMITS = [Limits(1.0, 1.0, 10.0), Limits(1.0, 1.0), Limits(0.5, 0.3, 0.2), Limits(2.0, None, 5.0)]
_CACHE = PoseTableCache()


def _table(limits):
    return _CACHE.get(tune(limits, family="ramp"))


def _reference(shape, k0, k1, L, r, start, u_values):
    J = lambda x: integrals_at(shape.bump, x)[1]  # noqa: E731
    phi = lambda s: start[2] + float(ramp_phase(k0, k1, L, r, s, J, shape.J1))  # noqa: E731
    out = []
    for u in u_values:
        pts = [p for p in (r, L - r) if 0.0 < p < u]
        x = quad(lambda s: math.cos(phi(s)), 0.0, u, points=pts or None, epsabs=1e-14, epsrel=1e-14, limit=400)[0]
        y = quad(lambda s: math.sin(phi(s)), 0.0, u, points=pts or None, epsabs=1e-14, epsrel=1e-14, limit=400)[0]
        out.append((start[0] + x, start[1] + y, phi(u)))
    return np.array(out)


@pytest.mark.parametrize(
    "k0, k1, L, r",
    [
        (0.0, 1.0, 1.1407, 0.1407),
        (1.0, -1.0, 2.1407, 0.1407),
        (0.2, 0.9, 0.6, 0.3),
        (0.0, -1.0, 1.0, 0.0),
        (0.7, 0.1, 3.0, 1.2),
    ],
)
def test_ramp_samples_match_the_quad_reference(k0, k1, L, r):
    table = _table(LIMITS[0])
    start = (1.5, -2.0, 0.7)
    path = Path([("ramp", L, k0, k1, None, r)], start=start, heading_table=table.heading)
    rng = np.random.default_rng(SEED)
    u = np.concatenate([[0.0, L], rng.uniform(0.0, L, 12), [min(r, L), L - r, 0.5 * L]])
    got = path.sample(u)
    ref = _reference(table.shape, k0, k1, L, r, start, u)
    tol = REF_TOL * max(1.0, L)
    assert np.abs(got["x"] - ref[:, 0]).max() < tol
    assert np.abs(got["y"] - ref[:, 1]).max() < tol
    assert np.abs(got["heading"] - ref[:, 2]).max() < tol
    x, y, th = reintegrate(path)
    assert abs(x - ref[1, 0]) < tol and abs(y - ref[1, 1]) < tol and th == pytest.approx(ref[1, 2], abs=1e-14)
    g = path.segments[0]
    assert (g.kind, g.ramp_length, g.c) == ("ramp", r, table.c)


@pytest.mark.parametrize("limits", LIMITS, ids=str)
def test_planned_paths_are_continuous_and_within_their_maxima(limits):
    tuning = tune(limits, family="ramp")
    table = _table(limits)
    rng = np.random.default_rng(SEED + 1)
    for _ in range(12):
        start = (0.0, 0.0, 0.0)
        goal = tuple(rng.uniform(-6, 6, 2)) + (float(rng.uniform(-math.pi, math.pi)),)
        plan = plan_two_pose(table, start, goal)
        path = plan.path
        segs = path.segments
        assert {g.kind for g in segs} <= {"line", "arc", "ramp"}
        m = true_maxima(path)
        scale = {key: max(1.0, v) if math.isfinite(v) else 1.0 for key, v in m.items()}
        eps = 1e-12 * max(1.0, path.length)
        for g in segs[1:]:  # both sides of every join
            a = path.sample(np.array([np.nextafter(g.s0, -np.inf), g.s0]))
            for key in ("x", "y", "heading"):
                assert abs(a[key][1] - a[key][0]) < POSE_TOL * max(1.0, path.length)
            assert abs(a["curvature"][1] - a["curvature"][0]) < JOIN_TOL * scale["curvature"] + eps
            if tuning.ramp_length > 0.0:  # C-infinity: rate and acceleration continuous too
                for key in ("curvature_rate", "curvature_accel"):
                    assert abs(a[key][1] - a[key][0]) < JOIN_TOL * scale[key] + 1e-9
        s = np.linspace(0.0, path.length, 4001)
        smp = path.sample(s)
        assert np.abs(smp["curvature"]).max() <= m["curvature"] * (1 + 1e-12)
        assert np.abs(smp["curvature_rate"]).max() <= m["curvature_rate"] * (1 + 1e-12)
        assert np.abs(smp["curvature_accel"]).max() <= m["curvature_accel"] * (1 + 1e-12)
        end = path.sample(np.array([path.length]))
        x, y, th = reintegrate(path)
        assert abs(end["x"][0] - x) < POSE_TOL * max(1.0, path.length)
        assert abs(end["y"][0] - y) < POSE_TOL * max(1.0, path.length)
        # the segments alone give the same path again (what a client re-integrates)
        again = Path([segment_piece(g) for g in segs], start=start, heading_table=path.heading_table)
        assert reintegrate(again) == (x, y, th)


def test_clothoid_limit_has_unbounded_acceleration_and_zero_samples():
    table = _table(Limits(1.0, 1.0))
    plan = plan_two_pose(table, (0.0, 0.0, 0.0), (8.0, 3.0, 1.0))
    m = true_maxima(plan.path)
    assert m["curvature_accel"] == math.inf
    smp = plan.path.sample(np.linspace(0.0, plan.length, 2001))
    assert np.all(smp["curvature_accel"] == 0.0)  # between the joints the clothoid is linear
    assert np.abs(smp["curvature_rate"]).max() <= 1.0


@pytest.mark.parametrize("limits", LIMITS[:3], ids=str)
def test_cost_terms_match_quadrature_of_the_samples(limits):
    table = _table(limits)
    plan = plan_two_pose(table, (0.0, 0.0, 0.0), (3.0, 4.0, 2.5))
    path = plan.path
    got = cost_terms(path, 2.0)
    s = np.linspace(0.0, path.length, 400_001)
    smp = path.sample(s)
    w = np.full(s.size, s[1] - s[0])
    w[0] = w[-1] = 0.5 * w[0]
    ik2, ikp2 = float(np.sum(w * smp["curvature"] ** 2)), float(np.sum(w * smp["curvature_rate"] ** 2))
    assert got["lateral_accel_squared"] == pytest.approx(8.0 * ik2, rel=1e-6)
    assert got["lateral_jerk_squared"] == pytest.approx(32.0 * ikp2, rel=1e-6)


@pytest.mark.parametrize("limits", [LIMITS[0], LIMITS[2], LIMITS[3]], ids=str)
def test_a_ramp_path_ends_with_zero_curvature_and_zero_rate_at_its_last_sample(limits):
    """The last sample sits at the path's length, which its last segment's s0 + length reaches
    only to round-off: the ramp must not read a local arc length past its end as the plateau
    (a spike of the curvature rate S at the very end).  (With r > 0: the clothoid limit's rate
    is S up to its end.)"""
    table = _table(limits)
    rng = np.random.default_rng(7)
    for _ in range(40):
        goal = (float(rng.uniform(-6, 6)), float(rng.uniform(-6, 6)), float(rng.uniform(-np.pi, np.pi)))
        path = plan_two_pose(table, (0.0, 0.0, 0.0), goal).path
        smp = path.sample(np.array([0.0, path.length]))
        assert np.all(smp["curvature"] == 0.0) and np.all(smp["curvature_rate"] == 0.0), goal
