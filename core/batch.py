"""Solving many two-pose problems of one shape at once, with array operations.

Far queries (poses more than ``FAR_FACTOR`` turn reaches apart: the common
case) have exactly one valid root of condition (15) per CSC word, next to the
Dubins solution of that word (``core.fast_csc``).  A pair whose root has both
turns large takes it in closed form (``core.csc_words``); all other (query,
word) pairs take the same Newton steps together: Dubins seeds from the vectorised
Dubins solver, the turn chords from the pose table by vectorised
interpolation, a fixed number of Newton steps, then a check of every result
(residual, straight >= 0, second turn in range).  A pair whose Newton run
did not end at a valid root is solved as the scalar solver solves it (Newton
from the Dubins arc, else the grid of ``core.near``, all such pairs of a word
together).  Near queries go to ``core.near`` all together, the code the scalar
solver runs with one query.  Only queries left without any candidate go to
:func:`core.planner.best_elements` one by one (its far fallback, or its
error): never a wrong answer.  The selection rule is the scalar solver's, so
results agree with it to round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .csc_words import large_csc_roots
from .dubins import csc_first_arcs_batch
from .errors import CoreError, InvalidInput
from .fast_csc import FAR_FACTOR, NEWTON_ITERS, WRAP_NUDGE, csc_far_word
from .near import csc_candidates, near_best
from .planner import (CSC_WORDS, MAX_NORMALISED_DISTANCE, SMOOTH_WORDS, best_candidate, best_elements,
                      is_straight_ahead, straight_word)
from .pose_table import PoseTable

__all__ = ["BatchResult", "solve_batch", "solve_many", "NEWTON_STEPS"]

TWO_PI = 2.0 * math.pi
#: Newton steps at most per (query, word) pair, and the steps every pair takes; after
#: those, a pair whose last step was below CONVERGED_STEP (rad) stops: quadratic
#: convergence leaves an error of order step^2 (the scalar solver's rule, core.fast_csc).
NEWTON_STEPS = 6
FULL_STEPS = 3
#: Newton steps at most of a pair started again across a wrap (the scalar solver's
#: NEWTON_ITERS: it starts next to a turn of almost zero, where the chord's slope is steep).
WRAP_STEPS = NEWTON_ITERS
CONVERGED_STEP = 1e-9
#: Residual (normalised, times max(1, |p|)) accepted as a root.
ROOT_TOL = 1e-10
_S1 = np.array([1.0, -1.0, 1.0, -1.0])     # CSC_WORDS = LSL, RSR, LSR, RSL
_S2 = np.array([1.0, -1.0, -1.0, 1.0])


@dataclass
class BatchResult:
    """Per query: word index into SMOOTH_WORDS, length (m), CSC turns and straight.

    ``t``, ``l``, ``q`` are normalised (k_max = 1) for the far queries solved by
    the vectorised Newton run (``vector`` True); the others carry their answer in
    ``scalar`` (index -> (length, word, elements) or a CoreError): the near
    queries from ``core.near`` (all of them at once), the rest from the scalar
    solver.
    """

    word: np.ndarray
    length: np.ndarray
    t: np.ndarray
    l: np.ndarray
    q: np.ndarray
    vector: np.ndarray
    scalar: dict
    k_max: float

    def elements(self, i: int):
        """(length m, word, normalised elements) of query i, or its CoreError."""
        if not self.vector[i]:
            return self.scalar[i]
        w = SMOOTH_WORDS[self.word[i]]
        j = CSC_WORDS.index(w)
        return (float(self.length[i]), w, (("T", float(_S1[j] * self.t[i])), ("S", float(self.l[i])),
                                           ("T", float(_S2[j] * self.q[i]))))


def _normalise(starts: np.ndarray, goals: np.ndarray, k: float):
    dx, dy = goals[:, 0] - starts[:, 0], goals[:, 1] - starts[:, 1]
    c, s = np.cos(starts[:, 2]), np.sin(starts[:, 2])
    p = k * ((c * dx + s * dy) + 1j * (-s * dx + c * dy))
    th = np.mod(goals[:, 2] - starts[:, 2], TWO_PI)
    return p, th


def _newton(table: PoseTable, p, th):
    """Vectorised Newton for the 4 CSC words of every query; arrays (n, 4).

    Every pair takes FULL_STEPS steps; then only the pairs whose last step was at
    least CONVERGED_STEP (the scalar solver's stopping rule) take more, up to
    NEWTON_STEPS in all.  A pair that does not end at a valid root is started again
    across a wrap, as the scalar solver does (core.fast_csc): just inside the
    neighbouring sub-intervals of q, then from the mirrored first turn.
    """
    n = p.size
    t = csc_first_arcs_batch(p.real, p.imag, th).ravel()        # the Dubins first arcs (CSC_WORDS)
    s1 = np.tile(_S1, n)
    s2 = np.tile(_S2, n)
    slope = -s1 * s2
    seeded = np.isfinite(t)                    # the word has a Dubins solution to start from
    t = np.where(seeded, t, 0.0)
    base0 = s2 * np.repeat(th, 4)
    q0 = np.mod(base0 + slope * t, TWO_PI)
    base = q0 - slope * t                      # q = base + slope t on the seed's sub-interval
    t0 = t.copy()
    # a pair whose one root has both turns large takes it in closed form (no Newton step)
    large = _large_roots(table, p, th)
    if large is not None:
        pair, tl, ql = large
        t[pair] = tl
        base[pair] = ql - slope[pair] * tl
    lo, hi = _sub_intervals(base, slope)
    P = np.repeat(p, 4)
    eb = np.exp(0.5j * s2 * base)
    ok = seeded.copy()
    if large is not None:
        ok[pair] = True
        newton = ok.copy()
        newton[pair] = False                   # the pairs that iterate
        rooted, t = _iterate(table, P, s1, s2, base, eb, slope, t, lo, hi, newton, NEWTON_STEPS)
        ok &= rooted | ~newton
    else:
        ok, t = _iterate(table, P, s1, s2, base, eb, slope, t, lo, hi, ok, NEWTON_STEPS)
    ok, l, q, lens = _finish(table, P, s1, s2, base, eb, slope, t, ok)
    f = np.nonzero(seeded & ~ok)[0]
    if f.size:
        # the three restarts of each failed pair (core.fast_csc._across_a_wrap, in its order)
        bs, ts, valid = [], [], []
        for shift in (TWO_PI, -TWO_PI):                   # q across 0 or 2 pi
            b = base[f] + shift
            blo, bhi = _sub_intervals(b, slope[f])
            bs.append(b)
            ts.append(np.minimum(np.maximum(t0[f], blo + WRAP_NUDGE), bhi - WRAP_NUDGE))
            valid.append(bhi - blo > 2.0 * WRAP_NUDGE)
        tm = TWO_PI - t0[f]                                # t across 0 or 2 pi: the mirrored start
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
        gok, gt = _iterate(table, P[g], s1[g], s2[g], B, geb, slope[g], np.concatenate(ts), glo, ghi,
                           np.concatenate(valid), WRAP_STEPS)
        gok, gl, gq, glens = _finish(table, P[g], s1[g], s2[g], B, geb, slope[g], gt, gok)
        won = np.zeros(f.size, dtype=bool)
        for r in range(3):                                 # the first restart that ends at a root
            take = np.nonzero(~won & gok[r * f.size:(r + 1) * f.size])[0]
            k = r * f.size + take
            i = f[take]
            ok[i], t[i], l[i], q[i], lens[i] = True, gt[k], gl[k], gq[k], glens[k]
            won[take] = True
    return tuple(a.reshape(n, 4) for a in (ok, t, l, q, lens))


def _large_roots(table: PoseTable, p, th):
    """(pair index, t, q) of the (query, word) pairs whose root has both turns large, or None.

    A pair with two such roots (not possible while Re b > 0, core.csc_words) iterates
    as the others do."""
    qi, wi, tl, ql = large_csc_roots(table, p, th, _S1, _S2)
    if qi.size == 0:
        return None
    pair = qi * 4 + wi
    once = np.bincount(pair, minlength=4 * p.size)[pair] == 1
    return pair[once], tl[once], ql[once]


def _sub_intervals(base, slope):
    """The t in [0, 2 pi] where q = base + slope t is in [0, 2 pi] (arrays)."""
    lo = np.maximum(0.0, np.where(slope > 0, -base, (TWO_PI - base)) / slope)
    hi = np.minimum(TWO_PI, np.where(slope > 0, TWO_PI - base, -base) / slope)
    return lo, hi


def _iterate(table, P, s1, s2, base, eb, slope, t, lo, hi, ok, steps):
    """Newton steps of every pair inside its sub-interval [lo, hi] (eb = exp(i s2 base/2)): (ok, t)."""
    ok, t = ok.copy(), t.copy()
    act = np.nonzero(ok)[0]                    # the pairs still iterating
    for it in range(steps):
        if act.size == 0:
            break
        w, dg, _ = _wdg(table, P[act], s1[act], s2[act], base[act], eb[act], slope[act], t[act])
        step = w.imag / dg
        ta = t[act] - step
        good = ok[act] & np.isfinite(ta) & (ta >= lo[act]) & (ta <= hi[act])
        ok[act] = good
        t[act] = np.where(good, ta, 0.0)
        if it + 1 >= FULL_STEPS:
            act = act[good & ~(np.abs(step) < CONVERGED_STEP)]
            if act.size == 0:
                break
    return ok, t


def _finish(table, P, s1, s2, base, eb, slope, t, ok):
    """The checks of the scalar solver on every pair's last t: (ok, line l, q, length)."""
    w, _, q = _wdg(table, P, s1, s2, base, eb, slope, t, deriv=False)
    scale = np.maximum(1.0, np.abs(P))
    ok = ok & (np.abs(w.imag) <= ROOT_TOL * scale) & (w.real >= -1e-12 * scale)
    ok &= (q >= 0.0) & (q <= TWO_PI)
    l = np.maximum(w.real, 0.0)
    lens = table.turn_length(t) + l + table.turn_length(np.clip(q, 0.0, TWO_PI))
    return ok, l, q, lens


def _turn1(table, s1, eb, t, deriv=True):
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


def _wdg(table, P, s1, s2, base, eb, slope, t, deriv=True):
    """Residual w, dg/dt (None unless ``deriv``) and the second turn q of every pair."""
    with np.errstate(all="ignore"):
        q = base + slope * t
        e1, e0, e2, c1, d1 = _turn1(table, s1, eb, t, deriv)
        if not deriv:
            c2 = table.chord_value(np.clip(q, 0.0, TWO_PI), e2.real, s2 * e2.imag)
            return e0 * P - c1 * e1 - c2 * e2, None, q
        c2, d2 = table.chord_cs(np.clip(q, 0.0, TWO_PI), e2.real, s2 * e2.imag)
        w = e0 * P - c1 * e1 - c2 * e2
        dw = (-1j * s1) * e0 * P - (d1 - 0.5j * s1 * c1) * e1 - slope * (d2 + 0.5j * s2 * c2) * e2
    return w, dw.imag, q


def _choose(lens, ok, cols):
    """Per row of (n, 4) CSC lengths, the column (into CSC_WORDS) that
    ``core.planner.best_candidate`` picks among the valid ones of ``cols``: the shortest,
    and where another is within 2e-12 of it, the scalar solver's rank (length rounded by
    Python's round to 1e-12, then the word's place in SMOOTH_WORDS) decides, in Python.
    A row without a valid column gets cols[0]."""
    cols = np.asarray(cols)
    L = np.where(ok[:, cols], lens[:, cols], np.inf)
    L = np.where(np.isnan(L), np.inf, L)
    best = np.argmin(L, axis=1)
    m = L[np.arange(L.shape[0]), best]
    tie = np.nonzero(((L <= (m + 2e-12)[:, None]).sum(axis=1) > 1) & np.isfinite(m))[0]
    for r in tie.tolist():
        near = [(float(L[r, j]), CSC_WORDS[c], j) for j, c in enumerate(cols.tolist()) if L[r, j] <= m[r] + 2e-12]
        best[r] = best_candidate(near)[2]
    return cols[best]


def _put(ok, lens, tt, ll, qq, r, col, cand) -> None:
    """Store a scalar candidate (length, word, elements) of a CSC word in the Newton arrays."""
    ok[r, col] = True
    lens[r, col] = cand[0]
    tt[r, col], ll[r, col], qq[r, col] = abs(cand[2][0][1]), cand[2][1][1], abs(cand[2][2][1])


def solve_batch(table: PoseTable, starts, goals, words=None) -> BatchResult:
    """Solve N queries (arrays (N, 3) of x m, y m, heading rad) with one shape."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    n = starts.shape[0]
    k = table.tuning.k_max
    p, th = _normalise(starts, goals, k)
    word = np.zeros(n, dtype=np.int64)
    length = np.full(n, np.nan)
    t = np.zeros(n)
    l = np.zeros(n)
    q = np.zeros(n)
    vector = np.zeros(n, dtype=bool)
    allowed = list(CSC_WORDS if words is None else [w for w in words if w in CSC_WORDS])
    # a goal straight ahead: the straight line (core.planner.is_straight_ahead), turns of zero
    straight = straight_word(allowed)
    if straight is not None:
        ahead = is_straight_ahead(p, th) & (np.abs(p) <= MAX_NORMALISED_DISTANCE)
        word[ahead] = SMOOTH_WORDS.index(straight)
        l[ahead] = p.real[ahead]
        length[ahead] = l[ahead] / k
        vector[ahead] = True
    far = (np.abs(p) > FAR_FACTOR * table.reach) & (np.abs(p) <= MAX_NORMALISED_DISTANCE) & ~vector
    if far.any() and allowed:
        idx = np.nonzero(far)[0]
        ok, tt, ll, qq, lens = _newton(table, p[idx], th[idx])
        cols = [CSC_WORDS.index(w) for w in allowed]
        # a (query, word) pair whose Newton run did not end at a valid root is solved
        # as the scalar solver solves it: Newton from the Dubins arc, else the grid
        # (core.near, all such pairs of one word together)
        grid: dict = {}
        for r, c in zip(*np.nonzero(~ok[:, cols])):
            col = cols[c]
            cand = csc_far_word(table, complex(p[idx[r]]), float(th[idx[r]]), CSC_WORDS[col])
            if cand is None:
                grid.setdefault(col, []).append(r)
            else:
                _put(ok, lens, tt, ll, qq, r, col, cand)
        for col, rows in grid.items():
            rows = np.array(rows)
            found = csc_candidates(table, p[idx[rows]], th[idx[rows]], [CSC_WORDS[col]])
            for r, cands in zip(rows, found):
                if cands:
                    _put(ok, lens, tt, ll, qq, r, col, best_candidate(cands))
        good = ok[:, cols].all(axis=1)             # every allowed word has its root
        sel = _choose(lens, ok, cols)
        r = np.arange(idx.size)
        gi = idx[good]
        word[gi] = np.array([SMOOTH_WORDS.index(w) for w in CSC_WORDS])[sel[good]]
        length[gi] = lens[r, sel][good] / k
        t[gi], l[gi], q[gi] = tt[r, sel][good], ll[r, sel][good], qq[r, sel][good]
        vector[gi] = True
    scalar = {}
    near = (np.abs(p) <= FAR_FACTOR * table.reach) & ~vector
    allowed_all = SMOOTH_WORDS if words is None else tuple(words)
    if near.any() and all(w in SMOOTH_WORDS for w in allowed_all):
        # every near query at once (core.near); the scalar solver calls the same code with one
        idx = np.nonzero(near)[0]
        for i, best in zip(idx.tolist(), near_best(table, p[idx], th[idx], allowed_all)):
            if best is not None:
                scalar[i] = (best[0] / k, best[1], best[2])
    for i in np.nonzero(~vector)[0]:
        if int(i) in scalar:
            continue
        try:
            scalar[int(i)] = best_elements(table, tuple(starts[i]), tuple(goals[i]), words)
        except CoreError as exc:
            scalar[int(i)] = exc
    return BatchResult(word, length, t, l, q, vector, scalar, k)


def solve_many(table: PoseTable, starts, goals, words=None) -> list:
    """Per query (length m, word, elements) -- as best_elements returns -- or a CoreError."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    res = solve_batch(table, starts, goals, words)
    return [res.elements(i) for i in range(starts.shape[0])]
