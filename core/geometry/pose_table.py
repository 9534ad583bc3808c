"""The cached, immutable table of turn end poses (the matrix C_l of paper section 5).

A left turn 0 -> A -> 0 that changes heading by ``delta >= 0`` (normalised
frame, k_max = 1; right turns mirror y -> -y) is symmetric about its middle, so
its end displacement is ``chord(delta) * exp(i delta/2)``.  With
``G(beta) = int_0^1 exp(i beta H(v)) dv`` the rise of peak A over length L ends
at ``L * G(A L)`` with heading ``A L / 2``, and writing
``C(beta) + i S(beta) = exp(-i beta/2) G(beta) = int_0^1 exp(i beta (H(v) - 1/2)) dv``:

- small turn (delta < L1, the full transition's heading change): the peak A
  solves ``A * L(A) = delta`` with ``L(A) = max(A p, sqrt(A) q)`` (NOTES.md
  point 6), so ``A = min(sqrt(delta/p), (delta/q)^(2/3))``, ``L = delta / A``
  and ``chord = 2 L C(delta)``;
- large turn (delta >= L1): rise over L1, arc of angle theta = delta - L1 at
  k = 1, fall; ``chord = 2 sin(theta/2) + 2 L1 (C1 cos(theta/2) + S1 sin(theta/2))``
  with C1 = C(L1), S1 = S(L1).

So one smooth, even, entire function C(beta) (and S(beta) for rises) carries
the whole family.  The table stores C and S as piecewise quintic Hermite
interpolants (values and two derivatives from direct quadrature) on a uniform
grid of beta; the interpolation error bound is h^6 max|C^(6)| / 46080 with
|C^(6)| <= 1/64, i.e. < 1e-14 for the grid step used here, and the tests check
it against direct quadrature at random points.  The table is built once per
normalised shape, is read-only, and is held by :class:`core.geometry.table_cache.PoseTableCache`.
"""

from __future__ import annotations

import copy
import math
import weakref
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..shapes.quadrature import GRADED_LEVELS, NODES_PER_PANEL, gauss_legendre, panel_edges, shared_heading_nodes
from ..shapes.ramp_tuning import RampTuning
from ..shapes.shape import TanhTanShape
from ..shapes.tuning import Tuning

__all__ = ["PoseTable", "HeadingTable", "TurnGeometry", "BETA_MAX", "BETA_STEP"]

#: Largest heading change (rad) tabulated for small turns; beyond it, direct quadrature.
BETA_MAX = 8.0 * math.pi
#: Grid step (rad) of the beta table.
BETA_STEP = 0.05
#: Moments of :meth:`HeadingTable.edge_moments` by default: enough for the series of a heading
#: change beta up to 4 rad to 1e-18 (its terms (beta / 4)^m / m! at most).
EDGE_MOMENTS = 40
#: Chebyshev degree per panel of the H(v) table.
H_DEGREE = 16
#: Intervals of the uniform quintic-Hermite grid used to evaluate H(v) fast.
H_GRID = 2048


def _quintic_coeffs(f0, f1, d0, d1, s0, s1):
    """Coefficients (ascending powers of x in [0, 1]) of the quintic Hermite."""
    df = f1 - f0
    a3 = 10 * df - 6 * d0 - 4 * d1 - 1.5 * s0 + 0.5 * s1
    a4 = -15 * df + 8 * d0 + 7 * d1 + 1.5 * s0 - s1
    a5 = 6 * df - 3 * (d0 + d1) - 0.5 * (s0 - s1)
    return np.stack([f0, d0, 0.5 * s0, a3, a4, a5], axis=-1)


#: Up to this many points, _Quintic.value_deriv gathers whole coefficient rows (one call)
#: instead of six columns (faster for large arrays).
VD_ROWS_MAX = 64
#: Up to this many turns, PoseTable.chord_cs evaluates them one by one in plain Python
#: (the same operations: the same bits), about 2-7 times faster than its numpy branches.
FEW_CHORDS = 12
#: ... and up to this many when they mix small and large turns (both numpy branches).
FEW_MIXED_CHORDS = 40


class _Quintic:
    """Piecewise quintic Hermite on a uniform grid [0, step*n] (read-only arrays)."""

    __slots__ = ("step", "n", "coef", "_rows", "_cols", "_vd")

    def __init__(self, step: float, f: np.ndarray, d: np.ndarray, s: np.ndarray) -> None:
        self.step = step
        self.n = f.size - 1
        self.coef = _quintic_coeffs(f[:-1], f[1:], d[:-1] * step, d[1:] * step, s[:-1] * step**2, s[1:] * step**2)
        self.coef.setflags(write=False)
        self._rows = list(map(tuple, self.coef.tolist()))  # Python floats, for the scalar evaluation
        # one contiguous array per coefficient: gathering six 1-D arrays is about twice as
        # fast as gathering rows of coef and reading strided columns
        self._cols = tuple(np.ascontiguousarray(self.coef[:, k]) for k in range(6))
        for c in self._cols:
            c.setflags(write=False)
        # rows (c0 .. c5, 5 c5, 4 c4, 3 c3, 2 c2): value and derivative of a few points from one
        # gather (the products are the ones value_deriv forms, so the results are the same bits)
        cols = self._cols
        self._vd = np.ascontiguousarray(
            np.stack(cols + (5.0 * cols[5], 4.0 * cols[4], 3.0 * cols[3], 2.0 * cols[2]), axis=1)
        )
        self._vd.setflags(write=False)

    def _locate(self, x):
        u = np.asarray(x, dtype=float) / self.step
        i = np.minimum(np.maximum(u.astype(np.int64), 0), self.n - 1)
        return i, u - i

    def __call__(self, x):
        i, t = self._locate(x)
        c0, c1, c2, c3, c4, c5 = (c.take(i) for c in self._cols)
        return ((((c5 * t + c4) * t + c3) * t + c2) * t + c1) * t + c0

    def deriv(self, x):
        i, t = self._locate(x)
        _, c1, c2, c3, c4, c5 = (c.take(i) for c in self._cols)
        return ((((5.0 * c5 * t + 4.0 * c4) * t + 3.0 * c3) * t + 2.0 * c2) * t + c1) / self.step

    def value_deriv(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Value and derivative at ``x`` with one index computation and gather."""
        i, t = self._locate(x)
        if i.size <= VD_ROWS_MAX:  # few points: one gather of whole rows
            shape = t.shape
            t = t.ravel()
            c0, c1, c2, c3, c4, c5, d5, d4, d3, d2 = self._vd.take(i.ravel(), axis=0).T
            v = ((((c5 * t + c4) * t + c3) * t + c2) * t + c1) * t + c0
            d = (((d5 * t + d4) * t + d3) * t + d2) * t + c1
            return v.reshape(shape), (d / self.step).reshape(shape)
        c0, c1, c2, c3, c4, c5 = (c.take(i) for c in self._cols)
        v = ((((c5 * t + c4) * t + c3) * t + c2) * t + c1) * t + c0
        d = (((5.0 * c5 * t + 4.0 * c4) * t + 3.0 * c3) * t + 2.0 * c2) * t + c1
        return v, d / self.step

    def scalar(self, x: float) -> tuple[float, float]:
        """Value and derivative at one point, in plain Python (fast for scalars)."""
        u = x / self.step
        i = int(u)
        if i >= self.n:
            i = self.n - 1
        t = u - i
        c0, c1, c2, c3, c4, c5 = self._rows[i]
        v = ((((c5 * t + c4) * t + c3) * t + c2) * t + c1) * t + c0
        d = (((5 * c5 * t + 4 * c4) * t + 3 * c3) * t + 2 * c2) * t + c1
        return v, d / self.step


class HeadingTable:
    """H(v) = int_0^v h on [0, 1] as piecewise Chebyshev polynomials (graded panels)."""

    def __init__(self, shape: TanhTanShape) -> None:
        self.shape = shape
        edges = panel_edges()
        x, wx = gauss_legendre()
        k = np.arange(H_DEGREE + 1)
        cheb = np.cos(np.pi * (k + 0.5) / (H_DEGREE + 1))  # Chebyshev points
        a, b = edges[:-1, None], edges[1:, None]
        pts = a + (b - a) * 0.5 * (cheb + 1.0)  # (P, D+1)
        nodes, w, _ = shared_heading_nodes(shape)  # on the same edges, panel_edges()
        panel_int = (w * shape.h(nodes)).reshape(len(edges) - 1, -1).sum(1)
        start = np.concatenate([[0.0], np.cumsum(panel_int)[:-1]])
        sub = a[:, :, None] + (pts - a)[:, :, None] * x[None, None, :]
        vals = start[:, None] + (pts - a) * (shape.h(sub) * wx).sum(axis=2)
        V = np.polynomial.chebyshev.chebvander(cheb, H_DEGREE)
        self.coef = np.linalg.solve(V, vals.T).T  # (P, D+1)
        self.edges = edges
        self.coef.setflags(write=False)
        # Fast evaluator: quintic Hermite on a uniform grid from H (Chebyshev) and its
        # exact derivatives h, h' (closed forms); error <= step^6 max|h^(5)| / 46080.
        grid = np.linspace(0.0, 1.0, H_GRID + 1)
        self._fast = _Quintic(1.0 / H_GRID, self.chebyshev(grid), shape.h(grid), shape.dh(grid))

    def at_nodes(
        self, uniform: int, graded: int = GRADED_LEVELS, n: int = NODES_PER_PANEL
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(edges, nodes v (P, n), weights (P, n), H at the nodes) of the composite rule
        with ``uniform`` middle panels and ``graded`` levels at each end, ``n`` nodes per
        panel, cached per rule (read-only arrays)."""
        cache = self.__dict__.setdefault("_nodes", {})
        key = (uniform, graded, n)
        hit = cache.get(key)
        if hit is None:
            edges = panel_edges(uniform, graded)
            x, w = gauss_legendre(n)
            a, b = edges[:-1, None], edges[1:, None]
            v = a + (b - a) * x
            hit = (edges, v, (b - a) * w, self(v))
            for arr in hit:
                arr.setflags(write=False)
            if len(cache) < 64:
                cache[key] = hit
        return hit

    def edge_moments(
        self, uniform: int, graded: int = GRADED_LEVELS, n: int = NODES_PER_PANEL, terms: int = EDGE_MOMENTS
    ) -> np.ndarray:
        """S[m, j]: the composite rule of :meth:`at_nodes` applied to (H(v) - 1/4)^m over [0,
        edges[j]] (its panels before edge j), m = 0 .. ``terms``; shape (terms + 1, panels + 1),
        S[:, 0] = 0; cached per rule (read-only).  With them the rule's integral of exp(i beta H)
        up to each edge is a power series in beta (service.batch_samples.panel_tables)."""
        cache = self.__dict__.setdefault("_edge_moments", {})
        key = (uniform, graded, n, terms)
        hit = cache.get(key)
        if hit is None:
            _, _, w, H = self.at_nodes(uniform, graded, n)
            g = H - 0.25
            hit = np.zeros((terms + 1, w.shape[0] + 1))
            power = np.ones_like(g)
            for m in range(terms + 1):
                np.cumsum((power * w).sum(axis=1), out=hit[m, 1:])
                power = power * g
            hit.setflags(write=False)
            if len(cache) < 64:
                cache[key] = hit
        return hit

    def __call__(self, v: npt.ArrayLike) -> np.ndarray:
        """H(v) for v in [0, 1] (clipped); same shape as ``v``."""
        return self._fast(np.clip(np.asarray(v, dtype=float), 0.0, 1.0))

    def chebyshev(self, v: npt.ArrayLike) -> np.ndarray:
        """H(v) from the piecewise Chebyshev representation (reference, slower)."""
        v = np.clip(np.asarray(v, dtype=float), 0.0, 1.0)
        i = np.clip(np.searchsorted(self.edges, v, side="right") - 1, 0, len(self.edges) - 2)
        a, b = self.edges[i], self.edges[i + 1]
        x = 2.0 * (v - a) / (b - a) - 1.0
        c = self.coef[i]
        b1 = np.zeros_like(x)
        b2 = np.zeros_like(x)
        for j in range(H_DEGREE, 0, -1):  # Clenshaw
            b1, b2 = c[..., j] + 2.0 * x * b1 - b2, b1
        return c[..., 0] + x * b1 - b2


#: The heading tables of the shapes some pose table holds (c -> table): each depends on the shape
#: alone, so the tables of tunings that differ only in their bounds share it; kept while a table holds it.
_HEADING_TABLES: weakref.WeakValueDictionary[float, HeadingTable] = weakref.WeakValueDictionary()


def heading_table(shape: TanhTanShape) -> HeadingTable:
    """The :class:`HeadingTable` of ``shape``: built once and shared while any pose table holds it."""
    table = _HEADING_TABLES.get(shape.c)
    if table is None:
        table = _HEADING_TABLES.setdefault(shape.c, HeadingTable(shape))
    return table


@dataclass(frozen=True)
class TurnGeometry:
    """One left turn in the normalised frame (k_max = 1).

    delta: heading change (rad); kind: "large" or "small"; peak: peak curvature A;
    transition: length of each of its two transitions; arc: length held at k = 1;
    length: total length; chord: distance start -> end (along heading delta/2).
    """

    delta: float
    kind: str
    peak: float
    transition: float
    arc: float
    length: float
    chord: float
    rise: complex = 0j  # end displacement of the rise (its heading change is peak*transition/2)


class PoseTable:
    """Turn end poses for one normalised shape; immutable once built.

    The turn model of the bump family; ``core.ramp_table.RampPoseTable`` is the ramp's, with
    the same interface (the word solvers see a turn only through it).
    """

    #: The transition family, and the kind of the path segments of its transitions.
    family = "bump"
    transition_kind = "transition"
    #: The tuning (a RampTuning in core.geometry.ramp_table.RampPoseTable).
    tuning: Tuning | RampTuning

    def __init__(self, tuning: Tuning) -> None:
        self.tuning = tuning
        #: Lazily built extras shared by every scaled view of this table.
        self.shared: dict = {}
        self.key = tuning.key
        self.c = tuning.c
        self.p = tuning.p_hat
        self.q = tuning.q_hat
        self.L1 = tuning.length_hat(1.0)
        shape = tuning.shape
        self._v, self._w, H = shared_heading_nodes(shape)
        self._Hc = H - 0.5
        self.beta_max = min(BETA_MAX, self.L1) if self.L1 > 0 else 0.0
        n = max(4, int(math.ceil(max(self.beta_max, BETA_STEP) / BETA_STEP)))
        step = max(self.beta_max, BETA_STEP) / n
        beta = step * np.arange(n + 1)
        C, dC, d2C, S, dS, d2S = self._direct(beta)
        self._C = _Quintic(step, C, dC, d2C)
        self._S = _Quintic(step, S, dS, d2S)
        c1, _, _, s1, _, _ = self._direct(np.array([self.L1]))
        self.C1, self.S1 = float(c1[0]), float(s1[0])
        self.heading = heading_table(shape)
        # The direct reversal +1 -> -1 (Eq. 10) over L2 = L(2): its end displacement
        # (its heading change is 0) and the heading change over its first half.
        self.L2 = tuning.length_hat(2.0)
        from ..shapes.quadrature import transition_endpose

        xr, yr, _ = transition_endpose(shape, 1.0, -1.0, self.L2)
        self.z_rev = complex(xr, yr)
        self.rev_half = self.L2 * (0.5 - 2.0 * float(self.heading(0.5)))
        d = np.linspace(0.0, 2.0 * math.pi, 257)
        #: Largest |chord| of a turn up to a full circle (normalised): the turns' reach.
        self.reach = float(np.max(np.abs(self.chord(d)[0]))) * (1.0 + 1e-3)
        self.z_rise = self.L1 * complex(math.cos(0.5 * self.L1), math.sin(0.5 * self.L1)) * complex(self.C1, self.S1)
        self._half_l1 = (math.cos(0.5 * self.L1), math.sin(0.5 * self.L1))

    def with_tuning(self, tuning: Tuning | RampTuning) -> PoseTable:
        """This table for another tuning of the same normalised shape (another k_max).

        The arrays are shared (they depend only on the normalised shape); only the
        tuning, which carries the scale, differs.
        """
        if tuning is self.tuning or tuning == self.tuning:
            return self
        if tuning.key != self.key:
            raise ValueError("with_tuning needs a tuning of the same normalised shape")
        view = copy.copy(self)
        view.tuning = tuning
        return view

    # -- the family's pieces and length variable ------------------------------------
    def transition(self, length: float, k0: float, k1: float, k_max: float, dz: complex | None = None) -> tuple:
        """The path piece of a transition k0 -> k1 (1/m) over ``length`` (m) of this family
        (``dz``: its end displacement in its own frame when known, complex m)."""
        if dz is None:
            return ("transition", length, k0, k1)
        return ("transition", length, k0, k1, dz)

    def delta_of_length(self, l: npt.ArrayLike) -> np.ndarray:
        """Turn d (rad) of normalised length l >= 0 (the inverse of turn_length): small below
        2 L1 (A from the length law at L = l/2, d = A L), d = l - L1 above."""
        l = np.asarray(l, dtype=float)
        L = 0.5 * np.minimum(l, 2.0 * self.L1)
        p, q = self.p, self.q
        if p > 0 and q > 0:
            A = np.minimum(L / p, (L / q) ** 2)
        elif p > 0:
            A = L / p
        else:
            A = (L / q) ** 2
        return np.where(l < 2.0 * self.L1, np.minimum(A * L, self.L1), l - self.L1)

    def ddelta_dlength(self, l: npt.ArrayLike, floor: float) -> np.ndarray:
        """dd/dl: A where the rate law binds, 1.5 A where the acceleration law does, 1 for large
        turns; l floored at ``floor`` (the slope is 0 at l = 0)."""
        l = np.asarray(l, dtype=float)
        L = 0.5 * np.minimum(np.maximum(l, floor), 2.0 * self.L1)
        p, q = self.p, self.q
        if p > 0 and q > 0:
            ap, aq = L / p, (L / q) ** 2
            small = np.where(ap <= aq, ap, 1.5 * aq)
        elif p > 0:
            small = L / p
        else:
            small = 1.5 * (L / q) ** 2
        return np.where(l < 2.0 * self.L1, small, 1.0)

    def small_law(self, asm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(L, dL/ddelta) of small turns asm >= 0 (array; 0 where asm is 0): the transition
        length of the turn of heading change asm and its slope."""
        with np.errstate(divide="ignore", invalid="ignore"):
            Ap = np.sqrt(asm / self.p) if self.p > 0 else np.full_like(asm, np.inf)
            Aq = (asm / self.q) ** (2.0 / 3.0) if self.q > 0 else np.full_like(asm, np.inf)
            A = np.minimum(Ap, Aq)
            L = np.where(asm > 0.0, asm / A, 0.0)
            dL = np.where(asm > 0.0, np.where(Ap <= Aq, 0.5, 1.0 / 3.0) * L / asm, 0.0)
        return L, dL

    # -- direct quadrature (reference for the table) --------------------------------
    def _direct(
        self, beta: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """C, C', C'', S, S', S'' at ``beta`` by direct quadrature."""
        ph = np.outer(beta, self._Hc)
        co, si = np.cos(ph), np.sin(ph)
        w, g = self._w, self._Hc
        return (co @ w, -(si * g) @ w, -(co * g * g) @ w, si @ w, (co * g) @ w, -(si * g * g) @ w)

    def cs_direct(self, beta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(C(beta), S(beta)) by direct quadrature (for tests and beyond the table)."""
        C, _, _, S, _, _ = self._direct(np.atleast_1d(np.asarray(beta, dtype=float)))
        return C, S

    def cs(self, beta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(C(beta), S(beta)) from the table, vectorised; beta in [0, beta_max]."""
        beta = np.asarray(beta, dtype=float)
        return self._C(beta), self._S(beta)

    def cs_with_derivs(self, beta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(C, dC/dbeta, S, dS/dbeta) at ``beta >= 0`` (1-D array): from the table up to
        beta_max, by direct quadrature beyond it (only very long transitions get there)."""
        beta = np.asarray(beta, dtype=float)
        inside = beta <= self.beta_max
        x = np.where(inside, beta, 0.0)
        C, dC = self._C(x), self._C.deriv(x)
        S, dS = self._S(x), self._S.deriv(x)
        if not inside.all():
            Cd, dCd, _, Sd, dSd, _ = self._direct(beta[~inside])
            C[~inside], dC[~inside], S[~inside], dS[~inside] = Cd, dCd, Sd, dSd
        return C, dC, S, dS

    # -- turns ---------------------------------------------------------------------
    def peak_of(self, delta: float) -> float:
        """Peak curvature A of a small turn of heading change delta (< L1)."""
        cands = []
        if self.p > 0.0:
            cands.append(math.sqrt(delta / self.p))
        if self.q > 0.0:
            cands.append((delta / self.q) ** (2.0 / 3.0))
        return min(cands)

    def turn(self, delta: float) -> TurnGeometry:
        """Geometry of a left turn of heading change ``delta >= 0`` (rad)."""
        delta = float(delta)
        if delta <= 0.0:
            return TurnGeometry(0.0, "small", 0.0, 0.0, 0.0, 0.0, 0.0, 0j)
        if delta < self.L1:
            A = self.peak_of(delta)
            L = delta / A
            if delta <= self.beta_max:
                C, S = self._C.scalar(delta)[0], self._S.scalar(delta)[0]
            else:
                Cd, Sd = self.cs_direct(delta)
                C, S = float(Cd[0]), float(Sd[0])
            h = 0.5 * delta
            rise = L * complex(math.cos(h), math.sin(h)) * complex(C, S)
            return TurnGeometry(delta, "small", A, L, 0.0, 2.0 * L, 2.0 * L * C, rise)
        theta = delta - self.L1
        h = 0.5 * theta
        chord = 2.0 * math.sin(h) + 2.0 * self.L1 * (self.C1 * math.cos(h) + self.S1 * math.sin(h))
        return TurnGeometry(delta, "large", 1.0, self.L1, theta, 2.0 * self.L1 + theta, chord, self.z_rise)

    def chord_scalar(self, delta: float) -> tuple[float, float]:
        """(chord, dchord/ddelta) of one left turn, in plain Python (fast for scalars)."""
        if delta < self.L1:
            if delta <= 0.0:
                return 0.0, math.inf
            ap = math.sqrt(delta / self.p) if self.p > 0 else math.inf
            aq = (delta / self.q) ** (2.0 / 3.0) if self.q > 0 else math.inf
            A = min(ap, aq)
            L = delta / A
            dL = (0.5 if ap <= aq else 1.0 / 3.0) * L / delta
            if delta <= self.beta_max:
                C, dC = self._C.scalar(delta)
            else:
                Cd, dCd, _, _, _, _ = self._direct(np.array([delta]))
                C, dC = float(Cd[0]), float(dCd[0])
            return 2.0 * L * C, 2.0 * (dL * C + L * dC)
        h = 0.5 * (delta - self.L1)
        sn, cs = math.sin(h), math.cos(h)
        return (2.0 * sn + 2.0 * self.L1 * (self.C1 * cs + self.S1 * sn), cs + self.L1 * (self.S1 * cs - self.C1 * sn))

    def chord_scalar_cs(self, delta: float, ch: float, sh: float) -> tuple[float, float]:
        """:meth:`chord_scalar` given cos(delta/2), sin(delta/2): no trigonometric call."""
        if delta < self.L1:
            return self.chord_scalar(delta)
        cl, sl = self._half_l1
        sn = sh * cl - ch * sl  # sin((delta - L1)/2)
        cs = ch * cl + sh * sl  # cos((delta - L1)/2)
        return (2.0 * sn + 2.0 * self.L1 * (self.C1 * cs + self.S1 * sn), cs + self.L1 * (self.S1 * cs - self.C1 * sn))

    def chord_cs(self, d: np.ndarray, ch: np.ndarray, sh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(chord, dchord/ddelta) of left turns d >= 0 given cos(d/2), sin(d/2).

        The large-turn branch rotates (cos, sin)(d/2) by the constant L1/2 instead of
        calling sin/cos again; the small-turn branch uses the length law in closed
        form and one interpolation of C (value and derivative together).
        """
        L1 = self.L1
        few = type(d) is np.ndarray and d.size <= FEW_MIXED_CHORDS and d.shape == np.shape(ch) == np.shape(sh)
        if few and d.size <= FEW_CHORDS:
            return self._few_chords(d, ch, sh)
        hi = min(L1, self.beta_max)
        small = d < L1
        ns = np.count_nonzero(small)
        if few and 0 < ns < small.size:  # both branches and a merge: more numpy calls still
            return self._few_chords(d, ch, sh)
        if ns and ns == small.size:  # small turns only: no large-turn branch
            return self._small_chord(np.minimum(np.maximum(d, 1e-300), hi))
        cl, sl = self._half_l1
        sn = sh * cl - ch * sl  # sin((d - L1)/2)
        cs = ch * cl + sh * sl  # cos((d - L1)/2)
        big_c = 2.0 * sn + 2.0 * L1 * (self.C1 * cs + self.S1 * sn)
        big_d = cs + L1 * (self.S1 * cs - self.C1 * sn)
        if ns == 0:
            return big_c, big_d
        if 4 * ns < small.size:  # a minority of small turns: compute only those
            c, dc = self._small_chord(np.minimum(np.maximum(d[small], 1e-300), hi))
            big_c = np.array(big_c, dtype=float, copy=True)
            big_d = np.array(big_d, dtype=float, copy=True)
            big_c[small], big_d[small] = c, dc
            return big_c, big_d
        c, dc = self._small_chord(np.minimum(np.maximum(d, 1e-300), hi))
        return np.where(small, c, big_c), np.where(small, dc, big_d)

    def chord_value(self, d: np.ndarray, ch: np.ndarray, sh: np.ndarray) -> np.ndarray:
        """The chord of :meth:`chord_cs` without its slope (the same bits, fewer operations)."""
        if not (type(d) is np.ndarray and d.size > FEW_MIXED_CHORDS):
            return self.chord_cs(d, ch, sh)[0]
        L1 = self.L1
        hi = min(L1, self.beta_max)
        small = d < L1
        ns = np.count_nonzero(small)
        if ns == small.size:  # small turns only: no large-turn branch
            return self._small_chord_value(np.minimum(np.maximum(d, 1e-300), hi))
        cl, sl = self._half_l1
        sn = sh * cl - ch * sl  # sin((d - L1)/2)
        cs = ch * cl + sh * sl  # cos((d - L1)/2)
        big_c = 2.0 * sn + 2.0 * L1 * (self.C1 * cs + self.S1 * sn)
        if ns == 0:
            return big_c
        if 4 * ns < small.size:
            big_c = np.array(big_c, dtype=float, copy=True)
            big_c[small] = self._small_chord_value(np.minimum(np.maximum(d[small], 1e-300), hi))
            return big_c
        return np.where(small, self._small_chord_value(np.minimum(np.maximum(d, 1e-300), hi)), big_c)

    def _small_chord_value(self, ds):
        """The chord of :meth:`_small_chord` alone (its operations for the value)."""
        p, q = self.p > 0, self.q > 0
        if p and not q:
            L = np.sqrt(ds * self.p)
        elif q and not p:
            L = np.cbrt(ds) * self.q ** (2.0 / 3.0)
        else:
            Lp = np.sqrt(ds * self.p) if p else np.zeros_like(ds)
            Lq = np.cbrt(ds) * self.q ** (2.0 / 3.0) if q else np.zeros_like(ds)
            L = np.maximum(Lp, Lq)
        return 2.0 * L * self._C(ds)

    def _few_chords(self, d, ch, sh):
        """:meth:`chord_cs` of a few turns, one at a time in plain Python: the same operations on
        the same values (so the same bits), without the fixed cost of a dozen numpy calls."""
        L1 = self.L1
        hi = min(L1, self.beta_max)
        cl, sl = self._half_l1
        C1, S1, p, q = self.C1, self.S1, self.p, self.q
        rate, accel = p > 0, q > 0
        if accel:  # numpy's cbrt (not math.cbrt, which can differ in the last bit), all at once
            cube = np.cbrt(np.minimum(np.maximum(d, 1e-300), hi)).ravel().tolist()
            q23 = q ** (2.0 / 3.0)
        vd = self._C.scalar
        cs_out, dc_out = [], []
        for k, (a, c, s) in enumerate(zip(d.ravel().tolist(), np.ravel(ch).tolist(), np.ravel(sh).tolist())):
            if a < L1:  # as _small_chord
                ds = min(max(a, 1e-300), hi)
                if rate and not accel:
                    L = math.sqrt(ds * p)
                    dL = 0.5 * L / ds
                elif accel and not rate:
                    L = cube[k] * q23
                    dL = (1.0 / 3.0) * L / ds
                else:
                    Lp = math.sqrt(ds * p) if rate else 0.0
                    Lq = cube[k] * q23 if accel else 0.0
                    L = Lp if Lp >= Lq else Lq
                    dL = (0.5 if Lp >= Lq else 1.0 / 3.0) * L / ds
                C, dC = vd(ds)
                cs_out.append(2.0 * L * C)
                dc_out.append(2.0 * (dL * C + L * dC))
            else:  # the large-turn branch of chord_cs
                sn = s * cl - c * sl
                cs = c * cl + s * sl
                cs_out.append(2.0 * sn + 2.0 * L1 * (C1 * cs + S1 * sn))
                dc_out.append(cs + L1 * (S1 * cs - C1 * sn))
        return np.array(cs_out).reshape(d.shape), np.array(dc_out).reshape(d.shape)

    def _small_chord(self, ds):
        """(chord, dchord/ddelta) of small turns 0 < ds <= min(L1, beta_max).

        :meth:`_few_chords` repeats these operations one turn at a time; a test holds the
        two to the same bits (a change here goes there too).
        """
        p, q = self.p > 0, self.q > 0
        if p and not q:  # the rate law alone: L = sqrt(d p)
            L = np.sqrt(ds * self.p)
            dL = 0.5 * L / ds
        elif q and not p:  # the acceleration law alone: L = cbrt(d) q^(2/3)
            L = np.cbrt(ds) * self.q ** (2.0 / 3.0)
            dL = (1.0 / 3.0) * L / ds
        else:
            Lp = np.sqrt(ds * self.p) if p else np.zeros_like(ds)
            Lq = np.cbrt(ds) * self.q ** (2.0 / 3.0) if q else np.zeros_like(ds)
            rate = Lp >= Lq  # L = max(sqrt(d p), cbrt(d) q^(2/3))
            L = np.maximum(Lp, Lq)
            dL = np.where(rate, 0.5, 1.0 / 3.0) * L / ds
        C, dC = self._C.value_deriv(ds)
        return 2.0 * L * C, 2.0 * (dL * C + L * dC)

    def turn_length_scalar(self, d: float) -> float:
        """Length of one left turn d >= 0 (normalised), in plain Python (see :meth:`turn_length`)."""
        if d >= self.L1:
            return self.L1 + d
        if d <= 0.0:
            return 0.0
        lp = math.sqrt(d * self.p) if self.p > 0 else 0.0
        lq = d ** (1.0 / 3.0) * self.q ** (2.0 / 3.0) if self.q > 0 else 0.0
        return 2.0 * max(lp, lq)

    def turn_length(self, d: npt.ArrayLike) -> np.ndarray:
        """Vectorised length of left turns d >= 0 (normalised): 2 L(A) small, L1 + d large."""
        d = np.asarray(d, dtype=float)
        small = d < self.L1
        ds = np.maximum(np.where(small, d, 0.0), 0.0)
        Lp = np.sqrt(ds * self.p) if self.p > 0 else np.zeros_like(ds)
        Lq = np.cbrt(ds) * self.q ** (2.0 / 3.0) if self.q > 0 else np.zeros_like(ds)
        return np.where(small, 2.0 * np.maximum(Lp, Lq), self.L1 + d)

    def chord(self, delta: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised (chord, dchord/ddelta, length) of left turns, delta >= 0 (rad)."""
        d = np.atleast_1d(np.asarray(delta, dtype=float))
        small = d < self.L1
        ds = np.where(small, np.maximum(d, 0.0), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            Ap = np.sqrt(ds / self.p) if self.p > 0 else np.full_like(ds, np.inf)
            Aq = (ds / self.q) ** (2.0 / 3.0) if self.q > 0 else np.full_like(ds, np.inf)
            A = np.minimum(Ap, Aq)
            L = np.where(ds > 0, ds / A, 0.0)
            # dL/ddelta = L/(2 delta) where the rate law binds, L/(3 delta) for accel.
            dL = np.where(ds > 0, np.where(Ap <= Aq, 0.5, 1.0 / 3.0) * L / ds, np.inf)
        inside = ds <= self.beta_max
        C = self._C(np.where(inside, ds, 0.0))
        dC = self._C.deriv(np.where(inside, ds, 0.0))
        if not inside.all():  # small turns past the table (only for very long transitions)
            Cb, dCb, _, _, _, _ = self._direct(ds[~inside])
            C[~inside], dC[~inside] = Cb, dCb
        ch_s = 2.0 * L * C
        dch_s = 2.0 * (dL * C + L * dC)
        th = np.where(small, 0.0, d - self.L1) * 0.5
        sn, cs = np.sin(th), np.cos(th)
        ch_l = 2.0 * sn + 2.0 * self.L1 * (self.C1 * cs + self.S1 * sn)
        dch_l = cs + self.L1 * (self.S1 * cs - self.C1 * sn)
        length = np.where(small, 2.0 * L, self.L1 + d)
        shape = np.shape(delta)
        return (
            np.where(small, ch_s, ch_l).reshape(shape),
            np.where(small, dch_s, dch_l).reshape(shape),
            length.reshape(shape),
        )
