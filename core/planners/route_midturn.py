"""Routes that cross every via point in the middle of a turn (paper section 5, Property 1).

The paper's construction of the n-point problem (Figures 15-17): the optimal
Dubins route crosses a via point in the middle of an arc, with as much turning
before the via point as after it (``q1 = t2``, Property 1); the smooth route
crosses it the same way, in the middle of a symmetric turn held at the largest
curvature it reaches.  This splits the route into sub-problems joined at the via
points -- each a (half turn, straight, half turn) -- that share one unknown per
straight.  Everything is solved in the normalised frame (start at the origin,
``k_max = 1``, axes unrotated) and scaled back by ``1 / k_max``.

Unknowns and equations
----------------------
With n via points ``V_1..V_n`` (``Q_0`` the start, ``Q_{n+1}`` the goal) the route
is: turn 0 at the start pose, straight 0, turn 1 centred on ``V_1``, straight 1,
..., turn n centred on ``V_n``, straight n, turn n+1 ending at the goal pose.  The
unknowns are the directions ``phi_0..phi_n`` of the n+1 straights; the signed
turn amounts follow from them::

    d_0 = phi_0 - th_start,  d_i = phi_i - phi_{i-1},  d_{n+1} = th_goal - phi_n

(each plus a fixed multiple of 2 pi chosen from the seed; the variables stay
continuous -- they are never wrapped).  A left turn of heading change ``d >= 0``
is symmetric about its middle; its first half (rise, plus half the arc for a
large turn) ends at ``h(d)`` in the turn's start frame:

- small turn (``d < L1``): the rise to the peak, ``h = L exp(i d/2) (C(d) + i S(d))``
  (``TurnGeometry.rise``);
- large turn: ``h = z_rise + exp(i L1/2) (sin a + i (1 - cos a))``, ``a = (d - L1)/2``.

A right turn is the mirror image: ``b(d) = h(d)`` for ``d >= 0``, ``conj(h(-d))`` for
``d < 0``, which is continuous through ``d = 0`` (a turn of zero amount has no
pieces).  By symmetry the second half, in the frame of the turn's end, is
``conj(b(d))``, and the whole turn is ``c(d) = b(d) + exp(i d) conj(b(d))`` (which is
``chord(|d|) exp(i d/2)``).  Writing ``Y_j = b(d_j)`` for the via turns and
``Y_j = c(d_j)`` for the start and goal turns, straight j -- leaving the end of turn
j along ``phi_j`` and reaching the start of turn j+1 -- is

    G_j = exp(-i phi_j) (Q_{j+1} - Q_j) - conj(Y_j) - Y_{j+1} = l_j + i F_j,

with ``F_j = 0`` (the straight is along ``phi_j``) and ``l_j >= 0`` its length.  ``F_j``
depends on ``phi_{j-1}, phi_j, phi_{j+1}`` only, so the Jacobian is tridiagonal and a
Newton step costs O(n) (:func:`scipy.linalg.solve_banded`).

Solving
-------
The seed is the n-point Dubins route (:func:`core.dubins.dubins_route`): ``phi_j`` is
the direction of the straight of Dubins leg j (for a CCC leg, the heading in the
middle of its middle arc), and ``d_j`` the signed sum of the Dubins arcs between
straights j-1 and j (the arcs around via point j).  Damped Newton (steps capped
at ``MAX_STEP`` rad, backtracking on ``|F|``) runs to ``|F| <= ROOT_TOL`` (times
``max(1, max |Q_{j+1} - Q_j|)``); the solution is accepted only if every
``l_j >= -LINE_TOL`` and every ``|d_j| < 2 pi``, and the path assembled from it ends
at the goal pose and passes the via points (checked on the path's own closed-form
segment poses).

Via points on a straight (collinear routes)
-------------------------------------------
A via point that lies on a straight is a turn of amount 0.  Rather than merging
the two straights into one unknown (which over-determines the system for any
route that is not exactly collinear), the turn amounts are continuous signed
variables: ``b(d)`` is continuous through 0, and ``F`` is C^1 there (its lateral
part grows like ``|d|^(4/3)``), so Newton simply converges to ``d = 0`` on an exactly
collinear route (the turn then has no pieces and the via point is crossed on a
line, between two line segments), and to a small turn of the appropriate side
on a nearly collinear one.  Consequently a turn may come out with the other
sign than its seed (a seed on an inflection of the Dubins route, or a nearly
straight via point): the path is valid either way, and ``MidTurnSolution.flips``
counts them.  The zero-curvature method of :mod:`core.planners.route` remains the
fallback, and :func:`core.planners.route.plan_route` returns the shorter of the two.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import solve_banded

from ..dubins import RouteResult
from ..geometry.path import Path
from ..geometry.pose_table import PoseTable
from ..geometry.turn import turn_pieces

__all__ = [
    "MidTurnSolution",
    "MidTurnRoute",
    "solve_mid_turn",
    "build_mid_turn",
    "plan_mid_turn",
    "ROOT_TOL",
    "LINE_TOL",
    "MAX_ITERS",
    "MAX_STEP",
    "CHECK_TOL",
    "SNAP_TOL",
]

TWO_PI = 2.0 * math.pi
#: Residual |F| (normalised, times max(1, longest hop)) at which Newton stops.
ROOT_TOL = 1e-12
#: A straight longer than -LINE_TOL (normalised, same scale) counts as >= 0.
LINE_TOL = 1e-12
#: Most Newton iterations.
MAX_ITERS = 60
#: Largest change of one direction in one Newton step (rad).
MAX_STEP = 0.5
#: Backtracking halvings per Newton step.
MAX_HALVINGS = 30
#: The assembled path must end at the goal and pass the via points within this
#: (normalised, times max(1, longest hop)) on its own segment poses.
CHECK_TOL = 1e-10
#: A turn of at most this amount (rad) is drawn as a line of its chord: it
#: changes every later position by less than SNAP_TOL times the distance.
SNAP_TOL = 1e-13


@dataclass(frozen=True)
class MidTurnSolution:
    """Converged unknowns (normalised frame, radians; lines in turning radii).

    phi: the n+1 straight directions; delta: the n+2 signed turn amounts (start
    turn, the n via turns, goal turn); lines: the n+1 straight lengths;
    iterations: Newton iterations; residual: final max |F|; flips: turns whose
    sign differs from the seed's.
    """

    phi: np.ndarray
    delta: np.ndarray
    lines: np.ndarray
    iterations: int
    residual: float
    flips: int


@dataclass(frozen=True)
class MidTurnRoute:
    """A mid-turn route through the distinct via points (m, rad).

    waypoint_s[i]: arc length at the middle of via turn i; via_headings[i]: the
    heading there, ``phi_{i-1} + delta_i / 2``; turns: TurnInfo of the n+2 turns
    (those of zero amount left out); word: turn letters and S for each line.
    """

    path: Path
    length: float
    word: str
    turns: tuple
    waypoint_s: tuple
    via_headings: tuple
    solution: MidTurnSolution


# -- half-turn geometry ------------------------------------------------------------------
def _half(table: PoseTable, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First-half displacement b(d) of signed turns and db/dd (normalised, vectorised).

    ``db/dd`` is infinite at ``d = 0`` in its real part only (the transition length
    grows like |d|^(1/3) or |d|^(1/2)); its imaginary part tends to 0 there and is
    returned as 0 at exactly ``d = 0``.
    """
    d = np.asarray(d, dtype=float)
    sgn = np.where(d < 0.0, -1.0, 1.0)
    a = np.abs(d)
    L1 = table.L1
    small = a < L1
    # small turns: rise to the peak A over L(A), L = a / A
    asm = np.where(small, a, 0.0)
    L, dL = table.small_law(asm)  # the family's length law and its slope
    C, dC, S, dS = table.cs_with_derivs(asm)  # beyond the table (beta > 8 pi): direct quadrature
    e = np.exp(0.5j * asm)
    W = C + 1j * S
    h_s = L * e * W
    with np.errstate(invalid="ignore"):
        dh_s = e * (0.5j * L * W + dL * W + L * (dC + 1j * dS))
    # at a == 0 exactly: the limit of the imaginary part is 0 (the real part is infinite)
    dh_s = np.where(asm > 0.0, dh_s, 0.0)
    # large turns: rise, half the arc
    ha = 0.5 * np.where(small, 0.0, a - L1)
    h_l = table.z_rise + complex(math.cos(0.5 * L1), math.sin(0.5 * L1)) * (np.sin(ha) + 1j * (1.0 - np.cos(ha)))
    dh_l = 0.5 * np.exp(0.5j * a)
    h = np.where(small, h_s, h_l)
    dh = np.where(small, dh_s, dh_l)
    # right turns mirror: b(d) = conj(h(-d)), so b'(d) = -conj(h'(-d))
    b = np.where(sgn > 0, h, np.conj(h))
    db = np.where(sgn > 0, dh, -np.conj(dh))
    return b, db


