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

from . import geoframe
from .geo_schemas import GeoPlanRequest
from .plan_schemas import PlanRequest, Point, Pose

__all__ = ["GeoMission", "path_half_width", "to_local"]

GEO_UNITS_EXTRA = {"lat": "deg", "lon": "deg", "course": "deg"}


@dataclass
class GeoMission:
    """One wgs84 request in its plane."""

    frame: geoframe.GeoFrame
    local: PlanRequest
    input_half_width: float        # max |x| of the request's positions (m)
    half_width: float | None = None  # with the path, once checked

    def check_path(self, path) -> float:
        """The mission's half-width with its path (m); a path past the extent is refused."""
        width = max(self.input_half_width, path_half_width(path))
        if not width <= geoframe.MAX_HALF_WIDTH_M:
            raise InvalidInput("limits.max_curvature", (
                f"the path reaches {width:.6g} m from the central meridian of the mission's projection, past "
                f"the extent of {geoframe.MAX_HALF_WIDTH_M:g} m where its scale error stays below "
                f"{geoframe.MAX_SCALE_ERROR:g}: its turns (radius at least 1/max_curvature) take it too far east "
                "or west; allow more curvature, or plan the mission in shorter legs"))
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
            "name": "wgs84", "projection": frame.proj, "centre": {"lat": frame.lat0, "lon": frame.lon0},
            "half_width": self.half_width, "max_half_width": geoframe.MAX_HALF_WIDTH_M,
            "scale_error_bound": geoframe.scale_error_bound(self.half_width),
            "max_scale_error": geoframe.MAX_SCALE_ERROR,
            "start": {"x": local.start.x, "y": local.start.y, "heading": local.start.heading},
            "goal": {"x": local.goal.x, "y": local.goal.y, "heading": local.goal.heading},
            "waypoints": [{"x": w.x, "y": w.y} for w in local.waypoints],
        }
        answer["units"] = {**answer["units"], **GEO_UNITS_EXTRA}
        return answer


def to_local(bodies: Sequence[GeoPlanRequest]) -> list[GeoMission | InvalidInput]:
    """The GeoMission of each request (its frame, its local PlanRequest), or the InvalidInput that
    refuses it (a position past the extent, named by its field); one projection call for all."""
    if not bodies:
        return []
    frames, fields, lons, lats, owner = [], [], [], [], []
    for i, body in enumerate(bodies):
        names = ["start", "goal", *(f"waypoints.{j}" for j in range(len(body.waypoints)))]
        pts = [body.start, body.goal, *body.waypoints]
        lon = [p.lon for p in pts]
        lat = [p.lat for p in pts]
        frames.append(geoframe.GeoFrame.around(lon, lat))
        fields.append(names)
        lons.extend(lon)
        lats.extend(lat)
        owner.extend([i] * len(pts))
    owner_a = np.asarray(owner)
    lon0 = np.array([f.lon0 for f in frames])[owner_a]
    lat0 = np.array([f.lat0 for f in frames])[owner_a]
    lon_a, lat_a = np.asarray(lons), np.asarray(lats)
    x, y = geoframe.to_plane(lon_a, lat_a, lon0, lat0)
    # the start and goal courses (the first two positions of each request)
    first = np.flatnonzero(np.r_[True, owner_a[1:] != owner_a[:-1]])
    ends = np.concatenate([first, first + 1])
    courses = np.array([b.start.course for b in bodies] + [b.goal.course for b in bodies])
    headings = geoframe.course_to_heading(courses, lon_a[ends], lat_a[ends], lon0[ends])
    n = len(bodies)
    out: list[GeoMission | InvalidInput] = []
    for i, body in enumerate(bodies):
        lo = first[i]
        hi = first[i + 1] if i + 1 < n else len(owner)
        xs, ys = x[lo:hi], y[lo:hi]
        bad = np.flatnonzero(~(np.abs(xs) <= geoframe.MAX_HALF_WIDTH_M))  # NaN (out of the projection) too
        if bad.size:
            j = int(bad[0])
            far = float(abs(xs[j])) if math.isfinite(xs[j]) else math.inf
            out.append(InvalidInput(fields[i][j], (
                f"lies {far:.6g} m from the central meridian of the mission's projection (centre lat "
                f"{frames[i].lat0:g}, lon {frames[i].lon0:g}), past the extent of {geoframe.MAX_HALF_WIDTH_M:g} m "
                f"where its scale error stays below {geoframe.MAX_SCALE_ERROR:g}: the mission is too wide east "
                "to west; plan it in shorter legs")))
            continue
        start = Pose.model_construct(x=float(xs[0]), y=float(ys[0]), heading=float(headings[i]))
        goal = Pose.model_construct(x=float(xs[1]), y=float(ys[1]), heading=float(headings[n + i]))
        vias = [Point.model_construct(x=float(a), y=float(b)) for a, b in zip(xs[2:], ys[2:])]
        local = PlanRequest.model_construct(
            start=start, goal=goal, waypoints=vias, limits=body.limits, shape=body.shape, speed=body.speed,
            comfort=body.comfort, sampling=body.sampling, words=body.words, frame="local")
        out.append(GeoMission(frames[i], local, float(np.max(np.abs(xs)))))
    return out


def path_half_width(path) -> float:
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
            for sign in (1.0, -1.0):                      # sin(theta) = sign at sign*pi/2 + 2 pi n
                base = sign * 0.5 * math.pi
                n = math.ceil((lo - base) / (2.0 * math.pi))
                if base + 2.0 * math.pi * n <= hi:
                    widest = max(widest, abs(x0 + (sign - math.sin(th0)) / k))
        elif seg.kind == "transition":
            widest = max(widest, 0.5 * (abs(x0) + abs(x1) + seg.length))
    return widest
