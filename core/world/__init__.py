"""The caller's world: obstacles and a keep-in boundary, and what paths need to know of it.

* ``polygons``: validated polygons (shapely), the forbidden set (obstacles and the outside of
  the keep-in polygon) and vectorised distances to it.
* ``clearance``: a certified lower bound of the distance from a whole path to the forbidden
  set (chords of the path and the curvature bound).
* ``roadmap``: obstacles grown by a margin, a graph of the free space and its shortest paths
  (scipy's csgraph), the polylines routes go around obstacles by.

Imports: ``core.errors`` and ``core.geometry`` (layer 3, beside ``core.dubins``), and shapely.
"""
