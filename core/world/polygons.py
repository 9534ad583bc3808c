"""The caller's world: no-go polygons (obstacles) and a keep-in boundary, as shapely geometry.

A path is *clear by d* when every point of it is at least d (m) from every obstacle and
from the keep-in boundary, and inside the keep-in polygon.  Both conditions are one distance:
the distance to the *forbidden set*, the union of the obstacles and of everything outside the
keep-in polygon (a large frame around it, minus it).  :class:`World` holds the forbidden set as
pieces (each obstacle polygon, and the frame's pieces) in an STRtree, so that the distance of
many points or chords is one vectorised query (:meth:`World.chord_distances`), and knows which
request field each piece came from (``obstacles[i]``, ``keep_in``) to name it in messages.

Input polygons are lists of rings (exterior first, then holes), each ring a sequence of
(x, y) positions in metres, closed (first position = last), at least 4 positions; an obstacle
is a list of such polygons (one for a GeoJSON Polygon, its parts for a MultiPolygon).  Every
polygon is checked with shapely's validity rules and refused with shapely's reason and the
field that holds it (:class:`core.errors.InvalidInput`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely
from shapely import STRtree

from ..errors import InvalidInput

__all__ = [
    "World",
    "build_world",
    "polygon_from_rings",
    "multipolygon_from_parts",
    "KEEP_IN",
    "FRAME_MARGIN",
    "MIN_RING_POSITIONS",
]

#: Owner index of the pieces of the keep-in frame (the outside of the keep-in polygon).
KEEP_IN = -1
#: The frame around the keep-in polygon extends this many times its size (and at least 1 m)
#: beyond it: far enough that no distance to the outside is measured to the frame's own edge.
FRAME_MARGIN = 1.0
#: Fewest positions of a closed ring (RFC 7946: a triangle and its closing position).
MIN_RING_POSITIONS = 4


def _ring(coords: Any, field: str) -> np.ndarray:
    try:
        ring = np.asarray(coords, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(field, "must be a ring of [x, y] positions (m)") from None
    if ring.ndim != 2 or ring.shape[1] != 2 or not np.all(np.isfinite(ring)):
        raise InvalidInput(field, "must be a ring of [x, y] positions of two finite numbers (m)")
    if ring.shape[0] < MIN_RING_POSITIONS:
        raise InvalidInput(
            field,
            f"has {ring.shape[0]} positions; a ring needs at least "
            f"{MIN_RING_POSITIONS} (closed: the last equal to the first)",
        )
    if not np.array_equal(ring[0], ring[-1]):
        raise InvalidInput(field, "is not closed: its last position must equal its first")
    return ring


def polygon_from_rings(rings: Any, field: str) -> shapely.Polygon:
    """A valid shapely Polygon from its rings (exterior, holes...), or InvalidInput naming ``field``
    (``field[j]`` for ring j)."""
    if not isinstance(rings, Sequence) or isinstance(rings, (str, bytes)) or len(rings) == 0:
        raise InvalidInput(field, "must be a list of rings (the exterior, then holes)")
    shell = _ring(rings[0], f"{field}[0]")
    holes = [_ring(r, f"{field}[{j}]") for j, r in enumerate(rings[1:], start=1)]
    poly = shapely.Polygon(shell, holes)
    if not poly.is_valid:
        raise InvalidInput(
            field,
            f"is not a valid polygon: {shapely.is_valid_reason(poly)} (shapely's reason; a position is given as [x y])",
        )
    if poly.area <= 0.0:
        raise InvalidInput(field, "is not a valid polygon: it has no area")
    return poly


class World:
    """Obstacles and an optional keep-in polygon (m), with the forbidden set as STRtree pieces.

    Parameters
    ----------
    obstacles : sequence of shapely Polygon or MultiPolygon
        The no-go zones, in request order (their index names them: ``obstacles[i]``).
    keep_in : shapely Polygon or None
        The region every path stays inside (holes in it are no-go zones too).
    """

    def __init__(self, obstacles: Sequence, keep_in: shapely.Polygon | None = None) -> None:
        self.obstacles = tuple(obstacles)
        self.keep_in = keep_in
        parts: list[shapely.Polygon] = []
        owner: list[int] = []
        for i, geom in enumerate(self.obstacles):
            for poly in shapely.get_parts(geom):
                parts.append(poly)
                owner.append(i)
        bounds = [g.bounds for g in self.obstacles] + ([keep_in.bounds] if keep_in is not None else [])
        self.bounds: tuple[float, float, float, float] | None
        if bounds:
            b = np.array(bounds)
            self.bounds = (float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max()))
        else:
            self.bounds = None
        self.frame: shapely.Polygon | None = None
        if keep_in is not None:
            x0, y0, x1, y1 = keep_in.bounds
            pad = max(FRAME_MARGIN * max(x1 - x0, y1 - y0), 1.0)
            self.frame = shapely.box(x0 - pad, y0 - pad, x1 + pad, y1 + pad)
            outside = shapely.difference(self.frame, keep_in)
            for poly in shapely.get_parts(outside):
                parts.append(poly)
                owner.append(KEEP_IN)
        self.parts = np.array(parts, dtype=object)
        self.owner = np.array(owner, dtype=np.int64)
        self.tree = STRtree(self.parts) if len(parts) else None
        #: Largest |coordinate| of the world (m): the scale of its rounding.
        self.scale = 0.0 if self.bounds is None else float(np.max(np.abs(self.bounds)))
        self._prepared = False

    @property
    def empty(self) -> bool:
        """No obstacle and no keep-in polygon."""
        return self.tree is None

    def name(self, owner: int) -> str:
        """The request field of a piece's owner: ``obstacles[i]`` or ``keep_in``."""
        return "keep_in" if owner == KEEP_IN else f"obstacles[{owner}]"

    def vertex_count(self) -> int:
        """Positions of all rings (closing positions included), as the request counts them."""
        geoms = list(self.obstacles) + ([self.keep_in] if self.keep_in is not None else [])
        return int(sum(shapely.get_num_coordinates(g) for g in geoms))

    # -- distances ---------------------------------------------------------------------
    def chord_distances(
        self, x0: npt.ArrayLike, y0: npt.ArrayLike, x1: npt.ArrayLike, y1: npt.ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) of each segment (x0, y0)-(x1, y1) to the forbidden set, and the owner of
        the nearest piece (KEEP_IN for the outside of the keep-in polygon); 0 where a segment
        touches or enters it.  Arrays of one shape in, two arrays of that shape out."""
        x0, y0, x1, y1 = (np.asarray(a, dtype=float) for a in (x0, y0, x1, y1))
        shape = x0.shape
        n = x0.size
        dist = np.full(n, math.inf)
        owner = np.full(n, KEEP_IN - 1, dtype=np.int64)
        if self.tree is None or n == 0:
            return dist.reshape(shape), owner.reshape(shape)
        coords = np.stack(
            [np.stack([x0.ravel(), y0.ravel()], axis=1), np.stack([x1.ravel(), y1.ravel()], axis=1)], axis=1
        )
        lines = shapely.linestrings(coords)
        idx, d = self.tree.query_nearest(lines, return_distance=True, all_matches=False)
        dist[idx[0]] = d
        owner[idx[0]] = self.owner[idx[1]]
        return dist.reshape(shape), owner.reshape(shape)

    def point_distances(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) of each point to the forbidden set and the nearest piece's owner."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        shape = x.shape
        dist = np.full(x.size, math.inf)
        owner = np.full(x.size, KEEP_IN - 1, dtype=np.int64)
        if self.tree is None or x.size == 0:
            return dist.reshape(shape), owner.reshape(shape)
        pts = shapely.points(x.ravel(), y.ravel())
        idx, d = self.tree.query_nearest(pts, return_distance=True, all_matches=False)
        dist[idx[0]] = d
        owner[idx[0]] = self.owner[idx[1]]
        return dist.reshape(shape), owner.reshape(shape)

    def check_point(self, xy: Sequence[float], field: str, clearance: float) -> float:
        """The distance (m) of a start, goal or via point to the forbidden set; InvalidInput naming
        ``field`` when it is inside an obstacle, outside the keep-in polygon, or nearer than
        ``clearance`` (m)."""
        dists, owners = self.point_distances(np.array([xy[0]]), np.array([xy[1]]))
        d, owner = float(dists[0]), int(owners[0])
        if owner < KEEP_IN:  # an empty world
            return d
        where = f"({xy[0]:.6g}, {xy[1]:.6g})"
        if d == 0.0:
            if owner == KEEP_IN:
                raise InvalidInput(field, f"{where} is outside keep_in (or on its boundary)")
            raise InvalidInput(field, f"{where} is inside {self.name(owner)} (or on its boundary)")
        if d < clearance:
            raise InvalidInput(
                field,
                f"{where} is {d:.6g} m from {self.name(owner)}"
                f"{' (its boundary)' if owner == KEEP_IN else ''}, nearer than the "
                f"clearance of {clearance:g} m",
            )
        return d


def build_world(
    obstacles: Sequence[Any] = (),
    keep_in: Any = None,
    *,
    obstacle_field: str = "obstacles",
    keep_in_field: str = "keep_in",
) -> World:
    """A :class:`World` from polygons given as rings, each checked (InvalidInput naming its field).

    Parameters
    ----------
    obstacles : sequence
        Obstacle i is a list of polygons (one for a Polygon, the parts of a MultiPolygon), each a
        list of rings (exterior, then holes), each a sequence of (x, y) positions (m), closed.
    keep_in : list of rings or None
        One polygon the paths stay inside.
    obstacle_field, keep_in_field : str
        Request fields the messages name (``obstacles[i]``, ``obstacles[i][j]`` for part j of a
        MultiPolygon, ``keep_in``).
    """
    geoms: list[shapely.Polygon | shapely.MultiPolygon] = []
    for i, polys in enumerate(obstacles):
        field = f"{obstacle_field}[{i}]"
        if not isinstance(polys, Sequence) or len(polys) == 0:
            raise InvalidInput(field, "must hold at least one polygon")
        if len(polys) == 1:
            geoms.append(polygon_from_rings(polys[0], field))
        else:
            geoms.append(multipolygon_from_parts(polys, field, [f"{field}[{j}]" for j in range(len(polys))]))
    fence = None if keep_in is None else polygon_from_rings(keep_in, keep_in_field)
    return World(geoms, fence)


def multipolygon_from_parts(parts: Sequence[Any], field: str, part_fields: Sequence[str]) -> shapely.MultiPolygon:
    """A valid MultiPolygon from its polygons' rings (part j named ``part_fields[j]``), or
    InvalidInput naming the part, or ``field`` when the parts overlap."""
    polys = [polygon_from_rings(p, name) for p, name in zip(parts, part_fields)]
    multi = shapely.MultiPolygon(polys)
    if not multi.is_valid:
        raise InvalidInput(
            field,
            f"is not a valid MultiPolygon: {shapely.is_valid_reason(multi)} "
            "(shapely's reason; its polygons must not overlap)",
        )
    return multi
