"""smoothpath.service.batch_decode: a batch body decoded straight into columns gives parse_items' columns, or nothing.

The decoder is a shortcut: for every body it accepts, its columns must equal those of
orjson's items read by ``parse_items`` (to the bit, every field, the groups too), and it
must refuse every body with an item that ``parse_items`` does not find valid -- then the
orjson path answers, with the model's per-item errors.  Checked on thousands of valid
items of every field, every malformed item of tests/service/test_batch_columns.py alone
and among valid ones, and the JSON details where two parsers could differ (duplicated
keys, escaped keys, integers for floats, negative zero, the body's own fields).
"""

from __future__ import annotations

import json
import random

import numpy as np
import orjson
import pytest

from smoothpath.service.batch_columns import ItemColumns, parse_items
from smoothpath.service.batch_decode import DecodedItems, decode_batch
from smoothpath.service.batch_fastpath import batch_body, long_integer
from smoothpath.service.batch_schemas import MAX_BATCH_ITEMS, BatchRequest
from tests.service.test_batch_columns import BASE, _malformed, _valid

ARRAYS = (
    "valid",
    "start",
    "goal",
    "max_curvature",
    "max_curvature_rate",
    "max_curvature_accel",
    "speed",
    "step",
    "count",
    "max_lateral_accel",
    "max_lateral_jerk",
    "group",
)
OBJECTS = ("c", "family", "words", "keys", "errors", "waypoints", "models")


