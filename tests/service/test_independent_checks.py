"""POST /plan at seeded random requests, checked independently of core (tests/reference).

* Exactness (reference/reintegrate.py): both transition families, with and without rate and
  acceleration bounds, c "auto" or given, k_max over two decades, poses near, far, straight
  ahead, at the start itself and a hair away, some through via points: every answer reaches the
  goal to 1e-9 of the scale and its via points likewise, and keeps its bounds, by the documented
  laws integrated on fine grids.
* Clearance (reference/clearance.py): boxes, convex and star-shaped polygons, a keep-in square,
  clearances of 0 to 2 m, via points: every path keeps the clearance along its whole length (its
  re-integrated chords, by shapely's distances), its certified ``min_clearance`` is sound; a
  request the service cannot serve is a 422 ``no_path`` naming what blocked it.

Each check is also shown to fail on an answer made slightly wrong.  ``make verify`` runs the same
checks on thousands of requests and hundreds of worlds.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from reference.clearance import check_clearance, random_world_case
from reference.reintegrate import check_answer, path_points, random_case

CASES = 60
WORLDS = 16


def _answered(client, draw, n: int, seed: int) -> list:
    """(body, status, answer) of ``n`` requests drawn by ``draw(rng)`` (None: draw again)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        body = draw(rng)
        if body is not None:
            r = client.post("/plan", json=body)
            out.append((body, r.status_code, r.json()))
    return out


@pytest.fixture(scope="module")
def answered(client):
    return _answered(client, random_case, CASES, 20261221)


@pytest.fixture(scope="module")
def worlds(client):
    return _answered(client, random_world_case, WORLDS, 20261222)


def test_random_tunings_and_poses_are_exact_and_within_bounds(answered):
    planned = 0
    for body, status, answer in answered:
        if status == 200:
            planned += 1
            assert check_answer(body, answer) == [], body
        else:  # only a tuning past the documented bound (a transition over 50 turning radii)
            assert status == 422 and answer["field"] == "limits.max_curvature_rate", (body, answer)
    assert planned >= CASES - 3
    families = {body["shape"]["family"] for body, status, _ in answered if status == 200}
    assert families == {"bump", "ramp"}
    assert any(body.get("waypoints") for body, status, _ in answered if status == 200)


@pytest.mark.parametrize(
    "edit",
    [
        lambda a: a["segments"][0].__setitem__("length", a["segments"][0]["length"] * (1 + 1e-7)),
        lambda a: a["segments"][-1].__setitem__("curvature_start", a["segments"][-1]["curvature_start"] + 1e-6),
        lambda a: next(s for s in a["segments"] if s["kind"] in ("transition", "ramp")).__setitem__("c", 1.3),
    ],
    ids=["a length", "a curvature", "a shape"],
)
def test_the_check_sees_a_path_that_is_slightly_wrong(answered, edit):
    # the first planned answer with a transition and a second segment, altered: the check must fail
    body, _, answer = next(
        (b, s, a)
        for b, s, a in answered
        if s == 200
        and len(a["segments"]) > 1
        and any(g["kind"] in ("transition", "ramp") for g in a["segments"])
        and not b.get("waypoints")
    )
    assert check_answer(body, answer) == []
    wrong = copy.deepcopy(answer)
    edit(wrong)
    assert check_answer(body, wrong) != []


def test_random_worlds_are_kept_clear(worlds):
    planned = 0
    for body, status, answer in worlds:
        if status == 200:
            planned += 1
            assert check_clearance(body, answer) == [], body
        else:
            assert status == 422 and answer["code"] == "no_path", answer
            assert answer["field"] and answer["field"].startswith(("obstacles", "keep_in")), answer
    assert planned >= WORLDS - 3
    assert any(body.get("keep_in") for body, status, _ in worlds if status == 200)


def _first_routed(worlds):
    return next((b, a) for b, s, a in worlds if s == 200 and a["avoidance"]["method"] != "free")


def test_the_check_sees_an_obstacle_on_the_path(worlds):
    body, answer = _first_routed(worlds)
    assert check_clearance(body, answer) == []
    wrong = copy.deepcopy(body)
    seg = answer["segments"][len(answer["segments"]) // 2]  # a box around the start of a middle segment
    x, y = _point_at(body, answer, seg["s0"])
    ring = [[x - 0.1, y - 0.1], [x + 0.1, y - 0.1], [x + 0.1, y + 0.1], [x - 0.1, y + 0.1], [x - 0.1, y - 0.1]]
    wrong["obstacles"].append({"type": "Polygon", "coordinates": [ring]})
    assert check_clearance(wrong, answer) != []


def test_the_check_sees_an_unsound_certificate(worlds):
    body, answer = _first_routed(worlds)
    wrong = copy.deepcopy(answer)
    wrong["checks"]["min_clearance"] += 1.0
    assert any("exceeds" in p for p in check_clearance(body, wrong))


def _point_at(body, answer, s):
    st = body["start"]
    x, y, _ = path_points((st["x"], st["y"], st["heading"]), answer["segments"])
    d = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    i = int(np.searchsorted(d, s))
    return float(x[i]), float(y[i])


#: A start 3 m from the sharp tip of a star-shaped obstacle, with a 2 m clearance: the tip's mitred
#: corner grown by the clearance and the turning margin reaches past the start, which once made the
#: planner answer that "not even a point could pass" (a random world of make verify).
SPIKE_WORLD = {
    "start": {"x": 0.12935434935314305, "y": -5.876757455064258, "heading": -1.332129375498853},
    "goal": {"x": -17.704580330169417, "y": -14.615589012061681, "heading": -2.4743984926909346},
    "limits": {"max_curvature": 0.5, "max_curvature_rate": 1.0},
    "clearance": 2.0,
    "obstacles": [
        {
            "type": "Polygon",
            "coordinates": [
                [
                    [-9.1555802796278, -11.028257511086823],
                    [-9.1555802796278, -4.380638988763009],
                    [-10.545349571131007, -4.380638988763009],
                    [-10.545349571131007, -11.028257511086823],
                    [-9.1555802796278, -11.028257511086823],
                ]
            ],
        },
        {
            "type": "Polygon",
            "coordinates": [
                [
                    [-3.7579139255059384, 0.669194231245972],
                    [-4.923295363993586, 2.2837578912774634],
                    [-5.933491521516331, -1.1333283197357282],
                    [-5.928121248362177, -1.9355530665417506],
                    [-5.613132758610972, -2.0665439465972697],
                    [-4.504125406968915, -2.74655150798148],
                    [-3.400827141594858, -2.9269477194045503],
                    [-2.311638995736981, -3.744185969324295],
                    [-3.1603823119869716, -2.330123587785855],
                    [-0.8862633818807373, -3.0301081976921886],
                    [-3.7579139255059384, 0.669194231245972],
                ]
            ],
        },
    ],
    "sampling": {"count": 2},
}


def test_a_sharp_corner_grown_past_the_start_does_not_close_the_way(client):
    r = client.post("/plan", json=SPIKE_WORLD)
    assert r.status_code == 200, r.json()
    assert r.json()["avoidance"]["method"] == "route"
    assert check_clearance(SPIKE_WORLD, r.json()) == []
