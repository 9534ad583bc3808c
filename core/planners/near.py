"""Candidates of near queries, for many queries at once (array operations).

Near poses (closer than ``FAR_FACTOR`` turn reaches) can have several roots of
condition (15) per CSC word, and the CCC words compete.  This module finds
them for N queries together; :func:`core.planners.two_pose.best_elements` calls
:func:`near_best` with N = 1 and :func:`core.planners.batch.solve_batch` with every near
query of a batch, so the two give the same answers by construction.
:func:`near_candidates` gives every candidate (lists); :func:`near_best` the one
``core.planners.two_pose.best_candidate`` chooses from them, from the same arrays of roots.

CSC words.  With first turn t and signs s1, s2, the second turn is
q(t) = wrap_[0,2pi)(s2 Th - s1 s2 t); on [0, 2pi] it wraps once, at t_w, so
[0, t_w] and [t_w, 2pi] are the two sub-intervals on which q is linear.  Each
gets a uniform grid of ``CSC_GRID`` intervals; the sign changes of
g(t) = Im w(t) (the residual of ``core.words.fast_csc``) bracket the roots, and every
bracket of every query takes the same steps of Newton safeguarded by bisection
(Numerical Recipes' rtsafe) until its step is below ``XTOL``.  Where both turns are tiny
(both in the first cell, q next to its wrap) ``core.words.csc_tiny`` solves position and heading
together in the turns' lengths, for the pairs whose heading and goal allow it.

CCC words joined at zero curvature (L R L; R L R is its mirror image): their
roots come from ``core.words.ccc_words`` by turn pattern (closed form when all three
turns are large, one scalar equation when one is small, curve crossings when
two are, and, when all three are small, ``core.words.ccc_small``'s Newton in the turns'
lengths from the local minima of |z - p| over grids uniform in length), for every
tuning.  The end position of turns d1, -d2, d3 is

    z = ch(d1) e^{i d1/2} + e^{i d1} ch(d2) e^{-i d2/2} + e^{i(d1-d2)} ch(d3) e^{i d3/2},

with d3 = wrap(s1 Th - d1 + d2) (:func:`core.words.ccc_newton.ccc_pos`).  Small turns are sampled and
iterated in their length (core.geometry.turn_model), in which a tiny turn's end is smooth;
:func:`core.words.ccc_newton.ccc_solve`, a Newton in the turns themselves, continues a known root (route
legs: core.planners.route).

The remaining words are rare or gated (``core.planners.two_pose._candidates``): dip
pairs (only when a same-direction CSC word has no root) and reversal CCC words
(only when their lower bound beats the best candidate), both solved here for
the queries that need them.

:func:`near_best` takes the CSC roots from the vectorised Newton of ``core.words.csc_newton``
(from the large-turn model's closed form, as for far queries) and only the (query, word)
pairs it leaves, about 8 %, from the grid: a CSC word of a near query has at most one
root, and where both find it the roots agree to about 1e-13 (measured and tested).  It
solves the CSC words and dip pairs first; a CCC target (query and word) that
``core.words.ccc_bounds`` shows to have no root within their best length (plus TIE_SLACK)
is not solved, since no such root could be chosen (from JOINT_MIN_TARGETS targets on,
also by its joint bound, in which the three turns share that length; and per turn
pattern, with core.words.ccc_occupancy for three small turns), and only the CCC, dip and
reversal roots within that length are kept.  :func:`near_candidates` brackets every CSC
word on the grid and solves every CCC target: it lists every candidate.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable, Sequence
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable
from ..words.candidates import Candidate
from ..words.ccc_newton import ROOT_TOL
from ..words.csc_tiny import tiny_csc_roots
from ..words.rtsafe import rtsafe

__all__ = ["csc_candidates", "ccc_candidates", "near_candidates", "near_best", "CSC_GRID"]

TWO_PI = 2.0 * math.pi
_SIGN = {"L": 1.0, "R": -1.0}
#: Uniform grid intervals of t over [0, 2pi] (plus the wrap point of q(t)).
CSC_GRID = 96
#: Safeguarded-Newton steps at most, and the step (rad) that ends a root's polish.
CSC_ITERS = 60
XTOL = 1e-15
#: A straight shorter than this (normalised, times max(1, |p|)) counts as zero.
LINE_TOL = 1e-12
#: Two CCC roots of one word closer than this (rad) in both turns are the same root.
SAME_ROOT = 1e-9
#: Up to this many queries, near_best takes the CSC roots from core.words.fast_csc one pair at a time
#: in plain Python; more, from the vectorised Newton of core.words.csc_newton (measured: near_best
#: costs about the same either way at 40-60 queries; one query alone 0.68 ms instead of 0.91).
SCALAR_CSC_QUERIES = 32
#: near_best leaves out the CCC targets with no root within the best CSC or dip length plus
#: this (normalised): far above best_candidate's 2e-12 window of possible ties.
TIE_SLACK = 1e-9
#: near_best solves the CCC targets left after its bounds this many queries' worth at a time
#: (twice as many targets): the near queries of a batch of 10 000 in one call (about 0.7 ms
#: less than in chunks of 256, for 2.7 MB more of temporary arrays at the peak).
PRUNED_CHUNK = 512
#: ... and at most this many (targets x nodes of core.words.ccc_words' small-turn grid) at a time:
#: long transitions (more than about 6 turning radii) take more grid nodes, so fewer targets per
#: call keep the peak of temporary arrays bounded.
CHUNK_GRID_NODES = 131_072
#: From this many CCC targets on (those the first bound keeps), near_best also applies
#: core.words.ccc_bounds' joint bound: its table costs about 40 ms to build (once per pose table),
#: which a single query should not wait for.
JOINT_MIN_TARGETS = 64

#: Roots as arrays: (query, word index, length, then the three signed elements' numbers).
_Roots = tuple[np.ndarray, ...]


def _queries(
    P: ArrayLike, TH: ArrayLike, words: Iterable[str]
) -> tuple[np.ndarray, np.ndarray, list[str], list[list[Candidate]]]:
    """Goals as 1-D arrays (complex, rad), the words as a list, and one empty list per query."""
    P = np.asarray(P, dtype=complex).ravel()
    TH = np.asarray(TH, dtype=float).ravel()
    out: list[list[Candidate]] = [[] for _ in range(P.size)]
    return P, TH, list(words), out


# -- CSC ---------------------------------------------------------------------------------
def _w_dg(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    qb: np.ndarray,
    slope: np.ndarray,
    t: np.ndarray,
    deriv: bool = True,
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Residual w, dg/dt (None unless ``deriv``) and q at t; q = clip(qb + slope t, 0, 2pi)
    (all arrays broadcast)."""
    q = np.minimum(np.maximum(qb + slope * t, 0.0), TWO_PI)
    w, dg = _w_at(table, P, s1, s2, slope, t, q, deriv)
    return w, dg, q


