"""Samples and guidance of the planned items of a POST /plan/batch, with array operations.

What POST /plan does for one path (``service.routes.plan.build_answer``:
``sample_positions``, ``Path.sample``, ``comfort_speed``, ``guidance``,
``cost_terms``) done for all rows of a chunk at once: sample positions of every
row (its ``sampling``: a count, evenly spaced, or a step), every sample located in
its row's segment table by comparison with the row's segment starts, lines and
arcs in closed form, transition samples by Gauss-Legendre from the start of
their quadrature panel (the panel tables of :func:`core.geometry.path._panel_tables`, the same
rule's sums, once per distinct rise: a rise of a heading change up to SERIES_PANEL_BETA by the
power series of the rule's edge moments, equal to its sums to about 1e-15 of its length), as
:meth:`core.geometry.path.Path.sample`.  The limits
are today's, with their messages: ``sampling.count`` past max_samples,
``sampling.step`` giving more than max_samples, and the batch's total of
max_samples samples (an item past it gets a per-item ``limit_exceeded`` naming
``sampling``), counted in the order the items are planned.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from smoothpath.core.batch_answer import TRANSITION, BatchAnswer, moment_series
from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.path import (
    MIN_UNIFORM_PANELS,
    PANEL_GRADED_LEVELS,
    PANEL_NODES,
    PANEL_TURN,
    SAMPLE_NODES,
    _shape_derivs,
)
from smoothpath.core.guidance import shape_integrals
from smoothpath.core.shapes.quadrature import gauss_legendre

from .errors import LimitExceeded, step_too_fine
from .schemas import DEFAULT_SAMPLE_COUNT

if TYPE_CHECKING:
    from smoothpath.core.geometry.pose_table import HeadingTable, PoseTable

    from .batch_columns import ItemColumns
    from .batch_planned import Planned

__all__ = ["sample_rows", "merge_samples", "SAMPLE_KEYS", "GUIDANCE_KEYS"]

#: Rises whose heading change beta = |a| L is at most this (rad) get their panel tables from the
#: power series of :func:`_rise_cums` (its terms (beta / 4)^m / m! at most 1: no cancellation);
#: the others by a cos and sin at every node.
SERIES_PANEL_BETA = 4.0

SAMPLE_KEYS = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
GUIDANCE_KEYS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")
_ROW_KEYS = ("speed", "duration", "cost_lateral_accel_squared", "cost_lateral_jerk_squared", "cost_turn_rate_squared")


def _distinct(*columns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first, inverse) of the distinct rows of equal-length float64 ``columns``, compared bit for
    bit: ``first`` the index of one occurrence of each, ``inverse`` the distinct row of each."""
    rows = np.ascontiguousarray(np.stack(columns, axis=1))
    if not rows.shape[0]:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    return first, inverse.ravel()


@dataclass
class PanelTables:
    """The panel tables of many transitions, flat: table j's panel edges (m, from the transition's
    start) are ``edge[start[j]:start[j + 1]]``, the cumulative displacements there (complex, in
    the transition's own frame) ``cum[...]`` likewise, and its edges on [0, 1] are
    ``edges01[rule[j]]`` (one array per panel count)."""

    start: np.ndarray
    edge: np.ndarray
    cum: np.ndarray
    rule: np.ndarray
    edges01: list[np.ndarray]


