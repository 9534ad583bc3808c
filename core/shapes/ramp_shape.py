"""The smooth ramp: a transition whose curvature *rate* is shaped by the paper's bump.

A ramp from curvature ``k0`` to ``k1`` over length ``L`` with ramp length ``r``
(0 <= r <= L/2) and shape ``c`` (docs/ramp.md) has

    k'(s) = S b(s),   S = (k1 - k0) / (L - r),
    b(s) = beta(s/r) on [0, r],  1 on [r, L - r],  beta((L - s)/r) on [L - r, L],

with beta(x) = (tanh(c tan(pi x - pi/2)) + 1)/2 the paper's unit bump (the ``h`` of
:class:`core.shape.TanhTanShape`).  So k(L) = k1, max |k'| = |S| and
max |k''| = |S| max beta' / r = |S| (pi/2) m(c) / r; r = 0 is the clothoid (linear
curvature, unbounded k'').  With H(x) = int_0^x beta and J(x) = int_0^x H, the
curvature and the heading phi(s) = int_0^s k are, with k_r = k0 + S r/2:

    s in [0, r]:       k = k0 + S r H(s/r),        phi = k0 s + S r^2 J(s/r)
    s in [r, L - r]:   k = k_r + S (s - r),        phi = phi(r) + k_r (s - r) + S (s - r)^2 / 2
    s in [L - r, L]:   k = k1 - S r H((L - s)/r),  phi = (k0 + k1)(s - L/2) + phi(L - s)

(beta(x) + beta(1 - x) = 1, so k(s) + k(L - s) = k0 + k1: the ramp is symmetric
about its middle and turns the heading by (k0 + k1) L / 2, as the bump does).

This module holds the shape (:class:`RampShape`), these formulas for any
evaluators of H and J (:func:`ramp_phase`, :func:`ramp_curvature`), and the
reference values of H and J: composite Gauss-Legendre on graded panels of beta
alone (J(x) = int_0^x (x - w) beta(w) dw), the ground truth the tables of
``core.ramp_table`` are built from and the checks of ``core.path`` integrate with.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize_scalar

from .quadrature import GRADED_LEVELS, NODES_PER_PANEL, UNIFORM_PANELS, gauss_legendre, panel_edges
from .shape import TanhTanShape, slope_factor

__all__ = [
    "RampShape",
    "auto_c",
    "integrals_at",
    "unit_rule",
    "ramp_phase",
    "ramp_curvature",
    "ramp_rate",
    "ramp_accel",
]

#: Search range of the c that minimises m(c) (dimensionless).
_M_SEARCH = (0.5, 1.5)


@lru_cache(maxsize=1)
def auto_c() -> float:
    """The c minimising the slope factor m(c): the shortest ramp under any bounds (docs/ramp.md)."""
    res = minimize_scalar(slope_factor, bounds=_M_SEARCH, method="bounded", options={"xatol": 1e-10})
    return float(res.x)


@lru_cache(maxsize=64)
def _edge_values(
    bump: TanhTanShape, uniform: int = UNIFORM_PANELS, graded: int = GRADED_LEVELS, n: int = NODES_PER_PANEL
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Panel edges of the reference rule and H, J at every edge (read-only)."""
    edges = panel_edges(uniform, graded)
    x, wx = gauss_legendre(n)
    a, b = edges[:-1, None], edges[1:, None]
    nodes = a + (b - a) * x
    w = (b - a) * wx
    bt = bump.h(nodes)
    i0 = (bt * w).sum(axis=1)  # int_a^b beta
    i1 = (bt * w * (b - nodes)).sum(axis=1)  # int_a^b (b - t) beta(t) dt
    H = np.concatenate([[0.0], np.cumsum(i0)])
    J = np.concatenate([[0.0], np.cumsum(H[:-1] * (edges[1:] - edges[:-1]) + i1)])
    for arr in (H, J):
        arr.setflags(write=False)
    return edges, H, J


