"""The reference's best path of near pairs, and the seeded pairs and tunings it is compared on.

:class:`Reference` is the shorter of the CCC scan (:mod:`reference.ccc_scan`) and the CSC scan
(:mod:`reference.csc_scan`) of one tuning; :func:`longer_than_reference` counts the planner's
answers longer than it by more than REL_TOL.  The planner is never called from here: callers
pass its lengths (from /plan, /plan/batch, core.planners.two_pose or a route's legs).
"""

from __future__ import annotations

import math

import numpy as np

from .ccc_scan import CCCScan
from .csc_scan import CSCScan
from .turns import TWO_PI, TurnModel

__all__ = ["Reference", "TUNINGS", "near_pairs", "near_disc_pairs", "normalise", "REL_TOL", "longer_than_reference"]

#: An answer counts as longer than the reference's when it exceeds it by this, relative.
REL_TOL = 1e-9
#: The six tunings of the comparison: (max_curvature_rate, max_curvature_accel, c), k_max = 1 1/m:
#: the rate bound alone, rate and acceleration, the acceleration alone; c fixed (1) and "auto".
TUNINGS = (
    (1.0, None, 1.0),
    (1.0, None, "auto"),
    (1.0, 2.0, 1.0),
    (1.0, 2.0, "auto"),
    (None, 2.0, 1.0),
    (None, 2.0, "auto"),
)
#: Side (m) of the square [-BOX, BOX]^2 the positions are drawn from.
BOX = 3.0


def near_pairs(seed: int, n: int, box: float = BOX):
    """n seeded (start, goal) pose pairs: positions uniform in [-box, box]^2 m, headings uniform
    in [-pi, pi) rad; arrays (n, 3) each."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-box, box, (n, 4))
    h = rng.uniform(-math.pi, math.pi, (n, 2))
    return np.column_stack([xy[:, 0], xy[:, 1], h[:, 0]]), np.column_stack([xy[:, 2], xy[:, 3], h[:, 1]])


def near_disc_pairs(radius: float, n: int, seed: int):
    """n seeded (start, goal) pose pairs with the start at the origin and the goal uniform in the
    disc of ``radius`` m (callers: the near solver's, FAR_FACTOR reaches), both headings uniform in
    [-pi, pi) rad; arrays (n, 3) each."""
    rng = np.random.default_rng(seed)
    r = radius * np.sqrt(rng.uniform(0.0, 1.0, n))
    a = rng.uniform(-math.pi, math.pi, n)
    h = rng.uniform(-math.pi, math.pi, (n, 2))
    starts = np.column_stack([np.zeros(n), np.zeros(n), h[:, 0]])
    goals = np.column_stack([r * np.cos(a), r * np.sin(a), h[:, 1]])
    return starts, goals


def normalise(starts, goals, k_max: float):
    """Goals in the frame of their starts (positions times k_max, complex) and heading changes
    in [0, 2 pi) rad."""
    starts, goals = np.atleast_2d(starts), np.atleast_2d(goals)
    dz = (goals[:, 0] - starts[:, 0]) + 1j * (goals[:, 1] - starts[:, 1])
    return k_max * dz * np.exp(-1j * starts[:, 2]), np.mod(goals[:, 2] - starts[:, 2], TWO_PI)


class Reference:
    """Shortest CSC or zero-junction CCC path of one tuning (a core.shapes.tuning.Tuning: only its c,
    p_hat, q_hat and k_max are read)."""

    def __init__(self, tuning, ccc_step: float | None = None) -> None:
        self.k_max = float(tuning.limits.max_curvature)
        self.model = TurnModel(tuning)
        self.ccc = CCCScan(self.model) if ccc_step is None else CCCScan(self.model, ccc_step)
        self.csc = CSCScan(self.model)

    def best(self, starts, goals, budget=None):
        """Per pair (length m (inf if none within ``budget`` m), word, elements): the reference's
        shortest path, looked for only below ``budget`` when it is given."""
        P, TH = normalise(starts, goals, self.k_max)
        bud = None if budget is None else np.asarray(budget, dtype=float) * self.k_max
        l1, w1, e1 = self.csc.best(P, TH, bud)
        l2, w2, e2 = self.ccc.best(P, TH, bud)
        take = l2 < l1
        length = np.where(take, l2, l1) / self.k_max
        words = [b if t else a for a, b, t in zip(w1, w2, take)]
        elems = np.where(take[None, :], e2, e1)
        return length, words, elems


def longer_than_reference(reference: Reference, starts, goals, lengths):
    """Indices of the pairs whose answer ``lengths`` (m) exceeds the reference's best by more than
    REL_TOL relative, and that best (m, inf where no shorter path exists)."""
    lengths = np.asarray(lengths, dtype=float)
    best, _, _ = reference.best(starts, goals, budget=lengths / (1.0 + REL_TOL))
    return np.flatnonzero(lengths > best * (1.0 + REL_TOL)), best
