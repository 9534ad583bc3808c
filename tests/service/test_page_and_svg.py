"""GET / (the planner page and its static files) and POST /plan?format=svg, without a browser.

The browser tests (tests/browser) drive the page itself; these check what the
server sends: a self-contained page (nothing fetched from elsewhere), files shipped
inside the package, and an SVG answer that parses as XML and draws the answer.
"""

from __future__ import annotations

import math
import re
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from smoothpath.service import svg
from smoothpath.service.routes.page import WEB_DIR

ROOT = Path(__file__).resolve().parents[2]
SVG_NS = "{http://www.w3.org/2000/svg}"
FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": 0.5235987755982988},
    "goal": {"x": 0.0, "y": 10.0, "heading": 1.0471975511965976},
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
    "sampling": {"count": 300},
}
ROUTE = {
    "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "goal": {"x": 20.0, "y": 0.0, "heading": 0.0},
    "waypoints": [{"x": 6.0, "y": 5.0}, {"x": 13.0, "y": -4.0}],
    "limits": {"max_curvature": 0.8},
    "sampling": {"count": 250},
}


def _points(d: str) -> list[tuple[float, float]]:
    assert re.fullmatch(r"(?:[ML]-?[0-9.]+ -?[0-9.]+)+", d), d[:200]
    return [(float(x), float(y)) for x, y in re.findall(r"[ML](-?[0-9.]+) (-?[0-9.]+)", d)]


def _polyline_length(points) -> float:
    return sum(math.dist(a, b) for a, b in zip(points[:-1], points[1:]))


# ------------------------------------------------------------------------ page --
def test_get_root_serves_the_planner_page(client: TestClient) -> None:
    response = client.get("/")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/html")
    html = response.text
    assert "<title>smoothpath planner</title>" in html
    for asset in re.findall(r'(?:src|href)="(web/[^"]+)"', html):
        served = client.get(f"/{asset}")
        assert served.status_code == 200, asset
        assert served.content == (WEB_DIR / asset.removeprefix("web/")).read_bytes()
    assert client.get("/web/planner.js").headers["content-type"].startswith("text/javascript")
    assert client.get("/web/planner.css").headers["content-type"].startswith("text/css")


def test_the_page_is_self_contained(client: TestClient) -> None:
    """No CDN, no outside fetch: the only absolute URL in the page's files is the SVG namespace."""
    files = sorted(WEB_DIR.iterdir())
    assert {f.name for f in files} >= {"index.html", "planner.js", "plot.js", "dubins.js", "planner.css"}
    for path in files:
        text = path.read_text(encoding="utf-8")
        urls = set(re.findall(r"(?:https?:)?//[a-z0-9.-]+\.[a-z]{2,}[^\s\"')]*", text, re.I))
        assert urls <= {"http://www.w3.org/2000/svg"}, (path.name, urls)
        assert "@import" not in text and "import(" not in text
    js_imports = re.findall(r'from\s+"([^"]+)"', (WEB_DIR / "planner.js").read_text(encoding="utf-8"))
    assert js_imports and all(name.startswith("./") and (WEB_DIR / name[2:]).is_file() for name in js_imports)
    # it calls the service's own endpoints, relative to where it is served
    script = (WEB_DIR / "planner.js").read_text(encoding="utf-8")
    assert 'post("plan"' in script and 'post("profile"' in script


def test_the_page_files_ship_inside_the_package() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    patterns = config["tool"]["setuptools"]["package-data"]["smoothpath.service"]
    assert WEB_DIR == ROOT / "service" / "web"
    for path in WEB_DIR.rglob("*"):
        if path.is_file():
            relative = path.relative_to(ROOT / "service")
            assert any(relative.match(pattern) for pattern in patterns), f"{relative} is not package data"


def test_unknown_static_files_are_a_json_404_and_the_page_is_not_in_the_api(client: TestClient) -> None:
    response = client.get("/web/nope.js")
    assert response.status_code == 404
    assert response.json()["code"] == "not_found"
    paths = client.app.openapi()["paths"]
    assert "/" not in paths and not any(p.startswith("/web") for p in paths)


