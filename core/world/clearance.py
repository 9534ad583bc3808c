"""A certified lower bound of the distance from a whole path to the forbidden set.

Chord bound.  Let a piece of a path of arc length h have curvature |k| <= K everywhere, and let
d(s) be the signed distance of its point at s from the line through its two ends.  Then d(0) =
d(h) = 0 and |d''(s)| = |k(s) cos(.)| <= K, so |d(s)| <= K s (h - s) / 2 <= K h^2 / 8 (the
comparison with the parabola K s (h - s) / 2, which has d'' = -K).  With K h <= 1 the heading
stays within 1 rad of the chord's direction, so the point's projection moves monotonically from
one end of the chord to the other: every point of the piece is within K h^2 / 8 of the *segment*
(the chord), and every point of the chord within K h^2 / 8 of the piece.  Hence, with D the
exact distance of the chord to the forbidden set (shapely, :meth:`World.chord_distances`),

    D - K h^2 / 8  <=  distance of the piece  <=  D + K h^2 / 8.

A line segment is its own chord (K = 0).  On a transition k goes monotonically from k0 to k1, so
K = max(|k0|, |k1|); on an arc K = |k|.

The path is cut into pieces at every segment boundary and, inside arcs and transitions, into
equal pieces of at most ``CHORD_STEP`` turning radii (1/K): the bound is at most
``CHORD_STEP**2 / 8`` = 2 % of a turning radius.  Pieces that could hold the minimum (their lower
bound below the least upper bound found) are split in ``SPLIT`` and measured again, until their
bound is below ``TOLERANCE`` turning radii of the path's largest curvature (at most ``MAX_LEVELS``
times).  The chord ends are
the path's own samples (:meth:`core.geometry.path.Path.sample`, exact to about 1e-12 of the
scale); ``POSITION_RTOL`` of the scale is subtracted for them.  The result is a true lower bound
of the distance of the whole continuous path, within about twice ``TOLERANCE`` turning radii of it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..geometry.path import Path
from .polygons import World

__all__ = [
    "Clearance",
    "certified_clearance",
    "certified_clearances",
    "CHORD_STEP",
    "SPLIT",
    "TOLERANCE",
    "MAX_LEVELS",
    "POSITION_RTOL",
]

#: Longest piece of an arc or a transition at the first level (turning radii 1/K): K h <= 1 is
#: needed, and 0.4 bounds the deviation from the chord by 2 % of the radius.
CHORD_STEP = 0.4
#: Pieces a refined piece is split in.
SPLIT = 8
#: Refinement stops once a piece's deviation bound is below this (turning radii).
TOLERANCE = 1e-5
#: Most refinement levels (0.02 -> 3e-4 -> 5e-6 -> 8e-8 turning radii with SPLIT = 8).
MAX_LEVELS = 4
#: Error of a sampled position, relative to max(1 m, |coordinates|, path length).
POSITION_RTOL = 1e-10


@dataclass(frozen=True)
class Clearance:
    """Certified clearance of one path: ``lower`` (m) <= its true distance to the forbidden set;
    ``s`` (m) the arc length of the piece where it is reached; ``owner`` the nearest piece's
    owner (obstacle index, or -1 for the keep-in boundary; -2 in an empty world)."""

    lower: float
    s: float
    owner: int


def _pieces(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(s_start, s_end, K) of the first-level pieces of ``path`` (arrays)."""
    segs = path.segments
    s0 = np.array([g.s0 for g in segs])
    L = np.array([g.length for g in segs])
    K = np.array([max(abs(g.curvature_start), abs(g.curvature_end)) for g in segs])
    n = np.maximum(np.ceil(L * K / CHORD_STEP), 1).astype(np.int64)
    seg = np.repeat(np.arange(len(segs)), n)
    first = np.cumsum(n) - n
    j = np.arange(seg.size) - first[seg]
    step = L[seg] / n[seg]
    a = s0[seg] + j * step
    b = np.where(j == n[seg] - 1, s0[seg] + L[seg], a + step)
    return a, b, K[seg]


def certified_clearances(paths: Iterable[Path], world: World) -> list[Clearance]:
    """:func:`certified_clearance` of many paths, their pieces measured together."""
    return _measure(list(paths), world)


