"""CSC words for far poses by safeguarded Newton from the Dubins solution.

For poses farther apart than three turn reaches, no CCC or dip word can be
shorter than a CSC word and every CSC word has exactly one root of condition
(15) with a straight of length >= 0 (checked over thousands of random far
pairs in the tests against the grid-bracketing solver of ``core.planner``).
The root lies near the Dubins solution of the same word, so instead of
bracketing on a grid we run Newton from the Dubins first arc, in plain Python
with the pose table's scalar interpolants.  Any word where this does not end
at a valid root (about 1.5% of random far pairs: the root is across a wrap of
t or of the second turn) returns None, and the caller solves it with the grid
method: never a wrong answer.

Residual (normalised frame, word signs s1, s2, first turn t, second q(t)):
    w(t) = exp(-i s1 t) p - chord(t) exp(-i s1 t/2) - chord(q) exp(i s2 q/2)
    g = Im w = 0, l = Re w >= 0,  q = base + slope*t.
"""

from __future__ import annotations

import math

from . import dubins as _dub
from .pose_table import PoseTable

__all__ = ["csc_far_word", "FAR_FACTOR"]

TWO_PI = 2.0 * math.pi
#: Poses count as far when |p| > FAR_FACTOR * (largest turn chord).
FAR_FACTOR = 3.0
NEWTON_ITERS = 12
_SIGN = {"L": 1.0, "R": -1.0}


def _dubins_first_arc(p: complex, th: float, word: str) -> float | None:
    a, b, d = _dub._normalise((0.0, 0.0, 0.0), (p.real, p.imag, th), 1.0)
    side = 1.0 if word[0] == "L" else -1.0
    sol = _dub._csc_same(a, b, d, side) if word[0] == word[2] else _dub._csc_opposite(a, b, d, side)
    return None if sol is None else sol[0]


def _wg(table: PoseTable, p: complex, s1, s2, base, slope, t):
    """(w, dg/dt, q) at t: the residual, the derivative of its imaginary part."""
    q = base + slope * t
    c1, d1 = table.chord_scalar(t)
    c2, d2 = table.chord_scalar(q)
    e0 = complex(math.cos(s1 * t), -math.sin(s1 * t))
    e1 = complex(math.cos(0.5 * s1 * t), -math.sin(0.5 * s1 * t))
    e2 = complex(math.cos(0.5 * s2 * q), math.sin(0.5 * s2 * q))
    w = e0 * p - c1 * e1 - c2 * e2
    dw = (-1j * s1) * e0 * p - (d1 - 0.5j * s1 * c1) * e1 - slope * (d2 + 0.5j * s2 * c2) * e2
    return w, dw.imag, q


def csc_far_word(table: PoseTable, p: complex, th: float, word: str):
    """(length, word, elements) of the valid root next to the Dubins solution, or None.

    None when Newton from the Dubins first arc leaves the sub-interval on which q(t)
    is linear or does not converge (the root is then across a wrap of t or q, e.g.
    a turn of almost 2 pi): the caller solves the word on the grid (``core.near``).
    """
    s1, s2 = _SIGN[word[0]], _SIGN[word[2]]
    t0 = _dubins_first_arc(p, th, word)
    if t0 is None:
        return None
    slope = -s1 * s2
    base0 = s2 * th
    # the sub-interval of t containing t0 on which q(t) = base + slope t stays in [0, 2 pi)
    q0 = (base0 + slope * t0) % TWO_PI
    base = q0 - slope * t0
    lo = max(0.0, (0.0 - base) / slope if slope > 0 else (TWO_PI - base) / slope)
    hi = min(TWO_PI, (TWO_PI - base) / slope if slope > 0 else (0.0 - base) / slope)
    lo, hi = min(lo, t0), max(hi, t0)
    t = _newton(table, p, s1, s2, base, slope, t0, lo, hi)
    if t is None:
        return None
    return _candidate(table, p, s1, s2, base, slope, t, word)


def _newton(table, p, s1, s2, base, slope, t, lo, hi):
    """Plain Newton from the Dubins arc; None unless it converges inside [lo, hi]."""
    for _ in range(NEWTON_ITERS):
        w, dg, _ = _wg(table, p, s1, s2, base, slope, t)
        if dg == 0.0 or not math.isfinite(dg):
            return None
        step = w.imag / dg
        t -= step
        if not (lo <= t <= hi):
            return None
        if abs(step) < 1e-13:
            # one more step: the answer is then as exact as the table
            w, dg, _ = _wg(table, p, s1, s2, base, slope, t)
            return t - w.imag / dg if dg else t
    return None


def _candidate(table, p, s1, s2, base, slope, t, word):
    w, _, q = _wg(table, p, s1, s2, base, slope, t)
    scale = max(1.0, abs(p))
    if abs(w.imag) > 1e-10 * scale or w.real < -1e-12 * scale or not (0.0 <= q <= TWO_PI):
        return None
    l = max(w.real, 0.0)
    length = table.turn(t).length + l + table.turn(q).length
    return length, word, (("T", s1 * t), ("S", l), ("T", s2 * q))
