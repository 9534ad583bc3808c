"""A wgs84 request planned in its plane: conversion before the solve, and after it.

:func:`to_local` turns GeoPlanRequests into the local PlanRequests that the
planner solves (positions projected, courses turned into headings, all in one
call of the projection for many requests, as a batch has them) and the
:class:`GeoMission` of each; after the solve, :meth:`GeoMission.check_path`
bounds how far the path strays from the central meridian (refused past the
extent) and :meth:`GeoMission.decorate` adds the latitude, longitude and course
columns and the ``frame`` block to the answer.  No web imports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from smoothpath.core.errors import InvalidInput
from smoothpath.core.geometry.path import Path
from smoothpath.core.world.polygons import World

from . import geoframe
from .geo_schemas import GeoPlanRequest, GeoPoint, GeoPose
from .geo_world import GeoMap, PlaneMap, ground_clearance, plane_clearance
from .plan_schemas import PlanRequest, Point, Pose
from .settings import Settings

__all__ = ["GeoMission", "path_half_width", "to_local"]

GEO_UNITS_EXTRA = {"lat": "deg", "lon": "deg", "course": "deg"}


@dataclass
class GeoMission:
    """One wgs84 request in its plane."""

    frame: geoframe.GeoFrame
    local: PlanRequest
    input_half_width: float  # max |x| of the request's positions and of its map (m)
    half_width: float | None = None  # with the path, once checked
    geo_map: GeoMap | None = None  # the map in [lon, lat] (service/geo_world.py)
    plane: PlaneMap | None = None  # and in this mission's plane

    def world(self, settings: Settings) -> World | None:
        """The core's World of the mission's map in its plane (None without a map)."""
        return None if self.plane is None else self.plane.world(settings)

    def check_path(self, path: Path) -> float:
        """The mission's half-width with its path (m); a path past the extent is refused."""
        width = max(self.input_half_width, path_half_width(path))
        if not width <= geoframe.MAX_HALF_WIDTH_M:
            raise InvalidInput(
                "limits.max_curvature",
                (
                    f"the path reaches {width:.6g} m from the central meridian of the mission's projection, past "
                    f"the extent of {geoframe.MAX_HALF_WIDTH_M:g} m where its scale error stays below "
                    f"{geoframe.MAX_SCALE_ERROR:g}: its turns (radius at least 1/max_curvature) take it too far east "
                    "or west; allow more curvature, or plan the mission in shorter legs"
                ),
            )
        self.half_width = width
        return width

    def decorate(self, answer: dict[str, Any]) -> dict[str, Any]:
        """Add the frame block and (with samples) the lat, lon and course columns to ``answer``."""
        assert self.half_width is not None, "check_path first"
        frame, local = self.frame, self.local
        samples = answer.get("samples")
        if samples is not None:
            lon, lat = frame.to_lonlat(samples["x"], samples["y"])
            samples["lat"] = lat
            samples["lon"] = lon
            samples["course"] = frame.heading_to_course(samples["heading"], lon, lat)
        answer["frame"] = {
            "name": "wgs84",
            "projection": frame.proj,
            "centre": {"lat": frame.lat0, "lon": frame.lon0},
            "half_width": self.half_width,
            "max_half_width": geoframe.MAX_HALF_WIDTH_M,
            "scale_error_bound": geoframe.scale_error_bound(self.half_width),
            "max_scale_error": geoframe.MAX_SCALE_ERROR,
            "start": {"x": local.start.x, "y": local.start.y, "heading": local.start.heading},
            "goal": {"x": local.goal.x, "y": local.goal.y, "heading": local.goal.heading},
            "waypoints": [{"x": w.x, "y": w.y} for w in local.waypoints],
        }
        answer["units"] = {**answer["units"], **GEO_UNITS_EXTRA}
        if self.geo_map is not None and answer.get("avoidance") is not None:
            # certified on the ground: the plane's bound over the largest scale of the mission
            checks = answer["checks"]
            checks["min_clearance"] = ground_clearance(checks["min_clearance"], answer["frame"]["scale_error_bound"])
            answer["avoidance"]["clearance"] = self.geo_map.clearance
        return answer


