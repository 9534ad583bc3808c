"""Ramp segments of a path (core.ramp_shape): fast H and J, panel tables, exact sampling.

:class:`RampHeading` is what a path of ramps evaluates them with (the ramp's
counterpart of ``core.pose_table.HeadingTable``): H(x) = int_0^x beta from the bump's
heading table, and J(x) = int_0^x H as a quintic Hermite on a uniform grid (values
from the reference rule of core.ramp_shape, first and second derivatives H and
beta in closed form or to rounding), so the heading of a ramp at any arc length is
the closed form of core.ramp_shape with two table lookups.

Positions are integrated, never accumulated step by step: every ramp gets a panel
table (panel edges in m over its three pieces, each end piece graded towards both
of its ends, and the cumulative displacement at every edge by PANEL_NODES-point
Gauss-Legendre per panel), and a sample is integrated from the start of its panel
by SAMPLE_NODES-point Gauss-Legendre on top of the displacement there, as
``core.path`` does for transitions.  ``core.path.reintegrate`` checks ramps with
``core.ramp_quadrature`` instead (no table).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt

from ..shapes.quadrature import gauss_legendre, panel_edges
from ..shapes.ramp_shape import RampShape, integrals_at, ramp_curvature, ramp_phase
from .pose_table import H_GRID, HeadingTable, _Quintic

__all__ = ["RampHeading", "RampSampler", "ramp_displacements", "SAMPLE_NODES", "PANEL_NODES"]

#: Gauss-Legendre nodes from a panel start to a sample, and per panel of the tables.
SAMPLE_NODES = 8
PANEL_NODES = 16
#: Graded levels at both ends of each end piece, uniform panels of an end piece at least,
#: and the heading change (rad) of one panel at most.
GRADED = 4
MIN_UNIFORM = 16
PANEL_TURN = 0.3
#: Panels of one piece at most.
MAX_PANELS = 4096
#: Panel tables kept per heading (keyed by exact (k0, k1, L, r)), and headings kept.
MEMO_SIZE = 512
MEMO_OWNERS = 8
#: heading -> {(k0, k1, L, r): (edges m, cumulative displacement)}.
_MEMO: dict = {}


class RampHeading:
    """Fast evaluators of a ramp shape (read-only tables): H, J, heading and curvature of ramps."""

    family = "ramp"

    def __init__(self, shape: RampShape) -> None:
        self.shape = shape
        self.c = shape.c
        self.H = HeadingTable(shape.bump)
        grid = np.linspace(0.0, 1.0, H_GRID + 1)
        _, J = integrals_at(shape.bump, grid)
        self._J = _Quintic(1.0 / H_GRID, J, self.H.chebyshev(grid), shape.bump.h(grid))

    def J(self, x: npt.ArrayLike) -> np.ndarray:
        """J(x) = int_0^x H for x in [0, 1] (clipped)."""
        return self._J(np.clip(np.asarray(x, dtype=float), 0.0, 1.0))

    def phase(
        self, k0: npt.ArrayLike, k1: npt.ArrayLike, L: npt.ArrayLike, r: npt.ArrayLike, s: npt.ArrayLike
    ) -> np.ndarray:
        """Heading (rad) of ramps at local arc lengths s (m), arrays broadcast."""
        return ramp_phase(k0, k1, L, r, s, self.J, self.shape.J1)

    def curvature(
        self, k0: npt.ArrayLike, k1: npt.ArrayLike, L: npt.ArrayLike, r: npt.ArrayLike, s: npt.ArrayLike
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(k, k', k'') of ramps at local arc lengths s, arrays broadcast."""
        return ramp_curvature(k0, k1, L, r, s, self.H, self.shape.bump.h_derivs)


def _count(turn: float, least: int) -> int:
    return int(min(MAX_PANELS, max(least, math.ceil(turn / PANEL_TURN))))


def _edges(k0: float, k1: float, L: float, r: float) -> np.ndarray:
    """Panel edges (m) of one ramp: each end piece graded towards both its ends, the plateau uniform."""
    S = (k1 - k0) / (L - r)
    P = L - 2.0 * r
    parts = []
    if r > 0.0:
        e = panel_edges(_count((abs(k0) + abs(k1) + abs(S) * r) * r, MIN_UNIFORM), GRADED)
        parts.append(r * e)
    if P > 0.0:
        kr = k0 + 0.5 * S * r
        n = _count((abs(kr) + abs(kr + S * P)) * P, 1)
        mid = r + P * np.linspace(0.0, 1.0, n + 1)
        parts.append(mid[1:] if parts else mid)
    if r > 0.0:
        last = L - r * e[::-1]
        parts.append(last[1:])
    edges = np.concatenate(parts)
    edges[-1] = L
    return edges


