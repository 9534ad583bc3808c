"""Plans far from the origin of the local frame: UTM-sized northings and the coordinate cap.

Far from the origin the spacing of doubles is coarse (9.3e-10 m at 7.5e6 m, a UTM northing; 1.2e-7
m at 1e9 m, the schema's cap), coarser than 1e-9 of a small vehicle's turning radius.  The checks
of an answer measure the path in the frame of its start, so a right path is answered there as
near the origin: /plan, /plan/batch, via points and obstacles alike.  Each goal and via point is
checked here by an independent re-integration of the returned segments from the start's heading
(tests/reference), against the goal's displacement from the start.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference.turns import integrate_segments

#: Goal and via points to 1e-9 of the scale (the larger of the turning radius and the path length).
RTOL = 1e-9


def _queries(seed: int, x0: float, y0: float, k: float, n: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x, y = x0 + rng.uniform(-1e3, 1e3), y0 + rng.uniform(-1e3, 1e3)
        d, a = rng.uniform(0.05, 20.0) / k, rng.uniform(-math.pi, math.pi)
        out.append(
            {
                "start": {"x": x, "y": y, "heading": float(rng.uniform(-math.pi, math.pi))},
                "goal": {"x": x + d * math.cos(a), "y": y + d * math.sin(a), "heading": float(rng.uniform(-3, 3))},
                "limits": {"max_curvature": k, "max_curvature_rate": k * k},
                "sampling": {"count": 2},
            }
        )
    return out


def _reaches(answer: dict, body: dict, point: dict, upto: float | None = None) -> float:
    """Distance (in units of the scale) from ``point`` to the path's pose at ``upto`` (its end by
    default), re-integrated from the origin with the start's heading."""
    s, k = body["start"], body["limits"]["max_curvature"]
    segments = answer["segments"] if upto is None else [g for g in answer["segments"] if g["s0"] < upto]
    dx, dy, _ = integrate_segments(segments, (0.0, 0.0, s["heading"]), answer["parameters"]["c"])
    scale = max(1.0 / k, answer["length"])
    return math.hypot(dx - (point["x"] - s["x"]), dy - (point["y"] - s["y"])) / scale


@pytest.mark.parametrize(("x0", "y0", "k"), [(5e5, 7.5e6, 10.0), (4e5, -9.99e8, 10.0), (9.99e8, 9.99e8, 1.0)])
def test_two_pose_plans_and_their_batch_far_from_the_origin(client, x0, y0, k):
    bodies = _queries(int(abs(y0)) % 1000 + int(k), x0, y0, k, 30)
    answers = []
    for body in bodies:
        r = client.post("/plan", json=body)
        assert r.status_code == 200, r.text
        a = r.json()
        scale = max(1.0 / k, a["length"])
        assert a["checks"]["end_position_error"] <= 1e-12 * scale and a["checks"]["within_limits"]
        assert _reaches(a, body, body["goal"]) <= RTOL
        answers.append(a)
    r = client.post("/plan/batch", json={"items": bodies})
    assert r.status_code == 200
    results = r.json()["results"]
    assert [res.get("code") for res in results] == [None] * len(bodies)
    for a, res in zip(answers, results):  # the batch's answers are /plan's (to 1e-12 relative)
        assert res["word"] == a["word"] and len(res["segments"]) == len(a["segments"])
        for g, h in zip(res["segments"], a["segments"]):
            assert g["kind"] == h["kind"]
            for key in ("s0", "length", "curvature_start", "curvature_end"):
                assert g[key] == pytest.approx(h[key], rel=1e-12, abs=1e-12 / k)
        assert res["checks"]["end_position_error"] <= 1e-12 * max(1.0 / k, res["length"])


def test_a_route_and_a_plan_among_obstacles_far_from_the_origin(client):
    x0, y0 = 9.99e8, -9.99e8
    body = {
        "start": {"x": x0, "y": y0, "heading": 0.3},
        "goal": {"x": x0 + 20.0, "y": y0, "heading": 0.3},
        "limits": {"max_curvature": 1.0},
        "waypoints": [{"x": x0 + 8.0, "y": y0 + 3.0}],
        "sampling": {"count": 2},
    }
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    a = r.json()
    assert max(a["checks"]["waypoint_errors"]) <= 1e-12 * max(1.0, a["length"])
    assert _reaches(a, body, body["goal"]) <= RTOL
    assert _reaches(a, body, body["waypoints"][0], a["waypoint_s"][0]) <= RTOL
    h = 1.0
    square = [[x0 + 10 - h, y0 + 2.5 - h], [x0 + 10 + h, y0 + 2.5 - h], [x0 + 10 + h, y0 + 2.5 + h]]
    square += [[x0 + 10 - h, y0 + 2.5 + h], square[0]]
    body = {k: v for k, v in body.items() if k != "waypoints"}
    body.update(obstacles=[{"type": "Polygon", "coordinates": [square]}], clearance=0.5)
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    a = r.json()
    assert a["checks"]["min_clearance"] >= 0.5
    assert _reaches(a, body, body["goal"]) <= RTOL
