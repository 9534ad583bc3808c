"""The vectorised 2-D Newton of the zero-junction CCC words (L R L; R L R is its mirror image).

Turns d1, -d2, d3 >= 0 of alternating direction joined where the curvature is zero, with
d3 = (B - d1 + d2) mod 2 pi fixed by the heading change B.  A left turn of d ends at
ch(d) e^{i d/2} (``core.geometry.pose_table``), so the end position is

    z = ch(d1) e^{i d1/2} + e^{i d1} ch(d2) e^{-i d2/2} + e^{i(d1-d2)} ch(d3) e^{i d3/2},

and a root is a zero of z - Q, two real equations in (d1, d2).  :func:`ccc_solve` runs
Newton on them for many seeds at once; ``core.words.ccc_words`` (by turn pattern) and
``core.planners.near`` (the seed grid of long transitions) call it.  :func:`local_minima_seeds`
picks the seeds from a grid of |z - Q|.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable

__all__ = ["ccc_pos", "ccc_solve", "local_minima_seeds", "ROOT_TOL", "CCC_ITERS"]

TWO_PI = 2.0 * math.pi
#: Newton steps of the CCC solve, the largest step (rad); after PRUNE_AFTER
#: steps, seeds whose residual (normalised, times max(1, |p|)) is above
#: PRUNE_RESIDUAL are dropped: they are not converging to a root.
CCC_ITERS = 30
MAX_STEP = 0.5
PRUNE_AFTER = 8
PRUNE_RESIDUAL = 0.05
#: Residual (normalised length, times max(1, |p|)) below which a root is accepted.
ROOT_TOL = 1e-10


def ccc_pos(table: PoseTable, d1: ArrayLike, d2: ArrayLike, d3: ArrayLike) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """End position (complex, unmirrored L R L) of turns d1, -d2, d3 and its pieces."""
    if not (
        isinstance(d1, np.ndarray)
        and isinstance(d2, np.ndarray)
        and isinstance(d3, np.ndarray)
        and d1.shape == d2.shape == d3.shape
    ):
        d1, d2, d3 = np.broadcast_arrays(d1, d2, d3)
    d = np.concatenate((d1, d2, d3)).reshape((3,) + np.shape(d1))
    e = np.exp(0.5j * d)
    ch, dc = table.chord_cs(d, e.real, e.imag)  # one table lookup for all three
    e1 = e[0]
    e2 = e[1].conjugate()  # the middle turn goes the other way
    e3 = e[2]
    h1 = e1 * e1
    h2 = h1 * (e2 * e2)
    z = ch[0] * e1 + h1 * ch[1] * e2 + h2 * ch[2] * e3
    return z, (ch[0], dc[0], ch[1], dc[1], ch[2], dc[2], e1, e2, e3, h1, h2)


def ccc_solve(
    table: PoseTable,
    Q: np.ndarray,
    B: np.ndarray,
    d1: ArrayLike,
    d2: ArrayLike,
    scale: ArrayLike,
    iters: int = CCC_ITERS,
    box: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vectorised Newton (unmirrored frame, per-seed target Q, heading sum B, scale).

    Steps are limited to MAX_STEP rad and the unknowns kept in [0, 2pi); seeds
    still far from a root after PRUNE_AFTER steps are dropped.  A seed stops
    iterating once it has converged (residual below 1e-14 times its scale), flown
    off (residual above 1e3) or reached a fixed point (a step that leaves it where
    it was, e.g. pushed against a bound of [0, 2pi): every later step would too),
    so each seed takes the steps it would take alone, whatever else is in the
    batch; also when it returns to where it was two steps before (a cycle of two
    iterates: a seed pinned at d1 = 0 would take every remaining step).  With ``box`` (rad),
    a seed with a turn past it is dropped (its root, if any, is another solver's).  Returns
    (d1, d2, converged mask, index of each returned seed in the input).
    """
    d1 = np.array(d1, dtype=float)
    d2 = np.array(d2, dtype=float)
    idx = np.arange(d1.size)
    scale = np.broadcast_to(np.asarray(scale, dtype=float), d1.shape).copy()
    act = idx.copy()  # the seeds still iterating (positions in d1, d2)
    kept = np.ones(d1.size, dtype=bool)  # not pruned
    b1 = np.full(d1.size, np.nan)  # each seed's iterate before the current one
    b2 = np.full(d1.size, np.nan)
    for it in range(iters):
        if act.size == 0:
            break
        a1, a2, Qa, Ba, sa = d1[act], d2[act], Q[act], B[act], scale[act]
        d3 = np.mod(Ba - a1 + a2, TWO_PI)
        z, (ch1, dc1, ch2, dc2, ch3, dc3, e1, e2, e3, h1, h2) = ccc_pos(table, a1, a2, d3)
        F = z - Qa
        aF = np.abs(F)
        if it == PRUNE_AFTER:  # keep only the seeds that are closing in on a root
            far = ~(aF < PRUNE_RESIDUAL * sa)
            kept[act[far]] = False
        stop = (aF < 1e-14 * sa) | (aF > 1e3)
        if it == PRUNE_AFTER:
            stop |= far
        if box is not None:
            out = (a1 > box) | (a2 > box) | (d3 > box)
            kept[act[out]] = False
            stop |= out
        # derivatives of the position; d3 = B - d1 + d2
        t3 = h2 * (dc3 * e3 + 0.5j * ch3 * e3)
        dz1 = dc1 * e1 + 0.5j * ch1 * e1 + 1j * h1 * ch2 * e2 + 1j * h2 * ch3 * e3 - t3
        dz2 = h1 * (dc2 * e2 - 0.5j * ch2 * e2) - 1j * h2 * ch3 * e3 + t3
        det = dz1.real * dz2.imag - dz2.real * dz1.imag
        st1 = -(dz2.imag * F.real - dz2.real * F.imag) / det
        st2 = -(-dz1.imag * F.real + dz1.real * F.imag) / det
        norm = np.hypot(st1, st2)
        k = np.where(norm > MAX_STEP, MAX_STEP / norm, 1.0)
        good = np.isfinite(st1) & np.isfinite(st2) & ~stop
        n1 = np.where(good, np.minimum(np.maximum(a1 + k * st1, 0.0), TWO_PI - 1e-15), a1)
        n2 = np.where(good, np.minimum(np.maximum(a2 + k * st2, 0.0), TWO_PI - 1e-15), a2)
        d1[act], d2[act] = n1, n2
        # a fixed point, or a cycle of two iterates (e.g. pinned against a bound): every later
        # step would repeat it
        cycle = ((n1 == a1) & (n2 == a2)) | ((n1 == b1[act]) & (n2 == b2[act]))
        b1[act], b2[act] = a1, a2
        act = act[good & ~cycle]
    keep = np.nonzero(kept)[0]
    d1, d2, Q, B, scale = d1[keep], d2[keep], Q[keep], B[keep], scale[keep]
    d3 = np.mod(B - d1 + d2, TWO_PI)
    z, _ = ccc_pos(table, d1, d2, d3)
    ok = np.abs(z - Q) <= ROOT_TOL * scale
    return d1, d2, ok, idx[keep]