def test_make_test_installs_the_browser_and_its_driver() -> None:
    makefile = (ROOT / "Makefile").read_text(encoding="utf-8")
    assert re.search(r"^test:.*\bbrowser-deps\b", makefile, re.M)
    recipe = makefile.split("\nbrowser-deps:", 1)[1].split("\n\n", 1)[0]
    assert "apt-get install" in recipe and "chromium" in recipe and "exit 1" in recipe
    extra = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["optional-dependencies"][
        "test"
    ]
    (playwright,) = [req for req in extra if req.startswith("playwright")]
    assert re.fullmatch(r"playwright>=1\.\d+,<2", playwright)


# ------------------------------------------------------------------------- svg --
@pytest.mark.parametrize("how", ["query", "accept"])
def test_plan_as_svg_parses_and_draws_the_path(client: TestClient, how: str) -> None:
    if how == "query":
        response = client.post("/plan?format=svg", json=FIG13)
    else:
        response = client.post("/plan", json=FIG13, headers={"Accept": "image/svg+xml"})
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith("image/svg+xml")
    assert "accept" in response.headers["vary"].lower()
    root = ET.fromstring(response.content)
    assert root.tag == f"{SVG_NS}svg"
    answer = client.post("/plan", json=FIG13).json()

    smooth = root.find(f".//{SVG_NS}path[@id='smooth-path']")
    assert smooth is not None
    points = _points(smooth.get("d"))
    assert len(points) == FIG13["sampling"]["count"]
    xs, ys = answer["samples"]["x"], answer["samples"]["y"]
    # equal axis scales, y up
    scale_x = (max(p[0] for p in points) - min(p[0] for p in points)) / (max(xs) - min(xs))
    scale_y = (max(p[1] for p in points) - min(p[1] for p in points)) / (max(ys) - min(ys))
    assert scale_x == pytest.approx(scale_y, rel=1e-3)
    assert points[-1][1] < points[0][1]
    # the dashed Dubins reference is the answer's: its drawn length is dubins.length
    dubins = root.find(f".//{SVG_NS}path[@id='dubins-path']")
    assert dubins is not None
    drawn = _polyline_length(_points(dubins.get("d"))) / scale_x
    assert drawn == pytest.approx(answer["dubins"]["length"], rel=2e-3)
    assert _polyline_length(points) / scale_x == pytest.approx(answer["length"], rel=2e-3)
    # start and goal arrows, a labelled metre grid, the key numbers
    for name in ("start", "goal"):
        assert root.find(f".//{SVG_NS}g[@id='{name}']/{SVG_NS}path") is not None
    labels = [t.text for t in root.iter(f"{SVG_NS}text")]
    assert "x (m)" in labels and "y (m)" in labels and "0" in labels
    title = root.find(f"{SVG_NS}title").text
    assert answer["word"] in title and f"{answer['length']:.6g}" in title
    caption = root.find(f"{SVG_NS}desc").text
    assert "|dκ/ds| ≤ 1 1/m²," in caption  # asked for
    assert "|d²κ/ds²| ≤ 6.772 1/m³ (none set" in caption  # not asked: what the transition implies
    assert "within limits: yes" in caption


def test_a_route_as_svg_draws_the_via_points_and_the_reference_through_them(client: TestClient) -> None:
    response = client.post("/plan?format=svg", json=ROUTE)
    assert response.status_code == 200, response.text
    root = ET.fromstring(response.content)
    answer = client.post("/plan", json=ROUTE).json()
    vias = root.findall(f".//{SVG_NS}circle[@class='via']")
    assert len(vias) == len(ROUTE["waypoints"])
    smooth = _points(root.find(f".//{SVG_NS}path[@id='smooth-path']").get("d"))
    scale = _polyline_length(smooth) / answer["length"]
    # each via point is drawn on the smooth path
    for circle in vias:
        c = (float(circle.get("cx")), float(circle.get("cy")))
        assert min(math.dist(c, p) for p in smooth) < 0.05 * scale + 1.0
    dubins = _points(root.find(f".//{SVG_NS}path[@id='dubins-path']").get("d"))
    assert _polyline_length(dubins) / scale == pytest.approx(answer["dubins"]["length"], rel=5e-3)


