"""Browser tests: the real server (`python -m smoothpath.service` on a free loopback port) and a real
headless Chromium (Debian's /usr/bin/chromium, driven by Playwright through its
``executable_path``; Playwright's own browser download is never used).

``make test`` installs both (``make browser-deps``, the test extra); a missing browser or
driver fails these tests with a message saying how to install it, it never skips them.
Screenshots go to tests/artifacts/ (gitignored).
"""

from __future__ import annotations

import json
import os
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "tests" / "artifacts"
CHROMIUM = os.environ.get("SMOOTHPATH_TEST_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1280, "height": 900}


# Module scope, not session: Playwright's sync API keeps an asyncio loop running in this
# thread while it is started, and later tests that call asyncio.run() must not see it.
@pytest.fixture(scope="module")
def server_env() -> dict:
    """Extra environment of the module's server (a test module overrides it, e.g. with API keys)."""
    return {}


@pytest.fixture(scope="module")
def server(server_env: dict, running_service) -> Iterator[str]:
    """Base URL of a real `python -m smoothpath.service` on a free loopback port (tests/conftest.py)."""
    with running_service(server_env) as service:
        yield service.base


def _post_json(url: str, body: dict, accept: str = "application/json") -> tuple[int, dict]:
    request = urllib.request.Request(
        url,
        data=json.dumps(body).encode(),
        method="POST",
        headers={"Content-Type": "application/json", "Accept": accept},
    )
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


@pytest.fixture(scope="module")
def api(server: str):
    """``api(path, body)``: POST `body` as JSON to the server; (status, decoded answer), errors too."""
    return lambda path, body: _post_json(f"{server}{path}", body)


@pytest.fixture(scope="module")
def browser_context(tmp_path_factory: pytest.TempPathFactory):
    """One headless Chromium (a fresh user-data-dir) per test module."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:  # pragma: no cover - the test extra installs it
        pytest.fail(
            "playwright is not installed: `make test` installs it with the test extra (pip install -e '.[test]')"
        )
    if not (os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(
            f"{CHROMIUM} is missing: `make test` installs Debian's chromium (make browser-deps), "
            "or run `apt-get install chromium` as root"
        )
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as playwright:
        context = playwright.chromium.launch_persistent_context(
            str(profile),
            executable_path=CHROMIUM,
            args=CHROMIUM_ARGS,
            headless=True,
            viewport=VIEWPORT,
            accept_downloads=True,
        )
        try:
            yield context
        finally:
            context.close()


@dataclass
class PageLog:
    """What the page said: console messages, uncaught errors, and its /plan responses."""

    console: list = field(default_factory=list)
    page_errors: list = field(default_factory=list)
    responses: list = field(default_factory=list)  # Playwright responses of POST /plan, in order of arrival

    def console_errors(self) -> list[str]:
        return [f"{m.type}: {m.text}" for m in self.console if m.type in ("error", "assert")]

    def plans(self) -> list[tuple[dict, int, dict]]:
        """(request body, status, answer) of each POST /plan the page made."""
        return [(json.loads(r.request.post_data or "null"), r.status, r.json()) for r in self.responses]


@pytest.fixture
def page(browser_context, server: str):
    """A fresh tab (not yet navigated), with its console and its /plan traffic recorded in ``page.log``."""
    tab = browser_context.new_page()
    log = PageLog()
    tab.on("console", log.console.append)
    tab.on("pageerror", log.page_errors.append)

    def on_response(response) -> None:
        if response.request.method == "POST" and response.url == f"{server}/plan":
            log.responses.append(response)

    tab.on("response", on_response)
    tab.log = log  # type: ignore[attr-defined]
    tab.base = server  # type: ignore[attr-defined]
    try:
        yield tab
    finally:
        tab.close()


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS
