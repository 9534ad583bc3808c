"""Reference CSC solver for tests: a scan in turn length, roots polished on quadrature.

Word s1 S s2 (s = +1 for L, -1 for R; M_s the mirror y -> -y for R): turns t, q in [0, 2 pi)
with s1 t + s2 q = Th (mod 2 pi) and a straight l >= 0 end at

    p = M_{s1} E(t) + e^{i s1 t} (l + M_{s2} E(q)),

so w = e^{-i s1 t} (p - M_{s1} E(t)) - M_{s2} E(q) must be real and >= 0: one scalar equation
g = Im w = 0 in one free turn.  The free turn is scanned in its length (fine grid, E by direct
quadrature at the nodes), once with t free (q dependent) and once with q free, so that a tiny
dependent turn is a free one in the other chart.  Sign changes of g between neighbouring nodes
(where the dependent turn does not wrap) are polished by regula falsi (Illinois) on direct
quadrature; a root counts when |g| <= ROOT_TOL and l >= -LINE_TOL (times max(1, |p|)).
"""

from __future__ import annotations

import numpy as np

from .turns import TWO_PI, LengthTable, TurnModel

__all__ = ["CSCScan", "CSC_WORDS"]

CSC_WORDS = ("LSL", "RSR", "LSR", "RSL")
#: Grid step (normalised length) of the scan.
STEP = 0.004
ROOT_TOL = 1e-10
LINE_TOL = 1e-12
#: Regula-falsi steps and the bracket width (normalised length) that ends them.
ITERS = 80
XTOL = 1e-15
#: Newton steps on direct quadrature after regula falsi on the table, with the table's slope
#: by central differences of this step (normalised length).
EXACT_ITERS = 2
SLOPE_STEP = 1e-6
_SIGN = {"L": 1.0, "R": -1.0}


def _mirror(E, s):
    return E if s > 0 else np.conj(E)


