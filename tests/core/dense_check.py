"""An independent clearance check of paths, for the tests of obstacles (not a test module).

The path is re-integrated densely from its segment list alone, with the documented curvature
law (k0 + (k1 - k0) h(u/L), h(v) = (tanh(c tan(pi v - pi/2)) + 1)/2: tests/reference/reintegrate.py's
unit_bump) and a
composite Simpson rule on a fine grid (scipy's cumulative_simpson) -- not the planner's samples, tables or quadrature.
Its distance to the forbidden set is then bounded from below by the dense chords (shapely's
exact segment distances, minus K d^2/8 for chords of arc length d on curvature at most K):
an independent lower bound of the true clearance, within the integration error.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from reference.reintegrate import unit_bump as _h
from scipy.integrate import cumulative_simpson

#: Arc length (m) between the dense points of the check, and sub-steps of the integration.
STEP = 0.005
SUBSTEPS = 8
#: The re-integration's own error (m, per metre of path) is far below this.
INTEGRATION_TOL = 1e-7


def dense_points(path) -> tuple[np.ndarray, np.ndarray, float]:
    """(x, y) of points STEP apart (m) along ``path`` and the largest |curvature| (1/m)."""
    x0, y0, th = path.start
    xs, ys = [np.array([x0])], [np.array([y0])]
    kmax = 0.0
    for g in path.segments:
        L, k0, k1 = g.length, g.curvature_start, g.curvature_end
        kmax = max(kmax, abs(k0), abs(k1))
        n = max(1, int(math.ceil(L / STEP)))
        u = np.linspace(0.0, L, n * SUBSTEPS + 1)
        if g.kind == "transition":
            k = k0 + (k1 - k0) * _h(u / L, g.c)
        else:
            k = np.full(u.size, k0)
        heading = th + cumulative_simpson(k, x=u, initial=0.0)
        px = x0 + cumulative_simpson(np.cos(heading), x=u, initial=0.0)
        py = y0 + cumulative_simpson(np.sin(heading), x=u, initial=0.0)
        xs.append(px[SUBSTEPS::SUBSTEPS])
        ys.append(py[SUBSTEPS::SUBSTEPS])
        x0, y0, th = px[-1], py[-1], heading[-1]
    return np.concatenate(xs), np.concatenate(ys), kmax


def forbidden(world):
    """The forbidden set of a core World as one shapely geometry, and an STRtree of its pieces."""
    return shapely.STRtree(list(world.parts))


def independent_clearance(path, tree) -> tuple[float, float]:
    """(lower, upper) bounds (m) of the distance of ``path`` to the geometries of ``tree``: the
    least distance of the dense points (an upper bound of the true minimum), and the dense chords'
    lower bound near it (an independent lower bound of the true minimum)."""
    x, y, kmax = dense_points(path)
    pts = shapely.points(x, y)
    idx, d = tree.query_nearest(pts, return_distance=True, all_matches=False)
    dist = np.full(x.size, np.inf)
    dist[idx[0]] = d
    upper = float(dist.min())
    if x.size < 2:
        return upper, upper
    # the chords whose ends are within one step of the least point distance
    near = np.flatnonzero(np.minimum(dist[:-1], dist[1:]) <= upper + STEP)
    lines = shapely.linestrings(np.stack([np.stack([x[near], y[near]], 1), np.stack([x[near + 1], y[near + 1]], 1)], 1))
    _, dc = tree.query_nearest(lines, return_distance=True, all_matches=False)
    lower = float(dc.min()) - kmax * STEP**2 / 8.0 - INTEGRATION_TOL * max(1.0, path.length)
    return lower, upper
