"""How far a zero-junction CCC word reaches towards its target within a length budget.

A near query solves its CSC words first.  Their shortest root (and any dip pair) is a
length the CCC words must beat: a CCC root no shorter than it cannot be chosen.  This
module tells, per (query, word) target and at the cost of a few table lookups, that a
word has no root within a length budget, so that :func:`core.planners.near.near_best` does not
solve it (measured on the near queries of the benchmark set: 44 % of the targets,
about 40 % of the CCC time; none of them has a root within its budget).

The bound.  Turns d1, -d2, d3 (L R L; R L R is its mirror image) with
d1 - d2 + d3 = B (mod 2 pi) end at

    z = E(d1) + e^{i d1} conj(E(d2)) + e^{i (d1 - d2)} E(d3),    E(d) = ch(d) e^{i d/2},

and the third chord points at d1 - d2 + d3/2 = B - d3/2.  Along psi = arg Q,

    |Q| = Re(z e^{-i psi}) <= f(d1; psi) + |E(d2)| + f(d3; B - psi),
    f(d; a) = Re(E(d) e^{-i a}) = ch(d) cos(d/2 - a).

A root of total length at most lam has every turn at most lam long, so
|Q| <= G(lam; psi) + C(lam) + G(lam; B - psi) with G(lam; a) the largest f(d; a) over
the turns of length <= lam and C(lam) the largest |E|.  Where that sum is below |Q|,
the word has no root of length <= lam: the target is out of reach.

The tables (per pose table, built once, about 1 ms): f on nodes l_k = k DL in turn
length (0 to 2 pi + L1, or to the small turn of 2 pi where transitions are longer than
2 pi; so that a small turn's chord, smooth in l, is sampled evenly),
times headings a_j = j DA, then running maxima over k.  Both are made upper bounds of
the continuous maxima: between length nodes E moves at most K DL / 2 from the nearer
node (K its largest slope between nodes, times SLOPE_SAFETY), and in a each f is a
sinusoid of amplitude |E| <= reach, so a maximum of them lies at most
reach DA^2 / 8 above the chord between two heading nodes.

The joint bound (:func:`joint_out_of_reach`).  The bound above lets each turn be as long
as the whole budget.  A root's turns share it: l1 + l2 + l3 <= lam, so

    |Q| <= H(psi, B - psi, lam) = max over l1 + l2 + l3 <= lam of g(l1; psi) + c(l2) + g(l3; B - psi).

H is tabulated once per pose table (about 40 ms, 1.3 MB) on coarser nodes: lengths
every JOINT_STEP table nodes and headings every JOINT_HEADING_STEP nodes.  A turn of
length l is counted at the coarse node ceil(l / (JOINT_STEP DL)), so the three
nodes of a root sum to at most ceil(lam / (JOINT_STEP DL)) + 2; the heading nodes are
interpolated bilinearly (each term is a sinusoid in its own heading: reach DA'^2 / 8
each for the first and third).  Only budgets up to JOINT_MAX_BUDGET are tabulated
(longer ones are left to the first bound).  On the benchmark's near queries it leaves
out a further 15 % of the targets the first bound keeps, nearly all of them more than
four turn radii away.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.pose_table import PoseTable

__all__ = ["out_of_reach", "joint_out_of_reach", "patterns_out_of_reach", "reach_tables", "PATTERNS"]

TWO_PI = 2.0 * math.pi
#: Turn-length step (normalised) of the tables' length nodes, while there are at most
#: MAX_LENGTH_NODES of them.
DL = 0.01
#: At most this many length nodes: where the turns are longer than MAX_LENGTH_NODES DL
#: (transitions of about 67 turning radii under a rate bound, 37 under an acceleration bound)
#: the nodes are further apart; the margin,
#: from the largest slope between nodes, grows with the step, so the bounds stay upper bounds.
MAX_LENGTH_NODES = 4096
#: Heading nodes of the tables over [0, 2 pi).
HEADINGS = 128
#: Factor on the largest slope |dE/dl| measured between length nodes.
SLOPE_SAFETY = 1.5
#: Relative slack of the final comparison (round-off of the lookups).
REL_SLACK = 1e-12
#: Turn patterns of core.words.ccc_words (s: small, L: large), in the order of
#: :func:`patterns_out_of_reach`'s rows.
PATTERNS = ("LLL", "sLL", "LsL", "LLs", "sLs", "ssL", "Lss", "sss")
#: A pattern's small turns are at most 2 L1 + SMALL_SLACK L1 long and its large ones at least
#: 2 L1 - SMALL_SLACK L1: the pattern solvers reach at most L1 / 8 past 2 L1 (their grids'
#: margin cells and the box of three small turns), and a large turn's closed form ends a root
#: only at d >= L1 (to round-off).
SMALL_SLACK = 0.25
#: The tables' value where a domain has no turn that short (finite: sums and blends stay exact).
NONE = -1e300
#: The joint bound's table: length nodes every JOINT_STEP nodes of DL, heading nodes every
#: JOINT_HEADING_STEP of the HEADINGS, budgets (normalised) up to JOINT_MAX_BUDGET.
JOINT_STEP = 4
JOINT_HEADING_STEP = 4
JOINT_MAX_BUDGET = 12.0


def reach_tables(table: PoseTable) -> tuple[np.ndarray, np.ndarray, float]:
    """(G, C, margin) of ``table``: G (HEADINGS + 1, K) running maxima of f over the length
    nodes per heading node (the last row repeats the first), C (K,) running maxima of |E|,
    and the margin (normalised length) that makes each lookup an upper bound."""
    return _tables(table)["all"]


def _domain_tables(table: PoseTable) -> dict[str, Any]:
    """{"s": (G, C), "L": (G, C)}: :func:`reach_tables` over the small and the large turns of
    the patterns only (NONE where no turn of the domain is that short).  Each domain also
    takes the length node just past its edge, so that a turn between the last node inside
    and the edge is within DL / 2 of a node taken."""
    return _tables(table)


def _tables(table: PoseTable) -> dict[str, Any]:
    """The tables of :func:`reach_tables` ("all") and :func:`_domain_tables` ("s", "L"), from
    one sampling of the turns (cached on the table)."""
    cached = table.shared.get("ccc_reach_tables")
    if cached is None:
        from ..geometry.turn_model import longest_turn, turn_ends

        # every turn up to 2 pi (a longer l is a turn of 2 pi again, which the last node's maxima hold)
        longest = longest_turn(table)
        dl = max(DL, longest / MAX_LENGTH_NODES)
        l = np.arange(int(math.ceil(longest / dl)) + 2) * dl
        _, E = turn_ends(table, l)
        slope = float(np.max(np.abs(np.diff(E)))) / dl * SLOPE_SAFETY
        a = np.arange(HEADINGS + 1) * (TWO_PI / HEADINGS)
        f = (E[None, :] * np.exp(-1j * a)[:, None]).real
        da = TWO_PI / HEADINGS
        length_margin = slope * dl / 2.0
        margin = length_margin + table.reach * da * da / 8.0
        edge, slack = 2.0 * table.L1, SMALL_SLACK * table.L1
        domains = {"all": np.ones(l.size, dtype=bool), "s": l <= edge + slack + dl, "L": l >= edge - slack - dl}
        cached = {}
        for name, inside in domains.items():
            G = np.maximum.accumulate(np.where(inside[None, :], f, NONE), axis=1)
            C = np.maximum.accumulate(np.where(inside, np.abs(E), NONE))
            G.setflags(write=False)
            C.setflags(write=False)
            cached[name] = (G, C, margin) if name == "all" else (G, C)
        cached["length_margin"] = length_margin
        cached["dl"] = dl
        table.shared["ccc_reach_tables"] = cached  # benign race: every thread builds the same
    return cached


def _lookups(
    table: PoseTable, Q: ArrayLike, B: ArrayLike, budget: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(finite budget mask, length node k, heading psi of Q, heading B - psi, |Q|) of targets."""
    Q = np.asarray(Q, dtype=complex)
    B = np.asarray(B, dtype=float)
    budget = np.asarray(budget, dtype=float)
    tables = _tables(table)
    C = tables["all"][1]
    fin = np.isfinite(budget)
    k = np.where(fin, np.ceil(np.where(fin, budget, 0.0) / tables["dl"]), 0.0).astype(np.int64)
    k = np.minimum(np.maximum(k, 0), C.size - 1)
    psi = np.mod(np.angle(Q), TWO_PI)
    a3 = np.mod(B - psi, TWO_PI)
    psi = np.where(psi >= TWO_PI, 0.0, psi)
    a3 = np.where(a3 >= TWO_PI, 0.0, a3)
    return fin, k, psi, a3, np.abs(Q)


