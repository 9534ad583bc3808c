"""Where the first two small turns of a zero-junction CCC word can take its path.

Turns d1, -d2 small (lengths l1, l2 in [0, LMAX L1], the pattern solvers' small turns
and their margins) end at A(l1, l2) = E(d1) + e^{i d1} conj(E(d2)) with heading
h = d1 - d2.  A root (d1, d2, d3) of a target Q with heading sum B ends its third
turn there:

    A(l1, l2) = Q - e^{i (B - d3)} E(d3),    h(l1, l2) = B - d3 (mod 2 pi).

The surface (A, h) over the (l1, l2) square is sampled on SAMPLES x SAMPLES nodes
and marked in a voxel map: CELL x CELL in A (normalised length), HEADING_BINS bins
of h over [-H, H] (H the largest |h|; for long transitions, where it reaches pi, h mod
2 pi in [-pi, pi), the points next to +-pi marked on both sides of the wrap), one 64-bit
mask of h bins per (x, y) cell.  Each
mark is widened by the distance the surface can move between nodes (the largest
slope between nodes times SLOPE_SAFETY, as core.words.ccc_bounds does), plus the distance
the target's curve moves between the nodes of its sweep, so that a voxel left empty
holds no point of either.

Three small turns (sss).  The target's curve over the small third turns (l3 in
[0, LMAX L1], SWEEP_STEP apart) meets no marked voxel: no sss root.  Measured on the
benchmark's near queries: 86 % of the sss targets the bounds of core.words.ccc_bounds keep
have none, and their box search was about a third of the CCC time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable
from .ccc_bounds import SLOPE_SAFETY  # the factor on the largest slopes between nodes

__all__ = ["sss_unreachable", "prefix_map", "CELL", "HEADING_BINS", "SAMPLES", "SWEEP_STEP", "LMAX"]

TWO_PI = 2.0 * math.pi
#: Small turns up to LMAX L1 long (core.words.ccc_bounds.SMALL_SLACK past 2 L1: the sss box
#: reaches 2.125 L1, the other patterns' grids 2 L1 plus two cells of at most L1 / 16).
LMAX = 2.25
#: Nodes per turn of the sampled surface, the voxels' size in x and y (normalised) and
#: the number of heading bins (one bit each of a 64-bit mask).
SAMPLES = 300
CELL = 0.1
HEADING_BINS = 64
#: Step (normalised length) of the third turn's sweep.
SWEEP_STEP = 0.05
#: No map where the small turns (up to LMAX L1, or to the turn of 2 pi where that is shorter) are
#: longer than this (normalised; transitions of about 64 turning radii under a rate bound, 36
#: under an acceleration bound): the map's cells and their widening grow with the square of the
#: turns' reach.  The sss
#: pattern is then solved for every target, as below core.words.ccc_words.OCCUPANCY_MIN_TARGETS.
MAX_MAP_TURN = 40.0
#: Widening (normalised) for the solvers' residual: a root may end ROOT_TOL * max(1, |p|)
#: from its target (far below a voxel).
SLACK = 1e-6


def prefix_map(table: PoseTable) -> dict[str, Any]:
    """The voxel map of the two small turns (cached): dict with ``sss``, the (A, h) surface for
    the sweeps of a small third turn: ``masks`` (nx, ny) uint64, origin ``x0``, ``y0``, heading
    range ``H``, bin width ``hw``, the sweep's turns ``d3`` and values ``W`` = e^{-i d3} E(d3);
    ``sss`` None where the turns are longer than MAX_MAP_TURN (no map)."""
    cached = table.shared.get("ccc_prefix_map")
    if cached is None:
        cached = _build(table) if _longest_small_turn(table) <= MAX_MAP_TURN else {"sss": None}
        table.shared["ccc_prefix_map"] = cached  # benign race: every thread builds the same
    return cached


def _slope_radius(X: np.ndarray) -> float:
    """Distance (times SLOPE_SAFETY) a point of the sampled surface X (l1, l2) can be from its
    nearest node: half a step along each axis at the largest slope between nodes."""
    return 0.5 * SLOPE_SAFETY * (np.abs(np.diff(X, axis=0)).max() + np.abs(np.diff(X, axis=1)).max())


def _voxels(X: np.ndarray, h: np.ndarray, rho_x: float, rho_h: float, widen: bool) -> dict[str, Any]:
    """The voxel map of the sampled surface (X complex, h heading), each node's voxel widened to
    cover every point within rho_x (in X) and rho_h (in h) of it."""
    H = float(np.abs(h).max()) + rho_h + 1e-9
    hw = 2.0 * H / HEADING_BINS
    x0, y0 = float(X.real.min()) - CELL, float(X.imag.min()) - CELL
    nx = int((X.real.max() - x0) / CELL) + 2
    ny = int((X.imag.max() - y0) / CELL) + 2
    ix = ((X.real - x0) / CELL).astype(np.int64).ravel()
    iy = ((X.imag - y0) / CELL).astype(np.int64).ravel()
    ib = np.minimum(((h + H) / hw).astype(np.int64), HEADING_BINS - 1).ravel()
    masks: np.ndarray = np.zeros(nx * ny, dtype=np.uint64)
    np.bitwise_or.at(masks, ix * ny + iy, np.left_shift(np.uint64(1), ib.astype(np.uint64)))
    masks = masks.reshape(nx, ny)
    # a point within rho of a node lies at most floor(rho / cell) + 1 cells from the node's cell
    kx = int((rho_x + SLACK) / CELL) + 1 if widen else 0
    kb = int(rho_h / hw) + 1 if widen else 0
    for _ in range(kb):
        masks = masks | np.left_shift(masks, np.uint64(1)) | np.right_shift(masks, np.uint64(1))
    out = np.zeros_like(masks)
    for dx in range(-kx, kx + 1):
        for dy in range(-kx, kx + 1):
            out[max(dx, 0) : nx + min(dx, 0), max(dy, 0) : ny + min(dy, 0)] |= masks[
                max(-dx, 0) : nx - max(dx, 0), max(-dy, 0) : ny - max(dy, 0)
            ]
    out.setflags(write=False)
    return {"masks": out, "x0": x0, "y0": y0, "H": H, "hw": hw, "widen": (kx, kb)}


def _longest_small_turn(table: PoseTable) -> float:
    """The length (normalised) of the longest small turn the map holds: LMAX L1, or the turn of
    2 pi where that is shorter (a longer turn has turned more than 2 pi: no CCC root has one)."""
    from ..geometry.turn_model import longest_turn

    return min(LMAX * table.L1, longest_turn(table))


def _build(table: PoseTable, widen: bool = True) -> dict[str, Any]:
    """:func:`prefix_map` (``widen`` False: the nodes' voxels alone, for the tests)."""
    from ..geometry.turn_model import turn_ends

    lmax = _longest_small_turn(table)
    ell = np.linspace(0.0, lmax, SAMPLES + 1)
    d, E = turn_ends(table, ell)
    A = E[:, None] + np.exp(1j * d)[:, None] * np.conj(E)[None, :]  # (l1, l2)
    h = d[:, None] - d[None, :]
    rho_a, rho_h = _slope_radius(A), _slope_radius(h)
    # the sweep of a small third turn: W(l3) = e^{-i d3} E(d3); the target's curve is
    # Q - e^{iB} W, heading B - d3 (a point between nodes is within rho_w, rho_d of one)
    nodes = np.minimum(np.arange(int(math.ceil(lmax / SWEEP_STEP)) + 1) * SWEEP_STEP, lmax)
    d3, E3 = turn_ends(table, nodes)
    W = np.exp(-1j * d3) * E3
    fine = np.linspace(0.0, lmax, 20 * nodes.size + 1)
    fd, fE = turn_ends(table, fine)
    fstep = fine[1] - fine[0]
    rho_w = 0.5 * SWEEP_STEP * SLOPE_SAFETY * np.abs(np.diff(np.exp(-1j * fd) * fE)).max() / fstep
    rho_d = 0.5 * SWEEP_STEP * SLOPE_SAFETY * np.abs(np.diff(fd)).max() / fstep
    X, hx = _wrapped(A, h, rho_h + rho_d)
    sss = _voxels(X, hx, rho_a + rho_w, rho_h + rho_d, widen)
    for arr in (d3, W):
        arr.setflags(write=False)
    sss.update(d3=d3, W=W)
    return {"sss": sss}


def _wrapped(A: np.ndarray, h: np.ndarray, rho_h: float) -> tuple[np.ndarray, np.ndarray]:
    """The surface (A, h) with its headings taken mod 2 pi into [-pi, pi) (a target's heading is
    looked up there), and the points within rho_h of +-pi once more across the wrap, so that the
    map's widening in h, which does not wrap, covers both sides.  Where |h| + rho_h stays below pi
    (transitions up to L1 = 2.5 or so) the surface is returned as it is."""
    if float(np.abs(h).max()) + rho_h < math.pi:
        return A, h
    A, h = A.ravel(), np.mod(h.ravel() + math.pi, TWO_PI) - math.pi
    top, low = h > math.pi - rho_h, h < -math.pi + rho_h
    return np.concatenate((A, A[top], A[low])), np.concatenate((h, h[top] - TWO_PI, h[low] + TWO_PI))


def _cells(m: Mapping[str, Any], G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flat cell index of points G (complex) in map m, and whether they are inside it."""
    nx, ny = m["masks"].shape
    jx = np.floor((G.real - m["x0"]) / CELL)
    jy = np.floor((G.imag - m["y0"]) / CELL)
    inside = (jx >= 0) & (jx < nx) & (jy >= 0) & (jy < ny)
    return np.where(inside, jx * ny + jy, 0).astype(np.int64), inside


def sss_unreachable(table: PoseTable, Q: ArrayLike, B: ArrayLike) -> np.ndarray:
    """Mask of the L R L targets Q (complex) with heading sums B (rad) that have no root whose
    three turns are all at most LMAX L1 long (so no root of the sss pattern)."""
    m = prefix_map(table)["sss"]
    Q = np.asarray(Q, dtype=complex)
    B = np.asarray(B, dtype=float)
    if m is None:  # no map (turns longer than MAX_MAP_TURN): none is shown unreachable
        return np.zeros(Q.shape[0], dtype=bool)
    G = Q[:, None] - np.exp(1j * B)[:, None] * m["W"][None, :]
    hg = np.mod(B[:, None] - m["d3"][None, :] + math.pi, TWO_PI) - math.pi
    flat, inside = _cells(m, G)
    jb = np.floor((hg + m["H"]) / m["hw"])
    inside &= (jb >= 0) & (jb < HEADING_BINS)
    bits = m["masks"].ravel()[flat] >> np.where(inside, jb, 0).astype(np.uint64)
    return ~(inside & ((bits & np.uint64(1)) == 1)).any(axis=1)
