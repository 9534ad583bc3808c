"""Optional API-key authentication and configurable CORS.

Authentication is off by default.  When ``SMOOTHPATH_API_KEYS`` lists keys
(comma-separated, each at least 16 characters), every request except the
probes (GET /health and GET /ready, ``OPEN_PATHS``) and the planner page's
static files (GET or HEAD of / and of /web/..., :func:`_page_file`: fixed
HTML, CSS and JavaScript with no data in them; a browser cannot send a header
when it opens a page) must carry one of them, as ``X-API-Key: <key>`` or
``Authorization: Bearer <key>``; otherwise the answer is 401 ``unauthorized``
in the service's error shape.  The page asks for the key when the service
answers 401 and sends it with every request it makes.  Keys are compared in
constant time and never logged.

CORS is off by default; ``SMOOTHPATH_CORS_ORIGINS`` (comma-separated origins,
or ``*``) turns on Starlette's ``CORSMiddleware`` for GET and POST with the
headers a client needs (``Content-Type``, ``X-API-Key``, ``Authorization``,
``X-Request-ID``), exposing ``X-Request-ID`` and ``Retry-After``.  It sits
outside the authentication, so a browser's preflight needs no key and a 401
still carries the CORS headers.
"""

from __future__ import annotations

import hmac
from typing import Any

from .errors import error_body
from .limits import send_error

__all__ = ["OPEN_PATHS", "PAGE_PREFIX", "ApiKeyAuth", "cors_options"]

#: Paths that never need a key: the liveness and readiness probes.
OPEN_PATHS = frozenset({"/health", "/ready"})
#: The planner page's static files (service/routes/page.py), open to GET and HEAD.
PAGE_PREFIX = "/web/"
_MESSAGE = "missing or invalid API key: send it as X-API-Key: <key> or Authorization: Bearer <key>"


class ApiKeyAuth:
    """401 ``unauthorized`` unless the request carries one of ``keys`` (see the module docstring)."""

    def __init__(self, app: Any, keys: tuple[str, ...]) -> None:
        self.app = app
        self.keys = tuple(key.encode() for key in keys)

    def _authorised(self, scope: dict) -> bool:
        offered: list[bytes] = []
        for name, value in scope.get("headers", ()):
            if name == b"x-api-key":
                offered.append(value.strip())
            elif name == b"authorization":
                scheme, _, credentials = value.partition(b" ")
                if scheme.lower() == b"bearer":
                    offered.append(credentials.strip())
        ok = False
        for candidate in offered:
            for key in self.keys:  # every comparison is made: no early exit that would time the match
                ok |= hmac.compare_digest(candidate, key)
        return ok

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("path") in OPEN_PATHS or _page_file(scope) or self._authorised(scope):
            await self.app(scope, receive, send)
            return
        await send_error(
            send, 401, error_body("unauthorized", _MESSAGE), {"www-authenticate": 'Bearer realm="smoothpath"'}
        )


def _page_file(scope: dict) -> bool:
    """GET or HEAD of the planner page (/) or one of its static files (/web/<name>, no '..')."""
    if scope.get("method") not in ("GET", "HEAD"):
        return False
    path = scope.get("path", "")
    return path == "/" or (path.startswith(PAGE_PREFIX) and ".." not in path and "\\" not in path)


def cors_options(origins: tuple[str, ...]) -> dict[str, Any]:
    """Keyword arguments of Starlette's CORSMiddleware for ``origins``."""
    return {
        "allow_origins": list(origins),
        "allow_methods": ["GET", "POST"],
        "allow_headers": ["content-type", "x-api-key", "authorization", "x-request-id"],
        "expose_headers": ["x-request-id", "retry-after"],
        "allow_credentials": False,
        "max_age": 600,
    }
