"""The six smooth words and the choice among candidates.

A candidate is ``(length, word, elements)`` in the normalised frame (k_max = 1), elements
``(("T", signed turn d) | ("S", straight l), ...)``, or the single element of a dip-joined pair
``("D", sign, t1, A, t2)`` (core.words.dip_words) or of a reversal CCC word
``("V", sign, t1, t2, t3)`` (core.words.reversal_words).  Every solver returns candidates; the
planners choose with :func:`best_candidate`: the shortest, ties (lengths equal to 1e-12)
broken by the word's place in SMOOTH_WORDS, so that the single-query and the batch planner
choose the same path.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import TypeAlias, TypeVar

__all__ = ["CSC_WORDS", "CCC_WORDS", "SMOOTH_WORDS", "Candidate", "Element", "best_candidate", "rank"]

#: One element of a word: ("T", d) or ("S", l), or ("D" | "V", sign, three numbers), normalised.
Element: TypeAlias = tuple[str, float] | tuple[str, float, float, float, float]
#: (length, word, elements), normalised frame.
Candidate: TypeAlias = tuple[float, str, tuple[Element, ...]]
#: What :func:`best_candidate` ranks: a candidate, or (length, word, anything) (the third item
#: is carried along, not read).
_Ranked = TypeVar("_Ranked", bound=tuple[float, str, object])

CSC_WORDS = ("LSL", "RSR", "LSR", "RSL")
CCC_WORDS = ("LRL", "RLR")
SMOOTH_WORDS = CSC_WORDS + CCC_WORDS
_WORD_PLACE = {w: i for i, w in enumerate(SMOOTH_WORDS)}  # for rank


def rank(c: tuple[float, str, object]) -> tuple[float, int]:
    """Sort key of a candidate: length (to 1e-12), then the word's place in SMOOTH_WORDS."""
    return (round(c[0], 12), _WORD_PLACE.get(c[1], len(SMOOTH_WORDS)))


def best_candidate(cands: Collection[_Ranked]) -> _Ranked:
    """min(cands, key=rank), ranking only the candidates that can tie with the shortest:
    those within 2e-12 of its length (round(., 12) of any longer one is larger)."""
    shortest = min(cands, key=length)[0] + 2e-12
    return min([c for c in cands if c[0] <= shortest], key=rank)


def length(c: tuple[float, str, object]) -> float:
    """A candidate's length (normalised)."""
    return c[0]
