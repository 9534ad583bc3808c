"""Zero-junction CCC words (L R L; R L R is its mirror image), solved by turn pattern.

Turns d1, -d2, d3 >= 0 joined at zero curvature, d3 = (B - d1 + d2) mod 2 pi.  A left
turn of d ends at E(d) = ch(d) e^{i d/2}; a *large* turn (d >= L1: rise, arc, fall)
ends at E(d) = conj(b) + b e^{i d} with the constant

    b = e^{-i L1/2} (L1 C1 - i (1 + L1 S1))       (C1 + i S1: the rise's chord, table)

since the arc lies on a unit circle.  Every large turn therefore contributes only a
rotation and a constant, and the end position z = E(d1) + e^{i d1} conj(E(d2)) +
e^{i(d1 - d2)} E(d3) separates by which turns are large (L) and which small (s):

* LLL: z - conj(b) - b e^{iB} = 2b u + 2 conj(b) v with u = e^{i d1}, v = e^{i(d1-d2)}
  unit numbers: the intersection of two circles, at most two roots, closed form.
* one small turn x (sLL, LsL, LLs): |Y(x)| = R with Y(x) = c0 + c1 e^{i s x} +
  c2 ch(x) e^{i s x/2} and R fixed by the query: one scalar equation on [0, L1), by
  a grid of sign changes and safeguarded Newton; the rotation u or v follows.
* two small turns x, y (sLs, ssL, Lss): U(x) = V(y), two curves of that same form:
  the crossings of their polylines seed a 2-D Newton.
* three small turns (sss): core.words.ccc_small's 2-D Newton in the turns' lengths, seeded from
  the local minima of |z - p| over grids uniform in length of the box [0, 2 L1]^2 of two
  free turns, in the charts that leave a tiny turn free (with a budget and from
  OCCUPANCY_MIN_TARGETS targets on, only for the targets core.words.ccc_occupancy does not show
  out of every small turns' reach).

Small turns are sampled and iterated in their length l (core.geometry.pose_table's length
law, l = 2 L(A) and d = A L(A)), in which the chord is smooth; d is not (the chord
grows like d^(1/3) at 0).  Every root is checked on the exact end position
(:func:`core.words.ccc_newton.ccc_pos`), which also rejects a root outside its pattern (a
"large" turn below L1 does not end at conj(b) + b e^{i d}).

Why by pattern: on 2400 near queries at 4 tunings the pattern solvers find 6163 roots
where a single 2-D Newton from the local minima of the whole 40 x 40 grid finds 5784
(all but 2 of those among them), and the best CCC root of 133 queries is shorter (none
longer); over all words the chosen path of 4 % of near queries (L1 = 1.41) is shorter,
by 14 % in the median and up to 1.9 times.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import overload

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable
from ..geometry.turn_model import L_FLOOR, large_turn_constant, longest_turn
from ..geometry.turn_model import turn_of_length as _d_of_l
from ..geometry.turn_model import turn_slope as _dd_dl
from .ccc_newton import ROOT_TOL, ccc_pos
from .ccc_small import three_small
from .rtsafe import rtsafe

__all__ = ["ccc_roots", "grid_nodes"]

#: Roots of one pattern: (target, d1, d2[, d3]) arrays.
_Part = tuple[np.ndarray, ...]

TWO_PI = 2.0 * math.pi
#: Grid intervals in l over [0, 2 L1] (or up to the turn of 2 pi, where that is shorter) of the
#: one-small-turn equations, at least GRID_1D and at most GRID_STEP long (long transitions turn
#: far within a cell), but at most MAX_GRID of them: past 51 (normalised) of small turns
#: (transitions of about 100 turning radii) a cell is longer, but turns less (about 0.025 rad
#: at 1000 radii, against 0.1 at the default's), and the cost per target, which grows with the
#: square of the nodes where two small turns' curves are crossed, stays bounded.  The curves of
#: the two-small-turn patterns take every other node.
GRID_1D = 32
GRID_STEP = 0.1
MAX_GRID = 512
#: Regula-falsi steps that locate the extremum of a one-small-turn equation inside a cell
#: where its slope changes sign (two roots close together, no sign change at the nodes).
EXTREMUM_STEPS = 4
#: Crossings of the lines through two polyline segments within this fraction of a segment
#: past its ends also seed the two-small-turn Newton.
CROSS_SLACK = 0.5
#: Cells (of the two-small-turn curves' grid) next to l = 0 in which a turn counts as tiny for
#: the tangent seeds of :func:`_tiny_turn_seeds`.
TINY_CELLS = 6
#: Segments per chunk of a polyline: only the segments of chunks whose boxes meet are crossed.
CHUNK = 4
#: From this many polyline pairs on, chunks (fewer products); below, every segment pair (fewer calls).
CHUNKED_PAIRS = 24
#: Polyline pairs x chunk pairs crossed at a time (long transitions take long polylines: fewer
#: pairs at a time bound the temporaries; the crossings are the same).
CROSS_CHUNK_PAIRS = 131_072
#: Safeguarded-Newton steps of the 1-D equations, the step (in l) that ends them.
ITERS_1D = 60
XTOL = 1e-15
#: Newton steps of the 2-D solves, and the largest step (in l).
ITERS_2D = 12
MAX_STEP = 0.3
#: A 2-D Newton run stops once its residual is below this (times max(1, |U|)).
DONE_2D = 1e-14
#: The grids of small turns reach this many cells past l = 2 L1 (into the large turns), so a
#: root next to the boundary is inside a cell of both patterns (the duplicates merge).
MARGIN_CELLS = 2
#: With a budget, from this many targets on, the patterns core.words.ccc_occupancy shows to have no
#: root are not solved (its maps cost about 8 ms to build, once per pose table).
OCCUPANCY_MIN_TARGETS = 32


def _grid_turns(table: PoseTable) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The lengths ``ell`` of the small-turn grid, their turns d, and per node e^{i d/2}, the
    chord and its slope (query-independent: cached on the table)."""
    cached = table.shared.get("ccc_small_grid")
    if cached is None:
        top = _small_top(table)
        ell = _small_grid(table, min(MAX_GRID, max(GRID_1D, 2 * math.ceil(0.5 * top / GRID_STEP))))
        d = _d_of_l(table, ell)
        e = np.exp(0.5j * d)
        ch, dc = table.chord_cs(d, e.real, e.imag)
        # the chord's slope in d is infinite at d = 0, and dd/dl is taken at L_FLOOR (core.geometry.turn_model):
        # at the node l = 0 the slope is taken there too, so that their product is E's slope in l
        low = ell < L_FLOOR
        if low.any():
            dj = _d_of_l(table, np.full(int(low.sum()), L_FLOOR))
            dc = np.array(dc)
            dc[low] = table.chord_cs(dj, np.cos(0.5 * dj), np.sin(0.5 * dj))[1]
        cached = (ell, d, e, ch, dc)
        for arr in cached:
            arr.setflags(write=False)
        table.shared["ccc_small_grid"] = cached  # benign race: every thread builds the same
    return cached