def local_minima_seeds(r: np.ndarray, count: int, periodic: bool = True) -> np.ndarray:
    """Flat indices (..., count) of the smallest local minima of r (..., G1, G2), -1 if fewer.

    A cell is a local minimum when none of its 8 neighbours (periodic, or for a block
    cut out of a grid: only those inside) is smaller; the minima of each grid are
    ranked by r.
    """
    G1, G2 = r.shape[-2:]
    if periodic:
        rp = np.concatenate([r[..., -1:, :], r, r[..., :1, :]], axis=-2)  # periodic padding
        rp = np.concatenate([rp[..., -1:], rp, rp[..., :1]], axis=-1)
    else:
        rp = np.full(r.shape[:-2] + (G1 + 2, G2 + 2), np.inf)
        rp[..., 1:-1, 1:-1] = r
    nb = None
    for i in (0, 1, 2):
        for j in (0, 1, 2):
            if i == 1 and j == 1:
                continue
            s = rp[..., i : i + G1, j : j + G2]  # a view: no copy
            nb = s if nb is None else np.minimum(nb, s)
    R: np.ndarray = np.where(r <= nb, r, np.inf).reshape(r.shape[:-2] + (-1,))
    k = min(count, R.shape[-1])
    part = (
        np.argpartition(R, k - 1, axis=-1)[..., :k]
        if k < R.shape[-1]
        else np.broadcast_to(np.arange(R.shape[-1]), R.shape).copy()
    )
    vals = np.take_along_axis(R, part, axis=-1)
    order = np.argsort(vals, axis=-1, kind="stable")
    part = np.take_along_axis(part, order, axis=-1)
    vals = np.take_along_axis(vals, order, axis=-1)
    return np.where(np.isfinite(vals), part, -1)
