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
turning Th, theta2 = Th - L1 - theta1 - h(A), and the end position is

    z = K(Th) + u G(A),   u = e^{i (L1/2 + theta1)},
    G(A) = -i + e^{i h/2} cd + i e^{i h},
    K(Th) = z_rise + i e^{i L1/2} - i e^{i (Th - L1/2)} + e^{i Th} conj(z_rise)

(the two arcs lie on unit circles; the second arc's end, at heading Th - L1/2, is
fixed by the goal).  So |G(A)| = |p - K| is one scalar equation in A, and theta1
follows from the argument of u.  It is solved in s = sqrt(1 - A): the sign changes
of |G|^2 - |p - K|^2 on the TABLE_POINTS nodes of a table of cd and h (each node
by direct quadrature) bracket the roots, which regula falsi (Illinois) finishes on
cd and h by direct quadrature, so the goal is hit to machine precision.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable
from ..shapes.quadrature import heading_nodes, panel_edges
from .candidates import Candidate

if TYPE_CHECKING:
    from ..geometry.ramp_table import RampPoseTable
    from ..shapes.shape import TanhTanShape

__all__ = ["dip_pair", "dip_pair_many", "dip_pieces", "DIP_WORDS"]

TWO_PI = 2.0 * math.pi
DIP_WORDS = {"LSL": "LL", "RSR": "RR"}
TABLE_POINTS = 257
#: Regula-falsi steps at most per bracket, and the bracket width (in s) that ends them.
ITERS = 40
XTOL = 1e-15
#: Accepted s = sqrt(1 - A): a dip that is neither a full turn (s = 0) nor a zero straight (s = 1).
S_MIN = 1e-7
#: A root polished by one Newton step counts when |G|^2 - R^2 is within this, times |G| + R
#: (|G| - R, a position error, within it: also for the tiny dips, where |G| is small); else
#: regula falsi on quadrature.
POLISH_TOL = 1e-13
ROOT_TOL = 1e-10
#: rad: a first arc within this of 2 pi is an arc of 0 (its round-off wrap).
WRAP_TOL = 1e-12
MAX_L1 = 8.0 * math.pi  # longer transitions: the nodes of the rule are too coarse
#: Graded levels and Gauss-Legendre nodes per panel of the dip's rule (see _rule).
RULE_GRADED_LEVELS = 4
RULE_NODES = 12