def _full(b: np.ndarray, db: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whole-turn displacement c = b + e^{i d} conj(b) and dc/dd."""
    e = np.exp(1j * d)
    return b + e * np.conj(b), db + 1j * e * np.conj(b) + e * np.conj(db)


# -- the system ----------------------------------------------------------------------------
class _System:
    """F(phi) and its tridiagonal Jacobian for one route (normalised frame)."""

    def __init__(self, table: PoseTable, Q: np.ndarray, th_s: float, th_g: float, offsets: np.ndarray) -> None:
        self.table = table
        self.D = Q[1:] - Q[:-1]  # n+1 hops (complex)
        self.th_s, self.th_g = th_s, th_g
        self.off = offsets  # n+2 multiples of 2 pi
        self.scale = max(1.0, float(np.max(np.abs(self.D))))

    def deltas(self, phi: np.ndarray) -> np.ndarray:
        d = np.empty(phi.size + 1)
        d[0] = phi[0] - self.th_s
        d[1:-1] = phi[1:] - phi[:-1]
        d[-1] = self.th_g - phi[-1]
        return d + self.off

    def G(self, phi: np.ndarray, jac: bool = False) -> tuple[np.ndarray, ...]:
        """(G, turns d), and with ``jac`` the banded Jacobian of Im G too."""
        d = self.deltas(phi)
        Y, dY = _half(self.table, d)
        for j in (0, d.size - 1):  # the start and goal turns are whole turns
            c, dc = _full(Y[j : j + 1], dY[j : j + 1], d[j : j + 1])
            Y[j], dY[j] = c[0], dc[0]
        rot = np.exp(-1j * phi) * self.D
        G = rot - np.conj(Y[:-1]) - Y[1:]
        if not jac:
            return G, d
        m = phi.size
        ab = np.zeros((3, m))  # banded: upper, diagonal, lower
        dYi = dY.imag
        ab[1] = -rot.real + dYi[:-1] + dYi[1:]
        ab[0, 1:] = -dYi[1:-1]  # J[j, j+1] = -Im Y'_{j+1}
        ab[2, :-1] = -dYi[1:-1]  # J[j+1, j] = -Im Y'_{j+1}
        return G, d, ab


def _seed(ref: RouteResult, th_s: float, k: float) -> tuple[np.ndarray, np.ndarray]:
    """Straight directions and signed turn amounts from the Dubins route (unwrapped)."""
    pre, post = [], []
    for leg in ref.legs:
        a = leg.turn_angles(k)
        if leg.word[1] == "S":
            pre.append(a[0])
            post.append(a[2])
        else:  # CCC: a virtual straight mid middle arc
            pre.append(a[0] + 0.5 * a[1])
            post.append(0.5 * a[1] + a[2])
    n1 = len(ref.legs)
    d = np.empty(n1 + 1)
    d[0] = pre[0]
    for j in range(1, n1):
        d[j] = post[j - 1] + pre[j]
    d[n1] = post[-1]
    phi = th_s + np.cumsum(d[:-1])
    return phi, d


def solve_mid_turn(
    table: PoseTable,
    start: Sequence[float],
    vias: Sequence[Sequence[float]],
    goal: Sequence[float],
    ref: RouteResult,
    seed_phi: ArrayLike | None = None,
) -> MidTurnSolution | None:
    """Solve the mid-turn route through distinct via points; None when it fails.

    ``ref`` is the Dubins route through the same points (the seed); ``seed_phi``
    (normalised directions) overrides its straight directions.
    """
    k = table.tuning.k_max
    sx, sy = start[0], start[1]
    Q = np.array(
        [0j]
        + [complex((x - sx) * k, (y - sy) * k) for x, y in vias]
        + [complex((goal[0] - sx) * k, (goal[1] - sy) * k)]
    )
    th_s, th_g = float(start[2]), float(goal[2])
    phi, d_seed = _seed(ref, th_s, k)
    if seed_phi is not None:
        phi = np.asarray(seed_phi, dtype=float).copy()
    # fixed multiples of 2 pi so that the seed's turns are what the variables say
    raw = np.empty(d_seed.size)
    raw[0] = phi[0] - th_s
    raw[1:-1] = phi[1:] - phi[:-1]
    raw[-1] = th_g - phi[-1]
    off = TWO_PI * np.round((d_seed - raw) / TWO_PI)
    sysm = _System(table, Q, th_s, th_g, off)
    tol = ROOT_TOL * sysm.scale
    with np.errstate(all="ignore"):
        G, d, ab = sysm.G(phi, jac=True)
        F = G.imag
        norm = float(np.linalg.norm(F))
        it, polished = 0, False
        while True:
            res = float(np.max(np.abs(F)))
            if not math.isfinite(res):
                return None
            if res <= tol:
                if not polished:  # one more full step, kept if it helps
                    polished = True
                    try:
                        step = solve_banded((1, 1), ab, -F, check_finite=False)
                    except (np.linalg.LinAlgError, ValueError):
                        break
                    trial = phi + step
                    Gt, dt, abt = sysm.G(trial, jac=True)
                    if np.all(np.isfinite(Gt)) and float(np.linalg.norm(Gt.imag)) < norm:
                        phi, G, d, ab, F = trial, Gt, dt, abt, Gt.imag
                        res = float(np.max(np.abs(F)))
                break
            if it >= MAX_ITERS:
                return None
            it += 1
            try:
                step = solve_banded((1, 1), ab, -F, check_finite=False)
            except (np.linalg.LinAlgError, ValueError):
                return None
            if not np.all(np.isfinite(step)):
                return None
            big = float(np.max(np.abs(step)))
            if big > MAX_STEP:
                step *= MAX_STEP / big
            t, accepted = 1.0, False
            for _ in range(MAX_HALVINGS):
                trial = phi + t * step
                Gt, dt = sysm.G(trial)
                nt = float(np.linalg.norm(Gt.imag))
                if nt < (1.0 - 1e-4 * t) * norm or (nt <= norm and float(np.max(np.abs(Gt.imag))) <= tol):
                    accepted = True
                    break
                t *= 0.5
            if not accepted:
                return None
            phi = trial
            G, d, ab = sysm.G(phi, jac=True)
            F = G.imag
            norm = float(np.linalg.norm(F))
    lines = G.real
    if np.any(lines < -LINE_TOL * sysm.scale) or np.any(np.abs(d) >= TWO_PI):
        return None
    flips = int(np.sum((d * d_seed < 0.0) & (np.abs(d_seed) > 0.0)))
    return MidTurnSolution(phi=phi, delta=d, lines=np.maximum(lines, 0.0), iterations=it, residual=res, flips=flips)


# -- the path ------------------------------------------------------------------------------
def build_mid_turn(
    table: PoseTable,
    start: Sequence[float],
    vias: Sequence[Sequence[float]],
    goal: Sequence[float],
    sol: MidTurnSolution,
) -> MidTurnRoute | None:
    """Assemble the path of a solution; None when it misses the goal or a via point.

    The arc of a large via turn is split in two equal arcs so that the via point
    is a segment boundary (the turn's middle); a small via turn's middle is the
    junction of its rise and fall.
    """
    k = table.tuning.k_max
    n = len(vias)
    pieces, turns, word = [], [], []
    s, count = 0.0, 0
    via_s, via_seg = [], []

    def add(piece: tuple) -> None:
        nonlocal s, count
        pieces.append(piece)
        if piece[1] > 0.0:
            s += float(piece[1])  # the same sum Path forms for its s0
            count += 1

    for j, dj in enumerate(sol.delta):
        if abs(dj) > SNAP_TOL:
            pc, info = turn_pieces(table, float(dj), k)
            turns.append(info)
            word.append(info.direction)
        elif dj != 0.0:  # a turn too small to matter: its chord as a line
            ln = table.chord_scalar(abs(float(dj)))[0] / k
            pc = (
                [("line", 0.5 * ln, 0.0, 0.0), ("line", 0.5 * ln, 0.0, 0.0)]
                if 1 <= j <= n
                else [("line", ln, 0.0, 0.0)]
            )
        else:
            pc = []
        if 1 <= j <= n:  # via turn: its middle is the via point
            if len(pc) == 3:  # rise, arc, fall: split the arc in two
                kind, ln, k0, k1 = pc[1]
                first, second = [pc[0], (kind, 0.5 * ln, k0, k1)], [(kind, 0.5 * ln, k0, k1), pc[2]]
            elif len(pc) == 2:  # rise and fall (or the two halves of a snapped turn)
                first, second = [pc[0]], [pc[1]]
            else:
                first, second = [], []
            for p in first:
                add(p)
            via_s.append(s)
            via_seg.append(count)
            for p in second:
                add(p)
        else:
            for p in pc:
                add(p)
        if j <= n:
            ln = float(sol.lines[j]) / k
            if ln > 0.0:
                add(("line", ln, 0.0, 0.0))
                word.append("S")
    path = Path(pieces, start=start, heading_table=table.heading)
    # the path's own (closed-form) poses must hit the goal and the via points
    scale = max(
        1.0,
        max(
            (
                abs(complex(b[0] - a[0], b[1] - a[1])) * k
                for a, b in zip([start[:2]] + list(vias), list(vias) + [goal[:2]])
            ),
            default=0.0,
        ),
    )
    tol = CHECK_TOL * scale / k
    ex, ey, eh = path.end
    if (
        math.hypot((ex - start[0]) - (goal[0] - start[0]), (ey - start[1]) - (goal[1] - start[1])) > tol
        or abs(math.remainder(eh - goal[2], TWO_PI)) > CHECK_TOL
    ):
        return None
    for (vx, vy), c in zip(vias, via_seg):
        x, y, _ = path.segment_start(c)
        z = complex(x, y)
        if abs(complex((z.real - start[0]) - (vx - start[0]), (z.imag - start[1]) - (vy - start[1]))) > tol:
            return None
    heads = tuple(float(sol.phi[i] + 0.5 * sol.delta[i + 1]) for i in range(n))
    text = "".join(word)
    while "SS" in text:
        text = text.replace("SS", "S")
    return MidTurnRoute(
        path=path,
        length=path.length,
        word=text,
        turns=tuple(turns),
        waypoint_s=tuple(via_s),
        via_headings=heads,
        solution=sol,
    )


def plan_mid_turn(
    table: PoseTable,
    start: Sequence[float],
    vias: Sequence[Sequence[float]],
    goal: Sequence[float],
    ref: RouteResult,
) -> MidTurnRoute | None:
    """Mid-turn route through distinct via points, seeded by the Dubins route ``ref``; None if it fails."""
    if not vias:
        return None
    sol = solve_mid_turn(table, start, vias, goal, ref)
    if sol is None:
        return None
    return build_mid_turn(table, start, vias, goal, sol)
