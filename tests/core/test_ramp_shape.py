"""The ramp family (core.ramp_shape, core.ramp_tuning, core.ramp_quadrature), checked numerically.

References independent of the modules: scipy.integrate.quad of beta, finite differences,
dense grids of the curvature, scipy.special.fresnel for the clothoid limit, a brute-force
search over ramp lengths for the tuning rule, and the checked figures of the ramp issue
(docs/ramp.md, copied here as literals).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import fresnel

from smoothpath.core.errors import InvalidInput
from smoothpath.core.shapes.ramp_quadrature import ramp_endpose, ramp_endposes, square_integrals
from smoothpath.core.shapes.ramp_shape import RampShape, auto_c, integrals_at, ramp_accel, ramp_curvature, ramp_phase
from smoothpath.core.shapes.shape import TanhTanShape, slope_factor
from smoothpath.core.shapes.tuning import Limits, tune

pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")

SEED = 21
#: The checked figures (k_max = 1, sigma = 1): argmin m(c), m there, and at rho = 10 the ramp
#: length, the full transition's length and its rise's heading change (6 decimals given).
C_STAR, M_STAR = 0.7717, 0.89549
R_RHO10, L_RHO10, HEADING_RHO10 = 0.140663, 1.140663, 0.570331
FIGURE_TOL = 6e-6
#: |reference - quad| of H, J (dimensionless) and of end positions (relative to the length).
QUAD_TOL = 1e-14
POSE_TOL = 1e-13
#: Dense samples of one ramp for its maxima, and their agreement with the formulas (relative).
DENSE = 200_001
MAX_REL_TOL = 1e-6
#: Finite-difference agreement of phi' = k, k'' (relative to the largest value).
FD_TOL = 1e-6
#: Amplitudes and bounds of the brute-force check of the tuning rule.
BRUTE_R = 200_000
BRUTE_REL_TOL = 1e-3


def _shape():
    return RampShape(auto_c())


def _reference_J(shape):
    return lambda x: integrals_at(shape.bump, x)[1]


def _reference_H(shape):
    return lambda x: integrals_at(shape.bump, x)[0]


def test_auto_c_minimises_the_slope_factor_as_checked():
    c = auto_c()
    assert abs(c - C_STAR) < 1e-4
    assert abs(slope_factor(c) - M_STAR) < FIGURE_TOL
    grid = np.linspace(0.5, 1.5, 201)
    assert slope_factor(c) <= min(slope_factor(float(x)) for x in grid) + 1e-12
    assert slope_factor(1.0) == 1.0


@pytest.mark.parametrize("c", [0.2, 0.7717, 1.0, 3.0, 10.0])
def test_reference_H_and_J_match_quad(c):
    bump = TanhTanShape(c)
    x = np.concatenate([np.random.default_rng(SEED).uniform(0.0, 1.0, 12), [0.0, 1e-3, 0.5, 1.0]])
    H, J = integrals_at(bump, x)
    for xi, Hi, Ji in zip(x, H, J):
        Hq = quad(lambda t: float(bump.h(t)), 0.0, xi, epsabs=1e-16, epsrel=1e-15, limit=400)[0]
        Jq = quad(lambda t, xi=xi: (xi - t) * float(bump.h(t)), 0.0, xi, epsabs=1e-16, epsrel=1e-15, limit=400)[0]
        assert abs(Hi - Hq) < QUAD_TOL and abs(Ji - Jq) < QUAD_TOL
    assert H[-1] == pytest.approx(0.5, abs=1e-15)  # beta(x) + beta(1 - x) = 1


def test_checked_figures_at_rho_10():
    tuning = tune(Limits(1.0, 1.0, 10.0), family="ramp")
    assert abs(tuning.ramp_length - R_RHO10) < FIGURE_TOL
    assert abs(tuning.transition_length - L_RHO10) < FIGURE_TOL
    bump = tune(Limits(1.0, 1.0, 10.0))
    assert tuning.transition_length < bump.transition_length  # 1.1407 against 1.4066
    _, _, heading = ramp_endpose(tuning.shape, 0.0, 1.0, tuning.transition_length, tuning.ramp_length)
    assert abs(heading - HEADING_RHO10) < FIGURE_TOL
    assert heading == pytest.approx(0.5 * tuning.transition_length, rel=1e-15)


@pytest.mark.parametrize(
    "k0, k1, L, r",
    [
        (0.0, 1.0, 1.140663, 0.140663),
        (1.0, -1.0, 2.14, 0.14),
        (0.3, -0.7, 0.5, 0.25),
        (0.2, 1.1, 3.0, 0.4),
        (2.0, -3.0, 7.0, 1.0),
    ],
)
def test_ramp_meets_its_formulas_on_a_dense_grid(k0, k1, L, r):
    shape = _shape()
    s = np.linspace(0.0, L, DENSE)
    k, dk, d2k = ramp_curvature(k0, k1, L, r, s, _reference_H(shape), shape.bump.h_derivs)
    S = (k1 - k0) / (L - r)
    assert k[0] == pytest.approx(k0, abs=1e-15) and k[-1] == pytest.approx(k1, abs=1e-14)
    assert np.abs(dk).max() == pytest.approx(abs(S), rel=1e-12)  # the plateau holds S
    assert np.abs(d2k).max() == pytest.approx(float(ramp_accel(shape, k1 - k0, L, r)), rel=MAX_REL_TOL)
    assert np.abs(d2k).max() <= float(ramp_accel(shape, k1 - k0, L, r)) * (1 + 1e-12)
    np.testing.assert_allclose(k + k[::-1], k0 + k1, atol=1e-13)  # symmetric about the middle
    assert dk[0] == 0.0 and dk[-1] == 0.0 and d2k[0] == 0.0 and d2k[-1] == 0.0  # joins smoothly
    # phi' = k and k' = d k / ds by finite differences
    phi = ramp_phase(k0, k1, L, r, s, _reference_J(shape), shape.J1)
    h = s[1] - s[0]
    assert np.abs((phi[2:] - phi[:-2]) / (2 * h) - k[1:-1]).max() <= FD_TOL * max(1.0, np.abs(k).max())
    assert np.abs((k[2:] - k[:-2]) / (2 * h) - dk[1:-1]).max() <= FD_TOL * max(1.0, abs(S))
    assert phi[-1] == pytest.approx(0.5 * (k0 + k1) * L, rel=1e-13, abs=1e-14)


def test_clothoid_limit_is_the_fresnel_clothoid():
    shape = _shape()
    x, y, heading = ramp_endpose(shape, 0.0, 1.0, 1.0, 0.0)
    S_f, C_f = fresnel(1.0 / math.sqrt(math.pi))
    assert x == pytest.approx(math.sqrt(math.pi) * C_f, abs=1e-15)
    assert y == pytest.approx(math.sqrt(math.pi) * S_f, abs=1e-15)
    assert heading == 0.5
    assert abs(x - 0.975288) < FIGURE_TOL and abs(y - 0.163714) < FIGURE_TOL
    assert float(ramp_accel(shape, 1.0, 1.0, 0.0)) == math.inf


@pytest.mark.parametrize(
    "k0, k1, L, r",
    [
        (0.0, 1.0, 1.14, 0.14),
        (1.0, -1.0, 2.14, 0.14),
        (0.3, -0.7, 0.5, 0.25),
        (2.0, -3.0, 7.0, 1.0),
        (0.0, 0.05, 0.1, 0.05),
        (0.1, 0.9, 2.0, 0.0),
    ],
)
def test_end_pose_matches_quad_of_the_heading(k0, k1, L, r):
    shape = _shape()
    J = _reference_J(shape)
    f = lambda s: complex(np.exp(1j * ramp_phase(k0, k1, L, r, s, J, shape.J1)))  # noqa: E731
    points = [p for p in (r, L - r) if 0.0 < p < L]
    re = quad(lambda s: f(s).real, 0.0, L, epsabs=1e-15, epsrel=1e-15, limit=500, points=points)[0]
    im = quad(lambda s: f(s).imag, 0.0, L, epsabs=1e-15, epsrel=1e-15, limit=500, points=points)[0]
    x, y, heading = ramp_endpose(shape, k0, k1, L, r)
    assert abs(x - re) <= POSE_TOL * L and abs(y - im) <= POSE_TOL * L
    assert heading == pytest.approx(0.5 * (k0 + k1) * L, rel=1e-15)
    # the checks' coarser rule agrees with the reference rule to rounding
    xc, yc, _ = ramp_endposes(shape, [k0], [k1], [L], [r], 4, 12, 16)
    assert abs(xc[0] - x) <= 1e-15 * max(1.0, L) * 8 and abs(yc[0] - y) <= 1e-15 * max(1.0, L) * 8


def test_square_integrals_match_quad():
    shape = _shape()
    H = _reference_H(shape)
    for k0, k1, L, r in [(0.2, 1.1, 1.14, 0.14), (1.0, -1.0, 2.0, 1.0), (0.0, 1.0, 1.0, 0.0)]:

        def k(s, k0=k0, k1=k1, L=L, r=r):
            return ramp_curvature(k0, k1, L, r, s, H, shape.bump.h_derivs)

        pts = [p for p in (r, L - r) if 0.0 < p < L]
        ik2 = quad(lambda s, k=k: float(k(s)[0]) ** 2, 0.0, L, points=pts, epsabs=1e-14, limit=400)[0]
        ikp2 = quad(lambda s, k=k: float(k(s)[1]) ** 2, 0.0, L, points=pts, epsabs=1e-14, limit=400)[0]
        a, b = square_integrals(shape, k0, k1, L, r)
        assert a == pytest.approx(ik2, rel=1e-11) and b == pytest.approx(ikp2, rel=1e-11)


@pytest.mark.parametrize("sigma, rho", [(1.0, 10.0), (1.0, 1.0), (2.0, 5.0), (0.3, 30.0)])
def test_tuned_ramp_is_the_shortest_ramp_meeting_both_bounds(sigma, rho):
    """A brute-force search over the ramp length r: with S = min(sigma, rho r / M) and
    L = a / S + r (r <= L / 2), no ramp is shorter than the tuned one."""
    tuning = tune(Limits(1.0, sigma, rho), family="ramp")
    M = tuning.shape.max_dbeta
    for a in (0.02, 0.1, 0.3, 1.0, 2.0):
        r = np.linspace(1e-6, 5.0, BRUTE_R)
        S = np.minimum(sigma, rho * r / M)
        L = a / S + r
        ok = r <= 0.5 * L
        best = L[ok].min()
        got = tuning.length_hat(a)
        assert got <= best * (1 + 1e-12) + 1e-12
        assert got >= best * (1 - BRUTE_REL_TOL)
        r_t = tuning.ramp_hat(a)
        # the tuned ramp meets both bounds (to the length safety margin)
        assert tuning.rate_of(a, got, r_t) <= sigma and tuning.accel_of(a, got, r_t) <= rho


def test_small_turn_rule_and_limits_without_bounds():
    t = tune(Limits(1.0, 1.0, 10.0), family="ramp")
    A_s = t.r0_hat / t.p_hat  # where both laws meet
    assert t.length_hat(A_s * (1 - 1e-9)) == pytest.approx(t.length_hat(A_s * (1 + 1e-9)), rel=1e-8)
    assert t.ramp_hat(0.05) == pytest.approx(0.5 * t.length_hat(0.05), rel=1e-15)  # no plateau
    assert t.ramp_hat(0.5) == t.r0_hat
    clothoid = tune(Limits(2.0, 3.0), family="ramp")
    assert clothoid.ramp_length == 0.0 and clothoid.transition_length == pytest.approx(2.0 / 3.0, rel=1e-11)
    assert clothoid.max_curvature_accel == math.inf  # unbounded
    neither = tune(Limits(2.0), family="ramp")
    assert neither.transition_length == pytest.approx(0.5, rel=1e-15) and neither.ramp_length == 0.0
    rho_only = tune(Limits(1.0, None, 1.0), family="ramp")
    assert rho_only.ramp_length == pytest.approx(0.5 * rho_only.transition_length, rel=1e-15)


def test_family_and_c_are_validated():
    with pytest.raises(InvalidInput) as err:
        tune(Limits(1.0), family="spline")
    assert err.value.field == "shape.family"
    with pytest.raises(InvalidInput):
        tune(Limits(1.0), 20.0, family="ramp")
    t = tune(Limits(1.0, 1.0), 1.3, family="ramp")
    assert t.c == 1.3 and t.family == "ramp" and tune(Limits(1.0)).family == "bump"
    assert t.key != tune(Limits(1.0, 1.0), 1.3).key
