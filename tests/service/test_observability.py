"""Request ids, JSON logs, optional API keys, CORS and GET /metrics."""

from __future__ import annotations

import io
import json
import logging
import math
import re
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
from fastapi.testclient import TestClient

import smoothpath.service.routes.plan as plan_route
from smoothpath.core.errors import SolverFailure
from smoothpath.service.app import create_app
from smoothpath.service.observability import JsonFormatter, log_config
from smoothpath.service.settings import Settings, SettingsError

FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
    "sampling": {"count": 3},
}
KEY = "k3y-for-the-tests-0123456789"
SHAPE = {"code", "message", "field", "detail"}


@contextmanager
def started(**overrides) -> Iterator[TestClient]:
    app = create_app(Settings(**overrides))
    with TestClient(app, raise_server_exceptions=False) as client:
        yield client


@contextmanager
def json_log(name: str = "smoothpath") -> Iterator[io.StringIO]:
    """The JSON lines written to logger ``name`` meanwhile (formatted when written, as in production)."""
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    handler.setFormatter(JsonFormatter())
    logger = logging.getLogger(name)
    level = logger.level
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        yield stream
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


def _lines(stream: io.StringIO) -> list[dict]:
    return [json.loads(line) for line in stream.getvalue().splitlines() if line.strip()]


# ------------------------------------------------------------------ request ids and logs


def test_every_answer_carries_a_request_id(client: TestClient) -> None:
    for response in (
        client.get("/health"),
        client.get("/nope"),
        client.post("/plan", json=FIG13),
        client.post("/plan", json={"limits": {}}),
    ):
        assert re.fullmatch(r"[0-9a-f]{32}", response.headers["x-request-id"]), response.headers
    first, second = client.get("/health"), client.get("/health")
    assert first.headers["x-request-id"] != second.headers["x-request-id"]


def test_a_valid_request_id_is_echoed_and_an_invalid_one_replaced(client: TestClient) -> None:
    assert client.get("/health", headers={"X-Request-ID": "abc-123.x:y_z"}).headers["x-request-id"] == "abc-123.x:y_z"
    for bad in ("a" * 129, "has space", 'quote"', ""):
        echoed = client.get("/health", headers={"X-Request-ID": bad}).headers["x-request-id"]
        assert echoed != bad and re.fullmatch(r"[0-9a-f]{32}", echoed)


def test_refusals_of_the_outer_middlewares_carry_the_request_id_too() -> None:
    with started(max_body_bytes=1024) as client:
        response = client.post("/plan", content=b"x" * 2048, headers={"X-Request-ID": "big-one"})
        assert response.status_code == 413 and response.headers["x-request-id"] == "big-one"


def test_the_access_log_is_one_json_line_per_request_with_its_id(client: TestClient) -> None:
    with json_log("smoothpath.access") as stream:
        client.post("/plan", json=FIG13, headers={"X-Request-ID": "access-1"})
    (line,) = [entry for entry in _lines(stream) if entry.get("request_id") == "access-1"]
    assert line["method"] == "POST" and line["path"] == "/plan" and line["route"] == "/plan"
    assert line["status"] == 200 and line["duration_ms"] > 0 and line["level"] == "info"
    assert line["logger"] == "smoothpath.access" and line["time"].endswith("+00:00")


