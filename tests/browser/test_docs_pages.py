"""/docs (Swagger UI) and /redoc in a real headless Chromium, on a machine without Internet access:
both render the contract from the service's own files (fastapi-offline). Swagger UI asks no other
host; ReDoc's script asks only for its own logo (the "API docs by Redocly" badge of its sidebar,
an image left blank offline)."""

from __future__ import annotations

from urllib.parse import urlsplit

import pytest

TIMEOUT_MS = 30_000
REDOC_LOGO = "https://cdn.redoc.ly/redoc/logo-mini.svg"


@pytest.mark.parametrize(
    "path, rendered",
    [
        ("/docs", ".swagger-ui .info .title"),  # Swagger UI's heading of the document
        ("/redoc", ".redoc-wrap h1"),  # ReDoc's heading of the document
    ],
)
def test_the_documentation_pages_render_from_the_service_alone(page, path: str, rendered: str) -> None:
    base = urlsplit(page.base)
    asked: list[str] = []
    page.on("request", lambda request: asked.append(request.url))
    page.goto(page.base + path)
    heading = page.wait_for_selector(rendered, timeout=TIMEOUT_MS)
    assert heading is not None and "smoothpath" in heading.inner_text()
    # (data: and blob: URLs are the page's own: its inline images and its web worker)
    elsewhere = [u for u in asked if urlsplit(u).scheme in ("http", "https") and urlsplit(u).netloc != base.netloc]
    assert set(elsewhere) <= ({REDOC_LOGO} if path == "/redoc" else set()), elsewhere
    assert any(urlsplit(url).path.startswith("/docs-assets/") for url in asked), asked
    if path == "/docs":  # the operations are listed, from /openapi.json
        page.wait_for_selector("#operations-default-plan_plan_post, .opblock-summary-path", timeout=TIMEOUT_MS)
        paths = {e.inner_text().strip() for e in page.query_selector_all(".opblock-summary-path")}
        assert {"/plan", "/plan/batch", "/profile"} <= paths, paths
    assert not page.log.page_errors, page.log.page_errors
