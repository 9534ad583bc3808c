"""Every error is one JSON shape {code, message, field, detail}; the message names the field; never a 500 for
bad input."""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
import pytest
from fastapi import FastAPI, Request
from fastapi.testclient import TestClient

from smoothpath.core.errors import CoreError, InvalidInput, SolverFailure
from smoothpath.service.app import create_app
from smoothpath.service.errors import remember_request
from smoothpath.service.responses import StrictJSONResponse
from smoothpath.service.settings import Settings

UNIT = {"max_curvature": 1.0}

# (case id, request body: dict sent as JSON, or bytes sent raw as application/json, field path named)
INVALID: list[tuple[str, Any, str]] = [
    ("malformed json", b'{"limits": {"max_curvature": 1.0,}}', "body"),
    ("not json at all", b"max_curvature=1", "body"),
    ("empty body", b"", "body"),
    ("body is a list", [1, 2], "body"),
    ("limits missing", {"kind": "rise"}, "limits"),
    ("limits is null", {"limits": None}, "limits"),
    ("max_curvature missing", {"limits": {}}, "limits.max_curvature"),
    ("max_curvature zero", {"limits": {"max_curvature": 0}}, "limits.max_curvature"),
    ("max_curvature negative", {"limits": {"max_curvature": -1.0}}, "limits.max_curvature"),
    ("max_curvature NaN token", b'{"limits": {"max_curvature": NaN}}', "limits.max_curvature"),
    ("max_curvature NaN string", {"limits": {"max_curvature": "NaN"}}, "limits.max_curvature"),
    ("max_curvature Infinity token", b'{"limits": {"max_curvature": Infinity}}', "limits.max_curvature"),
    ("max_curvature 1e400", b'{"limits": {"max_curvature": 1e400}}', "limits.max_curvature"),
    ("max_curvature huge integer", b'{"limits": {"max_curvature": 1' + b"0" * 400 + b"}}", "limits.max_curvature"),
    ("max_curvature numeric string", {"limits": {"max_curvature": "1.0"}}, "limits.max_curvature"),
    ("max_curvature boolean", {"limits": {"max_curvature": True}}, "limits.max_curvature"),
    ("max_curvature_rate zero", {"limits": {**UNIT, "max_curvature_rate": 0}}, "limits.max_curvature_rate"),
    (
        "max_curvature_accel -Infinity",
        b'{"limits": {"max_curvature": 1, "max_curvature_accel": -Infinity}}',
        "limits.max_curvature_accel",
    ),
    ("unknown field in limits", {"limits": {**UNIT, "max_speed": 3}}, "limits.max_speed"),
    ("unknown kind", {"limits": UNIT, "kind": "spiral"}, "kind"),
    ("unknown extra field", {"limits": UNIT, "colour": "red"}, "colour"),
    ("turn without turn_angle", {"limits": UNIT, "kind": "turn"}, "turn_angle"),
    ("turn_angle NaN token", b'{"limits": {"max_curvature": 1}, "kind": "turn", "turn_angle": NaN}', "turn_angle"),
    ("turn_angle above 4 pi", {"limits": UNIT, "kind": "turn", "turn_angle": 4 * math.pi + 1e-9}, "turn_angle"),
    ("turn_angle below -4 pi", {"limits": UNIT, "kind": "turn", "turn_angle": -13.0}, "turn_angle"),
    ("turn_angle with kind rise", {"limits": UNIT, "kind": "rise", "turn_angle": 1.0}, "turn_angle"),
    ("shape c too small", {"limits": UNIT, "shape": {"c": 0.1}}, "shape.c"),
    ("shape c too large", {"limits": UNIT, "shape": {"c": 10.5}}, "shape.c"),
    ("shape c unknown word", {"limits": UNIT, "shape": {"c": "fast"}}, "shape.c"),
    ("shape c NaN token", b'{"limits": {"max_curvature": 1}, "shape": {"c": NaN}}', "shape.c"),
    ("count 0", {"limits": UNIT, "sampling": {"count": 0}}, "sampling.count"),
    ("count not an integer", {"limits": UNIT, "sampling": {"count": 10.5}}, "sampling.count"),
    ("count above the cap", {"limits": UNIT, "sampling": {"count": Settings().max_samples + 1}}, "sampling.count"),
    ("step zero", {"limits": UNIT, "sampling": {"step": 0}}, "sampling.step"),
    ("step Infinity", b'{"limits": {"max_curvature": 1}, "sampling": {"step": Infinity}}', "sampling.step"),
    ("step and count both given", {"limits": UNIT, "sampling": {"step": 0.1, "count": 10}}, "sampling"),
    ("sampling empty", {"limits": UNIT, "sampling": {}}, "sampling"),
    ("family count 0", {"limits": UNIT, "family": {"count": 0}}, "family.count"),
    ("family count above 1000", {"limits": UNIT, "family": {"count": 1001}}, "family.count"),
    (
        "family without limits",
        {"paper": {"a": 0.5, "b": 0.5, "c": 1, "d": math.pi, "f": math.pi / 2}, "family": {"count": 3}},
        "family",
    ),
    ("paper d zero", {"paper": {"a": 0.5, "b": 0.5, "c": 1, "d": 0, "f": 0}}, "paper.d"),
    ("paper c negative", {"paper": {"a": 0.5, "b": 0.5, "c": -1, "d": 1, "f": 0}}, "paper.c"),
    ("paper f missing", {"paper": {"a": 0.5, "b": 0.5, "c": 1, "d": 1}}, "paper.f"),
    # turning pi (|a| + |b|) / d = 2 pi 1e-4 rad: past core.profiles.MAX_PAPER_TURN (the quadrature's cost)
    ("paper turning too far", {"paper": {"a": 1.0, "b": 1.0, "c": 1, "d": 1e-4, "f": 0}}, "paper"),
]


