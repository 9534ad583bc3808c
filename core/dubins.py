"""Classic Dubins shortest paths (the discontinuous-curvature reference solver).

A Dubins vehicle moves forward at unit speed with curvature bounded by
``k_max`` (1/m), i.e. minimum turning radius ``1 / k_max`` (m).  Its shortest
path between two poses is one of six three-segment *words* made of left arcs
(``L``), right arcs (``R``) and straight lines (``S``).

Every query is solved in the normalised frame of Shkel & Lumelsky (as in
OMPL's ``DubinsStateSpace``): the goal is moved into a frame where the start is
at the origin, the goal on the positive x-axis at distance ``d = D * k_max``
(turning radius 1), and the headings become ``alpha`` and ``beta``.  The
closed forms give the three normalised segment lengths ``(t, p, q)`` (arcs in
radians, the straight in radii); they are scaled back by ``1 / k_max``.

Conventions: poses are ``(x, y, heading)`` with x, y in metres and heading in
radians, counter-clockwise from +x.  Lengths are in metres, curvatures in 1/m.

Besides the scalar solver the module has a vectorised batch solver (for batch
planning) and :func:`dubins_route`, the shortest Dubins route through a
sequence of via points whose headings are free (dynamic programming over a
heading grid followed by a continuous local refinement).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize_scalar

from .geometry.angles import wrap_2pi

__all__ = [
    "WORDS",
    "CLOSURE_TOL",
    "DubinsPath",
    "RouteResult",
    "dubins_words",
    "csc_first_arcs_batch",
    "dubins_shortest",
    "dubins_words_batch",
    "dubins_shortest_batch",
    "dubins_endpose",
    "dubins_route",
    "dubins_route_length",
]

WORDS = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")

TWO_PI = 2.0 * math.pi
CLOSURE_TOL = 1e-9  # normalised units (radius 1), times max(1, d)
ANGLE_SNAP_TOL = 1e-10  # rad; an arc within this of 2*pi is a zero arc
TANGENT_TOL = 1e-12  # normalised units^2; p^2 >= -TANGENT_TOL counts as p = 0
COINCIDENT_TOL = 1e-20  # normalised units^2; LSL/RSR circles closer coincide
CCC_TOL = 1e-12  # slack on |cos(middle arc)| <= 1 for RLR / LRL
TIE_REL_TOL = 1e-12  # relative; words this close in length tie (WORDS order wins)
REFINE_SWEEPS = 8  # at most this many coordinate-descent sweeps in dubins_route
REFINE_SCAN = 16  # batch samples per heading bracket before the local search
REFINE_XATOL = 1e-8  # rad; heading tolerance of the local searches
REFINE_MAX_EVALS = 200  # cap on compass-search evaluations per heading
REFINE_GAIN_TOL = 1e-12  # relative; a sweep gaining less than this ends refinement

_SIGN = {"L": 1.0, "R": -1.0, "S": 0.0}


@dataclass(frozen=True)
class DubinsPath:
    """One Dubins path: a word and its three segment lengths.

    Attributes
    ----------
    word : str
        One of :data:`WORDS`, e.g. ``"LSR"``.
    segment_lengths : tuple of float
        Arc length of each segment (m), each >= 0.
    length : float
        Total length (m), the sum of ``segment_lengths``.
    """

    word: str
    segment_lengths: tuple[float, float, float]
    length: float

    def __post_init__(self) -> None:
        if self.word not in WORDS:
            raise ValueError(f"word: {self.word!r} is not one of {WORDS}")
        segs = tuple(float(s) for s in self.segment_lengths)
        if len(segs) != 3 or not all(math.isfinite(s) and s >= 0.0 for s in segs):
            raise ValueError(f"segment_lengths: need three finite lengths >= 0 (m), got {segs}")
        object.__setattr__(self, "segment_lengths", segs)

    def turn_angles(self, k_max: float) -> tuple[float, float, float]:
        """Signed heading change of each segment (rad): L > 0, R < 0, S = 0.

        Parameters
        ----------
        k_max : float
            Maximum curvature (1/m) the path was planned with.
        """
        k = _check_k(k_max)
        return cast(
            tuple[float, float, float], tuple(_SIGN[c] * s * k for c, s in zip(self.word, self.segment_lengths))
        )

    def end_pose(self, start: Sequence[float], k_max: float) -> tuple[float, float, float]:
        """End pose ``(x, y, heading)`` (m, m, rad) when driven from ``start``."""
        return dubins_endpose(start, self, k_max)


@dataclass(frozen=True, eq=False)
class RouteResult:
    """Shortest Dubins route through via points with free headings.

    Attributes
    ----------
    length : float
        Total route length (m).
    headings : numpy.ndarray
        Heading at each via point (rad, in [-pi, pi)), shape ``(n_via,)``.
    legs : list of DubinsPath
        The ``n_via + 1`` legs, start -> via 1 -> ... -> goal.
    """

    length: float
    headings: np.ndarray
    legs: list[DubinsPath]


# ----------------------------------------------------------------- helpers --
def _check_k(k_max: float) -> float:
    k = float(k_max)
    if not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"k_max: must be finite and > 0 (1/m), got {k_max!r}")
    return k


def _pose(p: Sequence[float], name: str) -> tuple[float, float, float]:
    vals = tuple(float(v) for v in p)
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"{name}: need a finite (x, y, heading) pose, got {p!r}")
    return vals


def _mod2pi(x: float) -> float:
    """``x`` modulo 2*pi in [0, 2*pi), snapping values next to 2*pi to 0."""
    r = x % TWO_PI
    return 0.0 if TWO_PI - r < ANGLE_SNAP_TOL else r


def _wrap(x: float) -> float:
    """Angle wrapped to [-pi, pi) (rad)."""
    return (x + math.pi) % TWO_PI - math.pi


def _normalise(start: Sequence[float], goal: Sequence[float], k: float) -> tuple[float, float, float]:
    """``(alpha, beta, d)`` of a query in the normalised frame (radius 1)."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    dist = math.hypot(dx, dy)
    phi = start[2] if dist == 0.0 else math.atan2(dy, dx)
    return _mod2pi(start[2] - phi), _mod2pi(goal[2] - phi), dist * k


