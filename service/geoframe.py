"""The geographic frame: WGS 84 longitude/latitude to a local metric plane and back.

A ``"frame": "wgs84"`` request is planned in the plane of a transverse Mercator
projection centred on the mission (central meridian and latitude of origin at
its centre, scale 1 on the central meridian)::

    +proj=tmerc +lat_0=<lat0> +lon_0=<lon0> +k_0=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs

x grows to the east of the central meridian, y to the north; both in metres.
The projection is conformal: at each point it scales every direction by the same
factor k and turns every direction by the same angle (the meridian convergence),
so a path's curvature, its rate and its acceleration on the ground are those in
the plane scaled by k, k^2, k^3 (up to a term of the order of the gradient of k,
|x|/b^2 <= 2.3e-10 1/m inside the extent below).

Scale error.  On the ellipsoid k = 1 + x^2 / (2 rho nu) + O(x^4), where rho nu
(the product of the principal radii of curvature) is at least b^2 = a^2 (1 - e^2)
(b the semi-minor axis; the minimum is at the equator), and the bound

    k - 1 <= (cosh(|x| / b) - 1) (1 + SCALE_BOUND_MARGIN)

holds at every latitude: cosh(x/b) - 1 is the sphere's scale error for the
radius b, and the margin of 1e-3 covers the ellipsoid's fourth-order terms
(below 1e-8 of k - 1 inside the extent); tests/service/test_geoframe.py checks
the bound against distances measured with pyproj.Geod.  A mission whose points
(its inputs and its path) stay within ``MAX_HALF_WIDTH_M`` (8985.3 m, where the
bound reaches ``MAX_SCALE_ERROR`` = 1e-6) of the central meridian therefore has
a scale error below 1e-6; a wider one is refused (422 naming the field).  North-south the extent is
not limited (k does not grow with y).

Headings.  A course (degrees, clockwise from true north) and a heading (rad,
counter-clockwise from +x) are converted at the point where they apply, so the
meridian convergence at that point (grid north differs from
true north away from the central meridian) is part of every conversion, both
ways: heading = pi/2 - course + gamma, with gamma the convergence at the point (the
angle from true north to grid north, clockwise positive, PROJ's convention).
gamma comes from the projection itself: the image of true north by central
differences in latitude with one Richardson step (error ~h^4, below 1e-12 rad).

Implementation.  One pyproj pipeline, built once, projects with the central
meridian at 0 and the latitude of origin at the equator; a frame centred on
(lat0, lon0) shifts longitudes by lon0 (wrapped, so that missions across the
antimeridian work) and subtracts the northing of lat0 on the central meridian.
That is the projection above (tested to 1e-8 m against pyproj with the stated
PROJ string) and lets many frames (one per item of a batch) be projected in one
call.  pyproj's Transformer is thread-safe (pyproj >= 3.1).

No web imports: numpy and pyproj only.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyproj
from numpy.typing import ArrayLike

__all__ = [
    "GEOMETRY_STEP_M",
    "GEOMETRY_TOLERANCE_M",
    "MAX_HALF_WIDTH_M",
    "MAX_LATITUDE",
    "MAX_SCALE_ERROR",
    "WGS84_A",
    "WGS84_B",
    "GeoFrame",
    "course_to_heading",
    "far_argument",
    "heading_to_course",
    "mission_centre",
    "rings_to_plane",
    "scale_error_bound",
    "to_lonlat",
    "to_plane",
]

#: WGS 84 ellipsoid: semi-major axis (m), flattening, semi-minor axis (m), first eccentricity squared.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B = WGS84_A * (1.0 - WGS84_F)
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)
#: Largest scale error accepted over a mission (dimensionless).
MAX_SCALE_ERROR = 1e-6
#: Relative margin of the scale-error bound over cosh(x / b) - 1 (the ellipsoid's fourth-order terms).
SCALE_BOUND_MARGIN = 1e-3
#: Farthest a mission's point may lie from the central meridian (m): where the bound is MAX_SCALE_ERROR.
#: (rounded down to 0.1 m: 8985.3 m).
MAX_HALF_WIDTH_M = math.floor(10.0 * WGS84_B * math.acosh(1.0 + MAX_SCALE_ERROR / (1.0 + SCALE_BOUND_MARGIN))) / 10.0
#: Largest |latitude| of a request's position (deg): true north is undefined at the poles, and
#: 0.5 deg (55 km) keeps every mission within the extent well away from them.
MAX_LATITUDE = 89.5
#: Decimal places of the centre's latitude and longitude (deg; 1e-7 deg is about 1 cm).
CENTRE_DECIMALS = 7
#: Step of the central differences in latitude (rad of latitude or longitude; about 640 m).
JACOBIAN_STEP = 1e-4
#: Step of the central differences in longitude within 2 JACOBIAN_STEP of a pole (rad): a parallel
#: there is a small circle, its image smooth in longitude on the scale of a radian; a larger step
#: keeps the differences well above the rounding of the coordinates (1e-9 m).
POLAR_STEP = 1e-2
#: Longest piece of a polygon's or line's edge mapped as a straight piece (m, on the ground): a
#: straight edge in [lon, lat] is curved in the plane (a parallel's curvature is tan(lat) / N,
#: 1.8e-5 1/m at 89.5 deg), so edges are cut into pieces of at most this length before they are
#: mapped; the sagitta of one piece is at most 25^2 * 1.8e-5 / 8 = 1.4 mm (0.02 mm at 45 deg).
GEOMETRY_STEP_M = 25.0
#: How far the image of an obstacle's or keep-in boundary's edge (straight in [lon, lat], RFC 7946)
#: may lie from the chords that stand for it in the plane (m): :func:`rings_to_plane` cuts each edge
#: into as many pieces as that takes, and the map grows its obstacles (shrinks its keep-in
#: polygon) by this much, so that the plane's polygons hold the true ones (service/geo_world.py).
GEOMETRY_TOLERANCE_M = 1e-3
#: Factor on the largest bend of an edge's image (its second derivative across the chord, from
#: second differences at a quarter, half and three quarters of the edge, extrapolated linearly to
#: its ends) when cutting it: covers a bend that is not linear along the edge.
SAGITTA_SAFETY = 1.5

_PIPELINE = (
    "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad "
    "+step +proj=tmerc +lat_0=0 +lon_0=0 +k_0=1 +x_0=0 +y_0=0 +ellps=WGS84"
)
_TM = pyproj.Transformer.from_pipeline(_PIPELINE)
_INVERSE = pyproj.enums.TransformDirection.INVERSE


def _wrap180(lon: np.ndarray) -> np.ndarray:
    """Longitudes (deg) to [-180, 180)."""
    return (np.asarray(lon, dtype=float) + 180.0) % 360.0 - 180.0


def _northing_of(lat0: np.ndarray) -> np.ndarray:
    """Northing (m) of latitude ``lat0`` on the central meridian (the meridian arc from the equator)."""
    _, y = _TM.transform(np.zeros_like(lat0), lat0)
    return np.asarray(y, dtype=float)


def to_plane(lon: ArrayLike, lat: ArrayLike, lon0: ArrayLike, lat0: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(lon, lat) in degrees -> (x, y) in metres, in the frames centred on (lat0, lon0) (broadcast)."""
    lon, lat, lon0, lat0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lon, lat, lon0, lat0)))
    x, y = _TM.transform(_wrap180(lon - lon0), lat)
    return np.asarray(x, dtype=float), np.asarray(y, dtype=float) - _northing_of(lat0)


