"""The map of a wgs84 request (``obstacles``, ``keep_in`` in [lon, lat]) in the plane of its mission.

A :class:`GeoMap` is the caller's map, checked once: the server's caps on its positions
(:func:`service.obstacle_schemas.check_caps`) and the validity of every polygon in [lon, lat]
(shapely's rules, longitudes taken around the map's first one so that a polygon across the
antimeridian is one piece), so that an invalid polygon is named with the caller's own
coordinates.  Its extreme positions count in the mission's centre (:meth:`GeoMap.centre_positions`).

:meth:`GeoMap.in_plane` maps it into the plane of one frame (:class:`PlaneMap`, cached per frame:
the items of a batch that share a frame centre share it): every ring with
:func:`service.geoframe.rings_to_plane` (its edges, straight in [lon, lat] as RFC 7946 draws them,
cut until their images lie within GEOMETRY_TOLERANCE_M of the chords), its half-width checked
against the extent (farther is a 422 naming ``obstacles.<i>`` or ``keep_in``), and the plane's
GeoJSON models that the local request carries (the SVG answer draws them).  Its
:meth:`PlaneMap.world` is the core's World, parsed by the one parse function of the obstacles
(:func:`service.obstacle_schemas.world_from_request`), the obstacles grown and the keep-in polygon
shrunk by the tolerance: so the plane's polygons hold the true images, and a clearance certified
in the plane is certified against the caller's map.

Clearance on the ground.  The projection's scale k is at least 1 and, over the mission, at most
1 + ``scale_error_bound``: a plane distance is at most that factor times the ground distance.
So the local request asks for ``clearance * (1 + MAX_SCALE_ERROR)`` in the plane
(:func:`plane_clearance`), and the answer's certified ``checks.min_clearance`` is the plane's
divided by 1 + ``scale_error_bound`` (:func:`ground_clearance`): a lower bound of the distance on
the ellipsoid, never below the clearance asked for.  No web imports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from smoothpath.core.errors import InvalidInput
from smoothpath.core.world.polygons import World, multipolygon_from_parts, polygon_from_rings

from . import geoframe
from .obstacle_schemas import GeoMultiPolygon, GeoPolygon, MapGeometry, check_caps, world_from_request
from .settings import Settings

__all__ = ["GeoMap", "PlaneMap", "ground_clearance", "plane_clearance"]

#: Most positions a map may have once its edges are cut in the plane, per position the caller sent
#: (a map of long edges near a pole); more is ``limit_exceeded`` naming ``obstacles``.
MAX_DENSIFICATION = 50


def plane_clearance(clearance: float) -> float:
    """The clearance (m) the plane's planner keeps so that ``clearance`` holds on the ground."""
    return clearance * (1.0 + geoframe.MAX_SCALE_ERROR)


def ground_clearance(lower: float, scale_error_bound: float) -> float:
    """A certified clearance in the plane (m) -> a certified clearance on the ground (m)."""
    return lower / (1.0 + scale_error_bound)


def _lon_lat_message(exc: InvalidInput) -> InvalidInput:
    """shapely's reason on [lon, lat] rings names its place as [lon lat]."""
    message = exc.message.replace("a position is given as [x y]", "a position is given as [lon lat]")
    return InvalidInput(exc.field, message)


@dataclass
class PlaneMap:
    """A :class:`GeoMap` in the plane of one frame."""

    obstacles: list[GeoPolygon | GeoMultiPolygon]  # [x, y] (m)
    keep_in: GeoPolygon | None
    half_width: float  # max |x| of the mapped map (m)
    _world: Any = field(default=None, repr=False)

    def world(self, settings: Settings) -> World:
        """The core's World of this map (its caps were checked on the caller's positions)."""
        if self._world is None:
            self._world = world_from_request(
                self.obstacles, self.keep_in, settings, caps=False, grow=geoframe.GEOMETRY_TOLERANCE_M
            )
        return self._world