def _w_tq(table: PoseTable, P: np.ndarray, s1: np.ndarray, s2: np.ndarray, t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Residual w of turns t and q (1-D arrays of one length)."""
    return _w_at(table, P, s1, s2, None, t, q, False)[0]


def _w_at(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    slope: np.ndarray | None,
    t: np.ndarray,
    q: np.ndarray,
    deriv: bool,
) -> tuple[np.ndarray, np.ndarray | None]:
    """(w, dg/dt or None) of turns t and q(t), dq/dt = slope."""
    e1 = np.exp(-0.5j * s1 * t)
    e0 = e1 * e1
    e2 = np.exp(0.5j * s2 * q)
    # both turns in one table lookup (chord_cs is elementwise)
    shape = q.shape
    if not (np.shape(t) == e1.shape == shape == e2.shape):  # else no broadcast is needed
        shape = np.broadcast_shapes(np.shape(t), e1.shape, shape, e2.shape)
    n = math.prod(shape)

    def flat(a: ArrayLike) -> np.ndarray:
        return a.ravel() if isinstance(a, np.ndarray) and a.shape == shape else np.broadcast_to(a, shape).ravel()

    args = (
        np.concatenate((flat(t), flat(q))),
        np.concatenate((flat(e1.real), flat(e2.real))),
        np.concatenate((flat(-s1 * e1.imag), flat(s2 * e2.imag))),
    )
    if not deriv:
        c = table.chord_value(*args)
        return e0 * P - c[:n].reshape(shape) * e1 - c[n:].reshape(shape) * e2, None
    c, d = table.chord_cs(*args)
    c1, d1, c2, d2 = c[:n].reshape(shape), d[:n].reshape(shape), c[n:].reshape(shape), d[n:].reshape(shape)
    w = e0 * P - c1 * e1 - c2 * e2
    slope = cast(np.ndarray, slope)  # deriv: the caller gives dq/dt
    dw = (-1j * s1) * e0 * P - (d1 - 0.5j * s1 * c1) * e1 - slope * (d2 + 0.5j * s2 * c2) * e2
    return w, dw.imag


def _rtsafe(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    qb: np.ndarray,
    slope: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    ga: np.ndarray,
    gb: np.ndarray,
) -> np.ndarray:
    """Roots in brackets [a, b] with g(a) g(b) < 0 (1-D arrays), all brackets together."""

    def g_dg(t: np.ndarray, i: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if i.size == P.size:  # every bracket: the arrays as they are
            w, dg, _ = _w_dg(table, P, s1, s2, qb, slope, t)
        else:
            w, dg, _ = _w_dg(table, P[i], s1[i], s2[i], qb[i], slope[i], t)
        return w.imag, cast(np.ndarray, dg)  # deriv=True: dg is an array

    return rtsafe(g_dg, a, b, ga, gb, CSC_ITERS, XTOL)


def _csc_grid_turn1(table: PoseTable, m: int) -> tuple[np.ndarray, ...]:
    """First turn's end (chord times exp(-i s1 t/2)), exp(-i s1 t) and exp(-i s1 t/2) on the
    first m + 1 uniform CSC nodes, rows s1 = +1 and s1 = -1: the same for every query (cached
    on the table)."""
    cached = table.shared.get("csc_grid_turn1")
    if cached is None:
        u = np.linspace(0.0, TWO_PI, CSC_GRID + 1)
        s1 = np.array([1.0, -1.0])
        e1 = np.exp(-0.5j * s1[:, None] * u[None, :])
        c1, _ = table.chord_cs(np.broadcast_to(u[None, :], e1.shape), e1.real, -s1[:, None] * e1.imag)
        cached = (c1 * e1, e1 * e1, e1)
        for arr in cached:
            arr.setflags(write=False)
        table.shared["csc_grid_turn1"] = cached  # benign race: every thread builds the same
    return tuple(a[:, : m + 1] for a in cached)


def _grid_g(
    table: PoseTable,
    P: np.ndarray,
    s1: np.ndarray,
    s2: np.ndarray,
    slope: np.ndarray,
    base: np.ndarray,
    tw: np.ndarray,
    kw: np.ndarray,
    u: np.ndarray,
    j: np.ndarray,
    jj: np.ndarray,
) -> np.ndarray:
    """g = Im w on the grid of every (query, word), laid out as in :func:`_grid_roots`.

    On the uniform nodes the first turn does not depend on the query (its chord and
    exp(-i s1 t/2) are computed once per word) and exp(i s2 q/2) is a per-(query,
    word) factor times a per-node one; only the second turn's chord is per point.
    The two t_w nodes are evaluated directly.
    """
    tu = u[None, :]
    rows = _csc_grid_turn1(table, u.size - 1)  # s1 = +1 and -1
    pick = (s1[0] < 0).astype(int)
    t1 = rows[0][pick][None]  # turn 1, (1, W, m+1)
    e0 = rows[1][pick][None]
    side = u[None, None, :] >= tw[..., None]  # (n, W, m+1)
    qb = base[..., None] - TWO_PI * slope[..., None] * side
    q = np.minimum(np.maximum(qb + slope[..., None] * tu, 0.0), TWO_PI)
    # exp(i s2 q/2) = exp(i s2 base/2) exp(-i s1 t/2) (-1)^side, since s2 slope = -s1 and
    # exp(-i pi s2 slope) = -1: one product per node instead of an exponential (q is clipped
    # to [0, 2pi] only against round-off)
    node = rows[2][pick][None]  # exp(-i s1 t/2), (1, W, m+1)
    e2 = np.exp(0.5j * s2 * base)[..., None] * np.where(side, -node, node)
    c2 = table.chord_value(q, e2.real, s2[..., None] * e2.imag)
    g_u = (e0 * P[..., None] - t1 - c2 * e2).imag
    # the wrap nodes: end of side 0 and start of side 1, where t_w is on the grid (else 0:
    # those slots are not part of it)
    g_w = np.zeros(tw.shape + (2,))
    at = np.nonzero(kw < u.size)
    if at[0].size:
        tw2 = np.repeat(tw[at], 2)
        sl = np.broadcast_to(slope, tw.shape)[at]
        qb2 = (base[at][:, None] - TWO_PI * sl[:, None] * np.array([0.0, 1.0])).ravel()
        w, _, _ = _w_dg(
            table,
            np.repeat(P[at], 2),
            np.repeat(np.broadcast_to(s1, tw.shape)[at], 2),
            np.repeat(np.broadcast_to(s2, tw.shape)[at], 2),
            qb2,
            np.repeat(sl, 2),
            tw2,
            deriv=False,
        )
        g_w[at] = w.imag.reshape(-1, 2)
    k = kw[..., None]
    G = np.take_along_axis(g_u, np.broadcast_to(np.minimum(jj, u.size - 1), k.shape[:-1] + j.shape), axis=-1)
    G = np.where(j == k, g_w[..., :1], G)
    return np.where(j == k + 1, g_w[..., 1:], G)


def _grid_roots(
    table: PoseTable, P: np.ndarray, TH: np.ndarray, s1w: np.ndarray, s2w: np.ndarray, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Roots with a first turn t in [0, u_m] (the first m of the CSC_GRID uniform intervals of
    [0, 2pi]) of the CSC words of signs s1w, s2w (arrays (W,)) for the goals P, TH (arrays
    (n, W): a goal per query and word): grid brackets, then safeguarded Newton.  Returns
    (query index, word index, t, q) (1-D arrays, unchecked).
    """
    s1 = s1w[None, :]
    s2 = s2w[None, :]
    slope = -s1 * s2
    base = np.mod(s2 * TH, TWO_PI)  # (n, W): q(0)
    # q = base + slope t wraps where it reaches 2pi (slope +1) or 0 (slope -1)
    tw = np.where(slope > 0, TWO_PI - base, base)
    tw = np.where(base == 0.0, np.where(slope > 0, TWO_PI, 0.0), tw)
    # One grid per (query, word): the m + 1 uniform nodes of [0, u_m] with t_w inserted
    # twice, the end of sub-interval 0 (q = base + slope t) and the start of sub-interval 1
    # (q = base + slope t - 2pi slope).  Nodes j <= kw are on side 0.  Where t_w > u_m
    # (kw = m + 1) the two slots past u_m are not part of the grid.
    u = np.linspace(0.0, TWO_PI, CSC_GRID + 1)[: m + 1]
    kw = np.searchsorted(u, tw, side="left")  # (n, W)
    j = np.arange(m + 3)
    jj = j - 2 * (j > kw[..., None] + 1)  # the uniform node at j
    T = np.where((j == kw[..., None]) | (j == kw[..., None] + 1), tw[..., None], u[np.minimum(jj, m)])  # (n, W, m+3)
    side = (j > kw[..., None]).astype(float)
    QB = base[..., None] - TWO_PI * slope[..., None] * side  # q = QB + slope t
    G = _grid_g(table, P, s1, s2, slope, base, tw, kw, u, j, jj)
    # exact zeros at grid points, and brackets of sign changes (not across t_w)
    zero = G == 0.0
    change = (np.sign(G[..., :-1]) * np.sign(G[..., 1:])) < 0.0
    change &= j[:-1] != kw[..., None]
    if m < CSC_GRID:
        inside = ~((kw[..., None] == m + 1) & (j > m))  # the slots past u_m are not
        zero &= inside
        change &= inside[..., 1:]
    zi = np.nonzero(zero)
    ci = np.nonzero(change)
    ga, gb = G[..., :-1][ci], G[..., 1:][ci]
    roots_c = _rtsafe(
        table,
        P[ci[0], ci[1]],
        s1[0, ci[1]],
        s2[0, ci[1]],
        QB[..., :-1][ci],
        slope[0, ci[1]],
        T[..., :-1][ci].copy(),
        T[..., 1:][ci].copy(),
        ga,
        gb,
    )
    q_idx = np.concatenate([ci[0], zi[0]])
    w_idx = np.concatenate([ci[1], zi[1]])
    t_all = np.concatenate([roots_c, T[zi]])
    qb_all = np.concatenate([QB[..., :-1][ci], QB[zi]])
    q_all = np.minimum(np.maximum(qb_all + slope[0, w_idx] * t_all, 0.0), TWO_PI)
    return q_idx, w_idx, t_all, q_all


def _pattern_cells(table: PoseTable) -> int | None:
    """Uniform CSC cells that cover the small turns [0, L1] with one cell to spare, or None
    where two such grids (one per turn) would cost about as much as the whole grid."""
    m = math.ceil(table.L1 / (TWO_PI / CSC_GRID)) + 1
    return m if 2 * (m + 3) < CSC_GRID + 3 else None


def csc_candidates(table: PoseTable, P: ArrayLike, TH: ArrayLike, words: Iterable[str]) -> list[list[Candidate]]:
    """CSC candidates (length, word, elements) of every query: a list per query.

    ``P`` complex goal positions and ``TH`` goal headings in [0, 2pi) of the
    normalised frame (1-D arrays of one length).

    By turn pattern (where the small turns [0, L1] are at most about half of [0, 2pi]):
    roots with a small first turn from the grid of t over [0, u_m] ⊇ [0, L1]; roots with
    a small second turn from the same grid on the reversed path (goal to start: the
    word's turns swap places and change sides, p -> e^{-i Th} p, Th -> -Th); roots with
    both turns large in closed form (core.words.csc_words).  Otherwise the grid of t over
    all of [0, 2pi].  Every root is checked on the pose table's residual; one root
    found twice (a turn next to L1) is kept once.
    """
    P, TH, words, out = _queries(P, TH, words)
    _append(out, words, _csc_roots(table, P, TH, words), "TST")
    return out


def _csc_roots(table: PoseTable, P: np.ndarray, TH: np.ndarray, words: Sequence[str]) -> _Roots:
    """The roots of :func:`csc_candidates` as arrays, in its order: (query, word index, length,
    signed first turn, straight, signed second turn)."""
    from ..words.csc_words import large_csc_roots

    n = P.size
    if n == 0 or not words:
        return _NO_ROOTS
    s1w = np.array([_SIGN[w[0]] for w in words])
    s2w = np.array([_SIGN[w[2]] for w in words])
    W = len(words)
    m = _pattern_cells(table)
    if m is None:
        q_idx, w_idx, t_all, q_all = _grid_roots(
            table, np.repeat(P[:, None], W, axis=1), np.repeat(TH[:, None], W, axis=1), s1w, s2w, CSC_GRID
        )
    else:
        # the words as they are (columns < W) and reversed (columns >= W), on one grid
        G1 = np.concatenate(
            (np.repeat(P[:, None], W, axis=1), np.repeat((P * np.exp(-1j * TH))[:, None], W, axis=1)), axis=1
        )
        GT = np.concatenate(
            (np.repeat(TH[:, None], W, axis=1), np.repeat(np.mod(-TH, TWO_PI)[:, None], W, axis=1)), axis=1
        )
        q_idx, w_idx, t_all, q_all = _grid_roots(
            table, G1, GT, np.concatenate((s1w, -s2w)), np.concatenate((s2w, -s1w)), m
        )
        rev = w_idx >= W
        w_idx = np.where(rev, w_idx - W, w_idx)
        t_all, q_all = np.where(rev, q_all, t_all), np.where(rev, t_all, q_all)
        large = large_csc_roots(table, P, TH, s1w, s2w)
        q_idx, w_idx, t_all, q_all = (np.concatenate(a) for a in zip((q_idx, w_idx, t_all, q_all), large))
    # both turns tiny (a goal almost straight ahead): core.words.csc_tiny, in the turns' lengths
    QI, WI = np.repeat(np.arange(n), W), np.tile(np.arange(W), n)
    k, tt, qq, _ = tiny_csc_roots(table, P[QI], TH[QI], s1w[WI], s2w[WI])
    q_idx, w_idx, t_all, q_all = (np.concatenate(a) for a in zip((q_idx, w_idx, t_all, q_all), (QI[k], WI[k], tt, qq)))
    return _checked(table, P, q_idx, w_idx, t_all, q_all, s1w, s2w, True)


def _csc_roots_scalar(
    table: PoseTable, P: np.ndarray, TH: np.ndarray, words: Sequence[str]
) -> tuple[np.ndarray, list[_Roots]]:
    """(ok, [roots]) of :func:`_csc_roots_newton` for a few queries: each pair by
    core.words.fast_csc.csc_far_word (the same Newton in plain Python, without the fixed cost of the
    vectorised run's numpy calls, about 0.5 ms)."""
    from ..words.fast_csc import csc_far_word

    ok = np.zeros((P.size, len(words)), dtype=bool)
    rows = []
    for i, (p, th) in enumerate(zip(P.tolist(), TH.tolist())):
        for j, w in enumerate(words):
            c = csc_far_word(table, p, th, w)
            if c is not None:
                ok[i, j] = True
                rows.append((i, j, c[0], c[2][0][1], c[2][1][1], c[2][2][1]))
    if not rows:
        return ok, [_NO_ROOTS]
    cols = list(zip(*rows))
    return ok, [
        (np.array(cols[0], dtype=np.int64), np.array(cols[1], dtype=np.int64))
        + tuple(np.array(a, dtype=float) for a in cols[2:])
    ]


def _csc_pair_roots(
    table: PoseTable, P: np.ndarray, TH: np.ndarray, words: Sequence[str], qi: np.ndarray, wi: np.ndarray
) -> _Roots:
    """:func:`_csc_roots` of the (query qi, word wi) pairs only (arrays of indices into P, TH and
    ``words``): each pair is a column of one grid, so a pair costs what it costs there."""
    from ..words.csc_words import large_csc_roots

    s1w = np.array([_SIGN[w[0]] for w in words])
    s2w = np.array([_SIGN[w[2]] for w in words])
    s1, s2, Pp, THp = s1w[wi], s2w[wi], P[qi], TH[qi]
    K = qi.size
    m = _pattern_cells(table)
    if m is None:
        _, c, t_all, q_all = _grid_roots(table, Pp[None, :], THp[None, :], s1, s2, CSC_GRID)
    else:
        G1 = np.concatenate((Pp, Pp * np.exp(-1j * THp)))[None, :]
        GT = np.concatenate((THp, np.mod(-THp, TWO_PI)))[None, :]
        _, c, t_all, q_all = _grid_roots(table, G1, GT, np.concatenate((s1, -s2)), np.concatenate((s2, -s1)), m)
        rev = c >= K
        c = np.where(rev, c - K, c)
        t_all, q_all = np.where(rev, q_all, t_all), np.where(rev, t_all, q_all)
        # both turns large: closed form, each pair with its word's signs (columns of one)
        lq, _, lt, lqq = large_csc_roots(table, Pp, THp, s1[:, None], s2[:, None])
        c, t_all, q_all = (np.concatenate(a) for a in ((c, lq), (t_all, lt), (q_all, lqq)))
    k, tt, qq, _ = tiny_csc_roots(table, Pp, THp, s1, s2)  # both turns tiny (core.words.csc_tiny)
    c, t_all, q_all = (np.concatenate(a) for a in ((c, k), (t_all, tt), (q_all, qq)))
    return _checked(table, P, qi[c], wi[c], t_all, q_all, s1w, s2w, True)


def _checked(
    table: PoseTable,
    P: np.ndarray,
    q_idx: np.ndarray,
    w_idx: np.ndarray,
    t_all: np.ndarray,
    q_all: np.ndarray,
    s1w: np.ndarray,
    s2w: np.ndarray,
    dedup: bool,
) -> _Roots:
    """The roots (query, word index, t, q unsigned) that pass the pose table's residual check,
    as :func:`_csc_roots` returns them: in the scalar solver's order, one root found by two
    patterns (``dedup``) kept once."""
    if t_all.size == 0:
        return _NO_ROOTS
    s1r, s2r = s1w[w_idx], s2w[w_idx]
    w = _w_tq(table, P[q_idx], s1r, s2r, t_all, q_all)
    scale = np.maximum(1.0, np.abs(P[q_idx]))
    good = (np.abs(w.imag) <= ROOT_TOL * scale) & (w.real >= -LINE_TOL * scale)
    l = np.maximum(w.real, 0.0)
    length = table.turn_length(t_all) + l + table.turn_length(q_all)
    # in the scalar solver's order: by query, then word, sub-interval and t
    order = np.lexsort((q_all, t_all, w_idx, q_idx))
    k = order[good[order]]
    if dedup and k.size > 1:
        # one root found by two patterns: the same query, word and turns (to SAME_ROOT)
        same = (
            (q_idx[k[1:]] == q_idx[k[:-1]])
            & (w_idx[k[1:]] == w_idx[k[:-1]])
            & (np.abs(t_all[k[1:]] - t_all[k[:-1]]) < SAME_ROOT)
            & (np.abs(q_all[k[1:]] - q_all[k[:-1]]) < SAME_ROOT)
        )
        k = k[np.concatenate(([True], ~same))]
    return q_idx[k], w_idx[k], length[k], s1r[k] * t_all[k], l[k], s2r[k] * q_all[k]


_NO_ROOTS = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)) + (np.zeros(0),) * 4
_CSC_COLUMNS = ("LSL", "RSR", "LSR", "RSL")  # core.words.csc_newton's columns (planner.CSC_WORDS)


