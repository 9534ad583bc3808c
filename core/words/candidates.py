"""The six smooth words and the choice among candidates.

A candidate is ``(length, word, elements)`` in the normalised frame (k_max = 1), elements
``(("T", signed turn d) | ("S", straight l), ...)``.  Every solver returns candidates; the
planners choose with :func:`best_candidate`: the shortest, ties (lengths equal to 1e-12)
broken by the word's place in SMOOTH_WORDS, so that the single-query and the batch planner
choose the same path.
"""

from __future__ import annotations

__all__ = ["CSC_WORDS", "CCC_WORDS", "SMOOTH_WORDS", "best_candidate", "rank"]

CSC_WORDS = ("LSL", "RSR", "LSR", "RSL")
CCC_WORDS = ("LRL", "RLR")
SMOOTH_WORDS = CSC_WORDS + CCC_WORDS
_WORD_PLACE = {w: i for i, w in enumerate(SMOOTH_WORDS)}  # for rank


def rank(c):
    """Sort key of a candidate: length (to 1e-12), then the word's place in SMOOTH_WORDS."""
    return (round(c[0], 12), _WORD_PLACE.get(c[1], len(SMOOTH_WORDS)))


def best_candidate(cands):
    """min(cands, key=rank), ranking only the candidates that can tie with the shortest:
    those within 2e-12 of its length (round(., 12) of any longer one is larger)."""
    shortest = min(cands, key=length)[0] + 2e-12
    return min([c for c in cands if c[0] <= shortest], key=rank)


def length(c):
    """A candidate's length (normalised)."""
    return c[0]
