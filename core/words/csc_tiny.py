"""CSC roots whose two turns are both tiny (a goal almost straight ahead), in the turns' lengths.

With first turn t, straight l and second turn q of word s1 S s2 (M the mirror y -> -y for R),

    p = M1 E(t) + e^{i s1 t} (l + M2 E(q)),     s1 t + s2 q = Th (mod 2 pi).

core.planners.near's grid takes q(t) from the heading and brackets g(t) = Im(...) on a grid in t; where both
turns are tiny, t and q(t) sit in the first cell of the grid and next to the wrap of q, where
E(q) has an infinite slope in t: the root is not bracketed.  Here the three equations (position
and heading) are solved together by Newton in (l_t, l, l_q), the turns in their lengths
(core.geometry.turn_model), in which every term is smooth; the seeds are a small grid of the two
lengths over the first cells, the straight from the goal's distance.  Only (query, word) pairs
whose heading lets both turns be small are tried: |s1 t + s2 q| small mod 2 pi.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..geometry.pose_table import PoseTable
from ..geometry.turn_model import ends_dl
from ..geometry.turn_model import turn_slope as dd_dl

__all__ = ["tiny_csc_roots", "TINY_TURN", "SEEDS_PER_AXIS", "HEADING_TOL"]

TWO_PI = 2.0 * math.pi
#: A turn counts as tiny up to this heading change (rad): the first cell of core.planners.near's grid.
TINY_TURN = TWO_PI / 96
#: Seeds per axis of the grid of the two turns' lengths, and Newton steps.
SEEDS_PER_AXIS = 6
ITERS = 30
#: The largest step (normalised length) and the residual (normalised, times max(1, |p|)) that
#: ends a run.
MAX_STEP = 0.2
DONE = 1e-14
#: After PRUNE_AFTER steps, seeds whose residual is above PRUNE_RESIDUAL (times max(1, |p|)) are
#: dropped, and from then on those whose step did not bring it below STALL times its value; seeds
#: of one pair within SAME (normalised length) of each other in both turns go on as one.
PRUNE_AFTER = 6
#: rad: a root's turns make the goal's heading change to this (its position core.planners.near checks).
HEADING_TOL = 1e-12
PRUNE_RESIDUAL = 0.05
STALL = 0.9
SAME = 1e-6


def _det3(a: Sequence[np.ndarray], b: Sequence[np.ndarray], c: Sequence[np.ndarray]) -> np.ndarray:
    """Determinant of the 3 x 3 matrices of columns a, b, c (each a triple of arrays)."""
    return a[0] * (b[1] * c[2] - c[1] * b[2]) - b[0] * (a[1] * c[2] - c[1] * a[2]) + c[0] * (a[1] * b[2] - b[1] * a[2])


def _ends(table: PoseTable, l: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d, M E, M dE/dl) of turns of lengths l, mirrored where s < 0."""
    d, E, S = ends_dl(table, l)
    return d, np.where(s > 0, E, np.conj(E)), np.where(s > 0, S, np.conj(S))


