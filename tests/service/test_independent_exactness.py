"""POST /plan at seeded random tunings and poses, re-integrated independently (tests/reference/reintegrate.py).

Both transition families, with and without rate and acceleration bounds, c "auto" or given,
k_max over two decades, poses near, far, straight ahead, at the start itself and a hair away,
some through via points: every answer reaches the goal to 1e-9 of the scale and its via points
likewise, and keeps its bounds, by the documented laws integrated on fine grids (no code of
core's).  ``make verify`` runs the same check on thousands of cases.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from reference.reintegrate import check_answer, random_case

CASES = 60
SEED = 20261221


@pytest.fixture(scope="module")
def answered(client):
    rng = np.random.default_rng(SEED)
    out = []
    for _ in range(CASES):
        body = random_case(rng)
        r = client.post("/plan", json=body)
        out.append((body, r.status_code, r.json()))
    return out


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