def grid_nodes(table: PoseTable) -> int:
    """The number of nodes of the small-turn grid of ``table`` (:func:`_grid_turns`)."""
    return int(_grid_turns(table)[0].size)


def _node_factors(table: PoseTable) -> tuple[np.ndarray, ...]:
    """Per row of :func:`_coefficients` (its sign sg), the node factors of the curves on the grid
    of :func:`_grid_turns`: e^{i sg d}, ch(d) e^{i sg d/2}, i sg e^{i sg d} and
    (dc + i sg ch / 2) e^{i sg d/2}, arrays (9, 1, K+1) (cached): a curve on the grid is then
    c0 + c1 f0 + c2 f1, its slope c1 f2 + c2 f3."""
    cached = table.shared.get("ccc_node_factors")
    if cached is None:
        _, _, e, ch, dc = _grid_turns(table)
        sg = _ROW_SIGNS[:, None, None]
        ee = np.where(sg > 0, e, e.conjugate())
        e2 = ee * ee
        cached = tuple(
            np.ascontiguousarray(a) for a in np.broadcast_arrays(e2, ch * ee, 1j * sg * e2, (dc + 0.5j * sg * ch) * ee)
        )
        for arr in cached:
            arr.setflags(write=False)
        table.shared["ccc_node_factors"] = cached  # benign race: every thread builds the same
    return cached