def patterns_out_of_reach(table: PoseTable, Q: ArrayLike, B: ArrayLike, budget: ArrayLike) -> np.ndarray:
    """(8, T) masks, rows PATTERNS: the targets of :func:`out_of_reach` for which that turn
    pattern has no root of length <= budget (the bound with each turn in its domain)."""
    dom = _domain_tables(table)
    _, _, margin = reach_tables(table)
    fin, k, psi, a3, r = _lookups(table, Q, B, budget)
    lim = r * (1.0 - REL_SLACK) - REL_SLACK - 3.0 * margin
    # (each heading's nodes and weights once for both domains, each first-two-turn sum once for
    # the patterns that share it: the values of _G and of the sums as they are)
    h1, h3 = _nodes(psi), _nodes(a3)
    g1 = {x: _G_at(dom[x][0], k, *h1) for x in "sL"}
    g3 = {x: _G_at(dom[x][0], k, *h3) for x in "sL"}
    c2 = {x: dom[x][1][k] for x in "sL"}
    first = {p + q: g1[p] + c2[q] for p in "sL" for q in "sL"}
    out = np.empty((len(PATTERNS),) + np.broadcast_shapes(fin.shape, k.shape, r.shape), dtype=bool)
    for row, pt in zip(out, PATTERNS):
        np.logical_and(fin, first[pt[:2]] + g3[pt[2]] < lim, out=row)
    return out


