"""The geographic frame (service/geoframe.py) against pyproj itself and pyproj.Geod (independent).

The frame's projection is checked against pyproj driven by the PROJ string it states; headings
against the azimuths of geodesics (Geod) projected into the plane, both ways and away from the
central meridian (where grid north and true north differ by the meridian convergence); the
scale-error bound against lengths measured with Geod; the geometry mapping on polygons.
"""

from __future__ import annotations

import math

import numpy as np
import pyproj
import pytest

from smoothpath.service import geoframe as gf

GEOD = pyproj.Geod(ellps="WGS84")
CENTRES = [(0.0, 0.0), (47.3699, 8.543), (-33.86, 151.21), (64.1, -21.9), (80.0, 179.9), (-89.0, 45.0), (35.0, -179.95)]


def _points(frame: gf.GeoFrame, n: int, rng: np.random.Generator, half_width: float = gf.MAX_HALF_WIDTH_M):
    """Random positions of the frame's extent: |x| <= half_width, |y| <= 20 km."""
    x = rng.uniform(-half_width, half_width, n)
    y = rng.uniform(-20_000.0, 20_000.0, n)
    return frame.to_lonlat(x, y)


def test_the_extent_and_its_bound_are_the_documented_numbers():
    assert gf.MAX_HALF_WIDTH_M == 8985.3
    assert gf.scale_error_bound(gf.MAX_HALF_WIDTH_M) <= gf.MAX_SCALE_ERROR
    assert gf.scale_error_bound(gf.MAX_HALF_WIDTH_M + 0.1) > gf.MAX_SCALE_ERROR
    assert gf.scale_error_bound(5000.0) == pytest.approx(5000.0**2 / (2 * gf.WGS84_B**2) * 1.001, rel=1e-6)


@pytest.mark.parametrize("lat0, lon0", CENTRES)
def test_the_plane_is_the_stated_proj_string(lat0, lon0):
    frame = gf.GeoFrame(lat0, lon0)
    rng = np.random.default_rng(7)
    lon, lat = _points(frame, 200, rng)
    x, y = frame.to_plane(lon, lat)
    stated = pyproj.Transformer.from_crs("EPSG:4326", pyproj.CRS.from_proj4(frame.proj), always_xy=True)
    px, py = stated.transform(lon, lat)
    # to 3e-8 m: the two round lon - lon0 differently (4e-14 deg near +-180, 5e-9 m)
    assert np.max(np.abs(px - x)) < 3e-8 and np.max(np.abs(py - y)) < 3e-8
    back_lon, back_lat = frame.to_lonlat(x, y)
    dlon = (back_lon - lon + 180.0) % 360.0 - 180.0
    assert np.max(np.abs(dlon)) < 1e-12 and np.max(np.abs(back_lat - lat)) < 1e-12
    assert np.all((back_lon >= -180.0) & (back_lon < 180.0))
    x0, y0 = frame.to_plane(lon0, lat0)  # the centre is the origin
    assert abs(x0) < 1e-9 and abs(y0) < 1e-9


@pytest.mark.parametrize("lat0, lon0", CENTRES)
def test_courses_and_headings_follow_the_geodesics_both_ways(lat0, lon0):
    frame = gf.GeoFrame(lat0, lon0)
    rng = np.random.default_rng(11)
    lon, lat = _points(frame, 64, rng)
    course = rng.uniform(0.0, 360.0, lon.size)
    heading = frame.course_to_heading(course, lon, lat)
    # independent: step 5 m forward and back along the geodesic of that course, project, take the chord
    d = 5.0
    lon_f, lat_f, _ = GEOD.fwd(lon, lat, course, np.full(lon.size, d))
    lon_b, lat_b, _ = GEOD.fwd(lon, lat, course + 180.0, np.full(lon.size, d))
    xf, yf = frame.to_plane(lon_f, lat_f)
    xb, yb = frame.to_plane(lon_b, lat_b)
    chord = np.arctan2(yf - yb, xf - xb)
    assert np.max(np.abs(np.angle(np.exp(1j * (heading - chord))))) < 1e-9
    back = frame.heading_to_course(heading, lon, lat)
    assert np.max(np.abs((back - course + 180.0) % 360.0 - 180.0)) < 1e-9
    assert np.all((back >= 0.0) & (back < 360.0))
    # and from a heading: the course is the azimuth of the geodesic through the chord's ends
    th = rng.uniform(-math.pi, math.pi, lon.size)
    x, y = frame.to_plane(lon, lat)
    la, pa = frame.to_lonlat(x - d * np.cos(th), y - d * np.sin(th))
    lb, pb = frame.to_lonlat(x + d * np.cos(th), y + d * np.sin(th))
    az12, az21, _ = GEOD.inv(la, pa, lb, pb)
    # the geodesic's azimuth at its middle: halfway between its start's and its end's (az21 + 180)
    mid = np.degrees(np.angle(np.exp(1j * np.radians(az12)) + np.exp(1j * np.radians(az21 + 180.0))))
    got = frame.heading_to_course(th, lon, lat)
    # to 1e-7 deg (2e-9 rad): the middle's azimuth from its ends' is second order in d (near the poles)
    assert np.max(np.abs((got - mid + 180.0) % 360.0 - 180.0)) < 1e-7


