"""Two-pose smooth Dubins planner (paper Problem 1, section 5), exact and for any poses.

Everything is solved in the normalised frame (start at the origin, heading 0,
k_max = 1) and scaled back.  A left turn of heading change d >= 0 ends at
``z(d) = chord(d) * exp(i d/2)`` (``core.geometry.pose_table``); a right turn is the
mirror image ``conj(z(d))``.

CSC words (LSL, RSR, LSR, RSL).  With the first turn t and signs s1, s2, the
heading after it is s1*t and the second turn is q(t) = wrap_[0,2pi)(s2*(Th - s1 t)).
Condition (15) -- the straight leaves turn 1 along its final heading and
reaches the start of turn 2 -- is one scalar equation

    g(t) = Im(exp(-i s1 t) (p - M1 z(t)) - M2 z(q(t))) = 0,   l = Re(...) >= 0

with M the mirror for right turns.  For far poses (``core.words.fast_csc``) each word
has one valid root, found by Newton from the Dubins solution.  For near poses
(``core.planners.near``) g is bracketed on a grid over the two sub-intervals of [0, 2pi]
on which q is linear, and every bracket is solved by safeguarded Newton to
machine precision on the pose table (which is itself exact to ~1e-14), so the
goal is hit exactly, not to a grid step.

CCC words (LRL, RLR) for near poses: three alternating turns joined where the
curvature is zero; unknowns d1, d2 (d3 follows from the heading), two position
equations, solved by a damped 2-D Newton from the best cells of a coarse grid.
Near poses also try dip-joined pairs and reversal-joined CCC words
(``core.words.dip_words``, ``core.words.reversal_words``).  The near solver works on many
queries at once; here it is called with one, and ``core.planners.batch`` calls it with
every near query of a batch.

If no word has a solution (possible only with transitions far longer than the
distance between the poses) the planner goes straight ahead far enough that a
CSC to the goal must exist: long, but a valid path for every pair of poses.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..dubins import DubinsPath, dubins_shortest
from ..errors import InvalidInput, SolverFailure
from ..geometry.path import Path
from ..geometry.pose_table import PoseTable
from ..geometry.turn import TurnInfo, turn_pieces
from ..words.candidates import CCC_WORDS, CSC_WORDS, SMOOTH_WORDS, Candidate, Element, best_candidate
from ..words.ccc_newton import ROOT_TOL as _CCC_ROOT_TOL
from ..words.ccc_newton import ccc_solve
from ..words.dip_words import dip_pieces
from ..words.fast_csc import FAR_FACTOR, csc_far_word
from ..words.reversal_words import reversal_pieces
from . import near as _near

__all__ = [
    "Plan",
    "plan_two_pose",
    "best_elements",
    "assemble",
    "SMOOTH_WORDS",
    "CSC_WORDS",
    "CCC_WORDS",
    "ROOT_TOL",
    "MAX_NORMALISED_DISTANCE",
]

TWO_PI = 2.0 * math.pi
_SIGN = {"L": 1.0, "R": -1.0}
#: Residual (normalised length) below which a root is accepted (grids, seeds and
#: Newton steps of the near words: ``core.planners.near``).
ROOT_TOL = _CCC_ROOT_TOL
#: Largest start-goal distance in turning radii: beyond it float64 cannot hold
#: the goal to 1e-9 of the turning radius.
MAX_NORMALISED_DISTANCE = 1e6
#: A goal straight ahead to within this (its lateral offset, normalised, times max(1, |p|),
#: and its heading change, rad) is reached by the straight line, a CSC word with both turns
#: zero (:func:`straight_word`).  The root finders do not see that corner: for LSL or RSR alone,
#: a round-off offset of 1e-15 takes a full loop (6.3 turning radii longer).
STRAIGHT_TOL = 1e-12


@dataclass(frozen=True)
class Plan:
    """A smooth path and what it was made of (lengths m, angles rad)."""

    word: str
    length: float
    turns: tuple
    path: Path
    dubins: DubinsPath | None
    elements: tuple = field(repr=False)  # normalised (("T", signed d) | ("S", l)), ...


def _wrap(x: ArrayLike) -> np.ndarray:
    return np.mod(x, TWO_PI)


# -- CSC and CCC (core.planners.near: many queries at once; here one) ----------------------------
def _csc_words(table: PoseTable, p: complex, th: float, words: Sequence[str]) -> list[Candidate]:
    """Candidates of the CSC words (normalised frame): grid brackets, then safeguarded Newton."""
    return _near.csc_candidates(table, np.array([p]), np.array([th]), words)[0]


def _ccc_newton(
    table: PoseTable, p: complex, s1: float, base: float, d1: ArrayLike, d2: ArrayLike, iters: int = 30
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton from seeds (d1, d2) of one word; returns (d1, d2, converged mask)."""
    q = p if s1 > 0 else p.conjugate()
    n = np.size(d1)
    with np.errstate(all="ignore"):
        a, b, ok, idx = ccc_solve(
            table,
            np.full(n, q),
            np.full(n, base),
            np.asarray(d1, float),
            np.asarray(d2, float),
            max(1.0, abs(p)),
            iters,
        )
    d1o, d2o, oko = np.array(d1, float), np.array(d2, float), np.zeros(n, dtype=bool)
    d1o[idx], d2o[idx], oko[idx] = a, b, ok
    return d1o, d2o, oko