@dataclass
class GeoMap:
    """The caller's map in [lon, lat] (see the module docstring)."""

    obstacles: list[MapGeometry]  # the request's LonLatPolygon / LonLatMultiPolygon models
    keep_in: MapGeometry | None  # a LonLatPolygon model or None
    clearance: float  # m, on the ground
    rings: list[np.ndarray]  # every ring, obstacle by obstacle, then keep_in's
    ring_owner: np.ndarray  # the geometry of each ring: obstacle i, or len(obstacles) for keep_in
    lon_range: tuple[float, float]  # westmost and eastmost longitude (deg, taken around the first)
    lat_range: tuple[float, float]
    positions: int
    _planes: dict[tuple[float, float], PlaneMap | InvalidInput] = field(default_factory=dict, repr=False)

    @classmethod
    def of(
        cls,
        obstacles: Sequence[MapGeometry] | None,
        keep_in: MapGeometry | None,
        clearance: float,
        settings: Settings,
    ) -> GeoMap | None:
        """The map of a request (None without one): caps and validity checked (LimitExceeded,
        InvalidInput naming the field, as in the local frame)."""
        obstacles = list(obstacles or [])
        if not obstacles and keep_in is None:
            return None
        check_caps(obstacles, keep_in, settings)
        geoms = [*obstacles, *([keep_in] if keep_in is not None else [])]
        rings, owner = [], []
        for i, geom in enumerate(geoms):
            polys = [geom.coordinates] if geom.type == "Polygon" else geom.coordinates
            for poly in polys:
                for ring in poly:
                    rings.append(np.asarray(ring, dtype=float))
                    owner.append(i)
        allpts = np.concatenate(rings)
        ref = float(allpts[0, 0])
        rel = geoframe._wrap180(allpts[:, 0] - ref)
        geo_map = cls(
            obstacles,
            keep_in,
            float(clearance),
            rings,
            np.asarray(owner),
            (ref + float(rel.min()), ref + float(rel.max())),
            (float(allpts[:, 1].min()), float(allpts[:, 1].max())),
            int(allpts.shape[0]),
        )
        geo_map._check_polygons(ref)
        return geo_map

    def _check_polygons(self, ref: float) -> None:
        """Every polygon valid in [lon, lat] (longitudes around ``ref``), named as in the local frame."""

        def unwrapped(poly):
            return [[[ref + ((p[0] - ref + 180.0) % 360.0 - 180.0), p[1]] for p in ring] for ring in poly]

        try:
            for i, ob in enumerate(self.obstacles):
                name = f"obstacles[{i}]"
                if ob.type == "Polygon":
                    polygon_from_rings(unwrapped(ob.coordinates), name)
                else:
                    multipolygon_from_parts(
                        [unwrapped(p) for p in ob.coordinates],
                        name,
                        [f"{name}[{j}]" for j in range(len(ob.coordinates))],
                    )
            if self.keep_in is not None:
                polygon_from_rings(unwrapped(self.keep_in.coordinates), "keep_in")
        except InvalidInput as exc:
            raise _lon_lat_message(exc) from None

    def field_of(self, geometry: int) -> str:
        return "keep_in" if geometry == len(self.obstacles) else f"obstacles.{geometry}"

    def centre_positions(self) -> tuple[list[float], list[float]]:
        """Two positions (lons, lats) whose extremes are the map's: what it adds to a mission's centre."""
        return [self.lon_range[0], self.lon_range[1]], [self.lat_range[0], self.lat_range[1]]

    def in_plane(self, frame: geoframe.GeoFrame, settings: Settings) -> PlaneMap | InvalidInput:
        """The map in the plane of ``frame`` (cached per frame), or the InvalidInput that refuses it
        (a geometry past the extent, named by its field)."""
        key = (frame.lat0, frame.lon0)
        plane = self._planes.get(key)
        if plane is None:
            plane = self._planes[key] = self._map(frame, settings)
        return plane

    def _map(self, frame: geoframe.GeoFrame, settings: Settings) -> PlaneMap | InvalidInput:
        from .errors import LimitExceeded

        # the vertices first (an edge between two vertices within the extent stays in the
        # projection's regular part), then the edges cut in the plane
        sizes = [len(r) for r in self.rings]
        lon, lat = np.concatenate(self.rings)[:, :2].T
        near = geoframe.far_argument(lon, lat, frame.lon0) <= geoframe.FAR_ARGUMENT
        vx = np.full(lon.shape, math.inf)  # a quarter of the globe away: not projected
        vx[near] = frame.to_plane(lon[near], lat[near])[0]
        far = self._far(np.split(np.abs(vx), np.cumsum(sizes)[:-1]), frame)
        if far is not None:
            return far
        cap = MAX_DENSIFICATION * max(self.positions, settings.max_obstacle_vertices)
        mapped = geoframe.rings_to_plane(self.rings, frame, max_positions=cap)
        if isinstance(mapped, int):
            raise LimitExceeded(
                "obstacles",
                (
                    f"the map's edges, cut into pieces that follow them to {geoframe.GEOMETRY_TOLERANCE_M:g} m in the "
                    f"plane, would hold {mapped} positions, more than {cap}; simplify the polygons or shorten "
                    "their edges"
                ),
            )
        widths = [np.abs(r[:, 0]) for r in mapped]
        far = self._far(widths, frame)
        if far is not None:
            return far
        it = iter(r.tolist() for r in mapped)
        geoms: list[GeoPolygon | GeoMultiPolygon] = []
        for geom in [*self.obstacles, *([self.keep_in] if self.keep_in is not None else [])]:
            if geom.type == "Polygon":
                geoms.append(
                    GeoPolygon.model_construct(type="Polygon", coordinates=[next(it) for _ in geom.coordinates])
                )
            else:
                geoms.append(
                    GeoMultiPolygon.model_construct(
                        type="MultiPolygon", coordinates=[[next(it) for _ in poly] for poly in geom.coordinates]
                    )
                )
        keep_in = cast(GeoPolygon, geoms.pop()) if self.keep_in is not None else None  # keep_in is a Polygon
        return PlaneMap(geoms, keep_in, max(float(w.max()) for w in widths))

    def _far(self, widths: list[np.ndarray], frame: geoframe.GeoFrame) -> InvalidInput | None:
        """The InvalidInput naming the first geometry with a position past the extent (|x| of each
        ring's positions in ``widths``; NaN or inf, out of the projection, too), or None."""
        for ring, w in enumerate(widths):
            if not np.all(w <= geoframe.MAX_HALF_WIDTH_M):
                worst = float(np.max(np.where(np.isfinite(w), w, math.inf)))
                reach = f"{worst:.6g} m" if math.isfinite(worst) else f"more than {geoframe.FAR_DISTANCE_M:.3g} m"
                return InvalidInput(
                    self.field_of(int(self.ring_owner[ring])),
                    (
                        f"reaches {reach} from the central meridian of the mission's projection (centre lat "
                        f"{frame.lat0:g}, lon {frame.lon0:g}), past the extent of {geoframe.MAX_HALF_WIDTH_M:g} m "
                        f"where its scale error stays below {geoframe.MAX_SCALE_ERROR:g}: the mission with its map "
                        "is too wide east to west; keep only the part of the map around the mission, or plan it in "
                        "shorter legs"
                    ),
                )
        return None