def _csc_roots_newton(
    table: PoseTable, P: np.ndarray, TH: np.ndarray, words: Sequence[str], newton: Sequence[np.ndarray] | None = None
) -> _Roots:
    """The roots of :func:`_csc_roots` as near_best takes them: each (query, word) pair from
    core.words.csc_newton (Newton from the large-turn model, checked), and only the pairs where that
    finds no root from the grid.  A CSC word of a near query has at most one root (none with
    two on 360 000 near queries at 6 tunings; where both find one it is the grid's, 100 000
    pairs at 5 tunings), so this is the grid's answer at a fraction of its cost."""
    from ..words.csc_newton import S1, S2, newton_csc

    n = P.size
    if n == 0 or not words:
        return _NO_ROOTS
    if n <= SCALAR_CSC_QUERIES and newton is None:
        ok, parts = _csc_roots_scalar(table, P, TH, words)
    else:
        cols = np.array([_CSC_COLUMNS.index(w) for w in words])
        ok, t, l, q, lens = (a[:, cols] for a in (newton_csc(table, P, TH) if newton is None else newton))
        r, c = np.nonzero(ok)
        parts = [(r, c, lens[r, c], S1[cols[c]] * t[r, c], l[r, c], S2[cols[c]] * q[r, c])]
    fq, fw = np.nonzero(~ok)
    if fq.size:  # the pairs Newton leaves: the grid
        parts.append(_csc_pair_roots(table, P, TH, words, fq, fw))
    out = tuple(np.concatenate(a) for a in zip(*parts))
    k = np.lexsort((out[1], out[0]))  # by query, then word (stable: a pair's roots
    return tuple(a[k] for a in out)  # keep the grid's order)


