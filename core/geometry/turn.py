"""Turns 0 -> +-A -> 0 of any heading change, as path pieces (paper section 4).

A large turn (|delta| >= L1, the heading change of the two full transitions)
rises to k_max, holds it on an arc and falls back; a small turn uses a lower
peak A < k_max and the transition length L(A) of NOTES.md point 6, so that the
curvature, its rate and its acceleration bounds all hold however small the
turn (the paper's Eq. 11 scaling breaks the acceleration bound as A -> 0).
The map delta -> turn is continuous and monotone: the peak grows with delta up
to k_max at delta = L1, after which the arc grows.  Geometry comes from the
pose table (normalised frame) and is scaled by 1/k_max here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .pose_table import PoseTable

__all__ = ["TurnInfo", "turn_pieces", "rise_pieces"]


@dataclass(frozen=True)
class TurnInfo:
    """A turn as reported to callers: direction "L"/"R", signed angle (rad),
    kind "large"/"small", peak curvature (1/m), transition length (m), length (m)."""

    direction: str
    angle: float
    kind: str
    peak_curvature: float
    transition_length: float
    length: float


def turn_pieces(table: PoseTable, angle: float, k_max: float) -> tuple[list[tuple], TurnInfo]:
    """Pieces (kind, length m, k0, k1) of a turn of signed heading change ``angle``.

    Returns ``(pieces, TurnInfo)``; a zero angle gives no pieces.
    """
    sign = 1.0 if angle >= 0.0 else -1.0
    g = table.turn(abs(angle))
    L = g.transition / k_max
    A = sign * g.peak * k_max
    # closed-form displacements from the table, in each transition's own frame:
    # the fall is the rise run backwards, e^{i phi} conj(rise) with phi its heading change
    rise = g.rise / k_max
    half = 0.5 * g.peak * g.transition
    fall = complex(math.cos(half), math.sin(half)) * rise.conjugate()
    if sign < 0:
        rise, fall = rise.conjugate(), fall.conjugate()
    # (the transitions as pieces of the table's family: core.pose_table.PoseTable.transition)
    if g.kind == "small":
        pieces = [table.transition(L, 0.0, A, k_max, rise), table.transition(L, A, 0.0, k_max, fall)] if L > 0 else []
    else:
        pieces = [
            table.transition(L, 0.0, A, k_max, rise),
            ("arc", g.arc / k_max, A, A),
            table.transition(L, A, 0.0, k_max, fall),
        ]
    info = TurnInfo("L" if sign > 0 else "R", float(angle), g.kind, abs(A), L, g.length / k_max)
    return pieces, info


def rise_pieces(table: PoseTable, k_max: float, sign: float = 1.0) -> list[tuple]:
    """The full-amplitude transition 0 -> sign*k_max."""
    return [table.transition(table.L1 / k_max, 0.0, sign * k_max, k_max)]
