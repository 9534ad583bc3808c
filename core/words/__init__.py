"""Candidate words and their root finders (normalised frame, many queries at once where it pays).

* ``candidates``: the six smooth words and the choice among candidates (shortest, ties by word).
* ``csc_words``, ``fast_csc``, ``csc_newton``: condition (15) of the CSC words, one scalar
  equation in the first turn: closed form when both turns are large, Newton (scalar and
  vectorised) from the large-turn model.
* ``ccc_newton``, ``ccc_words``: zero-junction CCC words, by turn pattern and 2-D Newton.
* ``ccc_bounds``, ``ccc_occupancy``: upper bounds of where CCC words can end, which prune targets.
* ``dip_words``, ``reversal_words``: same-direction turns joined by a curvature dip, and CCC
  words joined by the direct reversal of Eq. (10).
* ``rtsafe``: Newton safeguarded by bisection, vectorised.

Imports: ``core.geometry``, ``core.shapes``, ``core.dubins`` (seeds) and ``core.errors``.
"""
