"""The items of a POST /plan/batch as columns, validated with array operations.

:func:`parse_items` turns the raw items (JSON values) into one array per field
(:class:`ItemColumns`).  An item of the common form -- a JSON object whose fields
are among those of a /plan request without via points, each of the type its schema
asks -- is read with C-level maps over all such items at once, and its numbers are
checked with vectorised finiteness and range tests: exactly the constraints of
:class:`service.plan_schemas.PlanRequest` (strict types: a number is a JSON number,
never a string or a boolean; NaN and Infinity refused; the same bounds).  Every other
item, and every item that fails one of those tests, is validated on its own by
``PlanRequest.model_validate``, so its error -- or, for a valid item of an unusual
form, its values -- are exactly what that model gives: the error messages and fields
are today's, and the fast reading only decides which items need the model.
``tests/service/test_batch_columns.py`` compares both on many malformed items.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from itertools import chain
from operator import itemgetter, methodcaller
from typing import Any

import numpy as np
from pydantic import ValidationError

from .plan_schemas import MAX_COORDINATE, MAX_HEADING, MAX_SPEED, WORD_CHOICES, PlanRequest
from .schemas import C_MAX, C_MIN

__all__ = ["COUNT_CAP", "ItemColumns", "numbers_ok", "parse_items", "with_groups"]

_NUMBER = (float, int)
_ITEM_FIELDS = frozenset(("start", "goal", "limits", "shape", "words", "speed", "sampling", "comfort"))
_LIMIT_FIELDS = frozenset(("max_curvature", "max_curvature_rate", "max_curvature_accel"))
_SAMPLING_FIELDS = frozenset(("step", "count"))
_COMFORT_FIELDS = frozenset(("max_lateral_accel", "max_lateral_jerk"))
_WORDS = frozenset(WORD_CHOICES)
_pose = itemgetter("x", "y", "heading")
_NONE = type(None)
_ABSENT = object()
#: Sample counts are held up to this (a larger one is past any max_samples and refused alike).
COUNT_CAP = 1 << 62


@dataclass
class ItemColumns:
    """The items as columns (n rows, item order).

    ``valid``: the item is a valid two-pose /plan request (else ``errors[i]`` holds its
    pydantic ValidationError, or ``waypoints[i]`` is True: a valid item with via points).
    Numbers: ``start``, ``goal`` (n, 3) (x m, y m, heading rad), ``max_curvature``,
    ``max_curvature_rate``, ``max_curvature_accel`` (NaN where omitted), ``speed``,
    ``step`` (NaN: none), ``count`` (-1: none), ``max_lateral_accel``,
    ``max_lateral_jerk`` (NaN: none).  Per item as Python objects: ``c`` (float or
    "auto"), ``words`` (tuple or None), ``models`` (the PlanRequest of an item the model
    validated, for logs), and ``group`` (index into ``keys``: items with the same
    limits, shape and words).
    """

    n: int
    valid: np.ndarray
    errors: dict
    waypoints: dict
    start: np.ndarray
    goal: np.ndarray
    max_curvature: np.ndarray
    max_curvature_rate: np.ndarray
    max_curvature_accel: np.ndarray
    speed: np.ndarray
    step: np.ndarray
    count: np.ndarray
    max_lateral_accel: np.ndarray
    max_lateral_jerk: np.ndarray
    c: list
    family: list
    words: list
    models: dict
    group: np.ndarray
    keys: list

    def has_comfort(self) -> bool:
        return bool(np.isfinite(self.max_lateral_accel).any() or np.isfinite(self.max_lateral_jerk).any())


def _types(values: Iterable[Any]) -> set[type]:
    return set(map(type, values))


def _floats(values: list[Any]) -> np.ndarray | None:
    """float64 array of JSON numbers (float or int, never bool), or None if any is not one
    (or an int past float64)."""
    if not _types(values) <= {float, int}:
        return None
    try:
        return np.array(values, dtype=float)
    except OverflowError:
        return None


def _optional(values: list[Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """(float64 array with NaN for None, None mask), or None if a value is neither a number nor null."""
    types = _types(values)
    if not types <= {float, int, _NONE}:
        return None
    if _NONE not in types:
        try:
            return np.array(values, dtype=float), np.zeros(len(values), dtype=bool)
        except OverflowError:
            return None
    none = np.equal(np.array(values, dtype=object), None)  # type: ignore[call-overload]  # element-wise is None; stubs lack None
    try:
        arr = np.array([0.0 if v is None else v for v in values] if none.any() else values, dtype=float)
    except OverflowError:
        return None
    arr[none] = np.nan
    return arr, none


def _present(items: list, name: str, fields: set | None = None) -> list:
    """(index, value) of the items that have field ``name`` (none when ``fields``, the fields of
    all items, lacks it; else one C-level pass when none has it)."""
    if fields is not None and name not in fields:
        return []
    vals = list(map(methodcaller("get", name, _ABSENT), items))
    if _types(vals) == {object}:
        return []
    return [(i, v) for i, v in enumerate(vals) if v is not _ABSENT]


def _fast_columns(items: list[dict[str, Any]]) -> tuple[dict[str, Any], np.ndarray] | None:
    """Read ``items`` (all dicts with fields in _ITEM_FIELDS) into columns; returns a dict of
    columns and the ok mask, or None when a column cannot be read as a whole (then every item
    is taken on its own)."""
    m = len(items)
    ok = np.ones(m, dtype=bool)
    cols: dict[str, Any] = {}
    fields = set(chain.from_iterable(items))  # the fields any item has (one C-level pass)
    for name in ("start", "goal"):
        try:
            poses = list(map(itemgetter(name), items))
        except KeyError:
            return None
        if _types(poses) != {dict} or set(map(len, poses)) != {3}:
            return None
        try:
            vals = list(map(_pose, poses))
        except KeyError:
            return None
        arr = _floats(list(chain.from_iterable(vals)))
        if arr is None:
            return None
        cols[name] = arr.reshape(m, 3)
    try:
        limits = list(map(itemgetter("limits"), items))
    except KeyError:
        return None
    if _types(limits) != {dict} or not all(map(_LIMIT_FIELDS.issuperset, limits)):
        return None
    try:
        k = _floats(list(map(itemgetter("max_curvature"), limits)))
    except KeyError:
        return None
    if k is None:
        return None
    cols["max_curvature"] = k
    limit_fields = set(chain.from_iterable(limits))
    nones = []
    for name in ("max_curvature_rate", "max_curvature_accel"):
        if name not in limit_fields:
            cols[name] = np.full(m, np.nan)
            nones.append(np.ones(m, dtype=bool))
            continue
        got = _optional(list(map(methodcaller("get", name), limits)))
        if got is None:
            return None
        cols[name], none = got
        nones.append(none)
    # shape: {"c": number in [C_MIN, C_MAX] or "auto"} (default "auto"); an explicit null is refused
    c: list[float | str] = ["auto"] * m
    for i, sh in _present(items, "shape", fields):
        if type(sh) is not dict or not sh.keys() <= {"c"}:
            ok[i] = False
            continue
        v = sh.get("c", "auto")
        if type(v) is str and v == "auto":
            continue
        if type(v) in _NUMBER:
            try:
                f = float(v)
            except OverflowError:
                f = math.inf
            if math.isfinite(f) and C_MIN <= f <= C_MAX:
                c[i] = f
                continue
        ok[i] = False
    cols["c"] = c
    cols["family"] = ["bump"] * m  # a shape that names its family is read by the model (_from_model)
    # words: a list of 1..6 distinct words, or null / absent
    wout: list = [None] * m
    for i, w in _present(items, "words", fields):
        if w is None:
            continue
        if (
            type(w) is not list
            or not 1 <= len(w) <= 6
            or not all(type(x) is str and x in _WORDS for x in w)
            or len(set(w)) != len(w)
        ):
            ok[i] = False
            continue
        wout[i] = tuple(w)
    cols["words"] = wout
    # speed: a number in (0, MAX_SPEED], default 1
    if "speed" in fields:
        speeds = list(map(methodcaller("get", "speed", 1.0), items))  # null: not a number, refused
        sp = _floats(speeds)
    else:
        sp = np.ones(m)
    if sp is None:
        return None
    cols["speed"] = sp
    ok &= numbers_ok(
        cols["start"],
        cols["goal"],
        k,
        cols["max_curvature_rate"],
        nones[0],
        cols["max_curvature_accel"],
        nones[1],
        sp,
    )
    # sampling: null, or exactly one of step (> 0, finite) and count (int >= 1)
    step = np.full(m, np.nan)
    count = np.full(m, -1, dtype=np.int64)
    for i, s in _present(items, "sampling", fields):
        if s is None:
            continue
        if type(s) is not dict or not _SAMPLING_FIELDS.issuperset(s):
            ok[i] = False
            continue
        st, ct = s.get("step"), s.get("count")
        if (st is None) == (ct is None):
            ok[i] = False
            continue
        if st is not None:
            if type(st) not in _NUMBER:
                ok[i] = False
                continue
            try:
                f = float(st)
            except OverflowError:
                ok[i] = False
                continue
            if not (math.isfinite(f) and f > 0.0):
                ok[i] = False
                continue
            step[i] = f
        else:
            if type(ct) is not int or ct < 1:
                ok[i] = False
                continue
            count[i] = min(ct, COUNT_CAP)
    cols["step"], cols["count"] = step, count
    # comfort: null, or {max_lateral_accel, max_lateral_jerk}, each null or > 0 finite
    acc = np.full(m, np.nan)
    jerk = np.full(m, np.nan)
    for i, s in _present(items, "comfort", fields):
        if s is None:
            continue
        if type(s) is not dict or not _COMFORT_FIELDS.issuperset(s):
            ok[i] = False
            continue
        for name, out in (("max_lateral_accel", acc), ("max_lateral_jerk", jerk)):
            v = s.get(name)
            if v is None:
                continue
            if type(v) not in _NUMBER:
                ok[i] = False
                break
            try:
                f = float(v)
            except OverflowError:
                ok[i] = False
                break
            if not (math.isfinite(f) and f > 0.0):
                ok[i] = False
                break
            out[i] = f
    cols["max_lateral_accel"], cols["max_lateral_jerk"] = acc, jerk
    return cols, ok


def numbers_ok(
    start: np.ndarray,
    goal: np.ndarray,
    k: np.ndarray,
    rate: np.ndarray,
    rate_none: np.ndarray,
    accel: np.ndarray,
    accel_none: np.ndarray,
    speed: np.ndarray,
) -> np.ndarray:
    """Per item, whether its numbers are within the bounds of PlanRequest: |x|, |y| <=
    MAX_COORDINATE and |heading| <= MAX_HEADING for ``start`` and ``goal`` (n, 3);
    max_curvature ``k`` finite and > 0; ``rate`` and ``accel`` finite and > 0 where not
    omitted (``*_none``); 0 < ``speed`` <= MAX_SPEED (NaN fails every test)."""
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(k) & (k > 0.0)
        for pose in (start, goal):
            ok &= (np.abs(pose[:, :2]) <= MAX_COORDINATE).all(axis=1) & (np.abs(pose[:, 2]) <= MAX_HEADING)
        ok &= rate_none | (np.isfinite(rate) & (rate > 0.0))
        ok &= accel_none | (np.isfinite(accel) & (accel > 0.0))
        ok &= np.isfinite(speed) & (speed > 0.0) & (speed <= MAX_SPEED)
    return ok


def _is_number(v: Any) -> bool:
    return type(v) is float or (type(v) is int and -(1 << 1000) < v < (1 << 1000))


def _plain_types(item: dict) -> bool:
    """Whether the columns of :func:`_fast_columns` can read ``item`` (types only; the values
    are checked there)."""
    for name in ("start", "goal"):
        pose = item.get(name)
        if (
            type(pose) is not dict
            or len(pose) != 3
            or not all(_is_number(pose.get(k, "")) for k in ("x", "y", "heading"))
        ):
            return False
    lim = item.get("limits")
    if type(lim) is not dict or not _LIMIT_FIELDS.issuperset(lim) or not _is_number(lim.get("max_curvature", "")):
        return False
    if not all(v is None or _is_number(v) for v in lim.values()):
        return False
    return _is_number(item.get("speed", 1.0))


def _from_model(cols: dict, i: int, item: PlanRequest) -> None:
    cols["start"][i] = (item.start.x, item.start.y, item.start.heading)
    cols["goal"][i] = (item.goal.x, item.goal.y, item.goal.heading)
    lim = item.limits
    cols["max_curvature"][i] = lim.max_curvature
    cols["max_curvature_rate"][i] = np.nan if lim.max_curvature_rate is None else lim.max_curvature_rate
    cols["max_curvature_accel"][i] = np.nan if lim.max_curvature_accel is None else lim.max_curvature_accel
    cols["c"][i] = item.shape.c
    cols["family"][i] = item.shape.family
    cols["words"][i] = None if item.words is None else tuple(item.words)
    cols["speed"][i] = item.speed
    s = item.sampling
    cols["step"][i] = np.nan if s is None or s.step is None else s.step
    cols["count"][i] = -1 if s is None or s.count is None else min(s.count, COUNT_CAP)
    cm = item.comfort
    cols["max_lateral_accel"][i] = np.nan if cm is None or cm.max_lateral_accel is None else cm.max_lateral_accel
    cols["max_lateral_jerk"][i] = np.nan if cm is None or cm.max_lateral_jerk is None else cm.max_lateral_jerk


def _empty(n: int) -> dict:
    return {
        "start": np.zeros((n, 3)),
        "goal": np.zeros((n, 3)),
        "max_curvature": np.ones(n),
        "max_curvature_rate": np.full(n, np.nan),
        "max_curvature_accel": np.full(n, np.nan),
        "speed": np.ones(n),
        "step": np.full(n, np.nan),
        "count": np.full(n, -1, dtype=np.int64),
        "max_lateral_accel": np.full(n, np.nan),
        "max_lateral_jerk": np.full(n, np.nan),
        "c": ["auto"] * n,
        "family": ["bump"] * n,
        "words": [None] * n,
    }


def parse_items(items: list) -> ItemColumns:
    """The columns of ``items`` (raw JSON values); see the module docstring."""
    n = len(items)
    cols = _empty(n)
    valid = np.zeros(n, dtype=bool)
    errors: dict = {}
    waypoints: dict = {}
    models: dict = {}
    # the items of the common form, read together
    if _types(items) == {dict} and all(map(_ITEM_FIELDS.issuperset, items)):
        plain = list(range(n))
    else:
        plain = [i for i, it in enumerate(items) if type(it) is dict and _ITEM_FIELDS.issuperset(it)]
    slow = sorted(set(range(n)) - set(plain)) if len(plain) != n else []
    if plain:
        idx = np.array(plain, dtype=np.int64)
        sub = items if len(plain) == n else [items[i] for i in plain]
        got = _fast_columns(sub)
        if got is None and len(sub) > 1:
            # a column that cannot be read as a whole: the items whose types do not fit go to the
            # model, the others are read together
            keep = [i for i, it in zip(plain, sub) if _plain_types(it)]
            slow.extend(sorted(set(plain) - set(keep)))
            plain = keep
            idx = np.array(plain, dtype=np.int64)
            sub = [items[i] for i in plain]
            got = _fast_columns(sub) if sub else None
            if got is None:
                slow.extend(plain)
        if got is not None:
            fast, ok = got
            for key, arr in fast.items():
                if type(cols[key]) is list:
                    if len(plain) == n:
                        cols[key] = arr
                    else:
                        for i, v in zip(plain, arr):
                            cols[key][i] = v
                else:
                    cols[key][idx] = arr
            valid[idx[ok]] = True
            slow.extend(idx[~ok].tolist())
        elif len(sub) == 1:
            slow.extend(plain)
    for i in sorted(slow):
        try:
            item = PlanRequest.model_validate(items[i])
        except ValidationError as exc:
            errors[i] = exc
            continue
        models[i] = item
        if item.waypoints:
            waypoints[i] = True
            continue
        _from_model(cols, i, item)
        valid[i] = True
    return with_groups(cols, valid, errors, waypoints, models)


def _one_key(cols: dict) -> bool:
    """Whether every item has the first one's limits (to the bit, NaN for an omitted one), shape
    and words."""
    for name in ("max_curvature", "max_curvature_rate", "max_curvature_accel"):
        values = cols[name].view(np.uint64)  # bits: NaN equals NaN, -0.0 differs from 0.0
        if not (values == values[0]).all():
            return False
    for name in ("c", "family", "words"):
        values = cols[name]
        first = values[0]
        if values.count(first) != len(values):  # == as the groups' dict compares them
            return False
    return True


def with_groups(cols: dict, valid: np.ndarray, errors: dict, waypoints: dict, models: dict) -> ItemColumns:
    """The :class:`ItemColumns` of the columns ``cols`` (as :func:`_empty` makes them), with the
    items grouped by (limits, shape.c, shape.family, words) among the ``valid`` ones."""
    n = valid.size
    k, rate, accel = cols["max_curvature"], cols["max_curvature_rate"], cols["max_curvature_accel"]

    def optional(values: np.ndarray) -> list:
        if not np.isnan(values).any():
            return values.tolist()
        return [None if v != v else v for v in values.tolist()]

    all_valid = bool(valid.all())
    if all_valid and n and _one_key(cols):  # the common batch: one group, found by C-level tests
        key = (
            k[0].item(),
            *optional(rate[:1]),
            *optional(accel[:1]),
            cols["c"][0],
            cols["family"][0],
            cols["words"][0],
        )
        return ItemColumns(
            n=n,
            valid=valid,
            errors=errors,
            waypoints=waypoints,
            models=models,
            group=np.zeros(n, dtype=np.int64),
            keys=[key],
            **cols,
        )
    key_objects = list(zip(k.tolist(), optional(rate), optional(accel), cols["c"], cols["family"], cols["words"]))
    keys = list(dict.fromkeys(key_objects if all_valid else (key_objects[i] for i in np.nonzero(valid)[0].tolist())))
    group = np.full(n, -1, dtype=np.int64)
    if len(keys) == 1:
        group[valid] = 0
    elif keys:
        code = {key: j for j, key in enumerate(keys)}
        vi = np.nonzero(valid)[0]
        group[vi] = np.fromiter(
            map(code.__getitem__, (key_objects[i] for i in vi.tolist())), dtype=np.int64, count=vi.size
        )
    return ItemColumns(
        n=n, valid=valid, errors=errors, waypoints=waypoints, models=models, group=group, keys=keys, **cols
    )
