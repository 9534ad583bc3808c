"""Tests of core.shapes.tuning: transitions tuned from (k_max, sigma_max, rho_max) meet the bounds.

The bounds are checked on real paths: turns built with core.geometry.turn.turn_pieces and
core.geometry.path.Path, sampled densely with Path.sample, over seeded random bounds,
shapes and turn angles (tiny, small, large).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoothpath.core.errors import CoreError, InvalidInput
from smoothpath.core.geometry.path import Path, true_maxima
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.geometry.turn import turn_pieces
from smoothpath.core.shapes.shape import C_MAX, C_MIN
from smoothpath.core.shapes.tuning import Limits, tune

SEED = 20240613
#: Random tunings and turns per tuning in the bound test.
N_TUNINGS = 200
#: Samples per segment (Path.sample on each segment's arc-length range).
SAMPLES_PER_SEGMENT = 4000
#: Relative slack on |k| <= k_max (pure round-off of k0 + (k1 - k0) h).
K_REL_TOL = 1e-12
#: Relative slack on |k'| <= sigma_max and |k''| <= rho_max.
RATE_REL_TOL = 1e-9
#: "Auto c is never longer than c = 1" (relative; Brent's xatol is 1e-10 in c).
AUTO_LENGTH_REL_TOL = 1e-12
#: Auto c with one rate bound: optimum near 0.77 (sigma only) / 1.28 (rho only).
AUTO_C_TOL = 0.02
#: Length saving of auto c over c = 1 with sigma only: "about 10%" (NOTES.md point 5).
SIGMA_ONLY_SAVING = (0.09, 0.11)
#: ... and with rho only: "about 6%".
RHO_ONLY_SAVING = (0.05, 0.07)


def _log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _random_limits(rng):
    k = _log_uniform(rng, 0.05, 20.0)
    sigma = k * k * _log_uniform(rng, 10**-1.5, 10**1.5) if rng.random() < 0.5 else None
    rho = k**3 * _log_uniform(rng, 10**-1.5, 10**1.5) if rng.random() < 0.5 else None
    return Limits(k, sigma, rho)


def _random_c(rng):
    return float(rng.uniform(0.3, 5.0)) if rng.random() < 0.5 else "auto"


def _random_tuning(rng):
    """(limits, tuning) of random limits and c, drawn again while the full transition would be
    longer than MAX_TRANSITION_RADII (refused, naming a rate or acceleration bound)."""
    while True:
        limits, c = _random_limits(rng), _random_c(rng)
        try:
            return limits, tune(limits, c)
        except InvalidInput as exc:
            assert exc.field in ("limits.max_curvature_rate", "limits.max_curvature_accel"), exc
            assert "turning radii long" in str(exc), exc


def _random_angles(rng, L1):
    """A tiny, a random, a small and a large turn angle (rad), random signs."""
    sign = lambda: 1.0 if rng.random() < 0.5 else -1.0  # noqa: E731
    tiny = sign() * _log_uniform(rng, 1e-8, 1e-2)
    anyturn = float(rng.uniform(-2 * math.pi, 2 * math.pi))
    small = sign() * L1 * float(rng.uniform(0.01, 1.0))
    large = sign() * (L1 + float(rng.uniform(0.0, 2 * math.pi)))
    return [tiny, anyturn, small, large]


def _dense_sample(path):
    s = np.concatenate([np.linspace(g.s0, g.s0 + g.length, SAMPLES_PER_SEGMENT) for g in path.segments])
    return path.sample(s)


def test_random_tunings_meet_all_bounds_on_turns():
    rng = np.random.default_rng(SEED)
    checked = 0
    for _ in range(N_TUNINGS):
        limits, tuning = _random_tuning(rng)
        table = PoseTable(tuning)
        k = limits.max_curvature
        sigma = limits.max_curvature_rate
        rho = limits.max_curvature_accel
        if sigma is None and rho is None:  # the implied bounds are in force
            sigma, rho = tuning.max_curvature_rate, tuning.max_curvature_accel
        for angle in _random_angles(rng, table.L1):
            pieces, _ = turn_pieces(table, angle, k)
            path = Path(pieces, heading_table=table.heading)
            out = _dense_sample(path)
            ctx = (limits, tuning.c, angle)
            assert np.abs(out["curvature"]).max() <= k * (1 + K_REL_TOL), ctx
            tm = true_maxima(path)
            assert tm["curvature"] <= k * (1 + K_REL_TOL), ctx
            if sigma is not None:
                assert np.abs(out["curvature_rate"]).max() <= sigma * (1 + RATE_REL_TOL), ctx
                assert tm["curvature_rate"] <= sigma * (1 + RATE_REL_TOL), ctx
            if rho is not None:
                assert np.abs(out["curvature_accel"]).max() <= rho * (1 + RATE_REL_TOL), ctx
                assert tm["curvature_accel"] <= rho * (1 + RATE_REL_TOL), ctx
            checked += 1
    assert checked == 4 * N_TUNINGS


def test_auto_c_is_never_longer_than_c_one():
    rng = np.random.default_rng(SEED + 1)
    for _ in range(150):
        limits = _random_limits(rng)
        auto = tune(limits, "auto")
        one = tune(limits, 1.0)
        assert auto.transition_length <= one.transition_length * (1 + AUTO_LENGTH_REL_TOL), limits


@pytest.mark.parametrize("k, sigma_hat", [(1.0, 1.0), (0.05, 0.1), (3.0, 7.0), (20.0, 30.0)])
def test_auto_c_with_only_sigma_is_near_077_and_about_10_percent_shorter(k, sigma_hat):
    limits = Limits(k, sigma_hat * k * k)
    auto = tune(limits)
    one = tune(limits, 1.0)
    assert abs(auto.c - 0.77) < AUTO_C_TOL
    saving = 1.0 - auto.transition_length / one.transition_length
    assert SIGMA_ONLY_SAVING[0] <= saving <= SIGMA_ONLY_SAVING[1]


@pytest.mark.parametrize("k, rho_hat", [(1.0, 1.0), (0.05, 0.1), (3.0, 7.0), (20.0, 30.0)])
def test_auto_c_with_only_rho_is_near_128(k, rho_hat):
    limits = Limits(k, None, rho_hat * k**3)
    auto = tune(limits)
    one = tune(limits, 1.0)
    assert abs(auto.c - 1.28) < AUTO_C_TOL
    saving = 1.0 - auto.transition_length / one.transition_length
    assert RHO_ONLY_SAVING[0] <= saving <= RHO_ONLY_SAVING[1]


@pytest.mark.parametrize("k", [0.05, 0.3, 1.0, 7.0, 20.0])
def test_no_rate_bounds_gives_c_one_and_unit_normalised_length(k):
    tuning = tune(Limits(k))
    assert tuning.c == 1.0
    assert tuning.transition_length == pytest.approx(1.0 / k, rel=1e-15)


@pytest.mark.parametrize("c", [0.2, 0.6, 3.0, 10.0])
def test_no_rate_bounds_with_given_c_keeps_length_one_over_k(c):
    tuning = tune(Limits(2.0), c)
    assert tuning.c == c
    assert tuning.transition_length == pytest.approx(0.5, rel=1e-15)


def test_implied_bounds_are_those_of_the_full_transition():
    k = 2.5
    tuning = tune(Limits(k), 1.0)
    L = 1.0 / k
    assert tuning.max_curvature_rate == pytest.approx(k * tuning.shape.max_dh / L, rel=1e-14)
    assert tuning.max_curvature_accel == pytest.approx(k * tuning.shape.max_d2h / L**2, rel=1e-14)


def test_given_bounds_are_reported_unchanged():
    limits = Limits(1.5, 0.7, 0.2)
    tuning = tune(limits)
    assert tuning.max_curvature_rate == 0.7
    assert tuning.max_curvature_accel == 0.2


def test_tuned_full_transition_is_as_short_as_the_binding_bound_allows():
    """The full transition meets the binding bound with equality (up to LENGTH_SAFETY)."""
    rng = np.random.default_rng(SEED + 2)
    for _ in range(50):
        limits, tuning = _random_tuning(rng)
        if limits.max_curvature_rate is None and limits.max_curvature_accel is None:
            continue
        k, L = limits.max_curvature, tuning.transition_length
        ratios = []
        if limits.max_curvature_rate is not None:
            ratios.append(tuning.rate_of(k, L) / limits.max_curvature_rate)
        if limits.max_curvature_accel is not None:
            ratios.append(tuning.accel_of(k, L) / limits.max_curvature_accel)
        assert max(ratios) <= 1.0
        assert max(ratios) == pytest.approx(1.0, abs=1e-11)


def test_tuning_key_depends_only_on_the_normalised_bounds():
    a = tune(Limits(1.0, 1.0, 1.0))
    b = tune(Limits(2.0, 4.0, 8.0))
    assert a.key == b.key
    assert b.transition_length == pytest.approx(0.5 * a.transition_length, rel=1e-14)


@pytest.mark.parametrize("k_max", [0.0, -1.0, float("nan"), float("inf"), -float("inf")])
def test_invalid_k_max_names_its_field(k_max):
    with pytest.raises(InvalidInput) as exc:
        tune(Limits(k_max))
    assert exc.value.field == "limits.max_curvature"
    assert isinstance(exc.value, CoreError) and exc.value.code == "invalid_input"


@pytest.mark.parametrize("sigma", [0.0, -1.0, float("nan"), float("inf")])
def test_invalid_sigma_names_its_field(sigma):
    with pytest.raises(InvalidInput) as exc:
        tune(Limits(1.0, sigma))
    assert exc.value.field == "limits.max_curvature_rate"


@pytest.mark.parametrize("rho", [0.0, -2.0, float("nan"), float("inf")])
def test_invalid_rho_names_its_field(rho):
    with pytest.raises(InvalidInput) as exc:
        tune(Limits(1.0, None, rho))
    assert exc.value.field == "limits.max_curvature_accel"


@pytest.mark.parametrize("c", [C_MIN * 0.99, C_MAX * 1.01, 0.0, -1.0, float("nan"), float("inf"), "foo", None])
def test_invalid_c_names_its_field(c):
    with pytest.raises(InvalidInput) as exc:
        tune(Limits(1.0), c)
    assert exc.value.field == "shape.c"