class CSCScan:
    """The scan of one tuning's turns (``model``: a :class:`reference.turns.TurnModel`)."""

    def __init__(self, model: TurnModel, step: float = STEP) -> None:
        self.model = model
        self.step = step
        self.l = np.arange(0.0, model.lmax, step)
        self.d, self.E, _, _ = model.end_l(self.l)
        self._fast = LengthTable(model)

    def _w(self, free_l, free_is_first, s1, s2, P, TH, nodes=False, exact=True):
        """(w, first turn, second turn) at free lengths (any shape; P, TH broadcast); ``nodes``:
        the free lengths are the grid's (their ends by quadrature), the dependent turn's end from
        the Hermite table in length (seeding); else by direct quadrature (``exact``) or from that
        table."""
        m = self.model if exact else self._fast
        if nodes:
            d, E = self.d[None, :], self.E[None, :]
        else:
            d, E, _, _ = m.end_l(np.ravel(free_l))
            d, E = d.reshape(np.shape(free_l)), E.reshape(np.shape(free_l))
        model = self._fast if nodes else m  # the dependent turn: Hermite table in l, or quadrature
        dep = lambda x: model.end_d(np.ravel(x))[0].reshape(np.shape(x))  # noqa: E731
        if free_is_first:
            t, Et = d, E
            q = np.mod(s2 * (TH - s1 * t), TWO_PI)
            Eq = dep(q)
        else:
            q, Eq = d, E
            t = np.mod(s1 * (TH - s2 * q), TWO_PI)
            Et = dep(t)
        w = np.exp(-1j * s1 * t) * (P - _mirror(Et, s1)) - _mirror(Eq, s2)
        return w, t, q

    def roots(self, P, TH, word: str, budget=None):
        """Roots of ``word`` for goals P (complex, normalised), headings TH (rad): (query index,
        length, first turn signed, straight, second turn signed), those within ``budget`` only."""
        P = np.asarray(P, dtype=complex).ravel()
        TH = np.asarray(TH, dtype=float).ravel()
        s1, s2 = _SIGN[word[0]], _SIGN[word[2]]
        bud = np.full(P.size, np.inf) if budget is None else np.asarray(budget, dtype=float)
        m = self.model
        out = []
        for first in (True, False):
            w, t, q = self._w(None, first, s1, s2, P[:, None], TH[:, None], nodes=True)
            g = w.imag
            dep = q if first else t
            length = m.l_of_d(t) + m.l_of_d(q) + np.maximum(w.real, 0.0)
            cross = (np.sign(g[:, :-1]) * np.sign(g[:, 1:]) <= 0.0) & (np.abs(np.diff(dep, axis=1)) < np.pi)
            cross &= np.minimum(length[:, :-1], length[:, 1:]) <= bud[:, None] + 0.5
            i, j = np.nonzero(cross)
            if i.size == 0:
                continue
            a, b = self.l[j].copy(), self.l[j + 1].copy()
            # the bracket's ends from the Hermite table (the end table only seeds): a sign change
            # still; the root by regula falsi on that table, then Newton steps on quadrature
            fa = self._w(a, first, s1, s2, P[i], TH[i], exact=False)[0].imag
            fb = self._w(b, first, s1, s2, P[i], TH[i], exact=False)[0].imag
            keep = np.sign(fa) * np.sign(fb) <= 0.0
            i, a, b, fa, fb = i[keep], a[keep], b[keep], fa[keep], fb[keep]
            x = self._illinois(
                lambda x, k, first=first, i=i: self._w(x, first, s1, s2, P[i[k]], TH[i[k]], exact=False)[0].imag,
                a,
                b,
                fa,
                fb,
            )
            lo, hi = np.minimum(a, b), np.maximum(a, b)
            with np.errstate(all="ignore"):
                for _ in range(EXACT_ITERS):
                    ga = self._w(x - SLOPE_STEP, first, s1, s2, P[i], TH[i], exact=False)[0].imag
                    gb = self._w(x + SLOPE_STEP, first, s1, s2, P[i], TH[i], exact=False)[0].imag
                    gx = self._w(x, first, s1, s2, P[i], TH[i])[0].imag
                    nx = x - gx * (2.0 * SLOPE_STEP) / (gb - ga)
                    x = np.where(np.isfinite(nx) & (nx >= lo) & (nx <= hi), nx, x)
            w, t, q = self._w(x, first, s1, s2, P[i], TH[i])
            scale = np.maximum(1.0, np.abs(P[i]))
            ok = (np.abs(w.imag) <= ROOT_TOL * scale) & (w.real >= -LINE_TOL * scale)
            q = np.where(q > TWO_PI - 1e-12, 0.0, q)
            t = np.where(t > TWO_PI - 1e-12, 0.0, t)
            ln = m.l_of_d(t) + m.l_of_d(q) + np.maximum(w.real, 0.0)
            ok &= ln <= bud[i]
            out.append((i[ok], ln[ok], s1 * t[ok], np.maximum(w.real, 0.0)[ok], s2 * q[ok]))
        if not out:
            e = np.zeros(0)
            return np.zeros(0, dtype=np.int64), e, e, e, e
        return tuple(np.concatenate(x) for x in zip(*out))

    @staticmethod
    def _illinois(f, a, b, fa, fb):
        """Roots of f in brackets [a, b] (fa fb <= 0), all together."""
        live = np.flatnonzero((fa != 0.0) & (fb != 0.0))
        for _ in range(ITERS):
            if live.size == 0:
                break
            ai, bi, fai, fbi = a[live], b[live], fa[live], fb[live]
            x = bi - fbi * (bi - ai) / (fbi - fai)
            x = np.where((x > np.minimum(ai, bi)) & (x < np.maximum(ai, bi)), x, 0.5 * (ai + bi))
            fx = f(x, live)
            same = np.sign(fx) == np.sign(fbi)
            a[live] = np.where(same, ai, bi)
            fa[live] = np.where(same, 0.5 * fai, fbi)
            b[live], fb[live] = x, fx
            go = (fx != 0.0) & (np.abs(x - a[live]) > XTOL)
            live = live[go]
        return np.where(fa == 0.0, a, b)

    def best(self, P, TH, budget=None):
        """Per query the shortest CSC root: (length (inf if none), word, (t, l, q))."""
        P = np.atleast_1d(np.asarray(P, dtype=complex))
        n = P.size
        length = np.full(n, np.inf)
        words = [None] * n
        elems = np.full((3, n), np.nan)
        for w in CSC_WORDS:
            i, ln, t, l, q = self.roots(P, TH, w, budget)
            for k in range(i.size):
                if ln[k] < length[i[k]]:
                    length[i[k]], words[i[k]], elems[:, i[k]] = ln[k], w, (t[k], l[k], q[k])
        return length, words, elems
