"""Solving many two-pose problems of one shape at once, with array operations.

Far queries (poses more than ``FAR_FACTOR`` turn reaches apart: the common
case) have exactly one valid root of condition (15) per CSC word (``core.words.fast_csc``).
A pair whose root has both turns large takes it in closed form (``core.words.csc_words``);
all other (query, word) pairs take the same Newton steps together
(``core.words.csc_newton``: seeds from that closed form, the turn chords from the pose
table by vectorised interpolation, then a check of every result: residual,
straight >= 0, second turn in range).  A pair whose Newton run
did not end at a valid root is solved as the scalar solver solves it (Newton
from the same seed, else the grid of ``core.planners.near``, every such pair a column
of one grid).  Near queries go to ``core.planners.near`` all together, the code the scalar
solver runs with one query (its CSC Newton, from 33 near queries on, in the far
queries' run, where each pair takes the steps it would take alone; one pair at a time
below: the same roots to round-off).  Only queries left without any candidate go to
:func:`core.planners.two_pose.best_elements` one by one (its far fallback, or its
error): never a wrong answer.  The selection rule is the scalar solver's, so
results agree with it to round-off.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import CoreError
from ..geometry.pose_table import PoseTable
from ..words.candidates import Candidate
from ..words.csc_newton import S1 as _S1
from ..words.csc_newton import S2 as _S2
from ..words.csc_newton import newton_csc
from ..words.fast_csc import FAR_FACTOR, csc_far_word
from .near import SCALAR_CSC_QUERIES, _candidate, _csc_pair_roots, near_best
from .two_pose import (
    CSC_WORDS,
    MAX_NORMALISED_DISTANCE,
    SMOOTH_WORDS,
    best_candidate,
    best_elements,
    is_straight_ahead,
    straight_word,
)

__all__ = ["BatchResult", "solve_batch", "solve_many"]

TWO_PI = 2.0 * math.pi


@dataclass
class BatchResult:
    """Per query: word index into SMOOTH_WORDS, length (m), CSC turns and straight.

    ``t``, ``l``, ``q`` are normalised (k_max = 1) for the far queries solved by
    the vectorised Newton run (``vector`` True); the others carry their answer in
    ``scalar`` (index -> (length, word, elements) or a CoreError): the near
    queries from ``core.planners.near`` (all of them at once), the rest from the scalar
    solver.
    """

    word: np.ndarray
    length: np.ndarray
    t: np.ndarray
    l: np.ndarray
    q: np.ndarray
    vector: np.ndarray
    scalar: dict[int, Candidate | CoreError]
    k_max: float

    def elements(self, i: int) -> Candidate | CoreError:
        """(length m, word, normalised elements) of query i, or its CoreError."""
        if not self.vector[i]:
            return self.scalar[i]
        w = SMOOTH_WORDS[self.word[i]]
        j = CSC_WORDS.index(w)
        return (
            float(self.length[i]),
            w,
            (("T", float(_S1[j] * self.t[i])), ("S", float(self.l[i])), ("T", float(_S2[j] * self.q[i]))),
        )


def _normalise(starts: np.ndarray, goals: np.ndarray, k: float) -> tuple[np.ndarray, np.ndarray]:
    dx, dy = goals[:, 0] - starts[:, 0], goals[:, 1] - starts[:, 1]
    c, s = np.cos(starts[:, 2]), np.sin(starts[:, 2])
    p = k * ((c * dx + s * dy) + 1j * (-s * dx + c * dy))
    th = np.mod(goals[:, 2] - starts[:, 2], TWO_PI)
    return p, th


def _choose(lens: np.ndarray, ok: np.ndarray, cols: Sequence[int] | np.ndarray) -> np.ndarray:
    """Per row of (n, 4) CSC lengths, the column (into CSC_WORDS) that
    ``core.planners.two_pose.best_candidate`` picks among the valid ones of ``cols``: the shortest,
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


def _put(
    ok: np.ndarray,
    lens: np.ndarray,
    tt: np.ndarray,
    ll: np.ndarray,
    qq: np.ndarray,
    r: int,
    col: int,
    cand: Candidate,
) -> None:
    """Store a scalar candidate (length, word, elements) of a CSC word in the Newton arrays."""
    ok[r, col] = True
    lens[r, col] = cand[0]
    tt[r, col], ll[r, col], qq[r, col] = abs(cand[2][0][1]), cand[2][1][1], abs(cand[2][2][1])


