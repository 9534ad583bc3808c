"""Turns and transitions by direct quadrature, written apart from the planner (the reference's own).

Nothing here uses core's pose table, quadrature or solvers: only the curvature law, which the
reference takes from a :class:`core.shapes.tuning.Tuning` (its ``c``, ``p_hat`` and ``q_hat``, normalised
frame k_max = 1) and the shape's formula, restated here:

    h(v) = (tanh(c tan(pi v - pi/2)) + 1) / 2,   H(v) = int_0^v h,   v in [0, 1].

A transition of peak A over length L has heading A L H(u/L) at u; the shortest transition of
amplitude A meeting the bounds has L(A) = max(A p, sqrt(A) q) (NOTES.md point 6), so a small left
turn (heading change d < L1 = max(p, q)) of transition length L has peak A = min(L/p, (L/q)^2),
heading change d = A L, length l = 2 L, and ends at

    E = L (I_H(d) + e^{i d/2} I_K(d)),   I_F(b) = int_0^1 e^{i b F(v)} dv,   K(v) = v - H(v)

(rise, then the fall: its heading gains d (v - H(v)) after the rise's d/2).  A large turn
(d >= L1) rises to 1 over L1, holds an arc of d - L1 and falls: l = L1 + d.  The turn's length l
is the variable of the reference's scans: d grows like l^3 (or l^2 with the rate law alone) at
l = 0, where E(d) is not differentiable in d but E(l) is smooth.

H at the nodes is integrated by QUADPACK (scipy.integrate.quad, adaptive Gauss-Kronrod) node to
node; the outer integrals by composite Gauss-Legendre on uniform panels (tests/reference checks
the rule against a finer one).  Right turns are mirror images (y -> -y).
"""

from __future__ import annotations

import math
import warnings
from functools import lru_cache

import numpy as np
from scipy.integrate import IntegrationWarning, quad

__all__ = ["Rule", "TurnModel", "EndTable", "LengthTable", "integrate_segments", "PANELS", "NODES"]

TWO_PI = 2.0 * math.pi
#: Uniform Gauss-Legendre panels over [0, 1] and nodes per panel (phase <= 0.5 rad per panel:
#: the rule matches a 16 x 32 one to 4e-16 for phases up to 12 rad, measured).
PANELS = 16
NODES = 24
#: Phase (rad) per panel at most, for transitions of large heading change.
PANEL_PHASE = 0.5


def _h(v: float, c: float) -> float:
    t = math.tan(math.pi * v - 0.5 * math.pi)
    return 0.5 * (math.tanh(c * t) + 1.0)


class Rule:
    """Composite Gauss-Legendre nodes v, weights w and H(v) of the shape number ``c``."""

    def __init__(self, c: float, panels: int = PANELS, nodes: int = NODES) -> None:
        x, w = np.polynomial.legendre.leggauss(nodes)
        x, w = 0.5 * (x + 1.0), 0.5 * w
        e = np.linspace(0.0, 1.0, panels + 1)
        self.v = (e[:-1, None] + np.diff(e)[:, None] * x).ravel()
        self.w = (np.diff(e)[:, None] * w).ravel()
        H = np.empty(self.v.size)
        acc, prev = 0.0, 0.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IntegrationWarning)  # (1e-17 is below what it can prove)
            for k, v in enumerate(self.v.tolist()):
                acc += quad(_h, prev, v, args=(c,), epsabs=1e-17, epsrel=1e-15, limit=200)[0]
                H[k], prev = acc, v
        self.H = H
        self.K = self.v - H

    def integral(self, beta, F):
        """(int_0^1 e^{i b F} dv, int_0^1 i F e^{i b F} dv) for each b of ``beta`` (1-D)."""
        ph = np.outer(beta, F)
        co, si = np.cos(ph), np.sin(ph)
        wf = self.w * F
        return co @ self.w + 1j * (si @ self.w), -(si @ wf) + 1j * (co @ wf)


@lru_cache(maxsize=64)
def _rule(c: float, panels: int) -> Rule:
    return Rule(c, panels)


