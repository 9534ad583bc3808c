"""Seeded worlds with obstacles for the benchmark (bench/run.py) and the tests.

Every scenario is a dict with ``family``, ``start`` and ``goal`` (x m, y m, heading rad),
``obstacles`` (GeoJSON Polygon coordinates: a list of rings, each a closed list of [x, y]),
``keep_in`` (one such polygon, or None), ``clearance`` (m) and ``limits`` (max_curvature 1/m,
max_curvature_rate 1/m^2): the turning radius is 1 m, and every size below is in turning radii.

Families (``FAMILIES``):

* ``wall_gap``: a wall across the way with one gap (2.5 to 5 radii wide) somewhere along it;
* ``slalom``: three to five gates, alternately open at the top and the bottom, inside a keep-in box;
* ``u_trap``: the start inside a U whose bottom faces the goal (the path must leave the U first);
* ``corridor``: a keep-in corridor 4 to 6 radii wide with two or three bends, no obstacle;
* ``boxes20``: 20 random boxes in a 40 x 40 field, start and goal with 3 radii of free space around;
* ``boxes200``: 200 random boxes in a 100 x 100 field, the same rule.

Nothing here imports the project: the scenarios are plain data.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["FAMILIES", "scenario", "scenarios", "box", "rect"]

FAMILIES = ("wall_gap", "slalom", "u_trap", "corridor", "boxes20", "boxes200")
LIMITS = {"max_curvature": 1.0, "max_curvature_rate": 1.0}


def rect(x0: float, y0: float, x1: float, y1: float) -> list:
    """A rectangle's polygon coordinates (one closed ring, counter-clockwise)."""
    return [[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]]


