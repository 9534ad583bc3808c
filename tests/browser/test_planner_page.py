"""The planner page (GET /) in a real headless Chromium, against the real server.

Each test opens the page, acts as a person would (mouse drags and clicks on the
plane, typing in fields, moving sliders) and checks what the page shows against
what the service answered (the page's own POST /plan exchanges, recorded by the
``page`` fixture, and fresh requests of the test's own).
"""

from __future__ import annotations

import math
import random
import re
import time
import xml.etree.ElementTree as ET

import pytest

SVG = "{http://www.w3.org/2000/svg}"
SETTLE_TIMEOUT_S = 30


# ------------------------------------------------------------------- helpers --
def settle(page, since: int, timeout: float = SETTLE_TIMEOUT_S) -> None:
    """Wait until the page has had a /plan answer after the first `since` and has nothing more due."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if len(page.log.responses) > since and page.get_attribute("#plane-box", "aria-busy") == "false":
            return
        page.wait_for_timeout(25)
    raise AssertionError(f"the page did not re-plan within {timeout} s ({len(page.log.responses)} answers)")


def open_planner(page) -> None:
    page.goto(page.base + "/")
    settle(page, 0)
    page.wait_for_selector('#family-box[aria-busy="false"]', timeout=SETTLE_TIMEOUT_S * 1000)


def text(page, selector: str) -> str:
    return page.locator(selector).inner_text().strip()


def shown_length(page) -> float:
    match = re.fullmatch(r"([0-9.e+-]+) m", text(page, "#num-length"))
    assert match, text(page, "#num-length")
    return float(match.group(1))


def path_points(d: str) -> list[tuple[float, float]]:
    """The vertices of an SVG path made of M and L commands."""
    assert re.fullmatch(r"(?:[ML]-?[0-9.]+ -?[0-9.]+)+", d), d[:200]
    return [(float(x), float(y)) for x, y in re.findall(r"[ML](-?[0-9.]+) (-?[0-9.]+)", d)]


def centre(box: dict) -> tuple[float, float]:
    return box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def last_plan(page) -> tuple[dict, int, dict]:
    return page.log.plans()[-1]


def assert_no_console_errors(page) -> None:
    assert page.log.page_errors == [], page.log.page_errors
    assert page.log.console_errors() == [], page.log.console_errors()


# --------------------------------------------------------------------- tests --
def test_the_page_loads_without_console_errors_and_draws_the_plan(page, artifacts) -> None:
    open_planner(page)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    samples = answer["samples"]

    # the smooth path: one vertex per sample, drawn with equal scales on both axes
    points = path_points(page.get_attribute("#smooth-path", "d"))
    assert len(points) == len(samples["x"]) >= 500
    px = [p[0] for p in points]
    py = [p[1] for p in points]
    scale_x = (max(px) - min(px)) / (max(samples["x"]) - min(samples["x"]))
    scale_y = (max(py) - min(py)) / (max(samples["y"]) - min(samples["y"]))
    assert scale_x == pytest.approx(scale_y, rel=2e-3)
    # y grows upwards: the goal (y = 10) is drawn above the start (y = 0)
    assert points[-1][1] < points[0][1]

    # the dashed Dubins reference, from the page's own solver, is the service's
    assert page.get_attribute("#dubins-path", "data-word") == answer["dubins"]["word"]
    assert float(page.get_attribute("#dubins-path", "data-length")) == pytest.approx(
        answer["dubins"]["length"], rel=1e-9
    )
    assert len(path_points(page.get_attribute("#dubins-path", "d"))) > 20

    # poses, grid with metre labels
    for name in ("start", "goal"):
        assert page.locator(f"#plane .pose.{name} .head").count() == 1
        assert page.locator(f"#{name}-heading-handle").count() == 1
    ticks = page.locator("#plane .grid .tick").all_text_contents()
    assert len(ticks) > 8 and "0" in ticks
    assert "x (m)" in page.locator("#plane").text_content()

    # charts: curvature, rate, acceleration against s, each with its two limit lines
    for chart in ("#chart-k", "#chart-rate", "#chart-accel"):
        assert page.get_attribute(f"{chart} .series", "data-points") == str(len(samples["s"]))
        assert page.locator(f"{chart} .limit").count() == 2

    # key numbers are the answer's
    assert shown_length(page) == pytest.approx(answer["length"], rel=1e-5)
    assert text(page, "#num-word") == answer["word"]
    ratio = answer["length"] / answer["dubins"]["length"]
    assert float(text(page, "#num-ratio")) == pytest.approx(ratio, rel=1e-4)
    assert text(page, "#num-within") == "yes"
    assert "ms" in text(page, "#num-solve-time")

    # the turn family of the current limits: end poses of both branches, some turn paths
    count = int(page.input_value("#family-count"))
    assert page.get_attribute(".end-poses.small", "data-count") == str(count)
    assert page.get_attribute(".end-poses.large", "data-count") == str(count)
    assert page.locator("#family .end-pose").count() == 2 * count
    assert page.locator("#family .turn-path").count() >= 2
    assert "largest small turn" in text(page, "#family-info")

    shot = artifacts / "planner-page.png"
    shot.unlink(missing_ok=True)
    page.screenshot(path=str(shot), full_page=True)
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
    assert_no_console_errors(page)


def test_dragging_the_goal_changes_the_reported_length(page) -> None:
    open_planner(page)
    length0, goal0 = shown_length(page), last_plan(page)[0]["goal"]

    x, y = centre(page.locator("#goal-handle").bounding_box())
    n = len(page.log.responses)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 160, y + 90, steps=10)
    page.mouse.up()
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200, (body, answer)
    assert body["goal"]["x"] > goal0["x"] + 1 and body["goal"]["y"] < goal0["y"] - 1
    assert body["goal"]["heading"] == goal0["heading"]
    assert float(page.input_value("#goal-x")) == body["goal"]["x"]
    assert shown_length(page) == pytest.approx(answer["length"], rel=1e-5)
    assert shown_length(page) != pytest.approx(length0, rel=1e-3)

    # turning the goal: drag its arrow tip a quarter turn around the goal
    length1 = shown_length(page)
    gx, gy = centre(page.locator("#goal-handle").bounding_box())
    kx, ky = centre(page.locator("#goal-heading-handle").bounding_box())
    rx, ry = kx - gx, ky - gy
    n = len(page.log.responses)
    page.mouse.move(kx, ky)
    page.mouse.down()
    for step in range(1, 9):
        a = -math.pi / 2 * step / 8  # counter-clockwise on the screen (y down)
        page.mouse.move(gx + rx * math.cos(a) - ry * math.sin(a), gy + rx * math.sin(a) + ry * math.cos(a))
    page.mouse.up()
    settle(page, n)
    body2, status, answer = last_plan(page)
    assert status == 200
    turned = math.remainder(body2["goal"]["heading"] - body["goal"]["heading"], 2 * math.pi)
    assert turned == pytest.approx(math.pi / 2, abs=0.1)
    assert float(page.input_value("#goal-h")) == pytest.approx(math.degrees(body2["goal"]["heading"]), abs=0.01)
    assert shown_length(page) == pytest.approx(answer["length"], rel=1e-5)
    assert shown_length(page) != pytest.approx(length1, rel=1e-3)
    assert_no_console_errors(page)


def test_clicking_the_plane_adds_a_via_point_and_clicking_it_removes_it(page, artifacts) -> None:
    open_planner(page)
    area = page.locator("#plane .plot-area").bounding_box()
    n = len(page.log.responses)
    page.mouse.click(area["x"] + 0.12 * area["width"], area["y"] + 0.88 * area["height"])  # empty corner
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200, answer
    assert len(body["waypoints"]) == 1
    assert text(page, "#via-count") == "1 via point"
    assert page.locator("#plane circle.via").count() == 1
    assert len(answer["waypoint_s"]) == 1 and max(answer["checks"]["waypoint_errors"]) < 1e-6
    # the dashed reference now runs through the via point at the service's heading
    assert float(page.get_attribute("#dubins-path", "data-length")) == pytest.approx(
        answer["dubins"]["length"], rel=1e-6
    )
    assert page.locator("#chart-k .via-mark").count() == 1
    page.screenshot(path=str(artifacts / "planner-route.png"), full_page=True)

    n = len(page.log.responses)
    page.locator("#plane circle.via").click()
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200 and "waypoints" not in body
    assert page.locator("#plane circle.via").count() == 0
    assert text(page, "#via-count") == "no via points"
    assert_no_console_errors(page)


def test_an_invalid_limit_shows_the_services_error_message(page, api, artifacts) -> None:
    open_planner(page)
    n = len(page.log.responses)
    page.fill("#kmax", "0")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 422 and body["limits"]["max_curvature"] == 0
    direct_status, direct = api("/plan", body)
    assert direct_status == 422
    page.wait_for_selector("#error", state="visible")
    assert text(page, "#error-message") == direct["message"] == answer["message"]
    assert direct["message"].startswith("limits.max_curvature:")
    assert text(page, "#error-code") == direct["code"] == "invalid_input"
    page.wait_for_selector('#family-box[aria-busy="false"]')
    page.wait_for_selector("#family-error", state="visible")
    assert "limits.max_curvature:" in text(page, "#family-error")
    page.screenshot(path=str(artifacts / "planner-error.png"))
    # No script error: the only console lines are Chromium's own notes of the 422 answers.
    assert page.log.page_errors == []
    assert all("status of 422" in line for line in page.log.console_errors()), page.log.console_errors()

    n = len(page.log.responses)
    page.fill("#kmax", "0.5")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200 and body["limits"]["max_curvature"] == 0.5
    assert page.locator("#error").is_hidden()
    assert shown_length(page) == pytest.approx(answer["length"], rel=1e-5)
    page.wait_for_selector("#family-error", state="hidden")


def test_sliders_and_fields_replan_with_what_they_show(page) -> None:
    open_planner(page)
    n = len(page.log.responses)
    page.locator("#kmax-range").fill("700")  # log slider 0.01 .. 10 1/m
    settle(page, n)
    body, status, answer = last_plan(page)
    shown = float(page.input_value("#kmax"))
    assert shown == pytest.approx(0.01 * 1000**0.7, rel=5e-3)
    assert status == 200 and body["limits"]["max_curvature"] == shown == answer["parameters"]["max_curvature"]

    n = len(page.log.responses)
    page.uncheck("#c-auto")
    page.locator("#c-range").fill("2.5")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200 and body["shape"] == {"c": 2.5} and answer["parameters"]["c"] == 2.5
    assert page.input_value("#c") == "2.5"

    n = len(page.log.responses)
    page.uncheck("#rate-on")
    page.check("#accel-on")
    page.fill("#accel", "3")
    page.fill("#speed", "4")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200
    assert "max_curvature_rate" not in body["limits"] and body["limits"]["max_curvature_accel"] == 3
    assert answer["parameters"]["max_curvature_accel"] == 3 and answer["guidance"]["speed"] == 4
    assert page.is_disabled("#rate") and not page.is_disabled("#accel")
    assert "no limit" in page.locator("#chart-rate").text_content()
    assert page.locator("#chart-rate .limit.implied").count() == 2
    assert_no_console_errors(page)


def test_the_pages_dubins_solver_agrees_with_core(page) -> None:
    from smoothpath.core.dubins import WORDS, dubins_words

    open_planner(page)
    rng = random.Random(7)
    cases = []
    for _ in range(400):
        scale = rng.choice([0.05, 1.0, 20.0])
        start = {"x": rng.uniform(-5, 5) * scale, "y": rng.uniform(-5, 5) * scale, "heading": rng.uniform(-7, 7)}
        goal = {"x": rng.uniform(-5, 5) * scale, "y": rng.uniform(-5, 5) * scale, "heading": rng.uniform(-7, 7)}
        cases.append((start, goal, rng.choice([0.2, 1.0, 3.0])))
    results = page.evaluate(
        """async (cases) => {
            const m = await import("./web/dubins.js");
            return cases.map(([s, g, k]) => {
              const words = m.dubinsWords(s, g, k);
              const best = m.dubinsShortest(s, g, k);
              return {words, best: best.word, end: m.dubinsPoints(s, best, k).end};
            });
        }""",
        cases,
    )
    for (start, goal, k), got in zip(cases, results):
        s, g = (start["x"], start["y"], start["heading"]), (goal["x"], goal["y"], goal["heading"])
        want = dubins_words(s, g, k)
        for word in WORDS:
            if want[word] is None:
                assert got["words"][word] is None, (s, g, k, word)
                continue
            assert got["words"][word]["segments"] == pytest.approx(list(want[word].segment_lengths), rel=1e-9, abs=1e-9)
        end = got["end"]
        assert math.hypot(end["x"] - g[0], end["y"] - g[1]) < 1e-8 * max(1.0, math.hypot(g[0] - s[0], g[1] - s[1]))
        assert abs(math.remainder(end["heading"] - g[2], 2 * math.pi)) < 1e-8
    assert_no_console_errors(page)


def test_the_download_link_saves_the_svg_drawing(page, artifacts) -> None:
    open_planner(page)
    with page.expect_download() as download:
        page.click("#svg-link")
    target = artifacts / "planner-plan.svg"
    download.value.save_as(str(target))
    root = ET.parse(target).getroot()
    assert root.tag == f"{SVG}svg"
    smooth = root.find(f".//{SVG}path[@id='smooth-path']")
    assert smooth is not None and len(path_points(smooth.get("d"))) == len(last_plan(page)[2]["samples"]["x"])
    # what it looks like, next to the page's screenshot
    page.goto(target.as_uri())
    page.screenshot(path=str(artifacts / "planner-plan-svg.png"))
    assert_no_console_errors(page)


def test_the_family_switch_plans_ramps_and_draws_their_acceleration(page, artifacts) -> None:
    """Ramps: the request carries the family, the numbers name it, the acceleration chart shows
    the ramps' pulses within their limit; without an acceleration limit the clothoid's is
    called unbounded, in the chart and in the numbers."""
    open_planner(page)
    bump_length = shown_length(page)
    n = len(page.log.responses)
    page.check("#accel-on")
    page.fill("#accel", "10")
    page.select_option("#shape-family", "ramp")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200 and body["shape"]["family"] == "ramp" and answer["parameters"]["family"] == "ramp"
    assert {g["kind"] for g in answer["segments"]} <= {"line", "arc", "ramp"}
    assert text(page, "#num-family").startswith("ramp, r = ")
    assert shown_length(page) < bump_length
    samples = answer["samples"]
    assert len(samples["s"]) >= 2000  # fine enough to draw the short ramps
    acc = samples["curvature_accel"]
    assert max(abs(a) for a in acc) <= 10.0 * (1 + 1e-9) and max(abs(a) for a in acc) > 5.0
    assert page.get_attribute("#chart-accel .series", "data-points") == str(len(samples["s"]))
    assert page.locator("#chart-accel .limit").count() == 2
    page.screenshot(path=str(artifacts / "planner-page-ramp.png"), full_page=True)

    n = len(page.log.responses)
    page.uncheck("#accel-on")
    settle(page, n)
    body, status, answer = last_plan(page)
    assert status == 200 and answer["parameters"]["max_curvature_accel"] is None
    assert answer["parameters"]["curvature_accel_bounded"] is False
    assert "unbounded" in page.locator("#chart-accel").text_content()
    assert page.locator("#chart-accel .limit").count() == 0
    assert "unbounded" in text(page, "#num-accel")
    assert text(page, "#num-within") == "yes"
    page.wait_for_selector('#family-box[aria-busy="false"]', timeout=SETTLE_TIMEOUT_S * 1000)
    assert "largest small turn" in text(page, "#family-info")
    assert_no_console_errors(page)