def _allowed(words: Iterable[str] | None) -> tuple[str, ...]:
    if words is None:
        return WORDS
    ws = (words,) if isinstance(words, str) else tuple(words)
    bad = [w for w in ws if w not in WORDS]
    if bad or not ws:
        raise ValueError(f"words: need a non-empty subset of {WORDS}, got {words!r}")
    return ws


# ------------------------------------------------ scalar closed-form words --
# Each solver takes (alpha, beta, d) in the normalised frame and returns the
# normalised (t, p, q), or None when the word does not exist.  ``side`` is +1
# for a word starting with L, -1 for one starting with R.  The closed forms are
# those of Shkel & Lumelsky / OMPL, written with the vector between the two
# turning-circle centres (so that p^2 is a sum of squares, free of the
# cancellation of ``2 + d^2 - 2 cos(alpha - beta) + ...`` when it is small).
def _centres(a: float, b: float, d: float, side: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Sided sines/cosines and the same-side and opposite-side centre offsets."""
    sa, ca, sb, cb = side * math.sin(a), math.cos(a), side * math.sin(b), math.cos(b)
    same = (d + sa - sb, side * (cb - ca))
    opposite = (d + sa + sb, -side * (ca + cb))
    return same, opposite


def _csc_same(a: float, b: float, d: float, side: float) -> tuple[float, float, float]:
    """LSL (side = +1) or RSR (side = -1); always exists."""
    (vx, vy), _ = _centres(a, b, d, side)
    p = math.hypot(vx, vy)
    theta = b if p * p < COINCIDENT_TOL else math.atan2(vy, vx)  # coincident: one arc
    return (_mod2pi(side * (theta - a)), p, _mod2pi(side * (b - theta)))


def _csc_opposite(a: float, b: float, d: float, side: float) -> tuple[float, float, float] | None:
    """LSR (side = +1) or RSL (side = -1): inner tangent of the two circles."""
    _, (vx, vy) = _centres(a, b, d, side)
    p2 = vx * vx + vy * vy - 4.0
    if p2 < -TANGENT_TOL:
        return None
    p = math.sqrt(max(p2, 0.0))
    theta = math.atan2(vy, vx) - math.atan2(-2.0 * side, p)
    return (_mod2pi(side * (theta - a)), p, _mod2pi(side * (theta - b)))


def _ccc(a: float, b: float, d: float, side: float) -> tuple[float, float, float] | None:
    """LRL (side = +1) or RLR (side = -1); the middle arc is longer than pi."""
    (vx, vy), _ = _centres(a, b, d, side)
    c = 1.0 - (vx * vx + vy * vy) / 8.0  # cos of the middle arc
    if abs(c) > 1.0 + CCC_TOL:
        return None
    p = TWO_PI - math.acos(min(1.0, max(-1.0, c)))
    t = _mod2pi(side * (math.atan2(vy, vx) - a) + 0.5 * p)
    return (t, p, _mod2pi(side * (b - a) - t + p))


_SOLVERS: dict[str, Callable] = {
    "LSL": lambda a, b, d: _csc_same(a, b, d, 1.0),
    "RSR": lambda a, b, d: _csc_same(a, b, d, -1.0),
    "LSR": lambda a, b, d: _csc_opposite(a, b, d, 1.0),
    "RSL": lambda a, b, d: _csc_opposite(a, b, d, -1.0),
    "RLR": lambda a, b, d: _ccc(a, b, d, -1.0),
    "LRL": lambda a, b, d: _ccc(a, b, d, 1.0),
}


def _integrate(pose: Sequence[float], word: str, segs: Iterable[float], k: float) -> tuple[float, float, float]:
    """Drive ``segs`` (m) of ``word`` from ``pose`` with curvature ``k`` (1/m)."""
    x, y, th = pose
    for c, s in zip(word, segs):
        if c == "S":
            x, y = x + s * math.cos(th), y + s * math.sin(th)
            continue
        dth = _SIGN[c] * k * s
        chord = 2.0 * math.sin(0.5 * k * s) / k  # exact chord of the arc
        x += chord * math.cos(th + 0.5 * dth)
        y += chord * math.sin(th + 0.5 * dth)
        th += dth
    return x, y, th


def _closure_error(word: str, tpq: Iterable[float], a: float, b: float, d: float) -> float:
    """Normalised-frame closure error: from (0, 0, alpha) to (d, 0, beta)."""
    x, y, th = _integrate((0.0, 0.0, a), word, tpq, 1.0)
    return max(math.hypot(x - d, y), abs(_wrap(th - b)))


# ------------------------------------------------------------- scalar API --
def dubins_words(
    start: Sequence[float], goal: Sequence[float], k_max: float, check_closure: bool = False
) -> dict[str, DubinsPath | None]:
    """All six Dubins words between two poses.

    Parameters
    ----------
    start, goal : sequence of float
        Poses ``(x, y, heading)`` (m, m, rad).
    k_max : float
        Maximum curvature (1/m); the turning radius is ``1 / k_max``.
    check_closure : bool, optional
        Verify that every existing word ends on the goal in the normalised
        frame to ``CLOSURE_TOL * max(1, d)``; raise ``RuntimeError`` if not.

    Returns
    -------
    dict
        ``word -> DubinsPath`` for each word in :data:`WORDS`, ``None`` when
        the word does not exist for this query.
    """
    k = _check_k(k_max)
    s, g = _pose(start, "start"), _pose(goal, "goal")
    a, b, d = _normalise(s, g, k)
    out: dict[str, DubinsPath | None] = {}
    for w in WORDS:
        tpq = _SOLVERS[w](a, b, d)
        if tpq is None:
            out[w] = None
            continue
        if check_closure:
            err = _closure_error(w, tpq, a, b, d)
            if not err <= CLOSURE_TOL * max(1.0, d):
                raise RuntimeError(f"{w} misses the goal by {err:.3e} (normalised units)")
        segs = tuple(v / k for v in tpq)
        out[w] = DubinsPath(w, segs, segs[0] + segs[1] + segs[2])
    return out


def dubins_shortest(
    start: Sequence[float],
    goal: Sequence[float],
    k_max: float,
    words: Iterable[str] | None = None,
) -> DubinsPath:
    """Shortest Dubins path between two poses.

    Parameters
    ----------
    start, goal : sequence of float
        Poses ``(x, y, heading)`` (m, m, rad).
    k_max : float
        Maximum curvature (1/m).
    words : iterable of str, optional
        Restrict the candidates to these words (default: all of :data:`WORDS`).

    Returns
    -------
    DubinsPath
        The shortest candidate.  Words whose lengths agree to ``TIE_REL_TOL``
        (relative) tie, and a tie goes to the earlier word in :data:`WORDS`
        (so a straight line is ``LSL``, coincident poses give ``LSL`` with
        zero segments).

    Raises
    ------
    ValueError
        If ``words`` is invalid or none of its words exists for the query.
    """
    allowed = _allowed(words)
    k = _check_k(k_max)
    a, b, d = _normalise(_pose(start, "start"), _pose(goal, "goal"), k)
    cands = []  # (word, normalised segments, length): one DubinsPath is built
    for w in WORDS:
        if w in allowed:
            tpq = _SOLVERS[w](a, b, d)
            if tpq is not None:
                segs = tuple(v / k for v in tpq)
                cands.append((w, segs, segs[0] + segs[1] + segs[2]))
    if not cands:
        raise ValueError(f"words: none of {allowed} exists between {start} and {goal}")
    shortest = min(c[2] for c in cands)
    return DubinsPath(*next(c for c in cands if c[2] <= shortest * (1.0 + TIE_REL_TOL)))


def dubins_endpose(start: Sequence[float], path: DubinsPath, k_max: float) -> tuple[float, float, float]:
    """End pose of ``path`` driven from ``start``, integrated in closed form.

    Parameters
    ----------
    start : sequence of float
        Start pose ``(x, y, heading)`` (m, m, rad).
    path : DubinsPath
        The path; its segment lengths are in metres.
    k_max : float
        Curvature (1/m) of the arcs.

    Returns
    -------
    tuple of float
        ``(x, y, heading)`` (m, m, rad), heading wrapped to [-pi, pi).
    """
    x, y, th = _integrate(_pose(start, "start"), path.word, path.segment_lengths, _check_k(k_max))
    return x, y, _wrap(th)


# -------------------------------------------------------------- batch API --
def _mod2pi_v(x: np.ndarray) -> np.ndarray:
    r = np.mod(x, TWO_PI)
    return np.where(TWO_PI - r < ANGLE_SNAP_TOL, 0.0, r)


def _wrap_inner_v(x: np.ndarray) -> np.ndarray:
    """:func:`_mod2pi_v` of an angle in (-4 pi, 4 pi), to the bit (core.geometry.angles.wrap_2pi)."""
    r = wrap_2pi(x)
    return np.where(TWO_PI - r < ANGLE_SNAP_TOL, 0.0, r)


def _words_normalised_v(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> dict[str, np.ndarray]:
    """Vectorised twin of the scalar solvers; (N, 3) normalised, NaN = none.

    ``a`` and ``b`` in [0, 2 pi): every angle wrapped here is then in (-4 pi, 4 pi) (an arctan2
    in [-pi, pi], pm in [pi, 2 pi], differences of those with a and b), where the fast wrap
    gives np.mod's bits."""
    out = {}
    sin_a, ca, sin_b, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)  # shared by both sides
    for side, same, opp, ccc in ((1.0, "LSL", "LSR", "LRL"), (-1.0, "RSR", "RSL", "RLR")):
        sa, sb = side * sin_a, side * sin_b
        vx, vy = d + sa - sb, side * (cb - ca)
        p = np.hypot(vx, vy)
        direction = np.arctan2(vy, vx)
        th = np.where(p * p < COINCIDENT_TOL, b, direction)
        out[same] = np.stack([_wrap_inner_v(side * (th - a)), p, _wrap_inner_v(side * (b - th))], 1)
        c = 1.0 - (vx * vx + vy * vy) / 8.0
        pm = TWO_PI - np.arccos(np.clip(c, -1.0, 1.0))
        t = _wrap_inner_v(side * (direction - a) + 0.5 * pm)
        segs = np.stack([t, pm, _wrap_inner_v(side * (b - a) - t + pm)], 1)
        out[ccc] = np.where((np.abs(c) <= 1.0 + CCC_TOL)[:, None], segs, np.nan)
        ox, oy = d + sa + sb, -side * (ca + cb)
        p2 = ox * ox + oy * oy - 4.0
        p = np.sqrt(np.maximum(p2, 0.0))
        th = np.arctan2(oy, ox) - np.arctan2(-2.0 * side, p)
        segs = np.stack([_wrap_inner_v(side * (th - a)), p, _wrap_inner_v(side * (th - b))], 1)
        out[opp] = np.where((p2 >= -TANGENT_TOL)[:, None], segs, np.nan)
    return {w: out[w] for w in WORDS}


