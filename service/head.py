"""HEAD on every GET route: the GET's status and headers, without its body (RFC 9110 section 9.3.2).

FastAPI's routes answer only the methods they declare: without this, a HEAD of /health, /ready,
/metrics or the planner page (``curl -I``, a load balancer's check) would be 405, while the static
files and the OpenAPI document (Starlette's own routes) answer it.  :class:`HeadAsGet`, the innermost ASGI
wrapper, runs a HEAD as the GET of the same target and drops the answer's body: status and headers,
Content-Length included, are the GET's; a target without a GET answers as the GET would (405 with
its Allow header, 404).  The OpenAPI contract lists GET only, as for the static files; the access
log and the metrics, outside this wrapper, record the request as HEAD.
"""

from __future__ import annotations

from typing import Any

__all__ = ["HeadAsGet"]


class HeadAsGet:
    """Pure ASGI: a HEAD request goes to ``app`` as a GET, and only the head of its answer is sent."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] != "HEAD":
            await self.app(scope, receive, send)
            return

        async def head_only(message: dict) -> None:
            if message["type"] == "http.response.body":
                if message.get("more_body", False):
                    return  # a part of the body: nothing of it is sent
                message = {"type": "http.response.body", "body": b"", "more_body": False}
            await send(message)

        inner = {**scope, "method": "GET"}  # a copy: the server's own scope stays HEAD (no body expected)
        try:
            await self.app(inner, receive, head_only)
        finally:
            if "route" in inner:  # the route the router matched, for the metrics' route label
                scope["route"] = inner["route"]