def certified_clearance(path: Path, world: World) -> Clearance:
    """A lower bound (m) of the distance of the whole path to ``world``'s forbidden set (module
    docstring); ``inf`` in an empty world."""
    return _measure([path], world)[0]


def _measure(paths: list[Path], world: World) -> list[Clearance]:
    if world.empty or not paths:
        return [Clearance(math.inf, 0.0, -2) for _ in paths]
    A: list[np.ndarray] = []
    B: list[np.ndarray] = []
    K: list[np.ndarray] = []
    P: list[np.ndarray] = []
    for i, path in enumerate(paths):
        if not path.segments:  # a path of length 0: its start point
            a, b, k = np.zeros(1), np.zeros(1), np.zeros(1)
        else:
            a, b, k = _pieces(path)
        A.append(a)
        B.append(b)
        K.append(k)
        P.append(np.full(a.size, i))
    a, b, k, p = (np.concatenate(v) for v in (A, B, K, P))
    tol = np.array(
        [POSITION_RTOL * max(1.0, world.scale, path.length, abs(path.start[0]), abs(path.start[1])) for path in paths]
    )
    # the refinement's tolerance: TOLERANCE turning radii of each path's largest curvature
    kpath = np.zeros(len(paths))
    np.maximum.at(kpath, p, k)
    scale = TOLERANCE / np.where(kpath > 0.0, kpath, 1.0)
    best_lower = np.full(len(paths), math.inf)
    best_s = np.zeros(len(paths))
    best_owner = np.full(len(paths), -2, dtype=np.int64)
    level = 0
    while a.size:
        lower, upper, owner = _chords(paths, world, a, b, k, p, tol)
        ub = np.full(len(paths), math.inf)
        np.minimum.at(ub, p, upper)
        bound = k * (b - a) ** 2 / 8.0
        # pieces that may hold the minimum and whose bound is still loose are split further
        again = (lower < ub[p]) & (bound > scale[p]) & (level < MAX_LEVELS)
        done = ~again
        if done.any():
            _keep(best_lower, best_s, best_owner, lower[done], 0.5 * (a[done] + b[done]), owner[done], p[done])
        a, b, k, p = a[again], b[again], k[again], p[again]
        if a.size:
            t = np.arange(SPLIT) / SPLIT
            w = (b - a)[:, None]
            na = (a[:, None] + w * t).ravel()
            nb = np.concatenate([na.reshape(-1, SPLIT)[:, 1:], b[:, None]], axis=1).ravel()
            a, b, k, p = na, nb, np.repeat(k, SPLIT), np.repeat(p, SPLIT)
        level += 1
    return [Clearance(float(best_lower[i]), float(best_s[i]), int(best_owner[i])) for i in range(len(paths))]


def _keep(
    best_lower: np.ndarray,
    best_s: np.ndarray,
    best_owner: np.ndarray,
    lower: np.ndarray,
    s: np.ndarray,
    owner: np.ndarray,
    p: np.ndarray,
) -> None:
    """Per path, the least lower bound over the finished pieces (and where)."""
    order = np.lexsort((lower, p))
    ps, first = np.unique(p[order], return_index=True)
    pick = order[first]
    better = lower[pick] < best_lower[ps]
    ps, pick = ps[better], pick[better]
    best_lower[ps] = lower[pick]
    best_s[ps] = s[pick]
    best_owner[ps] = owner[pick]


def _chords(
    paths: list[Path], world: World, a: np.ndarray, b: np.ndarray, k: np.ndarray, p: np.ndarray, tol: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower and upper bounds of the distance of each piece [a, b] of path p (curvature <= k)."""
    xa, ya, xb, yb = (np.empty(a.size) for _ in range(4))
    for i in np.unique(p).tolist():
        m = p == i
        path = paths[i]
        got = path.sample(np.concatenate([a[m], b[m]]))
        n = int(np.count_nonzero(m))
        xa[m], ya[m] = got["x"][:n], got["y"][:n]
        xb[m], yb[m] = got["x"][n:], got["y"][n:]
    d, owner = world.chord_distances(xa, ya, xb, yb)
    bound = k * (b - a) ** 2 / 8.0
    return d - bound - tol[p], d + bound + tol[p], owner
