"""The fast path of POST /plan/batch (service/batch_fastpath.py) answers exactly as FastAPI's route does.

Each request is sent to two apps: the service as configured (fast path on) and one with
``fast_path`` off, where every request goes through FastAPI; the answers are compared (solve
times aside).  Which way served a request is told by the scope the route function saw
(Starlette's ExceptionMiddleware, which the fast path does not pass through, leaves its
handlers there).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

import smoothpath.service.routes.batch as batch_route
from smoothpath.core.errors import InvalidInput
from smoothpath.service.app import create_app
from smoothpath.service.batch_schemas import MAX_BATCH_ITEMS
from smoothpath.service.settings import Settings

ITEM = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
    "sampling": {"count": 3},
}
JSON = {"content-type": "application/json"}


@pytest.fixture(scope="module")
def slow() -> Iterator[TestClient]:
    """The app with both fast paths off: every request through FastAPI."""
    with TestClient(create_app(Settings(fast_path=False)), raise_server_exceptions=False) as client:
        yield client


@pytest.fixture
def served_by(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """'fast' or 'fastapi' for each /plan/batch the route function ran for."""
    ways: list[str] = []
    real = batch_route.remember_request

    def spy(request, payload):
        ways.append("fastapi" if "starlette.exception_handlers" in request.scope else "fast")
        return real(request, payload)

    monkeypatch.setattr(batch_route, "remember_request", spy)
    return ways


def _post(client: TestClient, content: Any, headers: dict[str, str] = JSON):
    kwargs: dict[str, Any] = {"content": content} if isinstance(content, (bytes, str)) else {"json": content}
    return client.post("/plan/batch", headers=headers, **kwargs)


def _drop_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _drop_times(v) for k, v in value.items() if k != "solve_time_ms"}
    if isinstance(value, list):
        return [_drop_times(v) for v in value]
    return value


def _same_answer(fast, slow) -> None:
    assert fast.status_code == slow.status_code, (fast.text[:500], slow.text[:500])
    assert fast.headers["content-type"] == slow.headers["content-type"]
    assert fast.headers.get("content-encoding") == slow.headers.get("content-encoding")
    assert fast.headers.get("retry-after") == slow.headers.get("retry-after")
    assert _drop_times(fast.json()) == _drop_times(slow.json())


VALID = [
    {"items": [ITEM]},
    {"items": [ITEM, dict(ITEM, words=["RSR"]), {"start": 1}, dict(ITEM, limits={"max_curvature": -1})]},
    {"items": [ITEM, ITEM], "samples": True},
    {"items": [ITEM, {"goal": None}], "format": "columnar", "samples": False},
    {"format": "columnar", "samples": True, "items": [dict(ITEM, speed=2.0), dict(ITEM, waypoints=[{"x": 1, "y": 2}])]},
    {"items": [ITEM, "not an item", None, [1, 2], 3.5]},
]


@pytest.mark.parametrize("body", VALID)
def test_a_valid_batch_is_served_by_the_fast_path_with_fastapis_answer(
    client: TestClient, slow: TestClient, served_by: list[str], body: dict
) -> None:
    fast = _post(client, body)
    assert served_by == ["fast"]
    assert fast.status_code == 200
    _same_answer(fast, _post(slow, body))
    assert served_by == ["fast", "fastapi"]


def test_the_fast_path_reads_a_body_sent_in_chunks_and_gzips_alike(
    client: TestClient, slow: TestClient, served_by: list[str]
) -> None:
    body = {"items": [dict(ITEM, goal={"x": 0.5 * i, "y": 10.0, "heading": 1.0}) for i in range(200)], "samples": True}
    text = json.dumps(body).encode()
    headers = dict(JSON, **{"accept-encoding": "gzip"})
    fast = client.post("/plan/batch", content=iter([text[:7], text[7:4000], text[4000:]]), headers=headers)
    assert fast.status_code == 200 and served_by == ["fast"]
    assert fast.headers["content-encoding"] == "gzip"
    _same_answer(fast, slow.post("/plan/batch", content=text, headers=headers))


@pytest.mark.parametrize(
    ("content", "headers"),
    [
        (b'{"items": ', JSON),  # not JSON
        (b"", JSON),  # no body
        (b"[" * 50_000 + b"]" * 50_000, JSON),  # nested too deeply
        ([ITEM], JSON),  # not an object
        ({"items": []}, JSON),  # items empty
        ({"items": [ITEM] * (MAX_BATCH_ITEMS + 1)}, JSON),  # items too long
        ({"items": ITEM}, JSON),  # items not a list
        ({"items": None}, JSON),
        ({}, JSON),  # items missing
        ({"items": [ITEM], "extra": 1}, JSON),  # an unknown field
        ({"items": [ITEM], "samples": "yes"}, JSON),  # samples not a boolean
        ({"items": [ITEM], "samples": 1}, JSON),
        ({"items": [ITEM], "samples": None}, JSON),
        ({"items": [ITEM], "format": "xml"}, JSON),  # format not one of the two
        ({"items": [ITEM], "format": 1}, JSON),
        ({"items": [ITEM], "format": None}, JSON),
        (b'{"a": 1}', {"content-type": "text/plain"}),  # not JSON by its type
    ],
)
def test_a_batch_the_model_refuses_gets_fastapis_own_answer(
    client: TestClient, slow: TestClient, served_by: list[str], content: Any, headers: dict[str, str]
) -> None:
    fast = _post(client, content, headers)
    assert served_by == []  # the route function never ran
    assert 400 <= fast.status_code < 500
    _same_answer(fast, _post(slow, content, headers))


@pytest.mark.parametrize(
    "content",
    [
        b'{"items": [{"start": {"x": NaN, "y": 0, "heading": 0}}]}',  # NaN literal: json's, not orjson's
        b'{"items": [{"start": {"x": Infinity, "y": 0, "heading": 0}}], "samples": false}',
        b'{"items": [{"start": {"x": 123456789012345678901234567890, "y": 0, "heading": 0}}]}',  # past 64 bits
        json.dumps({"items": [ITEM]}).encode("utf-16"),  # not UTF-8
        b'{"items": [1], "items": [' + json.dumps(ITEM).encode() + b"]}",  # a repeated key: the last
        b'{"items": ["\\ud800"]}',  # a lone surrogate
    ],
)
def test_json_that_orjson_reads_otherwise_gets_fastapis_answer(
    client: TestClient, slow: TestClient, content: bytes
) -> None:
    _same_answer(_post(client, content), _post(slow, content))


def test_other_content_types_go_to_fastapi(client: TestClient, served_by: list[str]) -> None:
    response = client.post(
        "/plan/batch",
        content=json.dumps({"items": [ITEM]}),
        headers={"content-type": "application/json; charset=utf-8"},
    )
    assert response.status_code == 200 and served_by == ["fastapi"]


def test_errors_of_the_route_are_answered_by_the_apps_handlers(
    client: TestClient, slow: TestClient, monkeypatch: pytest.MonkeyPatch, served_by: list[str]
) -> None:
    body = {"items": [ITEM]}
    for error in (InvalidInput("items", "refused inside the route"), ZeroDivisionError("bug")):

        def failing(*args, error=error, **kwargs):
            raise error

        monkeypatch.setattr(batch_route, "_plan_items", failing)
        fast, other = _post(client, body), _post(slow, body)
        assert fast.status_code == (422 if isinstance(error, InvalidInput) else 500)
        _same_answer(fast, other)
    assert served_by == ["fast", "fastapi", "fast", "fastapi"]
    monkeypatch.undo()
    for app_client in (client, slow):  # not ready yet: 503 with Retry-After
        app_client.app.state.ready = False
    try:
        fast, other = _post(client, body), _post(slow, body)
    finally:
        for app_client in (client, slow):
            app_client.app.state.ready = True
    assert fast.status_code == 503
    _same_answer(fast, other)


def test_the_route_keeps_the_parameters_the_fast_path_calls_it_with() -> None:
    from smoothpath.service.batch_fastpath import _check_signature
    from smoothpath.service.batch_schemas import BatchRequest
    from smoothpath.service.plan_schemas import PlanRequest

    _check_signature(batch_route.route(), BatchRequest)
    with pytest.raises(RuntimeError, match="update service/batch_fastpath.py"):
        _check_signature(batch_route.route(), PlanRequest)


@pytest.mark.parametrize(
    ("text", "long"),
    [
        (b"[12345678901234567890]", True),
        (b"[-1234567890123456789]", True),
        (b'{"a": 1234567890123456789}', True),
        (b"[1234567890123456789.5]", False),
        (b"[0.00012345678901234567]", False),
        (b"[1e1234567890123456789]", False),
        (b"[1e-1234567890123456789]", False),
        (b"[1.5e+1234567890123456789]", False),
        (b"[123456789012345678]", False),
        (b'["x1234567890123456789"]', True),
        (b"[1, 2.5, -3e7]", False),
    ],
)
def test_long_integers_are_found(text: bytes, long: bool) -> None:
    from smoothpath.service.batch_fastpath import long_integer

    assert long_integer(text) is long
    if not long:  # where none is found, orjson reads the numbers as json does (or refuses them: inf)
        import orjson

        try:
            got = orjson.loads(text)
        except orjson.JSONDecodeError:
            assert math.isinf(json.loads(text)[0])
        else:
            assert got == json.loads(text) and list(map(type, got)) == list(map(type, json.loads(text)))