def to_lonlat(x: ArrayLike, y: ArrayLike, lon0: ArrayLike, lat0: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) in metres in the frames centred on (lat0, lon0) -> (lon, lat) in degrees (lon in [-180, 180))."""
    x, y, lon0, lat0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, lon0, lat0)))
    dlon, lat = _TM.transform(x, y + _northing_of(lat0), direction=_INVERSE)
    return _wrap180(np.asarray(dlon, dtype=float) + lon0), np.asarray(lat, dtype=float)


def _north(dlon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """d(x, y) / d(phi) (m/rad), the image of true north, at (dlon, lat) (deg from the central
    meridian): central differences at h and h/2 with one Richardson step, in one call.

    The differences in latitude would step past a pole for a point within 2h (1.3 km) of it (a
    path over the pole has such samples): there the image of east, d(x, y) / d(lambda) by the
    same differences in longitude (at POLAR_STEP), is turned by +90 degrees (the projection is conformal and keeps
    the orientation) and scaled by M / (N cos(phi)), its length ratio to north's.  At a pole itself
    (cos(phi) = 0, true north undefined) the image of east is 0 and so is the one returned.
    """
    h = math.degrees(JACOBIAN_STEP)
    dlon = np.asarray(dlon, dtype=float)
    lat = np.asarray(lat, dtype=float)
    polar = np.abs(lat) > 90.0 - 2.0 * h
    if polar.any():
        dx, dy = np.empty_like(lat), np.empty_like(lat)
        rest = ~polar
        if rest.any():
            dx[rest], dy[rest] = _north(dlon[rest], lat[rest])
        ex, ey = _differences(dlon[polar], lat[polar], along_lon=True, step=POLAR_STEP)
        phi = np.radians(lat[polar])
        w2 = 1.0 - WGS84_E2 * np.sin(phi) ** 2
        along = WGS84_A * np.cos(phi) / np.sqrt(w2)  # N cos(phi): the parallel's radius (m)
        ratio = np.divide(_meridional_radius(lat[polar]), along, out=np.zeros_like(along), where=along > 0.0)
        dx[polar], dy[polar] = -ey * ratio, ex * ratio
        return dx, dy
    return _differences(dlon, lat, along_lon=False)


def _differences(
    dlon: np.ndarray,
    lat: np.ndarray,
    along_lon: bool,
    step: float = JACOBIAN_STEP,
) -> tuple[np.ndarray, np.ndarray]:
    """d(x, y) / d(phi), or d(x, y) / d(lambda) with ``along_lon`` (m/rad), at (dlon, lat) (deg):
    central differences at ``step`` and half of it (rad) with one Richardson step, in one projection call."""
    h = math.degrees(step)
    n = dlon.size
    steps = np.concatenate([np.full(n, h), np.full(n, -h), np.full(n, h / 2), np.full(n, -h / 2)])
    if along_lon:
        x, y = _TM.transform(np.tile(dlon, 4) + steps, np.tile(lat, 4))
    else:
        x, y = _TM.transform(np.tile(dlon, 4), np.tile(lat, 4) + steps)
    z = np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)]).reshape(2, 4, n)
    d_h = (z[:, 0] - z[:, 1]) / (2 * step)
    d_h2 = (z[:, 2] - z[:, 3]) / step
    d = (4.0 * d_h2 - d_h) / 3.0
    return d[0], d[1]


#: Positions whose argument of the spherical transverse Mercator, B = cos(lat) |sin(lon - lon0)|,
#: exceeds this lie about FAR_DISTANCE_M or more from the central meridian: they are refused
#: without being projected (the projection is singular at B = 1).
FAR_ARGUMENT = 0.5
FAR_DISTANCE_M = WGS84_A * math.atanh(FAR_ARGUMENT)


def far_argument(lon: ArrayLike, lat: ArrayLike, lon0: ArrayLike) -> np.ndarray:
    """B = cos(lat) |sin(lon - lon0)| (deg in): the sphere's transverse Mercator has x = R atanh(B)."""
    return np.cos(np.radians(lat)) * np.abs(np.sin(np.radians(_wrap180(np.asarray(lon, dtype=float) - lon0))))


