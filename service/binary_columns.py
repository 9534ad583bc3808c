"""The /plan answer with its sample and guidance columns as raw float64 after a JSON head (``Accept:
application/vnd.smoothpath.binary-columns``).

The body is three parts: a head, one line feed (``\\n``), and a tail.

* The head is the JSON answer (UTF-8, on one line: JSON text writes a line feed inside a string
  as ``\\n``, so the first line feed of the body ends the head) with ``"column_encoding":
  "float64le-tail"``, and each of its sample and guidance columns (``samples``: s, x, y,
  heading, curvature, curvature_rate, curvature_accel, and lat, lon, course in the wgs84 frame;
  ``guidance``: t, turn_rate, lateral_accel, lateral_jerk) replaced by ``{"offset": o, "count":
  n}``.
* The tail is those columns' values, one column after another in the head's order: the ``n``
  IEEE 754 float64 numbers of a column, little-endian, at bytes ``[o, o + 8 n)`` of the tail.

So a column is read without a decimal number or a base64 string to decode::

    head, _, tail = body.partition(b"\\n")
    answer = json.loads(head)
    x = answer["samples"]["x"]
    xs = numpy.frombuffer(tail, "<f8", count=x["count"], offset=x["offset"])

For the default 200 samples the body is about 20 KB, against 27 KB of JSON and 26 KB with base64
columns (:mod:`service.base64_columns`); no number of the columns is formatted, and a client
parses about 2 KB of JSON instead of the whole answer (docs/api.md has what that saves).  The
numbers are the JSON answer's to the bit, and are checked finite first, as the JSON answer's
are (a NaN would otherwise pass unseen); errors are JSON answers either way.  Asked for by
``Accept`` (:func:`representation`: ranked above ``application/json`` and the base64
representation; ``*/*`` and ties keep JSON).  The Python client (:mod:`smoothpath.client`) asks
for it by default.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import orjson

from . import base64_columns
from .svg import _accept_q

__all__ = ["COLUMN_ENCODING", "MEDIA_TYPE", "OPENAPI_CONTENT", "render", "representation"]

MEDIA_TYPE = "application/vnd.smoothpath.binary-columns"
#: The head's ``column_encoding`` in this representation.
COLUMN_ENCODING = "float64le-tail"
_LE_F8 = np.dtype("<f8")

#: /plan's 200 in this media type, for the OpenAPI document.
OPENAPI_CONTENT: dict[str, Any] = {
    MEDIA_TYPE: {
        "schema": {
            "type": "string",
            "format": "binary",
            "description": (
                "A head, a line feed, a tail. The head: the JSON answer (PlanResponse or GeoPlanResponse) on one "
                "line, with `column_encoding`: `float64le-tail` and every column of `samples` and of `guidance` "
                '(t, turn_rate, lateral_accel, lateral_jerk) replaced by `{"offset": o, "count": n}`. The tail: '
                "those columns' values, in the head's order, each as n float64 little-endian numbers at bytes "
                f"[o, o + 8n) of the tail. Asked for with `Accept: {MEDIA_TYPE}`."
            ),
        }
    }
}

Representation = Literal["json", "base64", "binary"]


def representation(accept: str | None) -> Representation:
    """The /plan answer ``accept`` asks for: ``binary`` (this module's), ``base64``
    (:mod:`service.base64_columns`) or ``json``, whichever it ranks highest; ``*/*`` and ties keep
    the first of json, base64, binary."""
    if not accept:
        return "json"
    low = accept.lower()
    if MEDIA_TYPE not in low and base64_columns.MEDIA_TYPE not in low:
        return "json"
    q = _accept_q(accept)
    best = q.get("application/json", q.get("application/*", q.get("*/*", 0.0)))
    chosen: Representation = "json"
    for media, name in ((base64_columns.MEDIA_TYPE, "base64"), (MEDIA_TYPE, "binary")):
        mine = q.get(media, 0.0)
        if mine > 0.0 and mine > best:
            best, chosen = mine, name  # type: ignore[assignment]  # one of the Literal's names
    return chosen


def render(answer: dict[str, Any]) -> bytes:
    """The body of ``answer`` (a /plan answer, checked finite here first) in this representation."""
    arrays: list[np.ndarray] = []
    at = 0

    def place(values: Any) -> dict[str, int]:
        nonlocal at
        data = np.ascontiguousarray(values, dtype=_LE_F8)
        arrays.append(data)
        spot = {"offset": at, "count": int(data.size)}
        at += data.nbytes
        return spot

    head = base64_columns.with_columns(answer, COLUMN_ENCODING, place)  # in the head's order
    # orjson writes no line feed outside a string (no OPT_INDENT), so the first one ends the head
    return b"".join([orjson.dumps(head, option=orjson.OPT_SERIALIZE_NUMPY), b"\n", *(a.data for a in arrays)])