def _post(client: TestClient, body: Any):
    if isinstance(body, bytes):
        return client.post("/profile", content=body, headers={"content-type": "application/json"})
    return client.post("/profile", json=body)


# Cases over a server limit (a cap that protects the workers) answer limit_exceeded, the others invalid_input.
LIMIT_CASES = {"count above the cap", "family count above 1000"}


@pytest.mark.parametrize(("case", "body", "field"), INVALID, ids=[case for case, _, _ in INVALID])
def test_invalid_input_is_a_422_naming_the_field(client: TestClient, case: str, body: Any, field: str) -> None:
    response = _post(client, body)
    assert response.status_code == 422, response.text
    payload = response.json()
    assert set(payload) == {"code", "message", "field", "detail"}
    assert payload["code"] == ("limit_exceeded" if case in LIMIT_CASES else "invalid_input")
    assert payload["message"].startswith(f"{field}: "), payload["message"]
    assert payload["field"] == field
    assert isinstance(payload["detail"], list) and payload["detail"]
    first = payload["detail"][0]
    assert {"type", "loc", "msg"} <= set(first)
    expected_loc = ["body"] if field == "body" else ["body", *field.split(".")]
    assert first["loc"][: len(expected_loc)] == expected_loc
    assert "Traceback" not in response.text


def test_the_message_of_a_bad_bound_is_the_documented_one(client: TestClient) -> None:
    response = client.post("/profile", json={"limits": {"max_curvature": 0}})
    assert response.json()["message"] == "limits.max_curvature: Input should be greater than 0"


def test_a_value_that_should_be_an_object_is_said_so_in_json_terms(client: TestClient) -> None:
    """pydantic's "a valid dictionary or instance of Pose" (or "object to extract fields from") is
    "a JSON object", wherever the object is expected: the body, a member, a batch item (local, wgs84)."""
    pose = {"x": 0.0, "y": 0.0, "heading": 0.0}
    plan = {"start": pose, "goal": {**pose, "x": 5.0}, "limits": UNIT}
    cases = [
        ("/plan", 5, "body"),
        ("/plan", [plan], "body"),
        ("/plan", {**plan, "start": 5}, "start"),
        ("/plan", {**plan, "obstacles": ["box"]}, "obstacles.0"),
        ("/plan", {"frame": "wgs84", "start": [47.0, 8.0, 0.0]}, "start"),
        ("/profile", {"limits": 5}, "limits"),
        ("/plan/batch", 5, "body"),
    ]
    for path, body, field in cases:
        payload = client.post(path, json=body).json()
        assert payload["field"] == field and payload["message"].startswith(f"{field}: Input should be a JSON object")
        assert payload["detail"][0]["msg"] == "Input should be a JSON object", payload
        assert "instance of" not in str(payload) and "dictionary" not in str(payload), payload
    for frame in ("local", "wgs84"):
        results = client.post("/plan/batch", json={"frame": frame, "items": [5, {**plan, "limits": "1"}]}).json()
        first, second = results["results"]
        assert first["message"] == "body: Input should be a JSON object" and first["field"] == "body", first
        if frame == "local":
            assert second["message"] == "limits: Input should be a JSON object", second