def box(cx: float, cy: float, w: float, h: float, angle: float = 0.0) -> list:
    """A w x h box centred at (cx, cy), turned by ``angle`` (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    pts = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)]
    ring = [[cx + c * x - s * y, cy + s * x + c * y] for x, y in pts]
    return [ring + [ring[0]]]


def _clearance(rng) -> float:
    return float(rng.choice([0.0, 0.25, 0.5, 1.0]))


def _wall_gap(rng):
    gap = rng.uniform(2.5, 5.0)
    y = rng.uniform(-8.0, 8.0)
    x = rng.uniform(-2.0, 2.0)
    t = rng.uniform(0.5, 1.5)
    obstacles = [rect(x - t / 2, -30.0, x + t / 2, y - gap / 2), rect(x - t / 2, y + gap / 2, x + t / 2, 30.0)]
    start = (-15.0, rng.uniform(-10, 10), rng.uniform(-0.8, 0.8))
    goal = (15.0, rng.uniform(-10, 10), rng.uniform(-0.8, 0.8))
    return start, goal, obstacles, None


def _slalom(rng):
    gates = int(rng.integers(3, 6))
    spacing = rng.uniform(7.0, 10.0)
    height = rng.uniform(12.0, 16.0)
    opening = rng.uniform(4.0, 6.0)
    obstacles = []
    for i in range(gates):
        x = (i + 1) * spacing
        if i % 2 == 0:
            obstacles.append(rect(x - 0.5, 0.0, x + 0.5, height - opening))
        else:
            obstacles.append(rect(x - 0.5, opening, x + 0.5, height))
    length = (gates + 1) * spacing
    keep_in = rect(-4.0, 0.0, length + 4.0, height)
    start = (0.0, height / 2, rng.uniform(-0.3, 0.3))
    goal = (length, height / 2, rng.uniform(-0.3, 0.3))
    return start, goal, obstacles, keep_in


def _u_trap(rng):
    inner = rng.uniform(5.0, 7.0)  # inner width (the start turns around inside)
    depth = rng.uniform(7.0, 10.0)
    t = 1.0
    # the U's bottom at x = depth, its arms along y = +-inner/2, open towards -x
    bottom = rect(depth, -inner / 2 - t, depth + t, inner / 2 + t)
    top = rect(0.0, inner / 2, depth, inner / 2 + t)
    low = rect(0.0, -inner / 2 - t, depth, -inner / 2)
    start = (rng.uniform(2.5, depth - 3.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.4, 0.4))
    goal = (depth + rng.uniform(8.0, 14.0), rng.uniform(-6.0, 6.0), rng.uniform(-1.0, 1.0))
    return start, goal, [bottom, top, low], None


def _corridor(rng):
    width = rng.uniform(4.0, 6.0)
    bends = int(rng.integers(2, 4))
    # a centre line of axis-parallel legs, alternating x and y
    pts = [(0.0, 0.0)]
    horizontal = True
    for _ in range(bends + 1):
        L = rng.uniform(12.0, 20.0)
        x, y = pts[-1]
        if horizontal:
            pts.append((x + L, y))
        else:
            pts.append((x, y + L * (1.0 if rng.random() < 0.5 else -1.0)))
        horizontal = not horizontal
    from shapely.geometry import LineString  # only to draw the corridor's outline

    outline = LineString(pts).buffer(width / 2, cap_style="flat", join_style="mitre")
    keep_in = [[list(map(float, c)) for c in outline.exterior.coords]]
    x0, y0 = pts[0]
    (xa, ya), (xb, yb) = pts[-2], pts[-1]
    start = (x0 + 2.0, y0, 0.0)
    ang = math.atan2(yb - ya, xb - xa)
    goal = (xb - 2.0 * math.cos(ang), yb - 2.0 * math.sin(ang), ang)
    return start, goal, [], keep_in


def _boxes(rng, n: int, size: float):
    for _ in range(1000):
        start = (rng.uniform(2.0, 8.0), rng.uniform(2.0, size - 2.0), rng.uniform(-1.0, 1.0))
        goal = (size - rng.uniform(2.0, 8.0), rng.uniform(2.0, size - 2.0), rng.uniform(-1.0, 1.0))
        obstacles = []
        tries = 0
        while len(obstacles) < n and tries < 50 * n:
            tries += 1
            w, h = rng.uniform(1.0, 4.0, 2)
            cx, cy = rng.uniform(0.0, size, 2)
            r = 0.5 * math.hypot(w, h)
            # free space of 3 radii around the start and the goal
            if min(math.hypot(cx - start[0], cy - start[1]), math.hypot(cx - goal[0], cy - goal[1])) < 3.0 + r:
                continue
            obstacles.append(box(cx, cy, w, h, rng.uniform(0, math.pi)))
        if len(obstacles) == n:
            return start, goal, obstacles, None
    raise RuntimeError("no room for the boxes")


def scenario(family: str, seed: int) -> dict:
    """One seeded scenario of ``family``."""
    rng = np.random.default_rng([seed, FAMILIES.index(family)])
    if family == "wall_gap":
        s, g, obs, keep = _wall_gap(rng)
    elif family == "slalom":
        s, g, obs, keep = _slalom(rng)
    elif family == "u_trap":
        s, g, obs, keep = _u_trap(rng)
    elif family == "corridor":
        s, g, obs, keep = _corridor(rng)
    elif family == "boxes20":
        s, g, obs, keep = _boxes(rng, 20, 40.0)
    elif family == "boxes200":
        s, g, obs, keep = _boxes(rng, 200, 100.0)
    else:
        raise ValueError(f"family: one of {FAMILIES}, got {family!r}")
    clearance = 0.0 if family == "corridor" and rng.random() < 0.25 else _clearance(rng)
    if family in ("corridor", "slalom"):
        clearance = min(clearance, 0.5)
    return {
        "family": family,
        "seed": seed,
        "start": tuple(map(float, s)),
        "goal": tuple(map(float, g)),
        "obstacles": obs,
        "keep_in": keep,
        "clearance": clearance,
        "limits": dict(LIMITS),
    }


def scenarios(family: str, count: int, seed: int = 0) -> list:
    """``count`` scenarios of ``family`` (seeds seed, seed + 1, ...)."""
    return [scenario(family, seed + i) for i in range(count)]
