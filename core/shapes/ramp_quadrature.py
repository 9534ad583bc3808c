"""Accurate quadrature of the end pose of a ramp (core.ramp_shape), from beta alone.

The ramp's three pieces are integrated separately: each end piece (length r) by
the composite Gauss-Legendre rule of :func:`core.ramp_shape.unit_rule` (graded at
both of its ends, where beta is flat to all orders), with the heading from the
reference J at the rule's nodes, and the plateau between them (quadratic heading)
by uniform Gauss-Legendre panels turning the heading by at most PANEL_TURN each.
Nothing here reads an interpolation table: this is what ``core.path.reintegrate``
checks ramps with, and what ``core.ramp_table`` builds its tables from.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .quadrature import GRADED_LEVELS, NODES_PER_PANEL, UNIFORM_PANELS, gauss_legendre
from .ramp_shape import RampShape, unit_rule

__all__ = ["ramp_endpose", "ramp_endposes", "ramp_pieces_at", "square_integrals", "PANEL_TURN", "MAX_PANELS"]

#: Heading change (rad) of one panel at most.
PANEL_TURN = 0.3
#: Panels of one piece at most (transitions longer than that are not represented accurately).
MAX_PANELS = 4096


def _panels(turn: npt.ArrayLike, least: int) -> np.ndarray:
    """Uniform panels keeping the heading change per panel below PANEL_TURN (at least ``least``;
    vectorised over the turns, rad)."""
    return np.minimum(MAX_PANELS, np.maximum(least, np.ceil(np.asarray(turn) / PANEL_TURN))).astype(np.int64)


def _integral(phase: np.ndarray, w: np.ndarray, offset: np.ndarray | None, real: bool) -> np.ndarray:
    """sum_j w_j exp(i (phase_j - offset)) per row (complex), or its real part alone (``real``):
    cosines and sines by real matrix products (a complex array times real weights is not a
    BLAS product, and about ten times slower)."""
    ph = phase if offset is None else phase - offset[:, None]
    if real:
        return np.cos(ph) @ w
    return (np.cos(ph) @ w) + 1j * (np.sin(ph) @ w)


def ramp_pieces_at(
    shape: RampShape,
    k0: npt.ArrayLike,
    k1: npt.ArrayLike,
    L: npt.ArrayLike,
    r: npt.ArrayLike,
    uniform: int = UNIFORM_PANELS,
    graded: int = GRADED_LEVELS,
    n: int = NODES_PER_PANEL,
    offset: npt.ArrayLike | None = None,
    real: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ramps' three end displacements (complex, each in the ramp's start frame) and headings
    at the piece joints, vectorised over ramps of one rule (1-D arrays k0, k1, L, r):
    ``(z_first, z_plateau, z_last, phi_r)`` with the full displacement
    z_first + z_plateau + z_last, and phi_r the heading at s = r.  With ``offset`` (rad, per
    ramp) the displacements are rotated by exp(-i offset); with ``real``, only their real parts.
    """
    k0, k1, L, r = (np.asarray(a, dtype=float).ravel() for a in (k0, k1, L, r))
    span = L - r
    S = (k1 - k0) / np.where(span > 0.0, span, 1.0)  # (a ramp of length 0 has none)
    J1 = shape.J1
    m = k0.size
    dtype = float if real else complex
    off = None if offset is None else np.asarray(offset, dtype=float).ravel()
    zf = np.zeros(m, dtype=dtype)
    zl = np.zeros(m, dtype=dtype)
    phi_r = k0 * r + S * r * r * J1
    live = r > 0.0
    if live.any():
        i = np.flatnonzero(live)
        turn = (np.abs(k0[i]) + np.abs(k1[i]) + np.abs(S[i]) * r[i]) * r[i]
        counts = _panels(turn, uniform)
        for u in sorted(set(counts.tolist())):
            sel = i[counts == u]
            x, w, _, J = unit_rule(shape.bump, u, graded, n)
            rr = r[sel, None]
            first = k0[sel, None] * rr * x + S[sel, None] * rr * rr * J  # phi(r x)
            o = None if off is None else off[sel]
            zf[sel] = r[sel] * _integral(first, w, o, real)
            # the last piece at s = L - r x: phi = (k0 + k1)(L/2 - r x) + phi(r x)
            last = (k0[sel, None] + k1[sel, None]) * (0.5 * L[sel, None] - rr * x) + first
            zl[sel] = r[sel] * _integral(last, w, o, real)
    # the plateau [r, L - r]: phi = phi_r + k_r t + S t^2 / 2, t in [0, P]
    P = L - 2.0 * r
    kr = k0 + 0.5 * S * r
    zp = np.zeros(m, dtype=dtype)
    xg, wg = gauss_legendre(n)
    flat = P > 0.0
    if flat.any():
        i = np.flatnonzero(flat)
        turn = (np.abs(kr[i]) + np.abs(kr[i] + S[i] * P[i])) * P[i]
        counts = _panels(turn, 1)
        for u in sorted(set(counts.tolist())):
            sel = i[counts == u]
            y = ((np.arange(u)[:, None] + xg[None, :]) / u).ravel()  # nodes on [0, 1]
            wy = np.tile(wg / u, u)
            t = P[sel, None] * y
            ph = phi_r[sel, None] + kr[sel, None] * t + 0.5 * S[sel, None] * t * t
            zp[sel] = P[sel] * _integral(ph, wy, None if off is None else off[sel], real)
    return zf, zp, zl, phi_r


