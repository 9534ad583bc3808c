"""Tests of core.words.rtsafe: the vectorised safeguarded Newton on brackets.

References: closed-form roots; and the two implementations of the same steps (numpy for
many brackets, plain Python for up to FEW_BRACKETS) against each other, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoothpath.core.words.rtsafe import FEW_BRACKETS, rtsafe

ITERS = 60
XTOL = 1e-15
#: Max |root - closed form| (the roots below are O(1)).
ROOT_TOL = 4e-16


def _cubic(c):
    """f(x) = x^3 - c (one root, c^(1/3)) and its derivative, per bracket i."""

    def f_df(x, i):
        return x**3 - c[i], 3.0 * x**2

    return f_df


def _brackets(n, seed=3):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0.05, 8.0, n)
    root = np.cbrt(c)
    a = root - rng.uniform(1e-3, 1.0, n)
    b = root + rng.uniform(1e-3, 1.5, n)
    flip = rng.random(n) < 0.5  # either orientation of f(a) f(b) < 0
    a, b = np.where(flip, b, a), np.where(flip, a, b)
    return c, root, a, b


@pytest.mark.parametrize("n", [1, 5, FEW_BRACKETS, FEW_BRACKETS + 1, 200])
def test_roots_of_a_cubic_to_the_last_bits(n):
    c, root, a, b = _brackets(n)
    f_df = _cubic(c)
    fa, _ = f_df(a, np.arange(n))
    fb, _ = f_df(b, np.arange(n))
    x = rtsafe(f_df, a.copy(), b.copy(), fa, fb, ITERS, XTOL)
    assert x.shape == (n,)
    assert np.max(np.abs(x - root)) <= ROOT_TOL * np.max(root)


def test_few_brackets_take_the_same_steps_as_many_bit_for_bit():
    """The plain-Python path (at most FEW_BRACKETS brackets) and the numpy path (more) give the
    same roots to the bit, also for brackets with a zero at an end, a flat start (the secant
    point undefined) and a derivative of zero where Newton must bisect."""
    n = 3 * FEW_BRACKETS
    c, _, a, b = _brackets(n, seed=11)
    fa, _ = _cubic(c)(a, np.arange(n))
    fb, _ = _cubic(c)(b, np.arange(n))
    # a zero at an end (the root itself), either end
    a[0], fa[0] = 1.0, 0.0
    c[0], b[0], fb[0] = 1.0, 2.0, 7.0
    c[1], a[1], fa[1], b[1], fb[1] = 8.0, 1.0, -7.0, 2.0, 0.0
    # f(x) = x^3 - c on [-1, 1] with c = 0: Newton's first step from the secant point (0)
    c[2], a[2], b[2] = 0.0, -1.0, 1.0
    fa[2], fb[2] = -1.0, 1.0
    many = rtsafe(_cubic(c), a.copy(), b.copy(), fa.copy(), fb.copy(), ITERS, XTOL)
    for start in range(0, n, FEW_BRACKETS):
        part = slice(start, start + FEW_BRACKETS)
        cp = c[part]
        few = rtsafe(_cubic(cp), a[part].copy(), b[part].copy(), fa[part].copy(), fb[part].copy(), ITERS, XTOL)
        assert np.array_equal(few, many[part])
    assert many[0] == 1.0 and many[1] == 2.0
    assert abs(many[2]) <= 1e-5  # a triple root: slow, but inside the bracket


def test_no_bracket_gives_no_root():
    x = rtsafe(_cubic(np.zeros(0)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0), ITERS, XTOL)
    assert x.shape == (0,)


def test_a_root_of_cos_in_each_of_many_brackets():
    k = np.arange(40)
    a, b = k * math.pi + 0.1, k * math.pi + 3.0  # one root, pi/2 + k pi, in each

    def f_df(x, i):
        return np.cos(x), -np.sin(x)

    fa, _ = f_df(a, k)
    fb, _ = f_df(b, k)
    for sel in (slice(0, 3), slice(0, 40)):
        x = rtsafe(f_df, a[sel].copy(), b[sel].copy(), fa[sel], fb[sel], ITERS, XTOL)
        exact = 0.5 * math.pi + k[sel] * math.pi
        assert np.max(np.abs(x - exact) / exact) <= ROOT_TOL


def test_a_csc_root_at_round_off_with_a_small_slope_stops(monkeypatch):
    """A measured near query: one CSC root where g' = 0.065, so Newton's steps at round-off
    (1e-16 / g' ~ 1.7e-15) stay above xtol; the stall rule ends it (41 rounds before, now 6)."""
    import smoothpath.core.planners.near as near
    from smoothpath.core.geometry.pose_table import PoseTable
    from smoothpath.core.planners.two_pose import CSC_WORDS
    from smoothpath.core.shapes.tuning import Limits, tune

    table = PoseTable(tune(Limits(1.0, 1.0)))
    P, TH = np.array([-0.07352663800746247 + 0.08950391214787498j]), np.array([5.053694573315248])
    rounds = []
    orig = near.rtsafe

    def counted(f_df, *args):
        def g(x, i):
            rounds.append(i.size)
            return f_df(x, i)

        return orig(g, *args)

    monkeypatch.setattr(near, "rtsafe", counted)
    found = near.csc_candidates(table, P, TH, CSC_WORDS)[0]
    assert found and len(rounds) <= 12, rounds
    w = near._w_tq(
        table,
        np.full(len(found), P[0]),
        np.array([1.0 if c[1][0] == "L" else -1.0 for c in found]),
        np.array([1.0 if c[1][2] == "L" else -1.0 for c in found]),
        np.array([abs(c[2][0][1]) for c in found]),
        np.array([abs(c[2][2][1]) for c in found]),
    )
    assert np.max(np.abs(w.imag)) <= 1e-14
