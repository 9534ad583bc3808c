"""CSC words for far poses by Newton from the large-turn model's closed form.

For poses farther apart than three turn reaches, no CCC or dip word can be
shorter than a CSC word and every CSC word has exactly one root of condition
(15) with a straight of length >= 0 (checked over thousands of random far
pairs in the tests against the grid-bracketing solver of ``core.planners.two_pose``).
Where that root has both turns large it is in closed form
(:func:`core.words.csc_words.closed_form_root`: most words of random far pairs).  Else
it lies near that closed form's first turn (the model with both turns on their
circles: about 1.5e-3 rad from the root in the median), so instead of
bracketing on a grid we run Newton from there (from the Dubins first arc where
the model has no root), in plain Python with the pose table's scalar
interpolants.  Where Newton leaves the sub-interval of t on which q(t) is linear
(the root across a wrap of t or of the second turn from the seed: rare from the
model, about 0.6 % of the words of far pairs from the Dubins arc), it restarts
just inside the other side.  Any word where this does not end at a valid root
returns None, and the caller solves it with the grid method: never a wrong answer.

Residual (normalised frame, word signs s1, s2, first turn t, second q(t)):
    w(t) = exp(-i s1 t) p - chord(t) exp(-i s1 t/2) - chord(q) exp(i s2 q/2)
    g = Im w = 0, l = Re w >= 0,  q = base + slope*t.
"""

from __future__ import annotations

import math

from .. import dubins as _dub
from ..geometry.pose_table import PoseTable
from .candidates import Candidate
from .csc_words import closed_form_root

__all__ = ["csc_far_word", "FAR_FACTOR"]

TWO_PI = 2.0 * math.pi
#: Poses count as far when |p| > FAR_FACTOR * (largest turn chord).
FAR_FACTOR = 3.0
NEWTON_ITERS = 12
#: A Newton step below this (rad) ends the iteration: convergence is quadratic, so
#: the error left after it is of order step^2 (< 1e-17 rad), below the table's.
CONVERGED_STEP = 1e-9
#: Newton across a wrap starts this far (rad) inside the other sub-interval.
WRAP_NUDGE = 1e-6
#: A root's straight may be this much below 0 (normalised, times max(1, |p|)); it is then 0.
LINE_TOL = 1e-12
_SIGN = {"L": 1.0, "R": -1.0}


def _dubins_first_arc(p: complex, th: float, word: str) -> float | None:
    a, b, d = _dub._normalise((0.0, 0.0, 0.0), (p.real, p.imag, th), 1.0)
    side = 1.0 if word[0] == "L" else -1.0
    sol = _dub._csc_same(a, b, d, side) if word[0] == word[2] else _dub._csc_opposite(a, b, d, side)
    return None if sol is None else sol[0]


def _wg(
    table: PoseTable, p: complex, s1: float, s2: float, base: float, slope: float, t: float
) -> tuple[complex, float, float]:
    """(w, dg/dt, q) at t: the residual, the derivative of its imaginary part.

    Four trigonometric calls: cos and sin of t/2 and q/2 give exp(-i s1 t/2), its
    square exp(-i s1 t), exp(i s2 q/2) and the large-turn chords.
    """
    q = base + slope * t
    ct, st = math.cos(0.5 * t), math.sin(0.5 * t)
    cq, sq = math.cos(0.5 * q), math.sin(0.5 * q)
    c1, d1 = table.chord_scalar_cs(t, ct, st)
    c2, d2 = table.chord_scalar_cs(q, cq, sq)
    e1 = complex(ct, -s1 * st)
    e0 = e1 * e1
    e2 = complex(cq, s2 * sq)
    w = e0 * p - c1 * e1 - c2 * e2
    dw = (-1j * s1) * e0 * p - (d1 - 0.5j * s1 * c1) * e1 - slope * (d2 + 0.5j * s2 * c2) * e2
    return w, dw.imag, q


def csc_far_word(table: PoseTable, p: complex, th: float, word: str) -> Candidate | None:
    """(length, word, elements) of the valid root next to the Dubins solution, or None.

    None when Newton from the Dubins first arc leaves the sub-interval on which q(t)
    is linear or does not converge (the root is then across a wrap of t or q, e.g.
    a turn of almost 2 pi): the caller solves the word on the grid (``core.planners.near``).
    """
    s1, s2 = _SIGN[word[0]], _SIGN[word[2]]
    slope = -s1 * s2
    model = closed_form_root(table, p, th, s1, s2)  # the turns on their circles
    if model is not None and model[0] >= table.L1 and model[1] >= table.L1:
        c = large_candidate(table, p, model, word)  # both turns large: the root itself
        if c is not None:
            return c
    # Newton from the model's first turn (next to the root where a turn is small), else
    # from the Dubins arc
    t0 = model[0] if model is not None else _dubins_first_arc(p, th, word)
    if t0 is None:
        return None
    base0 = s2 * th
    # the sub-interval of t containing t0 on which q(t) = base + slope t stays in [0, 2 pi)
    q0 = (base0 + slope * t0) % TWO_PI
    base = q0 - slope * t0
    lo, hi = _sub_interval(base, slope)
    lo, hi = min(lo, t0), max(hi, t0)
    t = _newton(table, p, s1, s2, base, slope, t0, lo, hi)
    if t is not None:
        return _candidate(table, p, s1, s2, base, slope, t, word)
    return _across_a_wrap(table, p, s1, s2, base0, slope, t0, base, word)


