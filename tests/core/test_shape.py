"""Tests of core.shapes.shape: the normalised transition h(v) = (tanh(c tan(pi v - pi/2)) + 1)/2.

References are independent of the module: finite differences of h (and of dh),
the values of gamma(c) and m(c) checked in the paper notes (copied here as
literals), and brute-force maxima over a dense grid of v.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoothpath.core.shapes.shape import C_MAX, C_MIN, TanhTanShape, bend_factor, slope_factor

#: Shape numbers covering the admissible range and the tuning optima (dimensionless).
C_VALUES = (0.2, 0.5, 0.77, 1.0, 1.28, 3.0, 10.0)
#: Interior points of [0, 1] for finite differences (dimensionless).
FD_INTERIOR = (0.02, 0.98)
FD_POINTS = 2001
#: Steps (in v) of the 4th-order central differences: first derivative, second derivative.
FD_STEP_1 = 1e-4
FD_STEP_2 = 3e-4
#: Finite-difference agreement, relative to max|dh| or max|d2h| (dimensionless);
#: truncation (~h^4) and round-off (~eps/h, eps/h^2) are both well below it.
FD_REL_TOL = 1e-7
#: gamma(c) and m(c) literals (NOTES.md points 3 and 4) are given to 4 decimals.
FACTOR_TOL = 5e-5
#: Dense grid for the brute-force maxima (points in v).
DENSE_POINTS = 1_000_001
#: max_dh / max_d2h must be within this of the dense-grid maximum (relative).
MAX_REL_TOL = 1e-9
#: Round-off allowance (relative) for "max >= grid maximum": a few ulps of the evaluation
#: of dh and d2h themselves (at c = 1 dh(v) evaluates 1-2 ulp above its exact maximum pi/2).
ROUNDOFF_REL = 8 * np.finfo(float).eps


def _fd1(f, v, h):
    """4th-order central difference of f at v with step h."""
    return (f(v - 2 * h) - 8 * f(v - h) + 8 * f(v + h) - f(v + 2 * h)) / (12 * h)


def _fd2(f, v, h):
    """4th-order central second difference of f at v with step h."""
    return (-f(v - 2 * h) + 16 * f(v - h) - 30 * f(v) + 16 * f(v + h) - f(v + 2 * h)) / (12 * h * h)


@pytest.mark.parametrize("c", C_VALUES)
def test_dh_matches_finite_difference_of_h(c):
    shape = TanhTanShape(c)
    v = np.linspace(*FD_INTERIOR, FD_POINTS)
    err = np.abs(_fd1(shape.h, v, FD_STEP_1) - shape.dh(v)).max()
    assert err <= FD_REL_TOL * shape.max_dh


@pytest.mark.parametrize("c", C_VALUES)
def test_d2h_matches_finite_difference_of_dh(c):
    shape = TanhTanShape(c)
    v = np.linspace(*FD_INTERIOR, FD_POINTS)
    err = np.abs(_fd1(shape.dh, v, FD_STEP_1) - shape.d2h(v)).max()
    assert err <= FD_REL_TOL * shape.max_d2h


@pytest.mark.parametrize("c", C_VALUES)
def test_d2h_matches_second_finite_difference_of_h(c):
    shape = TanhTanShape(c)
    v = np.linspace(*FD_INTERIOR, FD_POINTS)
    err = np.abs(_fd2(shape.h, v, FD_STEP_2) - shape.d2h(v)).max()
    assert err <= FD_REL_TOL * shape.max_d2h


@pytest.mark.parametrize("c", C_VALUES)
def test_no_nan_or_inf_on_closed_interval_and_near_its_ends(c):
    shape = TanhTanShape(c)
    tiny = np.array([0.0, 5e-324, 1e-300, 1e-16, 5e-16, 1e-15, np.nextafter(0.0, 1.0)])
    near_one = np.array([1.0, np.nextafter(1.0, 0.0), 1.0 - 1e-16, 1.0 - 5e-16, 1.0 - 1e-15])
    v = np.concatenate([tiny, near_one, np.linspace(0.0, 1.0, 10001)])
    for f in (shape.h, shape.dh, shape.d2h):
        out = f(v)
        assert out.shape == v.shape
        assert np.all(np.isfinite(out))
    h = shape.h(v)
    assert np.all((h >= 0.0) & (h <= 1.0))


@pytest.mark.parametrize("c", C_VALUES)
def test_values_at_and_outside_the_ends_are_exact(c):
    shape = TanhTanShape(c)
    before = np.array([0.0, -0.0, -1e-300, -1e-15, -0.5, -3.0, -1e300, -np.inf])
    after = np.array([1.0, 1.0 + 1e-15, 1.5, 7.0, 1e300, np.inf])
    assert np.all(shape.h(before) == 0.0)
    assert np.all(shape.h(after) == 1.0)
    both = np.concatenate([before, after])
    assert np.all(shape.dh(both) == 0.0)
    assert np.all(shape.d2h(both) == 0.0)


def test_scalar_input_gives_scalar_shaped_output():
    shape = TanhTanShape(1.0)
    for f in (shape.h, shape.dh, shape.d2h):
        assert np.shape(f(0.3)) == ()
    assert shape.h(0.5) == pytest.approx(0.5, abs=1e-15)


@pytest.mark.parametrize("c, gamma", [(0.9, 2.2256), (1.0, 1.9925), (1.1, 1.8477), (1.3, 1.7549), (2.0, 2.9812)])
def test_bend_factor_matches_notes(c, gamma):
    assert abs(bend_factor(c) - gamma) <= FACTOR_TOL


@pytest.mark.parametrize("c, m", [(0.75, 0.8964), (0.8, 0.8970), (0.9, 0.9265)])
def test_slope_factor_below_one_matches_notes(c, m):
    assert abs(slope_factor(c) - m) <= FACTOR_TOL


@pytest.mark.parametrize("c", [1.0, 1.01, 1.28, 2.0, 3.0, 7.5, 10.0])
def test_slope_factor_is_c_for_c_at_least_one(c):
    assert slope_factor(c) == c


@pytest.mark.parametrize("c", C_VALUES)
def test_max_dh_is_the_true_maximum(c):
    shape = TanhTanShape(c)
    v = np.linspace(0.0, 1.0, DENSE_POINTS)
    grid = np.abs(shape.dh(v)).max()
    assert shape.max_dh >= grid * (1.0 - ROUNDOFF_REL)
    assert shape.max_dh - grid <= MAX_REL_TOL * shape.max_dh
    assert shape.max_dh == pytest.approx(0.5 * math.pi * slope_factor(c), rel=1e-15)


@pytest.mark.parametrize("c", C_VALUES)
def test_max_d2h_is_the_true_maximum(c):
    shape = TanhTanShape(c)
    v = np.linspace(0.0, 1.0, DENSE_POINTS)
    grid = np.abs(shape.d2h(v)).max()
    assert shape.max_d2h >= grid * (1.0 - ROUNDOFF_REL)
    assert shape.max_d2h - grid <= MAX_REL_TOL * shape.max_d2h
    assert shape.max_d2h == pytest.approx(0.5 * math.pi**2 * bend_factor(c), rel=1e-15)


@pytest.mark.parametrize("c", [C_MIN - 1e-9, C_MAX + 1e-9, 0.0, -1.0, float("nan")])
def test_shape_rejects_c_out_of_range(c):
    with pytest.raises(ValueError):
        TanhTanShape(c)


@pytest.mark.parametrize("c", [C_MIN, C_MAX])
def test_shape_accepts_range_ends(c):
    assert TanhTanShape(c).c == c
