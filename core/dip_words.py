"""Two same-direction turns joined through a curvature dip (no straight between).

When a CSC word with both turns in the same direction needs a straight of
negative length (near poses: the smooth turns are less compact than Dubins
arcs), the two turns can still be joined without going to zero curvature:
rise 0 -> 1 (L1), arc theta1, dip 1 -> A -> 1 (two transitions of amplitude
1 - A, each of length L_A = L(1 - A)), arc theta2, fall 1 -> 0 (normalised
frame, a left pair; right pairs are mirrored).  A = 0 is the CSC word with a
zero straight; A -> 1 is one turn.

The dip is symmetric about its middle, so its end displacement is
``cd(A) * exp(i h(A)/2)`` with heading change ``h(A) = L_A (1 + A)`` and chord
``cd(A) = 2 L_A int_0^1 cos(L_A v - (1 - A) L_A H(v) - h/2) dv``.  With the goal
turning Th, theta2 = Th - L1 - theta1 - h(A) and two position equations remain
for (theta1, A): a 2-D Newton on an interpolated cd (seeding), polished with
cd by direct quadrature so the goal is hit to machine precision.
"""

from __future__ import annotations

import math

import numpy as np

from .pose_table import PoseTable

__all__ = ["dip_pair", "dip_pieces", "DIP_WORDS"]

TWO_PI = 2.0 * math.pi
DIP_WORDS = {"LSL": "LL", "RSR": "RR"}
TABLE_POINTS = 257
SEED_GRID = 12
SEEDS = 6
ITERS = 25
POLISH = 4
FD_STEP = 1e-7
ROOT_TOL = 1e-10
MAX_L1 = 8.0 * math.pi      # longer transitions: the nodes of the rule are too coarse


def _dip_exact(table: PoseTable, A):
    """(chord, heading change, transition length) of the dip 1 -> A -> 1, by quadrature."""
    A = np.atleast_1d(np.asarray(A, dtype=float))
    u = 1.0 - A
    L = np.array([table.tuning.length_hat(x) for x in u])
    h = L * (1.0 + A)
    H = table._Hc + 0.5
    ph = np.outer(L, table._v) - np.outer(u * L, H) - 0.5 * h[:, None]
    cd = 2.0 * L * (np.cos(ph) @ table._w)
    return cd, h, L


def _dip_interp(table: PoseTable):
    """Interpolation table of (chord, heading) over s = sqrt(1 - A) in [0, 1]."""
    cached = table.shared.get("dip")
    if cached is None:
        s = np.linspace(0.0, 1.0, TABLE_POINTS)
        cd, h, _ = _dip_exact(table, 1.0 - s * s)
        cached = (s, cd, h)
        table.shared["dip"] = cached       # benign race: every thread builds the same
    return cached


def _pos(table, th, t1, s, exact):
    if exact:
        cd, h, _ = _dip_exact(table, 1.0 - s * s)
    else:
        grid, cdg, hg = _dip_interp(table)
        cd, h = np.interp(s, grid, cdg), np.interp(s, grid, hg)
    L1 = table.L1
    e = lambda a: np.exp(1j * a)
    t2 = th - L1 - t1 - h
    f1 = 0.5 * L1
    z = table.z_rise + e(f1) * (-1j) * (e(t1) - 1.0)
    z = z + e(f1 + t1 + 0.5 * h) * cd
    f2 = f1 + t1 + h
    z = z + e(f2) * (-1j) * (e(t2) - 1.0) + e(f2 + t2 + f1) * np.conj(table.z_rise)
    return z, t2


