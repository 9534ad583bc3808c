"""Near poses against the independent reference (tests/reference): no answer of POST /plan, of
POST /plan/batch or of a route's near legs is longer than the reference's best CSC or zero-junction
CCC path by more than REL_TOL, and every answer reaches its goal by the reference's own quadrature.

3000 seeded near pairs (positions in [-3, 3]^2 m, any headings) at the six tunings of
reference.compare.TUNINGS (the rate bound alone, rate and acceleration, the acceleration alone;
c = 1 and "auto"); ``make verify`` runs the same comparison on 24 000 (bench/verify.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference.compare import REL_TOL, TUNINGS, Reference, longer_than_reference, near_pairs
from reference.turns import integrate_segments

from smoothpath.core.shapes.tuning import Limits, tune

PAIRS_PER_TUNING = 500  # 3000 in all
SEED = 18_000
POS_TOL = 1e-9  # m at k_max = 1: the goal reached
HEAD_TOL = 1e-9  # rad
_REFERENCES: dict = {}


def _limits(rate, accel) -> dict:
    out = {"max_curvature": 1.0}
    if rate is not None:
        out["max_curvature_rate"] = rate
    if accel is not None:
        out["max_curvature_accel"] = accel
    return out


def _reference(rate, accel, c) -> Reference:
    key = (rate, accel, c)
    if key not in _REFERENCES:
        _REFERENCES[key] = Reference(tune(Limits(1.0, rate, accel), c))
    return _REFERENCES[key]


def _pose(row) -> dict:
    return {"x": float(row[0]), "y": float(row[1]), "heading": float(row[2])}


def _body(start, goal, rate, accel, c, **extra) -> dict:
    return {
        "start": _pose(start),
        "goal": _pose(goal),
        "limits": _limits(rate, accel),
        "shape": {"c": c},
        "sampling": {"count": 2},
        **extra,
    }


@pytest.fixture(scope="module")
def plans(client):
    """Per tuning: (starts, goals, the /plan answers, the /plan/batch answers, the reference's best
    below the longer of the two answers (m, inf where it has none as short))."""
    out = {}
    for k, tuning in enumerate(TUNINGS):
        starts, goals = near_pairs(SEED + k, PAIRS_PER_TUNING)
        items = [_body(s, g, *tuning) for s, g in zip(starts, goals)]
        answers = []
        for item in items:
            r = client.post("/plan", json=item)
            assert r.status_code == 200, r.text
            answers.append(r.json())
        r = client.post("/plan/batch", json={"items": items})
        assert r.status_code == 200, r.text
        batch = r.json()["results"]
        assert [x["index"] for x in batch] == list(range(len(items))) and all("length" in x for x in batch)
        longer = np.maximum([a["length"] for a in answers], [x["length"] for x in batch])
        best, _, _ = _reference(*tuning).best(starts, goals, budget=longer / (1.0 + REL_TOL))
        out[tuning] = (starts, goals, answers, batch, best)
    return out


def _assert_no_longer(starts, goals, lengths, best, what: str) -> None:
    bad = np.flatnonzero(lengths > best * (1.0 + REL_TOL))
    assert bad.size == 0, (
        f"{what}: {bad.size} of {len(lengths)} answers longer than the reference, "
        f"e.g. {[(starts[i].tolist(), goals[i].tolist(), lengths[i], best[i]) for i in bad[:3]]}"
    )


@pytest.mark.parametrize("tuning", TUNINGS, ids=str)
def test_plan_is_never_longer_than_the_reference(plans, tuning):
    starts, goals, answers, _, best = plans[tuning]
    _assert_no_longer(starts, goals, np.array([a["length"] for a in answers]), best, f"/plan {tuning}")


@pytest.mark.parametrize("tuning", TUNINGS, ids=str)
def test_plan_reaches_the_goal_by_the_references_own_quadrature(plans, tuning):
    starts, goals, answers, _, _ = plans[tuning]
    c = answers[0]["parameters"]["c"]
    for s, g, a in zip(starts, goals, answers):
        x, y, th = integrate_segments(a["segments"], s, c)
        assert math.hypot(x - g[0], y - g[1]) <= POS_TOL, (s.tolist(), g.tolist(), a["word"])
        assert abs(math.remainder(th - g[2], 2.0 * math.pi)) <= HEAD_TOL
        assert a["checks"]["within_limits"] is True
        assert a["length"] == pytest.approx(sum(seg["length"] for seg in a["segments"]), rel=1e-12)


@pytest.mark.parametrize("tuning", TUNINGS, ids=str)
def test_plan_batch_is_never_longer_than_the_reference(plans, tuning):
    """/plan/batch shares the near solver (core.planners.near, all the batch's near queries at once)."""
    starts, goals, answers, batch, best = plans[tuning]
    lengths = np.array([x["length"] for x in batch])
    np.testing.assert_allclose(lengths, [a["length"] for a in answers], rtol=1e-12, atol=0)
    _assert_no_longer(starts, goals, lengths, best, f"/plan/batch {tuning}")


def _zero_curvature_legs(answer, start, c):
    """(leg start poses, leg end poses, leg lengths) of a route crossing its via points at zero
    curvature (from its segments, re-integrated by the reference), or None if one is crossed in
    a turn (a mid-turn route: its legs are no two-pose problems)."""
    segs = answer["segments"]
    cuts = answer["waypoint_s"]
    poses, lengths, s0 = [tuple(start)], [], 0.0
    for s in cuts + [answer["length"]]:
        before = [g for g in segs if g["s0"] < s - 1e-12]
        if before and abs(before[-1]["s0"] + before[-1]["length"] - s) > 1e-9:
            return None  # the via point is inside a segment
        if s < answer["length"] and before and (before[-1]["curvature_end"] != 0.0):
            return None
        poses.append(integrate_segments(before, start, c))
        lengths.append(s - s0)
        s0 = s
    return np.array(poses[:-1]), np.array(poses[1:]), np.array(lengths)


@pytest.mark.parametrize("tuning", TUNINGS, ids=str)
def test_route_legs_are_never_longer_than_the_reference(client, tuning):
    """Routes through two via points near each other and the poses (the legs are near two-pose
    problems): where the via points are crossed at zero curvature, each leg, between the poses
    the route's re-integrated segments give it, is no longer than the reference's best."""
    k = TUNINGS.index(tuning)
    rng = np.random.default_rng(SEED + 100 + k)
    starts, goals, lengths, checked = [], [], [], 0
    for _ in range(5):
        start = np.array([*rng.uniform(-3.0, 3.0, 2), rng.uniform(-math.pi, math.pi)])
        goal = np.array([*rng.uniform(-3.0, 3.0, 2), rng.uniform(-math.pi, math.pi)])
        vias = [{"x": float(x), "y": float(y)} for x, y in rng.uniform(-3.0, 3.0, (2, 2))]
        r = client.post("/plan", json=_body(start, goal, *tuning, waypoints=vias))
        assert r.status_code == 200, r.text
        a = r.json()
        assert max(a["checks"]["waypoint_errors"]) <= POS_TOL and a["checks"]["end_position_error"] <= POS_TOL
        legs = _zero_curvature_legs(a, start, a["parameters"]["c"])
        if legs is None:
            continue
        checked += 1
        starts.append(legs[0])
        goals.append(legs[1])
        lengths.append(legs[2])
    assert checked >= 3, "most of these routes cross their via points at zero curvature"
    starts, goals, lengths = np.concatenate(starts), np.concatenate(goals), np.concatenate(lengths)
    bad, best = longer_than_reference(_reference(*tuning), starts, goals, lengths)
    _assert_no_longer(starts, goals, lengths, best, f"route legs {tuning}")


# -- the two cases of issue 18 (limits 1, 1, 2 and c = 1) ------------------------------------
ISSUE = {
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0, "max_curvature_accel": 2.0},
    "shape": {"c": 1.0},
    "sampling": {"count": 2},
}