@overload
def _curve_on(
    c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, sg: np.ndarray, e: np.ndarray, ch: np.ndarray, dc: None = None
) -> np.ndarray: ...
@overload
def _curve_on(
    c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, sg: np.ndarray, e: np.ndarray, ch: np.ndarray, dc: np.ndarray
) -> tuple[np.ndarray, np.ndarray]: ...
def _curve_on(
    c0: np.ndarray,
    c1: np.ndarray,
    c2: np.ndarray,
    sg: np.ndarray,
    e: np.ndarray,
    ch: np.ndarray,
    dc: np.ndarray | None = None,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """:func:`_curve` from its turn values (e = e^{i d/2}, chord, slope; dc None: values only)."""
    e = np.where(sg > 0, e, e.conjugate())
    e2 = e * e
    y = c0 + c1 * e2 + c2 * ch * e
    if dc is None:
        return y
    return y, 1j * sg * c1 * e2 + c2 * (dc + 0.5j * sg * ch) * e


def _small_top(table: PoseTable) -> float:
    """The longest small turn of the grid (normalised length): 2 L1, or the turn of 2 pi where
    transitions are longer than 2 pi (a longer turn has turned more than 2 pi: no root has one)."""
    return min(2.0 * table.L1, longest_turn(table))


def _small_grid(table: PoseTable, cells: int) -> np.ndarray:
    """Lengths over [0, top] (:func:`_small_top`: 2 L1, or the turn of 2 pi): ``cells`` uniform
    cells, the first one split at h/8, h/4 and h/2 (a turn of 1e-7 rad is 0.01 long, and curves
    bend most there), and MARGIN_CELLS cells past top."""
    h = _small_top(table) / cells
    return np.concatenate([[0.0, 0.125 * h, 0.25 * h, 0.5 * h], np.arange(1, cells + MARGIN_CELLS + 1) * h])


def _curve(
    table: PoseTable, c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, sg: np.ndarray, d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Y = c0 + c1 e^{i sg d} + c2 ch(d) e^{i sg d/2} and dY/dd (arrays broadcast, d >= 0)."""
    e = np.exp(0.5j * d)
    ch, dc = table.chord_cs(d, e.real, e.imag)
    return _curve_on(c0, c1, c2, sg, e, ch, dc)


# -- the patterns ------------------------------------------------------------------------
def _lll(b: complex, Q: np.ndarray, B: np.ndarray) -> list[_Part]:
    """Closed-form LLL roots: arrays (target, d1, d2) (unchecked)."""
    X = 2.0 * b
    R = abs(X)
    W = Q - np.conj(b) - b * np.exp(1j * B)
    aW = np.abs(W)
    ok = (aW <= 2.0 * R) & (aW > 0.0)
    t = np.nonzero(ok)[0]
    W, aW = W[t], aW[t]
    h = np.sqrt(np.maximum(R * R - 0.25 * aW * aW, 0.0))
    out: list[_Part] = []
    for sign in (1.0, -1.0):
        m = 0.5 * W + sign * 1j * (W / aW) * h
        d1 = np.mod(np.angle(m / X), TWO_PI)
        psi = np.angle((W - m) / np.conj(X))  # d1 - d2
        out.append((t, d1, np.mod(d1 - psi, TWO_PI)))
    return out


def _coefficients(
    b: complex, Q: np.ndarray, B: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(c0, c1, c2, sg) of the nine curves c0 + c1 e^{i sg d} + c2 ch(d) e^{i sg d/2}, rows:

    0-2  Y of the one-small-turn patterns sLL (d = d1), LsL (d2), LLs (d3): |Y| = R;
    3-5  U of the two-small-turn patterns sLs (d1), ssL (d1), Lss (d3);
    6-8  V of the same patterns, sLs (d3), ssL (d2), Lss (d2): U = V;

    each (9, T) complex, sg (9, 1); and R^2 of rows 0-2, (3, T).
    """
    eB = np.exp(1j * B)
    # every coefficient is a fixed combination of (1, Q, e^{iB}, e^{-iB} Q, e^{-iB})
    basis = np.concatenate((np.ones_like(Q), Q, eB, eB.conjugate() * Q, eB.conjugate())).reshape(5, -1)
    M0, M1, M2 = _coefficient_matrices(b)
    c0, c1, c2 = M0 @ basis, M1 @ basis, M2 @ basis  # (9, T) each
    sg = _ROW_SIGNS[:, None]
    W = Q - np.conj(b) - b * eB
    r2 = np.full(Q.size, 4.0 * abs(b) ** 2)
    R2 = np.concatenate((r2, W.real**2 + W.imag**2, r2)).reshape(3, -1)
    return c0, c1, c2, sg, R2


#: The signs sg of the nine curves of :func:`_coefficients`, by row.
_ROW_SIGNS = np.array([1.0, -1.0, -1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0])
_ROW_SIGNS.setflags(write=False)


@functools.lru_cache(maxsize=64)
def _coefficient_matrices(b: complex) -> tuple[np.ndarray, ...]:
    """(9, 5) matrices of c0, c1, c2 on the basis (1, Q, e^{iB}, e^{-iB} Q, e^{-iB}) (read-only)."""
    bc = b.conjugate()
    M0 = [[0, 1, -b, 0, 0], [b, 0, 0, 0, 0], [-bc, 1, 0, 0, 0], [0, 1, 0, 0, 0]] + [[0] * 5] * 5
    M1 = [
        [-b, 0, 0, 0, 0],
        [bc, 0, 0, 0, 0],
        [0, 0, -bc, 0, 0],
        [-b, 0, 0, 0, 0],
        [0, 1, -b, 0, 0],
        [0, 0, 0, 1, -bc],
        [0, 0, bc, 0, 0],
        [bc, 0, 0, 0, 0],
        [b, 0, 0, 0, 0],
    ]
    M2 = [
        [-1, 0, 0, 0, 0],
        [1, 0, 0, 0, 0],
        [0, 0, -1, 0, 0],
        [-1, 0, 0, 0, 0],
        [-1, 0, 0, 0, 0],
        [-1, 0, 0, 0, 0],
        [0, 0, 1, 0, 0],
        [1, 0, 0, 0, 0],
        [1, 0, 0, 0, 0],
    ]
    out = tuple(np.array(m, dtype=complex) for m in (M0, M1, M2))
    for m in out:
        m.setflags(write=False)
    return out


def _one_small(
    table: PoseTable,
    b: complex,
    Q: np.ndarray,
    B: np.ndarray,
    coef: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    R2: np.ndarray,
    Y_dY: tuple[np.ndarray, np.ndarray],
    ell: np.ndarray,
    skip: np.ndarray | None = None,
) -> list[_Part]:
    """Roots of the sLL, LsL and LLs patterns: list of (target, d1, d2[, d3]) arrays (unchecked; d3
    where it is the small turn).

    ``coef`` rows 0-2 of :func:`_coefficients`, ``Y_dY`` their curves and slopes on the lengths ``ell``;
    ``skip`` (3, T) the (pattern, target) pairs not to solve.
    """
    c0, c1, c2, sg = coef
    bc = np.conj(b)
    Y, dY = Y_dY
    F = (Y.real**2 + Y.imag**2) - R2[..., None]  # (3, T, K+1)
    if skip is not None:
        F[skip] = 1.0  # no sign change: no bracket
    sF = np.sign(F)
    signs = sF[..., :-1] * sF[..., 1:]  # (of the cells' ends: the brackets, and below the turns)
    del sF
    k, t, j = np.nonzero(signs <= 0.0)
    a, bb = ell[j], ell[j + 1]
    fa, fb = F[k, t, j], F[k, t, j + 1]

    def curves(k: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """The coefficients and R^2 of the curves (k, t), gathered once for every f_df call."""
        return c0[k, t], c1[k, t], c2[k, t], sg[k, 0], R2[k, t]

    def f_df(l: np.ndarray, i: np.ndarray, g: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
        if i.size != g[0].size:  # a subset (every one: the arrays as they are)
            g = tuple(a[i] for a in g)
        l = np.maximum(l, L_FLOOR)  # (as in _two_small)
        y, dy = _curve(table, g[0], g[1], g[2], g[3], _d_of_l(table, l))
        return y.real**2 + y.imag**2 - g[4], 2.0 * (y.real * dy.real + y.imag * dy.imag) * _dd_dl(table, l)

    # two roots in one cell (F turns back between nodes of one sign): the slope of F changes
    # sign there; split the cell at the extremum (regula falsi on the slope) if F has the
    # other sign there
    dF = 2.0 * (Y.real * dY.real + Y.imag * dY.imag) * _dd_dl(table, ell)
    # (only where the slope at an end would reach zero within the cell: |F| < |F'| h)
    h = np.diff(ell)
    aF, adF = np.abs(F), np.abs(dF)
    turn = (
        (signs > 0.0)
        & (dF[..., :-1] * dF[..., 1:] < 0.0)
        & (F[..., :-1] * dF[..., :-1] < 0.0)
        & ((aF[..., :-1] < adF[..., :-1] * h) | (aF[..., 1:] < adF[..., 1:] * h))
    )
    del signs, aF, adF
    k2, t2, j2 = np.nonzero(turn)
    if k2.size:
        # the extremum by regula falsi on the slope (Illinois), EXTREMUM_STEPS steps
        la, lb = ell[j2].copy(), ell[j2 + 1].copy()
        da, db = dF[k2, t2, j2].copy(), dF[k2, t2, j2 + 1].copy()
        every = np.arange(k2.size)
        g2 = curves(k2, t2)
        for _ in range(EXTREMUM_STEPS):
            lm = la + (lb - la) * da / (da - db)
            fm, dm = f_df(lm, every, g2)
            left = np.sign(dm) == np.sign(da)
            la, da, db = np.where(left, lm, la), np.where(left, dm, da), np.where(left, 0.5 * db, db)
            lb, db, da = np.where(left, lb, lm), np.where(left, db, dm), np.where(left, da, 0.5 * da)
        split = np.sign(fm) != np.sign(F[k2, t2, j2])
        k2, t2, j2, lm, fm = k2[split], t2[split], j2[split], lm[split], fm[split]
        k = np.concatenate([k, k2, k2])
        t = np.concatenate([t, t2, t2])
        a = np.concatenate([a, ell[j2], lm])
        bb = np.concatenate([bb, lm, ell[j2 + 1]])
        fa = np.concatenate([fa, F[k2, t2, j2], fm])
        fb = np.concatenate([fb, fm, F[k2, t2, j2 + 1]])
    if k.size == 0:
        return []
    a, bb = a.copy(), bb.copy()
    g = curves(k, t)
    C0, C1, C2, S = g[:4]
    l = rtsafe(lambda l, i: f_df(l, i, g), a, bb, fa, fb, ITERS_1D, XTOL)
    x = _d_of_l(table, l)
    y, _ = _curve(table, C0, C1, C2, S, x)
    out: list[_Part] = []
    with np.errstate(divide="ignore", invalid="ignore"):
        m = k == 0  # sLL: 2 conj(b) v = Y
        psi = np.angle(y[m] / (2.0 * bc))
        out.append((t[m], x[m], np.mod(x[m] - psi, TWO_PI)))
        m = k == 1  # LsL: u Y = W, W = c0 of row 0 + b e^{iB} - conj(b)
        W = Q[t[m]] - bc - b * np.exp(1j * B[t[m]])
        d1 = np.mod(np.angle(W / y[m]), TWO_PI)
        out.append((t[m], d1, x[m]))
        m = k == 2  # LLs: 2 b u = Y
        d1 = np.mod(np.angle(y[m] / (2.0 * b)), TWO_PI)
        out.append((t[m], d1, np.mod(d1 + x[m] - B[t[m]], TWO_PI), x[m]))
    return out


def _segment_hits(
    ux0: np.ndarray,
    uy0: np.ndarray,
    dux: np.ndarray,
    duy: np.ndarray,
    vx0: np.ndarray,
    vy0: np.ndarray,
    dvx: np.ndarray,
    dvy: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every pair of a segment of U (start, direction: arrays (M, a)) and one of V ((M, b)):
    indices (M, a, b) of the pairs whose lines cross within CROSS_SLACK of both segments,
    and their s, r (U_j + s dU_j = V_m + r dV_m)."""
    cu_ = (ux0 * duy - uy0 * dux)[:, :, None]
    cv_ = (vx0 * dvy - vy0 * dvx)[:, None, :]
    A_, B_ = ux0[:, :, None], uy0[:, :, None]
    C_, D_ = dux[:, :, None], duy[:, :, None]
    E_, F_ = dvx[:, None, :], dvy[:, None, :]
    den = C_ * F_ - D_ * E_
    with np.errstate(divide="ignore", invalid="ignore"):
        s_ = (cv_ - A_ * F_ + B_ * E_) / den
        r_ = (vx0[:, None, :] * D_ - vy0[:, None, :] * C_ - cu_) / den
    lo, hi = -CROSS_SLACK, 1.0 + CROSS_SLACK
    i, j, m = np.nonzero((s_ >= lo) & (s_ <= hi) & (r_ >= lo) & (r_ <= hi))
    return i, j, m, s_[i, j, m], r_[i, j, m]


def _all_crossings(
    ux: np.ndarray, uy: np.ndarray, vx: np.ndarray, vy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_crossings` over every segment pair ((n, K, K) arrays: fewer calls for a few pairs)."""
    return _segment_hits(
        ux[:, :-1],
        uy[:, :-1],
        np.diff(ux, axis=-1),
        np.diff(uy, axis=-1),
        vx[:, :-1],
        vy[:, :-1],
        np.diff(vx, axis=-1),
        np.diff(vy, axis=-1),
    )


def _crossings(
    ux: np.ndarray, uy: np.ndarray, vx: np.ndarray, vy: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Crossings of polylines U and V (coordinates (n, K+1)) within CROSS_SLACK of a segment's
    length past its ends: (polyline pair, segment of U, segment of V, s, r) with
    U_j + s dU_j = V_m + r dV_m, in the order of (pair, j, m).

    Only segments in chunks of CHUNK whose boxes (widened by CROSS_SLACK of their longest
    segment: the extended segments lie inside) meet are intersected, with the formulas of
    the whole (n, K, K) computation, so the values are the same to the bit.
    """
    n, K = ux.shape[0], ux.shape[1] - 1
    if n < CHUNKED_PAIRS:
        return _all_crossings(ux, uy, vx, vy)
    C = -(-K // CHUNK)
    per = max(CHUNKED_PAIRS, CROSS_CHUNK_PAIRS // (C * C))
    if n > per:  # long polylines (long transitions): the pairs a few at a time, in order
        starts = range(0, n, per)
        got = [_crossings(ux[a : a + per], uy[a : a + per], vx[a : a + per], vy[a : a + per]) for a in starts]
        pair = np.concatenate([g[0] + a for g, a in zip(got, starts)])
        j, m, s, r = (np.concatenate([g[f] for g in got]) for f in range(1, 5))
        return pair, j, m, s, r
    pad = C * CHUNK - K
    nan = np.full((n, pad), np.nan)

    def segments(x: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
        x0, y0, dx, dy = x[:, :-1], y[:, :-1], np.diff(x, axis=-1), np.diff(y, axis=-1)
        if pad:
            x0, y0, dx, dy = (np.concatenate((a, nan), axis=1) for a in (x0, y0, dx, dy))
        return [a.reshape(n, C, CHUNK) for a in (x0, y0, dx, dy)]

    def over_chunk(f: np.ufunc, a: np.ndarray) -> np.ndarray:
        # f.reduce over the last axis (CHUNK long), as CHUNK - 1 elementwise calls (faster)
        out = a[..., 0]
        for k in range(1, CHUNK):
            out = f(out, a[..., k])
        return out

    def boxes(
        x0: np.ndarray, y0: np.ndarray, dx: np.ndarray, dy: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        w = CROSS_SLACK * over_chunk(np.fmax, np.hypot(dx, dy))
        x1, y1 = x0 + dx, y0 + dy
        return (
            over_chunk(np.fmin, np.fmin(x0, x1)) - w,
            over_chunk(np.fmax, np.fmax(x0, x1)) + w,
            over_chunk(np.fmin, np.fmin(y0, y1)) - w,
            over_chunk(np.fmax, np.fmax(y0, y1)) + w,
        )

    U, V = segments(ux, uy), segments(vx, vy)
    a, b = boxes(*U), boxes(*V)
    meet = (
        (a[0][:, :, None] <= b[1][:, None, :])
        & (b[0][:, None, :] <= a[1][:, :, None])
        & (a[2][:, :, None] <= b[3][:, None, :])
        & (b[2][:, None, :] <= a[3][:, :, None])
    )
    p, cu, cv = np.nonzero(meet)
    mi, ja, mb, s_, r_ = _segment_hits(*(x[p, cu] for x in U), *(x[p, cv] for x in V))  # (M, CHUNK) each
    pair, j, m = p[mi], cu[mi] * CHUNK + ja, cv[mi] * CHUNK + mb
    order = np.argsort((pair * K + j) * K + m, kind="stable")
    return pair[order], j[order], m[order], s_[order], r_[order]


def _two_small(
    table: PoseTable,
    Q: np.ndarray,
    B: np.ndarray,
    cu_all: Sequence[np.ndarray],
    cv_all: Sequence[np.ndarray],
    P: np.ndarray,
    ell: np.ndarray,
    skip: np.ndarray | None = None,
) -> list[_Part]:
    """Roots of the sLs, ssL and Lss patterns: list of (target, d1, d2[, d3]) arrays (unchecked; d3
    where it is a small turn).

    U(x) = V(y) for curves of the form c0 + c1 e^{i s d} + c2 ch(d) e^{i s d/2}: rows 3-5
    and 6-8 of :func:`_coefficients` (``cu_all``, ``cv_all``) and their curves on the lengths
    ``ell``, ``P`` (6, T, K+1): U's three rows, then V's; ``skip`` (3, T) the (pattern, target)
    pairs not to solve.
    """
    # only (pattern, target) pairs whose curves' bounding boxes meet can cross; a curve
    # bulges past its polyline, so each box is widened by CROSS_SLACK of its longest segment
    # (the boxes of U and V in one call each: min and max are exact, the rows' values the same)
    Pu, Pv = P[:3], P[3:]
    ux, uy, vx, vy = Pu.real, Pu.imag, Pv.real, Pv.imag
    ws = CROSS_SLACK * np.abs(P[..., 1:] - P[..., :-1]).max(-1)
    w = ws[:3] + ws[3:]
    x_lo, x_hi, y_lo, y_hi = P.real.min(-1), P.real.max(-1), P.imag.min(-1), P.imag.max(-1)
    meet = (
        (x_lo[:3] <= x_hi[3:] + w)
        & (x_lo[3:] <= x_hi[:3] + w)
        & (y_lo[:3] <= y_hi[3:] + w)
        & (y_lo[3:] <= y_hi[:3] + w)
    )
    if skip is not None:
        meet &= ~skip
    kk, tt = np.nonzero(meet)
    if kk.size == 0:
        return []
    ux, uy, vx, vy = ux[kk, tt], uy[kk, tt], vx[kk, tt], vy[kk, tt]  # (n, K+1)
    n_, j, m, s_, r_ = _crossings(ux, uy, vx, vy)
    sx = np.minimum(np.maximum(s_, 0.0), 1.0)
    sy = np.minimum(np.maximum(r_, 0.0), 1.0)
    lx = ell[j] + sx * (ell[j + 1] - ell[j])
    ly = ell[m] + sy * (ell[m + 1] - ell[m])
    # and where one turn is tiny: the other curve crossing the first's tangent at l = 0
    rn, rx, ry = _tiny_turn_seeds(ux + 1j * uy, vx + 1j * vy, ell)
    n_, lx, ly = np.concatenate((n_, rn)), np.concatenate((lx, rx)), np.concatenate((ly, ry))
    if n_.size == 0:
        return []
    k, t = kk[n_], tt[n_]
    # the coefficients of U (first K) and V (last K) of every seed, to evaluate both in one call
    K = k.size
    cuv = [np.concatenate((cu_all[r][k, t], cv_all[r][k, t])) for r in range(3)]
    cuv.append(np.concatenate((cu_all[3][k, 0], cv_all[3][k, 0])))
    top = ell[-1]
    act = np.arange(K)
    lxy = np.concatenate((lx, ly))  # x of every seed, then y (the layout of cuv)
    for _it in range(ITERS_2D):
        if act.size == 0:
            break
        na = act.size
        both = act if na == K else np.concatenate((act, act + K))
        xya = lxy if na == K else lxy[both]
        # (a turn shorter than L_FLOOR is evaluated at L_FLOOR, where its slope in l is the limit's)
        xy = np.maximum(xya, L_FLOOR)
        coef = cuv if na == K else [c[both] for c in cuv]
        uv, duv = _curve(table, *coef, _d_of_l(table, xy))  # type: ignore[call-arg]  # coef: the 4 arrays c0, c1, c2, sg
        u, v, du, dv = uv[:na], uv[na:], duv[:na], duv[na:]
        F = u - v
        dd = _dd_dl(table, xy)
        J1 = du * dd[:na]
        J2 = -dv * dd[na:]
        det = J1.real * J2.imag - J2.real * J1.imag
        # (a zero det gives inf or nan, not taken: the caller ignores divide and invalid)
        st1 = -(J2.imag * F.real - J2.real * F.imag) / det
        st2 = -(-J1.imag * F.real + J1.real * F.imag) / det
        norm = np.hypot(st1, st2)
        good = np.isfinite(norm)
        c = np.where(norm > MAX_STEP, MAX_STEP / np.where(good, norm, 1.0), 1.0)
        # a step past a bound goes half way to it instead (a root can sit very close to l = 0);
        # x and y together
        nxy = xya + np.concatenate((c, c)) * np.concatenate((st1, st2))
        nxy = np.where(
            np.concatenate((good, good)),
            np.where(nxy < 0.0, 0.5 * xya, np.where(nxy > top, 0.5 * (xya + top), nxy)),
            xya,
        )
        if na == K:
            lxy = nxy
        else:
            lxy[both] = nxy
        same = nxy == xya
        moving = good & ~(same[:na] & same[na:]) & ~(np.abs(F) < DONE_2D * np.maximum(1.0, np.abs(u)))
        act = act[moving]
    lx, ly = lxy[:K], lxy[K:]
    x, y = _d_of_l(table, lx), _d_of_l(table, ly)
    out: list[_Part] = []
    m = k == 0  # sLs: d2 = d1 + d3 - B
    out.append((t[m], x[m], np.mod(x[m] + y[m] - B[t[m]], TWO_PI), y[m]))
    m = k == 1  # ssL
    out.append((t[m], x[m], y[m]))
    m = k == 2  # Lss: d1 = B + d2 - d3
    out.append((t[m], np.mod(B[t[m]] + y[m] - x[m], TWO_PI), y[m], x[m]))
    return out


def _tiny_turn_seeds(U: np.ndarray, V: np.ndarray, ell: np.ndarray) -> tuple[np.ndarray, ...]:
    """Seeds (curve pair, x, y) of U(x) = V(y) with x or y within TINY_CELLS cells of l = 0.

    Near l = 0 a curve is its tangent (smooth in l): V(y) ~ V(0) + y V'(0).  Where U crosses that
    line (a sign change of Im(conj(V'(0)) (U - V(0))) between two nodes of U), x is the crossing
    and y its place along the line; and the same with the roles swapped.  The polylines' own
    crossings miss these roots where U's chords, CROSS_SLACK of a long segment off the curve, pass
    V's short first segments by (measured: a tiny third turn after a large middle one)."""
    reach = ell[min(TINY_CELLS, ell.size - 1)]
    out: list[_Part] = []
    for A, C, swap in ((U, V, False), (V, U, True)):
        c0 = C[:, :1]
        dc = (C[:, 1:2] - c0) / ell[1]  # the tangent at l = 0 (per unit length)
        g = (np.conj(dc) * (A - c0)).imag
        p, j = np.nonzero(np.sign(g[:, :-1]) * np.sign(g[:, 1:]) < 0.0)
        if p.size == 0:
            continue
        f = g[p, j] / (g[p, j] - g[p, j + 1])
        a = ell[j] + f * (ell[j + 1] - ell[j])
        pa = A[p, j] + f * (A[p, j + 1] - A[p, j])
        b = (np.conj(dc[p, 0]) * (pa - c0[p, 0])).real / np.abs(dc[p, 0]) ** 2
        near = (b > -reach) & (b <= reach)  # (a chord's sagitta can put the crossing behind)
        p, a, b = p[near], a[near], np.maximum(b[near], 0.0)
        # two seeds: the crossing, and the tiny turn at 0 (two roots can lie this close, the
        # curves nearly tangent there: Newton from the crossing alone can find the farther one)
        p, a, b = np.tile(p, 2), np.tile(a, 2), np.concatenate((b, np.zeros(b.size)))
        out.append((p, b, a) if swap else (p, a, b))
    if not out:
        e = np.zeros(0)
        return np.zeros(0, dtype=np.int64), e, e
    return tuple(np.concatenate(x) for x in zip(*out))


def _wrapped_zero(d: np.ndarray) -> np.ndarray:
    """A third turn from the heading sum: one within 1e-12 of 2 pi is a round-off wrap of a turn of 0."""
    return np.where(d > TWO_PI - 1e-12, 0.0, d)


def _occupancy_skips(table: PoseTable, Q: np.ndarray, B: np.ndarray, skip: np.ndarray) -> None:
    """Add to ``skip`` (rows of core.words.ccc_bounds.PATTERNS) the sss targets that no three small
    turns reach (core.words.ccc_occupancy).  Only the sss pattern: the same test with a large
    third turn (one lookup per target in a map of A + conj(b) e^{i h}) leaves out 64 % of the ssL
    and Lss targets but costs more than it saves."""
    from .ccc_occupancy import sss_unreachable

    sub = np.flatnonzero(~skip[7])
    if sub.size:
        skip[7, sub] |= sss_unreachable(table, Q[sub], B[sub])


def ccc_roots(
    table: PoseTable, Q: ArrayLike, B: ArrayLike, scale: ArrayLike, budget: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every zero-junction L R L root found for targets Q (complex) with heading sum B (rad).

    Returns (target index, d1, d2, d3) arrays of the checked roots: each re-evaluated
    on the exact end position (residual at most ROOT_TOL * scale) and in its pattern.
    Duplicates (one root found by two patterns at a turn of exactly L1) are left to
    the caller, which merges roots closer than core.planners.near.SAME_ROOT.  With ``budget``
    (per target, normalised length), a pattern that core.words.ccc_bounds shows to have no
    root within it is not solved for that target (its roots would all be longer), and
    only the roots within it are returned.
    """
    Q = np.asarray(Q, dtype=complex).ravel()
    B = np.asarray(B, dtype=float).ravel()
    scale = np.broadcast_to(np.asarray(scale, dtype=float), Q.shape)
    skip = None
    if budget is not None:
        from .ccc_bounds import patterns_out_of_reach

        skip = patterns_out_of_reach(table, Q, B, budget)  # rows LLL, sLL, ..., sss
        if Q.size >= OCCUPANCY_MIN_TARGETS:
            _occupancy_skips(table, Q, B, skip)
    b = large_turn_constant(table)
    parts = _lll(b, Q, B)
    c0, c1, c2, sg, R2 = _coefficients(b, Q, B)
    ell = _grid_turns(table)[0]
    f0, f1, f2, f3 = _node_factors(table)
    # the one-small-turn curves (with their slope) on the grid; the two-small-turn curves on
    # every other cell, values only
    a0, a1, a2 = c0[:3, :, None], c1[:3, :, None], c2[:3, :, None]
    Y, dY = a0 + a1 * f0[:3] + a2 * f1[:3], a1 * f2[:3] + a2 * f3[:3]
    # (a Newton step at a turn next to 0, where the chord's slope is steep, can overflow: it is
    # then not finite and not taken)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        parts += _one_small(
            table, b, Q, B, (c0[:3], c1[:3], c2[:3], sg[:3]), R2, (Y, dY), ell, None if skip is None else skip[1:4]
        )
        del Y, dY  # (freed before the next curves: a smaller peak of memory)
        coarse = np.concatenate((np.arange(5), np.arange(5, ell.size, 2)))  # (np.r_[0:5, 5::2])
        P2 = c0[3:, :, None] + c1[3:, :, None] * f0[3:, :, coarse] + c2[3:, :, None] * f1[3:, :, coarse]
        parts += _two_small(
            table,
            Q,
            B,
            (c0[3:6], c1[3:6], c2[3:6], sg[3:6]),
            (c0[6:], c1[6:], c2[6:], sg[6:]),
            P2,
            ell[coarse],
            None if skip is None else skip[4:7],
        )
        del P2
    if skip is None:
        parts += three_small(table, Q, B, scale)
    else:
        sub = np.flatnonzero(~skip[7])
        parts += [(sub[t],) + tuple(d) for t, *d in three_small(table, Q[sub], B[sub], scale[sub])]
    parts = [p for p in parts if p[0].size]
    if not parts:
        e = np.zeros(0)
        return np.zeros(0, dtype=np.int64), e, e, e
    # a part's third turn follows from the heading sum, unless it is small (then the part gives it
    # from its own length: a tiny turn taken from the sum B - d1 + d2 would keep only its absolute
    # round-off, about 1e-15, which at d ~ 1e-10 moves the end by ~1e-8, l ~ d^(1/3))
    t = np.concatenate([p[0] for p in parts])
    d1 = np.concatenate([p[1] for p in parts])
    d2 = np.concatenate([p[2] for p in parts])
    d3 = np.concatenate([p[3] if len(p) > 3 else _wrapped_zero(np.mod(B[p[0]] - p[1] + p[2], TWO_PI)) for p in parts])
    fin = np.isfinite(d1) & np.isfinite(d2) & np.isfinite(d3)
    t, d1, d2, d3 = t[fin], d1[fin], d2[fin], d3[fin]
    if budget is not None:
        # a root longer than its target's budget cannot be chosen: not checked, not returned
        within = table.turn_length(d1) + table.turn_length(d2) + table.turn_length(d3) <= budget[t]
        t, d1, d2, d3 = t[within], d1[within], d2[within], d3[within]
    z, _ = ccc_pos(table, d1, d2, d3)
    ok = np.abs(z - Q[t]) <= ROOT_TOL * scale[t]
    return t[ok], d1[ok], d2[ok], d3[ok]