@pytest.mark.parametrize(
    ("accept", "expect_svg"),
    [
        (None, False),
        ("*/*", False),
        ("application/json", False),
        ("image/svg+xml", True),
        ("image/svg+xml, application/json;q=0.5", True),
        ("application/json, image/svg+xml", False),  # a tie keeps JSON
        ("application/json;q=0.2, image/svg+xml;q=0.9", True),
        ("image/svg+xml;q=0", False),
        ("image/svg+xml;q=nope", False),
        ("text/html,image/*;q=0.9,*/*;q=0.8", True),
    ],
)
def test_accept_negotiation(accept: str | None, expect_svg: bool) -> None:
    assert svg.wants_svg(None, accept) is expect_svg
    assert svg.wants_svg("json", accept) is False
    assert svg.wants_svg("svg", accept) is True


def test_accept_parses_are_cached_only_for_short_headers_and_are_read_only() -> None:
    svg._cached_q.cache_clear()
    short = "application/vnd.smoothpath.base64+json, application/json;q=0.9"
    assert svg._accept_q(short) == {"application/vnd.smoothpath.base64+json": 1.0, "application/json": 0.9}
    assert svg._accept_q(short) is svg._accept_q(short)  # parsed once
    with pytest.raises(TypeError):
        svg._accept_q(short)["application/json"] = 1.0  # type: ignore[index]  # shared: read-only
    long = "image/svg+xml;q=0.9, " + ", ".join(f"application/x-{i};q=0.1" for i in range(100))
    assert len(long) > svg._CACHED_ACCEPT
    before = svg._cached_q.cache_info().currsize
    assert svg._accept_q(long)["image/svg+xml"] == 0.9 and svg.wants_svg(None, long)
    assert svg._cached_q.cache_info().currsize == before  # a long header is parsed, not kept
    for i in range(3 * svg._ACCEPT_CACHE):  # many distinct headers: the cache stays bounded
        svg._accept_q(f"application/x-{i}")
    assert svg._cached_q.cache_info().currsize == svg._ACCEPT_CACHE


def test_format_json_wins_over_accept_and_errors_stay_json(client: TestClient) -> None:
    response = client.post("/plan?format=json", json=FIG13, headers={"Accept": "image/svg+xml"})
    assert response.status_code == 200 and response.headers["content-type"].startswith("application/json")
    assert response.json()["word"]
    response = client.post("/plan?format=png", json=FIG13)
    assert response.status_code == 422
    assert response.json()["message"].startswith("format: ")
    bad = {**FIG13, "limits": {"max_curvature": 0}}
    response = client.post("/plan?format=svg", json=bad)
    assert response.status_code == 422 and response.headers["content-type"].startswith("application/json")
    assert response.json()["message"].startswith("limits.max_curvature: ")


def test_the_svg_answer_refuses_non_finite_numbers(client: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    from smoothpath.service.routes import plan as plan_route

    real = plan_route.build_answer

    def broken(*args, **kwargs):
        answer = real(*args, **kwargs)
        answer["samples"]["x"][3] = math.nan
        return answer

    monkeypatch.setattr(plan_route, "build_answer", broken)
    response = client.post("/plan?format=svg", json=FIG13)
    assert response.status_code == 500
    assert response.json()["code"] == "internal_error"


def test_the_plan_operation_documents_the_svg_answer(client: TestClient) -> None:
    operation = client.app.openapi()["paths"]["/plan"]["post"]
    (param,) = [p for p in operation["parameters"] if p["name"] == "format"]
    assert param["in"] == "query" and "svg" in param["description"]
    content = operation["responses"]["200"]["content"]
    assert content["image/svg+xml"]["schema"]["type"] == "string"
    # the JSON answer of either frame (local, wgs84), and the GeoJSON one
    refs = {r["$ref"].rsplit("/", 1)[1] for r in content["application/json"]["schema"]["anyOf"]}
    assert refs == {"PlanResponse", "GeoPlanResponse"}
    assert content["application/geo+json"]["schema"]["type"] == "object"
