"""The reference itself: its quadrature, its turns against ODE integration, its scans against
built paths (including the two paths of issue 18) -- before it judges the planner."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reference.ccc_scan import CCCScan
from reference.compare import TUNINGS, normalise
from reference.csc_scan import CSCScan
from reference.turns import LengthTable, Rule, TurnModel, integrate_segments
from smoothpath.core.shapes.tuning import Limits, tune

TWO_PI = 2.0 * math.pi
QUAD_TOL = 1e-13  # the rule against a finer one (normalised length)
ODE_TOL = 1e-10  # a turn's end against ODE integration (normalised length)
TABLE_TOL = 1e-11  # the Hermite table against direct quadrature
LEN_TOL = 1e-9  # normalised length
ANGLE_TOL = 1e-7  # rad: a built turn recovered


def _tuning(rate, accel, c):
    return tune(Limits(1.0, rate, accel), c)


@pytest.mark.parametrize("c", [0.2, 0.77, 1.0, 1.28, 3.0, 10.0])
def test_the_rule_agrees_with_a_finer_one(c):
    beta = np.linspace(0.0, 8.0, 33)
    fine, rule = Rule(c, 32, 32), Rule(c)
    for F, Ff in ((rule.H, fine.H), (rule.K, fine.K)):
        a, da = rule.integral(beta, F)
        b, db = fine.integral(beta, Ff)
        assert np.abs(a - b).max() <= QUAD_TOL and np.abs(da - db).max() <= QUAD_TOL


def _ode_end(model: TurnModel, d: float) -> complex:
    """End of the left turn of heading change d by DOP853 on the curvature law (restated here)."""
    c = model.c
    h = lambda v: 0.5 * (math.tanh(c * math.tan(math.pi * min(max(v, 0.0), 1.0) - 0.5 * math.pi)) + 1.0)  # noqa: E731
    if d < model.L1:
        L = float(model.l_of_d(np.array([d]))[0]) / 2.0
        A = d / L
        pieces = [(L, 0.0, A), (L, A, 0.0)]
    else:
        pieces = [(model.L1, 0.0, 1.0), (d - model.L1, 1.0, 1.0), (model.L1, 1.0, 0.0)]
    y = np.zeros(3)
    for L, k0, k1 in pieces:
        if L <= 0.0:
            continue
        k = (lambda s, L=L, k0=k0, k1=k1: k0 + (k1 - k0) * h(s / L)) if k0 != k1 else (lambda s, k0=k0: k0)
        sol = solve_ivp(
            lambda s, y, k=k: [math.cos(y[2]), math.sin(y[2]), k(s)],
            (0.0, L),
            y,
            method="DOP853",
            rtol=1e-13,
            atol=1e-15,
            max_step=L / 64,
        )
        y = sol.y[:, -1]
    return complex(y[0], y[1])


@pytest.mark.parametrize("rate, accel, c", TUNINGS[::2] + ((None, None, 1.0),), ids=str)
def test_turn_ends_agree_with_ode_integration(rate, accel, c):
    model = TurnModel(_tuning(rate, accel, c))
    d = np.array([1e-6, 1e-3, 0.2, 0.9 * model.L1, model.L1, 4.0, 6.2])
    E, _ = model.end_d(d)
    ref = np.array([_ode_end(model, x) for x in d])
    assert np.abs(E - ref).max() <= ODE_TOL


@pytest.mark.parametrize("rate, accel, c", TUNINGS, ids=str)
def test_the_length_table_and_slopes_agree_with_direct_quadrature(rate, accel, c):
    model = TurnModel(_tuning(rate, accel, c))
    l = np.random.default_rng(1).uniform(0.0, model.lmax, 400)
    d, E, dE, _ = model.end_l(l)
    _, Et, dEt, _ = LengthTable(model).end_l(l)
    assert np.abs(E - Et).max() <= TABLE_TOL
    assert np.abs(dE - dEt).max() <= 1e3 * TABLE_TOL  # (the table's slope: one order less)
    step = 1e-6  # the slope against central differences
    away = np.abs(l - 2.0 * model.L1) > 2 * step
    _, Ep, _, _ = model.end_l(l[away] + step)
    _, Em, _, _ = model.end_l(l[away] - step)
    assert np.abs((Ep - Em) / (2 * step) - dE[away]).max() <= 1e-7


def test_segments_integrate_to_the_turns_ends():
    model = TurnModel(_tuning(1.0, 2.0, 1.0))
    for d in (1e-4, 0.5, 3.0):
        if d < model.L1:
            L = float(model.l_of_d(np.array([d]))[0]) / 2.0
            segs = [("transition", L, 0.0, d / L), ("transition", L, d / L, 0.0)]
        else:
            segs = [
                ("transition", model.L1, 0.0, 1.0),
                ("arc", d - model.L1, 1.0, 1.0),
                ("transition", model.L1, 1.0, 0.0),
            ]
        x, y, th = integrate_segments(segs, (0.0, 0.0, 0.0), model.c)
        assert abs(complex(x, y) - model.end_d(np.array([d]))[0][0]) <= QUAD_TOL and abs(th - d) <= 1e-15


def _ccc_end(model, d1, d2, d3):
    E = lambda d: model.end_d(np.asarray(d, dtype=float))[0]  # noqa: E731
    return E(d1) + np.exp(1j * d1) * np.conj(E(d2)) + np.exp(1j * (d1 - d2)) * E(d3)


@pytest.mark.parametrize("rate, accel, c", TUNINGS, ids=str)
def test_the_ccc_scan_finds_built_paths_with_tiny_turns_or_shorter(rate, accel, c):
    """Built L R L paths whose turns are tiny (lengths below 0.3), small or large, any order: the
    scan finds each, or a path no longer."""
    model = TurnModel(_tuning(rate, accel, c))
    rng = np.random.default_rng(3)
    n = 60
    kinds = rng.integers(0, 3, (3, n))
    l = np.where(
        kinds == 0,
        rng.uniform(0.0, 0.3, (3, n)),
        np.where(
            kinds == 1, rng.uniform(0.3, 2.0 * model.L1, (3, n)), rng.uniform(2.0 * model.L1, model.lmax - 0.05, (3, n))
        ),
    )
    d = model.d_of_l(l)
    Q = _ccc_end(model, d[0], d[1], d[2])
    length, _, _ = CCCScan(model).best(Q, np.mod(d[0] - d[1] + d[2], TWO_PI))
    built = l.sum(axis=0)
    assert np.all(length <= built + LEN_TOL), np.flatnonzero(length > built + LEN_TOL)


def test_the_scans_find_the_paths_of_issue_18():
    """Limits 1, 1, 2 and c = 1: the LRL of 7.327 m (turns +0.004632, -3.702902, +0.015085) and the
    RLR of 13.098 m (-3.0354, +4.8314, -0.0128) exist, and no CSC path is as short."""
    model = TurnModel(_tuning(1.0, 2.0, 1.0))
    starts = np.array([[2.0, 1.0, -0.4], [0.5, -0.2, 2.6]])
    goals = np.array([[1.1, 0.3, 2.2], [1.4, 0.9, -1.9]])
    P, TH = normalise(starts, goals, 1.0)
    length, words, turns = CCCScan(model).best(P, TH)
    assert words == ["LRL", "RLR"]
    np.testing.assert_allclose(length, [7.327372775692, 13.097945605804], rtol=0, atol=1e-9)
    np.testing.assert_allclose(turns[:, 0], [0.004632, -3.702902, 0.015085], atol=1e-6)
    np.testing.assert_allclose(turns[:, 1], [-3.0354, 4.8314, -0.0128], atol=1e-4)
    csc, _, _ = CSCScan(model).best(P, TH)
    assert np.all(csc > length)


@pytest.mark.parametrize("rate, accel, c", TUNINGS[::2], ids=str)
def test_the_csc_scan_finds_built_paths(rate, accel, c):
    model = TurnModel(_tuning(rate, accel, c))
    rng = np.random.default_rng(5)
    n = 40
    scan = CSCScan(model)
    for word in ("LSL", "RSR", "LSR", "RSL"):
        s1, s2 = (1.0 if word[0] == "L" else -1.0), (1.0 if word[2] == "L" else -1.0)
        l1 = np.concatenate([rng.uniform(0.0, 0.3, n // 2), rng.uniform(0.3, model.lmax - 0.05, n - n // 2)])
        l2 = rng.uniform(0.0, model.lmax - 0.05, n)
        straight = rng.uniform(0.0, 2.0, n)
        t, q = model.d_of_l(l1), model.d_of_l(l2)
        E = lambda d, s: (lambda e: e if s > 0 else np.conj(e))(model.end_d(d)[0])  # noqa: E731
        P = E(t, s1) + np.exp(1j * s1 * t) * (straight + E(q, s2))
        length, _, _ = scan.best(P, np.mod(s1 * t + s2 * q, TWO_PI))
        assert np.all(length <= l1 + l2 + straight + LEN_TOL), word
