"""POST /plan with via points: every via point crossed exactly, bounds met, 422s named."""

from __future__ import annotations

ROUTE = {
    "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "goal": {"x": 20.0, "y": 0.0, "heading": 0.0},
    "waypoints": [{"x": 5.0, "y": 4.0}, {"x": 10.0, "y": -3.0}, {"x": 15.0, "y": 2.0}],
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
}
TOL = 1e-9  # m at k_max = 1


def test_route_crosses_every_via_point(client):
    r = client.post("/plan", json=ROUTE)
    assert r.status_code == 200, r.text
    d = r.json()
    assert len(d["waypoint_s"]) == 3 and len(d["checks"]["waypoint_errors"]) == 3
    assert max(d["checks"]["waypoint_errors"]) <= TOL
    assert d["checks"]["end_position_error"] <= TOL
    assert d["checks"]["within_limits"] is True
    assert d["waypoint_s"] == sorted(d["waypoint_s"]) and 0 < d["waypoint_s"][0] < d["length"]
    assert d["length"] >= d["dubins"]["length"] - 1e-12
    assert len(d["dubins"]["waypoint_headings"]) == 3


def test_bad_waypoint_is_422_naming_it(client):
    body = dict(ROUTE, waypoints=[{"x": 5.0, "y": 4.0}, {"x": 1.0}])
    r = client.post("/plan", json=body)
    assert r.status_code == 422
    assert r.json()["message"].startswith("waypoints.1.y")


def test_too_many_waypoints_is_422(client):
    body = dict(ROUTE, waypoints=[{"x": float(i), "y": 0.0} for i in range(1001)])
    r = client.post("/plan", json=body)
    assert r.status_code == 422
    assert r.json()["message"].startswith("waypoints")
