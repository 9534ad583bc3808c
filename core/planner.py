"""Two-pose smooth Dubins planner (paper Problem 1, section 5), exact and for any poses.

Everything is solved in the normalised frame (start at the origin, heading 0,
k_max = 1) and scaled back.  A left turn of heading change d >= 0 ends at
``z(d) = chord(d) * exp(i d/2)`` (``core.pose_table``); a right turn is the
mirror image ``conj(z(d))``.

CSC words (LSL, RSR, LSR, RSL).  With the first turn t and signs s1, s2, the
heading after it is s1*t and the second turn is q(t) = wrap_[0,2pi)(s2*(Th - s1 t)).
Condition (15) -- the straight leaves turn 1 along its final heading and
reaches the start of turn 2 -- is one scalar equation

    g(t) = Im(exp(-i s1 t) (p - M1 z(t)) - M2 z(q(t))) = 0,   l = Re(...) >= 0

with M the mirror for right turns.  g is continuous between the points where
q wraps; the roots are bracketed on a grid over [0, 2pi) split at those points
and solved with Brent's method to machine precision on the pose table (which
is itself exact to ~1e-14), so the goal is hit exactly, not to a grid step.

CCC words (LRL, RLR) for near poses: three alternating turns joined where the
curvature is zero; unknowns d1, d2 (d3 follows from the heading), two position
equations, solved by a damped 2-D Newton from the best cells of a coarse grid.

If no word has a solution (possible only with transitions far longer than the
distance between the poses) the planner goes straight ahead far enough that a
CSC to the goal must exist: long, but a valid path for every pair of poses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .dubins import DubinsPath, dubins_shortest
from .errors import InvalidInput, SolverFailure
from .path import Path
from .dip_words import dip_pair, dip_pieces
from .fast_csc import FAR_FACTOR, csc_root_in_bracket, csc_far_word
from .reversal_words import reversal_ccc, reversal_pieces
from .pose_table import PoseTable
from .turn import TurnInfo, turn_pieces

__all__ = ["Plan", "plan_two_pose", "best_elements", "assemble", "SMOOTH_WORDS", "CSC_WORDS", "CCC_WORDS",
           "ROOT_TOL", "MAX_NORMALISED_DISTANCE"]

TWO_PI = 2.0 * math.pi
CSC_WORDS = ("LSL", "RSR", "LSR", "RSL")
CCC_WORDS = ("LRL", "RLR")
SMOOTH_WORDS = CSC_WORDS + CCC_WORDS
_SIGN = {"L": 1.0, "R": -1.0}
#: Grid intervals over [0, 2pi) used to bracket the roots of g (per word).
CSC_GRID = 96
#: Grid per axis of the CCC seed search, seeds kept, largest Newton step (rad).
CCC_GRID = 40
CCC_SEEDS = 8
MAX_STEP = 0.5
#: After this many Newton steps, seeds whose residual (normalised) is above
#: PRUNE_RESIDUAL are dropped: they are not converging to a root.
PRUNE_AFTER = 8
PRUNE_RESIDUAL = 0.05
#: Residual (normalised length) below which a root is accepted.
ROOT_TOL = 1e-10
#: A straight shorter than this (normalised) in magnitude counts as zero.
LINE_TOL = 1e-12
#: Largest start-goal distance in turning radii: beyond it float64 cannot hold
#: the goal to 1e-9 of the turning radius.
MAX_NORMALISED_DISTANCE = 1e6


@dataclass(frozen=True)
class Plan:
    """A smooth path and what it was made of (lengths m, angles rad)."""

    word: str
    length: float
    turns: tuple
    path: Path
    dubins: DubinsPath | None
    elements: tuple = field(repr=False)   # normalised (("T", signed d) | ("S", l)), ...


def _wrap(x):
    return np.mod(x, TWO_PI)


# -- CSC -------------------------------------------------------------------------------
def _csc_residual(table: PoseTable, p: complex, th: float, s1: float, s2: float, t: float,
                  q: float) -> complex:
    ch1 = table.turn(t).chord
    ch2 = table.turn(q).chord
    z1 = ch1 * complex(math.cos(0.5 * t), s1 * math.sin(0.5 * t))
    z2 = ch2 * complex(math.cos(0.5 * q), s2 * math.sin(0.5 * q))
    rot = complex(math.cos(s1 * t), -math.sin(s1 * t))
    return (p - z1) * rot - z2


def _csc_intervals(th: float, word: str):
    """Sub-intervals of t in [0, 2pi] on which q(t) is linear (no wrap)."""
    s1, s2 = _SIGN[word[0]], _SIGN[word[2]]
    base = s2 * th
    # q(t) = wrap(base - s1 s2 t): it wraps where base - s1 s2 t = 2 pi n.
    slope = -s1 * s2
    breaks = {0.0, TWO_PI}
    for n in range(-3, 4):
        tb = (TWO_PI * n - base) / slope
        if 0.0 < tb < TWO_PI:
            breaks.add(tb)
    edges = sorted(breaks)
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a < 1e-15:
            continue
        mid = 0.5 * (a + b)
        yield s1, s2, slope, a, b, float(_wrap(base + slope * mid)), mid


def _csc_words(table: PoseTable, p: complex, th: float, words) -> list:
    """Candidates of the CSC words: grid brackets for all words at once, then Brent."""
    ivs, grids = [], []
    for word in words:
        for s1, s2, slope, a, b, q_mid, mid in _csc_intervals(th, word):
            n = max(2, int(math.ceil(CSC_GRID * (b - a) / TWO_PI)))
            ts = np.linspace(a, b, n + 1)
            ivs.append((word, s1, s2, slope, q_mid, mid, ts))
            grids.append(ts)
    if not ivs:
        return []
    T = np.concatenate(grids)
    S1 = np.concatenate([np.full(iv[6].size, iv[1]) for iv in ivs])
    S2 = np.concatenate([np.full(iv[6].size, iv[2]) for iv in ivs])
    Qs = np.concatenate([np.clip(iv[4] + iv[3] * (iv[6] - iv[5]), 0.0, TWO_PI) for iv in ivs])
    ch1, _, _ = table.chord(T)
    ch2, _, _ = table.chord(Qs)
    z1 = ch1 * np.exp(0.5j * S1 * T)             # mirror of a right turn = conjugate
    z2 = ch2 * np.exp(0.5j * S2 * Qs)
    G = ((p - z1) * np.exp(-1j * S1 * T) - z2).imag
    out, k = [], 0
    for word, s1, s2, slope, q_mid, mid, ts in ivs:
        g = G[k:k + ts.size]
        k += ts.size
        out += _csc_roots(table, p, th, word, s1, s2, slope, q_mid, mid, ts, g)
    return out


def _csc_word(table: PoseTable, p: complex, th: float, word: str) -> list:
    """Candidates of one CSC word (normalised frame)."""
    return _csc_words(table, p, th, [word])


def _csc_roots(table, p, th, word, s1, s2, slope, q_mid, mid, ts, g) -> list:
    def q_of(t):                                   # linear on the sub-interval
        return min(max(q_mid + slope * (t - mid), 0.0), TWO_PI)

    def gfun(t):
        return _csc_residual(table, p, th, s1, s2, t, q_of(t)).imag

    roots = [ts[i] for i in range(ts.size) if g[i] == 0.0]
    for i in np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]:
        # the scalar residual can differ from the vectorised one in the last bits:
        # re-check the bracket with the function Brent will use
        ga, gb = gfun(ts[i]), gfun(ts[i + 1])
        if ga == 0.0 or gb == 0.0:
            roots.append(ts[i] if ga == 0.0 else ts[i + 1])
        elif ga * gb < 0.0:
            # Newton safeguarded by bisection, with dg/dt from the table's chord slope
            t = csc_root_in_bracket(table, p, s1, s2, q_mid - slope * mid, slope, ts[i], ts[i + 1])
            roots.append(t if t is not None else
                         brentq(gfun, ts[i], ts[i + 1], xtol=1e-15, rtol=1e-15, maxiter=200))
    out = []
    scale = max(1.0, abs(p))
    for t in roots:
        q = q_of(t)
        w = _csc_residual(table, p, th, s1, s2, t, q)
        if abs(w.imag) > ROOT_TOL * scale or w.real < -LINE_TOL * scale:
            continue
        l = max(w.real, 0.0)
        length = table.turn(t).length + l + table.turn(q).length
        out.append((length, word, (("T", s1 * t), ("S", l), ("T", s2 * q))))
    return out


# -- CCC -------------------------------------------------------------------------------
def _ccc_pos(table: PoseTable, s1, d1, d2, d3):
    """End position (complex) of turns s1*d1, -s1*d2, s1*d3 (vectorised).

    ``s1`` may be +1, -1 or None: None returns the unmirrored (L R L) position.
    """
    d1, d2, d3 = np.broadcast_arrays(d1, d2, d3)
    d = np.stack([d1, d2, d3])
    e = np.exp(0.5j * d)
    ch, dc = table.chord_cs(d, e.real, e.imag)          # one table lookup for all three
    ch1, ch2, ch3 = ch
    dc1, dc2, dc3 = dc
    e1 = e[0]
    e2 = e[1].conjugate()            # the middle turn goes the other way
    e3 = e[2]
    h1 = e1 * e1
    h2 = h1 * (e2 * e2)
    z = ch1 * e1 + h1 * ch2 * e2 + h2 * ch3 * e3
    if s1 is not None and s1 < 0:
        z = np.conjugate(z)
    return z, (ch1, dc1, ch2, dc2, ch3, dc3, e1, e2, e3, h1, h2)


def _ccc_words(table: PoseTable, p: complex, th: float, words) -> list:
    """Candidates of the CCC words (LRL, RLR) joined at zero curvature.

    Every word is solved in the unmirrored L R L frame (an R L R word is the
    mirror image: target conj(p), heading -th), so all seeds of all words take
    the same vectorised Newton steps together.
    """
    g = (np.arange(CCC_GRID) + 0.5) * TWO_PI / CCC_GRID
    D1, D2 = np.meshgrid(g, g, indexing="ij")
    seeds = []
    for word in words:
        s1 = _SIGN[word[0]]
        q, base = (p if s1 > 0 else p.conjugate()), s1 * th
        D3 = _wrap(base - D1 + D2)
        z, _ = _ccc_pos(table, None, D1, D2, D3)
        r = np.abs(z - q)
        # local minima of the residual over the grid (8-neighbourhood, periodic)
        pad = np.pad(r, 1, mode="wrap")
        nb = np.stack([pad[1 + i:1 + i + CCC_GRID, 1 + j:1 + j + CCC_GRID]
                       for i in (-1, 0, 1) for j in (-1, 0, 1) if (i, j) != (0, 0)])
        cand = np.argwhere(r <= nb.min(axis=0))
        cand = cand[np.argsort(r[cand[:, 0], cand[:, 1]])][:CCC_SEEDS]
        for i, j in cand:
            seeds.append((word, s1, q, base, D1[i, j], D2[i, j]))
    if not seeds:
        return []
    W = [x[0] for x in seeds]
    S1 = np.array([x[1] for x in seeds])
    Q = np.array([x[2] for x in seeds])
    B = np.array([x[3] for x in seeds])
    with np.errstate(all="ignore"):
        d1, d2, ok, idx = _ccc_solve(table, Q, B, np.array([x[4] for x in seeds]),
                                     np.array([x[5] for x in seeds]), 30, abs(p))
    out, seen = [], []
    for a, b, k in zip(d1[ok], d2[ok], idx[ok]):
        word, s1, base = W[k], S1[k], B[k]
        c = float(_wrap(base - a + b))
        a, b = float(a), float(b)
        if any(w == word and abs(a - x) < 1e-9 and abs(b - y) < 1e-9 for w, x, y in seen):
            continue
        seen.append((word, a, b))
        length = table.turn(a).length + table.turn(b).length + table.turn(c).length
        out.append((length, word, (("T", s1 * a), ("T", -s1 * b), ("T", s1 * c))))
    return out


def _ccc_word(table: PoseTable, p: complex, th: float, word: str) -> list:
    """Candidates of one CCC word."""
    return _ccc_words(table, p, th, [word])


def _ccc_newton(table, p, s1, base, d1, d2, iters=30):
    """Newton from seeds (d1, d2) of one word; returns (d1, d2, converged mask)."""
    q = p if s1 > 0 else p.conjugate()
    n = np.size(d1)
    with np.errstate(all="ignore"):
        a, b, ok, idx = _ccc_solve(table, np.full(n, q), np.full(n, base), np.asarray(d1, float),
                                   np.asarray(d2, float), iters, abs(p))
    d1o, d2o, oko = np.array(d1, float), np.array(d2, float), np.zeros(n, dtype=bool)
    d1o[idx], d2o[idx], oko[idx] = a, b, ok
    return d1o, d2o, oko


def _ccc_solve(table, Q, B, d1, d2, iters, pabs):
    """Vectorised Newton (unmirrored frame, per-seed target Q and heading sum B).

    Steps are limited to MAX_STEP rad and the unknowns kept in [0, 2pi); seeds
    still far from a root after PRUNE_AFTER steps are dropped.  Returns
    (d1, d2, converged mask, index of each returned seed in the input).
    """
    idx = np.arange(d1.size)
    scale = max(1.0, pabs)
    for it in range(iters):
        d3 = _wrap(B - d1 + d2)
        z, (ch1, dc1, ch2, dc2, ch3, dc3, e1, e2, e3, h1, h2) = _ccc_pos(table, None, d1, d2, d3)
        F = z - Q
        aF = np.abs(F)
        if it == PRUNE_AFTER:            # keep only the seeds that are closing in on a root
            keep = aF < PRUNE_RESIDUAL * scale
            if not keep.all():
                d1, d2, Q, B, idx = d1[keep], d2[keep], Q[keep], B[keep], idx[keep]
                continue
        if d1.size == 0 or np.all((aF < 1e-14 * scale) | (aF > 1e3)):
            break                        # every seed converged (or flew off)
        # derivatives of the position; d3 = B - d1 + d2
        t3 = h2 * (dc3 * e3 + 0.5j * ch3 * e3)
        dz1 = dc1 * e1 + 0.5j * ch1 * e1 + 1j * h1 * ch2 * e2 + 1j * h2 * ch3 * e3 - t3
        dz2 = h1 * (dc2 * e2 - 0.5j * ch2 * e2) - 1j * h2 * ch3 * e3 + t3
        det = dz1.real * dz2.imag - dz2.real * dz1.imag
        st1 = -(dz2.imag * F.real - dz2.real * F.imag) / det
        st2 = -(-dz1.imag * F.real + dz1.real * F.imag) / det
        norm = np.hypot(st1, st2)
        k = np.where(norm > MAX_STEP, MAX_STEP / norm, 1.0)
        good = np.isfinite(st1) & np.isfinite(st2)
        d1 = np.where(good, np.clip(d1 + k * st1, 0.0, TWO_PI - 1e-15), d1)
        d2 = np.where(good, np.clip(d2 + k * st2, 0.0, TWO_PI - 1e-15), d2)
    d3 = _wrap(B - d1 + d2)
    z, _ = _ccc_pos(table, None, d1, d2, d3)
    ok = np.abs(z - Q) <= ROOT_TOL * scale
    return d1, d2, ok, idx


# -- assembling ------------------------------------------------------------------------
def _reach(table: PoseTable) -> float:
    """An upper bound of the chord of any turn in [0, 2pi] (normalised)."""
    return table.reach


def _normalise(start, goal, k: float):
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    c, s = math.cos(start[2]), math.sin(start[2])
    p = complex(k * (c * dx + s * dy), k * (-s * dx + c * dy))
    th = float(_wrap(goal[2] - start[2]))
    return p, th


def _candidates(table: PoseTable, p: complex, th: float, words) -> list:
    near = abs(p) <= FAR_FACTOR * _reach(table)
    csc = [w for w in words if w in CSC_WORDS]
    if near:
        out = _csc_words(table, p, th, csc)
    else:                       # one valid root per word: Newton from the Dubins arc
        out, rest = [], []
        for w in csc:
            c = csc_far_word(table, p, th, w)
            (out.append(c) if c is not None else rest.append(w))
        if rest:
            out += _csc_words(table, p, th, rest)
    found = {c[1] for c in out}
    if near:
        out += _ccc_words(table, p, th, [w for w in words if w in CCC_WORDS])
    for w in words:
        if w in ("LSL", "RSR") and near and w not in found:
            # no straight of length >= 0 exists: try joining the turns through a dip
            out += dip_pair(table, p, th, w)
    # Reversal-joined CCC words hold k_max on all three turns: their length is
    # 2 L1 + 2 L2 + a1 + a2 + a3 with arcs a >= 0 and a1 - a2 + a3 = (+-th - L1)
    # mod 2 pi, so a1 + a2 + a3 >= min(w, 2 pi - w) for w that residue.  Solve a
    # word only when this lower bound beats the best candidate so far.
    best = min((c[0] for c in out), default=math.inf)
    if near:
        for w in words:
            if w in CCC_WORDS:
                res = float(np.mod(_SIGN[w[0]] * th - table.L1, TWO_PI))
                if best > 2.0 * table.L1 + 2.0 * table.L2 + min(res, TWO_PI - res):
                    out += reversal_ccc(table, p, th, w)
    return out


def _fallback(table: PoseTable, p: complex, th: float) -> tuple:
    """Straight ahead far enough that a CSC to the goal must exist."""
    D = 4.0 * (abs(p) + 3.0 * _reach(table)) + 10.0
    rest = _candidates(table, p - D, th, CSC_WORDS)
    if not rest:
        raise SolverFailure(None, "no smooth path found, not even by the far fallback")
    length, word, elems = min(rest, key=lambda c: c[0])
    return length + D, "S" + word, (("S", D),) + elems


def _rank(c):
    """Sort key of a candidate: length (to 1e-12), then the word's place in SMOOTH_WORDS."""
    w = c[1]
    return (round(c[0], 12), SMOOTH_WORDS.index(w) if w in SMOOTH_WORDS else len(SMOOTH_WORDS))