def test_a_solver_failure_is_logged_as_json_with_the_request_and_its_id(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    def failing(*args, **kwargs):
        raise SolverFailure(None, "residual 1e-3 above tolerance")

    monkeypatch.setattr(plan_route, "solve", failing)
    with json_log() as stream:
        response = client.post("/plan", json=dict(FIG13, speed=2.5), headers={"X-Request-ID": "fail-7"})
    assert response.status_code == 500 and response.json()["code"] == "solver_failure"
    assert "residual" not in response.text and response.headers["x-request-id"] == "fail-7"
    (entry,) = [e for e in _lines(stream) if e["logger"] == "smoothpath.service"]
    assert entry["level"] == "error" and entry["request_id"] == "fail-7"
    assert "SolverFailure" in entry["message"] and '"speed":2.5' in entry["message"]
    assert "Traceback" in entry["exception"]  # the traceback is for the log only


def test_an_unhandled_bug_is_a_500_in_the_error_shape_with_the_request_id(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(*args, **kwargs):
        raise ZeroDivisionError("secret internals at /work/main/core/planner.py")

    monkeypatch.setattr(plan_route, "solve", broken)
    with started() as client, json_log() as stream:
        response = client.post("/plan", json=FIG13, headers={"X-Request-ID": "bug-1"})
    assert response.status_code == 500
    assert response.json() == {"code": "internal_error", "message": "internal error", "field": None, "detail": None}
    assert response.headers["x-request-id"] == "bug-1"
    assert "secret" not in response.text and "planner.py" not in response.text
    logged = [e for e in _lines(stream) if e.get("request_id") == "bug-1" and e["level"] == "error"]
    assert logged and "ZeroDivisionError" in logged[0]["message"] and "Traceback" in logged[0]["exception"]


def test_log_config_formats_every_handler_as_json_or_text() -> None:
    config = log_config("info", "json")
    assert all(f == {"()": "smoothpath.service.observability.JsonFormatter"} for f in config["formatters"].values())
    assert config["loggers"]["smoothpath"]["level"] == "INFO"
    text = log_config("debug", "text")
    assert "()" not in text["formatters"]["default"] or "JsonFormatter" not in str(text["formatters"])
    with pytest.raises(SettingsError, match="SMOOTHPATH_LOG_FORMAT"):
        Settings.from_env({"SMOOTHPATH_LOG_FORMAT": "xml"})


# ------------------------------------------------------------------ API keys


def test_authentication_is_off_by_default(client: TestClient) -> None:
    assert client.post("/plan", json=FIG13).status_code == 200
    assert client.get("/metrics").status_code == 200


def test_with_api_keys_every_route_but_the_probes_needs_a_key() -> None:
    with started(api_keys=(KEY, "another-key-of-16+chars")) as client:
        for call in (
            lambda h: client.post("/plan", json=FIG13, headers=h),
            lambda h: client.post("/plan/batch", json={"items": [FIG13]}, headers=h),
            lambda h: client.get("/metrics", headers=h),
            lambda h: client.get("/openapi.json", headers=h),
        ):
            for headers in ({}, {"X-API-Key": "wrong-key-wrong-key"}, {"Authorization": f"Basic {KEY}"}):
                response = call(headers)
                assert response.status_code == 401, response.text
                assert set(response.json()) == SHAPE and response.json()["code"] == "unauthorized"
                assert response.headers["www-authenticate"].startswith("Bearer")
                assert KEY not in response.text
            assert call({"X-API-Key": KEY}).status_code == 200
            assert call({"Authorization": f"Bearer {KEY}"}).status_code == 200
            assert call({"X-API-Key": "another-key-of-16+chars"}).status_code == 200
        assert client.get("/health").status_code == 200
        assert client.get("/ready").status_code == 200


def test_with_api_keys_the_page_and_its_files_open_without_one_and_nothing_else_does() -> None:
    with started(api_keys=(KEY,)) as client:
        for path in ("/", "/web/planner.js", "/web/planner.css", "/web/favicon.svg"):
            assert client.get(path).status_code == 200, path
            assert client.head(path).status_code != 401, path  # past the key check (GET / has no HEAD: 405)
        page = client.get("/").text
        assert 'id="api-key"' in page  # the page can ask for the key
        for method, path in (
            ("POST", "/"),
            ("POST", "/web/planner.js"),
            ("GET", "/web/../metrics"),
            ("GET", "/web/..%2Fmetrics"),
            ("GET", "/webx"),
            ("GET", "/openapi.json"),
            ("GET", "/metrics"),
        ):
            response = client.request(method, path)
            assert response.status_code == 401, (method, path, response.status_code)
        assert client.get("/web/no-such-file.js").status_code == 404  # open, and simply not there


def test_api_keys_come_from_the_environment_and_are_never_shown() -> None:
    settings = Settings.from_env({"SMOOTHPATH_API_KEYS": f" {KEY} , second-key-0123456789 ,"})
    assert settings.api_keys == (KEY, "second-key-0123456789")
    assert KEY not in repr(settings)
    for bad in ("short", "has space in the key!!", "\x00" * 20):
        with pytest.raises(SettingsError, match="SMOOTHPATH_API_KEYS"):
            Settings(api_keys=(bad,))


# ------------------------------------------------------------------ CORS


def test_cors_is_off_by_default(client: TestClient) -> None:
    response = client.post("/plan", json=FIG13, headers={"Origin": "https://ops.example"})
    assert "access-control-allow-origin" not in response.headers


def test_cors_origins_get_the_cors_headers_and_a_preflight_needs_no_key() -> None:
    with started(cors_origins=("https://ops.example",), api_keys=(KEY,)) as client:
        preflight = client.options(
            "/plan",
            headers={
                "Origin": "https://ops.example",
                "Access-Control-Request-Method": "POST",
                "Access-Control-Request-Headers": "content-type, x-api-key",
            },
        )
        assert preflight.status_code == 200, preflight.text
        assert preflight.headers["access-control-allow-origin"] == "https://ops.example"
        assert "x-api-key" in preflight.headers["access-control-allow-headers"].lower()
        ok = client.post("/plan", json=FIG13, headers={"Origin": "https://ops.example", "X-API-Key": KEY})
        assert ok.status_code == 200 and ok.headers["access-control-allow-origin"] == "https://ops.example"
        assert "x-request-id" in ok.headers["access-control-expose-headers"].lower()
        refused = client.post("/plan", json=FIG13, headers={"Origin": "https://ops.example"})
        assert refused.status_code == 401 and refused.headers["access-control-allow-origin"] == "https://ops.example"
        other = client.post("/plan", json=FIG13, headers={"Origin": "https://evil.example", "X-API-Key": KEY})
        assert "access-control-allow-origin" not in other.headers
    assert Settings.from_env({"SMOOTHPATH_CORS_ORIGINS": "https://a.example/, *"}).cors_origins == (
        "https://a.example",
        "*",
    )
    with pytest.raises(SettingsError, match="SMOOTHPATH_CORS_ORIGINS"):
        Settings(cors_origins=("ops.example",))


# ------------------------------------------------------------------ metrics


def _sample(text: str, name: str, **labels: str) -> float:
    total = 0.0
    for line in text.splitlines():
        if line.startswith("#") or not line.startswith(name):
            continue
        series, _, value = line.rpartition(" ")
        metric, _, rest = series.partition("{")
        if metric != name:
            continue
        found = dict(re.findall(r'(\w+)="([^"]*)"', rest))
        if all(found.get(k) == v for k, v in labels.items()):
            total += float(value)
    return total


def test_metrics_count_requests_latency_solve_time_and_the_cache(client: TestClient) -> None:
    before = client.get("/metrics").text
    for _ in range(3):
        assert client.post("/plan", json=FIG13).status_code == 200
    assert client.post("/plan", json={"limits": {}}).status_code == 422
    assert client.get("/no/such/path").status_code == 404
    assert client.get("/web/planner.js").status_code == 200  # the page's files, by their mount
    assert client.get("/web/no-such-file.js").status_code == 404
    assert client.get("/docs-assets/swagger-ui.css").status_code == 200
    response = client.get("/metrics")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/plain; version=0.0.4")
    after = response.text

    def delta(name: str, **labels: str) -> float:
        return _sample(after, name, **labels) - _sample(before, name, **labels)

    assert delta("smoothpath_requests_total", route="/plan", method="POST", status="200") == 3
    assert delta("smoothpath_requests_total", route="/plan", method="POST", status="422") == 1
    assert delta("smoothpath_requests_total", route="unmatched", method="GET", status="404") == 1
    assert delta("smoothpath_requests_total", route="/web", method="GET", status="200") == 1
    assert delta("smoothpath_requests_total", route="/web", method="GET", status="404") == 1
    assert delta("smoothpath_requests_total", route="/docs-assets", method="GET", status="200") == 1
    assert delta("smoothpath_request_duration_seconds_count", route="/plan", method="POST", status="200") == 3
    assert (
        delta("smoothpath_request_duration_seconds_bucket", route="/plan", method="POST", status="200", le="+Inf") == 3
    )
    assert delta("smoothpath_solve_duration_seconds_count", route="/plan") == 3
    assert delta("smoothpath_pose_table_cache_hits_total") >= 3
    assert _sample(after, "smoothpath_pose_table_cache_size") >= 1
    assert _sample(after, "smoothpath_pose_table_cache_maxsize") == Settings().pose_table_cache_size
    assert "smoothpath_solver_requests_in_flight" in after
    assert "/no/such/path" not in after and "planner.js" not in after  # paths do not become series


def test_metrics_is_in_the_openapi_document_as_text() -> None:
    operation = create_app().openapi()["paths"]["/metrics"]["get"]
    assert "text/plain; version=0.0.4; charset=utf-8" in operation["responses"]["200"]["content"]


def test_the_metrics_of_several_workers_are_summed(tmp_path, monkeypatch: pytest.MonkeyPatch) -> None:
    """prometheus-client's multiprocess mode, as python -m smoothpath.service sets it up for workers > 1."""
    import subprocess
    import sys

    code = "import smoothpath.service.metrics as m\nm.observe_request('/plan', 'POST', 200, 0.01)\nm.set_in_flight(2)\n"
    env = {"PROMETHEUS_MULTIPROC_DIR": str(tmp_path), "PATH": "/usr/bin:/bin"}
    for _ in range(2):  # two 'workers', one after the other, each its own process
        subprocess.run([sys.executable, "-c", code], check=True, env={**env, "PYTHONPATH": ":".join(sys.path)})
    monkeypatch.setenv("PROMETHEUS_MULTIPROC_DIR", str(tmp_path))
    from smoothpath.service import metrics

    text = metrics.render().decode()
    assert _sample(text, "smoothpath_requests_total", route="/plan", method="POST", status="200") == 2
    # both writers have exited: their live gauges are dropped by the next worker that starts
    metrics.reap_dead_workers()
    assert _sample(metrics.render().decode(), "smoothpath_solver_requests_in_flight") == 0


def test_two_workers_reaping_the_same_dead_worker_do_not_fail_start_up(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # workers that start together both find the live-gauge files of a dead one: the second to remove
    # them must not fail its start-up (prometheus_client raises FileNotFoundError for the file gone)
    from prometheus_client import multiprocess

    from smoothpath.service import metrics

    (tmp_path / "gauge_livesum_999999.db").write_bytes(b"")
    monkeypatch.setenv(metrics.MULTIPROC_ENV, str(tmp_path))
    monkeypatch.setattr(metrics, "_alive", lambda pid: pid != 999999)
    removed: list[int] = []

    def already_removed(pid, path):
        removed.append(pid)
        raise FileNotFoundError(f"{path}/gauge_livesum_{pid}.db")

    monkeypatch.setattr(multiprocess, "mark_process_dead", already_removed)
    metrics.reap_dead_workers()
    assert removed == [999999]
