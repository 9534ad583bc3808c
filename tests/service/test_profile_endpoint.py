"""POST /profile happy paths (these exercise the real core solver)."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest
from fastapi.testclient import TestClient

UNIT = {"max_curvature": 1.0}
# End pose of the unit rise (kappa 0 -> 1 over 1 m, c = 1): heading is the integral of kappa = 1/2.
UNIT_RISE_END = (0.97812, 0.14139, 0.5)
SAMPLE_KEYS = {"s", "curvature", "curvature_rate", "curvature_accel", "x", "y", "heading"}


def assert_all_finite(value: Any, where: str = "$") -> None:
    """Every number in a decoded JSON answer is finite, and no array holds a null."""
    if isinstance(value, dict):
        for key, item in value.items():
            assert_all_finite(item, f"{where}.{key}")
    elif isinstance(value, list):
        for index, item in enumerate(value):
            assert item is not None, f"null at {where}[{index}]"
            assert_all_finite(item, f"{where}[{index}]")
    elif isinstance(value, float):
        assert math.isfinite(value), f"non-finite {value} at {where}"


def strict_json(text: str) -> Any:
    """Decode refusing the NaN/Infinity tokens that the standard library accepts."""

    def refuse(token: str) -> Any:
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def profile(client: TestClient, **body: Any) -> dict[str, Any]:
    response = client.post("/profile", json=body)
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("application/json")
    payload = strict_json(response.text)
    assert_all_finite(payload)
    return payload


def test_unit_rise(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, kind="rise", sampling={"count": 257})
    assert set(answer) == {"parameters", "maxima", "samples", "end_pose", "segments", "turn", "family", "units"}
    parameters = answer["parameters"]
    assert set(parameters) == {"a", "b", "c", "d", "f", "s1", "s2", "transition_length"}
    assert parameters["transition_length"] == pytest.approx(1.0, abs=1e-12)
    assert parameters["c"] == 1.0  # "auto" without rate bounds is c = 1
    assert parameters["d"] == pytest.approx(math.pi, abs=1e-12)
    assert parameters["s2"] - parameters["s1"] == pytest.approx(1.0, abs=1e-12)

    end = answer["end_pose"]
    assert end["x"] == pytest.approx(UNIT_RISE_END[0], abs=1e-4)
    assert end["y"] == pytest.approx(UNIT_RISE_END[1], abs=1e-4)
    assert end["heading"] == pytest.approx(UNIT_RISE_END[2], abs=1e-12)

    samples = answer["samples"]
    assert set(samples) == SAMPLE_KEYS
    assert {len(values) for values in samples.values()} == {257}
    assert samples["s"][0] == 0.0
    assert samples["s"][-1] == pytest.approx(1.0, abs=1e-12)
    assert all(b > a for a, b in zip(samples["s"], samples["s"][1:]))
    assert samples["curvature"][0] == pytest.approx(0.0, abs=1e-9)
    assert samples["curvature"][-1] == pytest.approx(1.0, abs=1e-9)
    assert samples["x"][-1] == pytest.approx(end["x"], abs=1e-9)
    assert samples["heading"][-1] == pytest.approx(end["heading"], abs=1e-9)

    assert answer["turn"] is None and answer["family"] is None
    assert answer["units"] == {
        "length": "m",
        "angle": "rad",
        "curvature": "1/m",
        "curvature_rate": "1/m^2",
        "curvature_accel": "1/m^3",
    }
    assert answer["maxima"]["curvature"] == pytest.approx(1.0, abs=1e-9)
    segments = answer["segments"]
    assert segments and {s["kind"] for s in segments} <= {"line", "arc", "transition"}
    assert sum(s["length"] for s in segments) == pytest.approx(1.0, abs=1e-9)
    assert segments[0]["s0"] == 0.0
    for segment in segments:
        assert set(segment) == {"kind", "s0", "length", "curvature_start", "curvature_end", "c"}
        assert (segment["c"] is None) == (segment["kind"] != "transition")


def test_defaults_are_rise_auto_and_200_samples(client: TestClient) -> None:
    default = profile(client, limits=UNIT)
    explicit = profile(client, limits=UNIT, kind="rise", shape={"c": "auto"}, sampling={"count": 200})
    assert default == explicit
    assert len(default["samples"]["s"]) == 200


def test_step_sampling_ends_at_the_path_end(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, sampling={"step": 0.1})
    s = answer["samples"]["s"]
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0, abs=1e-12)
    assert all(0 < b - a <= 0.1 + 1e-12 for a, b in zip(s, s[1:]))
    assert {len(values) for values in answer["samples"].values()} == {len(s)}


def test_turn_reaches_the_requested_heading(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, kind="turn", turn_angle=2.0)
    assert answer["turn"]["angle"] == pytest.approx(2.0, abs=1e-12)
    assert answer["end_pose"]["heading"] == pytest.approx(2.0, abs=1e-12)
    assert answer["turn"]["kind"] in {"large", "small"}
    assert answer["samples"]["heading"][-1] == pytest.approx(2.0, abs=1e-9)


def test_negative_turn(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, kind="turn", turn_angle=-2.0)
    assert answer["end_pose"]["heading"] == pytest.approx(-2.0, abs=1e-12)
    assert answer["end_pose"]["y"] < 0


def test_a_tiny_turn_is_small(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, kind="turn", turn_angle=1e-4)
    assert answer["turn"]["kind"] == "small"
    assert 0 < answer["turn"]["peak_curvature"] < 1.0
    assert answer["end_pose"]["heading"] == pytest.approx(1e-4, abs=1e-12)


@pytest.mark.parametrize(
    ("kind", "turn_angle"),
    [
        ("rise", None),
        ("fall", None),
        ("reversal", None),
        ("turn", 0.05),
        ("turn", 1.0),
        ("turn", -3.0),
        ("turn", 4 * math.pi),
    ],
)
@pytest.mark.parametrize("c", ["auto", 0.5, 3.0])
def test_maxima_never_exceed_the_limits(client: TestClient, kind: str, turn_angle: float | None, c: Any) -> None:
    limits = {"max_curvature": 1.0, "max_curvature_rate": 0.5, "max_curvature_accel": 0.3}
    body: dict[str, Any] = {"limits": limits, "kind": kind, "shape": {"c": c}}
    if turn_angle is not None:
        body["turn_angle"] = turn_angle
    answer = profile(client, **body)
    maxima = answer["maxima"]
    tolerance = 1 + 1e-9
    assert 0 < maxima["curvature"] <= limits["max_curvature"] * tolerance
    assert 0 <= maxima["curvature_rate"] <= limits["max_curvature_rate"] * tolerance
    assert 0 <= maxima["curvature_accel"] <= limits["max_curvature_accel"] * tolerance
    # The maxima are over the whole path, so no sample exceeds them (up to the maxima's own accuracy).
    samples = answer["samples"]
    for key in ("curvature", "curvature_rate", "curvature_accel"):
        assert max(abs(v) for v in samples[key]) <= maxima[key] * (1 + 1e-6) + 1e-12, key


def test_family_returns_count_end_poses_per_branch(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, kind="rise", family={"count": 10})
    family = answer["family"]
    assert set(family) == {"small", "large"}
    for branch in ("small", "large"):
        assert set(family[branch]) == {"x", "y", "heading", "angle"}
        assert {len(values) for values in family[branch].values()} == {10}


def test_paper_form_is_the_unit_rise(client: TestClient) -> None:
    paper = {"a": 0.5, "b": 0.5, "c": 1.0, "d": math.pi, "f": math.pi / 2}
    answer = profile(client, paper=paper, sampling={"count": 101})
    parameters = answer["parameters"]
    assert parameters["s1"] == pytest.approx(-1.0, abs=1e-12)
    assert parameters["s2"] == pytest.approx(0.0, abs=1e-12)
    assert parameters["transition_length"] == pytest.approx(1.0, abs=1e-12)
    for key, value in paper.items():
        assert parameters[key] == pytest.approx(value, abs=1e-15)
    s = answer["samples"]["s"]
    assert s[0] == pytest.approx(-1.0, abs=1e-12) and s[-1] == pytest.approx(0.0, abs=1e-12)
    assert answer["segments"][0]["s0"] == pytest.approx(-1.0, abs=1e-12)

    end = answer["end_pose"]
    assert end["x"] == pytest.approx(UNIT_RISE_END[0], abs=1e-4)
    assert end["y"] == pytest.approx(UNIT_RISE_END[1], abs=1e-4)
    assert end["heading"] == pytest.approx(UNIT_RISE_END[2], abs=1e-12)
    rise = profile(client, limits=UNIT, kind="rise")["end_pose"]
    for key in ("x", "y", "heading"):
        assert end[key] == pytest.approx(rise[key], abs=1e-6)


def test_a_paper_form_ignores_kind(client: TestClient) -> None:
    paper = {"a": 0.5, "b": 0.5, "c": 1.0, "d": math.pi, "f": math.pi / 2}
    assert profile(client, paper=paper, kind="reversal") == profile(client, paper=paper)


def test_one_sample(client: TestClient) -> None:
    answer = profile(client, limits=UNIT, sampling={"count": 1})
    assert answer["samples"]["s"] == [0.0]
    assert {len(values) for values in answer["samples"].values()} == {1}


def test_the_cache_is_reused_across_requests(client: TestClient) -> None:
    before = client.get("/ready").json()
    profile(client, limits={"max_curvature": 0.25, "max_curvature_rate": 0.1})
    profile(client, limits={"max_curvature": 0.25, "max_curvature_rate": 0.1}, kind="fall")
    after = client.get("/ready").json()
    assert after["hits"] + after["misses"] >= before["hits"] + before["misses"] + 2
    assert after["hits"] >= before["hits"] + 1