def best_elements(table: PoseTable, start, goal, words=None):
    """The chosen solution without building the path: (length m, word, elements).

    ``elements`` are normalised (("T", signed turn) | ("S", line) | ("V", ...)); this
    is what :func:`plan_two_pose` assembles, and what route planning evaluates.
    """
    k = table.tuning.k_max
    p, th = _normalise(start, goal, k)
    if not (abs(p) <= MAX_NORMALISED_DISTANCE):
        raise InvalidInput("goal", f"is too far from start: the distance exceeds "
                           f"{MAX_NORMALISED_DISTANCE:g} turning radii")
    allowed = SMOOTH_WORDS if words is None else tuple(words)
    for w in allowed:
        if w not in SMOOTH_WORDS:
            raise InvalidInput("words", f"unknown word {w!r}; use {', '.join(SMOOTH_WORDS)}")
    cands = _candidates(table, p, th, allowed)
    if cands:
        length, word, elems = min(cands, key=_rank)
    elif words is not None:
        raise InvalidInput("words", f"none of {', '.join(allowed)} connects these poses "
                           "smoothly; allow more words")
    else:
        length, word, elems = _fallback(table, p, th)
    return length / k, word, elems


def plan_two_pose(table: PoseTable, start, goal, words=None) -> Plan:
    """Shortest smooth path from ``start`` to ``goal`` (poses (x m, y m, heading rad)).

    Raises InvalidInput when ``words`` admits no path or the poses are too far
    apart to be represented.
    """
    _, word, elems = best_elements(table, start, goal, words)
    return _assemble(table, start, goal, word, elems, words)