# -- assembling ------------------------------------------------------------------------
def _reach(table: PoseTable) -> float:
    """An upper bound of the chord of any turn in [0, 2pi] (normalised)."""
    return table.reach


def _normalise(start: Sequence[float], goal: Sequence[float], k: float) -> tuple[complex, float]:
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    c, s = math.cos(start[2]), math.sin(start[2])
    p = complex(k * (c * dx + s * dy), k * (-s * dx + c * dy))
    th = float(_wrap(goal[2] - start[2]))
    return p, th


def _candidates(table: PoseTable, p: complex, th: float, words: Sequence[str]) -> list[Candidate]:
    if abs(p) <= FAR_FACTOR * _reach(table):  # near: every word (core.planners.near)
        best = _near.near_best(table, np.array([p]), np.array([th]), words)[0]  # the chosen one only
        return [] if best is None else [best]
    out, rest = [], []  # far: one valid root per CSC word, Newton from the Dubins arc
    for w in words:
        if w in CSC_WORDS:
            c = csc_far_word(table, p, th, w)
            (out.append(c) if c is not None else rest.append(w))
    if rest:
        out += _csc_words(table, p, th, rest)
    return out


def _fallback(table: PoseTable, p: complex, th: float) -> Candidate:
    """Straight ahead far enough that a CSC to the goal must exist."""
    D = 4.0 * (abs(p) + 3.0 * _reach(table)) + 10.0
    rest = _candidates(table, p - D, th, CSC_WORDS)
    if not rest:
        raise SolverFailure(None, "no smooth path found, not even by the far fallback")
    length, word, elems = min(rest, key=lambda c: c[0])
    return length + D, "S" + word, (("S", D),) + elems


def is_straight_ahead(p: complex | np.ndarray, th: float | np.ndarray) -> np.ndarray | np.bool_:
    """Whether goals p (normalised, complex) with heading changes th in [0, 2 pi) are straight
    ahead to STRAIGHT_TOL (scalars or arrays); a goal equal to the start is (a path of length 0)."""
    tol = STRAIGHT_TOL * np.maximum(1.0, np.abs(p))
    return (np.real(p) >= 0.0) & (np.abs(np.imag(p)) <= tol) & ((th <= STRAIGHT_TOL) | (th >= TWO_PI - STRAIGHT_TOL))


def straight_word(words: Collection[str]) -> str | None:
    """The word a straight-ahead goal takes: the first CSC word of SMOOTH_WORDS in ``words``
    (best_candidate's choice among equal lengths), or None."""
    return next((w for w in CSC_WORDS if w in words), None)


def _straight(p: complex, word: str) -> Candidate:
    """The straight line to a goal straight ahead as a candidate of ``word`` (turns of 0)."""
    return (p.real, word, (("T", _SIGN[word[0]] * 0.0), ("S", p.real), ("T", _SIGN[word[2]] * 0.0)))


