"""The fast path of POST /plan (service/fastpath.py) answers exactly as the FastAPI route does.

``?format=json`` asks for the same JSON answer but always goes through FastAPI (a query
string is never taken by the fast path), so each request is sent both ways and the answers
compared; which way served it is told by the scope the route function saw (Starlette's
ExceptionMiddleware, which the fast path does not pass through, leaves its handlers there).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest
from fastapi.testclient import TestClient

import smoothpath.service.routes.plan as plan_route
from smoothpath.core.errors import SolverFailure
from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings

FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
    "sampling": {"count": 3},
}
JSON = {"content-type": "application/json"}


@contextmanager
def started(**overrides) -> Iterator[TestClient]:
    with TestClient(create_app(Settings(**overrides)), raise_server_exceptions=False) as client:
        yield client


@pytest.fixture
def served_by(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """'fast' or 'fastapi' for each /plan the route function ran for."""
    ways: list[str] = []
    real = plan_route.remember_request

    def spy(request, payload):
        ways.append("fastapi" if "starlette.exception_handlers" in request.scope else "fast")
        return real(request, payload)

    monkeypatch.setattr(plan_route, "remember_request", spy)
    return ways


def _both(client: TestClient, content: bytes | Any, headers: dict[str, str] = JSON) -> tuple[Any, Any]:
    kwargs: dict[str, Any] = {"content": content} if isinstance(content, (bytes, str)) else {"json": content}
    return (
        client.post("/plan", headers=headers, **kwargs),
        client.post("/plan?format=json", headers=headers, **kwargs),
    )


def _same_answer(fast, slow) -> None:
    assert fast.status_code == slow.status_code, (fast.text, slow.text)
    assert fast.headers["content-type"] == slow.headers["content-type"]
    assert fast.headers.get("retry-after") == slow.headers.get("retry-after")
    a, b = fast.json(), slow.json()
    if isinstance(a, dict):
        a.pop("solve_time_ms", None), b.pop("solve_time_ms", None)
    assert a == b


VALID = [
    FIG13,
    dict(FIG13, sampling={"step": 0.5}, speed=2.5),
    dict(FIG13, words=["RSR", "LSL"], comfort={"max_lateral_accel": 1.0}),
    dict(FIG13, waypoints=[{"x": 5.0, "y": 8.0}]),
    dict(FIG13, start={"x": 10, "y": 0, "heading": 0}, limits={"max_curvature": 1, "max_curvature_rate": 2}),
    {"start": {"x": 0, "y": 0, "heading": 0}, "goal": {"x": 4, "y": 3, "heading": 3}, "limits": {"max_curvature": 0.5}},
]


@pytest.mark.parametrize("body", VALID)
def test_a_valid_plan_is_served_by_the_fast_path_with_fastapis_answer(
    client: TestClient, served_by: list[str], body: dict
) -> None:
    fast, slow = _both(client, body)
    assert served_by == ["fast", "fastapi"]
    assert fast.status_code == 200
    _same_answer(fast, slow)


def test_the_fast_path_reads_a_body_sent_in_chunks(client: TestClient, served_by: list[str]) -> None:
    import json

    text = json.dumps(FIG13).encode()
    fast = client.post("/plan", content=iter([text[:7], text[7:40], text[40:]]), headers=JSON)
    assert "content-length" not in {k.lower() for k in fast.request.headers}
    assert fast.status_code == 200 and served_by == ["fast"]
    _same_answer(fast, client.post("/plan?format=json", json=FIG13))


@pytest.mark.parametrize(
    ("content", "headers"),
    [
        (b'{"start": ', JSON),  # not JSON
        (b"", JSON),  # no body
        (b"[" * 50_000 + b"]" * 50_000, JSON),  # nested too deeply
        (b'{"start": {"x": NaN, "y": 0, "heading": 0}}', JSON),  # NaN literal
        (dict(FIG13, extra=1), JSON),  # unknown field
        (dict(FIG13, speed="fast"), JSON),  # wrong type
        (dict(FIG13, limits={}), JSON),  # missing field
        (dict(FIG13, words=["LSL", "LSL"]), JSON),  # a model validator
        (b'{"a": 1}', {"content-type": "text/plain"}),  # not JSON by its type
    ],
)
def test_what_the_fast_path_refuses_gets_fastapis_own_answer(
    client: TestClient, served_by: list[str], content: Any, headers: dict[str, str]
) -> None:
    fast, slow = _both(client, content, headers)
    assert served_by == []  # neither reached the route function
    assert 400 <= fast.status_code < 500
    _same_answer(fast, slow)


def test_other_content_types_go_to_fastapi(client: TestClient, served_by: list[str]) -> None:
    import json

    response = client.post(
        "/plan", content=json.dumps(FIG13), headers={"content-type": "application/json; charset=utf-8"}
    )
    assert response.status_code == 200 and served_by == ["fastapi"]


def test_errors_of_the_route_are_answered_by_the_apps_handlers(
    monkeypatch: pytest.MonkeyPatch, served_by: list[str]
) -> None:
    with started() as client:
        # the core's input error (a 422 naming the field), from inside the route
        _same_answer(*_both(client, dict(FIG13, sampling={"count": 10**9})))
        # a solver failure (500, logged with the request), and a bug no handler knows (500 by RequestContext)
        for error in (SolverFailure(None, "residual above tolerance"), ZeroDivisionError("bug")):

            def failing(*args, error=error, **kwargs):
                raise error

            monkeypatch.setattr(plan_route, "solve", failing)
            fast, slow = _both(client, FIG13)
            assert fast.status_code == 500 and fast.json()["code"] in ("solver_failure", "internal_error")
            _same_answer(fast, slow)
        monkeypatch.undo()
        # not ready yet: 503 with Retry-After
        client.app.state.ready = False
        try:
            fast, slow = _both(client, FIG13)
        finally:
            client.app.state.ready = True
        assert fast.status_code == 503 and fast.headers["retry-after"] == "1"
        _same_answer(fast, slow)
    assert "fast" in served_by


def test_the_fast_path_keeps_the_outer_limits_and_labels() -> None:
    import io
    import json
    import logging

    from smoothpath.service.observability import JsonFormatter

    with started(max_body_bytes=1024, api_keys=("k3y-for-the-tests-0123456789",)) as client:
        assert client.post("/plan", json=FIG13).status_code == 401  # the API key, outside
        key = {"X-API-Key": "k3y-for-the-tests-0123456789", **JSON}
        big = client.post("/plan", content=json.dumps(dict(FIG13, pad="x" * 2000)), headers=key)
        assert big.status_code == 413 and big.json()["field"] == "body"  # the body size limit, outside
        stream = io.StringIO()
        handler = logging.StreamHandler(stream)
        handler.setFormatter(JsonFormatter())
        logger = logging.getLogger("smoothpath.access")
        level = logger.level
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        try:
            ok = client.post("/plan", json=FIG13, headers={**key, "X-Request-ID": "fast-1"})
        finally:
            logger.removeHandler(handler)
            logger.setLevel(level)
        assert ok.status_code == 200 and ok.headers["x-request-id"] == "fast-1"
        (line,) = [json.loads(x) for x in stream.getvalue().splitlines() if '"fast-1"' in x]
        assert line["route"] == "/plan" and line["status"] == 200
        metrics = client.get("/metrics", headers=key).text
        assert 'smoothpath_requests_total{method="POST",route="/plan",status="200"}' in metrics


# ------------------------------------------------------------------ where plans are solved

ROUTE = dict(FIG13, waypoints=[{"x": 5.0, "y": 8.0}])
#: A two-pose plan with more samples than the event loop takes (Settings.plan_inline_samples).
MANY = dict(FIG13, sampling={"count": Settings().plan_inline_samples + 1})
#: A two-pose plan sampled by step: its count is known only once solved.
STEP = dict(FIG13, sampling={"step": 0.5})


def _where(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str]]:
    """Record (kind, place) of every solve: place is "loop" in the event loop, else the thread name."""
    import asyncio
    import threading

    seen: list[tuple[str, str]] = []
    real = plan_route.solve

    def spy(body, cache):
        try:
            asyncio.get_running_loop()
            place = "loop"
        except RuntimeError:
            place = threading.current_thread().name
        kind = (
            "route"
            if body.waypoints
            else (
                "step"
                if body.sampling and body.sampling.step
                else f"count {(body.sampling.count if body.sampling else 200):d}"
            )
        )
        seen.append((kind, place))
        return real(body, cache)

    monkeypatch.setattr(plan_route, "solve", spy)
    return seen


def test_small_two_pose_plans_are_solved_in_the_event_loop_the_others_in_the_plan_threads_and_routes_in_fastapis_pool(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    seen = _where(monkeypatch)
    default_count = {k: v for k, v in FIG13.items() if k != "sampling"}  # 200 samples
    with started(plan_threads=2) as client:
        executor = client.app.state.plan_executor
        assert executor is not None and executor._max_workers == 2
        for body in (FIG13, default_count, MANY, STEP, ROUTE):
            assert client.post("/plan", json=body).status_code == 200
    limit = Settings().plan_inline_samples
    assert [kind for kind, _ in seen] == ["count 3", "count 200", f"count {limit + 1}", "step", "route"]
    places = [place for _, place in seen]
    assert places[:2] == ["loop", "loop"]
    assert places[2].startswith("smoothpath-plan") and places[3].startswith("smoothpath-plan")
    assert places[4] != "loop" and not places[4].startswith("smoothpath-plan")
    assert client.app.state.plan_executor is None  # shut down with the app


def test_no_plan_in_the_event_loop_with_plan_inline_samples_zero(monkeypatch: pytest.MonkeyPatch) -> None:
    seen = _where(monkeypatch)
    with started(plan_inline_samples=0) as client:
        for body in (FIG13, MANY):
            assert client.post("/plan", json=body).status_code == 200
    assert [place.startswith("smoothpath-plan") for _, place in seen] == [True, True]


def test_without_plan_threads_the_larger_plans_go_to_fastapis_pool(monkeypatch: pytest.MonkeyPatch) -> None:
    seen = _where(monkeypatch)
    with started(plan_threads=0) as client:
        assert client.app.state.plan_executor is None
        for body in (FIG13, MANY):
            assert client.post("/plan", json=body).status_code == 200
    places = [place for _, place in seen]
    assert places[0] == "loop"  # small plans still in the event loop
    assert places[1] != "loop" and not places[1].startswith("smoothpath-plan")


def test_the_inline_plan_answers_as_the_plan_thread_does() -> None:
    """The same request answered in the event loop and in the plan thread: the same answer (but
    for the solve time)."""
    with started() as inline, started(plan_inline_samples=0) as threaded:
        a, b = inline.post("/plan", json=FIG13), threaded.post("/plan", json=FIG13)
    assert a.status_code == b.status_code == 200
    ja, jb = a.json(), b.json()
    ja.pop("solve_time_ms"), jb.pop("solve_time_ms")
    assert ja == jb


def test_a_route_being_solved_does_not_hold_up_two_pose_plans_nor_a_held_plan_the_event_loop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import threading

    real = plan_route.solve
    entered, release = threading.Event(), threading.Event()

    def held(body, cache):
        if body.speed == 0.5:  # the request held in the solver
            entered.set()
            assert release.wait(30), "never released"
        return real(body, cache)

    monkeypatch.setattr(plan_route, "solve", held)
    with started(plan_threads=1) as client:
        # a route (FastAPI's pool) and a two-pose plan with many samples (the plan thread): held
        # there, neither holds the event loop
        for first in (dict(ROUTE, speed=0.5), dict(MANY, speed=0.5)):
            entered.clear(), release.clear()
            answers: list = []
            thread = threading.Thread(
                target=lambda body=first, answers=answers: answers.append(client.post("/plan", json=body))
            )
            thread.start()
            try:
                assert entered.wait(30)
                assert client.get("/health").json() == {"status": "ok"}  # the event loop is free
                # a small two-pose plan (the event loop) is answered meanwhile
                done: list = []
                other = threading.Thread(target=lambda done=done: done.append(client.post("/plan", json=FIG13)))
                other.start()
                other.join(20)
                assert done and done[0].status_code == 200, "a two-pose plan waited for the held one"
                if first.get("waypoints"):
                    # the only plan thread is free: a big two-pose plan is answered while the route is solved
                    big: list = []
                    other = threading.Thread(target=lambda big=big: big.append(client.post("/plan", json=MANY)))
                    other.start()
                    other.join(20)
                    assert big and big[0].status_code == 200, "a plan in the plan thread waited for the route"
            finally:
                release.set()
                thread.join(30)
            assert answers and answers[0].status_code == 200


def test_the_fast_path_refuses_a_route_it_would_call_with_less_than_fastapi() -> None:
    from fastapi import APIRouter, Depends, Header, Query, Request

    from smoothpath.service.fastpath import PlanFastPath
    from smoothpath.service.plan_schemas import PlanRequest

    PlanFastPath(None, plan_route.route(), PlanRequest)  # the real route: fine

    def key(x_key: str = Header("")) -> str:
        return x_key

    variants = APIRouter()

    @variants.post("/plan")
    def with_a_dependency(
        body: PlanRequest, request: Request, output: str | None = Query(None, alias="format"), who: str = Depends(key)
    ):
        raise AssertionError

    @variants.post("/plan")
    def with_a_header(
        body: PlanRequest, request: Request, output: str | None = Query(None, alias="format"), trace: str = Header("")
    ):
        raise AssertionError

    @variants.post("/plan")
    def with_another_body(body: dict, request: Request, output: str | None = Query(None, alias="format")):
        raise AssertionError

    for route in variants.routes:
        with pytest.raises(RuntimeError, match="PlanFastPath"):
            PlanFastPath(None, route, PlanRequest)