def assemble(table: PoseTable, start, goal, word: str, elems, words=None) -> Plan:
    """Build the :class:`Plan` (path, turns, Dubins reference) of a chosen solution."""
    return _assemble(table, start, goal, word, elems, words)


def _assemble(table: PoseTable, start, goal, word: str, elems, words) -> Plan:
    k = table.tuning.k_max
    pieces, turns, length = [], [], 0.0
    for kind, *vals in elems:
        v = vals[0]
        if kind == "V":                   # three turns joined by reversals (Eq. 10)
            pc, angles, lengths = reversal_pieces(table, vals[0], vals[1:], k)
            pieces += pc
            for a, ln in zip(angles, lengths):
                turns.append(TurnInfo("L" if a > 0 else "R", float(a), "large", k,
                                      table.L1 / k, ln))
            continue
        if kind == "D":                   # two same-direction turns joined by a dip
            pc, angles, lengths = dip_pieces(table, *vals, k)
            pieces += pc
            for a, ln in zip(angles, lengths):
                turns.append(TurnInfo("L" if a > 0 else "R", float(a), "large", k,
                                      table.L1 / k, ln))
            continue
        if kind == "S":
            if v > 0.0:
                pieces.append(("line", v / k, 0.0, 0.0))
            length += v / k
        else:
            pc, info = turn_pieces(table, v, k)
            pieces += pc
            turns.append(info)
            length += info.length
    path = Path(pieces, start=start, heading_table=table.heading)
    dub_words = None if words is None else [w for w in words]
    try:
        dub = dubins_shortest(start, goal, k, dub_words)
    except ValueError:
        dub = dubins_shortest(start, goal, k)
    return Plan(word=word, length=path.length, turns=tuple(turns), path=path, dubins=dub,
                elements=tuple(elems))
