"""POST /plan with ``Accept: application/vnd.smoothpath.base64+json``: the sample and guidance columns as
base64 float64 strings, decoded here with the standard library alone (struct) and compared to the bit with
the JSON answer's numbers; everything else the same; errors stay JSON; and the negotiation."""

from __future__ import annotations

import base64
import json
import struct

import pytest

from smoothpath.service.base64_columns import MEDIA_TYPE, wants_base64
from smoothpath.service.binary_columns import MEDIA_TYPE as BINARY_MEDIA_TYPE

LOCAL = {
    "start": {"x": 10.0, "y": 0.0, "heading": 0.5},
    "goal": {"x": 0.0, "y": 10.0, "heading": 1.0},
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
    "sampling": {"count": 57},
}
BODIES = {
    "two poses": LOCAL,
    "via points, step": {**LOCAL, "waypoints": [{"x": 4.0, "y": 7.0}], "sampling": {"step": 0.37}},
    "ramp, default count": {
        **{k: v for k, v in LOCAL.items() if k != "sampling"},
        "shape": {"family": "ramp", "c": "auto"},
        "speed": 2.5,
    },
    "wgs84": {
        "frame": "wgs84",
        "start": {"lat": 47.3686, "lon": 8.5392, "course": 45.0},
        "goal": {"lat": 47.3712, "lon": 8.5468, "course": 120.0},
        "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
        "sampling": {"count": 64},
    },
}
GUIDANCE_COLUMNS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")


def _floats(text: str) -> list[float]:
    raw = base64.b64decode(text, validate=True)
    assert len(raw) % 8 == 0
    return list(struct.unpack(f"<{len(raw) // 8}d", raw))


def plain_and_packed(client, body: dict, media_type: str):
    """The JSON answer of POST /plan ``body`` (a dict) and its answer in ``media_type`` (the
    response), both 200 with their own content types."""
    plain = client.post("/plan", json=body)
    packed = client.post("/plan", json=body, headers={"Accept": media_type})
    assert plain.status_code == packed.status_code == 200, packed.text
    assert packed.headers["content-type"] == media_type
    assert plain.headers["content-type"] == "application/json"
    return plain.json(), packed


@pytest.mark.parametrize("name", list(BODIES))
def test_base64_columns_are_the_json_answer_s_numbers_to_the_bit(client, name):
    a, packed = plain_and_packed(client, BODIES[name], MEDIA_TYPE)
    b = json.loads(packed.content)
    assert b.pop("column_encoding") == "base64-float64le" and "column_encoding" not in a
    columns = set(a["samples"])
    assert {"s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel"} <= columns
    if name == "wgs84":
        assert {"lat", "lon", "course"} <= columns
    assert set(b["samples"]) == columns
    for key in columns:
        assert isinstance(b["samples"][key], str)
        assert _floats(b["samples"][key]) == a["samples"][key], key  # == on floats: to the bit
    for key in GUIDANCE_COLUMNS:
        assert _floats(b["guidance"][key]) == a["guidance"][key], key
    for key in ("speed", "duration", "cost"):
        assert b["guidance"][key] == a["guidance"][key]
    for key in set(a) - {"samples", "guidance", "solve_time_ms"}:
        assert b[key] == a[key], key


@pytest.mark.parametrize("media", [MEDIA_TYPE, BINARY_MEDIA_TYPE])
def test_errors_and_other_formats_are_unchanged(client, media):
    """For base64 and for binary columns alike (service/binary_columns.py)."""
    bad = client.post("/plan", json={**LOCAL, "limits": {"max_curvature": -1.0}}, headers={"Accept": media})
    assert bad.status_code == 422 and bad.headers["content-type"] == "application/json"
    assert bad.json()["field"] == "limits.max_curvature"
    # format=json asks for the JSON answer whatever Accept says; SVG and GeoJSON are what they were
    r = client.post("/plan", json=LOCAL, params={"format": "json"}, headers={"Accept": media})
    assert r.headers["content-type"] == "application/json" and isinstance(r.json()["samples"]["x"], list)
    r = client.post("/plan", json=LOCAL, params={"format": "geojson"}, headers={"Accept": media})
    assert r.headers["content-type"].startswith("application/geo+json")


def test_negotiation():
    assert wants_base64(MEDIA_TYPE)
    assert wants_base64(f"{MEDIA_TYPE}, application/json;q=0.9")
    assert wants_base64(f"application/json;q=0.5, {MEDIA_TYPE.upper()}")
    assert not wants_base64(None) and not wants_base64("") and not wants_base64("*/*")
    assert not wants_base64("application/json")
    assert not wants_base64(f"application/json, {MEDIA_TYPE}")  # a tie keeps JSON
    assert not wants_base64(f"{MEDIA_TYPE};q=0.4, */*;q=0.5")
    assert not wants_base64(f"{MEDIA_TYPE};q=0")
