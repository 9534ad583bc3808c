"""POST /plan with ``Accept: application/vnd.smoothpath.binary-columns``: a one-line JSON head, a line
feed, and the sample and guidance columns as float64 little-endian bytes, decoded here with the standard
library alone (struct) and compared to the bit with the JSON answer's numbers; everything else the same;
a non-finite number is refused; and the negotiation among JSON, base64 and binary (errors staying JSON:
tests/service/test_base64_columns.py, for both representations)."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest

from smoothpath.service import base64_columns
from smoothpath.service.binary_columns import COLUMN_ENCODING, MEDIA_TYPE, render, representation
from smoothpath.service.responses import NonFiniteOutputError
from tests.service.test_base64_columns import BODIES, GUIDANCE_COLUMNS, plain_and_packed


def _split(content: bytes) -> tuple[dict, bytes]:
    head, sep, tail = content.partition(b"\n")
    assert sep == b"\n"
    return json.loads(head), tail


def _floats(tail: bytes, spot: dict) -> list[float]:
    assert set(spot) == {"offset", "count"}
    o, n = spot["offset"], spot["count"]
    assert o % 8 == 0 and o + 8 * n <= len(tail)
    return list(struct.unpack_from(f"<{n}d", tail, o))


@pytest.mark.parametrize("name", list(BODIES))
def test_binary_columns_are_the_json_answer_s_numbers_to_the_bit(client, name):
    a, packed = plain_and_packed(client, BODIES[name], MEDIA_TYPE)
    b, tail = _split(packed.content)
    assert b.pop("column_encoding") == COLUMN_ENCODING == "float64le-tail" and "column_encoding" not in a
    columns = list(a["samples"])
    if name == "wgs84":
        assert {"lat", "lon", "course"} <= set(columns)
    assert list(b["samples"]) == columns  # the JSON answer's columns, in its order
    spots = [b["samples"][key] for key in columns] + [b["guidance"][key] for key in GUIDANCE_COLUMNS]
    for key in columns:
        assert _floats(tail, b["samples"][key]) == a["samples"][key], key  # == on floats: to the bit
    for key in GUIDANCE_COLUMNS:
        assert _floats(tail, b["guidance"][key]) == a["guidance"][key], key
    # the columns one after another in the head's order, and nothing else in the tail
    assert [s["offset"] for s in spots] == list(np.cumsum([0] + [8 * s["count"] for s in spots[:-1]]))
    assert len(tail) == sum(8 * s["count"] for s in spots)
    for key in ("speed", "duration", "cost"):
        assert b["guidance"][key] == a["guidance"][key]
    for key in set(a) - {"samples", "guidance", "solve_time_ms"}:
        assert b[key] == a[key], key


def test_a_non_finite_number_is_refused_not_sent():
    answer = {"word": "LSL", "samples": {"s": np.array([0.0, 1.0]), "x": np.array([0.0, math.nan])}}
    with pytest.raises(NonFiniteOutputError, match=r"samples\.x"):
        render(answer)
    head, tail = _split(render({"word": "LSL", "samples": {"s": np.array([0.0, 0.5])}, "guidance": None}))
    assert head == {"word": "LSL", "samples": {"s": {"offset": 0, "count": 2}}, "guidance": None,
                    "column_encoding": COLUMN_ENCODING}  # fmt: skip
    assert struct.unpack("<2d", tail) == (0.0, 0.5)


def test_negotiation():
    b64 = base64_columns.MEDIA_TYPE
    cases = {
        None: "json",
        "": "json",
        "*/*": "json",
        "application/json": "json",
        MEDIA_TYPE: "binary",
        MEDIA_TYPE.upper(): "binary",
        f"{MEDIA_TYPE}, {b64};q=0.9, application/json;q=0.8": "binary",  # the Python client's
        f"{b64}, application/json;q=0.9": "base64",
        f"{MEDIA_TYPE};q=0.5, {b64}": "base64",
        f"{b64}, {MEDIA_TYPE}": "base64",  # a tie keeps the earlier: json, base64, binary
        f"application/json, {MEDIA_TYPE}": "json",
        f"{MEDIA_TYPE};q=0.4, */*;q=0.5": "json",
        f"{MEDIA_TYPE};q=0": "json",
        f"{MEDIA_TYPE};q=nope": "json",
    }
    for accept, expected in cases.items():
        assert representation(accept) == expected, accept