def test_the_convergence_is_what_turns_grid_north_from_true_north():
    frame = gf.GeoFrame(47.3699, 8.543)
    lon = np.array([8.543, 8.543 + 0.1, 8.543 - 0.1, 8.543 + 0.1])
    lat = np.array([47.3699, 47.3699, 47.3699, 47.45])
    gamma = frame.convergence(lon, lat)
    assert abs(gamma[0]) < 1e-12  # none on the central meridian
    assert gamma[1] > 0 > gamma[2]  # east of it in the north: positive (PROJ's sign)
    # about (lon - lon0) sin(lat), and what PROJ's own factors say
    assert gamma[1] == pytest.approx(math.radians(0.1) * math.sin(math.radians(47.3699)), rel=1e-4)
    factors = pyproj.Proj(frame.proj).get_factors(lon, lat)
    assert np.max(np.abs(np.degrees(gamma) - factors.meridian_convergence)) < 1e-7
    # a course of 0 (true north) is not grid north (pi/2) away from the central meridian
    heading = frame.course_to_heading(np.zeros(4), lon, lat)
    assert heading[0] == pytest.approx(math.pi / 2, abs=1e-12)
    assert np.allclose(heading - math.pi / 2, gamma, atol=1e-15)
    assert abs(heading[1] - math.pi / 2) > 1e-3


@pytest.mark.parametrize("lat0", [0.0, 30.0, 60.0, 89.0, -45.0])
def test_the_scale_error_bound_holds_over_the_extent(lat0):
    frame = gf.GeoFrame(lat0, 10.0)
    rng = np.random.default_rng(3)
    x = np.concatenate(
        [rng.uniform(-gf.MAX_HALF_WIDTH_M, gf.MAX_HALF_WIDTH_M, 200), [gf.MAX_HALF_WIDTH_M, -gf.MAX_HALF_WIDTH_M]]
    )
    y = np.concatenate([rng.uniform(-20_000.0, 20_000.0, 200), [0.0, 15_000.0]])
    lon, lat = frame.to_lonlat(x, y)
    worst = 0.0
    for az in (0.0, 45.0, 90.0, 135.0):
        # ground distance either side, measured by Geod; the plane distance from the frame (PROJ's own
        # rounding, ~1e-9 m, is 3e-11 of 2 d; the second-order term of k along 2 d, (d/b)^2, 2e-11)
        d = 30.0
        lon_f, lat_f, _ = GEOD.fwd(lon, lat, np.full(lon.size, az), np.full(lon.size, d))
        lon_b, lat_b, _ = GEOD.fwd(lon, lat, np.full(lon.size, az + 180.0), np.full(lon.size, d))
        xf, yf = frame.to_plane(lon_f, lat_f)
        xb, yb = frame.to_plane(lon_b, lat_b)
        k = np.hypot(xf - xb, yf - yb) / (2 * d)
        bound = np.array([gf.scale_error_bound(abs(v)) for v in x])
        assert np.all(k - 1.0 <= bound + 1e-10), np.max(k - 1.0 - bound)
        assert np.all(k >= 1.0 - 1e-10)  # scale 1 on the central meridian, more off it
        worst = max(worst, float(np.max(k - 1.0)))
        # conformal: the same scale in every direction, and the frame's own scale factor agrees
        assert np.allclose(k, frame.scale_factor(lon, lat), rtol=0, atol=1e-10)
    assert 0.9e-6 < worst <= gf.MAX_SCALE_ERROR  # the bound is tight: the extent is used


def test_the_centre_is_the_middle_of_the_mission_also_across_the_antimeridian():
    assert gf.mission_centre([8.0, 9.0], [47.0, 47.5]) == (47.25, 8.5)
    lat0, lon0 = gf.mission_centre([179.99, -179.97], [10.0, 10.02])
    assert lat0 == 10.01 and lon0 == pytest.approx(-179.99)
    frame = gf.GeoFrame(lat0, lon0)
    x, _ = frame.to_plane([179.99, -179.97], [10.0, 10.02])
    assert abs(x[0] + x[1]) < 1.0 and 2000 < abs(x[0]) < 2300  # about 2.2 km either side of it
    assert gf.mission_centre([1.123456789], [2.0])[1] == 1.1234568


