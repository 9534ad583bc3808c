"""Paths: a list of typed segments with cumulative start arc lengths.

A segment is a line (k = 0), an arc (constant k) or a transition k0 -> k1 of
the tuned shape (``core.shape``).  From the list alone k(s) is exact; poses
come from exact integration of each segment: closed forms for lines and arcs,
composite Gauss-Legendre quadrature for transitions -- never step-by-step
accumulation.  Evaluation finds the segment with ``np.searchsorted`` on the
start arc lengths ``s0`` and evaluates it at the local arc length, looping
over segments, never over samples.

:func:`reintegrate` recomputes the end pose from the segment list with the
shape's h(v) only (``core.quadrature``), independently of the interpolation
tables used to build and sample paths; the service reports its result as the
end error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .quadrature import gauss_legendre, panel_edges, transition_endpose

__all__ = ["Segment", "Path", "sample_positions", "reintegrate", "true_maxima",
           "DEFAULT_SAMPLE_COUNT"]

#: Number of samples when the caller gives neither a step nor a count.
DEFAULT_SAMPLE_COUNT = 200
#: Gauss-Legendre nodes from a panel start to a sample inside it: panels turn the
#: heading by at most 0.3 rad, where 8 nodes are exact to ~1e-20.
SAMPLE_NODES = 8


@dataclass(frozen=True, slots=True)
class Segment:
    """One piece of a path. Lengths in m, curvatures in 1/m; ``c`` for transitions."""

    kind: str                 # "line" | "arc" | "transition"
    s0: float                 # arc length at the segment start (m)
    length: float             # m
    curvature_start: float    # 1/m
    curvature_end: float      # 1/m
    c: float | None = None


def _arc_disp(k: float, u: np.ndarray, theta0: float) -> np.ndarray:
    """Displacement after arc length u on curvature k from heading theta0 (complex)."""
    x = k * u
    if k == 0.0:
        return u * np.exp(1j * theta0)
    rel = (np.sin(x) + 2j * np.sin(0.5 * x) ** 2) / k
    return rel * np.exp(1j * theta0)


class Path:
    """A path from a start pose through a list of segments.

    Parameters
    ----------
    pieces : list of (kind, length, k0, k1) or (kind, length, k0, k1, dz)
        Segments in order (m, 1/m); zero-length pieces are dropped.  ``dz``
        (complex, m) is a transition's end displacement in its own start frame
        when known in closed form; otherwise it is integrated here.
    start : (x, y, heading)
        Start pose (m, m, rad).
    heading_table : HeadingTable or None
        H(v) of the transition shape (``core.pose_table``); needed when any
        piece is a transition.
    """

    def __init__(self, pieces, start=(0.0, 0.0, 0.0), heading_table=None) -> None:
        self.heading_table = heading_table
        self.shape = heading_table.shape if heading_table is not None else None
        c = self.shape.c if self.shape is not None else None
        segs, known, s = [], [], 0.0
        for piece in pieces:
            kind, length, k0, k1 = piece[:4]
            if length <= 0.0:
                continue
            segs.append(Segment(kind, s, float(length), float(k0), float(k1),
                                c if kind == "transition" else None))
            known.append(piece[4] if len(piece) > 4 else None)
            s += float(length)
        self.segments = segs
        self.length = s
        self.start = tuple(float(v) for v in start)
        self.s0 = np.array([g.s0 for g in segs] + [s])
        # poses at segment starts (complex position, heading)
        z = complex(self.start[0], self.start[1])
        th = self.start[2]
        self._z0, self._th0 = [], []
        self._cache: dict[int, tuple] = {}
        for i, g in enumerate(segs):
            self._z0.append(z)
            self._th0.append(th)
            dz, dth = self._segment_end(i, g, th, known[i])
            z += dz
            th += dth
        self.end = (z.real, z.imag, th)

    # -- transitions ------------------------------------------------------------------
    def _phi(self, g: Segment, u: np.ndarray) -> np.ndarray:
        """Heading change from the segment start after local arc length u."""
        L = g.length
        d = g.curvature_end - g.curvature_start
        return g.curvature_start * u + d * L * self.heading_table(u / L)

    def _segment_end(self, i: int, g: Segment, th: float, known):
        """Displacement (complex) and heading change of segment i starting at heading th.

        ``known`` is the displacement in the segment's own frame when the caller
        has it in closed form (rises and falls from the pose table); otherwise
        transitions are integrated by quadrature here.
        """
        if g.kind != "transition":
            dz = complex(_arc_disp(g.curvature_start, np.float64(g.length), th))
            return dz, g.curvature_start * g.length
        dth = 0.5 * (g.curvature_start + g.curvature_end) * g.length
        rot = complex(math.cos(th), math.sin(th))
        if known is not None:
            return complex(known) * rot, dth
        edges, cum = self._panels(i)
        return complex(cum[-1]) * rot, dth

    def _panels(self, i: int):
        """Panel edges and cumulative displacement (segment frame) of transition i (lazy)."""
        hit = self._cache.get(i)
        if hit is not None:
            return hit
        g = self.segments[i]
        L = g.length
        uniform = max(8, int(math.ceil((abs(g.curvature_start) + abs(g.curvature_end)) * L / 0.3)))
        edges, v, w, H = self.heading_table.at_nodes(uniform)
        phi = g.curvature_start * L * v + (g.curvature_end - g.curvature_start) * L * H
        vals = np.exp(1j * phi) * (w * L)
        edges = edges * L
        cum = np.concatenate([[0.0], np.cumsum(vals.sum(axis=1))])
        self._cache[i] = (edges, cum)
        return edges, cum

    def _transition_disp(self, i: int, u: np.ndarray) -> np.ndarray:
        g = self.segments[i]
        edges, cum = self._panels(i)
        j = np.clip(np.searchsorted(edges, u, side="right") - 1, 0, len(edges) - 2)
        a = edges[j]
        x, w = gauss_legendre(SAMPLE_NODES)
        nodes = a[:, None] + (u - a)[:, None] * x
        part = (np.exp(1j * self._phi(g, nodes)) * w).sum(axis=1) * (u - a)
        return (cum[j] + part) * np.exp(1j * self._th0[i])

    # -- evaluation -------------------------------------------------------------------
    def sample(self, s) -> dict:
        """Poses and curvature at arc lengths ``s`` (m), clipped to [0, length].

        Returns a dict of arrays shaped like ``s``: x, y (m), heading (rad),
        curvature (1/m), curvature_rate (1/m^2), curvature_accel (1/m^3).
        """
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        flat = s.ravel()
        out = {k: np.zeros(flat.shape) for k in
               ("x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")}
        if not self.segments:
            out["x"][:] = self.start[0]
            out["y"][:] = self.start[1]
            out["heading"][:] = self.start[2]
            return {k: v.reshape(s.shape) for k, v in out.items()}
        idx = np.clip(np.searchsorted(self.s0, flat, side="right") - 1, 0, len(self.segments) - 1)
        for i, g in enumerate(self.segments):
            m = idx == i
            if not m.any():
                continue
            u = flat[m] - g.s0
            k0, k1 = g.curvature_start, g.curvature_end
            if g.kind == "transition":
                v = u / g.length
                sh = self.shape
                dz = self._transition_disp(i, u)
                head = self._th0[i] + self._phi(g, u)
                k = k0 + (k1 - k0) * sh.h(v)
                dk = (k1 - k0) / g.length * sh.dh(v)
                d2k = (k1 - k0) / g.length ** 2 * sh.d2h(v)
            else:
                dz = _arc_disp(k0, u, self._th0[i])
                head = self._th0[i] + k0 * u
                k, dk, d2k = np.full(u.shape, k0), 0.0, 0.0
            z = self._z0[i] + dz
            out["x"][m], out["y"][m], out["heading"][m] = z.real, z.imag, head
            out["curvature"][m], out["curvature_rate"][m], out["curvature_accel"][m] = k, dk, d2k
        return {k: v.reshape(s.shape) for k, v in out.items()}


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
        return np.zeros(1)     # one sample: the start
    return np.linspace(0.0, length, count)


def reintegrate(path: Path) -> tuple[float, float, float]:
    """End pose of ``path`` re-integrated from its segment list alone.

    Lines and arcs in closed form, transitions by direct quadrature of the
    shape's h (no interpolation table): an independent check of the solver.
    """
    z = complex(path.start[0], path.start[1])
    th = path.start[2]
    for g in path.segments:
        if g.kind == "transition":
            x, y, dth = transition_endpose(path.shape, g.curvature_start, g.curvature_end, g.length)
            z += complex(x, y) * complex(math.cos(th), math.sin(th))
        else:
            z += complex(_arc_disp(g.curvature_start, np.float64(g.length), th))
            dth = g.curvature_start * g.length
        th += dth
    return z.real, z.imag, th


def true_maxima(path: Path) -> dict:
    """Exact maxima of |k|, |k'|, |k''| over the segments (not just at samples)."""
    kmax = rate = accel = 0.0
    for g in path.segments:
        kmax = max(kmax, abs(g.curvature_start), abs(g.curvature_end))
        if g.kind == "transition":
            d = abs(g.curvature_end - g.curvature_start)
            rate = max(rate, d * path.shape.max_dh / g.length)
            accel = max(accel, d * path.shape.max_d2h / g.length ** 2)
    return {"curvature": kmax, "curvature_rate": rate, "curvature_accel": accel}
