"""Tests of core.guidance: the Eq. (6) cost terms against quadrature of the sampled
curvature, the comfort speed, and the time law."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import simpson

from smoothpath.core.geometry.path import Path, true_maxima
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.guidance import comfort_speed, cost_terms, guidance, shape_integrals
from smoothpath.core.planners.two_pose import plan_two_pose
from smoothpath.core.shapes.tuning import Limits, tune

#: Simpson over dense samples per segment vs the exact per-segment integrals (relative).
COST_RTOL = 1e-8
SAMPLES_PER_SEGMENT = 4001


def _dense_integrals(path):
    """int k^2 ds and int k'^2 ds by Simpson's rule on every segment (from samples)."""
    ik2 = ikp2 = 0.0
    for g in path.segments:
        s = np.linspace(g.s0, g.s0 + g.length, SAMPLES_PER_SEGMENT)
        # stay inside the segment at its right end (the next segment starts there)
        s[-1] = np.nextafter(s[-1], -np.inf)
        out = path.sample(s)
        ik2 += simpson(out["curvature"] ** 2, x=s)
        ikp2 += simpson(out["curvature_rate"] ** 2, x=s)
    return ik2, ikp2


@pytest.mark.parametrize("limits, c", [(Limits(1.0, 1.0), "auto"), (Limits(2.0, 0.5, 0.3), "auto"), (Limits(1.0), 3.0)])
def test_cost_terms_match_quadrature_of_the_samples(limits, c):
    table = PoseTable(tune(limits, c))
    rng = np.random.default_rng(5)
    for _ in range(3):
        a = (*rng.uniform(-10, 10, 2), rng.uniform(-math.pi, math.pi))
        b = (*rng.uniform(-10, 10, 2), rng.uniform(-math.pi, math.pi))
        path = plan_two_pose(table, a, b).path
        ik2, ikp2 = _dense_integrals(path)
        for v in (0.5, 3.0):
            got = cost_terms(path, v)
            assert got["lateral_accel_squared"] == pytest.approx(v**3 * ik2, rel=COST_RTOL)
            assert got["turn_rate_squared"] == pytest.approx(v * ik2, rel=COST_RTOL)
            assert got["lateral_jerk_squared"] == pytest.approx(v**5 * ikp2, rel=COST_RTOL)
            assert got["duration"] == path.length / v


def test_cost_terms_of_lines_arcs_and_empty_paths():
    path = Path([("line", 2.0, 0.0, 0.0), ("arc", 3.0, 0.5, 0.5)])
    got = cost_terms(path, 2.0)
    assert got["lateral_accel_squared"] == 8.0 * 0.75 and got["turn_rate_squared"] == 2.0 * 0.75
    assert got["lateral_jerk_squared"] == 0.0 and got["duration"] == 2.5
    empty = cost_terms(Path([]), 1.0)
    assert empty == {
        "lateral_accel_squared": 0.0,
        "lateral_jerk_squared": 0.0,
        "turn_rate_squared": 0.0,
        "duration": 0.0,
    }


def test_shape_integrals_are_positive_and_below_their_bounds():
    shape = tune(Limits(1.0), 1.0).shape
    I2, J = shape_integrals(shape)
    assert 0.0 < I2 < 1.0 and J >= 1.0  # int h^2 < int 1, int h'^2 >= (int h')^2 = 1


def test_comfort_speed_and_time_law():
    table = PoseTable(tune(Limits(1.0, 1.0), "auto"))
    path = plan_two_pose(table, (0.0, 0.0, 0.0), (8.0, 3.0, 2.0)).path
    m = true_maxima(path)
    assert comfort_speed(path, 5.0) == 5.0
    v = comfort_speed(path, 5.0, max_lateral_accel=0.2, max_lateral_jerk=0.05)
    assert v == min(5.0, math.sqrt(0.2 / m["curvature"]), (0.05 / m["curvature_rate"]) ** (1 / 3))
    s = np.linspace(0.0, path.length, 50)
    smp = path.sample(s)
    g = guidance(smp, s, v)
    assert np.array_equal(g["t"], s / v)
    assert np.max(np.abs(g["lateral_accel"])) <= 0.2 * (1 + 1e-12)
    assert np.max(np.abs(g["lateral_jerk"])) <= 0.05 * (1 + 1e-12)
    assert np.array_equal(g["turn_rate"], v * smp["curvature"])