def csc_first_arcs_batch(x: np.ndarray, y: np.ndarray, th: np.ndarray) -> np.ndarray:
    """First arcs (rad) of LSL, RSR, LSR, RSL from the origin at heading 0 to (x, y, th), k_max = 1.

    The first column of :func:`dubins_words_batch` of those words, by the same operations
    (the same bits), without the other words and segments: arrays (N,) in, (N, 4) out, NaN
    where the word does not exist.  core.planners.batch seeds its Newton runs with it.
    ``th`` must be in [0, 2 pi): every angle wrapped here is then in (-4 pi, 4 pi), where
    core.geometry.angles.wrap_2pi is np.mod's value.
    """
    dist = np.hypot(x, y)
    phi = np.where(dist == 0.0, 0.0, np.arctan2(y, x))
    a, b, d = _wrap_inner_v(0.0 - phi), _wrap_inner_v(th - phi), dist * 1.0
    out = np.empty((np.size(x), 4))
    sin_a, ca, sin_b, cb = np.sin(a), np.cos(a), np.sin(b), np.cos(b)  # shared by both sides
    for side, same, opp in ((1.0, 0, 2), (-1.0, 1, 3)):
        sa, sb = side * sin_a, side * sin_b
        vx, vy = d + sa - sb, side * (cb - ca)
        p = np.hypot(vx, vy)
        t = np.where(p * p < COINCIDENT_TOL, b, np.arctan2(vy, vx))
        out[:, same] = _wrap_inner_v(side * (t - a))
        ox, oy = d + sa + sb, -side * (ca + cb)
        p2 = ox * ox + oy * oy - 4.0
        t = np.arctan2(oy, ox) - np.arctan2(-2.0 * side, np.sqrt(np.maximum(p2, 0.0)))
        out[:, opp] = np.where(p2 >= -TANGENT_TOL, _wrap_inner_v(side * (t - a)), np.nan)
    return out


