"""POST /plan and /plan/batch with obstacles, keep_in and clearance: answers, errors and caps."""

from __future__ import annotations

import copy

import pytest
from fastapi.testclient import TestClient

from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings

BASE = {
    "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "goal": {"x": 20.0, "y": 0.0, "heading": 0.0},
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
}
BOX = {"type": "Polygon", "coordinates": [[[8, -2], [12, -2], [12, 2], [8, 2], [8, -2]]]}
FENCE = {"type": "Polygon", "coordinates": [[[-3, -6], [25, -6], [25, 6], [-3, 6], [-3, -6]]]}


@pytest.fixture(scope="module")
def client():
    with TestClient(create_app(Settings(max_obstacles=5, max_obstacle_vertices=60))) as c:
        yield c


def _body(**extra):
    body = copy.deepcopy(BASE)
    body.update(extra)
    return body


def test_without_obstacles_the_answer_is_the_plain_one_and_has_no_clearance(client):
    plain = client.post("/plan", json=BASE).json()
    again = client.post("/plan", json=_body(clearance=2.0, obstacles=[])).json()
    assert plain["checks"]["min_clearance"] is None and plain["avoidance"] is None
    assert again["word"] == plain["word"] and again["length"] == plain["length"]


def test_a_box_in_the_way_is_avoided_with_the_clearance_certified(client):
    r = client.post("/plan", json=_body(obstacles=[BOX], keep_in=FENCE, clearance=0.5))
    assert r.status_code == 200, r.json()
    a = r.json()
    assert a["checks"]["min_clearance"] >= 0.5 and a["avoidance"]["method"] == "route"
    assert a["avoidance"]["clearance"] == 0.5 and a["avoidance"]["via_points"]
    assert a["checks"]["end_position_error"] < 1e-9 and a["checks"]["within_limits"]
    assert a["waypoint_s"] == [] and a["checks"]["waypoint_errors"] == []
    # every sample is outside the grown box and inside the fence
    for x, y in zip(a["samples"]["x"], a["samples"]["y"]):
        dx, dy = max(8 - x, 0, x - 12), max(-2 - y, 0, y - 2)
        assert (dx * dx + dy * dy) ** 0.5 >= 0.5 - 1e-9
        assert -6 + 0.5 <= y <= 6 - 0.5


def test_a_route_through_via_points_among_obstacles_keeps_them(client):
    r = client.post("/plan", json=_body(obstacles=[BOX], clearance=0.3, waypoints=[{"x": 16.0, "y": 1.0}]))
    assert r.status_code == 200, r.json()
    a = r.json()
    assert len(a["waypoint_s"]) == 1 and max(a["checks"]["waypoint_errors"]) < 1e-8
    assert a["checks"]["min_clearance"] >= 0.3


@pytest.mark.parametrize(
    "obstacle, field, words",
    [
        (
            {"type": "Polygon", "coordinates": [[[8, -2], [12, 2], [12, -2], [8, 2], [8, -2]]]},
            "obstacles[0]",
            ("Self-intersection",),
        ),
        (
            {"type": "Polygon", "coordinates": [[[8, -2], [12, -2], [12, 2], [8, 2], [8, -3]]]},
            "obstacles.0.coordinates.0",
            ("not closed",),
        ),
        (
            {"type": "Polygon", "coordinates": [[[8, -2], [12, -2], [8, -2]]]},
            "obstacles.0.coordinates.0",
            ("at least 4",),
        ),
        (
            {"type": "MultiPolygon", "coordinates": [[[[8, -2], [12, -2], [12, 2], [8, 2], [8, -2]]], [[[1, 1]]]]},
            "obstacles.0.coordinates.1.0",
            ("at least 4",),
        ),
        (
            {"type": "Polygon", "coordinates": [[[8, -2], [12, -2], [12, "2"], [8, 2], [8, -2]]]},
            "obstacles.0.coordinates.0.2.1",
            ("valid number",),
        ),
        ({"type": "LineString", "coordinates": [[8, -2], [12, -2]]}, "obstacles.0", ("tag",)),
    ],
)
def test_a_bad_polygon_is_a_422_naming_it(client, obstacle, field, words):
    """The field is the path in the request: the GeoJSON type that pydantic's tagged union puts
    into its locations ("obstacles.0.Polygon.coordinates") is no step of it."""
    r = client.post("/plan", json=_body(obstacles=[obstacle]))
    assert r.status_code == 422
    e = r.json()
    assert e["code"] == "invalid_input" and e["field"] == field
    assert all(w in e["message"] for w in words), e["message"]
    if "." in field:  # a schema error: its location and message name the same path
        assert e["detail"][0]["loc"] == ["body", *(int(p) if p.isdigit() else p for p in field.split("."))]
        assert e["message"].startswith(field + ": ")


@pytest.mark.parametrize(
    "extra, field, words",
    [
        ({"start": {"x": 10.0, "y": 0.0, "heading": 0.0}}, "start", ("inside obstacles[0]",)),
        ({"goal": {"x": 30.0, "y": 0.0, "heading": 0.0}, "keep_in": FENCE}, "goal", ("outside keep_in",)),
        (
            {"goal": {"x": 13.0, "y": 0.0, "heading": 0.0}, "clearance": 2.0},
            "goal",
            ("1 m from obstacles[0]", "clearance of 2 m"),
        ),
    ],
)
def test_a_start_or_goal_in_or_near_an_obstacle_is_a_422_with_the_distance(client, extra, field, words):
    r = client.post("/plan", json=_body(obstacles=[BOX], **extra))
    assert r.status_code == 422
    e = r.json()
    assert e["code"] == "invalid_input" and e["field"] == field
    assert all(w in e["message"] for w in words), e["message"]