def _rule(table: PoseTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, weights and H of the dip's quadrature (cached on the table): the position-only
    rule of core.geometry.path (4 graded levels, 12 nodes) on the reference rule's 32 uniform panels,
    which keep the phase change per panel below ~1.6 rad up to MAX_L1."""
    cached = table.shared.get("dip_rule")
    if cached is None:
        # dips are the bump family's (a ramp table has its own dip_exact)
        v, w, H = heading_nodes(
            cast("TanhTanShape", table.tuning.shape), panel_edges(32, RULE_GRADED_LEVELS), RULE_NODES
        )
        cached = (v, w, H)
        table.shared["dip_rule"] = cached  # benign race: every thread builds the same
    return cached


def _dip_exact(table: PoseTable, A: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(chord, heading change, transition length) of the dip 1 -> A -> 1, by quadrature."""
    if table.family != "bump":  # the ramp's dips: its own quadrature
        return cast("RampPoseTable", table).dip_exact(A)
    A = np.atleast_1d(np.asarray(A, dtype=float))
    u = 1.0 - A
    a = np.abs(u)  # Tuning.length_hat, vectorised
    L = np.maximum(a * table.tuning.p_hat, np.sqrt(a) * table.tuning.q_hat)
    h = L * (1.0 + A)
    v, w, H = _rule(table)
    ph = np.outer(L, v) - np.outer(u * L, H) - 0.5 * h[:, None]
    cd = 2.0 * L * (np.cos(ph) @ w)
    return cd, h, L


def _dip_interp(table: PoseTable) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Interpolation table of (chord, heading) over s = sqrt(1 - A) in [0, 1]."""
    cached = table.shared.get("dip")
    if cached is None:
        s = np.linspace(0.0, 1.0, TABLE_POINTS)
        cd, h, _ = _dip_exact(table, 1.0 - s * s)
        cached = (s, cd, h)
        table.shared["dip"] = cached  # benign race: every thread builds the same
    return cached


def _pos(
    table: PoseTable, th: np.ndarray, t1: np.ndarray, cd: np.ndarray, h: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """End position (unmirrored) and second arc of the pair (th total turning, t1 first arc,
    cd and h the dip's chord and heading change)."""
    L1 = table.L1
    f1 = 0.5 * L1
    t2 = th - L1 - t1 - h
    return _constant(table, th) + np.exp(1j * (f1 + t1)) * _g(cd, h), t2


def _g(cd: np.ndarray, h: np.ndarray) -> np.ndarray:
    """G = -i + e^{i h/2} cd + i e^{i h}: the pair's end, less K, is e^{i(L1/2 + t1)} G."""
    e = np.exp(0.5j * h)
    return -1j + e * cd + 1j * (e * e)


def _constant(table: PoseTable, th: np.ndarray) -> np.ndarray:
    """K(Th) of the module docstring (th total turning, rad)."""
    f1 = 0.5 * table.L1
    return table.z_rise + 1j * np.exp(1j * f1) - 1j * np.exp(1j * (th - f1)) + np.exp(1j * th) * np.conj(table.z_rise)


def dip_pair(table: PoseTable, p: complex, th: float, word: str) -> list[Candidate]:
    """Candidates (length, word, elements) of the dip-joined pair for LSL/RSR.

    The total turning is the goal heading mod 2 pi, or one more full turn (long
    transitions can turn more than 2 pi on their own).
    """
    return dip_pair_many(table, np.array([p]), np.array([th]), word)[0]


def _illinois(
    f: Callable[[np.ndarray, np.ndarray], np.ndarray], a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray
) -> np.ndarray:
    """Roots in brackets [a, b] (fa fb <= 0, 1-D arrays), all together: regula falsi, Illinois."""
    a, b, fa, fb = a.copy(), b.copy(), fa.copy(), fb.copy()
    live = (fa != 0.0) & (fb != 0.0) & (np.abs(b - a) > XTOL)
    for _ in range(ITERS):
        idx = np.nonzero(live)[0]
        if idx.size == 0:
            break
        ai, bi, fai, fbi = a[idx], b[idx], fa[idx], fb[idx]
        x = bi - fbi * (bi - ai) / (fbi - fai)
        # a secant point on b itself: f(b) is zero to round-off (else bisection would halve
        # the bracket towards b for another ~25 steps, measured); b is the root
        done = x == bi
        if done.any():
            live[idx[done]] = False
            keep = ~done
            idx, ai, bi, fai, fbi, x = idx[keep], ai[keep], bi[keep], fai[keep], fbi[keep], x[keep]
            if idx.size == 0:
                break
        x = np.where((x > np.minimum(ai, bi)) & (x < np.maximum(ai, bi)), x, 0.5 * (ai + bi))
        fx = f(x, idx)
        same = np.sign(fx) == np.sign(fbi)  # x replaces b; a is kept (Illinois: halve fa)
        a[idx] = np.where(same, ai, bi)
        fa[idx] = np.where(same, 0.5 * fai, fbi)
        b[idx], fb[idx] = x, fx
        live[idx] = (fx != 0.0) & (np.abs(x - np.where(same, ai, bi)) > XTOL)
    return np.where(fa == 0.0, a, b)


def _lagrange(grid: np.ndarray, vals: np.ndarray, j: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cubic through the table's nodes j - 1 .. j + 2 (shifted inside the table) at x in
    [grid[j], grid[j + 1]], and its slope: per bracket, vectorised."""
    k = np.minimum(np.maximum(j - 1, 0), grid.size - 4)
    hstep = grid[1] - grid[0]
    u = (x - grid[k]) / hstep  # nodes at u = 0, 1, 2, 3
    y0, y1, y2, y3 = (vals[k + m] for m in range(4))
    b0 = -(u - 1.0) * (u - 2.0) * (u - 3.0) / 6.0
    b1 = u * (u - 2.0) * (u - 3.0) / 2.0
    b2 = -u * (u - 1.0) * (u - 3.0) / 2.0
    b3 = u * (u - 1.0) * (u - 2.0) / 6.0
    d0 = -((u - 2.0) * (u - 3.0) + (u - 1.0) * (u - 3.0) + (u - 1.0) * (u - 2.0)) / 6.0
    d1 = ((u - 2.0) * (u - 3.0) + u * (u - 3.0) + u * (u - 2.0)) / 2.0
    d2 = -((u - 1.0) * (u - 3.0) + u * (u - 3.0) + u * (u - 1.0)) / 2.0
    d3 = ((u - 1.0) * (u - 2.0) + u * (u - 2.0) + u * (u - 1.0)) / 6.0
    return b0 * y0 + b1 * y1 + b2 * y2 + b3 * y3, (d0 * y0 + d1 * y1 + d2 * y2 + d3 * y3) / hstep


def _roots(
    table: PoseTable,
    grid: np.ndarray,
    cdg: np.ndarray,
    hg: np.ndarray,
    R2: np.ndarray,
    j: np.ndarray,
    fa: np.ndarray,
    fb: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots s in the brackets [grid[j], grid[j + 1]] of |G|^2 = R2, and the dip's chord and
    heading at them (by direct quadrature).

    Regula falsi first on the table's cubic interpolants of cd and h (no quadrature), then
    one Newton step on direct quadrature with the interpolant's slope: two quadratures per
    bracket instead of about seven.  A bracket where that step does not end within
    POLISH_TOL of a root (a kink of the length law inside it) is solved as before, by regula
    falsi on direct quadrature."""

    def f_cubic(x: np.ndarray, i: np.ndarray) -> np.ndarray:
        cd, _ = _lagrange(grid, cdg, j[i], x)
        h, _ = _lagrange(grid, hg, j[i], x)
        g = _g(cd, h)
        return g.real**2 + g.imag**2 - R2[i]

    def f_exact(x: np.ndarray, i: np.ndarray) -> np.ndarray:
        cd, h, _ = _dip_exact(table, 1.0 - x * x)
        g = _g(cd, h)
        return g.real**2 + g.imag**2 - R2[i]

    a, b = grid[j], grid[j + 1]
    x0 = _illinois(f_cubic, a, b, fa, fb)
    cd, dcd = _lagrange(grid, cdg, j, x0)
    h, dh = _lagrange(grid, hg, j, x0)
    g = _g(cd, h)
    e = np.exp(0.5j * h)
    dg = e * dcd + (0.5j * e * cd - e * e) * dh  # dG/ds along the interpolants
    df = 2.0 * (g.real * dg.real + g.imag * dg.imag)
    cd0, h0, _ = _dip_exact(table, 1.0 - x0 * x0)
    g0 = _g(cd0, h0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x1 = x0 - (g0.real**2 + g0.imag**2 - R2) / df
    x1 = np.where(np.isfinite(x1) & (x1 >= a) & (x1 <= b), x1, x0)
    cd1, h1, _ = _dip_exact(table, 1.0 - x1 * x1)
    g1 = _g(cd1, h1)
    bad = np.flatnonzero(~(np.abs(g1.real**2 + g1.imag**2 - R2) <= POLISH_TOL * (np.abs(g1) + np.sqrt(R2))))
    if bad.size:
        xs = _illinois(lambda x, i: f_exact(x, bad[i]), a[bad], b[bad], fa[bad], fb[bad])
        x1[bad] = xs
        cd1[bad], h1[bad], _ = _dip_exact(table, 1.0 - xs * xs)
    return x1, cd1, h1


def dip_pair_many(
    table: PoseTable, P: ArrayLike, TH: ArrayLike, word: str | Sequence[str], budget: np.ndarray | None = None
) -> list[list[Candidate]]:
    """:func:`dip_pair` for many queries at once (all brackets together); ``word`` one word
    ("LSL" or "RSR") or one per query (both words' queries in one run: its fixed cost once).

    With ``budget`` (per query, normalised length) a total turning whose pairs are all longer
    is not solved: a pair is 2 L1 + theta1 + theta2 + 2 L_A long with theta1 + theta2 =
    total - L1 - h(A) and h(A) = L_A (1 + A) <= 2 L_A, so at least L1 + total; nor is a pair
    longer than it returned."""
    P = np.asarray(P, dtype=complex).ravel()
    TH = np.asarray(TH, dtype=float).ravel()
    out: list[list[Candidate]] = [[] for _ in range(P.size)]
    words = [word] * P.size if isinstance(word, str) else list(word)
    use = np.array([w in DIP_WORDS for w in words], dtype=bool)
    if table.L1 > MAX_L1 or P.size == 0 or not use.any():
        return out
    S1 = np.array([1.0 if w[0] == "L" else -1.0 for w in words])  # per query; mirrored if R
    Q = np.where(S1 > 0, P, P.conjugate())
    TQ = np.mod(S1 * TH, TWO_PI)
    # tasks: (query, total turning), per query the goal heading first, then one more turn
    qi = np.repeat(np.arange(P.size), 2)
    total = np.stack([TQ, TQ + TWO_PI], axis=1).ravel()
    keep = (total > table.L1) & use[qi]
    if budget is not None:
        budget = np.asarray(budget, dtype=float)
        keep &= table.L1 + total <= budget[qi]
    qi, total = qi[keep], total[keep]
    if qi.size == 0:
        return out
    grid, cdg, hg = _dip_interp(table)
    W = Q[qi] - _constant(table, total)  # = u G(A): |G| = |W|
    R2 = W.real**2 + W.imag**2
    G = _g(cdg, hg)
    F = (G.real**2 + G.imag**2)[None, :] - R2[:, None]  # (tasks, nodes)
    task, j = np.nonzero(np.sign(F[:, :-1]) * np.sign(F[:, 1:]) <= 0.0)
    if task.size == 0:
        return out

    s, cd, h = _roots(table, grid, cdg, hg, R2[task], j, F[task, j], F[task, j + 1])
    ok = (s >= S_MIN) & (s <= 1.0 - S_MIN)
    task, s, cd, h = task[ok], s[ok], cd[ok], h[ok]
    u = W[task] / _g(cd, h)
    t1 = np.mod(np.angle(u) - 0.5 * table.L1, TWO_PI)
    # an arc of 0 (or a tiny one) that round-off put just below 2 pi is an arc of 0: the end depends
    # on t1 mod 2 pi only, and t1 = 2 pi is the next candidate anyway
    t1 = np.where(t1 > TWO_PI - WRAP_TOL, 0.0, t1)
    # the first arc is known mod 2 pi: with a long total turning, t1 + 2 pi may fit too.  And a
    # tiny dip (|G| small) leaves the arcs' split hardly seen at the end (it moves by |G| times
    # the change of t1): t1 comes out to about eps / |G| only, and an arc of 0 slightly negative;
    # so the split with either arc 0 is tried too (each kept only if its end is at the goal)
    end = total[task] - table.L1 - h  # t1 + t2
    t1 = np.concatenate([t1, t1 + TWO_PI, np.zeros(t1.size), np.maximum(end, 0.0)])
    task, s, cd, h = (np.tile(a, 4) for a in (task, s, cd, h))
    tq, q = total[task], Q[qi[task]]
    z, t2 = _pos(table, tq, t1, cd, h)
    scale = np.maximum(1.0, np.abs(P[qi[task]]))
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
        i = int(qi[task[k]])
        length = 2.0 * table.L1 + a + c + 2.0 * L
        if budget is not None and length > budget[i]:
            continue  # cannot be chosen: not returned
        out[i].append((length, DIP_WORDS[words[i]], (("D", float(S1[i]), a, A, c),)))
    return out


def dip_pieces(
    table: PoseTable, s1: float, t1: float, A: float, t2: float, k_max: float
) -> tuple[list[tuple], tuple[float, ...], tuple[float, ...]]:
    """Pieces (m, 1/m), the two turns' signed angles (rad) and lengths (m)."""
    k = k_max
    L1 = table.L1 / k
    La = table.tuning.length_hat(1.0 - A) / k
    hi, lo = s1 * k, s1 * A * k
    tr = table.transition  # a transition of the table's family
    pieces = [
        tr(L1, 0.0, hi, k),
        ("arc", t1 / k, hi, hi),
        tr(La, hi, lo, k),
        tr(La, lo, hi, k),
        ("arc", t2 / k, hi, hi),
        tr(L1, hi, 0.0, k),
    ]
    h = 0.5 * La * k * (1.0 + A)
    angles = (s1 * (0.5 * table.L1 + t1 + h), s1 * (h + t2 + 0.5 * table.L1))
    lengths = (L1 + t1 / k + La, La + t2 / k + L1)
    return pieces, angles, lengths