def _sub_interval(base: float, slope: float) -> tuple[float, float]:
    """The t in [0, 2 pi] where q = base + slope t is in [0, 2 pi]."""
    a, b = (0.0 - base) / slope, (TWO_PI - base) / slope
    return max(0.0, min(a, b)), min(TWO_PI, max(a, b))


def _across_a_wrap(
    table: PoseTable,
    p: complex,
    s1: float,
    s2: float,
    base0: float,
    slope: float,
    t0: float,
    base: float,
    word: str,
) -> Candidate | None:
    """The root next to the Dubins arc but across a wrap: of q (a neighbouring sub-interval of
    t) or of t itself (the Dubins arc next to 0 and the root next to 2 pi, or the reverse).

    Newton starts just inside the other side (WRAP_NUDGE from its end, where a turn of
    almost zero has a chord of infinite slope); the root found must still pass
    :func:`_candidate`.  None when no start converges (the caller then uses the grid).
    """
    starts = []
    for b in (base + TWO_PI, base - TWO_PI):  # q across 0 or 2 pi
        lo, hi = _sub_interval(b, slope)
        if hi - lo > 2.0 * WRAP_NUDGE:
            starts.append((b, lo, hi, min(max(t0, lo + WRAP_NUDGE), hi - WRAP_NUDGE)))
    ts = TWO_PI - t0  # t across 0 or 2 pi: the mirrored start
    if 0.0 < ts < TWO_PI:
        ts = min(max(ts, WRAP_NUDGE), TWO_PI - WRAP_NUDGE)
        q = (base0 + slope * ts) % TWO_PI
        b = q - slope * ts
        lo, hi = _sub_interval(b, slope)
        starts.append((b, lo, hi, min(max(ts, lo + WRAP_NUDGE), hi - WRAP_NUDGE)))
    for b, lo, hi, t_start in starts:
        t = _newton(table, p, s1, s2, b, slope, t_start, lo, hi)
        if t is not None:
            c = _candidate(table, p, s1, s2, b, slope, t, word)
            if c is not None:
                return c
    return None


def _newton(
    table: PoseTable, p: complex, s1: float, s2: float, base: float, slope: float, t: float, lo: float, hi: float
) -> float | None:
    """Plain Newton from the Dubins arc; None unless it converges inside [lo, hi]."""
    for _ in range(NEWTON_ITERS):
        w, dg, _ = _wg(table, p, s1, s2, base, slope, t)
        if dg == 0.0 or not math.isfinite(dg):
            return None
        step = w.imag / dg
        t -= step
        if not (lo <= t <= hi):
            return None
        if abs(step) < CONVERGED_STEP:
            return t
    return None


def large_candidate(table: PoseTable, p: complex, root: tuple[float, float, float], word: str) -> Candidate | None:
    """(length, word, elements) of a closed-form root (t, q, l) with both turns large, or None
    where its straight is below -LINE_TOL * max(1, |p|) (:func:`_candidate`'s test; the
    residual is the closed form's, zero to round-off: both turns end on their circles)."""
    t, q, l = root
    if l < -LINE_TOL * max(1.0, abs(p)):
        return None
    l = max(l, 0.0)
    s1, s2 = _SIGN[word[0]], _SIGN[word[2]]
    return (table.L1 + t) + l + (table.L1 + q), word, (("T", s1 * t), ("S", l), ("T", s2 * q))


def _candidate(
    table: PoseTable, p: complex, s1: float, s2: float, base: float, slope: float, t: float, word: str
) -> Candidate | None:
    w, _, q = _wg(table, p, s1, s2, base, slope, t)
    scale = max(1.0, abs(p))
    if abs(w.imag) > 1e-10 * scale or w.real < -LINE_TOL * scale or not (0.0 <= q <= TWO_PI):
        return None
    l = max(w.real, 0.0)
    length = table.turn_length_scalar(t) + l + table.turn_length_scalar(q)
    return length, word, (("T", s1 * t), ("S", l), ("T", s2 * q))
