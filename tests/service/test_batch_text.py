"""The batch writers' text shortcuts: rows cut from one 2-D dump, and an array's text reused only
for an array of the same bits (the guidance at speed 1), never for one that merely compares equal."""

from __future__ import annotations

import math
import random

import numpy as np
import orjson
import pytest

from smoothpath.service.batch_text import _slices, same_bits

_NUMPY = orjson.OPT_SERIALIZE_NUMPY


def test_same_bits_tells_zero_from_minus_zero_and_any_one_number():
    rng = np.random.default_rng(3)
    a = rng.normal(size=500)
    assert same_bits(a, a.copy())
    b = a.copy()
    b[377] = np.nextafter(b[377], np.inf)
    assert not same_bits(a, b)
    z = np.zeros(4)
    assert not same_bits(z, -z)  # equal as numbers, not as text ("0.0" and "-0.0")
    assert not same_bits(a, a[:-1]) and not same_bits(a, a.reshape(2, 250))
    assert not same_bits(a, a.astype(np.float32).astype(np.float64)) or bool((a == a.astype(np.float32)).all())
    assert same_bits(np.zeros(0), np.zeros(0))


@pytest.mark.parametrize("per_row", [None, 1, 3, 50])
@pytest.mark.parametrize("m", [1, 2, 17])
def test_each_rows_text_is_what_orjson_writes_for_its_values(m, per_row):
    rng = np.random.default_rng(m * 100 + (per_row or 0))
    counts = rng.integers(0, 6, size=m) if per_row is None else np.full(m, per_row)
    offsets = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(counts, out=offsets[1:])
    arr = rng.normal(size=int(offsets[-1])) * 10.0 ** rng.integers(-20, 20, size=int(offsets[-1]))
    if arr.size:
        arr[0] = -0.0
    got = _slices(arr, offsets)
    assert len(got) == m
    for r in range(m):
        expected = orjson.dumps(arr[offsets[r] : offsets[r + 1]], option=_NUMPY)[1:-1]
        assert bytes(got[r]) == expected, r


FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
    "sampling": {"count": 9},
}


def _items(n: int, seed: int, **extra) -> list[dict]:
    rng = random.Random(seed)
    return [
        dict(
            FIG13,
            start={"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            goal={"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            **extra,
        )
        for _ in range(n)
    ]


def _close(a, b) -> bool:
    return all(y == pytest.approx(x, rel=1e-12, abs=1e-12) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("fmt", ["list", "columnar"])
@pytest.mark.parametrize(
    "speeds",
    [[1.0] * 6, [2.0] * 6, [0.5, 1.0, 1.0, 3.0, 1.0, 1.0]],
    ids=["all-at-1", "all-at-2", "mixed"],
)
def test_the_guidance_is_each_items_own_at_every_speed(client, fmt, speeds):
    """At speed 1 the guidance's t, turn_rate, lateral_accel and lateral_jerk have the bits of the
    samples' s, curvature, curvature and curvature_rate (their text is written once); at any other
    speed they are not, and each item's guidance is still what POST /plan answers for it alone."""
    items = [dict(item, speed=v) for item, v in zip(_items(len(speeds), seed=41), speeds)]
    d = client.post("/plan/batch", json={"items": items, "samples": True, "format": fmt}).json()
    for i, item in enumerate(items):
        alone = client.post("/plan", json=item).json()
        if fmt == "list":
            got, samples = d["results"][i]["guidance"], d["results"][i]["samples"]
        else:
            a, b = d["samples"]["offsets"][i], d["samples"]["offsets"][i + 1]
            got = {k: d["guidance"][k][a:b] for k in ("t", "turn_rate", "lateral_accel", "lateral_jerk")}
            samples = {k: d["samples"][k][a:b] for k in ("s", "curvature", "curvature_rate")}
        for key in ("t", "turn_rate", "lateral_accel", "lateral_jerk"):
            assert _close(alone["guidance"][key], got[key]), (i, key)
        v = speeds[i]
        assert _close([s / v for s in samples["s"]], got["t"])
        assert _close([v * v * k for k in samples["curvature"]], got["lateral_accel"])
        if v != 1.0:
            assert got["t"] != samples["s"]