def test_several_errors_are_all_named(client: TestClient) -> None:
    response = client.post("/profile", json={"limits": {"max_curvature": -1}, "kind": "spiral", "extra": 1})
    assert response.status_code == 422
    message = response.json()["message"]
    for field in ("limits.max_curvature: ", "kind: ", "extra: "):
        assert field in message
    assert len(response.json()["detail"]) == 3


def test_non_finite_inputs_are_echoed_as_strings(client: TestClient) -> None:
    response = _post(client, b'{"limits": {"max_curvature": NaN}}')
    assert response.status_code == 422
    assert response.json()["detail"][0]["input"] == "NaN"
    response = _post(client, b'{"limits": {"max_curvature": -Infinity}}')
    assert response.json()["detail"][0]["input"] == "-Infinity"


def test_unknown_route_and_method_use_the_error_shape(client: TestClient) -> None:
    response = client.get("/nope")
    assert response.status_code == 404
    assert response.json() == {"code": "not_found", "message": "Not Found", "field": None, "detail": "Not Found"}
    response = client.get("/profile")
    assert response.status_code == 405
    assert response.json()["code"] == "method_not_allowed"


def test_a_step_too_small_for_the_path_is_a_422_naming_sampling_step(client: TestClient) -> None:
    # The unit rise is 1 m long: a 1e-6 m step would need 1e6 + 1 samples, over the 1e5 cap.
    response = client.post("/profile", json={"limits": UNIT, "sampling": {"step": 1e-6}})
    assert response.status_code == 422, response.text
    payload = response.json()
    assert payload["code"] == "limit_exceeded"
    assert payload["message"].startswith("sampling.step: ") and payload["field"] == "sampling.step"
    assert payload["detail"][0]["loc"] == ["body", "sampling", "step"]


def test_the_step_a_refusal_suggests_is_accepted(client: TestClient) -> None:
    """The least step is written to 6 digits rounded up: sent back, it is taken, on /plan, on a batch
    item and on /profile (rounded to nearest, about half of these suggestions were refused again)."""
    rng = np.random.default_rng(31)
    start = {"x": 0.0, "y": 0.0, "heading": 0.0}
    for _ in range(30):
        goal = {
            "x": float(rng.uniform(-30, 30)),
            "y": float(rng.uniform(-30, 30)),
            "heading": float(rng.uniform(-3, 3)),
        }
        body = {"start": start, "goal": goal, "limits": UNIT, "sampling": {"step": 1e-6}}
        refused = client.post("/plan", json=body).json()
        step = float(refused["message"].rsplit("at least ", 1)[1].removesuffix(" m"))
        item = client.post("/plan/batch", json={"items": [body], "samples": True}).json()["results"][0]
        assert item["code"] == "limit_exceeded" and item["message"] == refused["message"]
        body["sampling"] = {"step": step}
        taken = client.post("/plan", json=body)
        assert taken.status_code == 200, taken.text
        assert len(taken.json()["samples"]["s"]) <= Settings().max_samples
        item = client.post("/plan/batch", json={"items": [body], "samples": True}).json()["results"][0]
        assert "code" not in item, item
    for c in (0.5, 1.0, 3.0):
        body = {"limits": {"max_curvature": 1.0, "max_curvature_rate": c}, "sampling": {"step": 1e-7}}
        refused = client.post("/profile", json=body).json()
        body["sampling"] = {"step": float(refused["message"].rsplit("at least ", 1)[1].removesuffix(" m"))}
        assert client.post("/profile", json=body).status_code == 200


def test_the_sample_cap_follows_the_settings() -> None:
    app = create_app(Settings(max_samples=50))
    with TestClient(app, raise_server_exceptions=False) as test_client:
        over = test_client.post("/profile", json={"limits": UNIT, "sampling": {"count": 51}})
        assert over.status_code == 422
        assert over.json()["message"].startswith("sampling.count: ")
        at_cap = test_client.post("/profile", json={"limits": UNIT, "sampling": {"count": 50}})
        assert at_cap.status_code == 200, at_cap.text
        assert len(at_cap.json()["samples"]["s"]) == 50
        # 1 m at 0.02 m is 51 samples; 1 m at 1/49 m is exactly 50.
        too_fine = test_client.post("/profile", json={"limits": UNIT, "sampling": {"step": 0.02}})
        assert too_fine.status_code == 422
        assert too_fine.json()["message"].startswith("sampling.step: ")
        fine = test_client.post("/profile", json={"limits": UNIT, "sampling": {"step": 1 / 49 + 1e-9}})
        assert fine.status_code == 200, fine.text
        assert len(fine.json()["samples"]["s"]) <= 50


