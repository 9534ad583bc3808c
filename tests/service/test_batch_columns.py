"""smoothpath.service.batch_columns: the column reading accepts exactly the items PlanRequest accepts, with its values.

Thousands of items, valid and malformed (wrong types, missing and unknown fields, NaN and
Infinity as numbers and as strings, booleans, out-of-range limits, via points, bad shapes,
words, sampling and comfort), each compared with ``PlanRequest.model_validate`` of the
same item alone: the same verdict, and for a valid item the same numbers.
"""

from __future__ import annotations

import copy
import math
import random

import numpy as np
import pytest
from pydantic import ValidationError

from smoothpath.service.batch_columns import parse_items
from smoothpath.service.plan_schemas import PlanRequest

BASE = {
    "start": {"x": 1.0, "y": -2.0, "heading": 0.5},
    "goal": {"x": 10.0, "y": 3.0, "heading": -1.0},
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
}

BAD_NUMBERS = [
    math.nan,
    math.inf,
    -math.inf,
    "NaN",
    "Infinity",
    "-Infinity",
    "1.0",
    True,
    False,
    None,
    [1.0],
    {"v": 1},
    10**400,
    1e300,
    -1e300,
    0,
    -1,
    2,
    0.0,
    -0.0,
    1e-300,
    2**63,
    5,
]

PATHS = [
    ("start", "x"),
    ("start", "y"),
    ("start", "heading"),
    ("goal", "x"),
    ("goal", "y"),
    ("goal", "heading"),
    ("limits", "max_curvature"),
    ("limits", "max_curvature_rate"),
    ("limits", "max_curvature_accel"),
    ("shape", "c"),
    ("speed",),
    ("sampling", "count"),
    ("sampling", "step"),
    ("comfort", "max_lateral_accel"),
    ("comfort", "max_lateral_jerk"),
]


def _set(item: dict, path: tuple, value) -> dict:
    item = copy.deepcopy(item)
    node = item
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(node.get(key), dict) or key not in node else node[key]
        if not isinstance(node, dict):
            return item
    node[path[-1]] = value
    return item


def _malformed(rng: random.Random) -> list:
    items = []
    for path in PATHS:
        for value in BAD_NUMBERS:
            items.append(_set(BASE, path, value))
    for value in (1e9, 1e9 + 1, -1e9, 1e6, 1e6 + 1, -1e6 - 1, 1e4, 1e4 + 1):
        for path in PATHS[:6] + [("speed",)]:
            items.append(_set(BASE, path, value))
    item = copy.deepcopy(BASE)
    items += [
        None,
        1,
        "item",
        [],
        [BASE],
        {},
        {"start": BASE["start"]},
        dict(BASE, extra=1),
        dict(BASE, start={"x": 1.0, "y": 2.0}),
        dict(BASE, start={"x": 1.0, "y": 2.0, "heading": 0.0, "z": 1.0}),
        dict(BASE, start=[1.0, 2.0, 0.0]),
        dict(BASE, goal=None),
        dict(BASE, limits={}),
        dict(BASE, limits=None),
        dict(BASE, limits={"max_curvature": 1.0, "bogus": 2}),
        dict(BASE, limits={"max_curvature_rate": 1.0}),
        dict(BASE, shape=None),
        dict(BASE, shape={}),
        dict(BASE, shape={"c": "auto"}),
        dict(BASE, shape={"c": "Auto"}),
        dict(BASE, shape={"c": 0.2}),
        dict(BASE, shape={"c": 0.19}),
        dict(BASE, shape={"c": 10}),
        dict(BASE, shape={"c": 10.01}),
        dict(BASE, shape={"c": 1.0, "d": 2}),
        dict(BASE, shape="auto"),
        dict(BASE, words=None),
        dict(BASE, words=[]),
        dict(BASE, words=["LSL"]),
        dict(BASE, words=["LSL", "LSL"]),
        dict(BASE, words=["lsl"]),
        dict(BASE, words="LSL"),
        dict(BASE, words=["LSL", "RSR", "LSR", "RSL", "LRL", "RLR"]),
        dict(BASE, words=["LSL", "RSR", "LSR", "RSL", "LRL", "RLR", "LSL"]),
        dict(BASE, words=[1]),
        dict(BASE, sampling=None),
        dict(BASE, sampling={}),
        dict(BASE, sampling={"count": 5, "step": 0.1}),
        dict(BASE, sampling={"count": 5, "step": None}),
        dict(BASE, sampling={"count": None, "step": 0.5}),
        dict(BASE, sampling={"count": 5.0}),
        dict(BASE, sampling={"count": 0}),
        dict(BASE, sampling={"n": 5}),
        dict(BASE, sampling=[5]),
        dict(BASE, comfort=None),
        dict(BASE, comfort={}),
        dict(BASE, comfort={"x": 1}),
        dict(BASE, comfort={"max_lateral_accel": None, "max_lateral_jerk": 2.0}),
        dict(BASE, comfort=1.0),
        dict(BASE, speed=None),
        dict(BASE, waypoints=[]),
        dict(BASE, waypoints=[{"x": 1.0, "y": 2.0}]),
        dict(BASE, waypoints=[{"x": "a", "y": 2.0}]),
        dict(BASE, waypoints=None),
        dict(BASE, waypoints=[{"x": 1.0}]),
        item,
    ]
    # random combinations of several faults
    for _ in range(400):
        it = copy.deepcopy(BASE)
        for _ in range(rng.randint(1, 3)):
            it = _set(it, rng.choice(PATHS), rng.choice(BAD_NUMBERS + [1.0, 0.5, 3]))
        items.append(it)
    return items


