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

__all__ = ["dip_pair", "dip_pair_many", "dip_pieces", "DIP_WORDS"]

TWO_PI = 2.0 * math.pi
DIP_WORDS = {"LSL": "LL", "RSR": "RR"}
TABLE_POINTS = 257
SEED_GRID = 12
SEEDS = 6
ITERS = 25
POLISH = 6
#: A seed's polish stops once its exact residual is below this (normalised, times max(1, |p|)).
POLISH_DONE = 1e-13
#: A seed's Newton run on the interpolated model stops once its model residual is below this
#: (normalised, times max(1, |p|)): far below POLISH_GATE, and the model's own error (about
#: 1e-6 against the exact chord) is what the polish removes.
MODEL_DONE = 1e-14
#: Seeds whose residual on the interpolated model is at least this (normalised, times
#: max(1, |p|)) after the model's Newton steps are not polished: over 8 tunings and
#: 190 000 seeds every seed that ended at a valid dip root had a model residual below
#: 1.3e-14, and only 0.2-4% of all seeds were below 1e-3.
POLISH_GATE = 1e-3
FD_STEP = 1e-7
ROOT_TOL = 1e-10
MAX_L1 = 8.0 * math.pi      # longer transitions: the nodes of the rule are too coarse


def _dip_exact(table: PoseTable, A):
    """(chord, heading change, transition length) of the dip 1 -> A -> 1, by quadrature."""
    A = np.atleast_1d(np.asarray(A, dtype=float))
    u = 1.0 - A
    a = np.abs(u)                            # Tuning.length_hat, vectorised
    L = np.maximum(a * table.tuning.p_hat, np.sqrt(a) * table.tuning.q_hat)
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


def _newton(table, q, th, t1, s, iters, exact, done=None):
    """Newton steps on (t1, s); with ``done`` (per-seed residual, normalised) a seed whose
    residual is below it stops there (the polish: exact evaluations are the costly part)."""
    t1 = np.array(t1, dtype=float)
    s = np.array(s, dtype=float)
    act = np.arange(t1.size)
    for _ in range(iters):
        if act.size == 0:
            break
        qa, tha, ta, sa = q[act], th[act], t1[act], s[act]
        z, _ = _pos(table, tha, ta, sa, exact)
        F = z - qa
        if done is not None:
            going = ~(np.abs(F) <= done[act])
            if not going.all():
                act, qa, tha, ta, sa, F = act[going], qa[going], tha[going], ta[going], sa[going], F[going]
                if act.size == 0:
                    break
        h = FD_STEP
        # the Jacobian from the interpolated chord even in the polish: the residual
        # (exact there) sets the root, the Jacobian only the rate of convergence
        zz, _ = _pos(table, np.tile(tha, 4), np.concatenate([ta + h, ta - h, ta, ta]),
                     np.concatenate([sa, sa, sa + h, sa - h]), False)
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
        t1[act] = np.maximum(ta + k * st1, 0.0)
        s[act] = np.clip(sa + k * st2, FD_STEP, 1.0 - FD_STEP)
    return t1, s


def dip_pair(table: PoseTable, p: complex, th: float, word: str) -> list:
    """Candidates (length, word, elements) of the dip-joined pair for LSL/RSR.

    The total turning is the goal heading mod 2 pi, or one more full turn (long
    transitions can turn more than 2 pi on their own).
    """
    return dip_pair_many(table, np.array([p]), np.array([th]), word)[0]


def dip_pair_many(table: PoseTable, P, TH, word: str) -> list:
    """:func:`dip_pair` for many queries at once (all seeds take the same Newton steps)."""
    P = np.asarray(P, dtype=complex).ravel()
    TH = np.asarray(TH, dtype=float).ravel()
    out = [[] for _ in range(P.size)]
    if word not in DIP_WORDS or table.L1 > MAX_L1 or P.size == 0:
        return out
    s1 = 1.0 if word[0] == "L" else -1.0
    Q = P if s1 > 0 else P.conjugate()
    TQ = np.mod(TH if s1 > 0 else -TH, TWO_PI)
    # tasks: (query, total turning), per query the goal heading first, then one more turn
    qi = np.repeat(np.arange(P.size), 2)
    total = np.stack([TQ, TQ + TWO_PI], axis=1).ravel()
    keep = total > table.L1
    qi, total = qi[keep], total[keep]
    if qi.size == 0:
        return out
    x = np.linspace(0.0, 1.0, SEED_GRID)
    T1 = (total - table.L1)[:, None, None] * x[None, :, None] + np.zeros((1, 1, SEED_GRID))
    S = np.broadcast_to(np.linspace(0.05, 0.95, SEED_GRID)[None, None, :], T1.shape)
    z, t2 = _pos(table, total[:, None, None], T1, S, False)
    r = np.where(t2 >= 0, np.abs(z - Q[qi][:, None, None]), np.inf).reshape(qi.size, -1)
    order = np.argsort(r, axis=1)[:, :SEEDS]
    task, col = np.nonzero(np.isfinite(np.take_along_axis(r, order, axis=1)))
    if task.size == 0:
        return out
    cell = order[task, col]
    tq, q = total[task], Q[qi[task]]
    scale = np.maximum(1.0, np.abs(P[qi[task]]))
    t1, s = _newton(table, q, tq, T1.reshape(qi.size, -1)[task, cell], S.reshape(qi.size, -1)[task, cell],
                    ITERS, False, done=MODEL_DONE * scale)
    # only seeds at a root of the interpolated model go on to the exact polish
    z, _ = _pos(table, tq, t1, s, False)
    near_root = np.abs(z - q) < POLISH_GATE * scale
    task, q, tq, t1, s, scale = (task[near_root], q[near_root], tq[near_root], t1[near_root], s[near_root],
                                 scale[near_root])
    if task.size == 0:
        return out
    t1, s = _newton(table, q, tq, t1, s, POLISH, True, done=POLISH_DONE * scale)
    z, t2 = _pos(table, tq, t1, s, True)
    good = (np.abs(z - q) <= ROOT_TOL * scale) & (t2 >= -1e-12)
    seen: dict = {}
    for k in np.nonzero(good)[0]:
        a, b, c = float(t1[k]), float(s[k]), max(float(t2[k]), 0.0)
        prev = seen.setdefault(int(task[k]), [])
        if any(abs(a - x) < 1e-9 and abs(b - y) < 1e-9 for x, y in prev):
            continue
        prev.append((a, b))
        A = 1.0 - b * b
        L = table.tuning.length_hat(1.0 - A)
        out[int(qi[task[k]])].append((2.0 * table.L1 + a + c + 2.0 * L, DIP_WORDS[word], (("D", s1, a, A, c),)))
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