def to_local(
    bodies: Sequence[GeoPlanRequest],
    settings: Settings | None = None,
    shared: GeoMap | None = None,
) -> list[GeoMission | InvalidInput]:
    """The GeoMission of each request (its frame, its local PlanRequest), or the InvalidInput that
    refuses it (a position past the extent, named by its field); one projection call for all.

    The map: ``shared`` (a batch's top-level one, for every request), else each request's own
    (:meth:`GeoMap.of`, which raises LimitExceeded or InvalidInput for a map over the server's
    caps or with an invalid polygon; ``settings`` gives the caps).  Its extreme positions count in
    the centre of the mission, and it is mapped into the mission's plane (a geometry past the
    extent refuses the request, named ``obstacles.<i>`` or ``keep_in``)."""
    if not bodies:
        return []
    maps: list[GeoMap | None] = []
    frames, fields, lons, lats, owner = [], [], [], [], []
    for i, body in enumerate(bodies):
        geo_map = shared
        if geo_map is None and (body.obstacles or body.keep_in):
            assert settings is not None, "a request with a map is checked against the server's settings"
            geo_map = GeoMap.of(body.obstacles, body.keep_in, body.clearance, settings)
        maps.append(geo_map)
        names = ["start", "goal", *(f"waypoints.{j}" for j in range(len(body.waypoints)))]
        pts: list[GeoPose | GeoPoint] = [body.start, body.goal, *body.waypoints]
        lon = [p.lon for p in pts]
        lat = [p.lat for p in pts]
        if geo_map is None:
            frames.append(geoframe.GeoFrame.around(lon, lat))
        else:
            more_lon, more_lat = geo_map.centre_positions()
            frames.append(geoframe.GeoFrame.around(lon + more_lon, lat + more_lat))
        fields.append(names)
        lons.extend(lon)
        lats.extend(lat)
        owner.extend([i] * len(pts))
    owner_a = np.asarray(owner)
    lon0 = np.array([f.lon0 for f in frames])[owner_a]
    lat0 = np.array([f.lat0 for f in frames])[owner_a]
    lon_a, lat_a = np.asarray(lons), np.asarray(lats)
    # positions a quarter of the globe away or so are not projected (the projection is singular there)
    near = geoframe.far_argument(lon_a, lat_a, lon0) <= geoframe.FAR_ARGUMENT
    x, y = np.full(lon_a.shape, math.inf), np.zeros(lon_a.shape)
    x[near], y[near] = geoframe.to_plane(lon_a[near], lat_a[near], lon0[near], lat0[near])
    inside = np.abs(x) <= geoframe.MAX_HALF_WIDTH_M  # NaN (out of the projection) too
    n = len(bodies)
    first = np.flatnonzero(np.r_[True, owner_a[1:] != owner_a[:-1]])
    last = np.r_[first[1:], len(owner)]
    fits = np.logical_and.reduceat(inside, first)
    # the start and goal courses (the first two positions of each request), of the requests within the extent
    good = np.flatnonzero(fits)
    ends = np.concatenate([first[good], first[good] + 1])
    courses = np.array(
        [bodies[i].start.course for i in good.tolist()] + [bodies[i].goal.course for i in good.tolist()], dtype=float
    )
    headings = np.zeros(2 * n)
    if good.size:
        headings[np.concatenate([good, good + n])] = geoframe.course_to_heading(
            courses, lon_a[ends], lat_a[ends], lon0[ends]
        )
    out: list[GeoMission | InvalidInput] = []
    for i, body in enumerate(bodies):
        lo, hi = first[i], last[i]
        xs, ys = x[lo:hi], y[lo:hi]
        geo_map = maps[i]
        if not fits[i]:
            j = int(np.flatnonzero(~inside[lo:hi])[0])
            far = f"{float(abs(xs[j])):.6g} m" if math.isfinite(xs[j]) else f"more than {geoframe.FAR_DISTANCE_M:.3g} m"
            out.append(
                InvalidInput(
                    fields[i][j],
                    (
                        f"lies {far} from the central meridian of the mission's projection (centre lat "
                        f"{frames[i].lat0:g}, lon {frames[i].lon0:g}), past the extent of "
                        f"{geoframe.MAX_HALF_WIDTH_M:g} m where its scale error stays below "
                        f"{geoframe.MAX_SCALE_ERROR:g}: the mission "
                        f"{'with its map ' if geo_map is not None else ''}is too wide east to west; plan it in "
                        "shorter legs"
                    ),
                )
            )
            continue
        plane: PlaneMap | None = None
        world: dict[str, Any] = {}
        width = float(np.max(np.abs(xs)))
        if geo_map is not None:
            assert settings is not None, "a request with a map is checked against the server's settings"
            mapped = geo_map.in_plane(frames[i], settings)
            if isinstance(mapped, InvalidInput):
                out.append(mapped)
                continue
            plane = mapped
            width = max(width, plane.half_width)
            world = {
                "obstacles": plane.obstacles,
                "keep_in": plane.keep_in,
                "clearance": plane_clearance(geo_map.clearance),
            }
        start = Pose.model_construct(x=float(xs[0]), y=float(ys[0]), heading=float(headings[i]))
        goal = Pose.model_construct(x=float(xs[1]), y=float(ys[1]), heading=float(headings[n + i]))
        vias = [Point.model_construct(x=float(a), y=float(b)) for a, b in zip(xs[2:], ys[2:])]
        local = PlanRequest.model_construct(
            start=start,
            goal=goal,
            waypoints=vias,
            limits=body.limits,
            shape=body.shape,
            speed=body.speed,
            comfort=body.comfort,
            sampling=body.sampling,
            words=body.words,
            frame="local",
            **world,
        )
        out.append(GeoMission(frames[i], local, width, geo_map=geo_map, plane=plane))
    return out


def path_half_width(path: Path) -> float:
    """An upper bound of |x| over a path (m), from its segments in closed form: a line's extremes
    are its ends, an arc's its ends and the points of its circle where the heading is +-pi/2, and a
    transition lies within (|x0| + |x1| + length) / 2 (it is within arc length of both ends)."""
    widest = 0.0
    segments = path.segments
    x1, _, th1 = path.segment_start(0) if segments else path.start
    widest = abs(x1)
    for i, seg in enumerate(segments):
        x0, th0 = x1, th1
        x1, _, th1 = path.segment_start(i + 1)
        widest = max(widest, abs(x1))
        if seg.kind == "arc" and seg.curvature_start != 0.0:
            k = seg.curvature_start
            lo, hi = sorted((th0, th0 + k * seg.length))
            for sign in (1.0, -1.0):  # sin(theta) = sign at sign*pi/2 + 2 pi n
                base = sign * 0.5 * math.pi
                n = math.ceil((lo - base) / (2.0 * math.pi))
                if base + 2.0 * math.pi * n <= hi:
                    widest = max(widest, abs(x0 + (sign - math.sin(th0)) / k))
        elif seg.kind == "transition":
            widest = max(widest, 0.5 * (abs(x0) + abs(x1) + seg.length))
    return widest
