"""The normalised turn model in the turn's length: the variable in which small turns are smooth.

A left turn of heading change d >= 0 (k_max = 1) has length l = turn_length(d) (the pose
table's law: a small turn d < L1 has peak A < 1 and two transitions of length L(A) each,
L(A) = max(A p, sqrt(A) q), d = A L(A), l = 2 L(A); a large one rises, holds k = 1 on an arc
and falls, l = d + L1).  Its end point E(d) = ch(d) e^{i d/2} is a smooth function of l,
not of d (the chord of a small turn grows like d^(1/3) at 0 under an acceleration bound,
like d^(1/2) under a rate bound), so solvers that search small turns search in l.  A large
turn ends at conj(b) + b e^{i d} with the constant b of :func:`large_turn_constant`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from .pose_table import PoseTable

__all__ = ["large_turn_constant", "longest_turn", "turn_of_length", "turn_slope", "turn_ends", "ends_dl", "L_FLOOR"]

TWO_PI = 2.0 * math.pi
#: Turn length (normalised) below which dd/dl, and the slope of E in l, are taken at L_FLOOR
#: (dd/dl is 0 at l = 0 and dE/dd infinite: their product, dE/dl = 1 there, is not).
L_FLOOR = 1e-9


def large_turn_constant(table: PoseTable) -> complex:
    """b of E(d) = conj(b) + b e^{i d} for every large left turn d >= L1 (normalised)."""
    b = table.shared.get("large_turn_constant")
    if b is None:
        L1 = table.L1
        b = complex(np.exp(-0.5j * L1) * (L1 * table.C1 - 1j * (1.0 + L1 * table.S1)))
        table.shared["large_turn_constant"] = b  # benign race: every thread computes the same
    return b


def longest_turn(table: PoseTable) -> float:
    """Length (normalised) of the turn of 2 pi: L1 + 2 pi, or a small turn where transitions are
    longer than 2 pi.  No CCC turn is longer, and :func:`turn_ends` takes a longer one as 2 pi."""
    return table.turn_length_scalar(TWO_PI)


def turn_of_length(table: PoseTable, l: npt.ArrayLike) -> np.ndarray:
    """Turn d of length l >= 0 (the inverse of PoseTable.turn_length): small below 2 L1, d = l - L1
    above (the family's length law: PoseTable.delta_of_length)."""
    return table.delta_of_length(l)


def turn_ends(table: PoseTable, ell: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Turns d (at most 2 pi) and end points E(d) = ch(d) e^{i d/2} of the left turns of lengths
    ``ell`` (the samples of core.words.ccc_bounds and core.words.ccc_occupancy)."""
    d = np.minimum(turn_of_length(table, ell), TWO_PI)
    e = np.exp(0.5j * d)
    return d, table.chord_value(d, e.real, e.imag) * e


def turn_slope(table: PoseTable, l: npt.ArrayLike) -> np.ndarray:
    """dd/dl (PoseTable.ddelta_dlength: A where the rate law binds, 1.5 A where the acceleration
    law does, 1 for large turns, for the bump), floored at its value at l = L_FLOOR so that a turn
    of length 0 keeps a usable Jacobian."""
    return table.ddelta_dlength(l, L_FLOOR)


def ends_dl(table: PoseTable, l: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d, E, dE/dl) of left turns of lengths ``l`` (1-D array): E = chord(d) e^{i d/2} and its
    slope in l, dE/dd dd/dl, both taken at max(l, L_FLOOR) (consistently: the slope of a turn of
    length 0 is 1, along its heading)."""
    l = np.asarray(l, dtype=float)
    d = turn_of_length(table, l)
    e = np.exp(0.5j * d)
    ch, dc = table.chord_cs(d, e.real, e.imag)
    E = ch * e
    slope = (dc + 0.5j * ch) * e
    low = np.flatnonzero(l < L_FLOOR)
    if low.size:  # the slope at L_FLOOR (d and dd/dl taken there alike)
        dj = turn_of_length(table, np.full(low.size, L_FLOOR))
        ej = np.exp(0.5j * dj)
        cj, dcj = table.chord_cs(dj, ej.real, ej.imag)
        slope[low] = (dcj + 0.5j * cj) * ej
    return d, E, slope * turn_slope(table, l)
