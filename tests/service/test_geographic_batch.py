"""POST /plan/batch with "frame": "wgs84": each item answered as POST /plan answers it alone."""

from __future__ import annotations

import numpy as np

ITEMS = [
    {
        "start": {"lat": 47.3686, "lon": 8.5392, "course": 45.0},
        "goal": {"lat": 47.3712, "lon": 8.5468, "course": 120.0},
        "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
        "sampling": {"count": 30},
    },
    {
        "start": {"lat": -33.86, "lon": 151.21, "course": 200.0},
        "goal": {"lat": -33.87, "lon": 151.205, "course": 180.0},
        "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
        "sampling": {"count": 30},
    },
    {
        "start": {"lat": 64.1, "lon": -21.9, "course": 0.0},
        "goal": {"lat": 64.1, "lon": -21.5, "course": 0.0},
        "limits": {"max_curvature": 0.05},
    },  # 19 km east: too wide
    {
        "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
        "goal": {"x": 5.0, "y": 0.0, "heading": 0.0},
        "limits": {"max_curvature": 1.0},
    },  # a local pose
]


def _without_times(answer: dict) -> dict:
    return {k: v for k, v in answer.items() if k not in ("solve_time_ms", "index")}


def test_a_wgs84_batch_answers_each_item_as_plan_does(client):
    r = client.post("/plan/batch", json={"frame": "wgs84", "items": ITEMS, "samples": True})
    assert r.status_code == 200, r.text
    doc = r.json()
    assert doc["count"] == 4 and doc["errors"] == 2
    first, second, wide, local = doc["results"]
    for item, result in ((ITEMS[0], first), (ITEMS[1], second)):
        alone = client.post("/plan", json={**item, "frame": "wgs84"}).json()
        assert _without_times(result) == _without_times(alone)  # the same plane, the same numbers
        assert abs(result["samples"]["lat"][-1] - item["goal"]["lat"]) < 1e-9
    assert wide["code"] == "invalid_input" and wide["field"] in ("start", "goal") and "8985.3 m" in wide["message"]
    assert local["code"] == "invalid_input" and local["field"] == "start.lat"
    assert local["detail"][0]["loc"][:3] == ["body", "items", 3]


def test_without_samples_the_frame_is_still_stated(client):
    doc = client.post("/plan/batch", json={"frame": "wgs84", "items": ITEMS[:2]}).json()
    for result in doc["results"]:
        assert "samples" not in result and result["frame"]["name"] == "wgs84"
        assert result["frame"]["scale_error_bound"] < 1e-8
    centres = [tuple(r["frame"]["centre"].values()) for r in doc["results"]]
    assert centres[0] != centres[1]  # each item in its own plane


def test_an_item_frame_must_be_the_batch_frame(client):
    geo = {**ITEMS[0], "frame": "wgs84"}
    doc = client.post("/plan/batch", json={"items": [geo, ITEMS[3]]}).json()
    assert doc["results"][0]["code"] == "invalid_input" and doc["results"][0]["field"] == "frame"
    assert "word" in doc["results"][1]
    doc = client.post("/plan/batch", json={"frame": "wgs84", "items": [geo, {**ITEMS[3], "frame": "local"}]}).json()
    assert "word" in doc["results"][0] and doc["results"][1]["field"] == "frame"


def test_a_local_batch_is_answered_as_before(client):
    items = [ITEMS[3], {**ITEMS[3], "goal": {"x": 3.0, "y": 4.0, "heading": 1.0}}]
    plain = client.post("/plan/batch", json={"items": items}).json()
    explicit = client.post("/plan/batch", json={"items": items, "frame": "local"}).json()
    assert [_without_times(a) for a in plain["results"]] == [_without_times(a) for a in explicit["results"]]
    assert all("frame" not in a for a in plain["results"])
    many = client.post("/plan/batch", json={"frame": "wgs84", "items": [ITEMS[0]] * 300}).json()
    assert many["errors"] == 0 and len({r["length"] for r in many["results"]}) == 1
    assert np.isfinite([r["length"] for r in many["results"]]).all()


def test_the_columnar_answer_of_a_wgs84_batch_holds_the_list_answer(client):
    listed = client.post("/plan/batch", json={"frame": "wgs84", "items": ITEMS, "samples": True}).json()["results"]
    col = client.post(
        "/plan/batch", json={"frame": "wgs84", "items": ITEMS, "samples": True, "format": "columnar"}
    ).json()
    assert col["rows"]["index"] == [0, 1] and [e["index"] for e in col["errors"]] == [2, 3]
    assert col["errors"] == [listed[2], listed[3]]
    assert col["units"] == listed[0]["units"] and col["units"]["lat"] == "deg"
    for r, i in enumerate(col["rows"]["index"]):
        res = listed[i]
        assert col["rows"]["frame"][r] == res["frame"]
        assert col["rows"]["length"][r] == res["length"] and col["rows"]["word"][r] == res["word"]
        a, b = col["samples"]["offsets"][r], col["samples"]["offsets"][r + 1]
        for key in ("lat", "lon", "course", "x", "y", "heading"):
            assert col["samples"][key][a:b] == res["samples"][key]
