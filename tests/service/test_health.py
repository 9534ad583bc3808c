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


def test_head_of_a_get_route_is_its_get_without_the_body(client: TestClient) -> None:
    """RFC 9110: a HEAD answers the GET's status and headers, no body (the probes, the page, the
    metrics, the static files, the contract); a target without a GET answers HEAD as it answers GET."""
    for path in ("/health", "/ready", "/", "/metrics", "/web/planner.js", "/openapi.json"):
        got, head = client.get(path), client.head(path)
        assert head.status_code == got.status_code == 200, path
        assert head.content == b"" and int(head.headers["content-length"]) > 0, path
        if path != "/metrics":  # (its text counts the requests, this GET among them)
            assert int(head.headers["content-length"]) == len(got.content), path
        assert head.headers["content-type"] == got.headers["content-type"], path
    for path, status in (("/plan", 405), ("/plan/batch", 405), ("/no/such/path", 404)):
        got, head = client.get(path), client.head(path)
        assert head.status_code == got.status_code == status and head.content == b"", path
        assert head.headers.get("allow") == got.headers.get("allow"), path
    samples = [line for line in client.get("/metrics").text.splitlines() if 'method="HEAD"' in line]
    assert any('route="/health",status="200"' in line for line in samples)  # labelled by its route


def test_head_on_the_real_server_keeps_the_connection(running_service) -> None:
    """uvicorn sends no body for a HEAD: the next request on the same connection is answered."""
    import httpx

    with running_service() as service, httpx.Client(base_url=service.base) as http:
        for _ in range(2):
            head = http.head("/health")
            assert head.status_code == 200 and head.content == b"" and head.headers["content-length"] == "15"
            assert http.get("/health").json() == {"status": "ok"}
        assert http.head("/plan").status_code == 405 and http.head("/").status_code == 200
