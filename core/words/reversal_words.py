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
closed form in the arcs.  The arcs lie on unit circles and a reversal is a
rigid piece, so the middle circle's centre is at a fixed distance from the
other two: the roots are the (at most two) intersections of two circles, in
closed form, as for the Dubins CCC words (:func:`reversal_ccc_many`).  When the
acceleration bound binds, L(2) < 2 L(1) and these words are shorter than turns
joined at zero curvature; when only the rate
bound binds they have the same transition lengths and differ in shape.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable
from .candidates import Candidate

__all__ = ["reversal_ccc", "reversal_ccc_many", "reversal_pieces"]

TWO_PI = 2.0 * math.pi
ROOT_TOL = 1e-10  # normalised residual accepted as a root (times max(1, |p|))
SAME_ROOT = 1e-9  # rad: two roots closer than this in both arcs are one
WRAP_TOL = 1e-12  # rad: an arc within this of 2 pi is a zero arc


def _pos(table: PoseTable, th: np.ndarray, t1: np.ndarray, t2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    e3 = np.exp(1j * (th - L1)) * np.conj(a) * b  # exp(i theta3)
    z = table.z_rise + ef1 * (-1j) * (a - 1.0)
    ef2 = ef1 * a  # exp(i (L1/2 + t1))
    z = z + ef2 * (table.z_rev + 1j * (np.conj(b) - 1.0))
    ef3 = ef2 * np.conj(b)  # exp(i (L1/2 + t1 - t2))
    z = z + ef3 * (np.conj(table.z_rev) - 1j * (e3 - 1.0))
    z = z + np.exp(1j * th) * np.conj(table.z_rise)  # exp(i (f4 + L1/2)) = exp(i th)
    return z, t3


def reversal_ccc(table: PoseTable, p: complex, th: float, word: str) -> list[Candidate]:
    """Candidates (length, word, elements) of ``word`` ("LRL" or "RLR") with reversals."""
    return reversal_ccc_many(table, np.array([p]), np.array([th]), word)[0]


def reversal_ccc_many(
    table: PoseTable, P: ArrayLike, TH: ArrayLike, word: str, budget: ArrayLike | None = None
) -> list[list[Candidate]]:
    """:func:`reversal_ccc` for many queries at once, in closed form; with ``budget`` (per
    query, normalised length), only the candidates within it.

    The arcs are circles of radius 1 (normalised); the first arc's centre C1 is
    fixed by the start (after the rise) and the third's, C3, by the goal (before
    the fall).  A reversal is a rigid piece, so it joins two arcs whose centres
    are D = |z_rev - 2i| apart: at heading phi on the first arc,
    C2 - C1 = e^{i phi} (z_rev - 2i), and at heading phi' on the middle arc,
    C3 - C2 = e^{i phi'} (conj(z_rev) + 2i).  So C2 is one of the (at most two)
    intersections of the circles of radius D about C1 and C3, as for the Dubins
    CCC words, and the arcs follow from phi and phi'.  Every root is checked
    against the end position of :func:`_pos`.
    """
    P = np.asarray(P, dtype=complex).ravel()
    TH = np.asarray(TH, dtype=float).ravel()
    n = P.size
    out: list[list[Candidate]] = [[] for _ in range(n)]
    if n == 0:
        return out
    s1 = 1.0 if word[0] == "L" else -1.0
    Q = P if s1 > 0 else P.conjugate()
    TQ = TH if s1 > 0 else -TH
    L1 = table.L1
    half = 0.5 * L1
    e_half = complex(math.cos(half), math.sin(half))
    c1 = table.z_rise + 1j * e_half  # centre of the first arc
    e_fall = np.exp(1j * (TQ - half))  # heading before the fall
    c3 = Q - np.exp(1j * TQ) * np.conj(table.z_rise) + 1j * e_fall  # centre of the third arc
    w1 = table.z_rev - 2j  # C2 - C1 = e^{i phi} w1
    w2 = np.conj(table.z_rev) + 2j  # C3 - C2 = e^{i phi'} w2
    D = abs(w1)
    u = c3 - c1
    m = np.abs(u)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = np.where(m > 0.0, u / np.where(m > 0.0, m, 1.0), 1.0)
        off = np.sqrt(np.maximum(D * D - 0.25 * m * m, 0.0))
    exists = m <= 2.0 * D
    qi = np.repeat(np.nonzero(exists)[0], 2)
    if qi.size == 0:
        return out
    sign = np.tile([1.0, -1.0], qi.size // 2)
    c2 = c1 + 0.5 * u[qi] + 1j * sign * off[qi] * direction[qi]
    phi = np.angle(c2 - c1) - math.atan2(w1.imag, w1.real)
    phi2 = np.angle(c3[qi] - c2) - math.atan2(w2.imag, w2.real)
    t1 = np.mod(phi - half, TWO_PI)
    t2 = np.mod(phi - phi2, TWO_PI)
    q, tq = Q[qi], TQ[qi]
    z, t3 = _pos(table, tq, t1, t2)
    # an arc that wrapped to just below 2 pi by round-off is an arc of zero (the end pose
    # depends on the arcs mod 2 pi only): not a full loop
    t1, t2, t3 = (np.where(t > TWO_PI - WRAP_TOL, 0.0, t) for t in (t1, t2, t3))
    scale = np.maximum(1.0, np.abs(P[qi]))
    good = np.abs(z - q) <= ROOT_TOL * scale
    base = 2.0 * table.L1 + 2.0 * table.L2
    if budget is not None:
        good &= base + t1 + t2 + t3 <= np.asarray(budget, dtype=float)[qi]
    seen: dict = {}
    for k in np.nonzero(good)[0]:
        i = int(qi[k])
        a, b, c = float(t1[k]), float(t2[k]), float(t3[k])
        prev = seen.setdefault(i, [])
        if any(abs(a - x) < SAME_ROOT and abs(b - y) < SAME_ROOT for x, y in prev):
            continue
        prev.append((a, b))
        out[i].append((base + a + b + c, word, (("V", s1, a, b, c),)))
    return out


def reversal_pieces(
    table: PoseTable, s1: float, arcs: Sequence[float], k_max: float
) -> tuple[list[tuple], tuple[float, ...], tuple[float, ...]]:
    """Pieces (m, 1/m), signed turn angles (rad) and turn lengths (m) of a reversal CCC.

    Each turn is counted to the middle of the reversals that bound it.
    """
    t1, t2, t3 = arcs
    k = k_max
    L1, L2 = table.L1 / k, table.L2 / k
    pos, neg = s1 * k, -s1 * k
    tr = table.transition  # a transition of the table's family
    pieces = [
        tr(L1, 0.0, pos, k),
        ("arc", t1 / k, pos, pos),
        tr(L2, pos, neg, k),
        ("arc", t2 / k, neg, neg),
        tr(L2, neg, pos, k),
        ("arc", t3 / k, pos, pos),
        tr(L1, pos, 0.0, k),
    ]
    h = table.rev_half
    angles = (s1 * (0.5 * table.L1 + t1 + h), -s1 * (2 * h + t2), s1 * (h + t3 + 0.5 * table.L1))
    lengths = (L1 + t1 / k + 0.5 * L2, L2 + t2 / k, 0.5 * L2 + t3 / k + L1)
    return pieces, angles, lengths