_ELEMENTS = {"TST": ("T", "S", "T"), "TTT": ("T", "T", "T")}


def _candidate(words: Sequence[str], kinds: str, wi: int, ln: float, a: float, b: float, c: float) -> Candidate:
    """One candidate (length, word, elements) from a root of :func:`_csc_roots` or :func:`_ccc_roots`."""
    k = _ELEMENTS[kinds]
    return (ln, words[wi], ((k[0], a), (k[1], b), (k[2], c)))


def _append(out: list[list[Candidate]], words: Sequence[str], roots: _Roots, kinds: str) -> None:
    """Append the roots (arrays, in order) to the candidate lists ``out`` of their queries."""
    k0, k1, k2 = _ELEMENTS[kinds]
    qi, wi, ln, a, b, c = roots
    for q, w, L, x, y, z in zip(qi.tolist(), wi.tolist(), ln.tolist(), a.tolist(), b.tolist(), c.tolist()):
        out[q].append((L, words[w], ((k0, x), (k1, y), (k2, z))))


# -- CCC ---------------------------------------------------------------------------------
def ccc_targets(
    table: PoseTable, Q: ArrayLike, B: ArrayLike, scale: ArrayLike, budget: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Checked zero-junction L R L roots (target, d1, d2, d3) of targets Q with heading sum B:
    :func:`core.words.ccc_words.ccc_roots` (by turn pattern; with ``budget``, per target, the patterns
    without a root within it are not solved)."""
    from ..words.ccc_words import ccc_roots

    return ccc_roots(table, Q, B, scale, budget)


def ccc_candidates(
    table: PoseTable, P: ArrayLike, TH: ArrayLike, words: Iterable[str], chunk: int = 256
) -> list[list[Candidate]]:
    """CCC candidates (zero-curvature junctions) of every query: a list per query.

    The roots come from :func:`ccc_targets`, ``chunk`` queries at a time (memory);
    roots of one word closer than SAME_ROOT in both turns are one root.
    """
    P, TH, words, out = _queries(P, TH, words)
    _append(out, words, _ccc_roots(table, P, TH, words, chunk), "TTT")
    return out


def _ccc_roots(
    table: PoseTable,
    P: np.ndarray,
    TH: np.ndarray,
    words: Sequence[str],
    chunk: int = 256,
    budget: np.ndarray | None = None,
) -> _Roots:
    """The roots of :func:`ccc_candidates` as arrays, in its order: (query, word index, length,
    signed turns d1, -d2, d3).  With ``budget`` (per query, normalised length), the (query,
    word) targets that :func:`core.words.ccc_bounds.out_of_reach` shows to have no root within it are
    not solved, nor returned the roots longer than it: the roots left out are all longer than
    their query's budget."""
    n = P.size
    if n == 0 or not words:
        return _NO_ROOTS
    s1 = np.array([_SIGN[w[0]] for w in words])
    W = len(words)
    QI = np.repeat(np.arange(n), W)
    WI = np.tile(np.arange(W), n)
    if budget is not None:
        from ..words.ccc_bounds import joint_out_of_reach, out_of_reach

        S1 = s1[WI]
        keep = ~out_of_reach(table, np.where(S1 > 0, P[QI], np.conj(P[QI])), S1 * TH[QI], budget[QI])
        QI, WI = QI[keep], WI[keep]
        if QI.size >= JOINT_MIN_TARGETS:
            # the joint bound (the turns share the budget) on the targets the first one keeps
            S1 = s1[WI]
            keep = ~joint_out_of_reach(table, np.where(S1 > 0, P[QI], np.conj(P[QI])), S1 * TH[QI], budget[QI])
            QI, WI = QI[keep], WI[keep]
    parts = []
    from ..words.ccc_words import grid_nodes

    per_call = max(W, min(chunk * W, CHUNK_GRID_NODES // grid_nodes(table)))
    for c0 in range(0, QI.size, per_call):
        qi, wi = QI[c0 : c0 + per_call], WI[c0 : c0 + per_call]
        S1 = s1[wi]
        Q = np.where(S1 > 0, P[qi], np.conj(P[qi]))
        B = S1 * TH[qi]
        scale = np.maximum(1.0, np.abs(P[qi]))
        t, d1, d2, d3 = ccc_targets(table, Q, B, scale, None if budget is None else budget[qi])
        if t.size == 0:
            continue
        length = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3)
        k = np.lexsort((d2, d1, length, t))  # per target, shortest first
        t, d1, d2, d3, length = t[k], d1[k], d2[k], d3[k], length[k]
        k = _first_of_each_root(t, d1, d2)
        s, tk = S1[t[k]], t[k]
        parts.append((qi[tk], wi[tk], length[k], s * d1[k], -s * d2[k], s * d3[k]))
    if not parts:
        return _NO_ROOTS
    return tuple(np.concatenate(a) for a in zip(*parts))


def _first_of_each_root(t: np.ndarray, d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Indices of the roots (sorted by target t) not within SAME_ROOT in both turns of an earlier
    root of their target: one root found from several seeds or patterns is kept once."""
    n = t.size
    dup = np.zeros(n, dtype=bool)
    start = np.flatnonzero(np.r_[True, t[1:] != t[:-1]])
    longest = int(np.max(np.diff(np.r_[start, n])))  # roots of the target with most
    for o in range(1, longest):
        dup[o:] |= (t[o:] == t[:-o]) & (np.abs(d1[o:] - d1[:-o]) < SAME_ROOT) & (np.abs(d2[o:] - d2[:-o]) < SAME_ROOT)
    return np.flatnonzero(~dup)


# -- all words ---------------------------------------------------------------------------
def near_candidates(table: PoseTable, P: ArrayLike, TH: ArrayLike, words: Collection[str]) -> list[list[Candidate]]:
    """Candidates of every near query (a list per query), as the single-query planner finds them.

    CSC and zero-junction CCC words for all queries at once; a same-direction CSC
    word without a root is tried as a dip pair (``core.words.dip_words``).  Reversal-joined
    CCC words hold k_max on all three turns: their length is 2 L1 + 2 L2 + a1 + a2 + a3
    with arcs a >= 0 and a1 - a2 + a3 = (+-Th - L1) mod 2 pi, so a1 + a2 + a3 >= min(w,
    2 pi - w) for w that residue; a word is solved only for the queries where this lower
    bound beats the best candidate so far (all those queries together).  Each list holds
    the CSC candidates, then the CCC ones, the dip pairs and the reversal words.
    """
    P, TH, parts, extras = _near_roots(table, P, TH, words)
    out: list[list[Candidate]] = [[] for _ in range(P.size)]
    for names, roots, kinds in parts:
        _append(out, names, roots, kinds)
    for mine, more in zip(out, extras):
        mine += more
    return out


def near_best(
    table: PoseTable,
    P: ArrayLike,
    TH: ArrayLike,
    words: Collection[str],
    newton: Sequence[np.ndarray] | None = None,
) -> list[Candidate | None]:
    """The chosen candidate of every near query, ``core.planners.two_pose.best_candidate`` of its
    :func:`near_candidates` list (None where that is empty), without building the others:
    a batch's near queries have about 25 candidates each, and building them all as tuples
    would take about a fifth of the solve.  ``newton``: the queries' core.words.csc_newton.newton_csc
    arrays when the caller has them (core.planners.batch runs it once for far and near queries)."""
    P, TH, parts, extras = _near_roots(table, P, TH, words, prune=True, newton=newton)
    return _select(P.size, parts, extras)


def _select(
    n: int, parts: Sequence[tuple[Sequence[str], _Roots, str]], extras: Sequence[Sequence[Candidate]]
) -> list[Candidate | None]:
    """best_candidate of each query's candidates: the roots of ``parts`` (arrays, in list order)
    then ``extras`` (lists).  Only a query with more than one candidate within 2e-12 of its
    shortest (a tie of the rank's rounding possible) or with extras is ranked in Python."""
    from ..words.candidates import best_candidate

    names = [w for w, _, _ in parts]
    kinds = [kd for _, _, kd in parts]
    cat = [np.concatenate([roots[j] for _, roots, _ in parts]) for j in range(6)]
    src = np.concatenate([np.full(roots[0].size, k) for k, (_, roots, _) in enumerate(parts)])
    qi, ln = cat[0], cat[2]
    order = np.lexsort((np.arange(qi.size), ln, qi))  # by query, length, then list order
    sq, sl = qi[order], ln[order]
    start = np.flatnonzero(np.r_[True, sq[1:] != sq[:-1]]) if sq.size else np.zeros(0, dtype=np.int64)
    shortest = np.full(n, np.inf)
    shortest[sq[start]] = sl[start]
    slow = np.zeros(n, dtype=bool)  # ranked in Python
    for i, more in enumerate(extras):
        if more:
            slow[i] = True
            shortest[i] = min(shortest[i], min(c[0] for c in more))
    tie = sl <= shortest[sq] + 2e-12
    slow |= np.bincount(sq[tie], minlength=n) > 1

    def candidate(k: int) -> Candidate:
        s = int(src[k])
        return _candidate(
            names[s], kinds[s], int(cat[1][k]), float(cat[2][k]), float(cat[3][k]), float(cat[4][k]), float(cat[5][k])
        )

    out: list[Candidate | None] = [None] * n
    end = np.r_[start[1:], sq.size]
    first = {}
    for q, a, b in zip(sq[start].tolist(), start.tolist(), end.tolist()):
        first[q] = (a, b)
    # the queries with one shortest candidate: their columns gathered at once, then tuples
    fast = start[~slow[sq[start]]]
    k = order[fast]
    for q, s, w, L, x, y, z in zip(
        sq[fast].tolist(),
        src[k].tolist(),
        cat[1][k].tolist(),
        cat[2][k].tolist(),
        cat[3][k].tolist(),
        cat[4][k].tolist(),
        cat[5][k].tolist(),
    ):
        out[q] = _candidate(names[s], kinds[s], w, L, x, y, z)
    for q in np.flatnonzero(slow).tolist():
        a, b = first.get(q, (0, 0))
        ks = np.sort(order[a:b][tie[a:b]])  # the possible ties, in list order
        out[q] = best_candidate([candidate(k) for k in ks.tolist()] + list(extras[q]))
    return out


def _near_roots(
    table: PoseTable,
    P: ArrayLike,
    TH: ArrayLike,
    words: Collection[str],
    prune: bool = False,
    newton: Sequence[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, list[tuple[list[str], _Roots, str]], list[list[Candidate]]]:
    """(P, TH, parts, extras) of :func:`near_candidates`: ``parts`` the CSC and the CCC roots as
    (words, roots, element kinds), ``extras`` per query the dip and reversal candidates.  With
    ``prune``, CCC targets that cannot beat the query's best CSC or dip candidate are not
    solved (:func:`near_best`: its choice is the same)."""
    from ..words.dip_words import dip_pair_many
    from ..words.reversal_words import reversal_ccc_many

    P = np.asarray(P, dtype=complex).ravel()
    TH = np.asarray(TH, dtype=float).ravel()
    n = P.size
    csc = [w for w in words if w[1] == "S"]
    ccc = [w for w in words if w in ("LRL", "RLR")]
    roots_csc = _csc_roots_newton(table, P, TH, csc, newton) if prune else _csc_roots(table, P, TH, csc)
    extras: list[list[Candidate]] = [[] for _ in range(n)]
    best = np.full(n, math.inf)
    np.minimum.at(best, roots_csc[0], roots_csc[2])
    # a same-direction word without a root (no straight of length >= 0 exists): try joining
    # its turns through a dip (near_best: not the total turnings whose pairs are all longer
    # than the best CSC root), the queries of both words in one run
    need_q, need_w = [], []
    for w in csc:
        if w in ("LSL", "RSR"):
            has = np.zeros(n, dtype=bool)
            has[roots_csc[0][roots_csc[1] == csc.index(w)]] = True
            need = np.flatnonzero(~has)
            need_q.append(need)
            need_w += [w] * need.size
    if need_w:
        need = np.concatenate(need_q)
        cut = best[need] + TIE_SLACK if prune else None
        for i, more in zip(need.tolist(), dip_pair_many(table, P[need], TH[need], need_w, cut)):
            extras[i] += more
    for i, more in enumerate(extras):
        if more:
            best[i] = min(best[i], min(c[0] for c in more))
    # a CCC root longer than the best CSC or dip candidate (plus TIE_SLACK) cannot be chosen
    roots_ccc = (
        _ccc_roots(table, P, TH, ccc, chunk=PRUNED_CHUNK if prune else 256, budget=best + TIE_SLACK if prune else None)
        if ccc
        else _NO_ROOTS
    )
    np.minimum.at(best, roots_ccc[0], roots_ccc[2])
    for w in ccc:
        res = np.mod(_SIGN[w[0]] * TH - table.L1, TWO_PI)
        need = np.nonzero(best > 2.0 * table.L1 + 2.0 * table.L2 + np.minimum(res, TWO_PI - res))[0]
        if need.size:
            # (near_best: only those within the best candidate's length plus TIE_SLACK)
            cut = best[need] + TIE_SLACK if prune else None
            for i, more in zip(need.tolist(), reversal_ccc_many(table, P[need], TH[need], w, cut)):
                if more:
                    extras[i] += more
    return P, TH, [(csc, roots_csc, "TST"), (ccc, roots_ccc, "TTT")], extras