def test_a_solver_failure_is_a_500_logged_with_the_request(
    client: TestClient, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    import smoothpath.core.profiles

    def failing(*args: Any, **kwargs: Any) -> Any:
        raise SolverFailure(None, "pose table residual 1e-3 above tolerance")

    monkeypatch.setattr(smoothpath.core.profiles, "make_profile", failing)
    with caplog.at_level(logging.ERROR, logger="smoothpath.service"):
        response = client.post("/profile", json={"limits": {"max_curvature": 0.75}, "kind": "fall"})
    assert response.status_code == 500
    payload = response.json()
    assert payload["code"] == "solver_failure"
    assert "residual" not in payload["message"] and "Traceback" not in response.text
    logged = "\n".join(record.getMessage() for record in caplog.records)
    assert "SolverFailure" in logged and '"max_curvature":0.75' in logged and '"kind":"fall"' in logged


# ------------------------------------------------------------------ the handler set, on test-only routes


@pytest.fixture(scope="module")
def raising_client() -> TestClient:
    """The real app plus routes that raise; the lifespan is not needed for these routes."""
    app: FastAPI = create_app(Settings())

    @app.get("/_test/invalid")
    def invalid() -> None:
        raise InvalidInput("limits.max_curvature_rate", "too small for this max_curvature")

    @app.get("/_test/invalid-no-field")
    def invalid_no_field() -> None:
        raise InvalidInput(None, "cannot plan this")

    @app.get("/_test/solver")
    def solver(request: Request) -> None:
        remember_request(request, {"limits": {"max_curvature": 3.5}})
        raise SolverFailure(None, "did not converge")

    @app.get("/_test/core")
    def core_error() -> None:
        raise CoreError(None, "something odd")

    @app.get("/_test/bug")
    def bug() -> None:
        raise ZeroDivisionError("secret internals")

    @app.get("/_test/nan")
    def nan() -> StrictJSONResponse:
        return StrictJSONResponse({"samples": {"x": np.array([0.0, np.nan])}})

    @app.get("/_test/nan-dict")
    def nan_dict() -> dict[str, float]:
        return {"x": float("inf")}

    return TestClient(app, raise_server_exceptions=False)


def test_core_invalid_input_is_a_422_naming_its_field(raising_client: TestClient) -> None:
    response = raising_client.get("/_test/invalid")
    assert response.status_code == 422
    assert response.json() == {
        "detail": [
            {
                "type": "invalid_input",
                "loc": ["body", "limits", "max_curvature_rate"],
                "msg": "too small for this max_curvature",
            }
        ],
        "code": "invalid_input",
        "message": "limits.max_curvature_rate: too small for this max_curvature",
        "field": "limits.max_curvature_rate",
    }
    response = raising_client.get("/_test/invalid-no-field")
    assert response.status_code == 422
    assert response.json()["message"] == "cannot plan this"
    assert response.json()["field"] is None


def test_solver_failure_is_a_500_and_is_logged_with_the_request(
    raising_client: TestClient, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.ERROR, logger="smoothpath.service"):
        response = raising_client.get("/_test/solver")
    assert response.status_code == 500
    assert response.json()["code"] == "solver_failure"
    assert "did not converge" not in response.text
    assert any('"max_curvature":3.5' in record.getMessage() for record in caplog.records)


def test_other_core_errors_are_500(raising_client: TestClient) -> None:
    response = raising_client.get("/_test/core")
    assert response.status_code == 500
    assert response.json() == {"code": "core_error", "message": "internal error", "field": None, "detail": None}


def test_an_unexpected_exception_is_a_500_without_internals(raising_client: TestClient) -> None:
    response = raising_client.get("/_test/bug")
    assert response.status_code == 500
    assert response.json() == {"code": "internal_error", "message": "internal error", "field": None, "detail": None}
    assert "secret" not in response.text and "ZeroDivisionError" not in response.text


@pytest.mark.parametrize("route", ["/_test/nan", "/_test/nan-dict"])
def test_a_non_finite_output_is_a_500_never_a_null(
    raising_client: TestClient, route: str, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.ERROR, logger="smoothpath.service"):
        response = raising_client.get(route)
    assert response.status_code == 500
    assert response.json() == {"code": "internal_error", "message": "internal error", "field": None, "detail": None}
    assert "NaN" not in response.text and "Infinity" not in response.text
