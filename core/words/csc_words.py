"""CSC words whose two turns are both large, in closed form.

A left turn of d >= L1 (rise, arc, fall) ends at E(d) = conj(b) + b e^{i d}, with
the constant b of :func:`core.geometry.turn_model.large_turn_constant`; a right turn is its
mirror image, conj(E(d)) = b + conj(b) e^{-i d}.  With b_s = b for a left turn
and conj(b) for a right one, a turn of sign s ends at conj(b_s) + b_s e^{i s d}.

A CSC path with turns t (sign s1), q (sign s2) and straight l, from the origin
at heading 0 to p at heading Th = s1 t + s2 q, therefore ends at

    p = conj(b1) + e^{i s1 t} (b1 + l + conj(b2)) + b2 e^{i Th},

so D = p - conj(b1) - b2 e^{i Th} = e^{i s1 t} (l + c) with c = b1 + conj(b2):
|l + c| = |D| gives l = -Re c +- sqrt(|D|^2 - Im(c)^2), then e^{i s1 t} = D / (l + c)
and q = s2 (Th - s1 t).  At most two roots per word, none missed; a root counts
only where both turns are large (t, q >= L1) and l >= 0, checked by the caller on
the pose table's residual like every other root.  Where a turn is small,
:func:`core.planners.near.csc_candidates` brackets the roots on a grid of that turn.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numpy.typing import ArrayLike

from ..geometry.angles import wrap_2pi
from ..geometry.pose_table import PoseTable
from ..geometry.turn_model import large_turn_constant

__all__ = ["large_csc_roots", "closed_form_root"]

TWO_PI = 2.0 * math.pi
#: A root's straight may be this much below 0 (normalised, times max(1, |p|)) here; the
#: caller's check on the pose table's residual decides (core.planners.near.LINE_TOL).
LINE_SLACK = 1e-9


def large_csc_roots(
    table: PoseTable,
    P: np.ndarray,
    TH: np.ndarray,
    s1: ArrayLike,
    s2: ArrayLike,
    line: bool = False,
    seeds: bool = False,
) -> tuple[np.ndarray, ...]:
    """Roots with both turns large of the CSC words (signs s1, s2: arrays (W,), or (n, 1) for a
    word per query) of every query.

    ``P`` complex goals and ``TH`` goal headings (arrays (n,)) in the normalised frame.
    Returns (query index, word index, t, q) of the roots with t, q in [L1, 2 pi) and a
    straight of at least about 0 (1-D arrays); with ``line``, also the straight l (not
    clipped at 0); with ``seeds``, also the first turn t of the + root of every (query,
    word), (n, W), NaN where |D| < |Im c| (the Newton seeds of core.words.csc_newton: where a
    turn is small the root moves off the circles, by about 1e-3 rad in the median on far
    queries, against 2e-2 for the Dubins arc).
    """
    b = large_turn_constant(table)
    s1 = np.asarray(s1, dtype=float)
    s2 = np.asarray(s2, dtype=float)
    b1 = np.where(s1 > 0, b, np.conj(b))  # (W,)
    b2 = np.where(s2 > 0, b, np.conj(b))
    c = b1 + np.conj(b2)
    D = P[:, None] - np.conj(b1) - b2 * np.exp(1j * TH)[:, None]  # (n, W)
    disc = (D * np.conj(D)).real - c.imag * c.imag
    root = np.sqrt(np.maximum(disc, 0.0))
    scale = np.maximum(1.0, np.abs(P))[:, None]
    parts = []
    # l = -Re c - sqrt(...) < 0 when Re c > 0 (every tuning has Re b > 0): only the + root
    signs = (1.0,) if np.min(c.real) > LINE_SLACK * np.max(scale) else (1.0, -1.0)
    for sign in signs:
        l = -c.real + sign * root
        # s1 t = arg(D / (l + c)) = arg(D conj(l + c)) (no complex division)
        wr, wi = l + c.real, c.imag
        phi = np.arctan2(D.imag * wr - D.real * wi, D.real * wr + D.imag * wi)
        t = wrap_2pi(s1 * phi)
        q = wrap_2pi(s2 * (TH[:, None] - phi))
        ok = (disc >= 0.0) & (l >= -LINE_SLACK * scale) & (t >= table.L1) & (q >= table.L1)
        if sign < 0:
            ok &= root > 0.0  # else the + root again
        if sign > 0 and seeds:  # (none where a second root could exist, as closed_form_root)
            first = np.where(disc >= 0.0, t, np.nan) if len(signs) == 1 else np.full(t.shape, np.nan)
        i, j = np.nonzero(ok)
        parts.append((i, j, t[i, j], q[i, j], l[i, j]))
    out = parts[0] if len(parts) == 1 else tuple(np.concatenate(a) for a in zip(*parts))
    out = out if line else out[:4]
    return out + (first,) if seeds else out


def closed_form_root(
    table: PoseTable, p: complex, th: float, s1: float, s2: float
) -> tuple[float, float, float] | None:
    """(t, q, l) of the + root of the large-turn model of one CSC word (both turns on their
    circles, whatever their size; l not clipped), in plain Python, or None where it has none
    or Re c is not above 0 (large_csc_roots' values for one pair: core.words.fast_csc's seed)."""
    b = large_turn_constant(table)
    b1 = b if s1 > 0 else b.conjugate()
    b2 = b if s2 > 0 else b.conjugate()
    c = b1 + b2.conjugate()
    scale = max(1.0, abs(p))
    if not c.real > LINE_SLACK * scale:
        return None
    D = p - b1.conjugate() - b2 * cmath.exp(1j * th)
    disc = D.real * D.real + D.imag * D.imag - c.imag * c.imag
    if disc < 0.0:
        return None
    l = -c.real + math.sqrt(disc)
    if l + c == 0.0:  # D = 0 and c real (s1 = s2): every phi solves the model, no seed
        return None
    phi = cmath.phase(D / (l + c))
    return (s1 * phi) % TWO_PI, (s2 * (th - phi)) % TWO_PI, l