def best_elements(
    table: PoseTable, start: Sequence[float], goal: Sequence[float], words: Collection[str] | None = None
) -> Candidate:
    """The chosen solution without building the path: (length m, word, elements).

    ``elements`` are normalised (("T", signed turn) | ("S", line) | ("V", ...)); this
    is what :func:`plan_two_pose` assembles, and what route planning evaluates.
    """
    k = table.tuning.k_max
    p, th = _normalise(start, goal, k)
    if not (abs(p) <= MAX_NORMALISED_DISTANCE):
        raise InvalidInput(
            "goal", f"is too far from start: the distance exceeds {MAX_NORMALISED_DISTANCE:g} turning radii"
        )
    allowed = SMOOTH_WORDS if words is None else tuple(words)
    for w in allowed:
        if w not in SMOOTH_WORDS:
            raise InvalidInput("words", f"unknown word {w!r}; use {', '.join(SMOOTH_WORDS)}")
    straight = straight_word(allowed)
    if straight is not None and is_straight_ahead(p, th):
        return p.real / k, straight, _straight(p, straight)[2]
    cands = _candidates(table, p, th, allowed)
    if cands:
        length, word, elems = best_candidate(cands)
    elif words is not None:
        raise InvalidInput("words", f"none of {', '.join(allowed)} connects these poses smoothly; allow more words")
    else:
        length, word, elems = _fallback(table, p, th)
    return length / k, word, elems


def plan_two_pose(
    table: PoseTable, start: Sequence[float], goal: Sequence[float], words: Collection[str] | None = None
) -> Plan:
    """Shortest smooth path from ``start`` to ``goal`` (poses (x m, y m, heading rad)).

    Raises InvalidInput when ``words`` admits no path or the poses are too far
    apart to be represented.
    """
    _, word, elems = best_elements(table, start, goal, words)
    return _assemble(table, start, goal, word, elems, words)


def assemble(
    table: PoseTable,
    start: Sequence[float],
    goal: Sequence[float],
    word: str,
    elems: Sequence[Element],
    words: Collection[str] | None = None,
) -> Plan:
    """Build the :class:`Plan` (path, turns, Dubins reference) of a chosen solution."""
    return _assemble(table, start, goal, word, elems, words)


def _assemble(
    table: PoseTable,
    start: Sequence[float],
    goal: Sequence[float],
    word: str,
    elems: Sequence[Element],
    words: Collection[str] | None,
) -> Plan:
    k = table.tuning.k_max
    pieces, turns, length = [], [], 0.0
    for kind, *vals in elems:
        v = vals[0]
        if kind == "V":  # three turns joined by reversals (Eq. 10)
            pc, angles, lengths = reversal_pieces(table, vals[0], vals[1:], k)
            pieces += pc
            for a, ln in zip(angles, lengths):
                turns.append(TurnInfo("L" if a > 0 else "R", float(a), "large", k, table.L1 / k, ln))
            continue
        if kind == "D":  # two same-direction turns joined by a dip
            pc, angles, lengths = dip_pieces(table, *vals, k)  # type: ignore[call-arg]  # vals: s1, t1, A, t2
            pieces += pc
            for a, ln in zip(angles, lengths):
                turns.append(TurnInfo("L" if a > 0 else "R", float(a), "large", k, table.L1 / k, ln))
            continue
        if kind == "S":
            if v > 0.0:
                pieces.append(("line", v / k, 0.0, 0.0))
            length += v / k
        else:
            pc, info = turn_pieces(table, v, k)
            pieces += pc
            turns.append(info)
            length += info.length
    path = Path(pieces, start=start, heading_table=table.heading)
    dub_words = None if words is None else [w for w in words]
    try:
        dub = dubins_shortest(start, goal, k, dub_words)
    except ValueError:
        dub = dubins_shortest(start, goal, k)
    return Plan(word=word, length=path.length, turns=tuple(turns), path=path, dubins=dub, elements=tuple(elems))
