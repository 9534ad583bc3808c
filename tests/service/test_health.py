"""Liveness and readiness."""

from __future__ import annotations

from fastapi.testclient import TestClient

from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings


def test_health_is_ok(client: TestClient) -> None:
    response = client.get("/health")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("application/json")
    assert response.json() == {"status": "ok"}


def test_ready_after_start_up_reports_cache_stats(client: TestClient) -> None:
    response = client.get("/ready")
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "ready"
    assert set(body) == {"status", "hits", "misses", "size", "maxsize"}
    assert all(isinstance(body[key], int) for key in ("hits", "misses", "size", "maxsize"))
    assert body["maxsize"] == Settings().pose_table_cache_size
    assert 1 <= body["size"] <= body["maxsize"]  # the warm-up shape is in the cache
    assert body["misses"] >= 1


def test_ready_is_503_before_start_up() -> None:
    app = create_app(Settings())
    test_client = TestClient(app, raise_server_exceptions=False)  # not entered: the lifespan has not run
    assert app.state.ready is False
    assert test_client.get("/health").json() == {"status": "ok"}
    response = test_client.get("/ready")
    assert response.status_code == 503
    assert response.json() == {"status": "not_ready"}


def test_profile_is_503_before_start_up() -> None:
    test_client = TestClient(create_app(Settings()), raise_server_exceptions=False)
    response = test_client.post("/profile", json={"limits": {"max_curvature": 1.0}})
    assert response.status_code == 503
    assert response.json()["code"] == "not_ready"


def test_start_up_sets_cache_and_ready_and_shutdown_clears_ready() -> None:
    app = create_app(Settings(pose_table_cache_size=3))
    with TestClient(app) as test_client:
        assert app.state.ready is True
        assert app.state.cache.stats()["maxsize"] == 3
        assert test_client.get("/ready").json()["maxsize"] == 3
    assert app.state.ready is False
