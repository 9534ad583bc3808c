"""The obstacle fields of POST /plan and /plan/batch: GeoJSON polygons, and their one parser.

``obstacles`` is a list of GeoJSON geometry objects of type Polygon or MultiPolygon (RFC 7946:
``coordinates`` a list of linear rings, the exterior first, then holes; each ring a closed list of
at least 4 positions ``[x, y]``, metres in the request's frame); ``keep_in`` one Polygon the whole
path stays inside; ``clearance`` the distance (m) every point of the path keeps from every
obstacle and from the keep-in boundary.

The schemas check the shape (types, closed rings, at least 4 positions, finite numbers);
:func:`world_from_request` is the one place where the request's GeoJSON becomes the core's
polygons (:func:`core.world.polygons.build_world` checks their validity with shapely and names
the polygon at fault), and where the server's caps on obstacles and vertices are applied
(``limit_exceeded``).  A wgs84 request's map ([lon, lat]) is mapped into the plane of its mission
first (service/geo_world.py) and then parsed here too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any, Literal, Protocol

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field
from pydantic_core import PydanticCustomError

from smoothpath.core.errors import InvalidInput
from smoothpath.core.world.polygons import World, multipolygon_from_parts, polygon_from_rings

from .errors import LimitExceeded
from .settings import MAX_OBSTACLES_LIMIT, Settings

if TYPE_CHECKING:
    from shapely import Polygon

__all__ = [
    "GeoPolygon",
    "GeoMultiPolygon",
    "Obstacle",
    "MAX_OBSTACLES",
    "MAX_CLEARANCE",
    "world_from_request",
    "check_caps",
    "grown",
    "has_world",
]

#: The schema's own cap on obstacles; the server's max_obstacles (SMOOTHPATH_MAX_OBSTACLES) may lower it.
MAX_OBSTACLES = MAX_OBSTACLES_LIMIT
#: Largest clearance accepted (m).
MAX_CLEARANCE = 1e6
#: Largest |coordinate| of a position (m), as for poses.
MAX_POSITION = 1e9

Number = Annotated[float, Field(ge=-MAX_POSITION, le=MAX_POSITION, allow_inf_nan=False)]
Position = Annotated[list[Number], Field(min_length=2, max_length=2, description="[x, y] (m) in the request's frame.")]


def _closed(ring: list) -> list:
    if ring[0] != ring[-1]:
        raise PydanticCustomError("ring_not_closed", "ring is not closed: its last position must equal its first")
    return ring


Ring = Annotated[
    list[Position],
    Field(min_length=4, description=("A closed linear ring: at least 4 positions, the last equal to the first.")),
    AfterValidator(_closed),
]


class _Geometry(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

    bbox: list[Number] | None = Field(None, description="Ignored (RFC 7946 bounding box).")


class GeoPolygon(_Geometry):
    """A GeoJSON Polygon: the exterior ring, then holes (RFC 7946 section 3.1.6)."""

    type: Literal["Polygon"] = Field(description="'Polygon'.")
    coordinates: Annotated[list[Ring], Field(min_length=1)] = Field(
        description="Rings: the exterior first, then holes; each closed, at least 4 positions [x, y] (m)."
    )


class GeoMultiPolygon(_Geometry):
    """A GeoJSON MultiPolygon: a list of Polygon coordinate arrays (RFC 7946 section 3.1.7)."""

    type: Literal["MultiPolygon"] = Field(description="'MultiPolygon'.")
    coordinates: Annotated[list[Annotated[list[Ring], Field(min_length=1)]], Field(min_length=1)] = Field(
        description="Polygons, each a list of rings (exterior first, then holes)."
    )


Obstacle = Annotated[GeoPolygon | GeoMultiPolygon, Field(discriminator="type")]


class MapGeometry(Protocol):
    """A map's Polygon or MultiPolygon model: :class:`GeoPolygon`, :class:`GeoMultiPolygon` or their
    [lon, lat] forms in service/geo_schemas.py."""

    @property
    def type(self) -> str: ...

    @property
    def coordinates(self) -> list[Any]: ...


def has_world(body: Any) -> bool:
    """Whether a request has obstacles or a keep-in polygon (else it is planned as without them)."""
    return bool(body.obstacles) or body.keep_in is not None


def check_caps(
    obstacles: Sequence[MapGeometry] | None, keep_in: MapGeometry | None, settings: Settings, field: str = "obstacles"
) -> None:
    """The server's caps on a map: at most ``settings.max_obstacles`` obstacles and
    ``settings.max_obstacle_vertices`` positions in all (obstacles and keep-in), else
    ``LimitExceeded`` naming ``field``."""
    obstacles = obstacles or []
    if len(obstacles) > settings.max_obstacles:
        raise LimitExceeded(
            field,
            (
                f"at most {settings.max_obstacles} obstacles (the server's max_obstacles), got "
                f"{len(obstacles)}; merge small ones or split the map"
            ),
        )
    count = sum(len(ring) for ob in obstacles for poly in _polygons(ob) for ring in poly)
    if keep_in is not None:
        count += sum(len(ring) for ring in keep_in.coordinates)
    if count > settings.max_obstacle_vertices:
        raise LimitExceeded(
            field,
            (
                f"at most {settings.max_obstacle_vertices} positions in all obstacles and "
                f"keep_in (the server's max_obstacle_vertices), got {count}; simplify the polygons"
            ),
        )


def world_from_request(
    obstacles: Sequence[MapGeometry] | None,
    keep_in: MapGeometry | None,
    settings: Settings,
    field: str = "obstacles",
    *,
    caps: bool = True,
    grow: float = 0.0,
) -> World:
    """The core's :class:`World` of a request's ``obstacles`` and ``keep_in`` (GeoJSON models).

    The server's caps (:func:`check_caps`, unless ``caps`` is false: a map whose caps were checked
    on the caller's positions before it was mapped into another frame).  Invalid polygons
    (shapely's rules) are ``InvalidInput`` naming ``obstacles[i]`` (``obstacles[i][j]`` for polygon
    j of a MultiPolygon) or ``keep_in``, with shapely's reason.  ``grow`` (m): each obstacle is
    grown and the keep-in polygon shrunk by this much once checked (mitred corners), so that they
    hold geometry known to within ``grow`` of the given one (a map mapped into the plane of a
    wgs84 request).
    """
    obstacles = obstacles or []
    if caps:
        check_caps(obstacles, keep_in, settings, field)
    geoms = []
    for i, ob in enumerate(obstacles):
        name = f"{field}[{i}]"
        if ob.type == "Polygon":
            geoms.append(polygon_from_rings(ob.coordinates, name))
        else:
            geoms.append(
                multipolygon_from_parts(ob.coordinates, name, [f"{name}[{j}]" for j in range(len(ob.coordinates))])
            )
    fence = None if keep_in is None else polygon_from_rings(keep_in.coordinates, "keep_in")
    if grow > 0.0:
        geoms, fence = grown(geoms, fence, grow)
    return World(geoms, fence)


def grown(geoms: list[Any], fence: Polygon | None, by: float) -> tuple[list[Any], Polygon | None]:
    """The obstacles grown by ``by`` (m) and the keep-in polygon shrunk by it, mitred (a mitre
    holds the round buffer; shapely)."""
    import shapely

    if geoms:
        geoms = list(shapely.buffer(np.asarray(geoms, dtype=object), by, join_style="mitre", mitre_limit=10.0))
    if fence is not None:
        inner = shapely.buffer(fence, -by, join_style="mitre", mitre_limit=10.0)
        if inner.is_empty:
            raise InvalidInput("keep_in", f"is too small: nothing is left of it within {by:g} m of its boundary")
        if inner.geom_type != "Polygon":  # a neck narrower than 2 * by: its largest part
            inner = max(shapely.get_parts(inner), key=lambda g: g.area)
        fence = inner
    return geoms, fence


def _polygons(ob: MapGeometry) -> list[Any]:
    return [ob.coordinates] if ob.type == "Polygon" else ob.coordinates
