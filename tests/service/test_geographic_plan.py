"""POST /plan with "frame": "wgs84": accuracy in degrees and radians, lengths and curvatures on the
ellipsoid (measured with pyproj.Geod over the samples, independently of the frame), the extent,
and the local frame left as it was."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pyproj
import pytest
from pydantic import ValidationError

from smoothpath.service import geoframe as gf

GEOD = pyproj.Geod(ellps="WGS84")
#: A 10 km mission near Zurich: 6 km east and 7.6 km north, turns of 100 m radius.
MISSION = {
    "frame": "wgs84",
    "start": {"lat": 47.33, "lon": 8.48, "course": 300.0},
    "goal": {"lat": 47.3985, "lon": 8.5595, "course": 20.0},
    "limits": {"max_curvature": 0.01, "max_curvature_rate": 0.0005},
}


def _ang(a, b):
    """a - b for angles in degrees, in [-180, 180)."""
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


def _plan(client, body, **params):
    r = client.post("/plan", json=body, params=params)
    assert r.status_code == 200, r.text
    return r.json()


def test_the_ends_are_the_start_and_goal_to_1e_9_degrees_and_radians(client):
    a = _plan(client, {**MISSION, "sampling": {"count": 200}})
    s = a["samples"]
    for i, name in ((0, "start"), (-1, "goal")):
        pose = MISSION[name]
        assert abs(s["lat"][i] - pose["lat"]) < 1e-9 and abs(s["lon"][i] - pose["lon"]) < 1e-9
        assert abs(math.radians(_ang(s["course"][i], pose["course"]))) < 1e-9
        # the plane's heading is the start's and goal's, as the frame states them
        assert abs(np.angle(np.exp(1j * (s["heading"][i] - a["frame"][name]["heading"])))) < 1e-9
    assert a["checks"]["within_limits"] and a["checks"]["end_position_error"] < 1e-9
    assert all(0.0 <= c < 360.0 for c in s["course"])
    assert set(s) == {
        "s",
        "x",
        "y",
        "heading",
        "curvature",
        "curvature_rate",
        "curvature_accel",
        "lat",
        "lon",
        "course",
    }
    assert a["units"]["course"] == "deg" and a["units"]["lat"] == "deg" and a["units"]["length"] == "m"


def test_the_answer_states_its_projection_and_the_samples_follow_it(client):
    a = _plan(client, {**MISSION, "sampling": {"count": 50}})
    frame = a["frame"]
    assert frame["projection"].startswith("+proj=tmerc ") and "+ellps=WGS84" in frame["projection"]
    assert frame["centre"] == {"lat": round((47.33 + 47.3985) / 2, 7), "lon": round((8.48 + 8.5595) / 2, 7)}
    assert frame["max_half_width"] == gf.MAX_HALF_WIDTH_M and frame["max_scale_error"] == 1e-6
    assert 2900 < frame["half_width"] < 3300  # 3 km either side, and the turns
    assert frame["scale_error_bound"] == pytest.approx(gf.scale_error_bound(frame["half_width"]))
    assert frame["scale_error_bound"] < 1.2e-7
    stated = pyproj.Transformer.from_crs("EPSG:4326", pyproj.CRS.from_proj4(frame["projection"]), always_xy=True)
    x, y = stated.transform(a["samples"]["lon"], a["samples"]["lat"])
    assert np.max(np.abs(x - np.array(a["samples"]["x"]))) < 1e-8
    assert np.max(np.abs(y - np.array(a["samples"]["y"]))) < 1e-8
    # every sample lies within the stated half-width of the central meridian
    assert np.max(np.abs(a["samples"]["x"])) <= frame["half_width"]


def test_the_length_on_the_ellipsoid_agrees_over_10_km(client):
    a = _plan(client, {**MISSION, "sampling": {"step": 0.5}})
    s = a["samples"]
    assert 9_500 < a["length"] < 11_000
    _, _, dist = GEOD.inv(s["lon"][:-1], s["lat"][:-1], s["lon"][1:], s["lat"][1:])
    ground = float(np.sum(dist))
    # chords of 0.5 m on turns of 100 m radius are shorter than the arcs by (h k)^2/24 = 1e-6 of them
    assert abs(ground / a["length"] - 1.0) < 1e-5
    assert abs(ground / a["length"] - 1.0) <= a["frame"]["scale_error_bound"] + 2e-6


def test_the_curvature_bound_holds_on_the_ground(client):
    a = _plan(client, {**MISSION, "sampling": {"step": 5.0}})
    s = a["samples"]
    lon, lat = np.array(s["lon"]), np.array(s["lat"])
    fwd, back, _ = GEOD.inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    _, _, span = GEOD.inv(lon[:-2], lat[:-2], lon[2:], lat[2:])
    # the curvature of the circle through three successive samples on the ground (Menger's: exact on a
    # circle; 5 m apart, the frame's 1e-9 m rounding is 2e-8 of it), from the turn of the geodesics
    turn = -np.radians(_ang(fwd[1:], back[:-1] + 180.0))  # counter-clockwise positive, as the plane's
    ground_k = 2.0 * np.sin(turn) / span
    k_max = MISSION["limits"]["max_curvature"]
    bound = a["frame"]["scale_error_bound"]
    assert np.max(np.abs(ground_k)) <= k_max * (1.0 + bound) * (1.0 + 1e-7)
    assert np.max(np.abs(ground_k)) >= k_max * (1.0 - 1e-6)  # the path does use its limit
    # where the curvature is constant (lines and arcs), the ground's is the plane's within the scale error
    plane_k = np.array(s["curvature"])
    steady = (plane_k[:-2] == plane_k[1:-1]) & (plane_k[2:] == plane_k[1:-1])
    assert steady.sum() > 1000 and np.any(plane_k[1:-1][steady] != 0.0)
    assert np.max(np.abs(ground_k - plane_k[1:-1])[steady]) <= k_max * (bound + 1e-7)


def test_via_points_are_crossed_where_they_are(client):
    vias = [{"lat": 47.35, "lon": 8.50}, {"lat": 47.37, "lon": 8.53}]
    a = _plan(client, {**MISSION, "waypoints": vias, "sampling": {"count": 100}})
    assert max(a["checks"]["waypoint_errors"]) < 1e-9
    frame = gf.GeoFrame(a["frame"]["centre"]["lat"], a["frame"]["centre"]["lon"])
    for via, planar in zip(vias, a["frame"]["waypoints"]):
        lon, lat = frame.to_lonlat(planar["x"], planar["y"])
        assert abs(lon - via["lon"]) < 1e-9 and abs(lat - via["lat"]) < 1e-9
    assert len(a["waypoint_s"]) == 2


def test_a_mission_across_the_antimeridian(client):
    body = {
        "frame": "wgs84",
        "start": {"lat": -16.5, "lon": 179.99, "course": 90.0},
        "goal": {"lat": -16.49, "lon": -179.985, "course": 45.0},
        "limits": {"max_curvature": 0.02},
        "sampling": {"count": 80},
    }
    a = _plan(client, body)
    s = a["samples"]
    assert abs(s["lon"][0] - 179.99) < 1e-9 and abs(s["lon"][-1] + 179.985) < 1e-9
    assert all(-180.0 <= v < 180.0 for v in s["lon"])
    assert abs(a["frame"]["centre"]["lon"]) > 179.99 and a["frame"]["half_width"] < 2000


def test_a_mission_wider_than_the_extent_is_refused_naming_the_field(client):
    wide = {**MISSION, "goal": {"lat": 47.33, "lon": 8.74, "course": 0.0}}  # 19.6 km east
    r = client.post("/plan", json=wide)
    assert r.status_code == 422
    e = r.json()
    assert e["code"] == "invalid_input" and e["field"] == "start" and "8985.3 m" in e["message"]
    vias = {
        **MISSION,
        "start": {"lat": 47.3, "lon": 8.5, "course": 0.0},
        "goal": {"lat": 47.31, "lon": 8.5, "course": 0.0},
        "waypoints": [{"lat": 47.3, "lon": 8.37}, {"lat": 47.31, "lon": 8.63}],
    }
    r = client.post("/plan", json=vias)
    assert r.status_code == 422 and r.json()["field"] == "waypoints.0"


def test_a_path_whose_turns_leave_the_extent_is_refused(client):
    d_lon = 8900.0 / 111_319.49  # 8.9 km at the equator: the ends are inside, the turns not
    body = {
        "frame": "wgs84",
        "start": {"lat": 0.0, "lon": -d_lon, "course": 270.0},
        "goal": {"lat": 0.001, "lon": d_lon, "course": 90.0},
        "limits": {"max_curvature": 0.01},
    }
    r = client.post("/plan", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["field"] == "limits.max_curvature" and "past the extent" in r.json()["message"]
    inside = {**body, "start": {**body["start"], "course": 90.0}}
    assert client.post("/plan", json=inside).status_code == 200


@pytest.mark.parametrize(
    "change, field",
    [
        ({"start": {"lat": 91.0, "lon": 8.0, "course": 0.0}}, "start.lat"),
        ({"start": {"lat": 89.9, "lon": 8.0, "course": 0.0}}, "start.lat"),
        ({"goal": {"lat": 47.0, "lon": 181.0, "course": 0.0}}, "goal.lon"),
        ({"goal": {"lat": 47.0, "lon": 8.0, "course": 720.0}}, "goal.course"),
        ({"goal": {"x": 1.0, "y": 2.0, "heading": 0.0}}, "goal.lat"),
        ({"frame": "utm"}, "frame"),
        ({"waypoints": [{"lat": 47.0}]}, "waypoints.0.lon"),
    ],
)
def test_bad_geographic_input_is_a_422_naming_the_field(client, change, field):
    r = client.post("/plan", json={**MISSION, **change})
    assert r.status_code == 422, r.text
    assert r.json()["field"] == field and r.json()["code"] == "invalid_input"


def test_a_local_request_is_answered_as_before(client):
    body = {
        "start": {"x": 10.0, "y": 0.0, "heading": 0.5235987755982988},
        "goal": {"x": 0.0, "y": 10.0, "heading": 1.0471975511965976},
        "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
        "sampling": {"count": 20},
    }
    plain, explicit = _plan(client, body), _plan(client, {**body, "frame": "local"})
    for answer in (plain, explicit):
        answer.pop("solve_time_ms")
        assert "frame" not in answer and "lat" not in answer["samples"]
        assert set(answer["units"]) == {"length", "angle", "curvature", "curvature_rate", "curvature_accel"}
    assert plain == explicit
    # a local pose in a wgs84 request, or a geographic one in a local request, is refused by name
    r = client.post("/plan", json={**body, "frame": "wgs84"})
    assert r.status_code == 422 and r.json()["field"] == "start.lat"
    r = client.post("/plan", json={**MISSION, "frame": "local"})
    assert r.status_code == 422 and r.json()["field"] == "start.x"


def test_the_fast_path_leaves_geographic_requests_to_fastapi(client):
    from smoothpath.service.plan_schemas import PlanRequest

    with pytest.raises(ValidationError):
        PlanRequest.model_validate(MISSION)  # the fast path validates with this: a wgs84 body never passes
    a = _plan(client, MISSION)
    assert a["frame"]["name"] == "wgs84"


# ----------------------------------------------------------------- far positions, the poles --
@pytest.mark.parametrize(
    "start, goal, field",
    [
        ((0.0, -180.0), (0.0, 0.0), "start"),  # centred a quarter of the globe from both: singular there
        ((10.0, 0.0), (0.0, 180.0), "start"),
        ((0.0, 0.0), (0.0, 100.0), "start"),
        ((-89.5, 180.0), (89.5, 0.0), "start"),
        ((47.0, 8.0), (47.0, 8.3), "start"),  # 23 km east to west: past the extent, projected
    ],
)
def test_a_mission_a_quarter_of_the_globe_wide_is_refused_without_nan(client, start, goal, field):
    """The contract fuzzer's finds: positions 90 degrees of longitude from the mission's centre
    (where the transverse Mercator is singular) gave NaN in the convergence before the extent
    refused them. They are refused (422 naming the field) and nothing on the way is NaN."""
    from smoothpath.service.geo_plan import to_local
    from smoothpath.service.geo_schemas import GeoPlanRequest

    body = {
        "frame": "wgs84",
        "start": {"lat": start[0], "lon": start[1], "course": 10.0},
        "goal": {"lat": goal[0], "lon": goal[1], "course": 200.0},
        "limits": {"max_curvature": 0.01},
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        (mission,) = to_local([GeoPlanRequest.model_validate(body)])
        r = client.post("/plan", json=body)
    assert mission.field == field and "too wide east to west" in mission.message
    assert r.status_code == 422 and r.json()["field"] == field and r.json()["code"] == "invalid_input"


def test_a_mission_over_the_pole_is_answered_with_true_courses_near_it(client):
    """A mission across the north pole (start at 89.5 N, a via point and the goal beyond the pole,
    all within 1.1 km of the central meridian's great circle): its samples come within 500 m of
    the pole, where the convergence is taken from the image of east. Every course agrees with
    the direction of the path on the ellipsoid (Geod's azimuths of each 20 m chord at its ends),
    also the samples within 1.3 km of the pole."""
    body = {
        "frame": "wgs84",
        "start": {"lat": 89.5, "lon": 0.0, "course": 0.0},
        "waypoints": [{"lat": 89.5, "lon": 179.0}],
        "goal": {"lat": 89.45, "lon": -179.0, "course": 180.0},
        "limits": {"max_curvature": 0.01},
        "sampling": {"step": 20.0},
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        a = _plan(client, body)
    s = a["samples"]
    lat, lon, course, k = (np.asarray(s[q]) for q in ("lat", "lon", "course", "curvature"))
    assert lat.max() > 89.995  # within 500 m of the pole
    az1, az2, _ = GEOD.inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    # on the lines (the path's straight parts: the pole is on one), the geodesic chord leaves at the
    # course of its start and arrives at the course of its end
    line = (k[:-1] == 0.0) & (k[1:] == 0.0)
    err = np.maximum(np.abs(_ang(course[:-1], az1)), np.abs(_ang(course[1:], az2 + 180.0)))
    near = lat[:-1] > 90.0 - 2 * math.degrees(gf.JACOBIAN_STEP)
    assert near.sum() >= 3 and np.all(line[near]) and line.sum() > 0.9 * line.size
    assert err[near].max() < 1e-6 and err[line].max() < 1e-6
    assert abs(lat[-1] - 89.45) < 1e-9 and abs(_ang(lon[-1], -179.0)) < 1e-9 and abs(_ang(course[-1], 180.0)) < 1e-7