def _meridional_radius(lat: np.ndarray) -> np.ndarray:
    """Meridional radius of curvature M (m) at ``lat`` (deg)."""
    w2 = 1.0 - WGS84_E2 * np.sin(np.radians(lat)) ** 2
    return WGS84_A * (1.0 - WGS84_E2) / (w2 * np.sqrt(w2))


def convergence(lon: ArrayLike, lat: ArrayLike, lon0: ArrayLike) -> np.ndarray:
    """Meridian convergence gamma (rad) at (lon, lat): the angle from true north to grid north (+y),
    clockwise positive, as PROJ defines it (positive east of the central meridian in the northern
    hemisphere, about (lon - lon0) sin(lat))."""
    lon, lat, lon0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lon, lat, lon0)))
    dx, dy = _north(_wrap180(lon - lon0).ravel(), lat.ravel())
    return -np.arctan2(dx, dy).reshape(lon.shape)


def course_to_heading(course_deg: ArrayLike, lon: ArrayLike, lat: ArrayLike, lon0: ArrayLike) -> np.ndarray:
    """Course (deg, clockwise from true north) at (lon, lat) -> heading in the plane (rad,
    counter-clockwise from +x): pi/2 - course + gamma (the projection is conformal: every
    direction turns by the convergence gamma at the point)."""
    course, lon, lat, lon0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (course_deg, lon, lat, lon0)))
    return 0.5 * math.pi - np.radians(course) + convergence(lon, lat, lon0)