def tiny_csc_roots(
    table: PoseTable, P: np.ndarray, TH: np.ndarray, s1: np.ndarray, s2: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Roots (pair index, t, q, l) of the pairs (goals P, headings TH in [0, 2 pi), signs s1, s2:
    1-D arrays of one length) with both turns at most TINY_TURN, unchecked (core.planners.near checks every
    root on the pose table's residual, as the grid's, and merges one found twice)."""
    P, TH, s1, s2 = (np.asarray(a) for a in (P, TH, s1, s2))
    # the heading change both turns make, in (-pi, pi]: s1 t + s2 q
    h = np.mod(TH + math.pi, TWO_PI) - math.pi
    lmax = float(table.turn_length(TINY_TURN))
    can = ((s1 == s2) & (s1 * h >= 0.0) & (np.abs(h) <= 2.0 * TINY_TURN)) | ((s1 != s2) & (np.abs(h) <= TINY_TURN))
    # the heading stays within 2 TINY_TURN of the start's all along (within TINY_TURN for LSR and
    # RSL), so |Im p| <= tan(2 TINY_TURN) Re p: the goal ahead, close to the start's line
    lim = np.where(s1 == s2, math.tan(2.0 * TINY_TURN), math.tan(TINY_TURN))
    can &= (P.real > 0.0) & (np.abs(P.imag) <= lim * P.real * (1.0 + 1e-9))
    pair = np.flatnonzero(can)
    e = np.zeros(0)
    if pair.size == 0:
        return np.zeros(0, dtype=np.int64), e, e, e
    g = (np.arange(SEEDS_PER_AXIS) + 0.5) * (lmax / SEEDS_PER_AXIS)
    lt, lq = (a.ravel() for a in np.meshgrid(g, g, indexing="ij"))
    k = np.repeat(pair, lt.size)
    x = np.stack([np.tile(lt, pair.size), np.zeros(k.size), np.tile(lq, pair.size)])
    x[1] = np.maximum(np.abs(P[k]) - x[0] - x[2], 0.0)
    a1, a2, p, hk = s1[k], s2[k], P[k], h[k]
    scale = np.maximum(1.0, np.abs(p))
    act = np.arange(k.size)
    last = np.full(k.size, np.inf)  # each seed's residual before its last step
    for it in range(ITERS):
        if act.size == 0:
            break
        lt_, ls_, lq_ = x[:, act]
        n = act.size
        d, E, S = _ends(table, np.concatenate((lt_, lq_)), np.concatenate((a1[act], a2[act])))
        t, Et, St, q, Eq, Sq = d[:n], E[:n], S[:n], d[n:], E[n:], S[n:]
        r = np.exp(1j * a1[act] * t)
        rest = ls_ + Eq
        F = Et + r * rest - p[act]
        Fh = a1[act] * t + a2[act] * q - hk[act]
        gg = dd_dl(table, np.concatenate((lt_, lq_)))
        gt, gq = gg[:n], gg[n:]
        Jt = St + 1j * a1[act] * r * rest * gt  # d/dl_t of the position
        Js = r  # d/dl (the straight)
        Jq = r * Sq  # d/dl_q
        # the 3 x 3 system (columns l_t, l, l_q; rows x, y, heading) by Cramer's rule
        cols = (
            (Jt.real, Jt.imag, a1[act] * gt),
            (Js.real, Js.imag, np.zeros(act.size)),
            (Jq.real, Jq.imag, a2[act] * gq),
        )
        rhs = (-F.real, -F.imag, -Fh)
        with np.errstate(all="ignore"):
            det = _det3(*cols)
            step = np.stack([_det3(*(rhs if m == j else cols[m] for m in range(3))) / det for j in range(3)])
        res = np.abs(F) + np.abs(Fh) * scale[act]
        done = res < DONE * scale[act]
        # far from a root after PRUNE_AFTER steps, or not closing in any more: not converging
        stop = (
            (res > PRUNE_RESIDUAL * scale[act])
            if it == PRUNE_AFTER
            else (res > STALL * last[act])
            if it > PRUNE_AFTER
            else np.zeros(n, dtype=bool)
        )
        last[act] = res
        ok = np.all(np.isfinite(step), axis=0) & ~done & ~stop
        norm = np.abs(step).max(axis=0)
        c = np.where(norm > MAX_STEP, MAX_STEP / np.where(ok, norm, 1.0), 1.0)
        new = x[:, act] + np.where(ok, c * step, 0.0)
        new[0], new[2] = np.clip(new[0], 0.0, 2.0 * lmax), np.clip(new[2], 0.0, 2.0 * lmax)
        moved = ok & np.any(new != x[:, act], axis=0)
        x[:, act] = new
        act = act[moved]
        if it == PRUNE_AFTER and act.size:
            # seeds of one pair that have come together: one is enough
            key = np.vstack((k[act], np.round(x[0, act] / SAME), np.round(x[2, act] / SAME)))
            act = act[np.sort(np.unique(key, axis=1, return_index=True)[1])]
    t, _, _ = _ends(table, x[0], a1)
    q, _, _ = _ends(table, x[2], a2)
    # the heading is not the grid's by construction here (it takes q from t): it must have
    # converged, as the position (core.planners.near checks that); larger turns are the grid's (not twice)
    mine = (np.abs(a1 * t + a2 * q - hk) <= HEADING_TOL) & (t <= TINY_TURN) & (q <= TINY_TURN)
    return k[mine], t[mine], q[mine], x[1][mine]