class TurnModel:
    """Left turns of one tuning (normalised frame) by direct quadrature: E(l), E(d), lengths."""

    def __init__(self, tuning) -> None:
        self.c, self.p, self.q = float(tuning.c), float(tuning.p_hat), float(tuning.q_hat)
        self.L1 = max(self.p, self.q)
        self.rule = _rule(self.c, PANELS)
        (ih, _), (ik, _) = self.rule.integral([self.L1], self.rule.H), self.rule.integral([self.L1], self.rule.K)
        self.rise = self.L1 * complex(ih[0])  # the rise 0 -> 1 over L1
        self.fall = self.L1 * complex(ik[0])  # the fall 1 -> 0, in its own frame
        self.fall_slope = 1j * self.fall
        self.lmax = self.L1 + TWO_PI  # a turn of 2 pi

    # -- the length law ------------------------------------------------------------------
    def d_of_L(self, L):
        """Heading change d = A(L) L of a small turn of transition length L (array)."""
        L = np.asarray(L, dtype=float)
        rate = L * L / self.p if self.p > 0 else np.full(L.shape, np.inf)
        accel = L**3 / self.q**2 if self.q > 0 else np.full(L.shape, np.inf)
        return np.minimum(rate, accel)

    def dd_dL(self, L):
        L = np.asarray(L, dtype=float)
        rate = L * L / self.p if self.p > 0 else np.full(L.shape, np.inf)
        accel = L**3 / self.q**2 if self.q > 0 else np.full(L.shape, np.inf)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(
                rate <= accel,
                2.0 * L / (self.p if self.p > 0 else 1.0),
                3.0 * L * L / (self.q**2 if self.q > 0 else 1.0),
            )

    def d_of_l(self, l):
        """Heading change (rad) of the left turn of length l in [0, lmax]."""
        l = np.asarray(l, dtype=float)
        small = l < 2.0 * self.L1
        return np.where(small, np.minimum(self.d_of_L(0.5 * np.minimum(l, 2.0 * self.L1)), self.L1), l - self.L1)

    def l_of_d(self, d):
        """Length of the left turn of heading change d in [0, 2 pi)."""
        d = np.maximum(np.asarray(d, dtype=float), 0.0)
        Lp = np.sqrt(d * self.p) if self.p > 0 else np.zeros(d.shape)
        Lq = np.cbrt(d * self.q**2) if self.q > 0 else np.zeros(d.shape)
        return np.where(d < self.L1, 2.0 * np.maximum(Lp, Lq), self.L1 + d)

    # -- end points ----------------------------------------------------------------------
    def end_l(self, l):
        """(d, E, dE/dl, dd/dl) of left turns of lengths l (1-D), by direct quadrature."""
        l = np.atleast_1d(np.asarray(l, dtype=float))
        d = self.d_of_l(l)
        E = np.empty(l.shape, dtype=complex)
        dE = np.empty(l.shape, dtype=complex)
        ddl = np.ones(l.shape)
        small = l < 2.0 * self.L1
        if small.any():
            L = 0.5 * l[small]
            ds = d[small]
            ih, dih = self.rule.integral(ds, self.rule.H)
            ik, dik = self.rule.integral(ds, self.rule.K)
            eh = np.exp(0.5j * ds)
            F = ih + eh * ik
            dF = dih + eh * (0.5j * ik + dik)  # dF/dd
            g = 0.5 * self.dd_dL(L)  # dd/dl
            E[small] = L * F
            dE[small] = 0.5 * F + L * g * dF
            ddl[small] = g
        big = ~small
        if big.any():
            th = d[big] - self.L1
            e0 = complex(math.cos(0.5 * self.L1), math.sin(0.5 * self.L1))
            et = np.exp(1j * th)
            E[big] = self.rise + e0 * (-1j) * (et - 1.0) + e0 * et * self.fall
            dE[big] = e0 * et + e0 * et * self.fall_slope
        return d, E, dE, ddl

    def end_d(self, d):
        """(E, dE/dd) of left turns of heading changes d in [0, 2 pi) (1-D), by direct quadrature;
        dE/dd is infinite at d = 0."""
        d = np.atleast_1d(np.asarray(d, dtype=float))
        _, E, dE, ddl = self.end_l(self.l_of_d(d))
        with np.errstate(divide="ignore", invalid="ignore"):
            return E, np.where(ddl > 0, dE / ddl, np.inf)