def _nodes(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The heading node j below a in [0, 2 pi) and the weights 1 - w, w of nodes j and j + 1."""
    x = a * (HEADINGS / TWO_PI)
    j = np.minimum(x.astype(np.int64), HEADINGS - 1)
    w = x - j
    return j, 1.0 - w, w


def _G_at(G: np.ndarray, k: np.ndarray, j: np.ndarray, w0: np.ndarray, w: np.ndarray) -> np.ndarray:
    """:func:`_G` from the heading's :func:`_nodes`."""
    return w0 * G[j, k] + w * G[j + 1, k]


def _G(G: np.ndarray, k: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Upper bound (less the margin) of G at length node k, heading a in [0, 2 pi): the chord
    between the two heading nodes around a."""
    return _G_at(G, k, *_nodes(a))


def out_of_reach(table: PoseTable, Q: ArrayLike, B: ArrayLike, budget: ArrayLike) -> np.ndarray:
    """Mask of the L R L targets Q (complex, normalised) with heading sums B (rad) that have no
    root of total length <= budget (normalised; inf: never out of reach)."""
    G, C, margin = reach_tables(table)
    fin, k, psi, a3, r = _lookups(table, Q, B, budget)
    ub = _G(G, k, psi) + C[k] + _G(G, k, a3) + 3.0 * margin
    return fin & (ub < r * (1.0 - REL_SLACK) - REL_SLACK)


def joint_table(table: PoseTable) -> tuple[np.ndarray, float, float]:
    """(H, margin, the length step of the fine nodes) of the joint bound: H (headings, headings,
    budget nodes) float32, rounded up, the upper bound of g(l1; a1) + c(l2) + g(l3; a3) over
    coarse length nodes summing to at most m (before its margin); built on first use and cached
    on the table."""
    cached = table.shared.get("ccc_joint_table")
    if cached is None:
        tables = _tables(table)
        G, C, _ = tables["all"]
        k = np.minimum(np.arange(-(-(C.size - 1) // JOINT_STEP) + 1) * JOINT_STEP, C.size - 1)
        Gc = G[::JOINT_HEADING_STEP][:, k]  # (h, K): l <= node k counted at k
        Cc = C[k]
        K, h = k.size, Gc.shape[0]
        # the middle and third turns: H2[j, m] = max over c2 + c3 = m of Cc[c2] + Gc[j, c3]
        H2 = np.full((h, 2 * K - 1), NONE)
        for c2 in range(K):
            np.maximum(H2[:, c2 : c2 + K], Cc[c2] + Gc, out=H2[:, c2 : c2 + K])
        M = int(math.ceil(JOINT_MAX_BUDGET / (JOINT_STEP * tables["dl"]))) + 3
        H = np.full((h, h, M), NONE)
        for c1 in range(min(K, M)):
            w = min(M - c1, H2.shape[1])
            np.maximum(H[:, :, c1 : c1 + w], Gc[:, c1, None, None] + H2[None, :, :w], out=H[:, :, c1 : c1 + w])
        H = np.maximum.accumulate(H, axis=2)  # sums up to m
        H32 = H.astype(np.float32)
        low = H32 < H  # round up: still an upper bound
        H32[low] = np.nextafter(H32[low], np.float32(np.inf))
        H32.setflags(write=False)
        da = TWO_PI / (h - 1)
        margin = 3.0 * tables["length_margin"] + 2.0 * table.reach * da * da / 8.0
        cached = (H32, margin, tables["dl"])
        table.shared["ccc_joint_table"] = cached  # benign race: every thread builds the same
    return cached


def joint_out_of_reach(table: PoseTable, Q: ArrayLike, B: ArrayLike, budget: ArrayLike) -> np.ndarray:
    """Mask of the L R L targets (as :func:`out_of_reach`) whose turns cannot reach them with
    lengths summing to at most budget: the joint bound (never for budgets above
    JOINT_MAX_BUDGET or infinite)."""
    H, margin, dl = joint_table(table)
    fin, _, psi, a3, r = _lookups(table, Q, B, budget)
    h, M = H.shape[0], H.shape[2]
    m = np.ceil(np.where(fin, budget, 0.0) / (JOINT_STEP * dl)).astype(np.int64) + 2
    use = fin & (m < M)
    m = np.minimum(m, M - 1)
    x1 = psi * ((h - 1) / TWO_PI)
    j1 = np.minimum(x1.astype(np.int64), h - 2)
    w1 = x1 - j1
    x3 = a3 * ((h - 1) / TWO_PI)
    j3 = np.minimum(x3.astype(np.int64), h - 2)
    w3 = x3 - j3
    ub = (
        (1.0 - w1) * ((1.0 - w3) * H[j1, j3, m] + w3 * H[j1, j3 + 1, m])
        + w1 * ((1.0 - w3) * H[j1 + 1, j3, m] + w3 * H[j1 + 1, j3 + 1, m])
    ) + margin
    return use & (ub < r * (1.0 - REL_SLACK) - REL_SLACK)
