"""POST /plan contract tests through the ASGI app (httpx transport via TestClient)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

POS_TOL = 1e-9  # m, at k_max = 1
FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
}


def _post(client, body):
    return client.post("/plan", json=body)


def test_figure_13_answer(client):
    r = _post(client, FIG13)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["word"] == "LSR"
    assert abs(d["length"] - 16.678) < 5e-4
    assert d["dubins"] == {"word": "LSR", "length": pytest.approx(15.516042, abs=1e-5), "waypoint_headings": []}
    assert d["parameters"]["c"] == 1.0 and d["parameters"]["transition_length"] == 1.0
    assert d["checks"]["end_position_error"] <= POS_TOL
    assert d["checks"]["end_heading_error"] <= 1e-9
    assert d["checks"]["within_limits"] is True
    assert [t["direction"] for t in d["turns"]] == ["L", "R"]
    assert abs(d["turns"][0]["angle"] / math.pi - 0.662) < 5e-4


def test_samples_start_and_end_at_the_poses(client):
    d = _post(client, dict(FIG13, sampling={"count": 57})).json()
    s = d["samples"]
    assert {len(v) for v in s.values()} == {57}
    assert s["s"][0] == 0.0 and s["s"][-1] == pytest.approx(d["length"], abs=1e-12)
    assert (s["x"][0], s["y"][0], s["heading"][0]) == (10.0, 0.0, pytest.approx(math.radians(30)))
    assert abs(s["x"][-1] - 0.0) < POS_TOL and abs(s["y"][-1] - 10.0) < POS_TOL
    assert abs(math.remainder(s["heading"][-1] - math.radians(60), 2 * math.pi)) < 1e-9
    assert s["curvature"][0] == 0.0 and s["curvature"][-1] == 0.0


def test_segments_rebuild_the_length(client):
    d = _post(client, FIG13).json()
    segs = d["segments"]
    assert segs[0]["s0"] == 0.0
    for a, b in zip(segs, segs[1:]):
        assert b["s0"] == pytest.approx(a["s0"] + a["length"], abs=1e-12)
        assert a["curvature_end"] == b["curvature_start"]
    assert segs[-1]["s0"] + segs[-1]["length"] == pytest.approx(d["length"], abs=1e-12)
    assert all((g["c"] is None) == (g["kind"] != "transition") for g in segs)


def test_guidance_law_and_comfort_speed(client):
    body = dict(FIG13, speed=3.0, sampling={"count": 101})
    d = _post(client, body).json()
    g, s = d["guidance"], d["samples"]
    assert g["speed"] == 3.0
    np.testing.assert_allclose(g["t"], np.array(s["s"]) / 3.0, rtol=1e-12)
    np.testing.assert_allclose(g["lateral_accel"], 9.0 * np.array(s["curvature"]), rtol=1e-12)
    np.testing.assert_allclose(g["lateral_jerk"], 27.0 * np.array(s["curvature_rate"]), rtol=1e-12)
    assert g["duration"] == pytest.approx(d["length"] / 3.0)
    slow = _post(client, dict(body, comfort={"max_lateral_accel": 1.0, "max_lateral_jerk": 0.5})).json()
    v = slow["guidance"]["speed"]
    assert v < 3.0
    assert max(abs(a) for a in slow["guidance"]["lateral_accel"]) <= 1.0 + 1e-9
    assert max(abs(j) for j in slow["guidance"]["lateral_jerk"]) <= 0.5 + 1e-9
    # exactly one of the two comfort limits binds
    binds = [v**2 * slow["checks"]["max_abs_curvature"], v**3 * slow["checks"]["max_abs_curvature_rate"] / 0.5]
    assert min(abs(binds[0] - 1.0), abs(binds[1] - 1.0)) < 1e-9


@pytest.mark.parametrize("goal", [(0, 0, 0), (0, 0, math.pi), (-1, 0, 0), (0.2, 0.1, 3.0)])
def test_awkward_poses_answer_200(client, goal):
    body = {
        "start": {"x": 0, "y": 0, "heading": 0},
        "goal": {"x": goal[0], "y": goal[1], "heading": goal[2]},
        "limits": {"max_curvature": 2.0, "max_curvature_rate": 1.0, "max_curvature_accel": 3.0},
    }
    r = _post(client, body)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["checks"]["end_position_error"] <= POS_TOL
    assert d["checks"]["within_limits"] is True
    assert d["length"] >= d["dubins"]["length"] - 1e-12
    if goal == (0, 0, 0):
        assert d["length"] == 0.0 and len(d["samples"]["s"]) == 1


def test_words_restriction(client):
    d = _post(client, dict(FIG13, words=["RSR"])).json()
    assert d["word"] == "RSR"


def test_response_is_strict_json(client):
    r = _post(client, dict(FIG13, sampling={"step": 0.05}))
    text = r.text
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-finite {c}"))


BAD = [
    ({"goal": FIG13["goal"], "limits": FIG13["limits"]}, "start"),
    (dict(FIG13, limits={"max_curvature": -1}), "limits.max_curvature"),
    (dict(FIG13, limits={"max_curvature": 1, "max_curvature_rate": 0}), "limits.max_curvature_rate"),
    (dict(FIG13, start={"x": 1e300, "y": 0, "heading": 0}), "start.x"),
    (dict(FIG13, goal={"x": 0, "y": 0}), "goal.heading"),
    (dict(FIG13, speed=0), "speed"),
    (dict(FIG13, speed=-3), "speed"),
    (dict(FIG13, sampling={"count": 10**7}), "sampling.count"),
    (dict(FIG13, sampling={"step": 1e-9}), "sampling.step"),
    (dict(FIG13, sampling={"step": 1.0, "count": 3}), "sampling"),
    (dict(FIG13, words=["LSL", "LSL"]), "words"),
    (dict(FIG13, words=["XYZ"]), "words.0"),
    (dict(FIG13, shape={"c": 100}), "shape.c"),
    (dict(FIG13, comfort={"max_lateral_accel": 0}), "comfort.max_lateral_accel"),
    (dict(FIG13, colour="red"), "colour"),
    # found by make fuzz: a subnormal speed made the travel time overflow (was a 500 internal_error)
    (dict(FIG13, speed=5e-324), "speed"),
    (
        {
            "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
            "goal": {"x": 0.0, "y": 0.0, "heading": -37595.30596569041},
            "limits": {"max_curvature": 8214661.9893916845},
            "shape": {},
            "speed": 5e-324,
        },
        "speed",
    ),
    (dict(FIG13, limits={"max_curvature": 1e-300}), "limits.max_curvature"),
    (dict(FIG13, limits={"max_curvature": 1, "max_curvature_rate": 1e-300}), "limits.max_curvature_rate"),
    # a full transition longer than 50 turning radii (was a 19 s, 8.5 GB near /plan at 1e-4)
    (
        dict(FIG13, goal=FIG13["start"], limits={"max_curvature": 1, "max_curvature_rate": 1e-4}),
        "limits.max_curvature_rate",
    ),
    (
        dict(FIG13, limits={"max_curvature": 2, "max_curvature_rate": 4, "max_curvature_accel": 1e-3}),
        "limits.max_curvature_accel",
    ),
    (dict(FIG13, goal={"x": 9e8, "y": 0, "heading": 0}, limits={"max_curvature": 100.0}), "goal"),
]


@pytest.mark.parametrize("body,field", BAD, ids=[f for _, f in BAD])
def test_bad_input_is_422_naming_the_field(client, body, field):
    r = _post(client, body)
    assert r.status_code == 422, r.text
    d = r.json()
    assert d["code"] == ("limit_exceeded" if field in ("sampling.count", "sampling.step") else "invalid_input")
    assert d["message"].startswith(field), d["message"]
    assert d["field"] == field


@pytest.mark.parametrize(
    "raw",
    [
        '{"start": {"x": NaN, "y": 0, "heading": 0}}',
        '{"start": ',
        "[]",
        '{"start": {"x": Infinity, "y": 0, "heading": 0}}',
    ],
)
def test_malformed_or_non_finite_json_is_422(client, raw):
    r = client.post("/plan", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["code"] == "invalid_input"