def heading_to_course(heading: ArrayLike, lon: ArrayLike, lat: ArrayLike, lon0: ArrayLike) -> np.ndarray:
    """Heading in the plane (rad, counter-clockwise from +x) at (lon, lat) -> course (deg, clockwise
    from true north, in [0, 360)): the inverse of :func:`course_to_heading`."""
    heading, lon, lat, lon0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (heading, lon, lat, lon0)))
    course = np.degrees(0.5 * math.pi - heading + convergence(lon, lat, lon0)) % 360.0
    return np.where(course >= 360.0, 0.0, course)


def scale_factor(lon: ArrayLike, lat: ArrayLike, lon0: ArrayLike) -> np.ndarray:
    """Point scale k of the projection at (lon, lat): plane length / ground length (conformal: one
    number for every direction), from the image of true north."""
    lon, lat, lon0 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (lon, lat, lon0)))
    dx, dy = _north(_wrap180(lon - lon0).ravel(), lat.ravel())
    return (np.hypot(dx, dy) / _meridional_radius(lat.ravel())).reshape(lon.shape)


def scale_error_bound(half_width_m: float) -> float:
    """Upper bound of |k - 1| over the points within ``half_width_m`` of the central meridian:
    (cosh(x/b) - 1) (1 + SCALE_BOUND_MARGIN)."""
    return (math.cosh(half_width_m / WGS84_B) - 1.0) * (1.0 + SCALE_BOUND_MARGIN)


def mission_centre(lon: Iterable[float], lat: Iterable[float]) -> tuple[float, float]:
    """(lat0, lon0) of a mission: the middle of its latitudes and of its longitudes (taken around
    the first one, so that a mission across the antimeridian has its centre on it), rounded to
    CENTRE_DECIMALS places.  Plain Python: a request has a handful of positions (a batch calls
    this once per item)."""
    lon = [float(v) for v in lon]
    lat = [float(v) for v in lat]
    first = lon[0]
    rel = [(v - first + 180.0) % 360.0 - 180.0 for v in lon]
    lon0 = (first + 0.5 * (min(rel) + max(rel)) + 180.0) % 360.0 - 180.0
    lat0 = 0.5 * (min(lat) + max(lat))
    return round(lat0, CENTRE_DECIMALS), round(lon0, CENTRE_DECIMALS) + 0.0


def proj_string(lat0: float, lon0: float) -> str:
    """The PROJ string of the frame centred on (lat0, lon0)."""
    return f"+proj=tmerc +lat_0={lat0!r} +lon_0={lon0!r} +k_0=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"


