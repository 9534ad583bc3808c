"""Paths: a list of typed segments with cumulative start arc lengths.

A segment is a line (k = 0), an arc (constant k), a transition k0 -> k1 of
the tuned shape (``core.shapes.shape``) or a ramp k0 -> k1 with its ramp length
(``core.shapes.ramp_shape``; sampled by ``core.geometry.ramp_path``).  From the list alone k(s) is exact; poses
come from exact integration of each segment: closed forms for lines and arcs,
composite Gauss-Legendre quadrature for transitions -- never step-by-step
accumulation.

Evaluation is vectorised over samples *and* segments: one ``np.searchsorted``
on the start arc lengths ``s0`` gives every sample its segment, whose
parameters are gathered from a per-path table; lines and arcs are one closed
form for all samples, and all transition samples together are one batched
Gauss-Legendre integration from the start of their quadrature panel (panel
edges and cumulative panel displacements of every transition are held in one
global table, built once per path when it is first sampled).

:func:`reintegrate` recomputes the end pose from the segment list with the
shape's h(v) only (``core.shapes.quadrature``), independently of the interpolation
tables used to build and sample paths; the service reports its result as the
end error.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
import numpy.typing as npt

from ..shapes.quadrature import gauss_legendre, transition_endpose, transition_endposes
from ..shapes.ramp_quadrature import ramp_endposes
from ..shapes.ramp_shape import RampShape, ramp_accel
from ..shapes.shape import TanhTanShape
from .pose_table import HeadingTable
from .ramp_path import RampHeading, RampSampler, ramp_displacements

__all__ = [
    "Segment",
    "Path",
    "sample_positions",
    "reintegrate",
    "prefetch_endposes",
    "true_maxima",
    "segment_piece",
    "DEFAULT_SAMPLE_COUNT",
]

#: Number of samples when the caller gives neither a step nor a count.
DEFAULT_SAMPLE_COUNT = 200
#: Gauss-Legendre nodes from a panel start to a sample inside it: panels turn the
#: heading by at most 0.3 rad, where 8 nodes are exact to ~1e-20.
SAMPLE_NODES = 8
#: Samples evaluated together at most (larger requests go in blocks of this size).
SAMPLE_BLOCK = 2048
#: Heading change (rad) of one uniform panel of a transition at most, and the least
#: number of uniform panels (8 leave the samples of c = 10, whose h is peaked, at ~4e-12
#: of the length; 16 at rounding).
PANEL_TURN = 0.3
MIN_UNIFORM_PANELS = 16
#: Memos across paths of transition panel tables (sampling; per heading table) and
#: of transition end poses (reintegrate; per shape), keyed by exact (k0, k1, L):
#: entries per memo, and memos kept.
PANEL_CACHE_SIZE = 512
#: The composite rules of the position integrals of transitions: graded levels at each
#: end and Gauss-Legendre nodes per panel, of the sampler's panel tables (with at least
#: MIN_UNIFORM_PANELS uniform panels) and of reintegrate (at least CHECK_UNIFORM_PANELS).
#: Fewer than the reference rule of core.shapes.quadrature (32 uniform panels, 14 levels, 16 nodes),
#: which also integrates h for H:
#: for the position alone, with H given at the nodes, these agree with a much finer rule to
#: rounding for every c in [0.2, 10] (measured: 2-3e-16 times the length from 2 levels on,
#: 7e-12 with none; asserted in tests/core/test_path_sampling.py).  The sampler's 12 nodes per
#: panel give its samples to 4e-16 of the length of those of 16 nodes (400 transitions: rises,
#: falls, reversals and partial ones, c from 0.2 to 10, up to 50 turning radii long; 10 nodes
#: 3e-15, 8 nodes 8e-13).  For the transition of a small turn: 288 nodes for the sampler and
#: 288 for reintegrate, against 960.
PANEL_GRADED_LEVELS = 4
PANEL_NODES = 12
CHECK_GRADED_LEVELS = 4
CHECK_NODES = 12
CHECK_UNIFORM_PANELS = 16
_CHECK_RULE = (CHECK_GRADED_LEVELS, CHECK_NODES, CHECK_UNIFORM_PANELS)
#: Up to this many transitions to integrate, reintegrate takes them one at a time (the
#: batched call gives the same bits, with more fixed cost).
FEW_ENDPOSES = 3
PANEL_OWNERS = 8
PANEL_CACHE_MAX_PANELS = 1024  # longer transitions are not kept
ENDPOSE_CACHE_SIZE = 4096
ENDPOSE_SHAPES = 32


@dataclass(frozen=True, slots=True)
class Segment:
    """One piece of a path. Lengths in m, curvatures in 1/m; ``c`` for transitions and ramps,
    ``ramp_length`` (m, 0 for the clothoid) for ramps."""

    kind: str  # "line" | "arc" | "transition" | "ramp"
    s0: float  # arc length at the segment start (m)
    length: float  # m
    curvature_start: float  # 1/m
    curvature_end: float  # 1/m
    c: float | None = None
    ramp_length: float | None = None


_new_segment = Segment.__new__
_set = object.__setattr__


def _segment(kind, s0, length, k0, k1, c, ramp=None):
    """A Segment without the dataclass __init__ (same fields, same values)."""
    g = _new_segment(Segment)
    _set(g, "kind", kind)
    _set(g, "s0", s0)
    _set(g, "length", length)
    _set(g, "curvature_start", k0)
    _set(g, "curvature_end", k1)
    _set(g, "c", c)
    _set(g, "ramp_length", ramp)
    return g


def segment_piece(g: Segment) -> tuple:
    """The piece (kind, length, k0, k1[, dz, r]) that gives segment ``g`` again in a Path."""
    if g.kind == "ramp":
        return (g.kind, g.length, g.curvature_start, g.curvature_end, None, g.ramp_length)
    return (g.kind, g.length, g.curvature_start, g.curvature_end)


def _arc_step(k: float, L: float, th: float) -> complex:
    """Displacement (complex) after arc length L on curvature k from heading th.

    Plain-Python closed form, the same floating-point operations as the
    vectorised form in :meth:`Path.sample` (sin(kL)/k, 2 sin^2(kL/2)/k, each as
    a product with 1/k, rotated by the heading).
    """
    c, s = math.cos(th), math.sin(th)
    if k == 0.0:
        return complex(L * c, L * s)
    x = k * L
    r = 1.0 / k
    a = math.sin(x) * r
    b = (2.0 * math.sin(0.5 * x) ** 2) * r
    return complex(a * c - b * s, a * s + b * c)


# -- panel tables of transitions ----------------------------------------------------------


def _memo(store: dict, owner: Hashable, owners: int, size: int) -> dict:
    """The memo of ``owner`` in ``store`` (owner -> {inputs: result}), bounded.

    A memo holds results of a pure function of the owner and exact inputs, so
    it never changes a result.  A full memo, or a store with too many owners, is
    simply cleared (plain dict operations, atomic under the GIL: safe in the
    service's thread pool).
    """
    memo = store.get(owner)
    if memo is None:
        if len(store) >= owners:
            store.clear()
        memo = store.setdefault(owner, {})
    elif len(memo) >= size:
        memo.clear()
    return memo


#: heading table -> {(k0, k1, L): panel tables} (sampling).
_PANELS: dict = {}
#: shape -> {(k0, k1, L): end pose} (reintegrate).
_ENDPOSES: dict = {}


def _uniform_panels(k0: float, k1: float, L: float) -> int:
    return max(MIN_UNIFORM_PANELS, int(math.ceil((abs(k0) + abs(k1)) * L / PANEL_TURN)))


def _panel_tables(
    heading_table: HeadingTable, params: Sequence[tuple[float, float, float]]
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Panel tables of transitions ``params`` = [(k0, k1, L), ...] (1/m, 1/m, m).

    Returns, per transition, ``(edges01, edges, cum)``: the panel edges on
    [0, 1] and in m, and the cumulative displacement (complex, the transition's
    own frame) at every edge, by the 16-node composite rule of
    ``HeadingTable.at_nodes``; transitions with the same panel count are
    integrated in one batch.
    """
    out: list = [None] * len(params)
    memo = _memo(_PANELS, heading_table, PANEL_OWNERS, PANEL_CACHE_SIZE)
    groups: dict[int, list[int]] = {}
    for t, key in enumerate(params):
        hit = memo.get(key)
        if hit is not None:
            out[t] = hit
        else:
            groups.setdefault(_uniform_panels(*key), []).append(t)
    for n, ts in groups.items():
        edges01, v, w, H = heading_table.at_nodes(n, PANEL_GRADED_LEVELS, PANEL_NODES)
        prm = np.array(
            [(params[t][0] * params[t][2], (params[t][1] - params[t][0]) * params[t][2], params[t][2]) for t in ts]
        )
        k0L, DL, L = prm[:, 0, None, None], prm[:, 1, None, None], prm[:, 2, None, None]
        vals = np.exp(1j * (k0L * v + DL * H)) * (w * L)
        cum = np.zeros((len(ts), v.shape[0] + 1), dtype=complex)
        np.cumsum(vals.sum(axis=2), axis=1, out=cum[:, 1:])
        edges = edges01 * L[:, :, 0]
        cum.setflags(write=False)
        edges.setflags(write=False)
        keep = n <= PANEL_CACHE_MAX_PANELS
        for r, t in enumerate(ts):
            out[t] = hit = (edges01, edges[r], cum[r])
            if keep:
                memo[params[t]] = hit
    return out


def _shape_derivs(shape: TanhTanShape, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h, dh/dv, d2h/dv2) of ``shape`` at ``v >= 0``: in one pass for the tanh-tan shape
    (:meth:`core.shapes.shape.TanhTanShape.h_derivs`); any other shape (a subclass too, which
    may override h) by its three methods."""
    if type(shape) is TanhTanShape:
        return shape.h_derivs(v)
    return shape.h(v), shape.dh(v), shape.d2h(v)


#: Rows of the per-segment gather tables (one column per segment; gathering columns
#: gives contiguous rows, so the arithmetic on the samples is on contiguous arrays).
#: ``_Sampler.seg``: start arc length, k0, 1/k0 and 2/k0 of arcs (0 for lines), 1 for
#: lines (and transitions) else 0, cos and sin of the start heading, start x, y,
#: heading, and 1 for transitions.  ``_Sampler.tr`` (transitions): k0, L, (k1 - k0) L,
#: k1 - k0, (k1 - k0)/L, (k1 - k0)/L^2, the panel-key offset 2i and the start heading.
_S0, _K0, _R, _R2, _ZF, _COS, _SIN, _X0, _Y0, _TH0, _TR = range(11)
_TK0, _TL, _TDL, _TD, _TDOL, _TDOL2, _TKEY, _TTH0 = range(8)


class _Sampler:
    """Per-path gather tables of :meth:`Path.sample` (built once, read-only): ``seg``
    and ``tr`` (one column per segment), start positions ``z0`` and rotations ``rot``
    (complex), and
    the global panel table of all transitions (sorted keys 2i + v of the panel edges
    without the first, the edges in m and the cumulative displacements there)."""

    __slots__ = ("s0", "seg", "any_tr", "tr", "z0", "rot", "key", "edge", "cum", "ramps", "ramp_mask")
    s0: np.ndarray
    seg: np.ndarray
    any_tr: bool
    tr: np.ndarray
    z0: np.ndarray
    rot: np.ndarray
    key: np.ndarray
    edge: np.ndarray
    cum: np.ndarray
    ramps: RampSampler | None
    ramp_mask: np.ndarray


class Path:
    """A path from a start pose through a list of segments.

    Parameters
    ----------
    pieces : list of (kind, length, k0, k1) or (kind, length, k0, k1, dz)
        Segments in order (m, 1/m); zero-length pieces are dropped.  ``dz``
        (complex, m) is a transition's end displacement in its own start frame
        when known in closed form; otherwise it is integrated here.  A ramp is
        ("ramp", length, k0, k1, dz or None, ramp length r in m).
    start : (x, y, heading)
        Start pose (m, m, rad).
    heading_table : HeadingTable, RampHeading or None
        H(v) of the transition shape (``core.geometry.pose_table``), or the ramp's tables
        (``core.geometry.ramp_path``); needed when any piece is a transition or a ramp.
    """

    def __init__(
        self,
        pieces: Iterable[Sequence],
        start: Sequence[float] = (0.0, 0.0, 0.0),
        heading_table: HeadingTable | RampHeading | None = None,
    ) -> None:
        self.heading_table = heading_table
        self.shape: TanhTanShape | RampShape | None
        self.shape = shape = heading_table.shape if heading_table is not None else None
        c = shape.c if shape is not None else None
        segs: list[Segment] = []
        s0: list[float] = []
        known: list[complex | None] = []
        s = 0.0
        unknown: list[int] = []  # transitions without a closed-form displacement
        ramps: list[int] = []  # ramps without one
        for piece in pieces:
            kind, length, k0, k1 = piece[:4]
            if length <= 0.0:
                continue
            length = float(length)
            if kind == "transition":
                kn = piece[4] if len(piece) > 4 else None
                if kn is None:
                    unknown.append(len(segs))
                segs.append(_segment(kind, s, length, float(k0), float(k1), c))
                known.append(kn)
            elif kind == "ramp":
                kn = piece[4]
                if kn is None:
                    ramps.append(len(segs))
                segs.append(_segment(kind, s, length, float(k0), float(k1), c, float(piece[5])))
                known.append(kn)
            else:
                segs.append(_segment(kind, s, length, float(k0), float(k1), None))
                known.append(None)
            s0.append(s)
            s += length
        self.segments = segs
        self.length = s
        self.start = tuple(float(v) for v in start)
        s0.append(s)
        self.s0 = np.array(s0)
        self._tables: dict[int, tuple] = {}
        self._sampler: _Sampler | None = None
        if unknown:
            tabs = _panel_tables(
                cast(HeadingTable, heading_table),
                [(segs[i].curvature_start, segs[i].curvature_end, segs[i].length) for i in unknown],
            )
            for i, tab in zip(unknown, tabs):
                self._tables[i] = tab
                known[i] = tab[2][-1]
        if ramps:
            ramp_heading = cast(RampHeading, heading_table)  # a path of ramps has the ramp's tables
            for i, dz in zip(ramps, ramp_displacements(ramp_heading, [_ramp_key(segs[i]) for i in ramps])):
                known[i] = dz
        # poses at segment starts (complex position, heading)
        z = complex(self.start[0], self.start[1])
        th = self.start[2]
        z0, th0 = [], []
        for g, kn in zip(segs, known):
            z0.append(z)
            th0.append(th)
            k0, L = g.curvature_start, g.length
            if g.kind == "transition" or g.kind == "ramp":
                z += complex(cast(complex, kn)) * complex(math.cos(th), math.sin(th))
                th += 0.5 * (k0 + g.curvature_end) * L
            else:
                z += _arc_step(k0, L, th)
                th += k0 * L
        self._z0, self._th0 = z0, th0
        self.end = (z.real, z.imag, th)

    def segment_start(self, i: int) -> tuple[float, float, float]:
        """Pose (x m, y m, heading rad) where segment ``i`` starts, in closed form (the end
        pose for ``i`` = the number of segments)."""
        if i >= len(self._z0):
            return self.end
        z = self._z0[i]
        return z.real, z.imag, self._th0[i]

    # -- sampling tables --------------------------------------------------------------
    def _build_sampler(self) -> _Sampler:
        """Gather table of every segment, and the panel table of every transition."""
        segs = self.segments
        th0, z0 = self._th0, self._z0
        rows, trs, rots, todo, ramps = [], [], [], [], []
        for i, g in enumerate(segs):
            k0 = g.curvature_start
            th = th0[i]
            z = z0[i]
            c, sn = math.cos(th), math.sin(th)
            if g.kind == "transition":
                L = g.length
                D = g.curvature_end - k0
                rows.append((g.s0, k0, 0.0, 0.0, 1.0, c, sn, z.real, z.imag, th, 1.0))
                trs.append((k0, L, D * L, D, D / L, D / L**2, 2.0 * i, th))
                rots.append(complex(c, sn))
                if i not in self._tables:
                    todo.append(i)
            elif g.kind == "ramp":  # sampled by core.ramp_path: a line row here, overwritten
                rows.append((g.s0, 0.0, 0.0, 0.0, 1.0, c, sn, z.real, z.imag, th, 0.0))
                trs.append((0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0 * i, th))
                rots.append(0j)
                ramps.append((i, k0, g.curvature_end, g.length, g.ramp_length, z, th))
            else:
                r = 1.0 / k0 if k0 != 0.0 else 0.0
                rows.append((g.s0, k0, r, 2.0 * r, 1.0 if k0 == 0.0 else 0.0, c, sn, z.real, z.imag, th, 0.0))
                trs.append((k0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0 * i, th))
                rots.append(0j)
        smp = _Sampler()
        smp.s0 = self.s0[1:-1]
        smp.seg = np.array(rows, dtype=float).T.copy()
        smp.ramps = RampSampler(cast(RampHeading, self.heading_table), ramps) if ramps else None
        if ramps:
            smp.ramp_mask = np.zeros(len(segs), dtype=bool)
            smp.ramp_mask[[r[0] for r in ramps]] = True
        smp.any_tr = bool(self._tables) or bool(todo)
        if smp.any_tr:
            if todo:
                tabs = _panel_tables(
                    cast(HeadingTable, self.heading_table),
                    [(segs[i].curvature_start, segs[i].curvature_end, segs[i].length) for i in todo],
                )
                for i, tab in zip(todo, tabs):
                    self._tables[i] = tab
            smp.tr = np.array(trs, dtype=float).T.copy()
            smp.z0 = np.array(z0, dtype=complex)
            smp.rot = np.array(rots, dtype=complex)
            tabs = [self._tables[i] for i in sorted(self._tables)]
            # panel keys 2i + v of transition i, sorted; without the first key, a search
            # with side="right" gives the index of the panel start directly
            smp.key = np.concatenate([t[0] + 2.0 * i for i, t in sorted(self._tables.items())])[1:]
            smp.edge = np.concatenate([t[1] for t in tabs])
            smp.cum = np.concatenate([t[2] for t in tabs])
        self._sampler = smp
        return smp

    # -- evaluation -------------------------------------------------------------------
    def sample(self, s: npt.ArrayLike) -> dict[str, np.ndarray]:
        """Poses and curvature at arc lengths ``s`` (m), clipped to [0, length].

        Returns a dict of arrays shaped like ``s``: x, y (m), heading (rad),
        curvature (1/m), curvature_rate (1/m^2), curvature_accel (1/m^3).
        """
        s = np.minimum(np.maximum(np.asarray(s, dtype=float), 0.0), self.length)
        shape = s.shape
        if not self.segments:
            return {
                "x": np.full(shape, self.start[0]),
                "y": np.full(shape, self.start[1]),
                "heading": np.full(shape, self.start[2]),
                "curvature": np.zeros(shape),
                "curvature_rate": np.zeros(shape),
                "curvature_accel": np.zeros(shape),
            }
        flat = s.ravel()
        smp = self._sampler or self._build_sampler()
        n = flat.size
        out = np.zeros((6, n))
        if n <= SAMPLE_BLOCK:
            self._sample_into(smp, flat, out)
        else:  # blocks: the temporaries stay in cache
            for a in range(0, n, SAMPLE_BLOCK):
                self._sample_into(smp, flat[a : a + SAMPLE_BLOCK], out[:, a : a + SAMPLE_BLOCK])
        out = out.reshape((6,) + shape)
        return {
            "x": out[0, ...],
            "y": out[1, ...],
            "heading": out[2, ...],
            "curvature": out[3, ...],
            "curvature_rate": out[4, ...],
            "curvature_accel": out[5, ...],
        }

    def _sample_into(self, smp: _Sampler, flat: np.ndarray, out: np.ndarray) -> None:
        """Rows x, y, heading, k, k', k'' at ``flat`` into ``out`` (6, n), zero-filled."""
        idx = smp.s0.searchsorted(flat, side="right")
        G = smp.seg[:, idx]
        u = flat - G[_S0]
        k0 = G[_K0]
        # lines and arcs in closed form, k = 0 safe: sin(ku)/k and 2 sin^2(ku/2)/k
        x = k0 * u
        a = np.sin(x) * G[_R] + G[_ZF] * u
        b = np.square(np.sin(0.5 * x)) * G[_R2]
        c, sn = G[_COS], G[_SIN]
        np.add(G[_X0], a * c - b * sn, out=out[0])
        np.add(G[_Y0], a * sn + b * c, out=out[1])
        np.add(G[_TH0], x, out=out[2])
        out[3] = k0
        if smp.any_tr:
            ti = np.flatnonzero(G[_TR])
            if ti.size:
                it = idx[ti]
                out[:, ti] = self._transitions(smp, smp.tr[:, it], it, u[ti])
        if smp.ramps is not None:
            ri = np.flatnonzero(smp.ramp_mask[idx])
            if ri.size:
                out[:, ri] = smp.ramps.sample(idx[ri], u[ri])

    def _transitions(self, smp: _Sampler, T: np.ndarray, it: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Rows x, y, heading, k, k', k'' of transition samples (gathered columns ``T``
        of ``smp.tr`` for segments ``it``, local arc lengths ``u``).

        Every sample is integrated from the start of its panel by one batched
        Gauss-Legendre rule, on top of the cumulative displacement there.
        """
        k0, L, DL = T[_TK0], T[_TL], T[_TDL]
        v = u / L
        j = smp.key.searchsorted(T[_TKEY] + v, side="right")
        a = smp.edge[j]
        h = u - a
        xg, wg = gauss_legendre(SAMPLE_NODES)
        m = u.size
        nodes = a[:, None] + h[:, None] * xg
        vv = np.empty((m, SAMPLE_NODES + 1))
        np.divide(nodes, L[:, None], out=vv[:, :SAMPLE_NODES])
        vv[:, SAMPLE_NODES] = v
        H = cast(HeadingTable, self.heading_table)(vv)
        phi = k0[:, None] * nodes + DL[:, None] * H[:, :SAMPLE_NODES]
        part = (np.exp(1j * phi) * wg).sum(axis=1) * h
        z = smp.z0[it] + (smp.cum[j] + part) * smp.rot[it]
        out = np.empty((6, m))
        out[0] = z.real
        out[1] = z.imag
        np.add(T[_TTH0], k0 * u + DL * H[:, SAMPLE_NODES], out=out[2])
        h0, h1, h2 = _shape_derivs(cast(TanhTanShape, self.shape), v)
        np.add(k0, T[_TD] * h0, out=out[3])
        np.multiply(T[_TDOL], h1, out=out[4])
        np.multiply(T[_TDOL2], h2, out=out[5])
        return out


def sample_positions(length: float, step: float | None = None, count: int | None = None) -> np.ndarray:
    """Arc lengths (m) of samples: first 0, last ``length``; a zero-length path has one."""
    if length <= 0.0:
        return np.zeros(1)
    if step is not None:
        n = int(math.floor(length / step))
        s = step * np.arange(n + 1)
        if length - s[-1] > 1e-9 * step:
            s = np.append(s, length)
        else:
            s[-1] = length
        return s
    count = DEFAULT_SAMPLE_COUNT if count is None else int(count)
    if count <= 1:
        return np.zeros(1)  # one sample: the start
    return np.linspace(0.0, length, count)


def reintegrate(path: Path, start: Sequence[float] | None = None) -> tuple[float, float, float]:
    """End pose of ``path`` re-integrated from its segment list alone, from ``start`` (default
    the path's own start pose).  A check passes ``(0, 0, heading)`` to get the displacement
    from the start: far from the origin each step added to absolute coordinates is rounded to
    their spacing (about 1e-9 m at 7.5e6 m, a UTM northing; 1e-7 m at 1e9 m), a rounding of the
    check's, not of the path, which would hide the solver's accuracy.

    Lines and arcs in closed form, transitions by direct quadrature of the
    shape's h (no interpolation table; the transitions of the path in one
    batched call of :func:`core.shapes.quadrature.transition_endposes`): an
    independent check of the solver.  The quadrature of a transition is a pure
    function of (shape, k0, k1, L), so its results are memoised on exactly those
    inputs: a repeated transition (the full rise and fall of every large turn)
    is integrated once per process, and gives the same bits as integrating it
    again.
    """
    segs = path.segments
    tr = [(g.curvature_start, g.curvature_end, g.length) for g in segs if g.kind == "transition"]
    tr += [_ramp_key(g) for g in segs if g.kind == "ramp"]  # (a path holds one family)
    poses: list[tuple[float, float, float]] = []
    if tr:
        memo = _memo(_ENDPOSES, path.shape, ENDPOSE_SHAPES, ENDPOSE_CACHE_SIZE)
        # read each pose once into a dict of this call's own: another thread may clear the
        # shared memo at any point (a full memo is cleared), so a key seen in it may be gone
        # the next moment (reading it twice could raise KeyError under concurrent POST /plan/batch)
        got = {key: memo.get(key) for key in tr}
        todo = [key for key, pose in got.items() if pose is None]
        if todo:
            new: dict = {}
            _integrate_into(new, path.shape, todo)
            got.update(new)
            memo.update(new)
        poses = [cast(tuple[float, float, float], got[key]) for key in tr]
    x0, y0, th = path.start if start is None else start
    z = complex(x0, y0)
    j = 0
    for g in segs:
        if g.kind == "transition" or g.kind == "ramp":
            x, y, dth = poses[j]
            j += 1
            z += complex(x, y) * complex(math.cos(th), math.sin(th))
        else:
            z += _arc_step(g.curvature_start, g.length, th)
            dth = g.curvature_start * g.length
        th += dth
    return z.real, z.imag, th


def prefetch_endposes(paths: Iterable[Path]) -> None:
    """Put into :func:`reintegrate`'s memo the end pose of every transition of ``paths`` it
    lacks, with one batched quadrature per shape instead of one per path (for a caller that
    checks many paths, e.g. POST /plan/batch).  The memo holds a pure function of
    (shape, k0, k1, L) and the batched call gives the same bits, so no result changes.
    """
    by_shape: dict = {}
    for path in paths:
        keys = by_shape.setdefault(path.shape, {})  # an ordered set
        for g in path.segments:
            if g.kind == "transition":
                keys[(g.curvature_start, g.curvature_end, g.length)] = None
            elif g.kind == "ramp":
                keys[_ramp_key(g)] = None
    for shape, keys in by_shape.items():
        memo = _memo(_ENDPOSES, shape, ENDPOSE_SHAPES, ENDPOSE_CACHE_SIZE)
        todo = [key for key in keys if key not in memo]
        if not todo:
            continue
        if len(memo) + len(todo) >= ENDPOSE_CACHE_SIZE:  # else the next reintegrate would clear them
            memo.clear()
        _integrate_into(memo, shape, todo)


def _integrate_into(memo: dict, shape: TanhTanShape | RampShape | None, todo: list) -> None:
    """End poses of the transitions ``todo`` ((k0, k1, L) keys) into ``memo``, by reintegrate's
    rule: up to FEW_ENDPOSES one at a time (fewer numpy calls), else in one batched call
    (the same bits either way).  Ramps ((k0, k1, L, r) keys) by core.ramp_quadrature, in one
    batched call with the same rule."""
    if getattr(shape, "family", None) == "ramp":
        k0, k1, L, r = (np.array([k[m] for k in todo]) for m in range(4))
        ex, ey, eh = ramp_endposes(cast(RampShape, shape), k0, k1, L, r, *_CHECK_RULE)
        for key, pose in zip(todo, zip(ex.tolist(), ey.tolist(), eh.tolist())):
            memo[key] = pose
        return
    if len(todo) <= FEW_ENDPOSES:
        for key in todo:
            k0, k1, L = key
            memo[key] = transition_endpose(cast(TanhTanShape, shape), k0, k1, L, *_CHECK_RULE)
        return
    ex, ey, eh = transition_endposes(
        cast(TanhTanShape, shape), [k[0] for k in todo], [k[1] for k in todo], [k[2] for k in todo], *_CHECK_RULE
    )
    for key, pose in zip(todo, zip(ex.tolist(), ey.tolist(), eh.tolist())):
        memo[key] = pose


def true_maxima(path: Path) -> dict:
    """Exact maxima of |k|, |k'|, |k''| over the segments (not just at samples)."""
    kmax = rate = accel = 0.0
    shape = path.shape
    for g in path.segments:
        k0, k1 = g.curvature_start, g.curvature_end
        a, b = abs(k0), abs(k1)
        if a > kmax:
            kmax = a
        if b > kmax:
            kmax = b
        if g.kind == "transition":
            bump = cast(TanhTanShape, shape)  # a path of transitions has the bump's shape
            d = abs(k1 - k0)
            L = g.length
            a = d * bump.max_dh / L
            if a > rate:
                rate = a
            a = d * bump.max_d2h / L**2
            if a > accel:
                accel = a
        elif g.kind == "ramp":  # |S| = |D| / (L - r), |S| max beta' / r (inf for a clothoid)
            d, L, r = k1 - k0, g.length, cast(float, g.ramp_length)  # (a ramp has its ramp length)
            a = abs(d) / (L - r)
            if a > rate:
                rate = a
            a = float(ramp_accel(cast(RampShape, shape), d, L, r))
            if a > accel:
                accel = a
    return {"curvature": kmax, "curvature_rate": rate, "curvature_accel": accel}


def _ramp_key(g: Segment) -> tuple:
    """(k0, k1, L, r) of a ramp segment: the exact inputs of its end pose."""
    return (g.curvature_start, g.curvature_end, g.length, g.ramp_length)