def integrals_at(bump: TanhTanShape, x: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(H(x), J(x)) for x in [0, 1] (clipped), by the reference rule from beta alone.

    From the panel start a: H(x) = H(a) + int_a^x beta and
    J(x) = J(a) + H(a)(x - a) + int_a^x (x - t) beta(t) dt, both by one
    NODES_PER_PANEL-point Gauss-Legendre rule on [a, x] (beta is analytic on every
    graded panel, so the rule is spectrally accurate there).
    """
    x = np.clip(np.asarray(x, dtype=float), 0.0, 1.0)
    shape = x.shape
    x = x.ravel()
    edges, He, Je = _edge_values(bump)
    i = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, edges.size - 2)
    a = edges[i]
    h = x - a
    xg, wg = gauss_legendre(NODES_PER_PANEL)
    sub = a[:, None] + h[:, None] * xg
    bw = bump.h(sub) * (h[:, None] * wg)
    H = He[i] + bw.sum(axis=1)
    J = Je[i] + He[i] * h + (bw * (x[:, None] - sub)).sum(axis=1)
    return H.reshape(shape), J.reshape(shape)


@lru_cache(maxsize=256)
def unit_rule(
    bump: TanhTanShape, uniform: int, graded: int, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Nodes x, weights w (summing to 1) of the composite rule on [0, 1] with ``uniform`` middle
    panels and ``graded`` levels at each end, ``n`` nodes per panel, and H, J at the nodes
    (reference values; read-only arrays)."""
    edges = panel_edges(uniform, graded)
    xg, wg = gauss_legendre(n)
    a, b = edges[:-1, None], edges[1:, None]
    x = (a + (b - a) * xg).ravel()
    w = ((b - a) * wg).ravel()
    H, J = integrals_at(bump, x)
    out = (x, w, H, J)
    for arr in out:
        arr.setflags(write=False)
    return out


@lru_cache(maxsize=256)
def _constants(bump: TanhTanShape) -> tuple[float, float, float]:
    """(J(1), int_0^1 beta^2, int_0^1 H^2) by the reference rule (computed once per c)."""
    _, _, J = _edge_values(bump)
    x, w, H, _ = unit_rule(bump, UNIFORM_PANELS, GRADED_LEVELS, NODES_PER_PANEL)
    return float(J[-1]), float(np.sum(w * bump.h(x) ** 2)), float(np.sum(w * H * H))


class RampShape:
    """The ramp family of shape number c (see the module docstring).

    Attributes
    ----------
    c : float
        Shape number of the bump beta, in [C_MIN, C_MAX] of ``core.shape``.
    bump : TanhTanShape
        beta(x) = bump.h(x) and its derivatives.
    max_dbeta : float
        max beta' = (pi/2) m(c): max |k''| = |S| max_dbeta / r.
    J1 : float
        J(1) = int_0^1 H.
    B2, Q2 : float
        int_0^1 beta^2 and int_0^1 H^2 (the cost integrals of core.guidance).
    """

    family = "ramp"
    __slots__ = ("c", "bump", "max_dbeta", "J1", "B2", "Q2")

    def __init__(self, c: float) -> None:
        self.bump = bump = TanhTanShape(c)
        self.c = bump.c
        self.max_dbeta = bump.max_dh
        self.J1, self.B2, self.Q2 = _constants(bump)

    def __repr__(self) -> str:
        return f"RampShape(c={self.c!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, RampShape) and other.c == self.c

    def __hash__(self) -> int:
        return hash((self.family, self.c))


def ramp_rate(D: np.ndarray | float, L: np.ndarray | float, r: np.ndarray | float) -> np.ndarray | float:
    """max |k'| (1/m^2) of ramps of amplitude D (1/m), length L and ramp r (m): |D| / (L - r)."""
    return np.abs(D) / (L - r)


def ramp_accel(shape: RampShape, D: npt.ArrayLike, L: npt.ArrayLike, r: npt.ArrayLike) -> np.ndarray:
    """max |k''| (1/m^3) of ramps: |D| / (L - r) * max beta' / r (inf for r = 0 and D != 0)."""
    D, L, r = (np.asarray(a, dtype=float) for a in (D, L, r))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.abs(D) / (L - r) * shape.max_dbeta / r
    return np.where(D == 0.0, 0.0, np.where(r > 0.0, out, np.inf))


def ramp_phase(
    k0: npt.ArrayLike,
    k1: npt.ArrayLike,
    L: npt.ArrayLike,
    r: npt.ArrayLike,
    s: npt.ArrayLike,
    J: Callable[[np.ndarray], np.ndarray],
    J1: float,
) -> np.ndarray:
    """Heading phi(s) (rad) of ramps at local arc lengths s in [0, L] (arrays broadcast), with
    ``J`` an evaluator of J on [0, 1] (the reference or a table) and J1 = J(1)."""
    k0, k1, L, r, s = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (k0, k1, L, r, s)))
    S = (k1 - k0) / (L - r)
    s = np.clip(s, 0.0, L)  # a sample at a path's end may be past it by round-off
    end = L - s < s  # the second half: mirrored onto the first
    t = np.where(end, L - s, s)  # distance from the nearer end, <= L/2
    ramp = t < r
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(ramp, t / np.where(r > 0.0, r, 1.0), 0.0)
    Jx = J(x)
    # first half at t: inside the ramp k0 t + S r^2 J(t/r); past it the plateau's quadratic
    tm = t - r
    first = np.where(
        ramp, k0 * t + S * r * r * Jx, k0 * r + S * r * r * J1 + (k0 + 0.5 * S * r) * tm + 0.5 * S * tm * tm
    )
    return np.where(end, (k0 + k1) * (s - 0.5 * L) + first, first)


def ramp_curvature(
    k0: npt.ArrayLike,
    k1: npt.ArrayLike,
    L: npt.ArrayLike,
    r: npt.ArrayLike,
    s: npt.ArrayLike,
    H: Callable[[np.ndarray], np.ndarray],
    beta_derivs: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k, k', k'') of ramps at local arc lengths s (arrays broadcast), with ``H`` an evaluator of
    H on [0, 1] and ``beta_derivs(x)`` -> (beta, beta', beta'') (``TanhTanShape.h_derivs``)."""
    k0, k1, L, r, s = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (k0, k1, L, r, s)))
    S = (k1 - k0) / (L - r)
    s = np.clip(s, 0.0, L)  # a sample at a path's end may be past it by round-off
    end = L - s < s
    t = np.where(end, L - s, s)
    ramp = t < r
    with np.errstate(divide="ignore", invalid="ignore"):
        rr = np.where(r > 0.0, r, 1.0)
        x = np.where(ramp, t / rr, 0.0)
    Hx = H(x)
    bx, dbx, _ = beta_derivs(x)
    k_first = np.where(ramp, k0 + S * r * Hx, k0 + S * (s - 0.5 * r))
    k_end = np.where(ramp, k1 - S * r * Hx, k0 + S * (s - 0.5 * r))
    k = np.where(end, k_end, k_first)
    dk = np.where(ramp, S * bx, S)
    d2 = np.where(ramp, S * dbx / rr, 0.0)
    return k, dk, np.where(end, -d2, d2)
