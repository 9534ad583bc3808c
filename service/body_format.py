"""The format of a request body: its media type and its content coding.

:class:`BodyFormat` is a pure ASGI middleware inside the body size limit (which counts the bytes
on the wire) and outside the fast paths and the application:

* a body sent to a solver route (POST /plan, /plan/batch, /profile) must be JSON:
  ``application/json`` or ``application/<anything>+json``, parameters (``; charset=utf-8``)
  aside (:func:`is_json`).  Another Content-Type, or none (``curl -d`` sends
  ``application/x-www-form-urlencoded``), is a 415 ``unsupported_media_type`` naming it: FastAPI
  would not parse such a body and would answer that it "should be a valid dictionary";
* a body may be compressed, ``Content-Encoding: gzip`` (or ``x-gzip``) or ``deflate`` (zlib's
  format, RFC 9110 §8.4.1.2; a raw deflate stream is read too): a fleet controller on a slow link
  sends a 10 000-item batch in under a third of its bytes.  It is inflated here, with the same cap on
  the inflated size as on a plain body (``max_body_bytes``: 413 ``limit_exceeded`` past it, so a
  small "zip bomb" inflates no further than the cap), and the application sees a plain body with
  its Content-Length.  A body that does not inflate (truncated, not gzip) is a 400 ``bad_request``;
  another coding (``br``, ``zstd``, several codings) is a 415 naming it.  Answers are compressed
  on request as before (``Accept-Encoding: gzip``).

Every refusal has ``field`` ``body``.
"""

from __future__ import annotations

import zlib
from typing import Any

from .errors import error_body
from .fastpath import _replay, read_body
from .limits import SOLVER_PATHS, send_error

__all__ = ["INFLATED_CODINGS", "BodyFormat", "is_json"]

#: The content codings of a request body that are inflated: name -> zlib's wbits.
INFLATED_CODINGS = {b"gzip": 31, b"x-gzip": 31, b"deflate": 15}


def is_json(media_type: bytes | None) -> bool:
    """Whether a Content-Type value is JSON as FastAPI reads it: ``application/json`` or
    ``application/<anything>+json``, parameters (``; charset=utf-8``) aside."""
    if media_type is None:
        return False
    essence = media_type.split(b";", 1)[0].strip().lower()
    return essence == b"application/json" or (essence.startswith(b"application/") and essence.endswith(b"+json"))


class _Refused(Exception):
    def __init__(self, status: int, code: str, message: str) -> None:
        super().__init__(message)
        self.status, self.code, self.message = status, code, message


def inflate(body: bytes, coding: bytes, max_bytes: int) -> bytes:
    """``body`` inflated from ``coding`` (a key of INFLATED_CODINGS); raises _Refused: 413 once the
    inflated bytes would pass ``max_bytes``, 400 when ``body`` does not inflate.  A gzip body
    of several members (concatenated gzip files) is read whole."""
    wbits = INFLATED_CODINGS[coding]
    name = coding.decode("latin-1")
    out: list[bytes] = []
    size = 0
    rest = body
    try:
        while True:
            try:
                inflater = zlib.decompressobj(wbits)
                piece = inflater.decompress(rest, max_bytes - size + 1)
            except zlib.error:
                if wbits != 15 or out:
                    raise
                wbits = -15  # "deflate" sent as a raw deflate stream (no zlib header), as some clients do
                inflater = zlib.decompressobj(wbits)
                piece = inflater.decompress(rest, max_bytes - size + 1)
            size += len(piece)
            if size > max_bytes or inflater.unconsumed_tail:
                raise _Refused(
                    413,
                    "limit_exceeded",
                    f"body: the request body inflates to more than the server's limit of {max_bytes} bytes "
                    "(max_body_bytes, which counts the inflated JSON); send fewer items per request",
                )
            out.append(piece)
            if not inflater.eof:
                raise zlib.error("the compressed body ends before its stream does")
            rest = inflater.unused_data
            if not rest or wbits != 31:
                if rest:
                    raise zlib.error("bytes after the end of the compressed stream")
                break
    except zlib.error as exc:
        raise _Refused(
            400, "bad_request", f"body: the request body does not inflate as Content-Encoding {name!r} ({exc})"
        ) from None
    return b"".join(out)


class BodyFormat:
    """415 for a solver route's body that is not JSON or has a coding the service does not read;
    a gzip or deflate body inflated (at most ``max_bytes``) before the application reads it."""

    def __init__(self, app: Any, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        has_body, media_type, coding = False, None, None
        for name, value in scope.get("headers", ()):
            if name == b"content-length":
                has_body = has_body or value.strip() not in (b"", b"0")
            elif name == b"transfer-encoding":
                has_body = True
            elif name == b"content-type" and media_type is None:
                media_type = value
            elif name == b"content-encoding":
                value = value.strip().lower()
                if value not in (b"", b"identity"):
                    coding = value if coding is None else coding + b", " + value
        if not has_body:  # (a coding or type without a body is nothing to read)
            await self.app(scope, receive, send)
            return
        solver = scope.get("method") == "POST" and scope.get("path") in SOLVER_PATHS
        if coding is not None and (coding not in INFLATED_CODINGS or not solver):
            await _refuse(send, 415, "unsupported_media_type", _coding_message(coding))
            return
        if solver and not is_json(media_type):
            await _refuse(send, 415, "unsupported_media_type", _media_type_message(media_type))
            return
        if coding is None:
            await self.app(scope, receive, send)
            return
        messages, raw = await read_body(receive)
        if raw is None:  # the client went away: the application sees what came
            await self.app(scope, _replay(messages, receive), send)
            return
        try:
            body = inflate(raw, coding, self.max_bytes)
        except _Refused as refused:
            headers = {"connection": "close"} if refused.status == 413 else None
            await _refuse(send, refused.status, refused.code, refused.message, headers)
            return
        plain = dict(scope)
        plain["headers"] = [
            (name, value)
            for name, value in scope["headers"]
            if name not in (b"content-encoding", b"content-length", b"transfer-encoding")
        ] + [(b"content-length", str(len(body)).encode())]
        await self.app(plain, _replay([{"type": "http.request", "body": body, "more_body": False}], receive), send)


def _coding_message(coding: bytes) -> str:
    return (
        f"body: the request body has Content-Encoding {coding.decode('latin-1')!r}; the service reads a body "
        "sent plain, or with one coding of gzip or deflate on POST /plan, /plan/batch and /profile"
    )


def _media_type_message(value: bytes | None) -> str:
    given = "no Content-Type" if value is None else f"Content-Type {value.decode('latin-1').strip()!r}"
    return f"body: the request body has {given}; the service reads JSON: send it with Content-Type: application/json"


async def _refuse(send: Any, status: int, code: str, message: str, headers: dict[str, str] | None = None) -> None:
    await send_error(send, status, error_body(code, message, None, "body"), headers)
