"""The planner page against a server with API keys (SMOOTHPATH_API_KEYS): the page and its files
load without a key, the page asks for one when the service answers 401, and once given it plans."""

from __future__ import annotations

import pytest
from test_planner_page import settle, shown_length

KEY = "page-test-key-0123456789"


@pytest.fixture(scope="module")
def server_env() -> dict:
    return {"SMOOTHPATH_API_KEYS": KEY}


def test_the_page_asks_for_the_key_and_plans_once_given(page, artifacts) -> None:
    page.goto(page.base + "/")
    settle(page, 0)
    plans = page.log.plans()
    assert plans and all(status == 401 for _, status, _ in plans)  # no key yet: refused
    assert page.is_visible("#api-key-box") and page.is_visible("#api-key")  # ... and the page asks
    assert page.locator("#error-code").inner_text().strip() == "unauthorized"
    assert "needs an API key" in page.locator("#api-key-hint").inner_text()

    page.fill("#api-key", "not-the-key-0123456789")
    since = len(page.log.responses)
    page.press("#api-key", "Tab")  # commit: change event
    settle(page, since)
    assert page.log.plans()[-1][1] == 401
    assert "refused this key" in page.locator("#api-key-hint").inner_text()

    page.fill("#api-key", KEY)
    since = len(page.log.responses)
    page.press("#api-key", "Tab")
    settle(page, since)
    body, status, answer = page.log.plans()[-1]
    assert status == 200, answer
    assert page.locator("#error").is_hidden()
    assert shown_length(page) == pytest.approx(answer["length"], rel=1e-3)
    request = page.log.responses[-1].request
    assert request.headers.get("x-api-key") == KEY
    # the key is kept for the tab: after a reload the first plan is answered
    since = len(page.log.responses)
    page.reload()
    settle(page, since)
    assert page.log.responses[since].status == 200  # (bodies of the old page are gone)
    assert page.locator("#api-key").input_value() == KEY
    page.evaluate("window.scrollTo(0, 0)")
    page.screenshot(path=str(artifacts / "planner-api-key.png"))