def panel_tables(heading_table: HeadingTable, k0: np.ndarray, k1: np.ndarray, L: np.ndarray) -> PanelTables:
    """The panel tables of :func:`core.geometry.path._panel_tables` for transitions k0 -> k1 over L
    (1/m, 1/m, m; arrays; the same rule and operations), every rise 0 -> |a| over L integrated once
    for all the transitions it gives, all rises of one panel count in one array operation.

    The mirror image of a rise 0 -> a is the rise 0 -> -a (the conjugate displacements), and
    with h(v) + h(1 - v) = 1 (the tanh-tan bump is point-symmetric) the fall a -> 0 over L is
    the rise 0 -> a run backwards and mirrored: its displacement at u is
    ``exp(i a L / 2) conj(Z(L) - Z(L - u))``, Z the rise's.  The panel edges of the rule are
    symmetric (e_j + e_{N-j} = 1 exactly, :func:`core.shapes.quadrature.panel_edges`) and the
    same for a rise and its fall (their panel count depends on (|k0| + |k1|) L), so the fall's
    cumulative displacements at its edges are the rise's, reversed: the same integrals, to
    rounding.  Transitions between two non-zero curvatures (dips and reversals of near words)
    are integrated directly.
    """
    T = L.size
    rise = (k0 == 0.0) & (k1 != 0.0)
    fall = (k1 == 0.0) & (k0 != 0.0)
    other = ~(rise | fall)
    a = np.where(rise, k1, k0)  # the signed peak of a rise or fall
    # the integrals: |a| rises (one per distinct (|a|, L)), and the others as they are
    ik0 = np.where(other, k0, 0.0)
    ik1 = np.where(other, k1, np.abs(a))
    first, which = _distinct(ik0, ik1, L)
    uk0, uk1, uL = ik0[first], ik1[first], L[first]
    n_uniform = np.maximum(MIN_UNIFORM_PANELS, np.ceil((np.abs(uk0) + np.abs(uk1)) * uL / PANEL_TURN)).astype(np.int64)
    rules = np.unique(n_uniform)
    edges01 = []
    u_rule = np.searchsorted(rules, n_uniform)
    u_cum: list = [None] * rules.size
    for r, n in enumerate(rules.tolist()):
        e01, v, w, H = heading_table.at_nodes(n, PANEL_GRADED_LEVELS, PANEL_NODES)
        edges01.append(e01)
        sel = np.nonzero(u_rule == r)[0]
        cum = np.zeros((sel.size, v.shape[0] + 1), dtype=complex)
        beta = (uk1[sel] - uk0[sel]) * uL[sel]
        series = (uk0[sel] == 0.0) & (beta <= SERIES_PANEL_BETA)  # rises of a small heading change
        if series.any():
            cum[series] = _rise_cums(
                heading_table.edge_moments(n, PANEL_GRADED_LEVELS, PANEL_NODES), beta[series], uL[sel[series]]
            )
        rest = np.nonzero(~series)[0]
        if rest.size:
            sr = sel[rest]
            Lr = uL[sr]
            k0L, DL, Lc = (uk0[sr] * Lr)[:, None, None], ((uk1[sr] - uk0[sr]) * Lr)[:, None, None], Lr[:, None, None]
            phase = DL * H if not uk0[sr].any() else k0L * v + DL * H  # rises: k0 L v is 0
            wL = w * Lc
            # exp(i phase) (w L) as its real and imaginary parts (cos and sin: exp's bits), summed apart
            part = np.zeros((rest.size, v.shape[0] + 1), dtype=complex)
            part.real[:, 1:] = np.cumsum((np.cos(phase) * wL).sum(axis=2), axis=1)
            part.imag[:, 1:] = np.cumsum((np.sin(phase) * wL).sum(axis=2), axis=1)
            cum[rest] = part
        u_cum[r] = (sel, cum)
    # every transition's table, grouped by rule
    rule = u_rule[which]
    sizes = np.array([e.size for e in edges01], dtype=np.int64)[rule]
    start = np.zeros(T + 1, dtype=np.int64)
    np.cumsum(sizes, out=start[1:])
    edge = np.empty(int(start[-1]))
    cum = np.empty(int(start[-1]), dtype=complex)
    for r in range(rules.size):
        mine = np.nonzero(rule == r)[0]
        if not mine.size:
            continue
        sel, table = u_cum[r]
        row = np.searchsorted(sel, which[mine])  # sel is sorted: the row of each
        C = table[row]
        neg = (a[mine] < 0.0) & ~other[mine]
        C = np.where(neg[:, None], np.conj(C), C)
        f = fall[mine]
        if f.any():
            phi = 0.5 * a[mine][f] * L[mine][f]
            C[f] = (np.cos(phi) + 1j * np.sin(phi))[:, None] * np.conj(C[f][:, -1:] - C[f][:, ::-1])
        E = edges01[r].size
        flat = (start[mine][:, None] + np.arange(E)).reshape(-1)
        cum[flat] = C.reshape(-1)
        edge[flat] = (edges01[r] * L[mine][:, None]).reshape(-1)
    return PanelTables(start=start, edge=edge, cum=cum, rule=rule, edges01=edges01)


def _rise_cums(moments: np.ndarray, beta: np.ndarray, L: np.ndarray) -> np.ndarray:
    """The cumulative displacements at the panel edges of rises 0 -> a over L with heading
    changes ``beta`` = |a| L <= SERIES_PANEL_BETA: L exp(i beta / 4) sum_m (i beta)^m / m! S_m,
    S the rule's edge moments of H - 1/4 (core.geometry.pose_table.HeadingTable.edge_moments),
    summed by core.batch_answer.moment_series: the rule's sums of exp(i beta H) w, expanded,
    without a cos or sin per node."""
    return moment_series(moments, beta, L)