def solve_batch(
    table: PoseTable, starts: ArrayLike, goals: ArrayLike, words: Collection[str] | None = None
) -> BatchResult:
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
    # a goal straight ahead: the straight line (core.planners.two_pose.is_straight_ahead), turns of zero
    straight = straight_word(allowed)
    if straight is not None:
        ahead = is_straight_ahead(p, th) & (np.abs(p) <= MAX_NORMALISED_DISTANCE)
        word[ahead] = SMOOTH_WORDS.index(straight)
        l[ahead] = p.real[ahead]
        length[ahead] = l[ahead] / k
        vector[ahead] = True
    far = (np.abs(p) > FAR_FACTOR * table.reach) & (np.abs(p) <= MAX_NORMALISED_DISTANCE) & ~vector
    near = (np.abs(p) <= FAR_FACTOR * table.reach) & ~vector
    allowed_all = SMOOTH_WORDS if words is None else tuple(words)
    near_ok = near.any() and all(w in SMOOTH_WORDS for w in allowed_all)
    # the CSC Newton of the far queries and (from SCALAR_CSC_QUERIES on) of the near ones in one
    # run: per pair the same steps, without a second run's fixed cost
    with_near = near_ok and allowed and np.count_nonzero(near) > SCALAR_CSC_QUERIES
    newton_near = None
    if (far.any() and allowed) or with_near:
        idx = np.nonzero(far)[0]
        both = np.concatenate((idx, np.nonzero(near)[0])) if with_near else idx
        out = newton_csc(table, p[both], th[both])
        if with_near:
            newton_near = tuple(a[idx.size :] for a in out)
        ok, tt, ll, qq, lens = (a[: idx.size] for a in out)
    if far.any() and allowed:
        cols = [CSC_WORDS.index(w) for w in allowed]
        # a (query, word) pair whose Newton run did not end at a valid root is solved
        # as the scalar solver solves it: Newton from the same seed with its restarts,
        # else the grid (core.planners.near, every such pair a column of one grid)
        grid_r, grid_c = [], []
        for r, c in zip(*np.nonzero(~ok[:, cols])):
            col = cols[c]
            cand = csc_far_word(table, complex(p[idx[r]]), float(th[idx[r]]), CSC_WORDS[col])
            if cand is None:
                grid_r.append(r)
                grid_c.append(col)
            else:
                _put(ok, lens, tt, ll, qq, r, col, cand)
        if grid_r:
            # every such pair a column of one grid (core.planners.near), then the best root of each
            roots = _csc_pair_roots(table, p[idx], th[idx], CSC_WORDS, np.array(grid_r), np.array(grid_c))
            found: dict = {}
            for e in range(roots[0].size):  # (not k: that is the curvature scale, used below)
                key = (int(roots[0][e]), int(roots[1][e]))
                found.setdefault(key, []).append(
                    _candidate(CSC_WORDS, "TST", key[1], *(float(a[e]) for a in roots[2:]))
                )
            for (r, col), cands in found.items():
                _put(ok, lens, tt, ll, qq, r, col, best_candidate(cands))
        good = ok[:, cols].all(axis=1)  # every allowed word has its root
        sel = _choose(lens, ok, cols)
        r = np.arange(idx.size)
        gi = idx[good]
        word[gi] = np.array([SMOOTH_WORDS.index(w) for w in CSC_WORDS])[sel[good]]
        length[gi] = lens[r, sel][good] / k
        t[gi], l[gi], q[gi] = tt[r, sel][good], ll[r, sel][good], qq[r, sel][good]
        vector[gi] = True
    scalar: dict[int, Candidate | CoreError] = {}
    if near_ok:
        # every near query at once (core.planners.near); the scalar solver calls the same code with one
        idx = np.nonzero(near)[0]
        for i, best in zip(idx.tolist(), near_best(table, p[idx], th[idx], allowed_all, newton_near)):
            if best is not None:
                scalar[i] = (best[0] / k, best[1], best[2])
    for i in np.nonzero(~vector)[0].tolist():
        if int(i) in scalar:
            continue
        try:
            scalar[int(i)] = best_elements(table, tuple(starts[i]), tuple(goals[i]), words)
        except CoreError as exc:
            scalar[int(i)] = exc
    return BatchResult(word, length, t, l, q, vector, scalar, k)


def solve_many(
    table: PoseTable, starts: ArrayLike, goals: ArrayLike, words: Collection[str] | None = None
) -> list[Candidate | CoreError]:
    """Per query (length m, word, elements) -- as best_elements returns -- or a CoreError."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    goals = np.asarray(goals, dtype=float).reshape(-1, 3)
    res = solve_batch(table, starts, goals, words)
    return [res.elements(i) for i in range(starts.shape[0])]
