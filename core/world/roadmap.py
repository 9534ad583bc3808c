"""Grown obstacles and shortest polylines through the free space around them.

The free space of a point that keeps ``inflation`` metres from the forbidden set is the keep-in
polygon shrunk by it (or a frame around the world) minus the obstacles grown by it (shapely
buffers).  :class:`Roadmap` holds it and two graphs of it, both solved by scipy's csgraph:

* the planner's graph (:meth:`Roadmap.polyline`): the Delaunay triangulation of the free
  space's boundary vertices (its rings cut into pieces of at most ``DENSIFY`` of its scale, so
  that the triangulation follows the boundary) and the query points, keeping the edges that lie
  in the free space (shapely ``covers``, one vectorised call).  Its edges are short, so the
  check is cheap; Dijkstra's path on it zig-zags a little, and is then pulled taut (every vertex
  that can be skipped along a free segment is skipped);
* the visibility graph (:meth:`Roadmap.visibility_path`), for the geometric lower bound of a
  path's length: the reflex vertices of the free space (where shortest paths turn) and the
  query points, every pair tangent at both ends; its edges are checked lazily (Dijkstra, check
  the edges of the path found, drop the blocked ones, again) -- exact, and slower.

With ``join="round"`` the grown polygons are inscribed in the true buffers (their vertices on
the circles), so the visibility path is a lower bound of the shortest path of a point keeping
the clearance.  The planner grows with ``join="mitre"``: one vertex per convex corner (at the
corner pushed out along its bisector), which keeps the via points of a route few.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import Delaunay, QhullError

from .polygons import World

__all__ = ["Roadmap", "MITRE_LIMIT", "ROUND_SEGMENTS", "DENSIFY", "EDGE_RTOL", "FRAME_PAD", "PULL_WINDOW"]

#: Mitre joins longer than this many inflations are bevelled (sharp spikes).
MITRE_LIMIT = 2.0
#: Segments per quarter circle of round joins (the lower bound's buffers).
ROUND_SEGMENTS = 2
#: Boundary pieces of the planner's graph are at most this share of the world's size.
DENSIFY = 0.02
#: Tolerance of the free-space tests, relative to max(1 m, the world's scale): a segment may
#: touch the free space's boundary.
EDGE_RTOL = 1e-9
#: Vertices ahead that pulling a polyline taut tries to reach from each vertex.
PULL_WINDOW = 48
#: Without keep-in, the free space is a frame this far (m, at least) around the world and the points.
FRAME_PAD = 1.0


def _rings(geom):
    """The rings of a (multi)polygon, oriented with the polygon on their left."""
    out = []
    for poly in shapely.get_parts(geom):
        poly = (
            shapely.orient_polygons(poly)
            if hasattr(shapely, "orient_polygons")
            else shapely.geometry.polygon.orient(poly, 1.0)
        )
        out.append(np.asarray(poly.exterior.coords)[:-1])
        out += [np.asarray(r.coords)[:-1] for r in poly.interiors]
    return out


class Roadmap:
    """The free space of a point keeping ``inflation`` (m) from ``world``'s forbidden set.

    Parameters
    ----------
    world : World
        Obstacles and keep-in polygon.
    inflation : float
        Distance (m) the free space keeps from them.
    points : array (n, 2)
        Points (m) the free space must have room around when there is no keep-in polygon
        (the frame encloses them, the world, and ``pad`` more).
    pad : float
        Margin (m) of that frame.
    join : "mitre" or "round"
        Corners of the grown polygons (module docstring).
    """

    def __init__(
        self,
        world: World,
        inflation: float,
        points: npt.ArrayLike | None = None,
        pad: float = FRAME_PAD,
        join: str = "mitre",
    ) -> None:
        self.world = world
        self.inflation = float(inflation)
        opts = (
            {"join_style": "mitre", "mitre_limit": MITRE_LIMIT}
            if join == "mitre"
            else {"join_style": "round", "quad_segs": ROUND_SEGMENTS}
        )
        pts = np.zeros((0, 2)) if points is None else np.asarray(points, dtype=float).reshape(-1, 2)
        if world.keep_in is not None:
            room = shapely.buffer(world.keep_in, -self.inflation, **opts) if self.inflation > 0 else world.keep_in
        else:
            boxes = [world.bounds] if world.bounds is not None else []
            if pts.size:
                boxes.append((pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max()))
            b = np.array(boxes)
            x0, y0, x1, y1 = b[:, 0].min(), b[:, 1].min(), b[:, 2].max(), b[:, 3].max()
            p = max(pad, self.inflation) + self.inflation
            room = shapely.box(x0 - p, y0 - p, x1 + p, y1 + p)
        obstacles = [g for g in world.obstacles]
        if obstacles:
            grown = (
                shapely.buffer(np.array(obstacles, dtype=object), self.inflation, **opts)
                if self.inflation > 0
                else np.array(obstacles, dtype=object)
            )
            self.grown = shapely.union_all(grown)
            free = shapely.difference(room, self.grown)
        else:
            self.grown = shapely.Polygon()
            free = room
        x0, y0, x1, y1 = free.bounds if not free.is_empty else (0.0, 0.0, 1.0, 1.0)
        self.size = max(x1 - x0, y1 - y0, 1e-9)
        self.eps = EDGE_RTOL * max(1.0, world.scale, float(np.max(np.abs(pts))) if pts.size else 0.0)
        self._set_free(free)

    def carve(self, points: npt.ArrayLike, world: World, clearance: float) -> None:
        """Add to the free space, around each point (n, 2) not in it, the disc of the points that
        keep ``clearance`` (m) by the triangle inequality (radius: its distance to the forbidden
        set less the clearance): a start or goal nearer an obstacle than the inflation still has
        room to leave."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        out = ~self.contains(pts)
        if not out.any():
            return
        d, _ = world.point_distances(pts[out, 0], pts[out, 1])
        rad = np.minimum(d - clearance, 1e300)
        discs = shapely.buffer(shapely.points(pts[out]), np.maximum(rad, 0.0), quad_segs=8)
        free = shapely.union_all(np.concatenate([[self.free], discs]))
        self._set_free(free)

    def _set_free(self, free: shapely.Geometry) -> None:
        self.free = free
        self._test = shapely.buffer(free, self.eps, join_style="mitre", mitre_limit=10.0) if not free.is_empty else free
        shapely.prepare(self._test)
        self._graph = None

    # -- tests --------------------------------------------------------------------------
    def contains(self, xy: npt.ArrayLike) -> np.ndarray:
        """Whether each point (n, 2) is in the free space (its boundary included)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return shapely.intersects_xy(self._test, xy[:, 0], xy[:, 1])

    def free_segments(self, a: npt.ArrayLike, b: npt.ArrayLike) -> np.ndarray:
        """Whether each segment a[i]-b[i] ((n, 2) arrays) lies in the free space."""
        a = np.asarray(a, dtype=float).reshape(-1, 2)
        b = np.asarray(b, dtype=float).reshape(-1, 2)
        if a.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        return shapely.covers(self._test, lines)

    # -- the planner's graph --------------------------------------------------------------
    def _boundary(self):
        """The free space's rings cut into pieces: (vertices (n, 2), ring segments (m, 2) as
        indices into them)."""
        if self._graph is None:
            rings = [] if self.free.is_empty else _rings(shapely.segmentize(self.free, DENSIFY * self.size))
            verts, segs, off = [], [], 0
            for r in rings:
                k = np.arange(r.shape[0])
                verts.append(r)
                segs.append(np.stack([off + k, off + np.roll(k, -1)], axis=1))
                off += r.shape[0]
            self._graph = (
                np.concatenate(verts) if verts else np.zeros((0, 2)),
                np.concatenate(segs) if segs else np.zeros((0, 2), dtype=np.int64),
            )
        return self._graph

    def _edges(self, nodes: np.ndarray, boundary: np.ndarray) -> np.ndarray:
        """The free edges of the Delaunay triangulation of ``nodes`` ((k, 2) index pairs).

        Edges of a triangulation never cross, so a triangulation edge that is not a boundary
        piece can leave the free space only across a boundary piece the triangulation lacks:
        the others are free exactly when their midpoint is; those that cross a missing piece
        are tested whole (shapely)."""
        n = nodes.shape[0]
        if n < 3:
            return np.array([[0, 1]]) if n == 2 else np.zeros((0, 2), dtype=np.int64)
        try:
            s = Delaunay(nodes).simplices
            edges = np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [2, 0]]])
        except QhullError:  # all points on a line: consecutive ones along it
            order = np.lexsort((nodes[:, 1], nodes[:, 0]))
            edges = np.stack([order[:-1], order[1:]], axis=1)
        edges = np.sort(edges, axis=1).astype(np.int64)
        key = np.unique(edges[:, 0] * n + edges[:, 1])
        bnd = np.sort(boundary, axis=1).astype(np.int64)
        bkey = np.unique(bnd[:, 0] * n + bnd[:, 1])
        on = np.isin(key, bkey)
        missing = bkey[~np.isin(bkey, key)]
        rest = key[~on]
        e = np.stack([rest // n, rest % n], axis=1)
        ok = self.contains(0.5 * (nodes[e[:, 0]] + nodes[e[:, 1]]))
        if missing.size and ok.any():
            m = np.stack([missing // n, missing % n], axis=1)
            hit = _crossing_any(nodes[e[ok, 0]], nodes[e[ok, 1]], nodes[m[:, 0]], nodes[m[:, 1]])
            if hit.any():
                idx = np.flatnonzero(ok)[hit]
                ok[idx] = self.free_segments(nodes[e[idx, 0]], nodes[e[idx, 1]])
        keep = np.concatenate([key[on], rest[ok]])
        return np.stack([keep // n, keep % n], axis=1)

    def polyline(self, points: npt.ArrayLike) -> list[np.ndarray] | None:
        """The shortest path through ``points`` ((n, 2), in order) on the planner's graph, pulled
        taut: a list of (m, 2) arrays, one per leg (its first and last rows the leg's points);
        None when a point is outside the free space or two points are not connected."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if not self.contains(pts).all():
            return None
        verts, segs = self._boundary()
        nodes, inverse = np.unique(np.concatenate([pts, verts]), axis=0, return_inverse=True)
        inverse = inverse.ravel()
        q = inverse[: pts.shape[0]]
        n = nodes.shape[0]
        edges = self._edges(nodes, inverse[pts.shape[0] :][segs] if segs.size else segs)
        w = np.hypot(*(nodes[edges[:, 0]] - nodes[edges[:, 1]]).T)
        graph = coo_matrix((np.maximum(w, 1e-300), (edges[:, 0], edges[:, 1])), shape=(n, n)).tocsr()
        legs = []
        for a, b in zip(q[:-1], q[1:]):
            if a == b or self.free_segments(nodes[a][None], nodes[b][None])[0]:
                legs.append(np.array([nodes[a], nodes[b]]))
                continue
            dist, pred = dijkstra(graph, directed=False, indices=int(a), return_predecessors=True)
            if not math.isfinite(dist[b]):
                return None
            chain = [int(b)]
            while chain[-1] != a:
                chain.append(int(pred[chain[-1]]))
            legs.append(self.pull_taut(nodes[chain[::-1]]))
        return legs

    def pull_taut(self, poly: np.ndarray) -> np.ndarray:
        """The shortest polyline through a subsequence of ``poly``'s vertices whose segments are
        free, each vertex joined to the next ``PULL_WINDOW`` (all tested in one call)."""
        poly = np.asarray(poly, dtype=float)
        m = poly.shape[0]
        if m <= 2:
            return poly
        starts, ends = [], []
        for d in range(1, min(PULL_WINDOW, m - 1) + 1):
            starts.append(np.arange(m - d))
            ends.append(np.arange(d, m))
        i, j = np.concatenate(starts), np.concatenate(ends)
        ok = (j == i + 1) | self.free_segments(poly[i], poly[j])
        i, j = i[ok], j[ok]
        w = np.maximum(np.hypot(*(poly[i] - poly[j]).T), 1e-300)
        graph = coo_matrix((w, (i, j)), shape=(m, m)).tocsr()
        _, pred = dijkstra(graph, directed=True, indices=0, return_predecessors=True)
        chain = [m - 1]
        while chain[-1] != 0:
            chain.append(int(pred[chain[-1]]))
        return poly[chain[::-1]]

    # -- the visibility graph (lower bounds) -----------------------------------------------
    def reflex_vertices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The free space's vertices where it is not convex (interior angle > pi): positions and
        their previous and next vertices along the ring."""
        if self.free.is_empty:
            z = np.zeros((0, 2))
            return z, z, z
        P, A, B = [], [], []
        for ring in _rings(self.free):
            prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
            e1, e2 = ring - prev, nxt - ring
            cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            m = cross < 0.0  # a right turn with the free space on the left
            P.append(ring[m])
            A.append(prev[m])
            B.append(nxt[m])
        return np.concatenate(P), np.concatenate(A), np.concatenate(B)

    def visibility_path(
        self, a: Sequence[float], b: Sequence[float], max_rounds: int = 100000
    ) -> tuple[float, np.ndarray] | None:
        """(length m, (m, 2) polyline) of the shortest path from ``a`` to ``b`` in the free space
        (the visibility graph of its reflex vertices, checked lazily); None when not connected.

        The planner's graph gives a path of length U first: a vertex v of the shortest path has
        |a - v| + |v - b| <= U, and an edge (u, v) of it |a - u| + |u - v| + |v - b| <= U, so
        only those are in the graph (the same shortest path, from far fewer edges)."""
        ends = np.array([a, b], dtype=float)
        if not self.contains(ends).all():
            return None
        if self.free_segments(ends[:1], ends[1:])[0]:
            return float(np.hypot(*(ends[1] - ends[0]))), ends
        legs = self.polyline(ends)
        if legs is None:
            return None
        U = float(np.hypot(*np.diff(legs[0], axis=0).T).sum()) * (1.0 + 1e-9) + self.eps
        V, prev, nxt = self.reflex_vertices()
        da, db = np.hypot(*(V - ends[0]).T), np.hypot(*(V - ends[1]).T)
        inside = da + db <= U
        V, prev, nxt = V[inside], prev[inside], nxt[inside]
        nodes = np.concatenate([ends, V])
        to_a = np.concatenate([[0.0, U], da[inside]])
        to_b = np.concatenate([[U, 0.0], db[inside]])
        n = nodes.shape[0]
        i, j = np.triu_indices(n, 1)
        keep = (i > 1) | (j > 1)
        i, j = i[keep], j[keep]
        w = np.hypot(*(nodes[i] - nodes[j]).T)
        keep = np.minimum(to_a[i] + to_b[j], to_a[j] + to_b[i]) + w <= U
        i, j = i[keep], j[keep]
        keep = _tangent(nodes, prev, nxt, i, j) & _tangent(nodes, prev, nxt, j, i)
        i, j = i[keep], j[keep]
        w = np.hypot(*(nodes[i] - nodes[j]).T)
        alive = np.ones(i.size, dtype=bool)
        checked = np.zeros(i.size, dtype=bool)
        index = {(int(x), int(y)): e for e, (x, y) in enumerate(zip(i.tolist(), j.tolist()))}
        for _ in range(max_rounds):
            graph = coo_matrix((w[alive], (i[alive], j[alive])), shape=(n, n)).tocsr()
            dist, pred = dijkstra(graph, directed=False, indices=0, return_predecessors=True)
            if not math.isfinite(dist[1]):
                return None
            chain = [1]
            while chain[-1] != 0:
                chain.append(int(pred[chain[-1]]))
            chain = chain[::-1]
            es = [index[(min(u, v), max(u, v))] for u, v in zip(chain[:-1], chain[1:])]
            unchecked = [e for e in es if not checked[e]]
            if not unchecked:
                return float(dist[1]), nodes[chain]
            todo = np.array(unchecked)
            ok = self.free_segments(nodes[i[todo]], nodes[j[todo]])
            checked[todo] = True
            alive[todo[~ok]] = False
        return None


def _tangent(nodes: np.ndarray, prev: np.ndarray, nxt: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Whether the line from node i to node j is tangent to the free space's boundary at i
    (both neighbours of i on one side of it, or on it); the two query points (0, 1) always are."""
    out = np.ones(i.size, dtype=bool)
    m = i > 1
    k = i[m] - 2
    d = nodes[j[m]] - nodes[i[m]]
    ca = d[:, 0] * (prev[k, 1] - nodes[i[m], 1]) - d[:, 1] * (prev[k, 0] - nodes[i[m], 0])
    cb = d[:, 0] * (nxt[k, 1] - nodes[i[m], 1]) - d[:, 1] * (nxt[k, 0] - nodes[i[m], 0])
    out[m] = ca * cb >= 0.0
    return out


def _crossing_any(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray, chunk: int = 1 << 20) -> np.ndarray:
    """Whether each segment a0[i]-a1[i] properly crosses any segment b0[j]-b1[j] (strictly:
    each pair's ends strictly on opposite sides of the other's line)."""
    out = np.zeros(a0.shape[0], dtype=bool)
    step = max(1, chunk // max(1, b0.shape[0]))
    for s in range(0, a0.shape[0], step):
        p, r = a0[s : s + step, None, :], (a1 - a0)[s : s + step, None, :]
        q, t = b0[None, :, :], (b1 - b0)[None, :, :]

        def side(o, d, x):
            return d[..., 0] * (x[..., 1] - o[..., 1]) - d[..., 1] * (x[..., 0] - o[..., 0])

        s1, s2 = side(p, r, q), side(p, r, q + t)
        s3, s4 = side(q, t, p), side(q, t, p + r)
        out[s : s + step] = ((s1 * s2 < 0) & (s3 * s4 < 0)).any(axis=1)
    return out
