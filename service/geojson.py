"""GeoJSON answers of POST /plan: ``Accept: application/geo+json`` or ``?format=geojson``.

The answer is an RFC 7946 FeatureCollection:

* ``path``: the path as a LineString of its samples (per the request's ``sampling``; a
  MultiLineString, cut at the antimeridian as RFC 7946 section 3.1.9 asks, when it crosses it;
  a Point, its one sample, when the path has no length: the goal on the start), with the key
  numbers of the answer as properties;
* ``start`` and ``goal``: Points, with the course (deg) and the plane's heading (rad);
* ``via-1``, ``via-2``, ...: the via points as Points, with the arc length where the path crosses them;
* ``obstacle-0``, ``obstacle-1``, ... and ``keep-in``: the request's obstacles (Polygons, MultiPolygons)
  and keep-in polygon, in its own positions, when it has them (the path's properties then carry
  ``clearance``, ``min_clearance`` and ``avoidance``).

Positions are [longitude, latitude] in degrees (WGS 84), never with an altitude. In the
local frame the same collection carries planar [x, y] positions in metres, which are not
RFC 7946 positions: its ``frame`` member (a foreign member, RFC 7946 section 6.1) says so,
and so does every feature's ``frame`` property. Polygons are written with :func:`right_hand`:
exterior rings counter-clockwise, holes clockwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from starlette.responses import Response

from .responses import check_finite, dumps
from .svg import _accept_q

__all__ = [
    "GEOJSON_MEDIA_TYPE",
    "feature_collection",
    "geojson_response",
    "right_hand",
    "split_antimeridian",
    "wants_geojson",
]

GEOJSON_MEDIA_TYPE = "application/geo+json"

_LOCAL_NOTE = (
    "coordinates are planar [x, y] in metres in the request's local frame, not WGS 84 "
    "longitude/latitude: not RFC 7946 positions"
)
_WGS84_NOTE = "coordinates are [longitude, latitude] in degrees, WGS 84 (RFC 7946)"


def wants_geojson(fmt: str | None, accept: str | None) -> bool:
    """True for ``format=geojson``; without ``format``, when Accept ranks application/geo+json above
    both application/json and image/svg+xml (``*/*`` and ties keep JSON)."""
    if fmt is not None:
        return fmt == "geojson"
    if not accept:
        return False
    q = _accept_q(accept)
    geo = q.get(GEOJSON_MEDIA_TYPE, 0.0)
    json_q = q.get("application/json", q.get("application/*", q.get("*/*", 0.0)))
    svg = q.get("image/svg+xml", q.get("image/*", 0.0))
    return geo > 0.0 and geo > json_q and geo >= svg


def _signed_area(ring: list[list[float]], lonlat: bool = False) -> float:
    """Twice the signed area of a ring (shoelace): > 0 counter-clockwise (with ``lonlat``, the
    longitudes taken around the first one: a ring across the antimeridian)."""
    a = np.asarray(ring, dtype=float)
    x, y = a[:, 0], a[:, 1]
    if lonlat:
        x = (x - x[0] + 180.0) % 360.0 - 180.0
    return float(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def right_hand(polygon: list[list[list[float]]], lonlat: bool = False) -> list[list[list[float]]]:
    """A polygon's rings per RFC 7946's right-hand rule: the exterior counter-clockwise, holes clockwise."""
    out = []
    for i, ring in enumerate(polygon):
        ccw = _signed_area(ring, lonlat) > 0.0
        out.append(list(ring) if ccw == (i == 0) else list(reversed(ring)))
    return out


def split_antimeridian(positions: list[list[float]]) -> list[list[list[float]]]:
    """A line of [lon, lat] positions cut where it crosses the antimeridian (a jump of more than 180
    deg in longitude): the crossing point is interpolated on +-180 and ends one piece, starts the next."""
    pieces, current = [], [positions[0]]
    for a, b in zip(positions[:-1], positions[1:]):
        if abs(b[0] - a[0]) > 180.0:
            east = a[0] > 0.0  # crossing eastwards: +180 -> -180
            b_unwrapped = b[0] + (360.0 if east else -360.0)
            edge = 180.0 if east else -180.0
            t = (edge - a[0]) / (b_unwrapped - a[0])
            lat = a[1] + t * (b[1] - a[1])
            current.append([edge, lat])
            pieces.append(current)
            current = [[-edge, lat]]
        current.append(b)
    pieces.append(current)
    return [p for p in pieces if len(p) >= 2]


def _point(fid: str, coords: list[float], properties: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "Feature",
        "id": fid,
        "geometry": {"type": "Point", "coordinates": coords},
        "properties": properties,
    }


def feature_collection(body: Any, local: Any, answer: dict[str, Any]) -> dict[str, Any]:
    """The FeatureCollection of a /plan ``answer`` (with samples) to ``body`` (a local PlanRequest or a
    GeoPlanRequest; ``local`` is the request as planned in the plane)."""
    geo = getattr(body, "frame", "local") == "wgs84"
    samples = answer["samples"]
    if geo:
        line = np.column_stack([samples["lon"], samples["lat"]]).tolist()
    else:
        line = np.column_stack([samples["x"], samples["y"]]).tolist()
    frame_name = "wgs84" if geo else "local"
    checks, par, dub = answer["checks"], answer["parameters"], answer["dubins"]
    props: dict[str, Any] = {
        "role": "path",
        "frame": frame_name,
        "word": answer["word"],
        "length": answer["length"],
        "dubins_word": dub["word"],
        "dubins_length": dub["length"],
        "length_over_dubins": answer["length"] / dub["length"] if dub["length"] > 0 else 1.0,
        "samples": len(line),
        "c": par["c"],
        "max_curvature": par["max_curvature"],
        "max_curvature_rate": par["max_curvature_rate"],
        "max_curvature_accel": par["max_curvature_accel"],
        "within_limits": checks["within_limits"],
        "end_position_error": checks["end_position_error"],
        "end_heading_error": checks["end_heading_error"],
        "solve_time_ms": answer["solve_time_ms"],
        "units": {"length": "m", "curvature": "1/m", "end_position_error": "m", "end_heading_error": "rad"},
    }
    guidance = answer.get("guidance")
    if guidance is not None:
        props["speed"] = guidance["speed"]
        props["duration"] = guidance["duration"]
    if geo:
        fr = answer["frame"]
        props["projection"] = fr["projection"]
        props["scale_error_bound"] = fr["scale_error_bound"]
        pieces = split_antimeridian(line)
    else:
        pieces = [line]
    if len(line) == 1:  # a path of no length (geojson_response refuses one sample of a longer path)
        geometry = {"type": "Point", "coordinates": line[0]}
    elif len(pieces) == 1:
        geometry = {"type": "LineString", "coordinates": pieces[0]}
    else:
        geometry = {"type": "MultiLineString", "coordinates": pieces}
    features = [{"type": "Feature", "id": "path", "geometry": geometry, "properties": props}]
    for name in ("start", "goal"):
        pose, planar = getattr(body, name), getattr(local, name)
        if geo:
            features.append(
                _point(
                    name,
                    [pose.lon, pose.lat],
                    {"role": name, "frame": frame_name, "course": pose.course, "heading": planar.heading},
                )
            )
        else:
            features.append(
                _point(name, [pose.x, pose.y], {"role": name, "frame": frame_name, "heading": pose.heading})
            )
    for i, (via, s) in enumerate(zip(body.waypoints, answer["waypoint_s"]), 1):
        coords = [via.lon, via.lat] if geo else [via.x, via.y]
        features.append(_point(f"via-{i}", coords, {"role": "via", "frame": frame_name, "index": i - 1, "s": s}))
    features.extend(_map_features(body, frame_name))
    avoidance = answer.get("avoidance")
    if avoidance is not None:
        props["clearance"] = avoidance["clearance"]
        props["min_clearance"] = checks["min_clearance"]
        props["avoidance"] = avoidance["method"]
        props["units"]["min_clearance"] = "m"
    frame = (
        {
            "name": "wgs84",
            "coordinates": _WGS84_NOTE,
            "projection": answer["frame"]["projection"],
            "scale_error_bound": answer["frame"]["scale_error_bound"],
        }
        if geo
        else {"name": "local", "coordinates": _LOCAL_NOTE, "units": "m"}
    )
    return {"type": "FeatureCollection", "frame": frame, "features": features}


def _map_features(body: Any, frame_name: str) -> list[dict[str, Any]]:
    """The request's obstacles (``obstacle-0``, ...) and keep-in polygon (``keep-in``) as Features, in
    the request's own positions ([lon, lat] in wgs84), rings per the right-hand rule."""
    out = []
    geo = frame_name == "wgs84"
    for i, ob in enumerate(getattr(body, "obstacles", None) or []):
        coords = (
            right_hand(ob.coordinates, geo)
            if ob.type == "Polygon"
            else [right_hand(poly, geo) for poly in ob.coordinates]
        )
        out.append(
            {
                "type": "Feature",
                "id": f"obstacle-{i}",
                "geometry": {"type": ob.type, "coordinates": coords},
                "properties": {"role": "obstacle", "frame": frame_name, "index": i, "field": f"obstacles[{i}]"},
            }
        )
    keep = getattr(body, "keep_in", None)
    if keep is not None:
        out.append(
            {
                "type": "Feature",
                "id": "keep-in",
                "geometry": {"type": "Polygon", "coordinates": right_hand(keep.coordinates, geo)},
                "properties": {"role": "keep_in", "frame": frame_name, "field": "keep_in"},
            }
        )
    return out


def geojson_response(body: Any, local: Any, answer: dict[str, Any]) -> Response:
    """The GeoJSON answer of POST /plan (``Vary: Accept``); NaN/Infinity are refused as in every answer."""
    from smoothpath.core.errors import InvalidInput

    if len(answer["samples"]["s"]) < 2 and answer["length"] > 0.0:
        field = "sampling.count" if body.sampling is not None and body.sampling.count is not None else "sampling"
        raise InvalidInput(field, "a GeoJSON answer draws the path as a LineString, which needs at least 2 samples")
    content = feature_collection(body, local, check_finite(answer))
    return Response(dumps(content), media_type=GEOJSON_MEDIA_TYPE, headers={"Vary": "Accept"})
