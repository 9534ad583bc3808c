"""An /plan answer among obstacles checked by independent geometry (shapely), and random worlds.

:func:`check_clearance` re-integrates the answer's segments on fine grids
(:func:`reference.reintegrate.path_points`: the documented laws, no code of core's) and bounds the
distance of the continuous path to the obstacles and the keep-in boundary from below by its chords
(shapely's exact segment distances, minus K d^2 / 8 for a chord of length d on curvature at most K,
minus the integration's error): it must reach the clearance asked for, the certified
``checks.min_clearance`` must be at least that clearance and at most the least distance of the
path's points, no point may lie inside an obstacle or outside ``keep_in``, and the path must reach
its goal and via points (:func:`reference.reintegrate.check_answer`).

:func:`random_world_case` draws the seeded random requests that
tests/service/test_independent_checks.py and ``make verify`` check with it: 2 to 13 boxes,
convex and star-shaped polygons in [-30, 30]^2 m, a keep-in square for two in five, a clearance
of 0 to 2 m, start and goal (and a via point for one in five) at least the clearance and 0.2 m
from every obstacle, k_max 0.5 to 2 1/m with a rate bound or none.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry import Polygon, box, mapping, shape

from .reintegrate import check_answer, path_points

__all__ = ["random_world_case", "check_clearance", "INTEGRATION_RTOL", "RESOLUTION"]

#: The re-integration's own error, relative to the path length (far above it in practice).
INTEGRATION_RTOL = 1e-7
#: m: a lower bound this much below the clearance counts as a path too near (the check's resolution:
#: a path exactly at the clearance has a lower bound just below it).
RESOLUTION = 1e-6


def _polygon(rng: np.random.Generator) -> Polygon:
    cx, cy = rng.uniform(-25.0, 25.0, 2)
    r = rng.uniform(0.8, 5.0)
    kind = int(rng.integers(3))
    if kind == 0:
        w, h = rng.uniform(0.5, 2.0 * r, 2)
        return box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    m = int(rng.integers(5, 12))
    angle = np.sort(rng.uniform(0.0, 2.0 * math.pi, m))
    radius = r * (rng.uniform(0.3, 1.0, m) if kind == 2 else np.ones(m))
    p = Polygon(np.stack([cx + radius * np.cos(angle), cy + radius * np.sin(angle)], 1))
    return p if p.is_valid else p.convex_hull


def random_world_case(rng: np.random.Generator) -> dict | None:
    """A seeded random /plan request among obstacles (see the module docstring), or None when no
    free start and goal were drawn."""
    polygons = [_polygon(rng) for _ in range(int(rng.integers(2, 14)))]
    union = shapely.union_all(polygons)
    clearance = float(rng.choice([0.0, 0.1, 0.5, 1.0, 2.0]))
    keep = box(-32.0, -32.0, 32.0, 32.0) if rng.random() < 0.4 else None

    def free(p) -> bool:
        point = shapely.Point(*p)
        d = union.distance(point)
        if keep is not None:
            d = min(d, keep.exterior.distance(point))
        return d > clearance + 0.2

    for _ in range(100):
        s, g = rng.uniform(-28.0, 28.0, 2), rng.uniform(-28.0, 28.0, 2)
        if free(s) and free(g):
            break
    else:
        return None
    k = float(rng.choice([0.5, 1.0, 2.0]))
    limits: dict = {"max_curvature": k}
    rate = rng.choice([None, 0.3, 1.0, 3.0])
    if rate is not None:
        limits["max_curvature_rate"] = float(rate)
    body = {
        "start": {"x": float(s[0]), "y": float(s[1]), "heading": float(rng.uniform(-math.pi, math.pi))},
        "goal": {"x": float(g[0]), "y": float(g[1]), "heading": float(rng.uniform(-math.pi, math.pi))},
        "limits": limits,
        "obstacles": [_json(mapping(p)) for p in polygons],
        "clearance": clearance,
        "sampling": {"count": 2},
    }
    if keep is not None:
        body["keep_in"] = _json(mapping(keep))
    if rng.random() < 0.2:
        for _ in range(50):
            w = rng.uniform(-28.0, 28.0, 2)
            if free(w):
                body["waypoints"] = [{"x": float(w[0]), "y": float(w[1])}]
                break
    return body


def _json(geometry: dict) -> dict:
    """A GeoJSON mapping with lists (shapely's has tuples)."""
    return {"type": geometry["type"], "coordinates": np.asarray(geometry["coordinates"]).tolist()}


def check_clearance(body: dict, answer: dict) -> list[str]:
    """What is wrong with ``answer`` (a /plan answer of ``body`` among obstacles), by independent
    geometry: an empty list when the whole path keeps the clearance and its certificate is sound."""
    out = check_answer(body, answer)
    polygons = [shape(o) for o in body.get("obstacles") or []]
    keep = shape(body["keep_in"]) if body.get("keep_in") else None
    clearance = float(body.get("clearance", 0.0))
    st = body["start"]
    x, y, k = path_points((st["x"], st["y"], st["heading"]), answer["segments"])
    union = shapely.union_all(polygons)
    if shapely.contains_xy(union, x, y).any():
        out.append("a point of the path lies inside an obstacle")
    if keep is not None and not shapely.contains_xy(keep, x, y).all():
        out.append("a point of the path lies outside keep_in")
    tree = shapely.STRtree(polygons + ([keep.exterior] if keep is not None else []))
    idx, d = tree.query_nearest(shapely.points(x, y), return_distance=True, all_matches=False)
    dist = np.full(x.size, np.inf)
    dist[idx[0]] = d
    upper = float(dist.min())
    # the chords near the least point distance; an arc of curvature at most K bulges d^2 K / 8 off
    # its chord of length d (K the larger |k| at the chord's ends: k is monotone between them)
    d_chord = np.hypot(np.diff(x), np.diff(y))
    near = np.flatnonzero(np.minimum(dist[:-1], dist[1:]) <= upper + d_chord.max())
    chords = shapely.linestrings(
        np.stack([np.stack([x[near], y[near]], 1), np.stack([x[near + 1], y[near + 1]], 1)], 1)
    )
    _, dc = tree.query_nearest(chords, return_distance=True, all_matches=False)
    bulge = np.maximum(np.abs(k[near]), np.abs(k[near + 1])) * d_chord[near] ** 2 / 8.0
    lower = float((dc - bulge).min()) - INTEGRATION_RTOL * max(1.0, answer["length"])
    certified = answer["checks"]["min_clearance"]
    if lower < clearance - RESOLUTION:
        out.append(f"the path comes {lower:.9g} m from the obstacles, nearer than the clearance {clearance}")
    if certified is None or certified < clearance:
        out.append(f"checks.min_clearance {certified} is below the clearance {clearance}")
    elif certified > upper + 1e-9:
        out.append(f"checks.min_clearance {certified} exceeds a point of the path's distance {upper}")
    return out
