"""GeoJSON answers of POST /plan (format=geojson, Accept: application/geo+json), validated by the
independent `geojson` package and checked against RFC 7946's rules ([lon, lat] positions without
altitude, right-hand rings, lines cut at the antimeridian)."""

from __future__ import annotations

import json

import geojson
import numpy as np
import pytest

from smoothpath.service.geojson import right_hand, split_antimeridian, wants_geojson

GEO = {
    "frame": "wgs84",
    "start": {"lat": 47.3686, "lon": 8.5392, "course": 45.0},
    "goal": {"lat": 47.3712, "lon": 8.5468, "course": 120.0},
    "waypoints": [{"lat": 47.3705, "lon": 8.5420}],
    "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
    "sampling": {"count": 64},
}
LOCAL = {
    "start": {"x": 10.0, "y": 0.0, "heading": 0.5},
    "goal": {"x": 0.0, "y": 10.0, "heading": 1.0},
    "limits": {"max_curvature": 1.0},
    "sampling": {"count": 32},
}
MEDIA = "application/geo+json"


def _valid(text: str) -> dict:
    """The document (as parsed by json: geojson.loads rounds positions to 6 places), after the
    geojson package found it valid."""
    obj = geojson.loads(text)
    assert obj.is_valid, obj.errors()
    for feature in obj["features"]:
        assert geojson.GeoJSON.to_instance(feature["geometry"]).is_valid, feature["id"]
    return json.loads(text)


def _positions(geometry):
    kind, coords = geometry["type"], geometry["coordinates"]
    if kind == "Point":
        return [coords]
    if kind == "LineString":
        return coords
    if kind == "MultiLineString":
        return [p for line in coords for p in line]
    raise AssertionError(kind)


def test_a_geographic_answer_is_a_valid_rfc_7946_feature_collection(client):
    r = client.post("/plan", json=GEO, params={"format": "geojson"})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith(MEDIA)
    doc = _valid(r.text)
    assert doc["type"] == "FeatureCollection" and doc["frame"]["name"] == "wgs84"
    ids = [f["id"] for f in doc["features"]]
    assert ids == ["path", "start", "goal", "via-1"]
    for feature in doc["features"]:
        for lon, lat, *rest in _positions(feature["geometry"]):
            assert not rest, "no altitude"
            assert -180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0
    path, start, goal, via = doc["features"]
    line = path["geometry"]["coordinates"]
    assert path["geometry"]["type"] == "LineString" and len(line) == 64  # sampled per `sampling`
    # [lon, lat] order: the line starts and ends at the start and goal
    assert np.allclose(line[0], [8.5392, 47.3686], atol=1e-9) and np.allclose(line[-1], [8.5468, 47.3712], atol=1e-9)
    assert start["geometry"]["coordinates"] == [8.5392, 47.3686] and goal["properties"]["course"] == 120.0
    assert via["geometry"]["coordinates"] == [8.5420, 47.3705] and via["properties"]["role"] == "via"
    # the key numbers are those of the JSON answer
    plain = client.post("/plan", json=GEO).json()
    props = path["properties"]
    for key in ("word", "length"):
        assert props[key] == plain[key]
    assert props["dubins_length"] == plain["dubins"]["length"] and props["within_limits"] is True
    assert props["projection"] == plain["frame"]["projection"]
    assert props["scale_error_bound"] == plain["frame"]["scale_error_bound"]
    assert np.allclose(line, np.column_stack([plain["samples"]["lon"], plain["samples"]["lat"]]), rtol=0, atol=0)


def test_the_local_frame_carries_planar_coordinates_and_says_so(client):
    r = client.post("/plan", json=LOCAL, headers={"Accept": MEDIA})
    assert r.status_code == 200 and r.headers["content-type"].startswith(MEDIA)
    doc = _valid(r.text)
    assert doc["frame"]["name"] == "local" and "not WGS 84" in doc["frame"]["coordinates"]
    assert all(f["properties"]["frame"] == "local" for f in doc["features"])
    plain = client.post("/plan", json=LOCAL).json()
    line = doc["features"][0]["geometry"]["coordinates"]
    assert np.array_equal(line, np.column_stack([plain["samples"]["x"], plain["samples"]["y"]]))
    assert doc["features"][1]["geometry"]["coordinates"] == [10.0, 0.0]