def _tables(heading: RampHeading, params: Iterable[tuple[float, ...]]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Panel tables (edges m, cumulative displacement at the edges, complex, the ramp's own frame)
    of ramps ``params`` = [(k0, k1, L, r), ...], memoised per heading on the exact parameters."""
    memo = _MEMO.get(heading)
    if memo is None:
        if len(_MEMO) >= MEMO_OWNERS:
            _MEMO.clear()
        memo = _MEMO.setdefault(heading, {})
    elif len(memo) >= MEMO_SIZE:
        memo.clear()
    out = []
    xg, wg = gauss_legendre(PANEL_NODES)
    for key in params:
        hit = memo.get(key)
        if hit is None:
            k0, k1, L, r = key
            edges = _edges(k0, k1, L, r)
            a, b = edges[:-1, None], edges[1:, None]
            nodes = a + (b - a) * xg
            ph = heading.phase(k0, k1, L, r, nodes)
            part = (np.exp(1j * ph) * ((b - a) * wg)).sum(axis=1)
            cum = np.concatenate([[0j], np.cumsum(part)])
            edges.setflags(write=False)
            cum.setflags(write=False)
            hit = (edges, cum)
            memo[key] = hit
        out.append(hit)
    return out


def ramp_displacements(heading: RampHeading, params: Iterable[tuple[float, ...]]) -> list[complex]:
    """End displacement (complex, m, in each ramp's own start frame) of ramps (k0, k1, L, r)."""
    return [complex(t[1][-1]) for t in _tables(heading, params)]


class RampSampler:
    """Samples of the ramp segments of one path (built once per path, read-only).

    ``segments``: (segment index, k0, k1, L, r, start position z0 complex, start heading th0).
    """

    def __init__(self, heading: RampHeading, segments: Sequence[tuple]) -> None:
        self.heading = heading
        n = max(s[0] for s in segments) + 1
        self.local = np.full(n, -1, dtype=np.int64)  # path segment -> ramp row
        rows = np.array([s[1:5] for s in segments], dtype=float)
        self.k0, self.k1, self.L, self.r = rows.T.copy()
        self.z0 = np.array([s[5] for s in segments], dtype=complex)
        self.th0 = np.array([s[6] for s in segments], dtype=float)
        self.rot = np.exp(1j * self.th0)
        for j, s in enumerate(segments):
            self.local[s[0]] = j
        tabs = _tables(heading, [tuple(map(float, s[1:5])) for s in segments])
        # keys 2 j + s/L of every edge but the first, sorted: a search with side="right" gives
        # the index of the sample's panel start directly
        self.key = np.concatenate([t[0] / L + 2.0 * j for j, (t, L) in enumerate(zip(tabs, self.L))])[1:]
        self.edge = np.concatenate([t[0] for t in tabs])
        self.cum = np.concatenate([t[1] for t in tabs])

    def sample(self, seg: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Rows x, y, heading, k, k', k'' (6, m) at local arc lengths ``u`` of path segments ``seg``."""
        j = self.local[seg]
        k0, k1, L, r = self.k0[j], self.k1[j], self.L[j], self.r[j]
        p = self.key.searchsorted(2.0 * j + u / L, side="right")
        a = self.edge[p]
        h = u - a
        xg, wg = gauss_legendre(SAMPLE_NODES)
        nodes = np.concatenate([a[:, None] + h[:, None] * xg, u[:, None]], axis=1)

        def col(v: np.ndarray) -> np.ndarray:
            return v[:, None]

        ph = self.heading.phase(col(k0), col(k1), col(L), col(r), nodes)
        part = (np.exp(1j * ph[:, :SAMPLE_NODES]) * wg).sum(axis=1) * h
        z = self.z0[j] + (self.cum[p] + part) * self.rot[j]
        out = np.empty((6, u.size))
        out[0] = z.real
        out[1] = z.imag
        out[2] = self.th0[j] + ph[:, SAMPLE_NODES]
        out[3], out[4], out[5] = self.heading.curvature(k0, k1, L, r, u)
        return out
