"""CCC words whose opposite turns are joined by the direct reversal (Eq. 10).

L R L with reversals (R L R is its mirror image): the curvature rises 0 -> 1
(L1), holds 1 on an arc theta1, reverses 1 -> -1 over L2 = L(2), holds -1 on
theta2, reverses back, holds 1 on theta3 and falls 1 -> 0.  The reversal
turns the heading by zero overall, so with the goal heading Th
(normalised frame, start at the origin heading 0)

    theta3 = wrap(Th - L1 - theta1 + theta2)

and two position equations remain for (theta1, theta2) >= 0.  Every
transition is one of two fixed pieces of the shape (the rise, and the
reversal, both integrated once in the pose table), so the end position is a
closed form in the arcs and the solve is a vectorised 2-D Newton from the best
cells of a grid, like the zero-curvature-junction CCC words of
``core.planner``.  When the acceleration bound binds, L(2) < 2 L(1) and these
words are shorter than turns joined at zero curvature; when only the rate
bound binds they have the same transition lengths and differ in shape.
"""

from __future__ import annotations

import math

import numpy as np

from .pose_table import PoseTable

__all__ = ["reversal_ccc", "reversal_ccc_many", "reversal_pieces"]

TWO_PI = 2.0 * math.pi
GRID = 20
SEEDS = 6
PRUNE_AFTER = 8          # drop seeds whose residual is still above PRUNE_RESIDUAL
PRUNE_RESIDUAL = 0.05
ITERS = 40
MAX_STEP = 0.5
FD_STEP = 1e-7          # rad, central-difference step of the Jacobian
ROOT_TOL = 1e-10        # normalised residual accepted as a root (times max(1, |p|))


def _pos(table: PoseTable, th, t1, t2):
    """End position (complex, unmirrored L R L) and theta3 for arcs t1, t2.

    The heading after the fall is th (mod 2 pi) and the one before the third arc
    is th - L1/2 - theta3, so every rotation is a product of exp(i t1), exp(i t2)
    and per-query constants: two complex exponentials per point, not seven.
    """
    L1 = table.L1
    t3 = np.mod(th - L1 - t1 + t2, TWO_PI)
    a = np.exp(1j * t1)
    b = np.exp(1j * t2)
    ef1 = complex(math.cos(0.5 * L1), math.sin(0.5 * L1))
    e3 = np.exp(1j * (th - L1)) * np.conj(a) * b           # exp(i theta3)
    z = table.z_rise + ef1 * (-1j) * (a - 1.0)
    ef2 = ef1 * a                                          # exp(i (L1/2 + t1))
    z = z + ef2 * (table.z_rev + 1j * (np.conj(b) - 1.0))
    ef3 = ef2 * np.conj(b)                                 # exp(i (L1/2 + t1 - t2))
    z = z + ef3 * (np.conj(table.z_rev) - 1j * (e3 - 1.0))
    z = z + np.exp(1j * th) * np.conj(table.z_rise)        # exp(i (f4 + L1/2)) = exp(i th)
    return z, t3


def reversal_ccc(table: PoseTable, p: complex, th: float, word: str) -> list:
    """Candidates (length, word, elements) of ``word`` ("LRL" or "RLR") with reversals."""
    return reversal_ccc_many(table, np.array([p]), np.array([th]), word)[0]


