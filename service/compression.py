"""gzip of large JSON answers, when the client accepts it (POST /plan/batch).

An answer of at least ``MIN_GZIP_BYTES`` is sent with ``Content-Encoding: gzip``
when the request's ``Accept-Encoding`` lists gzip (with a q-value above 0), at zlib
level ``GZIP_LEVEL``: level 1 shrinks a batch answer about 4-5 times for about
10 ns of CPU per byte of JSON (docs/batch.md has the measured cost and gain); higher
levels gain little more on this text and cost several times as much.  ``Vary:
Accept-Encoding`` is set on every answer of such a route.
"""

from __future__ import annotations

import zlib

from starlette.responses import Response

__all__ = ["compressed", "accepts_gzip", "MIN_GZIP_BYTES", "GZIP_LEVEL"]

#: Smaller answers are sent as they are (the header and the CPU cost outweigh the gain).
MIN_GZIP_BYTES = 64 * 1024
GZIP_LEVEL = 1


def accepts_gzip(header: str | None) -> bool:
    """Whether an Accept-Encoding header value accepts gzip (``gzip`` or ``*``, q > 0)."""
    if not header:
        return False
    for part in header.split(","):
        name, _, params = part.strip().partition(";")
        name = name.strip().lower()
        if name not in ("gzip", "x-gzip", "*"):
            continue
        q = 1.0
        for param in params.split(";"):
            key, _, value = param.strip().partition("=")
            if key.strip().lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = 0.0
        if q > 0.0:
            return True
    return False


def compressed(content: bytes, accept_encoding: str | None, media_type: str = "application/json") -> Response:
    """A Response of ``content``, gzip-encoded when it is large and the client accepts gzip."""
    headers = {"Vary": "Accept-Encoding"}
    if len(content) >= MIN_GZIP_BYTES and accepts_gzip(accept_encoding):
        packer = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, 31)  # wbits 31: the gzip container
        content = packer.compress(content) + packer.flush()
        headers["Content-Encoding"] = "gzip"
    return Response(content, media_type=media_type, headers=headers)
