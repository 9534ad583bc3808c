"""Accurate quadrature of the heading and position of a transition (App. A).

The heading of a transition k0 -> k1 over L is

    phi(u) = k0*u + (k1 - k0) * L * H(u/L),    H(v) = int_0^v h(w) dw     (A1)

and its position is int_0^u (cos phi, sin phi) du   (A2, A3).

``h`` is smooth on (0, 1) but flat to all orders at the ends (it behaves like
exp(-2c/(pi v)) near v = 0), so the rule used here is composite Gauss-Legendre
on panels that are uniform in the middle and geometrically graded towards both
ends; on each graded panel the integrand is analytic in a neighbourhood whose
size scales with the panel, which keeps the rule spectrally accurate.
H at the nodes is itself computed by a nested Gauss-Legendre rule from the
panel start, so nothing here depends on an interpolation table: this module is
the reference the tables are built from and checked against.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import numpy.typing as npt

from .shape import TanhTanShape

__all__ = [
    "panel_edges",
    "gauss_legendre",
    "heading_nodes",
    "shared_heading_nodes",
    "transition_endpose",
    "transition_endposes",
    "NODES_PER_PANEL",
    "GRADED_LEVELS",
]

#: Gauss-Legendre nodes per panel.
NODES_PER_PANEL = 16
#: Uniform panels over [0, 1] and graded levels at each end.
UNIFORM_PANELS = 32
GRADED_LEVELS = 14


@lru_cache(maxsize=8)
def gauss_legendre(n: int = NODES_PER_PANEL) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the n-point Gauss-Legendre rule on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    x = 0.5 * (x + 1.0)
    w = 0.5 * w
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


@lru_cache(maxsize=8)
def panel_edges(uniform: int = UNIFORM_PANELS, graded: int = GRADED_LEVELS) -> np.ndarray:
    """Panel breakpoints on [0, 1]: uniform inside, graded by halving at the ends."""
    w = 1.0 / uniform
    left = w * 2.0 ** -np.arange(graded, 0, -1)  # w/2^g ... w/2
    inner = np.linspace(w, 1.0 - w, uniform - 1)
    edges = np.concatenate([[0.0], left, inner, 1.0 - left[::-1], [1.0]])
    edges.setflags(write=False)
    return edges


def heading_nodes(
    shape: TanhTanShape, edges: np.ndarray | None = None, n: int = NODES_PER_PANEL
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Composite rule on [0, 1] with H(v) at its nodes, from ``shape.h`` only.

    Returns
    -------
    v, w, H : ndarray, shape (P*n,)
        Nodes, weights (summing to 1) and H(v) = int_0^v h at the nodes.
    """
    if edges is None:
        edges = panel_edges()
    x, wx = gauss_legendre(n)
    a = edges[:-1, None]
    b = edges[1:, None]
    nodes = a + (b - a) * x  # (P, n)
    weights = (b - a) * wx  # (P, n)
    panel_int = (shape.h(nodes) * weights).sum(axis=1)
    start = np.concatenate([[0.0], np.cumsum(panel_int)[:-1]])
    sub = a[:, :, None] + (nodes - a)[:, :, None] * x[None, None, :]  # (P, n, n)
    inner = (nodes - a) * (shape.h(sub) * wx).sum(axis=2)
    H = start[:, None] + inner
    return nodes.ravel(), weights.ravel(), H.ravel()


@lru_cache(maxsize=256)
def _cached_nodes(
    shape: TanhTanShape, uniform: int, graded: int = GRADED_LEVELS, n: int = NODES_PER_PANEL
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """heading_nodes on panel_edges(uniform, graded) with n nodes, computed once per shape (read-only)."""
    out = heading_nodes(shape, panel_edges(uniform, graded), n)
    for a in out:
        a.setflags(write=False)
    return out


def shared_heading_nodes(shape: TanhTanShape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`heading_nodes` of ``shape`` on the default panels (``panel_edges()``), computed once
    per shape and shared (read-only arrays): the pose table and the heading table of every tuning
    with this shape read them."""
    return _cached_nodes(shape, UNIFORM_PANELS)


def _panels_for(k0: float, k1: float, L: float, least: int = UNIFORM_PANELS) -> int:
    """Uniform panel count keeping the heading change per panel below ~0.3 rad (at least ``least``)."""
    turn = (abs(k0) + abs(k1)) * L
    return int(min(4096, max(least, np.ceil(turn / 0.3))))


def transition_endpose(
    shape: TanhTanShape,
    k0: float,
    k1: float,
    L: float,
    graded: int = GRADED_LEVELS,
    n: int = NODES_PER_PANEL,
    uniform: int = UNIFORM_PANELS,
) -> tuple[float, float, float]:
    """End pose (x, y, heading) of a transition k0 -> k1 over L, starting at the origin.

    Direct quadrature of (A1)-(A3) from ``shape.h``; accurate to ~1e-14 * L.  ``graded``
    levels at each end, ``n`` nodes per panel and at least ``uniform`` uniform panels (fewer
    for the position alone: see core.geometry.path.CHECK_GRADED_LEVELS).
    """
    if L == 0.0:
        return 0.0, 0.0, 0.0
    v, w, H = _cached_nodes(shape, _panels_for(k0, k1, L, uniform), graded, n)
    phi = k0 * L * v + (k1 - k0) * L * H
    z = L * np.sum(w * np.exp(1j * phi))
    heading = k0 * L + (k1 - k0) * L * 0.5
    return float(z.real), float(z.imag), float(heading)


def transition_endposes(
    shape: TanhTanShape,
    k0: npt.ArrayLike,
    k1: npt.ArrayLike,
    L: npt.ArrayLike,
    graded: int = GRADED_LEVELS,
    n: int = NODES_PER_PANEL,
    uniform: int = UNIFORM_PANELS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`transition_endpose` of many transitions at once (arrays of k0, k1, L).

    The same rule, nodes and floating-point operations as one call per
    transition (transitions with the same panel count are integrated as the
    rows of one array), so the results are the same; zero lengths give zeros.
    """
    k0 = np.asarray(k0, dtype=float).ravel()
    k1 = np.asarray(k1, dtype=float).ravel()
    L = np.asarray(L, dtype=float).ravel()
    x = np.zeros(L.shape)
    y = np.zeros(L.shape)
    heading = np.where(L == 0.0, 0.0, k0 * L + (k1 - k0) * L * 0.5)
    live = np.flatnonzero(L != 0.0)
    if live.size == 0:
        return x, y, heading
    k0L, DL, Ll = k0[live] * L[live], (k1[live] - k0[live]) * L[live], L[live]
    counts = np.array(
        [_panels_for(a, b, c, uniform) for a, b, c in zip(k0[live].tolist(), k1[live].tolist(), Ll.tolist())]
    )
    for uniform in sorted(set(counts.tolist())):
        sel = np.flatnonzero(counts == uniform)
        v, w, H = _cached_nodes(shape, uniform, graded, n)
        phi = k0L[sel, None] * v + DL[sel, None] * H
        z = Ll[sel] * np.sum(w * np.exp(1j * phi), axis=1)
        x[live[sel]] = z.real
        y[live[sel]] = z.imag
    return x, y, heading