def _valid(rng: random.Random, n: int) -> list:
    out = []
    for _ in range(n):
        it = {
            "start": {"x": rng.uniform(-20, 20), "y": rng.randint(-20, 20), "heading": rng.uniform(-4, 4)},
            "goal": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-4, 4)},
            "limits": rng.choice(
                [
                    {"max_curvature": 1.0},
                    {"max_curvature": 2, "max_curvature_rate": 1.0},
                    {"max_curvature": 0.5, "max_curvature_rate": None, "max_curvature_accel": 0.3},
                ]
            ),
        }
        if rng.random() < 0.3:
            it["shape"] = {"c": rng.choice(["auto", 1.0, 3, 0.2, 10.0])}
        if rng.random() < 0.2:
            it["words"] = rng.sample(["LSL", "RSR", "LSR", "RSL", "LRL", "RLR"], rng.randint(1, 6))
        if rng.random() < 0.2:
            it["sampling"] = rng.choice([{"count": rng.randint(1, 60)}, {"step": rng.uniform(0.1, 2.0)}])
        if rng.random() < 0.1:
            it["speed"] = rng.uniform(0.1, 20)
        if rng.random() < 0.1:
            it["comfort"] = {"max_lateral_accel": rng.uniform(0.1, 3)}
        out.append(it)
    return out


def _expected(item):
    try:
        return PlanRequest.model_validate(item)
    except ValidationError as exc:
        return exc


def _check(items) -> None:
    cols = parse_items(items)
    for i, item in enumerate(items):
        want = _expected(item)
        if isinstance(want, ValidationError):
            assert not cols.valid[i], f"item {i} {item!r}: the model refuses it"
            got = cols.errors[i]
            assert got.errors() == want.errors(), f"item {i}"
            continue
        if want.waypoints:
            assert not cols.valid[i] and cols.waypoints.get(i), f"item {i}"
            continue
        assert cols.valid[i], f"item {i} {item!r}: the model accepts it"
        assert tuple(cols.start[i]) == (want.start.x, want.start.y, want.start.heading)
        assert tuple(cols.goal[i]) == (want.goal.x, want.goal.y, want.goal.heading)
        lim = want.limits
        assert cols.max_curvature[i] == lim.max_curvature
        for name in ("max_curvature_rate", "max_curvature_accel"):
            v = getattr(lim, name)
            got = getattr(cols, name)[i]
            assert math.isnan(got) if v is None else got == v, (i, name)
        assert cols.c[i] == want.shape.c and type(cols.c[i]) is type(want.shape.c)
        assert cols.words[i] == (None if want.words is None else tuple(want.words))
        assert cols.speed[i] == want.speed
        s = want.sampling
        assert math.isnan(cols.step[i]) if s is None or s.step is None else cols.step[i] == s.step
        assert cols.count[i] == (-1 if s is None or s.count is None else min(s.count, 1 << 62))
        cm = want.comfort
        for name in ("max_lateral_accel", "max_lateral_jerk"):
            v = None if cm is None else getattr(cm, name)
            got = getattr(cols, name)[i]
            assert math.isnan(got) if v is None else got == v, (i, name)
        key = cols.keys[cols.group[i]]
        assert key == (
            lim.max_curvature,
            lim.max_curvature_rate,
            lim.max_curvature_accel,
            want.shape.c,
            want.shape.family,
            None if want.words is None else tuple(want.words),
        )