def test_no_clear_path_is_a_422_no_path_saying_what_blocks_it(client):
    wall = {"type": "Polygon", "coordinates": [[[8, -9], [12, -9], [12, 9], [8, 9], [8, -9]]]}
    r = client.post("/plan", json=_body(obstacles=[wall], keep_in=FENCE, clearance=0.2))
    assert r.status_code == 422
    e = r.json()
    assert e["code"] == "no_path" and e["field"] == "obstacles[0]" and "close every way" in e["message"]


def test_too_many_obstacles_or_vertices_are_limit_exceeded(client):
    r = client.post("/plan", json=_body(obstacles=[BOX] * 6))
    assert r.status_code == 422 and r.json()["code"] == "limit_exceeded" and r.json()["field"] == "obstacles"
    assert "max_obstacles" in r.json()["message"]
    many = {"type": "Polygon", "coordinates": [[[30 + i * 0.01, 0] for i in range(70)] + [[30, 5], [30, 0]]]}
    r = client.post("/plan", json=_body(obstacles=[many]))
    assert (
        r.status_code == 422 and r.json()["code"] == "limit_exceeded" and "max_obstacle_vertices" in r.json()["message"]
    )


def test_a_negative_clearance_is_refused(client):
    r = client.post("/plan", json=_body(obstacles=[BOX], clearance=-1.0))
    assert r.status_code == 422 and r.json()["field"] == "clearance"


def test_a_batch_shares_its_map_and_answers_per_item(client):

    def item(gx, gy):
        return {**copy.deepcopy(BASE), "goal": {"x": gx, "y": gy, "heading": 0.0}}

    body = {
        "items": [item(20, 0), item(5, 10), item(10, 0), {**item(3, 3), "clearance": 1.0}],
        "obstacles": [BOX],
        "clearance": 0.5,
    }
    r = client.post("/plan/batch", json=body)
    assert r.status_code == 200
    res = r.json()["results"]
    assert res[0]["avoidance"]["method"] == "route" and res[0]["checks"]["min_clearance"] >= 0.5
    assert res[1]["avoidance"]["method"] == "free" and res[1]["checks"]["min_clearance"] >= 0.5
    single = client.post("/plan", json={**item(5, 10), "obstacles": [BOX], "clearance": 0.5}).json()
    assert (
        res[1]["length"] == single["length"] and res[1]["checks"]["min_clearance"] == single["checks"]["min_clearance"]
    )
    assert (
        res[2]["code"] == "invalid_input" and res[2]["field"] == "goal" and "inside obstacles[0]" in res[2]["message"]
    )
    assert res[3]["code"] == "invalid_input" and res[3]["field"] == "clearance"
    assert r.json()["errors"] == 2


def test_the_svg_answer_draws_obstacles_and_keep_in(client):
    r = client.post("/plan?format=svg", json=_body(obstacles=[BOX], keep_in=FENCE, clearance=0.5))
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    svg = r.text
    assert svg.count('class="obstacle"') >= 1 and 'class="keep-in"' in svg and 'id="clearance-mark"' in svg
    assert "clearance ≥" in svg and 'id="dubins-path"' not in svg


def test_the_columnar_answer_of_a_batch_among_obstacles_holds_the_list_answer(client):

    def item(gx, gy):
        return {**copy.deepcopy(BASE), "goal": {"x": gx, "y": gy, "heading": 0.0}}

    body = {"items": [item(20, 0), item(5, 10), item(10, 0)], "obstacles": [BOX], "clearance": 0.5}
    listed = client.post("/plan/batch", json=body).json()["results"]
    col = client.post("/plan/batch", json={**body, "format": "columnar"}).json()
    assert col["rows"]["index"] == [0, 1] and col["errors"] == [listed[2]]
    for r, i in enumerate(col["rows"]["index"]):
        assert col["rows"]["min_clearance"][r] == listed[i]["checks"]["min_clearance"] >= 0.5
        assert col["rows"]["min_clearance_s"][r] == listed[i]["checks"]["min_clearance_s"]
        assert col["rows"]["avoidance"][r] == listed[i]["avoidance"]
        assert col["rows"]["length"][r] == listed[i]["length"]
    plain = client.post("/plan/batch", json={"items": [item(20, 0)], "format": "columnar"}).json()
    assert plain["rows"]["min_clearance"] == [None] and "avoidance" not in plain["rows"]


def test_a_map_is_never_ignored_in_the_wgs84_frame(client):
    geo = {
        "frame": "wgs84",
        "start": {"lat": 47.3686, "lon": 8.5392, "course": 45.0},
        "goal": {"lat": 47.3712, "lon": 8.5468, "course": 120.0},
        "limits": {"max_curvature": 0.05},
    }
    box = {
        "type": "Polygon",
        "coordinates": [[[8.54, 47.369], [8.541, 47.369], [8.541, 47.37], [8.54, 47.37], [8.54, 47.369]]],
    }
    plain = client.post("/plan", json=geo).json()
    r = client.post("/plan", json={**geo, "obstacles": [box]})
    assert r.status_code == 200, r.text
    a = r.json()  # the box lies across the plain path: it is planned around it
    assert a["avoidance"]["method"] != "free" and a["checks"]["min_clearance"] > 0.0
    assert a["length"] > plain["length"] and plain["checks"]["min_clearance"] is None
    item = {k: v for k, v in geo.items() if k != "frame"}
    r = client.post("/plan/batch", json={"frame": "wgs84", "items": [item], "obstacles": [box]})
    assert r.status_code == 200, r.text
    got = r.json()["results"][0]
    assert got["word"] == a["word"] and got["length"] == a["length"] and got["avoidance"] == a["avoidance"]
