"""The /plan answer with its sample and guidance columns as base64 float64 (``Accept:
application/vnd.smoothpath.base64+json``).

The JSON answer writes each of a /plan's sample and guidance columns (``samples``: s, x, y,
heading, curvature, curvature_rate, curvature_accel, and lat, lon, course in the wgs84 frame;
``guidance``: t, turn_rate, lateral_accel, lateral_jerk) as an array of decimal numbers: 2 200
numbers of up to 17 digits for the default 200 samples, which is most of the answer's bytes and
most of a client's time reading it (bench/client_overhead.py).  This representation writes each of
those columns as one string instead: the standard base64 (RFC 4648, padded) of the column's IEEE
754 float64 values, little-endian, 8 bytes per number (10.7 characters, against up to 18 for a
decimal number and its comma): the same values to the bit, read without parsing a decimal number,
``numpy.frombuffer(base64.b64decode(value), "<f8")``.  Everything else in the
answer is the JSON answer's, plus ``"column_encoding": "base64-float64le"`` saying so; errors are
JSON answers either way.

Asked for by ``Accept`` (ranked above ``application/json``; ``*/*`` and ties keep JSON), so a
client that asks for it gets it from the /plan fast path (service/fastpath.py) as a plain JSON
request does; the Python client (:mod:`smoothpath.client`) asks for it by default.
"""

from __future__ import annotations

import binascii
from collections.abc import Callable
from typing import Any

import numpy as np
import orjson

from .responses import check_finite
from .svg import _accept_q

__all__ = [
    "COLUMN_ENCODING",
    "MEDIA_TYPE",
    "OPENAPI_CONTENT",
    "encode_columns",
    "render",
    "wants_base64",
    "with_columns",
]

MEDIA_TYPE = "application/vnd.smoothpath.base64+json"
#: The answer's ``column_encoding`` in this representation.
COLUMN_ENCODING = "base64-float64le"
#: The guidance block's columns (its other members are numbers and the cost terms).
GUIDANCE_COLUMNS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")
_LE_F8 = np.dtype("<f8")

#: /plan's 200 in this media type, for the OpenAPI document.
OPENAPI_CONTENT: dict[str, Any] = {
    MEDIA_TYPE: {
        "schema": {
            "type": "object",
            "description": (
                "The JSON answer (PlanResponse or GeoPlanResponse) with every column of `samples` and of "
                "`guidance` (t, turn_rate, lateral_accel, lateral_jerk) as one string: the base64 (RFC 4648) "
                "of its float64 values, little-endian, and `column_encoding`: `base64-float64le`. Asked for "
                f"with `Accept: {MEDIA_TYPE}`."
            ),
        }
    }
}


def wants_base64(accept: str | None) -> bool:
    """True when Accept ranks this media type above application/json (``*/*`` and ties keep JSON)."""
    if not accept or MEDIA_TYPE not in accept.lower():
        return False
    q = _accept_q(accept)
    mine = q.get(MEDIA_TYPE, 0.0)
    json_q = q.get("application/json", q.get("application/*", q.get("*/*", 0.0)))
    return mine > 0.0 and mine > json_q


def _column(values: Any) -> str:
    # b2a_base64 reads the array's buffer (no bytes copy); standard alphabet, padded (RFC 4648)
    return binascii.b2a_base64(np.ascontiguousarray(values, dtype=_LE_F8).data, newline=False).decode("ascii")


def with_columns(answer: dict[str, Any], encoding: str, column: Callable[[Any], Any]) -> dict[str, Any]:
    """``answer`` (a /plan answer, checked finite here first: an encoded column would hide a NaN)
    with ``"column_encoding": encoding`` and each sample and guidance column replaced by
    ``column(values)``; the answer given is not changed."""
    answer = check_finite(answer)
    out = {**answer, "column_encoding": encoding}
    samples = answer.get("samples")
    if samples is not None:
        out["samples"] = {key: column(values) for key, values in samples.items()}
    guidance = answer.get("guidance")
    if guidance is not None:
        out["guidance"] = {key: column(value) if key in GUIDANCE_COLUMNS else value for key, value in guidance.items()}
    return out


def encode_columns(answer: dict[str, Any]) -> dict[str, Any]:
    """``answer`` with its sample and guidance columns as base64 strings (:func:`with_columns`)."""
    return with_columns(answer, COLUMN_ENCODING, _column)


def render(answer: dict[str, Any]) -> bytes:
    """The JSON text of :func:`encode_columns` of ``answer``: its numbers checked once (by
    encode_columns; the strings that replace the columns hold none), then one orjson call."""
    return orjson.dumps(encode_columns(answer), option=orjson.OPT_SERIALIZE_NUMPY)
