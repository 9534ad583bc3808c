"""Reference CCC solver for tests: a dense scan in turn length, polished by Newton on quadrature.

L R L words joined at zero curvature (R L R is the mirror image: goal conj(p), heading -Th):
turns d1, -d2, d3 in [0, 2 pi) with d1 - d2 + d3 = Th (mod 2 pi) end at

    z = E(d1) + e^{i d1} conj(E(d2)) + e^{i (d1 - d2)} E(d3)

(E from :mod:`reference.turns`).  Two turns are free and the third follows from the heading.  A
turn is scanned in its length l, in which E is smooth: a tiny turn of d has l ~ d^(1/3) (or
d^(1/2)) and sits one or two cells from l = 0 instead of in the first cell of a grid in d.  The
dependent turn's E is not smooth in the free lengths where that turn is tiny, so every word is
scanned in three charts, (l1, l2), (l1, l3) and (l2, l3), each with the third turn dependent:
a root whose turns are not all tiny has a chart where the dependent turn is not tiny.

In each chart the residual |z - p| on the grid (the dependent turn's E linearly interpolated
from a fine table in d: for seeding only) gives local minima; the minima below a few cells'
worth of residual seed a damped 2-D Newton in the two free lengths, on direct quadrature with
analytic derivatives; a seed counts only when its end reaches the goal to ROOT_TOL.

With a budget (per query, normalised length) only cells and roots that can be shorter are kept:
the reference looks for paths shorter than an answer, not for every root.
"""

from __future__ import annotations

import numpy as np

from .turns import TWO_PI, EndTable, LengthTable, TurnModel

__all__ = ["CCCScan", "ROOT_TOL", "STEP"]

#: Grid step (normalised length) of the scans.
STEP = 0.04
#: Nodes of the table in d that seeds the dependent turn's end point (a power of 2).
D_TABLE = 1 << 16
#: Residual (normalised, times max(1, |p|)) at which a polished root reaches the goal.
ROOT_TOL = 1e-10
#: Newton steps, the largest step (normalised length), and the residual that stops a seed.
ITERS = 40
MAX_STEP = 0.25
DONE = 1e-15
EXACT_ITERS = 2
#: Seeds the table's Newton brought this near the goal (times max(1, |p|)) take the exact steps.
NEAR = 1e-6
#: Seeds whose roots on the table agree to this (rad) in d1 and d2 are polished once.
SAME_ROOT = 1e-7
#: A local minimum seeds Newton when its residual is below SEED_CELLS cells times (1 + its length).
SEED_CELLS = 3.0
#: Most seeds per query, word and chart (the smallest residuals first).
MAX_SEEDS = 12
#: Queries scanned together (memory: about 12 arrays of (CHUNK, n, n) complex).
CHUNK = 16
# sign of each turn in d1 - d2 + d3 = B; the charts as (free a, free b, dependent c)
SIGMA = (1.0, -1.0, 1.0)
CHARTS = ((0, 1, 2), (0, 2, 1), (1, 2, 0))