def reversal_ccc_many(table: PoseTable, P, TH, word: str) -> list:
    """:func:`reversal_ccc` for many queries at once (all seeds take the same Newton steps)."""
    P = np.asarray(P, dtype=complex).ravel()
    TH = np.asarray(TH, dtype=float).ravel()
    n = P.size
    out = [[] for _ in range(n)]
    if n == 0:
        return out
    s1 = 1.0 if word[0] == "L" else -1.0
    Q = P if s1 > 0 else P.conjugate()
    TQ = TH if s1 > 0 else -TH
    g = (np.arange(GRID) + 0.5) * TWO_PI / GRID
    A, B = np.meshgrid(g, g, indexing="ij")
    z, _ = _pos(table, TQ[:, None, None], A, B)
    r = np.abs(z - Q[:, None, None])                                 # (n, GRID, GRID)
    nb = None
    for i in (-1, 0, 1):
        for j in (-1, 0, 1):
            if i or j:
                s = np.roll(r, (i, j), axis=(1, 2))
                nb = s if nb is None else np.minimum(nb, s)
    R = np.where(r <= nb, r, np.inf).reshape(n, -1)
    part = np.argpartition(R, SEEDS - 1, axis=1)[:, :SEEDS]
    vals = np.take_along_axis(R, part, axis=1)
    order = np.argsort(vals, axis=1, kind="stable")
    part = np.take_along_axis(part, order, axis=1)
    vals = np.take_along_axis(vals, order, axis=1)
    qi, si = np.nonzero(np.isfinite(vals))
    cell = part[qi, si]
    t1, t2 = A.ravel()[cell], B.ravel()[cell]
    q, tq = Q[qi], TQ[qi]
    scale = np.maximum(1.0, np.abs(P[qi]))
    idx = np.arange(qi.size)
    for it in range(ITERS):
        z, _ = _pos(table, tq, t1, t2)
        F = z - q
        if it == PRUNE_AFTER:
            keep = np.abs(F) < PRUNE_RESIDUAL * scale
            t1, t2, F, q, tq, scale, idx = (t1[keep], t2[keep], F[keep], q[keep], tq[keep], scale[keep],
                                            idx[keep])
        if np.all(np.abs(F) < 1e-14 * scale):
            break
        h = FD_STEP
        zz, _ = _pos(table, tq, np.stack([t1 + h, t1 - h, t1, t1]), np.stack([t2, t2, t2 + h, t2 - h]))
        da = (zz[0] - zz[1]) / (2 * h)
        db = (zz[2] - zz[3]) / (2 * h)
        det = da.real * db.imag - db.real * da.imag
        with np.errstate(divide="ignore", invalid="ignore"):
            st1 = -(db.imag * F.real - db.real * F.imag) / det
            st2 = -(-da.imag * F.real + da.real * F.imag) / det
        norm = np.hypot(st1, st2)
        k = np.where(norm > MAX_STEP, MAX_STEP / np.where(norm > 0, norm, 1.0), 1.0)
        ok = np.isfinite(st1) & np.isfinite(st2)
        t1 = np.where(ok, np.clip(t1 + k * st1, 0.0, TWO_PI - 1e-15), t1)
        t2 = np.where(ok, np.clip(t2 + k * st2, 0.0, TWO_PI - 1e-15), t2)
    z, t3 = _pos(table, tq, t1, t2)
    good = np.abs(z - q) <= ROOT_TOL * scale
    seen: dict = {}
    base = 2.0 * table.L1 + 2.0 * table.L2
    for k in np.nonzero(good)[0]:
        i = int(qi[idx[k]])
        a, b, c = float(t1[k]), float(t2[k]), float(t3[k])
        prev = seen.setdefault(i, [])
        if any(abs(a - x) < 1e-9 and abs(b - y) < 1e-9 for x, y in prev):
            continue
        prev.append((a, b))
        out[i].append((base + a + b + c, word, (("V", s1, a, b, c),)))
    return out


def reversal_pieces(table: PoseTable, s1: float, arcs, k_max: float):
    """Pieces (m, 1/m), signed turn angles (rad) and turn lengths (m) of a reversal CCC.

    Each turn is counted to the middle of the reversals that bound it.
    """
    t1, t2, t3 = arcs
    k = k_max
    L1, L2 = table.L1 / k, table.L2 / k
    pos, neg = s1 * k, -s1 * k
    pieces = [("transition", L1, 0.0, pos), ("arc", t1 / k, pos, pos),
              ("transition", L2, pos, neg), ("arc", t2 / k, neg, neg),
              ("transition", L2, neg, pos), ("arc", t3 / k, pos, pos),
              ("transition", L1, pos, 0.0)]
    h = table.rev_half
    angles = (s1 * (0.5 * table.L1 + t1 + h), -s1 * (2 * h + t2), s1 * (h + t3 + 0.5 * table.L1))
    lengths = (L1 + t1 / k + 0.5 * L2, L2 + t2 / k, 0.5 * L2 + t3 / k + L1)
    return pieces, angles, lengths