def _newton(table, q, th, t1, s, iters, exact):
    for _ in range(iters):
        z, _ = _pos(table, th, t1, s, exact)
        F = z - q
        h = FD_STEP
        zz, _ = _pos(table, th, np.concatenate([t1 + h, t1 - h, t1, t1]),
                     np.concatenate([s, s, s + h, s - h]), exact)
        zz = zz.reshape(4, -1)
        da = (zz[0] - zz[1]) / (2 * h)
        db = (zz[2] - zz[3]) / (2 * h)
        det = da.real * db.imag - db.real * da.imag
        with np.errstate(divide="ignore", invalid="ignore"):
            st1 = -(db.imag * F.real - db.real * F.imag) / det
            st2 = -(-da.imag * F.real + da.real * F.imag) / det
        ok = np.isfinite(st1) & np.isfinite(st2)
        st1, st2 = np.where(ok, st1, 0.0), np.where(ok, st2, 0.0)
        norm = np.hypot(st1, st2)
        k = np.where(norm > 0.3, 0.3 / np.where(norm > 0, norm, 1.0), 1.0)
        t1 = np.maximum(t1 + k * st1, 0.0)
        s = np.clip(s + k * st2, FD_STEP, 1.0 - FD_STEP)
    return t1, s


def dip_pair(table: PoseTable, p: complex, th: float, word: str) -> list:
    """Candidates (length, word, elements) of the dip-joined pair for LSL/RSR.

    The total turning is the goal heading mod 2 pi, or one more full turn (long
    transitions can turn more than 2 pi on their own).
    """
    if word not in DIP_WORDS or table.L1 > MAX_L1:
        return []
    s1 = 1.0 if word[0] == "L" else -1.0
    q = p if s1 > 0 else p.conjugate()
    tq = float(np.mod(th if s1 > 0 else -th, TWO_PI))
    out = []
    for total in (tq, tq + TWO_PI):
        if total > table.L1:
            out += _solve(table, p, q, total, s1, word)
    return out


def _solve(table, p, q, tq, s1, word) -> list:
    T1, S = np.meshgrid(np.linspace(0.0, tq - table.L1, SEED_GRID),
                        np.linspace(0.05, 0.95, SEED_GRID), indexing="ij")
    z, t2 = _pos(table, tq, T1, S, False)
    r = np.where(t2 >= 0, np.abs(z - q), np.inf).ravel()
    order = np.argsort(r)[:SEEDS]
    order = order[np.isfinite(r[order])]
    if order.size == 0:
        return []
    t1, s = _newton(table, q, tq, T1.ravel()[order], S.ravel()[order], ITERS, False)
    t1, s = _newton(table, q, tq, t1, s, POLISH, True)
    z, t2 = _pos(table, tq, t1, s, True)
    scale = max(1.0, abs(p))
    good = (np.abs(z - q) <= ROOT_TOL * scale) & (t2 >= -1e-12)
    out, seen = [], []
    for a, b, c in zip(t1[good], s[good], t2[good]):
        a, b, c = float(a), float(b), max(float(c), 0.0)
        if any(abs(a - x) < 1e-9 and abs(b - y) < 1e-9 for x, y in seen):
            continue
        seen.append((a, b))
        A = 1.0 - b * b
        L = table.tuning.length_hat(1.0 - A)
        out.append((2.0 * table.L1 + a + c + 2.0 * L, DIP_WORDS[word], (("D", s1, a, A, c),)))
    return out


def dip_pieces(table: PoseTable, s1: float, t1: float, A: float, t2: float, k_max: float):
    """Pieces (m, 1/m), the two turns' signed angles (rad) and lengths (m)."""
    k = k_max
    L1 = table.L1 / k
    La = table.tuning.length_hat(1.0 - A) / k
    hi, lo = s1 * k, s1 * A * k
    pieces = [("transition", L1, 0.0, hi), ("arc", t1 / k, hi, hi),
              ("transition", La, hi, lo), ("transition", La, lo, hi),
              ("arc", t2 / k, hi, hi), ("transition", L1, hi, 0.0)]
    h = 0.5 * La * k * (1.0 + A)
    angles = (s1 * (0.5 * table.L1 + t1 + h), s1 * (h + t2 + 0.5 * table.L1))
    lengths = (L1 + t1 / k + La, La + t2 / k + L1)
    return pieces, angles, lengths