class CCCScan:
    """The scan of one tuning's turns (``model``: a :class:`reference.turns.TurnModel`)."""

    def __init__(self, model: TurnModel, step: float = STEP) -> None:
        self.model = model
        self.step = step
        self.l = np.arange(0.0, model.lmax, step)
        self.d, self.E, _, _ = model.end_l(self.l)
        self._fast = LengthTable(model)
        self._dep = EndTable(self._fast, D_TABLE)
        self._parts = self._chart_parts()

    # -- seeding ---------------------------------------------------------------------------
    def _chart_parts(self):
        """The query-independent parts of z on each chart's grid, (n, n) arrays (row i: the first
        free turn's node, column j: the second's), in single precision (seeding only):

        (l1, l2), d3 = B - D, D = d1 - d2:  z = A + R E(d3),  A = E1 + e^{i d1} conj(E2), R = e^{i D};
        (l1, l3), d2 = D - B, D = d1 + d3:  z = E1 + e^{i d1} conj(E(d2)) + e^{i B} e^{-i d3} E3;
        (l2, l3), d1 = B + D, D = d2 - d3:  z = E(d1) + e^{i B} W,  W = e^{i D} (conj(E2) + e^{-i d2} E3).

        The differences and sums D are kept in units of the end table's cells.
        """
        d, E = self.d, self.E
        e = np.exp(1j * d)
        rot = e[:, None] * np.conj(e)[None, :]
        k = self._dep.scale
        c64, f32 = np.complex64, np.float32
        return {
            "A": (E[:, None] + e[:, None] * np.conj(E)[None, :]).astype(c64),
            "R": rot.astype(c64),
            "W": (rot * (np.conj(E)[:, None] + np.conj(e)[:, None] * E[None, :])).astype(c64),
            "D0": (k * (d[:, None] - d[None, :])).astype(f32),
            "D1": (k * (d[:, None] + d[None, :])).astype(f32),
            "E": E.astype(c64),
            "e": e.astype(c64),
            "F3": (np.conj(e) * E).astype(c64),
        }

    def _chart_residual2(self, ci, Q, B, n):
        """|z - Q|^2 on the first n x n cells of chart ci, (nq, n, n), single precision."""
        c = self._parts
        sl = (None, slice(0, n), slice(0, n))
        Bq = (B * self._dep.scale).astype(np.float32)[:, None, None]
        table, index = self._dep.E64, self._dep.index
        eB = np.exp(1j * B).astype(np.complex64)[:, None, None]
        if ci == 0:
            z = c["A"][sl] + c["R"][sl] * table[index(Bq - c["D0"][sl])]
        elif ci == 1:
            z = c["e"][None, :n, None] * np.conj(table[index(c["D1"][sl] - Bq)])
            z += c["E"][None, :n, None] + eB * c["F3"][None, None, :n]
        else:
            z = table[index(Bq + c["D0"][sl])] + eB * c["W"][sl]
        z -= Q.astype(np.complex64)[:, None, None]
        return z.real * z.real + z.imag * z.imag

    def _seeds(self, Q, B, budget):
        """Seeds (query, chart, la, lb): in every chart, the local minima of |z - Q| on the cells
        whose free turns are within the query's budget (queries by budget, a square per chunk)."""
        out = []
        h = self.step
        order = np.argsort(budget, kind="stable")
        for s in range(0, Q.size, CHUNK):
            qs = order[s : s + CHUNK]
            reach = budget[qs] + 6.0 * h  # the free turns' lengths at most
            n = min(self.l.size, int(np.searchsorted(self.l, reach.max(), side="right")) + 1)
            ll = self.l[:n].astype(np.float32)
            cut = (SEED_CELLS * h * (1.0 + reach)) ** 2
            # outside the budget: at the cut (never a seed, and never below a neighbour inside)
            out_of = (ll[:, None] + ll[None, :])[None] > reach.astype(np.float32)[:, None, None]
            for ci in range(len(CHARTS)):
                r = self._chart_residual2(ci, Q[qs], B[qs], n)
                low = r <= cut.astype(np.float32)[:, None, None]
                low &= ~out_of
                # a local minimum: no neighbour (of the 8 inside the grid) is smaller
                for a, b in ((slice(1, None), slice(None, -1)), (slice(None, -1), slice(1, None))):
                    low[:, a, :] &= r[:, a, :] <= r[:, b, :]
                    low[:, :, a] &= r[:, :, a] <= r[:, :, b]
                    low[:, a, a] &= r[:, a, a] <= r[:, b, b]
                    low[:, a, b] &= r[:, a, b] <= r[:, b, a]
                t, ia, ib = np.nonzero(low)
                if t.size == 0:
                    continue
                rv = r[t, ia, ib]
                k = np.lexsort((rv, t))
                t, ia, ib = t[k], ia[k], ib[k]
                first = np.r_[0, np.flatnonzero(np.diff(t)) + 1]
                rank = np.arange(t.size) - np.repeat(first, np.diff(np.r_[first, t.size]))
                keep = rank < MAX_SEEDS
                out.append((qs[t[keep]], np.full(keep.sum(), ci), self.l[ia[keep]], self.l[ib[keep]]))
        if not out:
            e = np.zeros(0)
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), e, e
        return tuple(np.concatenate(x) for x in zip(*out))

    # -- polishing -------------------------------------------------------------------------
    def _end(self, chart_idx, la, lb, B, exact: bool = False):
        """Turns (3, K), end z and its derivatives wrt the free lengths, for each seed (``exact``:
        by direct quadrature, else from the Hermite table)."""
        m = self.model if exact else self._fast
        K = la.size
        d = np.empty((3, K))
        E = np.empty((3, K), dtype=complex)
        dE = np.empty((3, K), dtype=complex)  # dE/dl for free turns, dE/dd for the dependent one
        g = np.ones((3, K))  # dd/dl of the free turns
        dep = np.empty(K, dtype=np.int64)
        free = np.empty((2, K), dtype=np.int64)
        for ci, (a, b, c) in enumerate(CHARTS):
            k = np.flatnonzero(chart_idx == ci)
            if k.size == 0:
                continue
            for idx, l in ((a, la[k]), (b, lb[k])):
                dd, EE, dEE, gg = m.end_l(l)
                d[idx, k], E[idx, k], dE[idx, k], g[idx, k] = dd, EE, dEE, gg
            dc = np.mod((B[k] - SIGMA[a] * d[a, k] - SIGMA[b] * d[b, k]) / SIGMA[c], TWO_PI)
            dc = np.where(dc > TWO_PI - 1e-12, 0.0, dc)
            EE, dEE = m.end_d(dc)
            d[c, k], E[c, k], dE[c, k] = dc, EE, dEE
            dep[k], free[0, k], free[1, k] = c, a, b
        e1 = np.exp(1j * d[0])
        e12 = np.exp(1j * (d[0] - d[1]))
        z = E[0] + e1 * np.conj(E[1]) + e12 * E[2]
        pre = (lambda X: X, lambda X: e1 * np.conj(X), lambda X: e12 * X)
        rot = (1j * (z - E[0]), -1j * e12 * E[2], np.zeros(K, dtype=complex))
        cols = np.arange(K)
        own = np.stack([pre[j](dE[j]) for j in range(3)])  # E' terms (l- or d-form)
        rots = np.stack(rot)
        sig = np.array(SIGMA)
        dz_dc = own[dep, cols] + rots[dep, cols]  # dz/dd of the dependent turn
        J = []
        for f in free:
            J.append(own[f, cols] + g[f, cols] * (rots[f, cols] - sig[f] / sig[dep] * dz_dc))
        return d, z, J[0], J[1]

    def polish(self, chart_idx, la, lb, Q, B, scale, group=None):
        """Newton from the seeds, on the Hermite table and then, for the seeds it brought within
        NEAR of the goal, EXACT_ITERS steps on direct quadrature (one seed per root: seeds of one
        ``group`` whose turns agree to SAME_ROOT rad are one); returns (d (3, K), ok) with ok where
        the end reaches Q to ROOT_TOL (direct quadrature)."""
        la, lb = la.astype(float).copy(), lb.astype(float).copy()
        with np.errstate(all="ignore"):
            self._newton(chart_idx, la, lb, Q, B, scale, np.arange(la.size), ITERS, False)
            dt, z, _, _ = self._end(chart_idx, la, lb, B)
            near = np.flatnonzero(np.abs(z - Q) <= NEAR * scale)
            g = np.zeros(la.size, dtype=np.int64) if group is None else group
            key = np.stack([g[near], np.round(dt[0, near] / SAME_ROOT), np.round(dt[1, near] / SAME_ROOT)])
            near = near[np.unique(key, axis=1, return_index=True)[1]]
            self._newton(chart_idx, la, lb, Q, B, scale, near, EXACT_ITERS, True)
            ok = np.zeros(la.size, dtype=bool)
            d = np.full((3, la.size), np.nan)
            if near.size:
                dn, z, _, _ = self._end(chart_idx[near], la[near], lb[near], B[near], exact=True)
                d[:, near] = dn
                ok[near] = np.abs(z - Q[near]) <= ROOT_TOL * scale[near]
        return d, ok

    def _newton(self, chart_idx, la, lb, Q, B, scale, act, iters, exact):
        """Damped Newton steps on the seeds ``act`` (la, lb updated in place)."""
        top = self.model.lmax - 1e-12
        for _ in range(iters):
            if act.size == 0:
                break
            _, z, Ja, Jb = self._end(chart_idx[act], la[act], lb[act], B[act], exact)
            F = z - Q[act]
            det = Ja.real * Jb.imag - Jb.real * Ja.imag
            sa = -(Jb.imag * F.real - Jb.real * F.imag) / det
            sb = -(-Ja.imag * F.real + Ja.real * F.imag) / det
            norm = np.hypot(sa, sb)
            good = np.isfinite(norm) & ~(np.abs(F) < DONE * scale[act])
            k = np.where(norm > MAX_STEP, MAX_STEP / np.where(good, norm, 1.0), 1.0)
            na = np.clip(la[act] + k * sa, 0.0, top)
            nb = np.clip(lb[act] + k * sb, 0.0, top)
            moved = good & ((na != la[act]) | (nb != lb[act]))
            la[act] = np.where(good, na, la[act])
            lb[act] = np.where(good, nb, lb[act])
            act = act[moved]

    # -- public ----------------------------------------------------------------------------
    def roots(self, P, TH, word: str, budget=None):
        """Roots of ``word`` ("LRL" or "RLR") for goals P (complex, normalised) and headings TH
        (rad): (query index, length, signed turns (3, K)), those within ``budget`` only."""
        P = np.asarray(P, dtype=complex).ravel()
        TH = np.asarray(TH, dtype=float).ravel()
        s1 = 1.0 if word == "LRL" else -1.0
        Q = P if s1 > 0 else np.conj(P)
        B = np.mod(s1 * TH, TWO_PI)
        bud = np.full(P.size, np.inf) if budget is None else np.asarray(budget, dtype=float)
        t, ci, la, lb = self._seeds(Q, B, bud)
        scale = np.maximum(1.0, np.abs(Q[t]))
        d, ok = self.polish(ci, la, lb, Q[t], B[t], scale, group=t)
        length = self.model.l_of_d(d[0]) + self.model.l_of_d(d[1]) + self.model.l_of_d(d[2])
        ok &= length <= bud[t]
        signed = np.stack([s1 * d[0], -s1 * d[1], s1 * d[2]])
        return t[ok], length[ok], signed[:, ok]

    def best(self, P, TH, budget=None):
        """Per query the shortest LRL or RLR root: (length (inf if none), word, signed turns)."""
        P = np.atleast_1d(np.asarray(P, dtype=complex))
        n = P.size
        length = np.full(n, np.inf)
        words = [None] * n
        turns = np.full((3, n), np.nan)
        for w in ("LRL", "RLR"):
            t, ln, tr = self.roots(P, TH, w, budget)
            for k in np.argsort(ln)[::-1]:  # the shortest written last
                i = t[k]
                if ln[k] < length[i]:
                    length[i], words[i], turns[:, i] = ln[k], w, tr[:, k]
        return length, words, turns