def dubins_words_batch(
    x0: npt.ArrayLike,
    y0: npt.ArrayLike,
    th0: npt.ArrayLike,
    x1: npt.ArrayLike,
    y1: npt.ArrayLike,
    th1: npt.ArrayLike,
    k_max: npt.ArrayLike,
) -> dict[str, np.ndarray]:
    """Segment lengths of all six words for N queries at once.

    Parameters
    ----------
    x0, y0, th0, x1, y1, th1 : array_like
        Start and goal poses (m, m, rad); broadcast together and flattened to
        N queries.
    k_max : float or array_like
        Maximum curvature (1/m), broadcast with the poses.

    Returns
    -------
    dict
        ``word -> ndarray (N, 3)`` of segment lengths (m), NaN rows where the
        word does not exist.  Agrees with :func:`dubins_words` to round-off.
    """
    arrs = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x0, y0, th0, x1, y1, th1, k_max)))
    x0, y0, th0, x1, y1, th1, k = (v.reshape(-1) for v in arrs)
    if not np.all(np.isfinite(np.stack([x0, y0, th0, x1, y1, th1]))):
        raise ValueError("poses: all coordinates must be finite")
    if not np.all(np.isfinite(k) & (k > 0.0)):
        raise ValueError("k_max: must be finite and > 0 (1/m)")
    dx, dy = x1 - x0, y1 - y0
    dist = np.hypot(dx, dy)
    phi = np.where(dist == 0.0, th0, np.arctan2(dy, dx))
    norm = _words_normalised_v(_mod2pi_v(th0 - phi), _mod2pi_v(th1 - phi), dist * k)
    return {w: v / k[:, None] for w, v in norm.items()}