@dataclass(frozen=True)
class GeoFrame:
    """The plane of one mission: transverse Mercator centred on (lat0, lon0) (see the module docstring)."""

    lat0: float
    lon0: float

    @classmethod
    def around(cls, lon: Iterable[float], lat: Iterable[float]) -> GeoFrame:
        """The frame centred on the mission whose positions are ``lon``, ``lat`` (deg)."""
        lat0, lon0 = mission_centre(lon, lat)
        return cls(lat0, lon0)

    @property
    def proj(self) -> str:
        return proj_string(self.lat0, self.lon0)

    def to_plane(self, lon: ArrayLike, lat: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        return to_plane(lon, lat, self.lon0, self.lat0)

    def to_lonlat(self, x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        return to_lonlat(x, y, self.lon0, self.lat0)

    def course_to_heading(self, course_deg: ArrayLike, lon: ArrayLike, lat: ArrayLike) -> np.ndarray:
        return course_to_heading(course_deg, lon, lat, self.lon0)

    def heading_to_course(self, heading: ArrayLike, lon: ArrayLike, lat: ArrayLike) -> np.ndarray:
        return heading_to_course(heading, lon, lat, self.lon0)

    def convergence(self, lon: ArrayLike, lat: ArrayLike) -> np.ndarray:
        return convergence(lon, lat, self.lon0)

    def scale_factor(self, lon: ArrayLike, lat: ArrayLike) -> np.ndarray:
        return scale_factor(lon, lat, self.lon0)

    def geometry_to_plane(self, geometry: dict[str, Any]) -> dict[str, Any]:
        """A GeoJSON geometry with [lon, lat] positions -> the same geometry in the plane ([x, y], m)."""
        return map_geometry(geometry, self, to="plane")

    def geometry_to_lonlat(self, geometry: dict[str, Any]) -> dict[str, Any]:
        """A geometry in the plane ([x, y], m) -> the same geometry with [lon, lat] positions."""
        return map_geometry(geometry, self, to="lonlat")


# ------------------------------------------------------------------------------ geometry --
#: Nesting depth of the positions of each GeoJSON geometry type (0: one position).
GEOMETRY_DEPTH = {"Point": 0, "MultiPoint": 1, "LineString": 1, "MultiLineString": 2, "Polygon": 2, "MultiPolygon": 3}
#: Types whose consecutive positions are joined by edges (densified before they are mapped).
_EDGED = {"LineString": 1, "MultiLineString": 2, "Polygon": 2, "MultiPolygon": 3}


def map_geometry(geometry: dict[str, Any], frame: GeoFrame, to: str) -> dict[str, Any]:
    """Map a GeoJSON geometry (a dict with ``type`` and ``coordinates``) between [lon, lat] (deg) and
    the frame's plane ([x, y], m); ``to`` is ``"plane"`` or ``"lonlat"``.

    Edges (of lines and polygon rings) are first cut into pieces of at most GEOMETRY_STEP_M on
    the ground (linearly in the source coordinates: an edge is straight where the geometry was
    drawn), so that the mapped geometry follows the edges to a millimetre or better; a ring stays
    closed and keeps its orientation (the projection preserves it: x east, y north).  A third
    coordinate (altitude) is kept as it is.  All positions are mapped in one call.
    """
    kind = geometry.get("type")
    if to not in ("plane", "lonlat"):
        raise ValueError(f"to must be 'plane' or 'lonlat', not {to!r}")
    if kind == "GeometryCollection":
        return {"type": kind, "geometries": [map_geometry(g, frame, to) for g in geometry["geometries"]]}
    if kind not in GEOMETRY_DEPTH:
        raise ValueError(f"not a GeoJSON geometry type: {kind!r}")
    depth = GEOMETRY_DEPTH[kind]
    lines: list = []  # every run of positions (a line, a ring, a point), in order

    coords = geometry["coordinates"]
    if depth == 0:
        lines.append([coords])
    elif kind == "MultiPoint":
        lines.extend([[p] for p in coords])
    else:

        def runs(node, level):
            if level == _EDGED[kind] - 1:
                lines.append(node)
                return
            for child in node:
                runs(child, level + 1)

        runs(coords, 0)

    dense = [_densify(run, frame, to) if kind in _EDGED else np.asarray(run, dtype=float) for run in lines]
    sizes = [len(run) for run in dense]
    allpts = np.concatenate(dense) if dense else np.empty((0, 2))
    if to == "plane":
        a, b = frame.to_plane(allpts[:, 0], allpts[:, 1])
    else:
        a, b = frame.to_lonlat(allpts[:, 0], allpts[:, 1])
    mapped = np.column_stack([a, b, allpts[:, 2:]]) if allpts.shape[1] > 2 else np.column_stack([a, b])
    out_runs, first = [], 0
    for n in sizes:
        out_runs.append(mapped[first : first + n].tolist())
        first += n

    it = iter(out_runs)
    if depth == 0:
        new = next(it)[0]
    elif kind == "MultiPoint":
        new = [next(it)[0] for _ in coords]
    else:

        def rebuild(node, level):
            if level == _EDGED[kind] - 1:
                return next(it)
            return [rebuild(child, level + 1) for child in node]

        new = rebuild(coords, 0)
    return {**{k: v for k, v in geometry.items() if k not in ("coordinates", "bbox")}, "type": kind, "coordinates": new}


def _densify(run: ArrayLike, frame: GeoFrame, to: str) -> np.ndarray:
    """Positions of one line or ring with every edge cut into pieces of at most GEOMETRY_STEP_M."""
    pts = np.asarray(run, dtype=float)
    if len(pts) < 2:
        return pts
    if to == "plane":  # source [lon, lat]: ground length of each edge, from its projected chord
        x, y = frame.to_plane(pts[:, 0], pts[:, 1])
        a, b = pts[:, 0].copy(), pts[:, 1]
        a = frame.lon0 + _wrap180(a - frame.lon0)  # interpolate longitudes without a jump at +-180
    else:
        x, y = pts[:, 0], pts[:, 1]
        a, b = x, y
    length = np.hypot(np.diff(x), np.diff(y))
    pieces = np.maximum(1, np.ceil(length / GEOMETRY_STEP_M).astype(int))
    out = [pts[:1]]
    for i, n in enumerate(pieces):
        t = np.arange(1, n + 1) / n
        seg = np.empty((n, pts.shape[1]))
        seg[:, 0] = a[i] + (a[i + 1] - a[i]) * t
        seg[:, 1] = b[i] + (b[i + 1] - b[i]) * t
        if pts.shape[1] > 2:
            seg[:, 2:] = pts[i, 2:] + (pts[i + 1, 2:] - pts[i, 2:]) * t[:, None]
        seg[-1] = pts[i + 1]  # the original vertex, exactly (a ring stays closed)
        out.append(seg)
    return np.concatenate(out)


def rings_to_plane(
    rings: list[np.ndarray], frame: GeoFrame, tolerance: float = GEOMETRY_TOLERANCE_M, max_positions: int | None = None
) -> list[np.ndarray] | int:
    """Lines or rings of [lon, lat] positions (deg; each an (n, 2) array) -> their images in the
    frame's plane ((m, 2) arrays of [x, y], m), every edge cut into pieces whose image lies within
    ``tolerance`` (m) of its chord.

    An edge is straight in [lon, lat] (RFC 7946), so its image P(t) (t in [0, 1] along the edge) is
    a curve; B, the largest |P''| across the chord, is estimated by second differences of its
    images at a quarter, half and three quarters of the edge, extrapolated linearly to its ends
    (the bend changes sign where an edge crosses the equator), and the edge is cut into
    n = ceil(sqrt(SAGITTA_SAFETY * B / (8 tolerance))) equal pieces (in [lon, lat]): each then lies
    within B / (8 n^2) of its chord.  Longitudes are interpolated around the
    central meridian (no jump at +-180).  The vertices keep their own images exactly (a ring stays
    closed).  Two projection calls in all, whatever the number of rings.  With
    ``max_positions``, the total number of positions the images would have, when more than it,
    is returned instead (nothing is mapped).
    """
    if not rings:
        return []
    sizes = np.array([len(r) for r in rings])
    pts = np.concatenate([np.asarray(r, dtype=float)[:, :2] for r in rings])
    lon = frame.lon0 + _wrap180(pts[:, 0] - frame.lon0)
    lat = pts[:, 1]
    ends = np.cumsum(sizes)
    is_last = np.zeros(len(pts), dtype=bool)
    is_last[ends - 1] = True
    first = np.flatnonzero(~is_last)  # edge e joins position first[e] and first[e] + 1
    a0, b0, a1, b1 = lon[first], lat[first], lon[first + 1], lat[first + 1]
    t = np.array([0.25, 0.5, 0.75])
    qa = (a0[:, None] + (a1 - a0)[:, None] * t).ravel()
    qb = (b0[:, None] + (b1 - b0)[:, None] * t).ravel()
    x, y = frame.to_plane(np.concatenate([lon, qa]), np.concatenate([lat, qb]))
    vx, vy = x[: len(pts)], y[: len(pts)]
    qx, qy = x[len(pts) :].reshape(-1, 3), y[len(pts) :].reshape(-1, 3)
    # the image's second derivative (in the edge's parameter t in [0, 1]) across the chord, by
    # second differences at t = 1/4, 1/2, 3/4, and extrapolated linearly to both ends
    ex = np.column_stack([vx[first], qx, vx[first + 1]])
    ey = np.column_stack([vy[first], qy, vy[first + 1]])
    cx, cy = ex[:, 4] - ex[:, 0], ey[:, 4] - ey[:, 0]
    chord = np.hypot(cx, cy)
    safe = np.where(chord > 0.0, chord, 1.0)
    nx = np.where(chord > 0.0, -cy / safe, 0.0)  # the chord's left normal (any, for a point)
    ny = np.where(chord > 0.0, cx / safe, 1.0)
    across = ex * nx[:, None] + ey * ny[:, None]
    second = 16.0 * (across[:, :-2] - 2.0 * across[:, 1:-1] + across[:, 2:])
    tips = np.column_stack([2.0 * second[:, 0] - second[:, 1], 2.0 * second[:, 2] - second[:, 1]])
    bend = np.abs(np.column_stack([second, tips])).max(axis=1)
    # a piece of 1/n of the edge lies within bend / (8 n^2) of its chord
    pieces = np.maximum(1, np.ceil(np.sqrt(SAGITTA_SAFETY * bend / (8.0 * tolerance)))).astype(np.int64)
    total = int(pieces.sum()) + len(rings)
    if max_positions is not None and total > max_positions:
        return total
    # the inner points of every edge (pieces - 1 of them), all projected in one call
    inner = pieces - 1
    edge_of = np.repeat(np.arange(first.size), inner)
    step = np.arange(int(inner.sum())) - np.repeat(np.cumsum(inner) - inner, inner) + 1
    frac = step / pieces[edge_of]
    ix, iy = frame.to_plane(a0[edge_of] + (a1 - a0)[edge_of] * frac, b0[edge_of] + (b1 - b0)[edge_of] * frac)
    # each ring: its first vertex, then per edge its inner points and its end vertex
    out_x = np.empty(total)
    out_y = np.empty(total)
    count = np.ones(len(pts), dtype=np.int64)  # positions each vertex starts (itself + inner points after it)
    count[first] += inner
    start = np.cumsum(count) - count
    out_x[start] = vx
    out_y[start] = vy
    where = start[first][edge_of] + step
    out_x[where] = ix
    out_y[where] = iy
    bounds = np.concatenate([[0], np.cumsum(count)[ends - 1]])
    xy = np.column_stack([out_x, out_y])
    return [xy[bounds[i] : bounds[i + 1]] for i in range(len(rings))]
