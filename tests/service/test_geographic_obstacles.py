"""Obstacles and keep_in in the wgs84 frame: the clearance checked on the ellipsoid, independently.

The independent check takes the answer's segment list alone (re-integrated densely by
tests/core/dense_check.py's own curvature law, from the plane pose the answer states), maps the
dense points to [lon, lat] with pyproj driven by the PROJ string the answer states (not the
service's frame code), and measures on the ellipsoid: every point and the polygons' boundaries
(their edges straight in [lon, lat], RFC 7946, densified to 5 cm) are placed in Earth-centred
Cartesian coordinates (EPSG:4978), and the distances are straight 3D chords, which are never
longer than the geodesic ones (and shorter by d^3 / (24 R^2), 1e-11 m at 50 m).  Containment is
checked in [lon, lat] with shapely.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pyproj
import pytest
import shapely
from scipy.spatial import cKDTree

from smoothpath.service import geoframe as gf


def _dense_check():
    """tests/core/dense_check.py (the obstacles' independent re-integration), by its path."""
    if "dense_check" not in sys.modules:
        where = Path(__file__).parents[1] / "core" / "dense_check.py"
        spec = importlib.util.spec_from_file_location("dense_check", where)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules["dense_check"] = module
    return sys.modules["dense_check"]


dense_check = _dense_check()

#: Spacing (m) of the independent check's points along the path and along the polygons' edges.
PATH_STEP = 0.02
EDGE_STEP = 0.05
TO_ECEF = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:4978", always_xy=True)

LIMITS = {"max_curvature": 0.01, "max_curvature_rate": 0.0005}
# 4.5 km east along 47.3 N near Zurich, a no-go zone of 750 m x 670 m across the straight line
ZONE = {
    "type": "Polygon",
    "coordinates": [[[8.525, 47.297], [8.535, 47.297], [8.535, 47.303], [8.525, 47.303], [8.525, 47.297]]],
}
FENCE = {
    "type": "Polygon",
    "coordinates": [[[8.49, 47.285], [8.57, 47.285], [8.57, 47.315], [8.49, 47.315], [8.49, 47.285]]],
}
MISSION = {
    "frame": "wgs84",
    "start": {"lat": 47.30, "lon": 8.50, "course": 90.0},
    "goal": {"lat": 47.30, "lon": 8.56, "course": 90.0},
    "limits": LIMITS,
}


def _plan(client, body, status=200):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        r = client.post("/plan", json=body)
    assert r.status_code == status, r.text[:800]
    return r.json()


def _dense_lonlat(answer, monkeypatch) -> tuple[np.ndarray, np.ndarray]:
    """The path re-integrated from its segments every PATH_STEP m, as [lon, lat] through the stated PROJ string."""
    monkeypatch.setattr(dense_check, "STEP", PATH_STEP)
    fs = answer["frame"]["start"]
    path = SimpleNamespace(
        start=(fs["x"], fs["y"], fs["heading"]), segments=[SimpleNamespace(**g) for g in answer["segments"]]
    )
    x, y, _ = dense_check.dense_points(path)
    # the re-integration ends at the goal the frame states (it is independent of the solver's tables)
    goal = answer["frame"]["goal"]
    assert math.hypot(x[-1] - goal["x"], y[-1] - goal["y"]) < 1e-6
    inverse = pyproj.Transformer.from_crs(
        pyproj.CRS.from_proj4(answer["frame"]["projection"]), "EPSG:4326", always_xy=True
    )
    return inverse.transform(x, y)


def _boundary_ecef(polygons) -> np.ndarray:
    """Every ring of ``polygons`` (lists of rings of [lon, lat]) densified to EDGE_STEP m in [lon, lat], in ECEF."""
    pts = []
    for poly in polygons:
        for ring in poly:
            ring = np.asarray(ring, dtype=float)
            for a, b in zip(ring[:-1], ring[1:]):
                x0, y0, _ = TO_ECEF.transform(a[0], a[1], 0.0)
                x1, y1, _ = TO_ECEF.transform(b[0], b[1], 0.0)
                n = max(1, math.ceil(math.dist((x0, y0), (x1, y1)) * 1.01 / EDGE_STEP) + 1)
                t = np.linspace(0.0, 1.0, n + 1)
                pts.append(
                    np.column_stack(
                        TO_ECEF.transform(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, np.zeros_like(t))
                    )
                )
    return np.concatenate(pts)


def _ground_clearance(lon, lat, obstacles, keep_in=None) -> tuple[float, float]:
    """(upper, lower): the least 3D distance (m) of the dense path points to the boundaries (an
    upper bound of the true least distance on the ground), and a lower bound of the true least
    distance (minus half the path step, and the edge points' spacing). No point inside an obstacle
    or outside keep_in."""
    polys = [ob["coordinates"] for ob in obstacles] + ([keep_in["coordinates"]] if keep_in else [])
    pts = shapely.points(lon, lat)
    for ob in obstacles:
        assert not shapely.intersects(shapely.Polygon(ob["coordinates"][0], ob["coordinates"][1:]), pts).any()
    if keep_in is not None:
        assert shapely.contains(shapely.Polygon(keep_in["coordinates"][0]), pts).all()
    boundary = _boundary_ecef(polys)
    ecef = np.column_stack(TO_ECEF.transform(lon, lat, np.zeros_like(lon)))
    # A nearest-point search from a line of points to another, far away, visits many cells of
    # near-equal distance: bound it by the least distance between every 50th point of each (at
    # least the least one of all), so that only the points within it are searched in full.
    bound, _ = cKDTree(boundary[::50]).query(ecef[::50])
    d, _ = cKDTree(boundary).query(ecef, distance_upper_bound=float(bound.min()) * (1 + 1e-9) + 1e-6)
    upper = float(d.min())
    assert math.isfinite(upper)
    # a point of an edge is within EDGE_STEP / 2 of a dense edge point; a point of the path within
    # PATH_STEP / 2 of a dense path point
    return upper, upper - 0.5 * (PATH_STEP + EDGE_STEP)


def test_a_mission_around_a_no_go_zone_keeps_its_clearance_on_the_ellipsoid(client, monkeypatch):
    body = {**MISSION, "obstacles": [ZONE], "keep_in": FENCE, "clearance": 30.0}
    a = _plan(client, body)
    assert a["avoidance"]["method"] == "route" and a["avoidance"]["clearance"] == 30.0
    cert = a["checks"]["min_clearance"]
    assert cert >= 30.0
    lon, lat = _dense_lonlat(a, monkeypatch)
    upper, lower = _ground_clearance(lon, lat, [ZONE], FENCE)
    # the certificate is a lower bound of the distance on the ground, and the clearance holds there
    assert cert <= upper
    assert lower >= 30.0
    # the ends: the start and goal, to 1e-9 deg
    s = a["samples"]
    assert abs(s["lat"][0] - 47.30) < 1e-9 and abs(s["lon"][-1] - 8.56) < 1e-9
    print(
        f"\nno-go zone: clearance 30 m, certified {cert:.4f} m, on the ellipsoid {upper:.4f} m "
        f"(lower bound {lower:.4f} m), scale_error_bound {a['frame']['scale_error_bound']:.2g}"
    )


def test_a_path_that_grazes_the_zone_is_certified_tightly_on_the_ground(client, monkeypatch):
    """A free path past the zone's corner, asked for a clearance 5 cm below its distance: the
    certificate, the plane's bound over the mission's scale, is at most the ground distance and
    within a few millimetres of it."""
    corner = [[8.525, 47.3003], [8.535, 47.3003], [8.535, 47.31], [8.525, 47.31], [8.525, 47.3003]]
    zone = {"type": "Polygon", "coordinates": [corner]}
    probe = _plan(client, {**MISSION, "obstacles": [zone]})
    assert probe["avoidance"]["method"] == "free"
    distance = probe["checks"]["min_clearance"]  # about 33 m: the zone's south edge
    a = _plan(client, {**MISSION, "obstacles": [zone], "clearance": distance - 0.05})
    assert a["avoidance"]["method"] == "free" and a["length"] == probe["length"]
    cert = a["checks"]["min_clearance"]
    lon, lat = _dense_lonlat(a, monkeypatch)
    upper, lower = _ground_clearance(lon, lat, [zone])
    assert lower <= cert <= upper and upper - cert < 0.005
    assert lower >= distance - 0.05
    print(f"\ngrazing: clearance {distance - 0.05:.4f} m, certified {cert:.6f} m, on the ellipsoid {upper:.6f} m")


def test_the_map_counts_in_the_centre_and_in_the_extent(client):
    # the keep-in polygon's extremes centre the mission: the middle of the fence, not of the poses
    a = _plan(client, {**MISSION, "keep_in": FENCE})
    assert a["frame"]["centre"] == {"lat": 47.3, "lon": 8.53}
    fence_x, _ = gf.GeoFrame(47.3, 8.53).to_plane(8.57, 47.285)
    assert a["frame"]["half_width"] >= abs(float(fence_x))
    # an obstacle past the extent (15 km east of a mission 4.5 km wide) is named
    far = {"type": "Polygon", "coordinates": [[[8.76, 47.30], [8.761, 47.30], [8.761, 47.301], [8.76, 47.30]]]}
    e = _plan(client, {**MISSION, "obstacles": [ZONE, far]}, status=422)
    assert e["code"] == "invalid_input" and e["field"] in ("obstacles.1", "start")
    assert "too wide east to west" in e["message"]
    # a quarter of the globe away (where the projection is singular): refused, nothing NaN on the way
    other_side = {"type": "Polygon", "coordinates": [[[98.5, 0.0], [98.6, 0.0], [98.6, 0.1], [98.5, 0.0]]]}
    e = _plan(client, {**MISSION, "obstacles": [ZONE, other_side]}, status=422)
    assert e["code"] == "invalid_input" and e["field"] in ("obstacles.1", "start")


@pytest.mark.parametrize(
    "position, field, words",
    [
        ([8.535, 95.0], "obstacles.0.coordinates.0.2", ("latitude", "89.5")),
        ([181.0, 47.3], "obstacles.0.coordinates.0.2", ("longitude", "[-180, 180]")),
    ],
)
def test_a_position_out_of_lon_lat_ranges_names_its_field(client, position, field, words):
    bad = {"type": "Polygon", "coordinates": [[list(p) for p in ZONE["coordinates"][0]]]}
    bad["coordinates"][0][2] = position
    e = _plan(client, {**MISSION, "obstacles": [bad]}, status=422)
    assert e["field"] == field and all(w in e["message"] for w in words)
    e = _plan(client, {**MISSION, "keep_in": {**bad}}, status=422)
    assert e["field"] == field.replace("obstacles.0", "keep_in")


def test_an_invalid_polygon_is_named_with_its_place_in_lon_lat(client):
    bow = {
        "type": "Polygon",
        "coordinates": [[[8.525, 47.297], [8.535, 47.303], [8.535, 47.297], [8.525, 47.303], [8.525, 47.297]]],
    }
    e = _plan(client, {**MISSION, "obstacles": [ZONE, bow]}, status=422)
    assert e["field"] == "obstacles[1]" and "Self-intersection[8.53 47.3]" in e["message"]
    assert "[lon lat]" in e["message"]


@pytest.mark.parametrize(
    "extra, field, words",
    [
        ({"start": {"lat": 47.30, "lon": 8.53, "course": 90.0}}, "start", ("inside obstacles[0]",)),
        ({"goal": {"lat": 47.30, "lon": 8.58, "course": 90.0}, "keep_in": FENCE}, "goal", ("outside keep_in",)),
        (
            {"start": {"lat": 47.30, "lon": 8.5245, "course": 90.0}, "clearance": 100.0},
            "start",
            ("from obstacles[0]", "clearance of 100 m"),
        ),
    ],
)
def test_a_start_or_goal_in_the_map_is_refused_with_its_field(client, extra, field, words):
    e = _plan(client, {**MISSION, "obstacles": [ZONE], **extra}, status=422)
    assert e["code"] == "invalid_input" and e["field"] == field and all(w in e["message"] for w in words)


def test_the_geojson_answer_draws_the_map_in_lon_lat_with_right_hand_rings(client):
    import geojson

    clockwise = {"type": "Polygon", "coordinates": [ZONE["coordinates"][0][::-1]]}
    r = client.post(
        "/plan",
        json={**MISSION, "obstacles": [clockwise], "keep_in": FENCE, "clearance": 20.0, "sampling": {"count": 100}},
        params={"format": "geojson"},
    )
    assert r.status_code == 200, r.text
    doc = geojson.loads(r.text)
    assert doc.is_valid, doc.errors()
    features = {f["id"]: f for f in doc["features"]}
    assert {"obstacle-0", "keep-in"} <= set(features)
    ring = np.asarray(features["obstacle-0"]["geometry"]["coordinates"][0])
    area = np.dot(ring[:-1, 0], ring[1:, 1]) - np.dot(ring[1:, 0], ring[:-1, 1])
    assert area > 0  # counter-clockwise, as RFC 7946 asks
    assert sorted(map(tuple, ring.tolist())) == sorted(map(tuple, ZONE["coordinates"][0]))
    assert features["keep-in"]["properties"]["role"] == "keep_in"
    props = features["path"]["properties"]
    assert props["clearance"] == 20.0 and props["min_clearance"] >= 20.0


def test_the_svg_answer_draws_the_map_in_the_plane(client):
    r = client.post(
        "/plan", json={**MISSION, "obstacles": [ZONE], "keep_in": FENCE, "clearance": 20.0}, params={"format": "svg"}
    )
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert 'class="obstacle"' in r.text and 'class="keep-in"' in r.text


def test_a_wgs84_batch_shares_its_map_and_answers_each_item_as_plan_does(client):
    items = [
        {
            "start": {"lat": 47.30, "lon": 8.50, "course": 90.0},
            "goal": {"lat": 47.30, "lon": 8.56, "course": 90.0},
            "limits": LIMITS,
        },
        {
            "start": {"lat": 47.29, "lon": 8.50, "course": 90.0},
            "goal": {"lat": 47.31, "lon": 8.56, "course": 0.0},
            "limits": LIMITS,
        },
        {
            "start": {"lat": 47.30, "lon": 8.53, "course": 90.0},
            "goal": {"lat": 47.30, "lon": 8.56, "course": 90.0},
            "limits": LIMITS,
        },
        {
            "start": {"lat": 47.30, "lon": 8.50, "course": 90.0},
            "goal": {"lat": 47.30, "lon": 8.56, "course": 90.0},
            "limits": LIMITS,
            "obstacles": [ZONE],
        },
    ]
    r = client.post(
        "/plan/batch", json={"frame": "wgs84", "items": items, "obstacles": [ZONE], "keep_in": FENCE, "clearance": 30.0}
    )
    assert r.status_code == 200, r.text
    results = r.json()["results"]
    for i in (0, 1):
        alone = _plan(client, {**items[i], "frame": "wgs84", "obstacles": [ZONE], "keep_in": FENCE, "clearance": 30.0})
        got = results[i]
        assert got["word"] == alone["word"] and got["length"] == alone["length"]
        assert got["checks"]["min_clearance"] == alone["checks"]["min_clearance"] >= 30.0
        assert got["frame"]["centre"] == alone["frame"]["centre"] == {"lat": 47.3, "lon": 8.53}
    assert results[2]["code"] == "invalid_input" and results[2]["field"] == "start"
    assert results[3]["code"] == "invalid_input" and results[3]["field"] == "obstacles"
    # the batch's map in [lon, lat]: a latitude out of range fails the batch, naming the field
    bad = {"type": "Polygon", "coordinates": [[list(p) for p in ZONE["coordinates"][0]]]}
    bad["coordinates"][0][1] = [8.535, -91.0]
    r = client.post("/plan/batch", json={"frame": "wgs84", "items": items[:1], "obstacles": [ZONE, bad]})
    assert r.status_code == 422 and r.json()["field"] == "obstacles.1.coordinates.0.1"


def test_edges_straight_in_lon_lat_are_followed_to_the_tolerance_in_the_plane():
    """rings_to_plane: the images of edges (dense points of each edge, straight in [lon, lat],
    mapped one by one) lie within GEOMETRY_TOLERANCE_M of the mapped ring; long edges, high
    latitudes, the equator and the antimeridian."""
    rng = np.random.default_rng(22)
    cases = [(47.3, 8.53), (0.0, 30.0), (-64.0, -60.0), (85.0, 179.99), (-33.9, 151.2)]
    for lat0, lon0 in cases:
        frame = gf.GeoFrame(lat0, lon0)
        rings = []
        for _ in range(6):
            x = rng.uniform(-8000, 8000, 5)
            y = rng.uniform(-15000, 15000, 5)
            lon, lat = frame.to_lonlat(x, y)
            ring = np.column_stack([lon, lat])
            rings.append(np.vstack([ring, ring[:1]]))
        mapped = gf.rings_to_plane(rings, frame)
        for ring, image in zip(rings, mapped):
            assert np.array_equal(image[0], image[-1])
            line = shapely.LineString(image)
            worst = 0.0
            for a, b in zip(ring[:-1], ring[1:]):
                t = np.linspace(0.0, 1.0, 4001)
                db = gf._wrap180(b[0] - a[0])
                px, py = frame.to_plane(a[0] + db * t, a[1] + (b[1] - a[1]) * t)
                worst = max(worst, float(shapely.distance(shapely.points(px, py), line).max()))
            assert worst <= gf.GEOMETRY_TOLERANCE_M, (lat0, lon0, worst)
