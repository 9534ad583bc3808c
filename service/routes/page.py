"""GET /: the planner page, and its static files under /web (service/web, shipped in the package).

The page is plain HTML, CSS and JavaScript modules with no build step and no
outside resource: it calls the service's own POST /plan and POST /profile.
Neither route is part of the JSON API, so both stay out of the OpenAPI document.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles
from starlette.responses import Response
from starlette.types import Scope

__all__ = ["WEB_DIR", "install", "router"]

#: The page's files, inside the package (pyproject's package-data ships them).
WEB_DIR = Path(__file__).resolve().parent.parent / "web"

router = APIRouter(tags=["page"])


@router.get("/", include_in_schema=False)
def page() -> FileResponse:
    # no-cache: the browser revalidates (ETag) so a new release's page is picked up at once.
    return FileResponse(WEB_DIR / "index.html", media_type="text/html", headers={"Cache-Control": "no-cache"})


class _WebFiles(StaticFiles):
    """StaticFiles that asks browsers to revalidate, like the page itself."""

    async def get_response(self, path: str, scope: Scope) -> Response:
        response = await super().get_response(path, scope)
        response.headers.setdefault("Cache-Control", "no-cache")
        return response


def install(app: FastAPI) -> None:
    """Add GET / and mount the static files at /web."""
    app.include_router(router)
    app.mount("/web", _WebFiles(directory=WEB_DIR), name="web")
