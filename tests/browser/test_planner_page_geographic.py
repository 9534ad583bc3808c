"""The planner page showing a geographic answer: WGS 84 poses, the mission's plane with latitude and
longitude tick labels (no map tiles), dragging in it, and the GeoJSON download."""

from __future__ import annotations

import json
import re

import pytest
from test_planner_page import assert_no_console_errors, centre, last_plan, open_planner, path_points, settle, text


def choose_wgs84(page) -> None:
    n = len(page.log.responses)
    page.select_option("#frame", "wgs84")
    settle(page, n)


def test_the_page_plans_and_draws_a_geographic_mission(page, artifacts) -> None:
    open_planner(page)
    choose_wgs84(page)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    assert body["frame"] == "wgs84" and set(body["start"]) == {"lat", "lon", "course"}
    assert body["limits"]["max_curvature"] == 0.05  # the geographic defaults
    assert page.input_value("#start-x") == str(body["start"]["lat"]) and "lat" in text(page, "#col-x")
    # the path is drawn from the answer's plane, one vertex a sample
    assert len(path_points(page.get_attribute("#smooth-path", "d"))) == len(answer["samples"]["x"])
    # the axes are labelled in degrees: longitude under the plot, latitude inside its left edge
    xt = [float(t) for t in page.locator("#plane .grid .x-tick").all_text_contents()]
    yt = [float(t) for t in page.locator("#plane .grid .y-tick").all_text_contents()]
    lon = answer["samples"]["lon"]
    assert len(xt) >= 4 and len(yt) >= 3
    assert xt == sorted(xt) and yt == sorted(yt)
    assert min(xt) <= min(lon) + 0.01 and max(xt) >= max(lon) - 0.01 and all(8.5 < v < 8.6 for v in xt)
    assert all(47.3 < v < 47.45 for v in yt)
    assert "latitude" in page.locator("#plane").text_content()
    # the frame's numbers
    assert "transverse Mercator" in text(page, "#num-frame")
    assert str(answer["frame"]["centre"]["lat"]) in text(page, "#num-frame")
    end = text(page, "#num-geo-end")
    assert f"{answer['samples']['lat'][-1]:.7f}" in end
    shot = artifacts / "planner-page-geographic.png"
    shot.unlink(missing_ok=True)
    page.screenshot(path=str(shot), full_page=True)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert_no_console_errors(page)


def test_dragging_the_goal_moves_it_in_latitude_and_longitude(page) -> None:
    open_planner(page)
    choose_wgs84(page)
    before = last_plan(page)[0]["goal"]
    x, y = centre(page.locator("#goal-handle").bounding_box())
    n = len(page.log.responses)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 120, y - 60, steps=8)  # east and north on the screen
    page.mouse.up()
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    assert body["goal"]["lon"] > before["lon"] + 1e-4 and body["goal"]["lat"] > before["lat"] + 1e-5
    assert body["goal"]["course"] == pytest.approx(before["course"], abs=0.05)  # moved, not turned
    assert float(page.input_value("#goal-y")) == pytest.approx(body["goal"]["lon"], abs=1e-7)
    # the answer ends where the page asked
    assert answer["samples"]["lon"][-1] == pytest.approx(body["goal"]["lon"], abs=1e-9)
    # a typed latitude re-plans there
    n = len(page.log.responses)
    page.fill("#start-x", "47.3675")
    settle(page, n)
    assert last_plan(page)[0]["start"]["lat"] == 47.3675
    assert_no_console_errors(page)


def test_the_geojson_download(page, artifacts) -> None:
    open_planner(page)
    choose_wgs84(page)
    with page.expect_download() as info:
        page.click("#geojson-link")
    saved = artifacts / "smoothpath-plan.geojson"
    info.value.save_as(str(saved))
    doc = json.loads(saved.read_text())
    assert doc["type"] == "FeatureCollection" and doc["frame"]["name"] == "wgs84"
    assert re.match(r"\+proj=tmerc ", doc["features"][0]["properties"]["projection"])
    body = last_plan(page)[0]
    assert doc["features"][1]["geometry"]["coordinates"] == [body["start"]["lon"], body["start"]["lat"]]
    # back to the local plane: metres again
    n = len(page.log.responses)
    page.select_option("#frame", "local")
    settle(page, n)
    assert "frame" not in last_plan(page)[0] and "x (m)" in page.locator("#plane").text_content()
    assert_no_console_errors(page)


def test_obstacles_in_the_geographic_view_are_sent_in_lon_lat_and_avoided(page, api) -> None:
    open_planner(page)
    choose_wgs84(page)
    n = len(page.log.responses)
    page.fill("#clearance", "10")
    page.click("#add-obstacle")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    ring = body["obstacles"][0]["coordinates"][0]
    assert body["frame"] == "wgs84" and ring[0] == ring[-1] and len(ring) == 5
    # [lon, lat] positions, between the start and the goal of the default mission near Zurich
    assert all(8.5392 < lon < 8.5468 and 47.3686 < lat < 47.3712 for lon, lat in ring)
    assert body["clearance"] == 10
    assert answer["checks"]["min_clearance"] >= 10 and answer["avoidance"]["method"] != "free"
    assert page.locator("#plane path.obstacle").count() == 1
    # the same request answered directly: the same path
    status2, again = api("/plan", body)
    assert status2 == 200 and again["length"] == pytest.approx(answer["length"], rel=1e-12)
    # dragging it east moves its longitudes, not its latitudes' spread
    x, y = centre(page.locator("#obstacle-0").bounding_box())
    n = len(page.log.responses)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 40, y, steps=6)
    page.mouse.up()
    settle(page, n)
    moved = last_plan(page)[0]["obstacles"][0]["coordinates"][0]
    assert moved[0][0] > ring[0][0] + 1e-5 and moved[0][1] == pytest.approx(ring[0][1], abs=2e-5)
    # back in the local frame, the geographic map is not sent
    n = len(page.log.responses)
    page.select_option("#frame", "local")
    settle(page, n)
    assert "obstacles" not in last_plan(page)[0]
    assert_no_console_errors(page)