def _ring_area(ring) -> float:
    a = np.asarray(ring, dtype=float)
    return 0.5 * float(np.dot(a[:-1, 0], a[1:, 1]) - np.dot(a[1:, 0], a[:-1, 1]))


def test_polygons_map_into_the_plane_and_back():
    frame = gf.GeoFrame(47.3699, 8.543)
    outer = [[8.52, 47.36], [8.56, 47.36], [8.56, 47.38], [8.52, 47.38], [8.52, 47.36]]  # counter-clockwise
    hole = [[8.53, 47.365], [8.53, 47.37], [8.54, 47.37], [8.54, 47.365], [8.53, 47.365]]  # clockwise
    polygon = {"type": "Polygon", "coordinates": [outer, hole]}
    plane = frame.geometry_to_plane(polygon)
    assert plane["type"] == "Polygon" and len(plane["coordinates"]) == 2
    p_outer, p_hole = plane["coordinates"]
    assert p_outer[0] == p_outer[-1] and p_hole[0] == p_hole[-1]  # rings stay closed
    assert _ring_area(p_outer) > 0 > _ring_area(p_hole)  # and keep their orientation
    # every vertex is where the projection puts it; the edges are cut into pieces of <= 25 m
    x, y = frame.to_plane(np.array(outer)[:, 0], np.array(outer)[:, 1])
    got = np.array(p_outer)
    for xi, yi in zip(x, y):
        assert np.min(np.hypot(got[:, 0] - xi, got[:, 1] - yi)) < 1e-9
    steps = np.hypot(*np.diff(got, axis=0).T)
    assert steps.max() <= gf.GEOMETRY_STEP_M * (1 + 1e-6) and len(got) > 200
    # the area on the ground (Geod) is the plane's within the scale error (k^2)
    geod_area, _ = GEOD.polygon_area_perimeter(np.array(outer)[:, 0], np.array(outer)[:, 1])
    assert _ring_area(p_outer) == pytest.approx(abs(geod_area), rel=2 * gf.scale_error_bound(2000.0) + 1e-7)
    # and back: the original vertices come back (among the added ones) to 1e-12 deg
    back = frame.geometry_to_lonlat(plane)
    b_outer = np.array(back["coordinates"][0])
    for lon_v, lat_v in outer:
        assert np.min(np.hypot(b_outer[:, 0] - lon_v, b_outer[:, 1] - lat_v)) < 1e-12
    assert _ring_area(back["coordinates"][0]) > 0 > _ring_area(back["coordinates"][1])


def test_a_multipolygon_and_other_geometries_keep_their_shape():
    frame = gf.GeoFrame(-33.86, 151.21)
    square = [[151.2, -33.87], [151.201, -33.87], [151.201, -33.869], [151.2, -33.869], [151.2, -33.87]]
    multi = {
        "type": "MultiPolygon",
        "coordinates": [[square], [[[p[0] + 0.01, p[1]] for p in square]]],
        "bbox": [0, 0, 0, 0],
    }
    mapped = frame.geometry_to_plane(multi)
    assert mapped["type"] == "MultiPolygon" and "bbox" not in mapped  # a bbox in degrees would be wrong now
    assert [len(p) for p in mapped["coordinates"]] == [1, 1]
    assert all(_ring_area(p[0]) > 0 for p in mapped["coordinates"])
    point = frame.geometry_to_plane({"type": "Point", "coordinates": [151.21, -33.86]})
    assert np.allclose(point["coordinates"], [0.0, 0.0], atol=1e-9)
    line = frame.geometry_to_plane(
        {"type": "LineString", "coordinates": [[151.2, -33.86, 12.0], [151.21, -33.86, 14.0]]}
    )
    assert line["coordinates"][0][2] == 12.0 and line["coordinates"][-1][2] == 14.0  # altitude kept
    with pytest.raises(ValueError, match="geometry type"):
        frame.geometry_to_plane({"type": "Circle", "coordinates": [0, 0]})


def test_a_polygon_across_the_antimeridian_maps_without_a_jump():
    frame = gf.GeoFrame(-16.5, 180.0)
    ring = [[179.99, -16.51], [-179.99, -16.51], [-179.99, -16.49], [179.99, -16.49], [179.99, -16.51]]
    plane = frame.geometry_to_plane({"type": "Polygon", "coordinates": [ring]})
    xy = np.array(plane["coordinates"][0])
    assert np.max(np.abs(xy[:, 0])) < 1100.0 and _ring_area(xy) > 0
    assert np.max(np.hypot(*np.diff(xy, axis=0).T)) <= gf.GEOMETRY_STEP_M * (1 + 1e-6)
