"""Solving many two-pose problems of one shape at once.

``solve_many`` returns, per query, what :func:`core.planner.best_elements`
returns (length m, word, normalised elements), so any result can be assembled
into a full plan with :func:`core.planner.assemble`.  This first version loops
over the scalar solver; the vectorised batch solver replaces the loop behind
the same signature.
"""

from __future__ import annotations

from .errors import CoreError
from .planner import best_elements
from .pose_table import PoseTable

__all__ = ["solve_many"]


def solve_many(table: PoseTable, starts, goals, words=None) -> list:
    """Solve ``len(starts)`` queries; each entry is (length, word, elements) or a CoreError."""
    out = []
    for a, b in zip(starts, goals):
        try:
            out.append(best_elements(table, tuple(a), tuple(b), words))
        except CoreError as exc:
            out.append(exc)
    return out
