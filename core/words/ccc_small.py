"""Zero-junction CCC roots with three small turns (the sss pattern of core.words.ccc_words), in lengths.

Turns d1, -d2, d3 (L R L; R L R is its mirror image) with d1 - d2 + d3 = B (mod 2 pi) end at

    z = E(d1) + e^{i d1} conj(E(d2)) + e^{i (d1 - d2)} E(d3).

Two turns are free and the third follows from the heading sum.  Every small turn is sampled and
iterated in its length l (core.geometry.turn_model), in which E is smooth; d is not (a turn of d has
l ~ d^(1/3) under the acceleration law).  The dependent turn is the one whose length is not
smooth in the free ones where it is tiny, so roots with tiny turns need a chart in which those
are free:

* seeds: the local minima of |z - p| over a grid uniform in length over [0, 2 L1]^2 of two free
  turns, on the cells where the dependent turn is small too, in three charts: (l1, l2) over the
  whole box (d3 dependent), (l1, l3) on its first EDGE_CELLS rows and columns (a tiny first or
  third turn, d2 dependent) and (l2, l3) on its first EDGE_CELLS rows (tiny second and third
  turns, d1 dependent);
* a damped 2-D Newton in the lengths of two free turns, with the longest turn at the seed as the
  dependent one (:func:`solve_lengths`), for every seed near its target.

A single chart, or a Newton in d, misses roots with two tiny turns (a sharp middle turn between
two almost straight ones, say): against the dense scan in length of tests/reference/ccc_scan.py
and built paths (tests/core/test_ccc_small.py).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.angles import wrap_2pi
from ..geometry.pose_table import PoseTable
from ..geometry.turn_model import L_FLOOR, ends_dl
from ..geometry.turn_model import turn_of_length as d_of_l
from ..geometry.turn_model import turn_slope as dd_dl
from .ccc_newton import ROOT_TOL
from .ccc_newton import local_minima_seeds as _local_minima_seeds

__all__ = ["three_small", "solve_lengths", "GRID_BOX", "EDGE_CELLS"]

TWO_PI = 2.0 * math.pi
#: Cells per axis (uniform in length over [0, 2 L1]) of the box, and local minima of |z - p|
#: kept per target and chart as seeds for a box of GRID_BOX cells per axis (BOX_SEEDS times
#: G / GRID_BOX for a box of G: a longer box holds more minima, and with 6 of 64 cells a target
#: lost the minimum of its shortest root in 1 to 4 % of near queries).  The box's margin
#: (BOX_LENGTH) is two cells of 16.
GRID_BOX = 16
BOX_SEEDS = 6
#: Seeds whose |z - p| is above this many cells (in length, times max(1, |p|) and max(1, L1 /
#: SEED_L1)) are not run; in the charts of tiny turns, smooth next to the roots they are for,
#: EDGE_SEED_CELLS (on built paths they give the same roots from 3 cells on; on the benchmark's
#: near queries 3 cells run 235 seeds where 6 would run 262).  A free turn's change rotates the
#: rest of the path, whose extent grows with L1: so does a cell's residual next to a root (at
#: L1 = 6.8 one of 0.75 at 3 cells of 0.21 was left out, the shortest root with it).
BOX_SEED_CELLS = 6.0
EDGE_SEED_CELLS = 3.0
SEED_L1 = 2.0
#: ... at least: long transitions take cells of at most BOX_CELL (normalised length), for the
#: turns' angles between cells (dd/dl = 1.5 A under the acceleration law) and the path's
#: rotation with them (at L1 = 3.14, 16 cells miss built roots with a tiny turn).
BOX_CELL = 0.18
#: ... and at most MAX_BOX cells per axis (from L1 = 5.8 on: the box's cost grows as their square).
MAX_BOX = 64
#: The rows of the tiny-turn charts also reach the length of a turn of EDGE_TURN_CELLS cells (rad,
#: a cell's length h times this): a root whose dependent turn is that small has a residual minimum
#: narrower than a cell of the chart that keeps it dependent.  Under an acceleration bound a tiny
#: turn is long (l ~ d^(1/3)): at L1 = 4.2 turns of 0.015 and 0.072 rad, 0.9 and 1.5 long, were
#: missed with 3 rows of 0.18, and at L1 = 22 one of 0.16 rad, 8 long, with 3 rows of 0.69.
EDGE_TURN_CELLS = 0.25
#: Targets x box cells of one chart whose seeds are looked for at a time (the box of long
#: transitions has up to MAX_BOX^2 cells: fewer targets at a time bound the temporaries).
SEED_CELLS = 262_144
#: Rows (and columns) next to l = 0 of the charts with a tiny first or third turn free: at least
#: EDGE_CELLS, and the cells within EDGE_LENGTH (normalised length) of l = 0.
EDGE_CELLS = 3
EDGE_LENGTH = 0.5
#: A root's turns are at most BOX_LENGTH L1 long (the box and a cell's margin: the patterns'
#: small turns, core.words.ccc_bounds.SMALL_SLACK and core.words.ccc_occupancy.LMAX hold them).
BOX_LENGTH = 2.0 + 2.0 / GRID_BOX
#: Newton steps, the largest step (normalised length), and the residual (times max(1, |p|))
#: that ends a seed's run.
ITERS = 30
MAX_STEP = 0.3
DONE = 1e-14
#: After PRUNE_AFTER steps, seeds whose residual (times max(1, |p|)) is above PRUNE_RESIDUAL
#: are dropped: they are not converging to a root.
PRUNE_AFTER = 8
PRUNE_RESIDUAL = 0.05
#: ... and from then on the seeds whose step did not bring the residual below STALL times its
#: value before it (Newton near a simple root gains far more per step), but for those already
#: within ROOT_TOL: they have converged, to the round-off of chords up to 2 L1 long (3.5e-14 at
#: L1 = 22, above DONE for a target within 1 of its start).
STALL = 0.9
# the turns' signs in d1 - d2 + d3 = B; the free turns of each dependent one
_SIGMA = np.array([1.0, -1.0, 1.0])
_FREE = np.array([[1, 2], [0, 2], [0, 1]])


def _box(table: PoseTable) -> dict[str, Any]:
    """The box's nodes (cell centres in length), their turns and ends, and per chart (dependent
    turn c = 2, 1, 0) the query-independent parts of z on its cells (cached):
    z = X + Y F(d_c) + e^{i B} Z with F = E or conj(E) and d_c = s (B - D) mod 2 pi."""
    cached = table.shared.get("ccc_small_box")
    if cached is None:
        G = min(MAX_BOX, max(GRID_BOX, int(math.ceil(2.0 * table.L1 / BOX_CELL))))
        h = 2.0 * table.L1 / G
        tiny = max(EDGE_LENGTH, float(table.turn_length(np.array([EDGE_TURN_CELLS * h]))[0]))
        rows = min(G, max(EDGE_CELLS, int(math.ceil(tiny / h))))
        l = (np.arange(G) + 0.5) * h
        d, E, _ = ends_dl(table, l)
        e = np.exp(1j * d)
        i, j = (a.ravel() for a in np.meshgrid(np.arange(G), np.arange(G), indexing="ij"))
        edge = (i < rows) | (j < rows)
        zero = np.zeros(i.size, dtype=complex)
        charts = (
            # (l1, l2), d3 = B - (d1 - d2): z = E1 + e^{i d1} conj(E2) + e^{i (d1 - d2)} E3
            (2, np.arange(i.size), E[i] + e[i] * np.conj(E[j]), e[i] * np.conj(e[j]), zero, False, d[i] - d[j], 1.0),
            # (l1, l3), d2 = (d1 + d3) - B: e^{i (d1 - d2)} = e^{i B} e^{-i d3}
            (1, np.flatnonzero(edge), E[i], e[i], np.conj(e[j]) * E[j], True, d[i] + d[j], -1.0),
            # (l2, l3), d1 = B - (d3 - d2): e^{i d1} = e^{i B} e^{i (d2 - d3)}
            (
                0,
                np.flatnonzero(i < rows),
                zero,
                np.ones(i.size, dtype=complex),
                e[i] * np.conj(e[j]) * (np.conj(E[i]) + np.conj(e[i]) * E[j]),
                False,
                d[j] - d[i],
                1.0,
            ),
        )
        cached = {"l": l, "i": i, "j": j, "cells": G, "h": h, "charts": []}
        for dep, cells, X, Y, Z, conj, D, s in charts:
            part = (dep, cells, X[cells], Y[cells], Z[cells], conj, D[cells], s)
            for arr in part:
                if isinstance(arr, np.ndarray):
                    arr.setflags(write=False)
            cached["charts"].append(part)
        table.shared["ccc_small_box"] = cached  # benign race: every thread builds the same
    return cached


def _terms(box: dict[str, Any]) -> list[tuple[bool, bool, bool]]:
    """Per chart of :func:`_box`: whether X is not all zero, Y not all one and Z not all zero
    (cached in the box)."""
    terms = box.get("terms")
    if terms is None:
        terms = [(bool(X.any()), bool((Y != 1.0).any()), bool(Z.any())) for _, _, X, Y, Z, _, _, _ in box["charts"]]
        box["terms"] = terms  # benign race: every thread computes the same
    return terms


def _seeds(table: PoseTable, Q: np.ndarray, B: np.ndarray, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Seeds of every chart: (target, lengths (3, K) of the three turns at the seed), chart by
    chart, each in target order (the targets taken SEED_CELLS // cells at a time: the same seeds)."""
    box = _box(table)
    G = box["cells"]
    per = max(1, SEED_CELLS // (G * G))
    Bw = np.mod(B, TWO_PI)
    eB = np.exp(1j * B)
    out_t, out_l = [], []
    for chart, terms in zip(box["charts"], _terms(box)):
        for a in range(0, Q.size, per):
            got = _chart_seeds(
                table, box, chart, terms, Q[a : a + per], Bw[a : a + per], eB[a : a + per], scale[a : a + per]
            )
            if got is not None:
                out_t.append(got[0] + a)
                out_l.append(got[1])
    if not out_t:
        return np.zeros(0, dtype=np.int64), np.zeros((3, 0))
    return np.concatenate(out_t), np.concatenate(out_l, axis=1)


def _chart_seeds(
    table: PoseTable,
    box: dict[str, Any],
    chart: tuple,
    terms: tuple[bool, bool, bool],
    Q: np.ndarray,
    Bw: np.ndarray,
    eB: np.ndarray,
    scale: np.ndarray,
) -> tuple[np.ndarray, np.ndarray] | None:
    """The seeds of one chart of the box for targets Q (heading sums Bw mod 2 pi, eB = e^{i B}):
    (target, lengths (3, K)), or None."""
    L1 = table.L1
    G, h = box["cells"], box["h"]
    l, i, j = box["l"], box["i"], box["j"]
    dep, cells, X, Y, Z, conj, D, s = chart
    has_x, has_y, has_z = terms
    # the dependent turns s (B - D) lie in (-4 pi, 4 pi) while the box's turns are below pi
    wrap = wrap_2pi if L1 < math.pi else (lambda x: np.mod(x, TWO_PI))
    dc = wrap(s * (Bw[:, None] - D[None, :]))  # (T, cells)
    inside = dc < L1 * (BOX_LENGTH - 1.0)  # a small turn, with the box's margin
    rows, cols = np.nonzero(inside)
    if rows.size == 0:
        return None
    dd = dc[inside]  # (the order of nonzero)
    e = np.exp(0.5j * dd)
    F = table.chord_value(dd, e.real, e.imag) * e
    if conj:
        F = np.conj(F)
    rc = np.full((Q.size, cells.size), np.inf)  # the chart's cells only
    # |X + Y F + e^{iB} Z - Q|, without the terms that are zero (X, Z) or a factor of one (Y)
    # in this chart: they change at most the sign of a zero part, not the modulus
    v = Y[cols] * F if has_y else F
    if has_x:
        v = X[cols] + v
    if has_z:
        v = v + eB[rows] * Z[cols]
    rc[inside] = np.abs(v - Q[rows])
    near = (BOX_SEED_CELLS if dep == 2 else EDGE_SEED_CELLS) * h * max(1.0, L1 / SEED_L1) * scale
    some = np.flatnonzero(rc.min(axis=1) <= near)
    if some.size == 0:
        return None
    r = np.full((some.size, G * G), np.inf)
    r[:, cells] = rc[some]
    best = _local_minima_seeds(r.reshape(-1, G, G), max(BOX_SEEDS, BOX_SEEDS * G // GRID_BOX), periodic=False)
    tt, ss = np.nonzero(best >= 0)
    cell = best[tt, ss]
    t = some[tt]
    ok = r[tt, cell] <= near[t]
    t, cell = t[ok], cell[ok]
    if t.size == 0:
        return None
    lengths = np.empty((3, t.size))
    fa, fb = _FREE[dep]
    lengths[fa], lengths[fb] = l[i[cell]], l[j[cell]]
    dcell = wrap(s * (Bw[t] - (D[np.searchsorted(cells, cell)])))
    lengths[dep] = table.turn_length(dcell)
    return t, lengths


def _layout(dep: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`_ends` needs of the seeds' dependent turns ``dep`` (K,): the signs of the free
    turns and of the dependent one, the free ones' over the dependent one's, and flat indices:
    ``perm`` (3, K) of the turns d1, d2, d3 among (free 0, free 1, dependent) laid end to end,
    and of the rows free 0, free 1 and dependent in a (3, K) array."""
    K = dep.size
    cols = np.arange(K)
    fr = _FREE[dep].T  # (2, K)
    sg0, sg1, sd = _SIGMA[fr[0]], _SIGMA[fr[1]], _SIGMA[dep]
    perm = np.empty((3, K), dtype=np.int64)
    perm[fr[0], cols] = cols
    perm[fr[1], cols] = cols + K
    perm[dep, cols] = cols + 2 * K
    return sg0, sg1, sd, sg0 / sd, sg1 / sd, perm, fr[0] * K + cols, fr[1] * K + cols, dep * K + cols


def _ends(
    table: PoseTable, dep: np.ndarray, lf: np.ndarray, B: np.ndarray, layout: tuple[np.ndarray, ...] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Turns d (3, K), end z and dz/dl of the two free turns, for free lengths lf (2, K) and the
    dependent turns ``dep`` (K,), heading sums B (the slopes of free turns shorter than L_FLOOR
    at L_FLOOR, as core.geometry.turn_model.ends_dl takes them); ``layout``: :func:`_layout` of
    ``dep``, where the caller keeps it."""
    K = dep.size
    sg0, sg1, sd, q0, q1, perm, i0, i1, idp = _layout(dep) if layout is None else layout
    lj = np.maximum(lf, L_FLOOR)
    df = d_of_l(table, lj)  # the free turns (at L_FLOOR at least)
    dc = np.mod((B - sg0 * df[0] - sg1 * df[1]) * sd, TWO_PI)
    dc = np.where(dc > TWO_PI - 1e-12, 0.0, dc)  # a round-off wrap of a turn of 0
    allt = np.concatenate((df[0], df[1], dc))
    e = np.exp(0.5j * allt)
    ch, dch = table.chord_cs(allt, e.real, e.imag)  # one table lookup for all three
    Eall = ch * e
    Sall = (dch + 0.5j * ch) * e  # dE/dd
    g = dd_dl(table, lj)  # (2, K)
    # rows d1, d2, d3 gathered from (free 0, free 1, dependent); S: dE/dl free, dE/dd dependent
    d = allt.take(perm)
    E = Eall.take(perm)
    S = np.concatenate((Sall[: 2 * K] * g.ravel(), Sall[2 * K :])).take(perm)
    e1 = np.exp(1j * d[0])
    e12 = e1 * np.exp(-1j * d[1])
    z = E[0] + e1 * np.conj(E[1]) + e12 * E[2]
    # (rows laid end to end and reshaped: np.stack's values, without its per-call cost)
    own = np.concatenate((S[0], e1 * np.conj(S[1]), e12 * S[2]))  # the turns' own slopes
    rot = np.concatenate((1j * (z - E[0]), -1j * e12 * E[2], np.zeros(K, dtype=complex)))
    dz_dc = own.take(idp) + rot.take(idp)  # dz/dd of the dependent turn
    Ja = own.take(i0) + g[0] * (rot.take(i0) - q0 * dz_dc)
    Jb = own.take(i1) + g[1] * (rot.take(i1) - q1 * dz_dc)
    return d, z, Ja, Jb


def solve_lengths(
    table: PoseTable,
    Q: np.ndarray,
    B: np.ndarray,
    lf: ArrayLike,
    dep: np.ndarray,
    scale: np.ndarray,
    box: float | None = None,
    iters: int = ITERS,
) -> tuple[np.ndarray, np.ndarray]:
    """Damped 2-D Newton in the lengths ``lf`` (2, K) of the free turns of each seed (the turns
    other than ``dep``, in order), unmirrored L R L targets Q, heading sums B, scales.

    A step is at most MAX_STEP long and the free lengths stay in [0, box] (E is smooth in l, also
    at l = 0, so a root next to 0 is reached from there).  A seed stops once its residual is below
    DONE times its scale, at a fixed point or a cycle of two iterates, or when a turn leaves
    ``box`` (normalised length: dropped); after PRUNE_AFTER steps, seeds above PRUNE_RESIDUAL are
    dropped, and later ones that stall (STALL).  Returns (turns d
    (3, K), ok: kept, within the box and within ROOT_TOL times its scale of its target).
    """
    lf = np.array(lf, dtype=float)
    K = dep.size
    kept = np.ones(K, dtype=bool)
    act = np.arange(K)
    top = np.inf if box is None else box
    before = np.full((2, K), np.nan)  # each seed's iterate before the current one
    last = np.full(K, np.inf)  # and its residual there
    d_box = np.inf if box is None else float(d_of_l(table, box))  # (turn_length is monotone)
    layout = _layout(dep)
    with np.errstate(divide="ignore", invalid="ignore"):  # (once, not per step: its cost)
        for it in range(iters):
            if act.size == 0:
                break
            if layout[0].size != act.size:  # (act only loses seeds)
                layout = _layout(dep[act])
            d, z, Ja, Jb = _ends(table, dep[act], lf[:, act], B[act], layout)
            F = z - Q[act]
            aF = np.abs(F)
            last_now = aF
            sa = scale[act]
            above = d > d_box
            out = above[0] | above[1] | above[2]
            kept[act[out]] = False
            if it >= PRUNE_AFTER:
                # far from a root, or (later) no longer closing in: not converging to one (a seed
                # within ROOT_TOL of its target has converged: it stops and is kept)
                far = ~(aF < PRUNE_RESIDUAL * sa) if it == PRUNE_AFTER else ~(aF < STALL * last[act])
                kept[act[far & ~(aF <= ROOT_TOL * sa)]] = False
                out |= far
            det = Ja.real * Jb.imag - Jb.real * Ja.imag
            s1 = -(Jb.imag * F.real - Jb.real * F.imag) / det
            s2 = -(-Ja.imag * F.real + Ja.real * F.imag) / det
            norm = np.hypot(s1, s2)
            good = np.isfinite(norm) & ~out & ~(aF < DONE * sa)
            c = np.where(norm > MAX_STEP, MAX_STEP / np.where(good, norm, 1.0), 1.0)
            old = lf[:, act]
            step = np.concatenate((s1, s2)).reshape(2, -1)
            new = np.where(good, np.minimum(np.maximum(old + c * step, 0.0), top), old)
            lf[:, act] = new
            # a fixed point, or a cycle of two iterates (pinned against l = 0, say): no later step helps
            was = before[:, act]
            moved = ((new[0] != old[0]) | (new[1] != old[1])) & ((new[0] != was[0]) | (new[1] != was[1]))
            before[:, act] = old
            last[act] = last_now
            act = act[good & moved]
    d, z, _, _ = _ends(table, dep, lf, B)
    ok = kept & (np.abs(z - Q) <= ROOT_TOL * scale) & ~np.any(d > d_box, axis=0)
    return d, ok


def three_small(
    table: PoseTable, Q: ArrayLike, B: ArrayLike, scale: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Roots of the sss pattern: [(target, d1, d2, d3)] from the box's seeds and :func:`solve_lengths`
    (core.words.ccc_words.ccc_roots checks every root again, with the others, on core.planners.near.ccc_pos)."""
    Q = np.asarray(Q, dtype=complex)
    B = np.asarray(B, dtype=float)
    t, lengths = _seeds(table, Q, B, scale)
    if t.size == 0:
        return []
    # seeds of one target within one cell of each other in all three turns (from two charts) are
    # one seed: Newton takes the same chart from both
    cell = np.floor(lengths / _box(table)["h"]).astype(np.int64)
    _, first = np.unique(np.vstack((t, cell)), axis=1, return_index=True)
    first = np.sort(first)
    t, lengths = t[first], lengths[:, first]
    # the longest turn at the seed is the dependent one: it is not tiny unless all three are
    dep = np.argmax(d_of_l(table, lengths), axis=0)
    lf = np.take_along_axis(lengths, _FREE[dep].T, axis=0)
    with np.errstate(all="ignore"):
        d, ok = solve_lengths(table, Q[t], B[t], lf, dep, scale[t], box=BOX_LENGTH * table.L1)
    return [(t[ok], d[0, ok], d[1, ok], d[2, ok])]