def _left_aligned(mask: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """Offsets and the flat (row-major) values of the masked cells of each array."""
    counts = mask.sum(axis=1)
    off = np.zeros(mask.shape[0] + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    return off, counts, [a[mask] for a in arrays]


def sample_rows(
    ans: BatchAnswer,
    rows: np.ndarray,
    idx: np.ndarray,
    cols: ItemColumns,
    table: PoseTable,
    samples_left: list[int],
    max_samples: int,
) -> tuple[dict[str, np.ndarray], dict[int, LimitExceeded | InvalidInput]]:
    """Samples and guidance of rows ``rows`` of ``ans`` (a core.batch_answer.BatchAnswer of the
    items ``idx``).  Returns (dict of flat arrays with "offsets" and per-row arrays, refused)
    where refused maps a row of ``ans`` to its LimitExceeded / InvalidInput; the returned arrays
    hold the rows not refused, in order.  ``samples_left`` ([int]) is the batch's budget."""
    items = idx[rows]
    length = ans.length[rows]
    step = cols.step[items]
    count = cols.count[items]
    has_step = np.isfinite(step)
    count = np.where(~has_step & (count < 0), DEFAULT_SAMPLE_COUNT, count)
    refused: dict[int, LimitExceeded | InvalidInput] = {}
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        n_floor = np.where(has_step, np.floor(length / np.where(has_step, step, 1.0)), 0.0)
        over_step = has_step & (length / np.where(has_step, step, 1.0) + 2 > max_samples)
    for r in np.nonzero(~has_step & (count > max_samples))[0].tolist():
        refused[int(rows[r])] = LimitExceeded(
            "sampling.count", f"must be at most {max_samples} (the server's max_samples)"
        )
    for r in np.nonzero(over_step)[0].tolist():
        L = float(length[r])
        refused[int(rows[r])] = step_too_fine(L, L / max(max_samples - 2, 1), max_samples)
    ok = np.array([int(r) not in refused for r in rows.tolist()], dtype=bool)
    n_floor = np.where(ok, n_floor, 0.0).astype(np.int64)
    s_last = step * n_floor
    extra = has_step & (length - s_last > 1e-9 * np.where(has_step, step, 1.0))
    ns = np.where(length <= 0.0, 1, np.where(has_step, n_floor + 1 + extra, np.where(count <= 1, 1, count)))
    ns = np.where(ok, ns, 0).astype(np.int64)
    for r in np.nonzero(ok)[0].tolist():  # the batch's total, in planning order
        n = int(ns[r])
        if n > samples_left[0]:
            refused[int(rows[r])] = LimitExceeded(
                "sampling",
                (
                    f"the batch answer would hold more than the server's max_samples "
                    f"({max_samples}) samples in total at this item ({n} samples, "
                    f"{samples_left[0]} left); ask for fewer samples per item, fewer items, "
                    'or "samples": false'
                ),
            )
            ok[r] = False
            ns[r] = 0
        else:
            samples_left[0] -= n
    keep = np.nonzero(ok)[0]
    rows_k = rows[keep]
    out = _sample(ans, rows_k, length[keep], has_step[keep], step[keep], count[keep], ns[keep], extra[keep], table)
    # guidance (core.guidance: comfort_speed, guidance, cost_terms)
    it = items[keep]
    speed = cols.speed[it]
    acc, jerk = cols.max_lateral_accel[it], cols.max_lateral_jerk[it]
    kmax = ans.checks["max_abs_curvature"][rows_k]
    rate = ans.checks["max_abs_curvature_rate"][rows_k]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v = speed.copy()
        a_ok = np.isfinite(acc) & (kmax > 0)
        v = np.where(a_ok, np.minimum(v, np.sqrt(np.where(a_ok, acc / np.where(kmax > 0, kmax, 1.0), 1.0))), v)
        j_ok = np.isfinite(jerk) & (rate > 0)
        v = np.where(j_ok, np.minimum(v, (np.where(j_ok, jerk / np.where(rate > 0, rate, 1.0), 1.0)) ** (1.0 / 3.0)), v)
        off = out["offsets"]
        vs = np.repeat(v, np.diff(off))
        k = out["curvature"]
        out["t"] = out["s"] / vs
        out["turn_rate"] = vs * k
        out["lateral_accel"] = vs * vs * k
        out["lateral_jerk"] = vs**3 * out["curvature_rate"]
        ik2, ikp2 = _cost_integrals(ans, rows_k, table)
        out["speed"] = v
        out["duration"] = length[keep] / v
        out["cost_lateral_accel_squared"] = v**3 * ik2
        out["cost_lateral_jerk_squared"] = v**5 * ikp2
        out["cost_turn_rate_squared"] = v * ik2
    # a non-finite guidance number comes from an extreme speed (service.routes.plan._check_guidance)
    bad = ~np.isfinite(np.stack([out[key] for key in _ROW_KEYS])).all(axis=0)
    r_of = np.repeat(np.arange(off.size - 1), np.diff(off))
    for key in GUIDANCE_KEYS:
        fin = np.isfinite(out[key])
        if not fin.all():
            bad[np.unique(r_of[~fin])] = True
    if bad.any():
        drop = []
        for r in np.nonzero(bad)[0].tolist():
            field = "comfort" if v[r] < speed[r] else "speed"
            L = float(length[keep][r])
            refused[int(rows_k[r])] = InvalidInput(
                field,
                (
                    f"gives a guidance speed of {v[r]:.3g} m/s, at which the time law of this {L:.6g} m path "
                    "overflows float64 (its travel time or a cost term is not finite); ask for a higher speed"
                    + (" or looser comfort limits" if field == "comfort" else "")
                ),
            )
            drop.append(r)
        out = _drop_rows(out, np.array(drop))
    return out, refused


def _drop_rows(out: dict[str, np.ndarray], drop: np.ndarray) -> dict[str, np.ndarray]:
    off = out["offsets"]
    m = off.size - 1
    keep = np.setdiff1d(np.arange(m), drop)
    counts = np.diff(off)[keep]
    sel = (
        np.concatenate([np.arange(off[r], off[r + 1]) for r in keep.tolist()])
        if keep.size
        else np.zeros(0, dtype=np.int64)
    )
    new = {"offsets": np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)}
    for key, val in out.items():
        if key == "offsets":
            continue
        new[key] = val[keep] if key in _ROW_KEYS else val[sel]
    return new


def _cost_integrals(ans: BatchAnswer, rows: np.ndarray, table: PoseTable) -> tuple[np.ndarray, np.ndarray]:
    """Per row: int k^2 ds and int k'^2 ds, segment after segment (core.guidance.cost_terms)."""
    mask = ans.seg_mask[rows]
    L = ans.seg_length[rows]
    k0 = ans.seg_k0[rows]
    D = ans.seg_k1[rows] - k0
    tr = mask & (ans.seg_kind[rows] == TRANSITION)
    I2, J = shape_integrals(table.heading.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(tr, L * (k0 * k0 + k0 * D + D * D * I2), np.where(mask, k0 * k0 * L, 0.0))
        b = np.where(tr, D * D * J / np.where(tr, L, 1.0), 0.0)
    return np.cumsum(a, axis=1)[:, -1], np.cumsum(b, axis=1)[:, -1]


def _sample(
    ans: BatchAnswer,
    rows: np.ndarray,
    length: np.ndarray,
    has_step: np.ndarray,
    step: np.ndarray,
    count: np.ndarray,
    ns: np.ndarray,
    extra: np.ndarray,
    table: PoseTable,
) -> dict[str, np.ndarray]:
    m = rows.size
    off = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(ns, out=off[1:])
    M = int(off[-1])
    r_of = np.repeat(np.arange(m), ns)
    j = np.arange(M) - off[:-1][r_of]
    # positions: core.geometry.path.sample_positions (np.linspace's operations for counts)
    Lr = length[r_of]
    with np.errstate(divide="ignore", invalid="ignore"):
        by_count = j * (Lr / np.where(count[r_of] > 1, count[r_of] - 1, 1))
    s = np.where(has_step[r_of], step[r_of] * j, by_count)
    # the last sample is at the end (np.linspace's last, or sample_positions' appended or moved
    # one), except for a single sample by count (at 0) and a path of length 0 (one sample at 0)
    ends = np.nonzero((ns > 0) & (length > 0.0) & (has_step | (count > 1)))[0]
    s[off[1:][ends] - 1] = length[ends]
    s = np.where(length[r_of] <= 0.0, 0.0, s)
    out = {"offsets": off, "s": s}
    # every row's segments left-aligned, their start poses as core.geometry.path.Path accumulates them
    mask = ans.seg_mask[rows]
    kind = ans.seg_kind[rows]
    soff, counts, (f_s0, f_L, f_k0, f_k1, f_kind) = _left_aligned(
        mask, ans.seg_s0[rows], ans.seg_length[rows], ans.seg_k0[rows], ans.seg_k1[rows], kind
    )
    f_dz = ans.seg_dz[rows][mask] if ans.seg_dz is not None else np.full(f_L.size, np.nan + 0j)
    f_tr = f_kind == TRANSITION
    # panel tables: every distinct transition with a sample in it or without a closed-form displacement
    heading_table = table.heading
    # the flat segment of each sample: the last of its row starting at or before it (as
    # Path.sample's searchsorted, side right), by one search on (row, s) keys, which complex
    # numbers order lexicographically (real part, then imaginary), exactly
    rowseg = np.repeat(np.arange(m), counts)
    keys = rowseg + 1j * f_s0
    g = np.searchsorted(keys, r_of + 1j * s, side="right") - 1
    has = counts[r_of] > 0
    g = np.where(has, g, 0)
    need = np.zeros(f_L.size, dtype=bool)
    if f_L.size:
        need[g[has & f_tr[np.minimum(g, f_L.size - 1)]]] = True
    need |= f_tr & np.isnan(f_dz.real)
    # one table per distinct (k0, k1, L); tab_id: the table of each flat segment that has one
    tab_id = np.full(f_L.size, -1, dtype=np.int64)
    tabs = None
    ti = np.nonzero(need)[0]
    if ti.size:
        first, ids = _distinct(f_k0[ti], f_k1[ti], f_L[ti])
        tabs = panel_tables(heading_table, f_k0[ti[first]], f_k1[ti[first]], f_L[ti[first]])
        tab_id[ti] = ids
        open_ = np.isnan(f_dz[ti].real)
        if open_.any():
            f_dz[ti[open_]] = tabs.cum[tabs.start[ids[open_] + 1] - 1]
    # start poses of every segment (Path.__init__'s running sums, slot after slot)
    z0 = np.zeros(f_L.size, dtype=complex)
    th0 = np.zeros(f_L.size)
    # cos and sin of each segment's start heading, kept for its samples (the same bits as taken
    # of each sample's copy of it)
    cos0, sin0 = np.ones(f_L.size), np.zeros(f_L.size)
    assert ans.start is not None, "the batch's answer holds the start poses"
    starts = ans.start[rows]
    z = starts[:, 0] + 1j * starts[:, 1]
    th = starts[:, 2].copy()
    for slot in range(int(counts.max()) if m else 0):
        live = np.nonzero(counts > slot)[0]
        t = soff[live] + slot
        z0[t] = z[live]
        th0[t] = th[live]
        k0, L, k1, tr = f_k0[t], f_L[t], f_k1[t], f_tr[t]
        cs, sn = np.cos(th[live]), np.sin(th[live])
        cos0[t], sin0[t] = cs, sn
        x = k0 * L
        with np.errstate(divide="ignore", invalid="ignore"):
            rr = np.where(k0 != 0.0, 1.0 / k0, 0.0)
        a = np.where(k0 == 0.0, L, np.sin(x) * rr)
        b = np.where(k0 == 0.0, 0.0, (2.0 * np.sin(0.5 * x) ** 2) * rr)
        step_arc = (a * cs - b * sn) + 1j * (a * sn + b * cs)
        dz = np.where(tr, np.where(tr, f_dz[t], 0j) * (cs + 1j * sn), step_arc)
        z[live] = z[live] + dz
        th[live] = th[live] + np.where(tr, 0.5 * (k0 + k1) * L, k0 * L)
    # lines and arcs in closed form (core.geometry.path.Path._sample_into)
    res = np.zeros((6, M))
    u = s - f_s0[g] if f_L.size else np.zeros(M)
    k0 = f_k0[g] if f_L.size else np.zeros(M)
    x = k0 * u
    with np.errstate(divide="ignore", invalid="ignore"):
        R = np.where(k0 != 0.0, 1.0 / k0, 0.0)
    ZF = np.where(k0 == 0.0, 1.0, 0.0)
    a = np.sin(x) * R + ZF * u
    b = np.square(np.sin(0.5 * x)) * (2.0 * R)
    c = cos0[g] if f_L.size else np.ones(M)
    sn = sin0[g] if f_L.size else np.zeros(M)
    zg = z0[g] if f_L.size else np.zeros(M, dtype=complex)
    res[0] = zg.real + (a * c - b * sn)
    res[1] = zg.imag + (a * sn + b * c)
    res[2] = (th0[g] if f_L.size else 0.0) + x
    res[3] = k0
    # transition samples
    ts = np.nonzero(has & f_tr[g])[0] if f_L.size else np.zeros(0, dtype=np.int64)
    if ts.size:
        assert tabs is not None, "a transition with a sample has its panel table (need)"
        gt = g[ts]
        q = tab_id[gt]
        L = f_L[gt]
        kk0 = f_k0[gt]
        D = f_k1[gt] - kk0
        DL = D * L
        uu = u[ts]
        v = uu / L
        # the panel of each sample: search its transition's edges (on [0, 1]; one rule per panel count)
        jp = np.empty(ts.size, dtype=np.int64)
        rule = tabs.rule[q]
        for r, e01 in enumerate(tabs.edges01):
            sel = np.nonzero(rule == r)[0]
            if sel.size:
                jp[sel] = e01[1:].searchsorted(v[sel], side="right")
        pj = tabs.start[q] + jp
        edge, cum = tabs.edge, tabs.cum
        a0 = edge[pj]
        h = uu - a0
        xg, wg = gauss_legendre(SAMPLE_NODES)
        nodes = a0[:, None] + h[:, None] * xg
        vv = np.empty((ts.size, SAMPLE_NODES + 1))
        np.divide(nodes, L[:, None], out=vv[:, :SAMPLE_NODES])
        vv[:, SAMPLE_NODES] = v
        H = heading_table(vv)
        phi = kk0[:, None] * nodes + DL[:, None] * H[:, :SAMPLE_NODES]
        part = (np.exp(1j * phi) * wg).sum(axis=1) * h
        rot = cos0[gt] + 1j * sin0[gt]
        zz = z0[gt] + (cum[pj] + part) * rot
        res[0, ts] = zz.real
        res[1, ts] = zz.imag
        res[2, ts] = th0[gt] + (kk0 * uu + DL * H[:, SAMPLE_NODES])
        h0, h1, h2 = _shape_derivs(heading_table.shape, v)
        res[3, ts] = kk0 + D * h0
        res[4, ts] = (D / L) * h1
        res[5, ts] = (D / L**2) * h2
    # rows without segments (goal = start): the start pose
    none = ~has
    if none.any():
        st = starts[r_of[none]]
        res[0, none], res[1, none], res[2, none] = st[:, 0], st[:, 1], st[:, 2]
        res[3:, none] = 0.0
    for key, row in zip(SAMPLE_KEYS[1:], res):
        out[key] = row
    return out


def merge_samples(planned: Planned, parts: list[dict[str, np.ndarray]], order: np.ndarray) -> None:
    """Put the samples and guidance of the chunks (``parts``, in chunk order) into ``planned``,
    whose rows are the chunks' rows reordered by ``order``."""
    if len(parts) == 1 and bool((order == np.arange(order.size)).all()):  # one chunk, in item order
        (part,) = parts
        planned.sample_offsets = part["offsets"]
        planned.samples = {key: part[key] for key in SAMPLE_KEYS}
        planned.guidance = {key: part[key] for key in GUIDANCE_KEYS + _ROW_KEYS}
        return
    offs = [p["offsets"] for p in parts]
    counts = np.concatenate([np.diff(o) for o in offs])
    starts = np.concatenate([o[:-1] + base for o, base in zip(offs, np.cumsum([0] + [int(o[-1]) for o in offs[:-1]]))])
    counts_o = counts[order]
    starts_o = starts[order]
    off = np.zeros(order.size + 1, dtype=np.int64)
    np.cumsum(counts_o, out=off[1:])
    r = np.repeat(np.arange(order.size), counts_o)
    sel = starts_o[r] + (np.arange(int(off[-1])) - off[:-1][r])
    flat = {key: np.concatenate([p[key] for p in parts])[sel] for key in SAMPLE_KEYS + GUIDANCE_KEYS}
    per = {key: np.concatenate([p[key] for p in parts])[order] for key in _ROW_KEYS}
    planned.sample_offsets = off
    planned.samples = {key: flat[key] for key in SAMPLE_KEYS}
    planned.guidance = {**{key: flat[key] for key in GUIDANCE_KEYS}, **per}