def test_issue_18_a_tiny_first_and_third_turn(client):
    """The LRL of 7.327 m (turns +0.004632, -3.702902, +0.015085), where RR 12.702 m was answered."""
    body = dict(ISSUE, start={"x": 2.0, "y": 1.0, "heading": -0.4}, goal={"x": 1.1, "y": 0.3, "heading": 2.2})
    for words in (None, ["LRL", "RLR"]):
        r = client.post("/plan", json=body if words is None else dict(body, words=words))
        assert r.status_code == 200, r.text
        a = r.json()
        assert a["word"] == "LRL" and a["length"] == pytest.approx(7.327372775692, abs=1e-9)
        np.testing.assert_allclose([t["angle"] for t in a["turns"]], [0.004632, -3.702902, 0.015085], atol=1e-6)
        assert a["checks"]["end_position_error"] <= POS_TOL and a["checks"]["within_limits"] is True


def test_issue_18_a_tiny_third_turn(client):
    """The RLR of 13.098 m (turns -3.0354, +4.8314, -0.0128), where LSR 13.837 m was answered."""
    body = dict(ISSUE, start={"x": 0.5, "y": -0.2, "heading": 2.6}, goal={"x": 1.4, "y": 0.9, "heading": -1.9})
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    a = r.json()
    assert a["word"] == "RLR" and a["length"] == pytest.approx(13.097945605804, abs=1e-9)
    np.testing.assert_allclose([t["angle"] for t in a["turns"]], [-3.0354, 4.8314, -0.0128], atol=1e-4)
    assert a["checks"]["end_position_error"] <= POS_TOL