def dubins_shortest_batch(
    x0: npt.ArrayLike,
    y0: npt.ArrayLike,
    th0: npt.ArrayLike,
    x1: npt.ArrayLike,
    y1: npt.ArrayLike,
    th1: npt.ArrayLike,
    k_max: npt.ArrayLike,
    words: Iterable[str] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Shortest Dubins path for N queries at once.

    Parameters
    ----------
    x0, y0, th0, x1, y1, th1, k_max : array_like
        As in :func:`dubins_words_batch`.
    words : iterable of str, optional
        Restrict the candidates (default: all of :data:`WORDS`).

    Returns
    -------
    word_index : ndarray of int, shape (N,)
        Index into :data:`WORDS` of the shortest word (ties, as in
        :func:`dubins_shortest`: the earliest word).
    length : ndarray of float, shape (N,)
        Its length (m).
    """
    allowed = _allowed(words)
    segs = dubins_words_batch(x0, y0, th0, x1, y1, th1, k_max)
    lengths = np.stack([segs[w][:, 0] + segs[w][:, 1] + segs[w][:, 2] for w in WORDS], 1)
    mask = np.array([w in allowed for w in WORDS])
    lengths = np.where(mask[None, :] & np.isfinite(lengths), lengths, np.inf)
    shortest = lengths.min(axis=1)
    if not np.all(np.isfinite(shortest)):
        raise ValueError(f"words: none of {allowed} exists for some queries")
    idx = np.argmax(lengths <= (shortest * (1.0 + TIE_REL_TOL))[:, None], axis=1)
    return idx, lengths[np.arange(len(idx)), idx]


# -------------------------------------------------------------- routes ----
def _vias(via_points: npt.ArrayLike) -> np.ndarray:
    v = np.asarray(via_points, dtype=float)
    if v.size == 0:
        return np.zeros((0, 2))
    if v.ndim != 2 or v.shape[1] != 2 or not np.all(np.isfinite(v)):
        raise ValueError(f"via_points: need a sequence of finite (x, y) points (m), got shape {v.shape}")
    return v


def _legs(
    start: Sequence[float], vias: np.ndarray, goal: Sequence[float], headings: Iterable[float], k: float
) -> list[DubinsPath]:
    poses = [start] + [(x, y, h) for (x, y), h in zip(vias, headings)] + [goal]
    return [dubins_shortest(p, q, k) for p, q in zip(poses[:-1], poses[1:])]


def dubins_route_length(
    start: Sequence[float], via_points: npt.ArrayLike, goal: Sequence[float], headings: npt.ArrayLike, k_max: float
) -> float:
    """Length (m) of the Dubins route through ``via_points`` at given headings.

    Parameters
    ----------
    start, goal : sequence of float
        Poses ``(x, y, heading)`` (m, m, rad).
    via_points : sequence of (x, y)
        Via points (m), visited in order.
    headings : sequence of float
        Heading (rad) at each via point.
    k_max : float
        Maximum curvature (1/m).
    """
    vias, hs = _vias(via_points), np.asarray(headings, dtype=float).reshape(-1)
    if len(hs) != len(vias):
        raise ValueError(f"headings: need {len(vias)} headings, got {len(hs)}")
    legs = _legs(_pose(start, "start"), vias, _pose(goal, "goal"), hs, _check_k(k_max))
    return float(sum(leg.length for leg in legs))


def _viterbi(start: Sequence[float], vias: np.ndarray, goal: Sequence[float], grid: np.ndarray, k: float) -> np.ndarray:
    """Grid-optimal via headings: one (n x n) batch of leg lengths per leg."""
    pts = [start[:2]] + [tuple(v) for v in vias] + [goal[:2]]
    sets = [np.array([start[2]])] + [grid] * len(vias) + [np.array([goal[2]])]
    cost, back = np.zeros(1), []
    for i in range(len(pts) - 1):
        a, b = np.meshgrid(sets[i], sets[i + 1], indexing="ij")
        (x0, y0), (x1, y1) = pts[i], pts[i + 1]
        _, leg = dubins_shortest_batch(x0, y0, a.ravel(), x1, y1, b.ravel(), k)
        total = cost[:, None] + leg.reshape(a.shape)
        back.append(np.argmin(total, axis=0))
        cost = total[back[-1], np.arange(total.shape[1])]
    idx, chosen = 0, []
    for arg in reversed(back[1:]):
        idx = int(arg[idx])
        chosen.append(idx)
    return grid[np.array(chosen[::-1], dtype=int)]


def _refine_heading(f: Callable, f_batch: Callable, h: float, half: float) -> tuple[float, float]:
    """Local minimiser of ``f`` near ``h`` that copes with jumps of ``f``.

    A batch scan of ``[h - half, h + half]`` picks the best sample, a bounded
    Brent search runs within one scan step of it, and a compass search
    (halving steps down to ``REFINE_XATOL``) polishes the better of the two.
    Returns ``(heading, f(heading))``; ``f`` only ever decreases along the way.
    """
    scan = h + np.linspace(-half, half, REFINE_SCAN + 1)
    x = float(scan[int(np.argmin(f_batch(scan)))])
    fx, step = f(x), 2.0 * half / REFINE_SCAN
    res = minimize_scalar(f, bounds=(x - step, x + step), method="bounded", options={"xatol": REFINE_XATOL})
    if res.fun < fx:
        x, fx = float(res.x), float(res.fun)
    s, evals = 0.5 * step, 0
    while s > REFINE_XATOL and evals < REFINE_MAX_EVALS:
        for c in (x - s, x + s):
            fc, evals = f(c), evals + 1
            if fc < fx:
                x, fx = c, fc
                break
        else:
            s *= 0.5
    return x, fx


def _refine(
    start: Sequence[float], vias: np.ndarray, goal: Sequence[float], headings: np.ndarray, k: float, half: float
) -> np.ndarray:
    """Cyclic coordinate descent on the via headings; keeps only improvements."""
    h = headings.copy()
    for _ in range(REFINE_SWEEPS):
        gain = 0.0
        for i, (vx, vy) in enumerate(vias):
            prev = start if i == 0 else (*vias[i - 1], h[i - 1])
            nxt = goal if i == len(vias) - 1 else (*vias[i + 1], h[i + 1])

            # local and local_batch run in this iteration only (_refine_heading calls them): the
            # loop's values are bound as defaults all the same
            def local(
                th: float, prev: Sequence[float] = prev, nxt: Sequence[float] = nxt, vx: float = vx, vy: float = vy
            ) -> float:
                me = (vx, vy, th)
                return dubins_shortest(prev, me, k).length + dubins_shortest(me, nxt, k).length

            def local_batch(
                ths: np.ndarray,
                prev: Sequence[float] = prev,
                nxt: Sequence[float] = nxt,
                vx: float = vx,
                vy: float = vy,
            ) -> np.ndarray:
                _, a = dubins_shortest_batch(prev[0], prev[1], prev[2], vx, vy, ths, k)
                _, b = dubins_shortest_batch(vx, vy, ths, nxt[0], nxt[1], nxt[2], k)
                return a + b

            f0 = local(h[i])
            cand = _wrap(_refine_heading(local, local_batch, float(h[i]), half)[0])
            f1 = local(cand)
            if f1 < f0:
                h[i], gain = cand, gain + (f0 - f1)
        if gain <= REFINE_GAIN_TOL * (1.0 + f0):
            break
    return h


def dubins_route(
    start: Sequence[float],
    via_points: npt.ArrayLike,
    goal: Sequence[float],
    k_max: float,
    n_headings: int = 48,
    refine: bool = True,
) -> RouteResult:
    """Shortest Dubins route through via points with free via headings.

    The via headings are first chosen on a grid of ``n_headings`` headings
    by dynamic programming (Viterbi over the legs; each leg's
    ``n_headings x n_headings`` Dubins lengths come from one batch call), so
    the cost grows linearly with the number of via points.  Then, unless
    ``refine`` is False, cyclic coordinate descent improves them
    continuously: each heading in turn is searched within one grid step
    (batch scan, bounded Brent search, compass polish -- the length jumps
    where the optimal word changes, so Brent alone can stop at a jump), for
    a few sweeps; a change is kept only if it shortens the route.

    Parameters
    ----------
    start, goal : sequence of float
        Poses ``(x, y, heading)`` (m, m, rad).
    via_points : sequence of (x, y)
        Via points (m), visited in order; may be empty.
    k_max : float
        Maximum curvature (1/m).
    n_headings : int, optional
        Number of grid headings per via point (>= 1).
    refine : bool, optional
        Run the continuous refinement (default True).

    Returns
    -------
    RouteResult
        Length (m), via headings (rad, in [-pi, pi)) and the legs.
    """
    k = _check_k(k_max)
    s, g = _pose(start, "start"), _pose(goal, "goal")
    vias = _vias(via_points)
    if len(vias) == 0:
        path = dubins_shortest(s, g, k)
        return RouteResult(path.length, np.zeros(0), [path])
    if int(n_headings) != n_headings or n_headings < 1:
        raise ValueError(f"n_headings: need an integer >= 1, got {n_headings!r}")
    grid = np.linspace(-math.pi, math.pi, int(n_headings), endpoint=False)
    headings = _viterbi(s, vias, g, grid, k)
    if refine:
        headings = _refine(s, vias, g, headings, k, TWO_PI / n_headings)
    legs = _legs(s, vias, g, headings, k)
    return RouteResult(float(sum(leg.length for leg in legs)), headings, legs)
