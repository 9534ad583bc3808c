"""The planner page's obstacles in a real headless Chromium: add, drag, reshape and delete a polygon,
a keep-in boundary, and the clearance the service certified (tests/browser/conftest.py)."""

from __future__ import annotations

import math

import pytest
from test_planner_page import assert_no_console_errors, centre, last_plan, open_planner, path_points, settle, text


def _polygon_ring(body: dict, i: int = 0) -> list:
    return body["obstacles"][i]["coordinates"][0]


def test_adding_an_obstacle_plans_around_it_with_the_clearance_shown(page, api, artifacts) -> None:
    open_planner(page)
    n = len(page.log.responses)
    page.fill("#clearance", "0.4")
    page.click("#add-obstacle")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    assert len(body["obstacles"]) == 1 and body["obstacles"][0]["type"] == "Polygon"
    ring = _polygon_ring(body)
    assert ring[0] == ring[-1] and len(ring) == 5  # closed, a square
    assert body["clearance"] == 0.4
    assert page.locator("#plane path.obstacle").count() == 1
    assert text(page, "#obstacle-count") == "1 obstacle"
    # the page shows the service's certified clearance, at least the one asked for
    ch = answer["checks"]
    assert ch["min_clearance"] >= 0.4
    shown = text(page, "#num-clearance")
    assert shown.startswith(f"{ch['min_clearance']:.4g}"[:4]) and answer["avoidance"]["method"] in shown
    assert float(page.get_attribute("#clearance-mark", "data-clearance")) == pytest.approx(ch["min_clearance"])
    # the same request answered directly: the same path
    status2, again = api("/plan", body)
    assert status2 == 200 and again["length"] == pytest.approx(answer["length"], rel=1e-12)
    page.screenshot(path=str(artifacts / "planner-obstacles.png"), full_page=True)
    assert_no_console_errors(page)


def test_dragging_an_obstacle_moves_it_and_a_click_deletes_it(page) -> None:
    open_planner(page)
    n = len(page.log.responses)
    page.click("#add-obstacle")
    settle(page, n)
    before = _polygon_ring(last_plan(page)[0])

    x, y = centre(page.locator("#obstacle-0").bounding_box())
    n = len(page.log.responses)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 120, y - 60, steps=8)
    page.mouse.up()
    settle(page, n)
    body, status, answer = last_plan(page)
    after = _polygon_ring(body)
    dx, dy = after[0][0] - before[0][0], after[0][1] - before[0][1]
    assert dx > 0.5 and dy > 0.5  # right and up (screen y grows down)
    for p, q in zip(before, after):  # moved as one piece: the same shape
        assert q[0] - p[0] == pytest.approx(dx, abs=2e-3) and q[1] - p[1] == pytest.approx(dy, abs=2e-3)
    assert status == 200, answer

    # a corner dragged outwards reshapes it (one corner moves, the others stay)
    cx, cy = centre(page.locator('#plane [data-handle="corner-0.2"]').bounding_box())
    n = len(page.log.responses)
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 40, cy - 40, steps=5)
    page.mouse.up()
    settle(page, n)
    reshaped = _polygon_ring(last_plan(page)[0])
    assert reshaped[2][0] > after[2][0] and reshaped[2][1] > after[2][1]
    assert reshaped[0] == after[0] and reshaped[1] == after[1] and reshaped[3] == after[3]

    # a click inside it (between corners 1 and 3, which did not move) deletes it
    (ax, ay), (bx, by) = (centre(page.locator(f'#plane [data-handle="corner-0.{j}"]').bounding_box()) for j in (1, 3))
    n = len(page.log.responses)
    page.mouse.click(0.5 * (ax + bx), 0.5 * (ay + by))
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200 and "obstacles" not in body and answer["checks"]["min_clearance"] is None
    assert page.locator("#plane path.obstacle").count() == 0
    assert text(page, "#obstacle-count") == "no obstacles"
    assert_no_console_errors(page)


def test_a_keep_in_boundary_is_drawn_sent_and_kept(page, artifacts) -> None:
    open_planner(page)
    n = len(page.log.responses)
    page.check("#keep-in-on")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    assert body["keep_in"]["type"] == "Polygon" and len(body["keep_in"]["coordinates"][0]) == 5
    assert page.locator("#keep-in").count() == 1
    assert answer["checks"]["min_clearance"] >= body["clearance"]
    # the path's samples are inside the boundary's box
    ring = body["keep_in"]["coordinates"][0]
    xs, ys = [p[0] for p in ring], [p[1] for p in ring]
    assert min(xs) < min(answer["samples"]["x"]) and max(answer["samples"]["x"]) < max(xs)
    assert min(ys) < min(answer["samples"]["y"]) and max(answer["samples"]["y"]) < max(ys)
    # a keep-in corner dragged inwards past the goal: the goal is then outside, the page shows why
    goal_px = centre(page.locator("#goal-handle").bounding_box())
    corners = [centre(page.locator(f'#plane [data-handle="keepin-{j}"]').bounding_box()) for j in range(4)]
    j = min(range(4), key=lambda k: math.dist(corners[k], goal_px))
    cx, cy = corners[j]
    n = len(page.log.responses)
    page.mouse.move(cx, cy)
    page.mouse.down()
    # past the goal, on the far side of it from the corner
    page.mouse.move(goal_px[0] + 0.3 * (goal_px[0] - cx), goal_px[1] + 0.3 * (goal_px[1] - cy), steps=6)
    page.mouse.up()
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 422 and answer["field"] == "goal" and "keep_in" in answer["message"]
    assert page.locator("#error").is_visible() and "keep_in" in text(page, "#error-message")
    page.screenshot(path=str(artifacts / "planner-keep-in.png"), full_page=True)
    # no script error: the only console lines are Chromium's own notes of the 422 answers
    assert page.log.page_errors == []
    assert all("status of 422" in line for line in page.log.console_errors()), page.log.console_errors()


def test_the_svg_answer_draws_the_obstacles(page, api) -> None:
    open_planner(page)
    n = len(page.log.responses)
    page.click("#add-obstacle")
    settle(page, n)
    body = last_plan(page)[0]
    import urllib.request

    request = urllib.request.Request(
        f"{page.base}/plan?format=svg",
        data=__import__("json").dumps(body).encode(),
        method="POST",
        headers={"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(request, timeout=30) as response:
        svg = response.read().decode()
    assert svg.count('class="obstacle"') >= 1 and "clearance ≥" in svg
    assert 'id="clearance-mark"' in svg
    d = svg.split('id="smooth-path" class="smooth"')[1].split('d="')[1].split('"')[0]
    assert len(path_points(d)) == len(last_plan(page)[2]["samples"]["x"])
