"""The ramp family through the API: /plan (two poses, via points), /plan/batch, /profile, SVG.

A ramp segment must be enough for a client to re-integrate it: the end pose is re-integrated
here from the answer's segments alone with the documented formula (k' = S beta(u/r) near each
end, S in between, beta the paper's bump), by scipy.integrate.quad, no core code.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

pytestmark = pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")

POS_TOL = 1e-9  # m, at k_max = 1
CLIENT_TOL = 1e-8  # m: the client's own quad re-integration of the segments
START = {"x": 0.0, "y": 0.0, "heading": 0.0}
LIMITS_RHO = {"max_curvature": 1.0, "max_curvature_rate": 1.0, "max_curvature_accel": 10.0}
LIMITS_CLOTHOID = {"max_curvature": 1.0, "max_curvature_rate": 1.0}
RAMP = {"family": "ramp", "c": "auto"}


def _beta(x, c):
    x = min(max(x, 0.0), 1.0)
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return 0.5 * (math.tanh(c * math.tan(math.pi * x - 0.5 * math.pi)) + 1.0)


def _segment_curvature(seg):
    """k(u) of one answered segment, from its fields alone (the documented formulas)."""
    k0, k1, L, kind = seg["curvature_start"], seg["curvature_end"], seg["length"], seg["kind"]
    if kind in ("line", "arc"):
        return lambda u: k0
    assert kind == "ramp"
    r, c = seg["ramp_length"], seg["c"]
    S = (k1 - k0) / (L - r)

    def rate(u):
        t = min(u, L - u)
        return S * _beta(t / r, c) if t < r else S

    def k(u):
        pts = [p for p in (r, L - r) if 0.0 < p < u]
        return k0 + quad(rate, 0.0, u, points=pts or None, epsabs=1e-14, epsrel=1e-14, limit=200)[0]

    return k


def _client_end_pose(segments, start):
    """Re-integrate the answer's segments with quad (heading by quad of k, position by quad of it)."""
    x, y, th = start["x"], start["y"], start["heading"]
    for seg in segments:
        L = seg["length"]
        k = _segment_curvature(seg)
        if seg["kind"] in ("line", "arc"):
            k0 = seg["curvature_start"]
            phi = lambda u, th=th, k0=k0: th + k0 * u  # noqa: E731
        else:  # the heading by quad of k, from 40 stations
            grid = np.linspace(0.0, L, 41)
            head = [0.0]
            for a, b in zip(grid[:-1], grid[1:]):
                head.append(head[-1] + quad(k, a, b, epsabs=1e-14, epsrel=1e-14, limit=100)[0])

            def phi(u, th=th, grid=grid, head=head, k=k):
                i = min(int(u / (grid[1] - grid[0])), len(grid) - 2)
                return th + head[i] + quad(k, grid[i], u, epsabs=1e-14, epsrel=1e-14, limit=100)[0]

        pts = [p for p in (seg.get("ramp_length", 0.0), L - seg.get("ramp_length", 0.0)) if 0.0 < p < L] or None
        x += quad(lambda u, phi=phi: math.cos(phi(u)), 0.0, L, points=pts, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        y += quad(lambda u, phi=phi: math.sin(phi(u)), 0.0, L, points=pts, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        th = phi(L)
    return x, y, th


def test_plan_with_the_ramp_hits_the_goal_and_its_segments_reintegrate(client):
    goal = {"x": 6.0, "y": 2.5, "heading": 1.2}
    r = client.post(
        "/plan", json={"start": START, "goal": goal, "limits": LIMITS_RHO, "shape": RAMP, "sampling": {"count": 400}}
    )
    assert r.status_code == 200, r.text
    d = r.json()
    par = d["parameters"]
    assert par["family"] == "ramp" and par["curvature_accel_bounded"] is True
    assert par["ramp_length"] == pytest.approx(0.140663, abs=1e-6)
    assert par["transition_length"] == pytest.approx(1.140663, abs=1e-6)
    assert d["checks"]["within_limits"] is True and d["checks"]["end_position_error"] <= POS_TOL
    assert d["checks"]["max_abs_curvature_accel"] <= 10.0
    kinds = {g["kind"] for g in d["segments"]}
    assert "ramp" in kinds and "transition" not in kinds
    for g in d["segments"]:
        assert ("ramp_length" in g) == (g["kind"] == "ramp")
        if g["kind"] == "ramp":
            assert 0.0 < g["ramp_length"] <= 0.5 * g["length"] * (1 + 1e-15)
    x, y, th = _client_end_pose(d["segments"], START)
    assert abs(x - goal["x"]) < CLIENT_TOL and abs(y - goal["y"]) < CLIENT_TOL
    assert abs(math.remainder(th - goal["heading"], 2 * math.pi)) < CLIENT_TOL
    smp = d["samples"]
    assert max(abs(v) for v in smp["curvature_accel"]) <= 10.0 * (1 + 1e-9)
    assert max(abs(v) for v in smp["curvature_rate"]) <= 1.0 * (1 + 1e-9)


def test_without_an_acceleration_bound_the_answer_says_it_is_unbounded(client):
    r = client.post(
        "/plan",
        json={
            "start": START,
            "goal": {"x": 4.0, "y": -3.0, "heading": -2.0},
            "limits": LIMITS_CLOTHOID,
            "shape": RAMP,
            "sampling": {"count": 50},
        },
    )
    assert r.status_code == 200
    assert "Infinity" not in r.text and "NaN" not in r.text
    d = json.loads(r.text)
    par = d["parameters"]
    assert par["max_curvature_accel"] is None and par["curvature_accel_bounded"] is False
    assert par["ramp_length"] == 0.0
    assert d["checks"]["max_abs_curvature_accel"] is None and d["checks"]["within_limits"] is True
    assert all(g["ramp_length"] == 0.0 for g in d["segments"] if g["kind"] == "ramp")
    x, y, th = _client_end_pose(d["segments"], START)
    assert abs(x - 4.0) < CLIENT_TOL and abs(y + 3.0) < CLIENT_TOL


def test_bump_answers_keep_their_fields(client):
    body = {"start": START, "goal": {"x": 6.0, "y": 2.5, "heading": 1.2}, "limits": LIMITS_RHO}
    default = client.post("/plan", json=body).json()
    explicit = client.post("/plan", json=dict(body, shape={"family": "bump", "c": "auto"})).json()
    assert set(default["parameters"]) == {
        "c",
        "transition_length",
        "max_curvature",
        "max_curvature_rate",
        "max_curvature_accel",
    }
    assert all("ramp_length" not in g and g["kind"] in ("line", "arc", "transition") for g in default["segments"])
    for key in ("word", "length", "segments", "parameters"):
        assert default[key] == explicit[key]
    ramp = client.post("/plan", json=dict(body, shape=RAMP)).json()
    assert ramp["length"] < default["length"]


def test_routes_through_via_points_with_the_ramp(client):
    body = {
        "start": START,
        "goal": {"x": 10.0, "y": 0.0, "heading": 0.0},
        "waypoints": [{"x": 4.0, "y": 3.0}],
        "limits": LIMITS_RHO,
        "shape": RAMP,
        "sampling": {"count": 20},
    }
    d = client.post("/plan", json=body).json()
    assert d["checks"]["within_limits"] is True
    assert max(d["checks"]["waypoint_errors"]) <= POS_TOL and d["checks"]["end_position_error"] <= POS_TOL
    assert {g["kind"] for g in d["segments"]} <= {"line", "arc", "ramp"}


def test_batch_groups_by_family_and_answers_as_plan_does(client):
    items = []
    for h in (0.3, 2.0):
        for shape in ({"family": "bump"}, RAMP, {"family": "ramp", "c": 1.0}):
            items.append(
                {"start": START, "goal": {"x": 5.0, "y": 3.0, "heading": h}, "limits": LIMITS_RHO, "shape": shape}
            )
    r = client.post("/plan/batch", json={"items": items})
    assert r.status_code == 200 and r.json()["errors"] == 0
    for item, res in zip(items, r.json()["results"]):
        alone = client.post("/plan", json=item).json()
        assert res["word"] == alone["word"] and res["length"] == pytest.approx(alone["length"], abs=1e-12)
        assert res["segments"] == alone["segments"] and res["parameters"] == alone["parameters"]


@pytest.mark.parametrize("samples", [False, True])
def test_the_columnar_answer_of_a_batch_with_ramps_holds_the_list_answer(client, samples):
    items = []
    for h in (0.3, 2.0, -1.0):
        for limits in (LIMITS_RHO, LIMITS_CLOTHOID):
            for shape in ({"c": "auto"}, RAMP):
                items.append(
                    {
                        "start": START,
                        "goal": {"x": 4.0, "y": -2.0, "heading": h},
                        "limits": limits,
                        "shape": shape,
                        "sampling": {"count": 9},
                    }
                )
    items.append({"start": START, "goal": START, "limits": {"max_curvature": 0}, "shape": RAMP})
    listed = client.post("/plan/batch", json={"items": items, "samples": samples}).json()["results"]
    col = client.post("/plan/batch", json={"items": items, "samples": samples, "format": "columnar"}).json()
    assert [e["index"] for e in col["errors"]] == [len(items) - 1] and col["errors"][0] == listed[-1]
    rows, seg = col["rows"], col["segments"]
    assert rows["index"] == list(range(len(items) - 1))
    assert set(rows["family"]) == {"bump", "ramp"}
    for r, i in enumerate(rows["index"]):
        res = listed[i]
        assert rows["word"][r] == res["word"] and rows["length"][r] == res["length"]
        params = res["parameters"]
        for key in ("c", "transition_length", "max_curvature", "max_curvature_rate", "max_curvature_accel"):
            assert rows[key][r] == params[key]
        assert rows["family"][r] == params.get("family", "bump")
        assert rows["ramp_length"][r] == params.get("ramp_length")
        assert rows["curvature_accel_bounded"][r] == params.get("curvature_accel_bounded")
        for key, value in res["checks"].items():
            if key != "waypoint_errors":
                assert rows[key][r] == value
        a, b = seg["offsets"][r], seg["offsets"][r + 1]
        assert [
            {k: seg[k][j] for k in ("kind", "s0", "length", "curvature_start", "curvature_end")} for j in range(a, b)
        ] == [{k: g[k] for k in ("kind", "s0", "length", "curvature_start", "curvature_end")} for g in res["segments"]]
        assert seg["ramp_length"][a:b] == [g.get("ramp_length") for g in res["segments"]]
        if samples:
            a, b = col["samples"]["offsets"][r], col["samples"]["offsets"][r + 1]
            for key, value in res["samples"].items():
                assert col["samples"][key][a:b] == value
            for key in ("t", "turn_rate", "lateral_accel", "lateral_jerk"):
                assert col["guidance"][key][a:b] == res["guidance"][key]
            assert col["guidance"]["speed"][r] == res["guidance"]["speed"]


def test_profile_of_the_ramp(client):
    r = client.post("/profile", json={"limits": LIMITS_RHO, "shape": RAMP, "kind": "rise", "sampling": {"count": 2001}})
    assert r.status_code == 200, r.text
    d = r.json()
    p = d["parameters"]
    assert (
        p["family"] == "ramp"
        and p["a"] is None
        and p["d"] is None
        and p["ramp_length"] == pytest.approx(0.140663, abs=1e-6)
    )
    assert (
        d["maxima"]["curvature_accel"] == pytest.approx(10.0, rel=1e-9)
        and d["maxima"]["curvature_accel_bounded"] is True
    )
    assert d["end_pose"]["heading"] == pytest.approx(0.5 * p["transition_length"], rel=1e-14)
    acc = np.array(d["samples"]["curvature_accel"])
    assert acc.max() == pytest.approx(10.0, rel=1e-3) and acc.min() == pytest.approx(-10.0, rel=1e-3)
    rate = np.array(d["samples"]["curvature_rate"])
    assert rate.max() == pytest.approx(1.0, rel=1e-9) and np.sum(np.abs(rate - 1.0) < 1e-9) > 1000  # the plateau
    clothoid = client.post(
        "/profile", json={"limits": LIMITS_CLOTHOID, "shape": RAMP, "kind": "turn", "turn_angle": -1.0}
    ).json()
    assert clothoid["maxima"]["curvature_accel"] is None and clothoid["maxima"]["curvature_accel_bounded"] is False
    bad = client.post("/profile", json={"paper": {"a": 0.5, "b": 0.5, "c": 1.0, "d": 3.0, "f": 1.5}, "shape": RAMP})
    assert bad.status_code == 422 and bad.json()["field"] == "shape.family"
    unknown = client.post("/plan", json={"start": START, "goal": START, "limits": LIMITS_RHO, "shape": {"family": "x"}})
    assert unknown.status_code == 422 and unknown.json()["field"] == "shape.family"


def test_svg_caption_names_the_ramp(client):
    r = client.post(
        "/plan?format=svg",
        json={"start": START, "goal": {"x": 5.0, "y": 3.0, "heading": 1.0}, "limits": LIMITS_CLOTHOID, "shape": RAMP},
    )
    assert r.status_code == 200 and r.headers["content-type"].startswith("image/svg+xml")
    assert "unbounded (clothoid transitions)" in r.text and "ramp (r 0 m)" in r.text
