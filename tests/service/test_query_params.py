"""The solver routes' query strings are strict: a parameter a route does not declare, or one given
twice, is a 422 naming it (service/query_params.py); declared ones, other methods and other routes
are as before."""

from __future__ import annotations

import math

import pytest
from fastapi import APIRouter, FastAPI, Query
from fastapi.testclient import TestClient
from pydantic import BaseModel

from smoothpath.service.app import create_app
from smoothpath.service.query_params import QueryParams, body_fields, declared_query_params
from smoothpath.service.routes import batch, plan, profile
from smoothpath.service.settings import Settings

PLAN = {
    "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "goal": {"x": 6.0, "y": 2.0, "heading": math.radians(40)},
    "limits": {"max_curvature": 1.0},
    "sampling": {"count": 5},
}
BODIES = {"/plan": PLAN, "/plan/batch": {"items": [PLAN]}, "/profile": {"limits": {"max_curvature": 1.0}}}
SHAPE = {"code", "message", "field", "detail"}


class Body(BaseModel):
    """The body of a route made up for a test (at module level: its annotation is read by name)."""

    a: int


def _refused(response, name: str) -> dict:
    assert response.status_code == 422, response.text
    payload = response.json()
    assert set(payload) == SHAPE and payload["code"] == "invalid_input" and payload["field"] == name, payload
    assert payload["detail"][0]["loc"] == ["query", name] and payload["message"].startswith(f"{name}: "), payload
    return payload


@pytest.mark.parametrize(
    ("path", "query", "name", "takes"),
    [
        ("/plan", "fromat=svg", "fromat", "format"),
        ("/plan", "format=svg&debug=1", "debug", "format"),
        ("/plan/batch", "format=columnar", "format", "none"),
        ("/plan/batch", "samples=true", "samples", "none"),
        ("/profile", "kind", "kind", "none"),
        ("/plan", "x%20y=1", "x y", "format"),  # names are read percent-decoded, as FastAPI reads them
    ],
)
def test_a_query_parameter_the_route_does_not_take_is_refused_naming_it(client, path, query, name, takes) -> None:
    payload = _refused(client.post(f"{path}?{query}", json=BODIES[path]), name)
    assert payload["detail"][0]["type"] == "extra_forbidden", payload
    assert f"the query parameters of {path}: {takes}" in payload["message"], payload
    # a body field sent in the query is named as one: the batch's format is its body's "format"
    is_field = name in {"format", "samples", "kind"}
    assert (f"{name} is a field of the body" in payload["message"]) == is_field, payload


def test_a_query_parameter_given_twice_is_refused() -> None:
    with TestClient(create_app(Settings()), raise_server_exceptions=False) as client:
        for query in ("format=svg&format=json", "format=json&format=json", "format=svg&format="):
            payload = _refused(client.post(f"/plan?{query}", json=PLAN), "format")
            assert payload["detail"][0]["type"] == "invalid_input" and "Given 2 times" in payload["message"]


def test_declared_parameters_other_methods_and_other_routes_are_as_before(client) -> None:
    svg = client.post("/plan?format=svg", json=PLAN)
    assert svg.status_code == 200 and svg.headers["content-type"].startswith("image/svg+xml")
    geo = client.post("/plan?format=geojson", json=PLAN)
    assert geo.status_code == 200 and geo.json()["type"] == "FeatureCollection"
    for path, body in BODIES.items():
        for query in ("", "&", "=x", "&&=1"):  # an empty query string; pairs without a name name nothing
            assert client.post(f"{path}?{query}", json=body).status_code == 200, (path, query)
    bad_value = client.post("/plan?format=png", json=PLAN)  # a declared parameter: FastAPI's own check
    assert bad_value.status_code == 422 and bad_value.json()["detail"][0]["type"] == "literal_error"
    assert client.get("/plan?x=1").status_code == 405  # another method: not this check's
    assert client.get("/health?x=1").status_code == 200
    assert client.get("/?v=2").status_code == 200 and client.get("/web/planner.js?v=2").status_code == 200


def test_the_api_key_is_asked_first() -> None:
    key = "query-params-test-key"
    with TestClient(create_app(Settings(api_keys=(key,))), raise_server_exceptions=False) as client:
        assert client.post("/plan?fromat=svg", json=PLAN).status_code == 401
        _refused(client.post("/plan?fromat=svg", json=PLAN, headers={"x-api-key": key}), "fromat")


def test_the_declared_names_and_body_fields_come_from_the_routes() -> None:
    routes = [*plan.router.routes, *batch.router.routes, *profile.router.routes]
    assert declared_query_params(routes) == {
        "/plan": frozenset({"format"}),
        "/plan/batch": frozenset(),
        "/profile": frozenset(),
    }
    fields = body_fields(routes)
    assert {"start", "goal", "limits", "waypoints", "frame", "obstacles"} <= fields["/plan"]  # local and wgs84
    assert {"items", "format", "samples"} <= fields["/plan/batch"] and "kind" in fields["/profile"]

    router = APIRouter()

    @router.post("/plan")
    def endpoint(body: Body, depth: int = Query(0, alias="max-depth")) -> dict:
        return {"a": body.a, "depth": depth}

    app = FastAPI()
    app.include_router(router)
    app.add_middleware(QueryParams, routes=router.routes)
    with TestClient(app) as client:  # a parameter added to a route is taken with it, by its alias
        assert client.post("/plan?max-depth=3", json={"a": 1}).json() == {"a": 1, "depth": 3}
        refused = _refused(client.post("/plan?depth=3", json={"a": 1}), "depth")
        assert "the query parameters of /plan: max-depth)" in refused["message"], refused
        assert "a is a field" in _refused(client.post("/plan?a=1", json={"a": 1}), "a")["message"]
