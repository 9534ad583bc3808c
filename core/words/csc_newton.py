"""CSC roots of many (query, word) pairs at once: Newton from the large-turn model.

A pair whose root has both turns large takes it in closed form (``core.words.csc_words``);
every other pair starts from the first turn of that closed form (both turns on their
circles whatever their size), or from its Dubins first arc (vectorised Dubins,
``core.dubins``) where the model has no root.  They take the same Newton steps
together on the turn chords from the pose table (vectorised interpolation), and a pair
that leaves the sub-interval of t on which q(t) is linear starts again across the wrap,
as ``core.words.fast_csc`` does one pair at a time.  Every result is then checked (residual,
straight >= 0, second turn in range): ``ok`` False means "no root found here", never a
wrong one, and the caller solves such pairs another way.

``core.planners.batch`` runs it for the far queries of a batch, where each word has exactly one
root; ``core.planners.near.near_best`` for near queries, where a word has at most one root too
(measured: none with two on 360 000 near queries at 6 tunings, away from the degenerate
goal equal to the start, which core.planners.two_pose answers itself; where both find a root it is
the grid's, to about 1e-13), but Newton reaches it for about 93 % of the pairs: the
others (a word without a root, about 7 %, or a root Newton misses, about 0.2 %) go to
the grid of ``core.planners.near``.

Residual (normalised frame, word signs s1, s2, first turn t, second q(t)):
    w(t) = exp(-i s1 t) p - chord(t) exp(-i s1 t/2) - chord(q) exp(i s2 q/2)
    g = Im w = 0, l = Re w >= 0,  q = base + slope*t.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from ..dubins import csc_first_arcs_batch
from ..geometry.angles import wrap_2pi
from ..geometry.pose_table import PoseTable
from .csc_words import large_csc_roots
from .fast_csc import LINE_TOL, NEWTON_ITERS, WRAP_NUDGE

__all__ = ["newton_csc", "NEWTON_STEPS", "S1", "S2"]

TWO_PI = 2.0 * math.pi

#: Newton steps at most per (query, word) pair, and the steps every pair takes; after
#: those, a pair whose last step was below CONVERGED_STEP (rad) stops: quadratic
#: convergence leaves an error of order step^2 (the scalar solver's rule, core.words.fast_csc).
NEWTON_STEPS = 6
FULL_STEPS = 3
#: Newton steps at most of a pair started again across a wrap (the scalar solver's
#: NEWTON_ITERS: it starts next to a turn of almost zero, where the chord's slope is steep).
WRAP_STEPS = NEWTON_ITERS
CONVERGED_STEP = 1e-9
#: The restarts across a wrap run vectorised from this many failed pairs on; fewer are left
#: failed (ok False), for the caller's fallback: core.planners.batch solves them one at a time as the
#: scalar solver does (these restarts included), core.planners.near on its grid (12 Newton steps on a
#: few pairs cost about 0.8 ms of numpy calls; from the model's seeds none of the benchmark's
#: 36 396 far pairs fails, 1 of 723 384 in a larger sample).
VECTOR_RESTARTS = 16
#: Residual (normalised, times max(1, |p|)) accepted as a root.
ROOT_TOL = 1e-10
_S1 = np.array([1.0, -1.0, 1.0, -1.0])  # CSC_WORDS = LSL, RSR, LSR, RSL
_S2 = np.array([1.0, -1.0, -1.0, 1.0])
#: The word signs of the columns of every array here (core.planners.two_pose.CSC_WORDS order).
S1, S2 = _S1, _S2


def newton_csc(table: PoseTable, p: np.ndarray, th: np.ndarray) -> tuple[np.ndarray, ...]:
    """Vectorised Newton for the 4 CSC words of every query; arrays (n, 4).

    A pair with both turns large takes its root in closed form: no seed, no Newton step,
    no residual on the table (the closed form's is zero to round-off), only the scalar
    solver's test of the straight (core.words.fast_csc.large_candidate).  Every other pair
    starts from the first turn of that model (both turns on their circles, whatever their
    size: 1.5e-3 rad from the root in the median on far queries), or where the model has
    no root from its Dubins first arc, as the scalar solver does, and takes FULL_STEPS
    steps; then only the pairs whose last step was at
    least CONVERGED_STEP (the scalar solver's stopping rule) take more, up to
    NEWTON_STEPS in all.  A pair that does not end at a valid root is started again
    across a wrap, as the scalar solver does (core.words.fast_csc): just inside the
    neighbouring sub-intervals of q, then from the mirrored first turn (from
    VECTOR_RESTARTS failed pairs on; fewer are left to the caller).
    """
    n = p.size
    ok = np.zeros(4 * n, dtype=bool)
    t, l, q, lens = np.zeros(4 * n), np.zeros(4 * n), np.zeros(4 * n), np.full(4 * n, np.nan)
    large, seeds = _large_roots(table, p, th)
    if large is not None:
        pair, tl, ql, ll = large
        ok[pair], t[pair], q[pair], l[pair] = True, tl, ql, ll
        lens[pair] = (table.L1 + tl) + ll + (table.L1 + ql)
    r = np.flatnonzero(~ok)  # the other pairs: Newton from the model's seeds
    if r.size:
        t0 = seeds[r]
        none = np.flatnonzero(np.isnan(t0))  # no model root: the Dubins first arc
        if none.size:
            qd = np.unique(r[none] // 4)
            arcs = np.full(4 * n, np.nan)
            arcs[(4 * qd[:, None] + np.arange(4)).ravel()] = csc_first_arcs_batch(
                p.real[qd], p.imag[qd], th[qd]
            ).ravel()
            t0[none] = arcs[r[none]]
        got = _newton_pairs(table, p[r // 4], th[r // 4], r % 4, t0)
        ok[r], t[r], l[r], q[r], lens[r] = got
    return tuple(a.reshape(n, 4) for a in (ok, t, l, q, lens))


def _newton_pairs(
    table: PoseTable, P: np.ndarray, TH: np.ndarray, col: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(ok, t, l, q, length) of (query, word) pairs (goal P, heading TH, column col into
    CSC_WORDS) by Newton from their seeds t (NaN: none, not solved)."""
    s1, s2 = _S1[col], _S2[col]
    slope = -s1 * s2
    seeded = np.isfinite(t)  # the pair has a seed to start from
    t = np.where(seeded, t, 0.0)
    base0 = s2 * TH
    q0 = wrap_2pi(base0 + slope * t)  # (-4 pi, 4 pi): np.mod's value
    base = q0 - slope * t  # q = base + slope t on the seed's sub-interval
    t0 = t
    lo, hi = _sub_intervals(base, slope)
    eb = np.exp(0.5j * s2 * base)
    ok, t = _iterate(table, P, s1, s2, base, eb, slope, t, lo, hi, seeded, NEWTON_STEPS)
    ok, l, q, lens = _finish(table, P, s1, s2, base, eb, slope, t, ok)
    f = np.nonzero(seeded & ~ok)[0]
    if f.size >= VECTOR_RESTARTS:
        # the three restarts of each failed pair (core.words.fast_csc._across_a_wrap, in its order)
        bs, ts, valid = [], [], []
        for shift in (TWO_PI, -TWO_PI):  # q across 0 or 2 pi
            b = base[f] + shift
            blo, bhi = _sub_intervals(b, slope[f])
            bs.append(b)
            ts.append(np.minimum(np.maximum(t0[f], blo + WRAP_NUDGE), bhi - WRAP_NUDGE))
            valid.append(bhi - blo > 2.0 * WRAP_NUDGE)
        tm = TWO_PI - t0[f]  # t across 0 or 2 pi: the mirrored start
        mirror = (tm > 0.0) & (tm < TWO_PI)
        tm = np.minimum(np.maximum(tm, WRAP_NUDGE), TWO_PI - WRAP_NUDGE)
        b = np.mod(base0[f] + slope[f] * tm, TWO_PI) - slope[f] * tm
        blo, bhi = _sub_intervals(b, slope[f])
        bs.append(b)
        ts.append(np.minimum(np.maximum(tm, blo + WRAP_NUDGE), bhi - WRAP_NUDGE))
        valid.append(mirror)
        g = np.tile(f, 3)
        B = np.concatenate(bs)
        glo, ghi = _sub_intervals(B, slope[g])
        geb = np.exp(0.5j * s2[g] * B)
        gok, gt = _iterate(
            table, P[g], s1[g], s2[g], B, geb, slope[g], np.concatenate(ts), glo, ghi, np.concatenate(valid), WRAP_STEPS
        )
        gok, gl, gq, glens = _finish(table, P[g], s1[g], s2[g], B, geb, slope[g], gt, gok)
        won = np.zeros(f.size, dtype=bool)
        for r in range(3):  # the first restart that ends at a root
            take = np.nonzero(~won & gok[r * f.size : (r + 1) * f.size])[0]
            k = r * f.size + take
            i = f[take]
            ok[i], t[i], l[i], q[i], lens[i] = True, gt[k], gl[k], gq[k], glens[k]
            won[take] = True
    return ok, t, l, q, lens


def _large_roots(
    table: PoseTable, p: np.ndarray, th: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None, np.ndarray]:
    """((pair index, t, q, l) of the (query, word) pairs whose root has both turns large and a
    straight of at least -LINE_TOL * max(1, |p|) (l then clipped at 0), or None; and every
    pair's Newton seed, the first turn of the large-turn model (NaN where it has none)).

    A pair with two such roots (not possible while Re b > 0, core.words.csc_words) iterates
    as the others do, and so does a pair whose straight is below that (as in the scalar
    solver, core.words.fast_csc.large_candidate)."""
    qi, wi, tl, ql, ll, first = large_csc_roots(table, p, th, _S1, _S2, line=True, seeds=True)
    seeds = first.ravel()
    if qi.size == 0:
        return None, seeds
    pair = qi * 4 + wi
    once = (np.bincount(pair, minlength=4 * p.size)[pair] == 1) & (ll >= -LINE_TOL * np.maximum(1.0, np.abs(p[qi])))
    if not once.any():
        return None, seeds
    return (pair[once], tl[once], ql[once], np.maximum(ll[once], 0.0)), seeds


def _sub_intervals(base: np.ndarray, slope: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The t in [0, 2 pi] where q = base + slope t is in [0, 2 pi] (arrays)."""
    lo = np.maximum(0.0, np.where(slope > 0, -base, (TWO_PI - base)) / slope)
    hi = np.minimum(TWO_PI, np.where(slope > 0, TWO_PI - base, -base) / slope)
    return lo, hi


def _iterate(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    base: np.ndarray,
    eb: np.ndarray,
    slope: np.ndarray,
    t: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    ok: np.ndarray,
    steps: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps of every pair inside its sub-interval [lo, hi] (eb = exp(i s2 base/2)): (ok, t).

    The active pairs' columns are gathered once, and again only when pairs stop (after
    FULL_STEPS): the same steps on the same values as gathering them at every step."""
    ok, t = ok.copy(), t.copy()
    act = np.nonzero(ok)[0]  # the pairs still iterating
    cols = [c[act] for c in (P, s1, s2, base, eb, slope, lo, hi)]
    ta, oka = t[act], ok[act]
    for it in range(steps):
        if act.size == 0:
            break
        Pa, s1a, s2a, ba, eba, sla, loa, hia = cols
        w, dg, _ = _wdg(table, Pa, s1a, s2a, ba, eba, sla, ta)
        step = w.imag / cast(np.ndarray, dg)  # deriv=True: dg is an array
        tn = ta - step
        oka = oka & np.isfinite(tn) & (tn >= loa) & (tn <= hia)
        ta = np.where(oka, tn, 0.0)
        if it + 1 >= FULL_STEPS:
            ok[act], t[act] = oka, ta
            going = oka & ~(np.abs(step) < CONVERGED_STEP)
            if not going.all():
                act, ta, oka = act[going], ta[going], oka[going]
                cols = [c[going] for c in cols]
            if act.size == 0:
                break
    ok[act], t[act] = oka, ta
    return ok, t


def _finish(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    base: np.ndarray,
    eb: np.ndarray,
    slope: np.ndarray,
    t: np.ndarray,
    ok: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The checks of the scalar solver on every pair's last t: (ok, line l, q, length)."""
    w, _, q = _wdg(table, P, s1, s2, base, eb, slope, t, deriv=False)
    scale = np.maximum(1.0, np.abs(P))
    ok = ok & (np.abs(w.imag) <= ROOT_TOL * scale) & (w.real >= -LINE_TOL * scale)
    ok &= (q >= 0.0) & (q <= TWO_PI)
    l = np.maximum(w.real, 0.0)
    lens = table.turn_length(t) + l + table.turn_length(np.clip(q, 0.0, TWO_PI))
    return ok, l, q, lens


def _turn1(
    table: PoseTable, s1: np.ndarray, eb: np.ndarray, t: np.ndarray, deriv: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Rotations and first-turn chord (and its slope, None unless ``deriv``) for all pairs
    with one complex exponential.

    e1 = exp(-i s1 t/2), exp(-i s1 t) = e1^2 and, since q = base + slope t with
    slope = -s1 s2, exp(i s2 q/2) = exp(i s2 base/2) e1 = eb e1.
    """
    e1 = np.exp(-0.5j * s1 * t)
    e0 = e1 * e1
    e2 = eb * e1
    if not deriv:
        return e1, e0, e2, table.chord_value(t, e1.real, -s1 * e1.imag), None
    c1, d1 = table.chord_cs(t, e1.real, -s1 * e1.imag)
    return e1, e0, e2, c1, d1


def _wdg(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    base: np.ndarray,
    eb: np.ndarray,
    slope: np.ndarray,
    t: np.ndarray,
    deriv: bool = True,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Residual w, dg/dt (None unless ``deriv``) and the second turn q of every pair."""
    with np.errstate(all="ignore"):
        q = base + slope * t
        e1, e0, e2, c1, d1 = _turn1(table, s1, eb, t, deriv)
        if not deriv:
            c2 = table.chord_value(np.clip(q, 0.0, TWO_PI), e2.real, s2 * e2.imag)
            return e0 * P - c1 * e1 - c2 * e2, None, q
        c2, d2 = table.chord_cs(np.clip(q, 0.0, TWO_PI), e2.real, s2 * e2.imag)
        w = e0 * P - c1 * e1 - c2 * e2
        d1 = cast(np.ndarray, d1)  # deriv: _turn1 gave the slope
        dw = (-1j * s1) * e0 * P - (d1 - 0.5j * s1 * c1) * e1 - slope * (d2 + 0.5j * s2 * c2) * e2
    return w, dw.imag, q