def ramp_endposes(
    shape: RampShape,
    k0: npt.ArrayLike,
    k1: npt.ArrayLike,
    L: npt.ArrayLike,
    r: npt.ArrayLike,
    graded: int = GRADED_LEVELS,
    n: int = NODES_PER_PANEL,
    uniform: int = UNIFORM_PANELS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """End poses (x, y, heading) of ramps k0 -> k1 over L with ramp r from the origin at heading 0,
    vectorised (1-D arrays); zero lengths give zeros.  ``graded`` levels, ``n`` nodes per panel and
    at least ``uniform`` uniform panels on each end piece (fewer for the checks of core.path)."""
    k0, k1, L, r = (np.asarray(a, dtype=float).ravel() for a in (k0, k1, L, r))
    x = np.zeros(L.shape)
    y = np.zeros(L.shape)
    heading = np.where(L == 0.0, 0.0, 0.5 * (k0 + k1) * L)
    live = np.flatnonzero(L != 0.0)
    if live.size:
        zf, zp, zl, _ = ramp_pieces_at(shape, k0[live], k1[live], L[live], r[live], uniform, graded, n)
        z = zf + zp + zl
        x[live], y[live] = z.real, z.imag
    return x, y, heading


def ramp_endpose(
    shape: RampShape,
    k0: float,
    k1: float,
    L: float,
    r: float,
    graded: int = GRADED_LEVELS,
    n: int = NODES_PER_PANEL,
    uniform: int = UNIFORM_PANELS,
) -> tuple[float, float, float]:
    """End pose (x, y, heading) of one ramp (see :func:`ramp_endposes`)."""
    x, y, h = ramp_endposes(shape, [k0], [k1], [L], [r], graded, n, uniform)
    return float(x[0]), float(y[0]), float(h[0])


def square_integrals(shape: RampShape, k0: float, k1: float, L: float, r: float) -> tuple[float, float]:
    """(int k^2 ds, int k'^2 ds) over one ramp, in closed form from J(1), int beta^2, int H^2.

    End pieces: k = k0 + S r H(x) and k1 - S r H(x); plateau: k linear from k0 + S r/2 to
    k1 - S r/2 over P = L - 2r (its integral of k^2 is P (a^2 + a b + b^2) / 3).
    """
    S = (k1 - k0) / (L - r)
    J1, Q2, B2 = shape.J1, shape.Q2, shape.B2
    ends = r * (k0 * k0 + 2.0 * k0 * S * r * J1 + S * S * r * r * Q2) + r * (
        k1 * k1 - 2.0 * k1 * S * r * J1 + S * S * r * r * Q2
    )
    a, b = k0 + 0.5 * S * r, k1 - 0.5 * S * r
    P = L - 2.0 * r
    ik2 = ends + P * (a * a + a * b + b * b) / 3.0
    ikp2 = S * S * (P + 2.0 * r * B2)
    return ik2, ikp2
