"""Planners: from poses in metres to a path.

* ``two_pose``: one start and one goal (every word, shortest wins; the far-fallback).
* ``near``: the candidates of near poses, for many queries at once (CSC grids, CCC targets,
  dips and reversals), and the best of them.
* ``batch``: many two-pose queries of one tuning at once (one vectorised Newton run).
* ``route``, ``route_midturn``: routes through via points (free headings at the via points).

Imports: ``core.words`` and everything below it.
"""