def test_malformed_items_alone_and_among_valid_ones():
    rng = random.Random(17)
    bad = _malformed(rng)
    good = _valid(rng, 600)
    _check(bad)
    mixed = bad + good
    rng.shuffle(mixed)
    _check(mixed)
    assert sum(1 for it in mixed if isinstance(_expected(it), ValidationError)) > 300


def test_valid_items_of_the_common_form_read_together():
    items = _valid(random.Random(3), 2000)
    cols = parse_items(items)
    assert cols.valid.all() and not cols.errors and not cols.models  # the model never ran
    _check(items)


@pytest.mark.parametrize("bad", [math.nan, "NaN", True, None, {"x": 1}])
def test_one_bad_value_in_a_large_batch_only_fails_its_item(bad):
    items = _valid(random.Random(5), 500)
    items[123] = _set(items[123], ("goal", "y"), bad)
    cols = parse_items(items)
    assert not cols.valid[123] and 123 in cols.errors
    assert cols.valid.sum() == 499 and len(cols.models) <= 1
    _check(items)


def test_groups_share_limits_shape_and_words():
    items = [
        BASE,
        dict(BASE, shape={"c": "auto"}),
        dict(BASE, words=["LSL"]),
        BASE,
        dict(BASE, limits={"max_curvature": 1, "max_curvature_rate": 1}),
    ]
    cols = parse_items(items)
    assert cols.group.tolist() == [0, 0, 1, 0, 0]
    assert np.array_equal(cols.valid, np.ones(5, dtype=bool))


def _reference_groups(cols) -> tuple[list, list]:
    """The groups by a dict of every valid item's key, in order of first appearance."""
    keys: dict = {}
    group = []
    for i in range(cols.n):
        if not cols.valid[i]:
            group.append(-1)
            continue
        rate, accel = cols.max_curvature_rate[i], cols.max_curvature_accel[i]
        key = (
            float(cols.max_curvature[i]),
            None if rate != rate else float(rate),
            None if accel != accel else float(accel),
            cols.c[i],
            cols.family[i],
            cols.words[i],
        )
        group.append(keys.setdefault(key, len(keys)))
    return list(keys), group


@pytest.mark.parametrize(
    "other",
    [
        None,  # one key for the whole batch
        {"limits": {"max_curvature": 1.0000000000000002, "max_curvature_rate": 1.0}},
        {"limits": {"max_curvature": 1.0}},
        {"limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0, "max_curvature_accel": 2.0}},
        {"shape": {"c": 2.0}},
        {"shape": {"family": "ramp"}},
        {"words": ["LSL"]},
        {"words": ["RSR", "LSL"]},
        {"limits": {"max_curvature": 1, "max_curvature_rate": 1}},  # integers: the same key
        {"shape": {"c": "auto"}},  # the default, spelled out: the same key
    ],
)
def test_groups_of_a_batch_with_one_key_and_one_item_apart(other):
    rng = random.Random(23)
    items = [dict(BASE, words=["LSL", "RSR"]) for _ in range(300)]
    for it in items:
        it["start"] = {"x": rng.uniform(-9, 9), "y": rng.uniform(-9, 9), "heading": rng.uniform(-3, 3)}
    if other is not None:
        items[rng.randrange(300)] = dict(items[0], **other)
    cols = parse_items(items)
    keys, group = _reference_groups(cols)
    assert cols.keys == keys and cols.group.tolist() == group
    spelled_alike = other is None or other in (
        {"limits": {"max_curvature": 1, "max_curvature_rate": 1}},
        {"shape": {"c": "auto"}},
    )
    assert len(keys) == (1 if spelled_alike else 2)