@pytest.mark.parametrize(
    "accept, params, geo",
    [
        (MEDIA, {}, True),
        (f"application/json;q=0.5, {MEDIA}", {}, True),
        ("*/*", {}, False),
        (f"application/json, {MEDIA}", {}, False),  # a tie keeps JSON
        (MEDIA, {"format": "json"}, False),  # format wins
        ("application/json", {"format": "geojson"}, True),
        (f"image/svg+xml, {MEDIA};q=0.9", {}, False),  # the SVG ranked above
    ],
)
def test_content_negotiation(client, accept, params, geo):
    r = client.post("/plan", json=LOCAL, headers={"Accept": accept}, params=params)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith(MEDIA) == geo
    assert wants_geojson(params.get("format"), accept) == geo


def test_errors_stay_json_and_one_sample_is_no_line(client):
    r = client.post("/plan", json={**LOCAL, "sampling": {"count": 1}}, params={"format": "geojson"})
    assert r.status_code == 422 and r.json()["field"] == "sampling.count"
    r = client.post("/plan", json={**GEO, "goal": {"lat": 47.0, "lon": 9.0, "course": 0.0}}, headers={"Accept": MEDIA})
    assert r.status_code == 422 and r.headers["content-type"].startswith("application/json")


@pytest.mark.parametrize("frame", ["local", "wgs84"])
@pytest.mark.parametrize("sampling", [None, {"count": 1}, {"step": 0.5}])
def test_a_path_of_no_length_is_a_point(client, frame, sampling):
    """The goal on the start: the path has no length and one sample whatever ``sampling`` asks,
    which no LineString can draw; its feature is that sample as a valid Point, not a 422 blaming
    a ``sampling`` the request may not even have."""
    base = GEO if frame == "wgs84" else LOCAL
    body = {k: v for k, v in base.items() if k not in ("waypoints", "sampling")}
    body["goal"] = body["start"]
    if sampling is not None:
        body["sampling"] = sampling
    r = client.post("/plan", json=body, params={"format": "geojson"})
    assert r.status_code == 200, r.text
    doc = _valid(r.text)
    path, start, goal = doc["features"]
    assert path["id"] == "path" and path["properties"]["length"] == 0.0 and path["properties"]["samples"] == 1
    assert path["geometry"]["type"] == "Point"
    assert np.allclose(path["geometry"]["coordinates"], start["geometry"]["coordinates"], rtol=0.0, atol=1e-9)
    assert goal["geometry"]["coordinates"] == start["geometry"]["coordinates"]


def test_a_path_across_the_antimeridian_is_cut_there(client):
    body = {
        "frame": "wgs84",
        "start": {"lat": -16.5, "lon": 179.99, "course": 90.0},
        "goal": {"lat": -16.49, "lon": -179.985, "course": 45.0},
        "limits": {"max_curvature": 0.02},
        "sampling": {"count": 80},
    }
    doc = _valid(client.post("/plan", json=body, params={"format": "geojson"}).text)
    geometry = doc["features"][0]["geometry"]
    assert geometry["type"] == "MultiLineString" and len(geometry["coordinates"]) == 2
    west, east = geometry["coordinates"]
    assert west[-1][0] == 180.0 and east[0][0] == -180.0 and west[-1][1] == east[0][1]
    assert all(p[0] > 179.0 for p in west) and all(p[0] < -179.0 for p in east)
    assert sum(len(part) for part in geometry["coordinates"]) == 80 + 2


def test_split_antimeridian_and_right_hand_rings():
    assert split_antimeridian([[10.0, 1.0], [11.0, 2.0]]) == [[[10.0, 1.0], [11.0, 2.0]]]
    west_bound = split_antimeridian([[-179.5, 0.0], [179.5, 1.0]])
    assert west_bound == [[[-179.5, 0.0], [-180.0, 0.5]], [[180.0, 0.5], [179.5, 1.0]]]
    cw = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]
    ccw_hole = [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [0.2, 0.8], [0.2, 0.2]]
    exterior, hole = right_hand([cw, ccw_hole])
    area = lambda r: 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(r[:-1], r[1:]))  # noqa: E731
    assert area(exterior) > 0 > area(hole)  # exterior counter-clockwise, hole clockwise
    assert exterior[0] == exterior[-1] and hole[0] == hole[-1]
    assert right_hand([exterior, hole]) == [exterior, hole]  # already right-handed: unchanged
    polygon = geojson.Polygon([exterior, hole])
    assert polygon.is_valid
