"""Limits that protect the workers: body size, admission, route slots, waypoints, solve-time budget.

Each over-limit request gets a clear 4xx/503 in the one error shape, and the worker stays
healthy: GET /health answers while the solver threads are busy, and /ready stays 200.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest
from fastapi.testclient import TestClient

import smoothpath.service.routes.batch as batch_route
import smoothpath.service.routes.plan as plan_route
from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings

FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
    "sampling": {"count": 3},
}
ROUTE = dict(FIG13, waypoints=[{"x": 5.0, "y": 8.0}])
SHAPE = {"code", "message", "field", "detail"}


@contextmanager
def started(**overrides) -> Iterator[TestClient]:
    app = create_app(Settings(**overrides))
    with TestClient(app, raise_server_exceptions=False) as client:
        yield client


def _assert_error(response, status: int, code: str, field=None) -> dict:
    assert response.status_code == status, response.text
    payload = response.json()
    assert set(payload) == SHAPE, payload
    assert payload["code"] == code and payload["field"] == field, payload
    assert "Traceback" not in response.text and "/work/" not in response.text and ".py" not in response.text
    return payload


# ------------------------------------------------------------------ body size


def test_a_body_over_the_limit_is_413_by_its_content_length() -> None:
    with started(max_body_bytes=2048) as client:
        response = client.post("/plan", content=b"{" + b" " * 4096 + b"}", headers={"content-type": "application/json"})
        payload = _assert_error(response, 413, "limit_exceeded", "body")
        assert payload["message"].startswith("body: ") and "2048" in payload["message"]
        assert client.post("/plan", json=FIG13).status_code == 200  # under the limit
        assert client.get("/ready").status_code == 200


def test_a_chunked_body_over_the_limit_is_413_by_counting() -> None:
    def chunks() -> Iterator[bytes]:
        yield b'{"items": ['
        for _ in range(200):
            yield b'{"start": {"x": 0, "y": 0, "heading": 0}},'
        yield b"1]}"

    with started(max_body_bytes=2048) as client:
        response = client.post("/plan/batch", content=chunks(), headers={"content-type": "application/json"})
        assert "content-length" not in {k.lower() for k in response.request.headers}
        _assert_error(response, 413, "limit_exceeded", "body")
        assert client.get("/health").json() == {"status": "ok"}


def test_a_gzip_or_deflate_body_is_inflated_and_answered_as_the_plain_one(client: TestClient) -> None:
    """gzip (x-gzip), deflate (zlib's format, or a raw deflate stream) and gzip of several members
    give the plain body's answer, on every solver route and through a chunked body too; identity
    is a plain body; another coding is 415 naming it."""
    import gzip
    import json
    import zlib

    def raw_deflate(data: bytes) -> bytes:
        packer = zlib.compressobj(wbits=-15)
        return packer.compress(data) + packer.flush()

    profile = {"limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0}}
    for path, value in (("/plan", FIG13), ("/plan/batch", {"items": [FIG13, ROUTE]}), ("/profile", profile)):
        body = json.dumps(value).encode()
        json_type = {"content-type": "application/json"}
        plain = client.post(path, content=body, headers=json_type)
        assert plain.status_code == 200, plain.text
        expected = _without_times(plain.json())
        encoded = {
            "gzip": gzip.compress(body),
            " X-GZIP ": gzip.compress(body),
            "deflate": zlib.compress(body),
            "Deflate": raw_deflate(body),
            "identity": body,
        }
        for coding, content in encoded.items():
            response = client.post(path, content=content, headers={**json_type, "content-encoding": coding})
            assert response.status_code == 200, (coding, response.text)
            assert _without_times(response.json()) == expected, coding
        half = len(body) // 2
        members = gzip.compress(body[:half]) + gzip.compress(body[half:])
        response = client.post(path, content=members, headers={**json_type, "content-encoding": "gzip"})
        assert _without_times(response.json()) == expected

        def chunks(packed: bytes = gzip.compress(body)) -> Iterator[bytes]:
            yield packed[:7]
            yield packed[7:]

        response = client.post(path, content=chunks(), headers={**json_type, "content-encoding": "gzip"})
        assert "content-length" not in {k.lower() for k in response.request.headers}
        assert _without_times(response.json()) == expected
        # a coding named without a body is nothing to inflate: the body is missing, as without it
        empty = client.post(path, content=b"", headers={**json_type, "content-encoding": "gzip"})
        _assert_error(empty, 422, "invalid_input", "body")
        for coding in ("br", "zstd", "compress", "gzip, gzip"):
            response = client.post(path, content=gzip.compress(body), headers={**json_type, "content-encoding": coding})
            payload = _assert_error(response, 415, "unsupported_media_type", "body")
            assert payload["message"].startswith("body: ") and repr(coding) in payload["message"], payload


def test_a_compressed_body_that_does_not_inflate_is_400_and_one_inflating_past_the_limit_413() -> None:
    import gzip
    import json

    body = json.dumps(FIG13).encode()
    json_type = {"content-type": "application/json"}
    with started(max_body_bytes=4096) as client:
        for content in (gzip.compress(body)[:-6], b"not gzip at all", gzip.compress(body) + b"junk"):
            response = client.post("/plan", content=content, headers={**json_type, "content-encoding": "gzip"})
            payload = _assert_error(response, 400, "bad_request", "body")
            assert "does not inflate" in payload["message"] and "'gzip'" in payload["message"], payload
        # 64 KiB of JSON in a few hundred bytes: under the limit on the wire, over it inflated
        bomb = gzip.compress(b'{"items": [' + b" " * 65536 + b"]}")
        assert len(bomb) < 4096
        response = client.post("/plan/batch", content=bomb, headers={**json_type, "content-encoding": "gzip"})
        payload = _assert_error(response, 413, "limit_exceeded", "body")
        assert "4096" in payload["message"] and "inflate" in payload["message"], payload
        assert response.headers["connection"] == "close"
        exact = gzip.compress(body + b" " * (4096 - len(body)))  # inflates to the limit exactly
        response = client.post("/plan", content=exact, headers={**json_type, "content-encoding": "gzip"})
        assert response.status_code == 200, response.text
        assert client.get("/ready").status_code == 200


def _without_times(answer: Any) -> Any:
    """An answer without its solve times (which differ from one request to the next)."""
    if isinstance(answer, dict):
        return {k: _without_times(v) for k, v in answer.items() if k != "solve_time_ms"}
    if isinstance(answer, list):
        return [_without_times(v) for v in answer]
    return answer


def test_a_body_not_sent_as_json_is_415_naming_its_content_type(client: TestClient) -> None:
    """A JSON body without a JSON Content-Type (none, curl -d's form type, text/plain) is refused as
    such on every solver route, not as a body that "should be a valid dictionary"; JSON media types
    with parameters or a +json suffix are read; a POST without a body still names what is missing."""
    import json

    profile = {"limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0}}
    bodies = {"/plan": FIG13, "/plan/batch": {"items": [FIG13]}, "/profile": profile}
    for path, value in bodies.items():
        raw = json.dumps(value).encode()
        for media_type in (None, "application/x-www-form-urlencoded", "text/plain", "text/json", " "):
            headers = {} if media_type is None else {"content-type": media_type}
            payload = _assert_error(
                client.post(path, content=raw, headers=headers), 415, "unsupported_media_type", "body"
            )
            assert payload["message"].startswith("body: "), payload
            assert "application/json" in payload["message"], payload
            given = "no Content-Type" if media_type is None else repr(media_type.strip())
            assert given in payload["message"], payload

        def chunks(raw: bytes = raw) -> Iterator[bytes]:
            yield raw

        response = client.post(path, content=chunks(), headers={"content-type": "text/plain"})
        _assert_error(response, 415, "unsupported_media_type", "body")
        for media_type in ("application/json", "Application/JSON; charset=utf-8", "application/merge-patch+json"):
            response = client.post(path, content=raw, headers={"content-type": media_type})
            assert response.status_code == 200, (media_type, response.text)
        missing = client.post(path, content=b"")
        _assert_error(missing, 422, "invalid_input", "body")
    # a GET without a body is not judged by its headers; a GET with a body, and a route without POST,
    # are not judged by their Content-Type
    assert client.get("/health", headers={"content-encoding": "br", "content-type": "text/plain"}).status_code == 200
    assert client.request("GET", "/health", content=b"x", headers={"content-type": "text/plain"}).status_code == 200
    _assert_error(
        client.post("/health", content=b"x", headers={"content-type": "text/plain"}), 405, "method_not_allowed"
    )


def test_json_nested_too_deeply_is_a_4xx_not_a_500(client: TestClient) -> None:
    response = client.post(
        "/plan", content=b"[" * 100_000 + b"]" * 100_000, headers={"content-type": "application/json"}
    )
    assert 400 <= response.status_code < 500, response.text
    assert set(response.json()) == SHAPE


# ------------------------------------------------------------------ caps on the work of one request


def test_more_waypoints_than_max_waypoints_is_422_limit_exceeded() -> None:
    with started(max_waypoints=2) as client:
        three = dict(FIG13, waypoints=[{"x": 1.0, "y": 1.0}, {"x": 3.0, "y": 1.0}, {"x": 5.0, "y": 3.0}])
        payload = _assert_error(client.post("/plan", json=three), 422, "limit_exceeded", "waypoints")
        assert payload["message"].startswith("waypoints: ") and "at most 2" in payload["message"]
        assert client.post("/plan", json=dict(three, waypoints=three["waypoints"][:2])).status_code == 200


def test_the_default_waypoint_cap_is_below_the_schema_cap(settings: Settings) -> None:
    from smoothpath.service.plan_schemas import MAX_WAYPOINTS

    assert 1 <= settings.max_waypoints <= MAX_WAYPOINTS


# ------------------------------------------------------------------ admission and route slots


def _blocking(monkeypatch: pytest.MonkeyPatch, target, name: str) -> tuple[threading.Event, threading.Event]:
    """Make ``target.name`` wait until released; returns (entered, release)."""
    entered, release = threading.Event(), threading.Event()
    real = getattr(target, name)

    def held(*args, **kwargs):
        entered.set()
        assert release.wait(30), "never released"
        return real(*args, **kwargs)

    monkeypatch.setattr(target, name, held)
    return entered, release


def test_a_full_worker_answers_busy_at_once_and_health_stays_responsive(monkeypatch: pytest.MonkeyPatch) -> None:
    # the held plan in the plan thread (a small one would be solved in the event loop, which a
    # held solve would hold too; a real one takes at most a few ms)
    with started(max_in_flight=1, plan_inline_samples=0) as client:
        entered, release = _blocking(monkeypatch, plan_route, "solve")
        answers: list = []
        first = threading.Thread(target=lambda: answers.append(client.post("/plan", json=FIG13)))
        first.start()
        try:
            assert entered.wait(30)
            t0 = time.perf_counter()
            busy = client.post("/profile", json={"limits": {"max_curvature": 1.0}})
            payload = _assert_error(busy, 503, "busy")
            assert busy.headers["retry-after"] == "1" and "max_in_flight" in payload["message"]
            # the event loop is free while the solver thread is held: liveness answers at once
            assert client.get("/health").json() == {"status": "ok"}
            assert client.get("/ready").status_code == 200
            assert time.perf_counter() - t0 < 5.0
        finally:
            release.set()
            first.join(30)
        assert answers and answers[0].status_code == 200, answers
        assert client.post("/plan", json=FIG13).status_code == 200  # the slot is free again


def test_routes_beyond_the_route_slots_answer_busy_and_two_pose_plans_go_on(monkeypatch: pytest.MonkeyPatch) -> None:
    with started(max_concurrent_routes=1) as client:
        entered, release = _blocking(monkeypatch, plan_route, "solve")
        answers: list = []
        first = threading.Thread(target=lambda: answers.append(client.post("/plan", json=ROUTE)))
        first.start()
        try:
            assert entered.wait(30)
            busy = client.post("/plan", json=ROUTE)
            payload = _assert_error(busy, 503, "busy")
            assert busy.headers["retry-after"] == "2" and "route slots" in payload["message"]
        finally:
            release.set()
            first.join(30)
        assert answers[0].status_code == 200, answers[0].text
        assert client.post("/plan", json=ROUTE).status_code == 200


# ------------------------------------------------------------------ solve-time budget


def test_a_plan_over_the_solve_budget_is_503_over_budget_before_its_samples(monkeypatch: pytest.MonkeyPatch) -> None:
    real_solve = plan_route.solve
    built = []

    def slow(*args, **kwargs):
        time.sleep(0.05)
        return real_solve(*args, **kwargs)

    monkeypatch.setattr(plan_route, "solve", slow)
    monkeypatch.setattr(plan_route, "build_answer", lambda *a, **k: built.append(1))
    with started(solve_budget_s=0.01) as client:
        payload = _assert_error(client.post("/plan", json=FIG13), 503, "over_budget")
        assert "solve-time budget of 0.01 s" in payload["message"]
        # a two-pose plan has no via points to send fewer of
        assert payload["message"].endswith("Retry when the server is less loaded"), payload["message"]
        payload = _assert_error(client.post("/plan", json=ROUTE), 503, "over_budget")
        assert "Send fewer via points, or retry" in payload["message"]
        assert built == []
        assert client.get("/ready").status_code == 200


def test_a_profile_over_the_solve_budget_is_503_over_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    import smoothpath.core.profiles

    real = smoothpath.core.profiles.make_profile

    def slow(*args, **kwargs):
        time.sleep(0.05)
        return real(*args, **kwargs)

    monkeypatch.setattr(smoothpath.core.profiles, "make_profile", slow)
    with started(solve_budget_s=0.01) as client:
        payload = _assert_error(client.post("/profile", json={"limits": {"max_curvature": 1.0}}), 503, "over_budget")
        assert "via points" not in payload["message"] and payload["message"].endswith("less loaded")


def test_a_batch_over_its_budget_answers_the_items_planned_and_limit_exceeded_for_the_rest(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import smoothpath.core.planners.batch

    real = smoothpath.core.planners.batch.solve_batch

    def slow(*args, **kwargs):
        time.sleep(0.15)
        return real(*args, **kwargs)

    monkeypatch.setattr(smoothpath.core.planners.batch, "solve_batch", slow)
    monkeypatch.setattr(batch_route, "CHUNK_ITEMS", 2)
    item = {key: FIG13[key] for key in ("start", "goal", "limits", "shape")}
    with started(solve_budget_s=0.1) as client:
        response = client.post("/plan/batch", json={"items": [item] * 7})
        assert response.status_code == 200, response.text
        d = response.json()
    results = d["results"]
    assert [r["index"] for r in results] == list(range(7))
    planned = [r for r in results if "word" in r]
    refused = [r for r in results if "code" in r]
    assert [r["index"] for r in planned] == [0, 1]  # the first chunk, then the budget is gone
    assert d["errors"] == len(refused) == 5
    for r in refused:
        assert r["code"] == "limit_exceeded" and r["field"] is None and r["detail"] is None
        assert "solve-time budget of 0.1 s" in r["message"]


def test_the_openapi_document_states_every_limit() -> None:
    import json

    text = json.dumps(create_app().openapi())
    default = Settings()
    for needle in (
        "SMOOTHPATH_MAX_BODY_BYTES",
        f"default {default.max_body_bytes} bytes",
        "SMOOTHPATH_MAX_IN_FLIGHT",
        f"default {default.max_in_flight} per worker",
        "SMOOTHPATH_SOLVE_BUDGET_S",
        f"default {default.solve_budget_s:g} s",
        "SMOOTHPATH_MAX_WAYPOINTS",
        f"default {default.max_waypoints}",
        "SMOOTHPATH_MAX_CONCURRENT_ROUTES",
        f"default {default.max_concurrent_routes}",
        "SMOOTHPATH_MAX_SAMPLES",
        f"default {default.max_samples}",
        "limit_exceeded",
        "over_budget",
        "busy",
    ):
        assert needle in text, needle