def _same_columns(got: ItemColumns, want: ItemColumns) -> None:
    assert got.n == want.n
    for name in ARRAYS:
        a, b = getattr(got, name), getattr(want, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        assert a.tobytes() == b.tobytes(), name  # to the bit: NaN where omitted, the sign of zero
    for name in OBJECTS:
        a, b = getattr(got, name), getattr(want, name)
        assert a == b, name
        assert [type(v) for v in a] == [type(v) for v in b], name  # "auto" and floats alike


def _raw(body: dict) -> bytes:
    return json.dumps(body).encode()


def _accepted(raw: bytes) -> ItemColumns:
    got = decode_batch(raw)
    assert got is not None, raw[:200]
    fields, items = got
    assert isinstance(items, DecodedItems)
    _same_columns(items.columns, parse_items(orjson.loads(raw)["items"]))
    return items.columns


def test_valid_items_of_every_field_give_parse_items_columns():
    rng = random.Random(11)
    for n in (1, 7, 3000):
        cols = _accepted(_raw({"items": _valid(rng, n)}))
        assert cols.valid.all()
    # every optional field on every item, and none
    items = _valid(rng, 500)
    for i, it in enumerate(items):
        it.setdefault("shape", {"c": [1.5, "auto", 10][i % 3]})
        it.setdefault("words", ["RSR", "LSL"][: 1 + i % 2])
        it.setdefault("sampling", {"count": 1 + i} if i % 2 else {"step": 0.25, "count": None})
        it.setdefault("speed", 2 if i % 3 else 3.5)
        it.setdefault("comfort", {"max_lateral_accel": 1.5, "max_lateral_jerk": None} if i % 2 else None)
    _accepted(_raw({"items": items}))
    _accepted(_raw({"items": [BASE] * 5}))


@pytest.mark.parametrize("extra", [{}, {"format": "columnar"}, {"format": "list", "samples": True}, {"samples": False}])
def test_the_body_fields_set_are_the_orjson_paths(extra):
    raw = _raw({"items": [BASE, BASE], **extra})
    fast = batch_body(raw, BatchRequest)
    obj = orjson.loads(raw)
    slow = BatchRequest.model_construct(**obj)
    assert isinstance(fast.items, DecodedItems)
    assert fast.model_fields_set == slow.model_fields_set
    assert (fast.format, fast.samples, fast.frame) == (slow.format, slow.samples, slow.frame)
    assert list(fast.items) == obj["items"] and fast.items[1] == obj["items"][1] and len(fast.items) == 2


def test_every_malformed_item_is_refused_alone_and_among_valid_ones():
    rng = random.Random(17)
    bad = _malformed(rng)
    good = _valid(rng, 50)
    accepted = 0
    for item in bad:
        for items in ([item], good[:20] + [item] + good[20:]):
            raw = _raw({"items": items})
            got = decode_batch(raw)
            if long_integer(raw):
                continue  # left to FastAPI before the decoder (tests/service/test_batch_fastpath.py)
            try:
                want = parse_items(orjson.loads(raw)["items"])
            except orjson.JSONDecodeError:  # NaN, Infinity: not JSON
                assert got is None
                continue
            if not want.valid.all() or want.models:
                assert got is None, item  # an invalid item (or one only the model reads): the orjson path
            elif got is not None:
                accepted += 1
                _same_columns(got[1].columns, want)
    assert accepted > 50  # the valid items of the catalogue (integers, bounds, nulls) are decoded


@pytest.mark.parametrize(
    "text",
    [
        b'{"items": [{"start": {"x": 1, "x": 2.5, "y": 0, "heading": 0}, "goal": {"x": 1, "y": 2, "heading": 3},'
        b' "limits": {"max_curvature": 1}}]}',
        b'{"items": [{"start": {"\\u0078": 1, "y": -0.0, "heading": -0}, "goal": {"x": 1e2, "y": 2E-3, "heading": 3},'
        b' "limits": {"max_curvature": 1, "max_curvature_rate": null}}]}',
        b'{"items": [{"start": {"x": 1, "y": 0, "heading": 0}, "goal": {"x": 1, "y": 2, "heading": 3},'
        b' "limits": {"max_curvature": 2, "max_curvature": 1}, "limits": {"max_curvature": 3}}], "format": "list"}',
        b' {"items":[{"start":{"x":0,"y":0,"heading":0},"goal":{"x":0,"y":0,"heading":0},'
        b'"limits":{"max_curvature":1e-300}}]}\n',
        b'{"items": [{"start": {"x": 0.1, "y": 0.2, "heading": 0.3}, "goal": {"x": 1e9, "y": -1e9, "heading": 1e6},'
        b' "limits": {"max_curvature": 1}, "speed": 10000, "sampling": {"count": 999999999999999999}}]}',
    ],
)
def test_json_details_where_two_parsers_could_differ(text):
    _accepted(text)


@pytest.mark.parametrize(
    "text",
    [
        b"",
        b"[]",
        b'{"items": []}',
        b'{"items": {}}',
        b'{"items": [1]}',
        b'{"items": [{"start": {"x": NaN, "y": 0, "heading": 0}}]}',
        b'{"items": [{"start": {"x": 1e400, "y": 0, "heading": 0}, "goal": {"x": 1, "y": 2, "heading": 3},'
        b' "limits": {"max_curvature": 1}}]}',
        b'\xef\xbb\xbf{"items": []}',
        b'{"items": [], "frame": "local"}',
        b'{"items": [' + b",".join([json.dumps(BASE).encode()] * 2) + b'], "format": "table"}',
        b'{"items": [' + b",".join([json.dumps(BASE).encode()] * 2) + b'], "samples": 1}',
        b'{"items": [' + b",".join([json.dumps(BASE).encode()] * 2) + b'], "obstacles": []}',
        b'{"items": [' + json.dumps(BASE).encode() + b"]}trailing",
        b'{"items": [' + json.dumps(dict(BASE, sampling={"count": -(10**30)})).encode() + b"]}",
        b'{"items": [' + json.dumps(dict(BASE, sampling={"count": 0})).encode() + b"]}",
    ],
)
def test_bodies_the_decoder_leaves_to_the_orjson_path(text):
    assert decode_batch(text) is None


def test_integers_of_any_length_are_read_as_python_reads_them():
    rng = random.Random(8)
    for _ in range(300):
        digits = str(rng.randint(1, 9)) + "".join(rng.choice("0123456789") for _ in range(rng.randint(18, 320)))
        sign = rng.choice(["", "-"])
        item = (
            '{"start": {"x": 0, "y": 0, "heading": 0}, "goal": {"x": 1, "y": 2, "heading": 3}, '
            f'"limits": {{"max_curvature": {digits}}}, "sampling": {{"count": {digits}}}}}'
        )
        text = ('{"items": [' + item + "]}").encode()
        assert long_integer(text)
        got = decode_batch(text)
        if len(digits) > 308:  # past float64: refused (FastAPI's path answers, with the model's error)
            assert got is None
            continue
        cols = got[1].columns
        want = parse_items(json.loads(text)["items"])  # the json module reads integers exactly
        _same_columns(cols, want)
        assert cols.max_curvature[0] == float(int(digits)) and cols.count[0] == min(int(digits), 1 << 62)
        neg = text.replace(b'"x": 1,', b'"x": ' + (sign + digits).encode() + b",")
        got = decode_batch(neg)
        assert got is None or got[1].columns.goal[0, 0] == float(int(sign + digits))  # beyond 1e9: refused


def test_a_batch_past_the_item_cap_is_left_to_the_orjson_path():
    raw = b'{"items": [' + b",".join([json.dumps(BASE).encode()] * (MAX_BATCH_ITEMS + 1)) + b"]}"
    assert decode_batch(raw) is None
    assert batch_body(raw, BatchRequest) is None  # and refused there too: FastAPI's 422


def test_random_doubles_are_read_as_orjson_reads_them():
    rng = np.random.default_rng(5)
    bits = rng.integers(0, 2**63, size=4000, dtype=np.uint64) | (rng.integers(0, 2, 4000, dtype=np.uint64) << 63)
    values = bits.view(np.float64)
    values = values[np.isfinite(values) & (np.abs(values) <= 1e6)]
    values = np.concatenate([values, rng.uniform(-20, 20, 2000), rng.uniform(-1e9, 1e9, 2000)])
    texts = [repr(float(v)) for v in values] + [f"{v:.25e}" for v in values] + [f"{v:.12f}" for v in values]
    for first in range(0, len(texts), MAX_BATCH_ITEMS):
        chunk = texts[first : first + MAX_BATCH_ITEMS]
        part = (
            '{"items": ['
            + ",".join(
                '{"start": {"x": 0, "y": 0, "heading": 0}, "goal": {"x": ' + t + ', "y": 0, "heading": 0}, '
                '"limits": {"max_curvature": 1}}'
                for t in chunk
            )
            + "]}"
        ).encode()
        cols = _accepted(part)
        assert cols.goal[:, 0].tobytes() == np.array([float(t) for t in chunk]).tobytes()


def test_an_item_the_core_refuses_in_a_decoded_batch_gets_the_orjson_paths_error(client):
    """A decoded batch keeps its raw items for the errors found past the schema (here the tuning's
    range of max_curvature): the answer is the one FastAPI's path gives, with the item read back."""
    from fastapi.testclient import TestClient

    from smoothpath.service.app import create_app
    from smoothpath.service.settings import Settings

    items = [BASE, dict(BASE, limits={"max_curvature": 1e12}), dict(BASE, words=["RSR"])]
    raw = _raw({"items": items})
    fields, decoded = decode_batch(raw)
    assert decoded.columns.valid.all()  # valid for the schema: the core refuses it
    headers = {"content-type": "application/json"}
    fast = client.post("/plan/batch", content=raw, headers=headers).json()
    with TestClient(create_app(Settings(fast_path=False))) as slow_client:
        slow = slow_client.post("/plan/batch", content=raw, headers=headers).json()
    assert fast["errors"] == slow["errors"] == 1
    assert fast["results"][1] == slow["results"][1] and fast["results"][1]["field"] == "limits.max_curvature"
    for a, b in zip(fast["results"], slow["results"]):
        a.pop("solve_time_ms", None), b.pop("solve_time_ms", None)
    assert fast == slow