class LengthTable:
    """E(l) and dE/dl as piecewise cubic Hermite interpolants in the turn length l (nodes by direct
    quadrature, breakpoints where the length law switches and at l = 2 L1, where E(l) has kinks):
    the scans' Newton and regula-falsi steps run on it, and the last steps on direct quadrature.
    ``end_l`` and ``end_d`` as :class:`TurnModel`'s."""

    def __init__(self, model: TurnModel, step: float = 2e-3) -> None:
        self.model = model
        breaks = [0.0, 2.0 * model.L1, model.lmax]
        if model.p > 0 and model.q > 0 and model.q < model.p:  # the laws switch at L = q^2 / p
            breaks.insert(1, 2.0 * model.q**2 / model.p)
        nodes = [np.linspace(a, b, max(2, int(math.ceil((b - a) / step)) + 1)) for a, b in zip(breaks[:-1], breaks[1:])]
        self.lo = np.concatenate([x[:-1] for x in nodes])  # cell starts
        self.hi = np.concatenate([x[1:] for x in nodes])
        # each cell's ends evaluated inside its own piece (a cell's end at a kink just before it)
        _, E0, D0, _ = model.end_l(self.lo)
        _, E1, D1, _ = model.end_l(self.hi - np.where(np.isin(self.hi, breaks), 1e-13, 0.0))
        h = self.hi - self.lo
        self._coef = (E0, h * D0, 3.0 * (E1 - E0) - h * (2.0 * D0 + D1), 2.0 * (E0 - E1) + h * (D0 + D1))
        self.h = h

    def end_l(self, l):
        l = np.atleast_1d(np.asarray(l, dtype=float))
        i = np.clip(np.searchsorted(self.lo, l, side="right") - 1, 0, self.lo.size - 1)
        t = (l - self.lo[i]) / self.h[i]
        c0, c1, c2, c3 = (c[i] for c in self._coef)
        E = ((c3 * t + c2) * t + c1) * t + c0
        dE = ((3.0 * c3 * t + 2.0 * c2) * t + c1) / self.h[i]
        m = self.model
        small = l < 2.0 * m.L1
        ddl = np.where(small, 0.5 * m.dd_dL(0.5 * np.minimum(l, 2.0 * m.L1)), 1.0)
        return m.d_of_l(l), E, dE, ddl

    def end_d(self, d):
        d = np.atleast_1d(np.asarray(d, dtype=float))
        _, E, dE, ddl = self.end_l(self.model.l_of_d(d))
        with np.errstate(divide="ignore", invalid="ignore"):
            return E, np.where(ddl > 0, dE / ddl, np.inf)


class EndTable:
    """E(d) of left turns at the nearest node of a uniform grid of d over [0, 2 pi) (``model`` a
    TurnModel or a LengthTable): seeds for the scans only (error <= the node spacing times |E'|,
    and more at d = 0, where E is not smooth in d; roots are polished on quadrature)."""

    def __init__(self, model, cells: int = 1 << 16) -> None:
        if cells & (cells - 1):
            raise ValueError("cells: must be a power of 2")
        self.cells = cells
        self.E = model.end_d(np.arange(cells) * (TWO_PI / cells))[0]

        self.scale = cells / TWO_PI
        self.E64 = self.E.astype(np.complex64)

    def __call__(self, d):
        """E at d in (-4 pi, 4 pi), taken mod 2 pi (any shape)."""
        return self.E[self.index(np.asarray(d) * self.scale)]

    def index(self, u):
        """Table index of the turns u / scale, u in (-2 cells, 2 cells) (float32 is enough)."""
        n = self.cells
        return (u + np.float32(0.5 + 2 * n)).astype(np.int32) & (n - 1)


# -- re-integration of a segment list ------------------------------------------------------
def integrate_segments(segments, start, c: float):
    """End pose (x, y, heading) of ``segments`` (dicts of the service's answer, or tuples
    (kind, length, k0, k1)) from ``start``: lines and arcs in closed form, transitions
    k0 -> k1 over L by this module's quadrature of e^{i (k0 u + (k1 - k0) L H(u/L))}."""
    z = complex(start[0], start[1])
    th = float(start[2])
    for g in segments:
        if isinstance(g, dict):
            kind, L, k0, k1 = g["kind"], g["length"], g["curvature_start"], g["curvature_end"]
        else:
            kind, L, k0, k1 = g
        if L <= 0.0:
            continue
        u = complex(math.cos(th), math.sin(th))
        if kind == "line" or (kind == "arc" and k0 == 0.0):
            z += L * u
        elif kind == "arc":
            z += u * (complex(math.cos(k0 * L), math.sin(k0 * L)) - 1.0) / (1j * k0)
            th += k0 * L
        else:
            phase = (abs(k0) + abs(k1)) * L
            rule = _rule(c, max(PANELS, int(math.ceil(phase / PANEL_PHASE))))
            phi = k0 * L * rule.v + (k1 - k0) * L * rule.H
            z += u * L * complex(np.sum(rule.w * np.exp(1j * phi)))
            th += 0.5 * (k0 + k1) * L
    return z.real, z.imag, th
