"""Turns in their length: the pose table's turn model read backwards (heading change of a length).

A left turn of heading change d >= 0 is ``PoseTable.turn_length(d)`` long: 2 L(A) for a small
turn (two transitions of peak A, d = A L(A)), L1 + d for a large one.  Near d = 0 the small
turns' length law makes d grow like l^3 (the acceleration law, L(A) = sqrt(A) q) or l^2 (the
rate law alone), so the turn's end E(d) = chord(d) e^{i d/2} has an infinite slope in d at 0
while E as a function of its length l is smooth: l is the variable in which the root searches
of the near words sample and iterate small turns (core.ccc_words, core.ccc_small).

Only the length law of the tuning (p_hat, q_hat: ``L(A) = max(A p, sqrt(A) q)``) and the pose
table's chords are used here; a transition family with another length law changes :func:`d_of_l`
and :func:`dd_dl` alone.
"""

from __future__ import annotations

import numpy as np

from .pose_table import PoseTable

__all__ = ["d_of_l", "dd_dl", "ends_dl", "L_FLOOR"]

#: Turn length (normalised) below which dd/dl, and the slope of E in l, are taken at L_FLOOR
#: (dd/dl is 0 at l = 0 and dE/dd infinite: their product, dE/dl = 1 there, is not).
L_FLOOR = 1e-9


def d_of_l(table: PoseTable, l):
    """Turn d of length l >= 0 (the inverse of turn_length): small below 2 L1, d = l - L1 above."""
    l = np.asarray(l, dtype=float)
    L = 0.5 * np.minimum(l, 2.0 * table.L1)
    p, q = table.p, table.q
    if p > 0 and q > 0:
        A = np.minimum(L / p, (L / q) ** 2)
    elif p > 0:
        A = L / p
    else:
        A = (L / q) ** 2
    return np.where(l < 2.0 * table.L1, np.minimum(A * L, table.L1), l - table.L1)


def dd_dl(table: PoseTable, l):
    """dd/dl: A where the rate law binds, 1.5 A where the acceleration law does, 1 for large turns;
    floored at its value at l = L_FLOOR so that a turn of length 0 keeps a usable Jacobian."""
    l = np.asarray(l, dtype=float)
    L = 0.5 * np.minimum(np.maximum(l, L_FLOOR), 2.0 * table.L1)
    p, q = table.p, table.q
    if p > 0 and q > 0:
        ap, aq = L / p, (L / q) ** 2
        small = np.where(ap <= aq, ap, 1.5 * aq)
    elif p > 0:
        small = L / p
    else:
        small = 1.5 * (L / q) ** 2
    return np.where(l < 2.0 * table.L1, small, 1.0)


def ends_dl(table: PoseTable, l):
    """(d, E, dE/dl) of left turns of lengths ``l`` (1-D array): E = chord(d) e^{i d/2} and its
    slope in l, dE/dd dd/dl, both taken at max(l, L_FLOOR) (consistently: the slope of a turn of
    length 0 is 1, along its heading)."""
    l = np.asarray(l, dtype=float)
    d = d_of_l(table, l)
    e = np.exp(0.5j * d)
    ch, dc = table.chord_cs(d, e.real, e.imag)
    E = ch * e
    slope = (dc + 0.5j * ch) * e
    low = np.flatnonzero(l < L_FLOOR)
    if low.size:                        # the slope at L_FLOOR (d and dd/dl taken there alike)
        dj = d_of_l(table, np.full(low.size, L_FLOOR))
        ej = np.exp(0.5j * dj)
        cj, dcj = table.chord_cs(dj, ej.real, ej.imag)
        slope[low] = (dcj + 0.5j * cj) * ej
    return d, E, slope * dd_dl(table, l)
