"""A POST /plan/batch body of the common form decoded straight into columns (msgspec).

Decoding a 10 000-item body with orjson builds 70 000 dicts and then reads them
back into columns (:func:`service.batch_columns.parse_items`): about 50 ms of a
200 ms request.  :func:`decode_batch` decodes the body instead with a msgspec
decoder typed for the common form -- a batch whose every item is a two-pose
/plan request with only the fields ``start``, ``goal``, ``limits``, ``speed``,
``shape`` (only ``c``), ``words``, ``sampling`` and ``comfort`` -- into
untracked structs (``gc=False``: no dict, no collector work) and reads the
columns from them: about 20 ms for the same body.

It answers only when every item is valid.  The types are msgspec's, strict: a
number is a JSON number (an integer accepted for a float, as orjson and pydantic
accept it), never a string or a boolean; a duplicated key keeps its last value,
as orjson does; an integer of any length is read as Python reads it (exactly for
a count, correctly rounded for a float, refused past float64), so that, unlike
orjson's, this path needs no :func:`service.batch_fastpath.long_integer` scan.
The values pass the same finiteness and range tests as
:func:`service.batch_columns._fast_columns` (the bounds of
:class:`service.plan_schemas.PlanRequest`).  Anything else -- an unknown field,
a null where the schema refuses one, one invalid item, malformed JSON -- gives
None, and the body takes the orjson path, whose per-item errors are the model's.
So this decoder decides nothing an item's answer depends on: its columns equal
``parse_items``' for the bodies it accepts (``tests/service/test_batch_decode.py``
compares both on valid and invalid bodies).

The raw items are kept behind :class:`DecodedItems`: the route reads them only
for an item's error or log (orjson parses the body then, once).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from itertools import chain
from operator import attrgetter
from typing import Annotated, Any, Literal

import msgspec
import numpy as np
import orjson

from .batch_columns import COUNT_CAP, ItemColumns, _empty, numbers_ok, with_groups
from .batch_schemas import MAX_BATCH_ITEMS
from .plan_schemas import WORD_CHOICES
from .schemas import C_MAX, C_MIN

__all__ = ["DecodedItems", "decode_batch"]

_Word = Literal["LSL", "RSR", "LSR", "RSL", "LRL", "RLR"]
assert set(_Word.__args__) == set(WORD_CHOICES)  # type: ignore[attr-defined]  # Literal's arguments


class _Struct(msgspec.Struct, forbid_unknown_fields=True, gc=False):
    pass


class _Pose(_Struct):
    x: float
    y: float
    heading: float


class _Limits(_Struct):
    max_curvature: float
    max_curvature_rate: float | None = None
    max_curvature_accel: float | None = None


class _Shape(_Struct):
    c: float | Literal["auto"] = "auto"


class _Sampling(_Struct):
    step: float | None = None
    count: int | None = None


class _Comfort(_Struct):
    max_lateral_accel: float | None = None
    max_lateral_jerk: float | None = None


class _Item(_Struct):
    start: _Pose
    goal: _Pose
    limits: _Limits
    speed: float = 1.0
    shape: _Shape | msgspec.UnsetType = msgspec.UNSET  # an explicit null is refused, as by the model
    words: Annotated[list[_Word], msgspec.Meta(min_length=1, max_length=6)] | None = None
    sampling: _Sampling | None = None
    comfort: _Comfort | None = None


class _Body(msgspec.Struct, forbid_unknown_fields=True):
    items: Annotated[list[_Item], msgspec.Meta(min_length=1, max_length=MAX_BATCH_ITEMS)]
    format: Literal["list", "columnar"] | msgspec.UnsetType = msgspec.UNSET
    samples: bool | msgspec.UnsetType = msgspec.UNSET


_DECODER = msgspec.json.Decoder(_Body)
_xyh = attrgetter("x", "y", "heading")


class DecodedItems(Sequence):
    """The items of a decoded batch: their ``columns``, and the raw JSON values (orjson's, parsed
    from ``raw`` on first access) for the route's error and log paths."""

    __slots__ = ("_raw", "_items", "_n", "columns")

    def __init__(self, raw: bytes, columns: ItemColumns) -> None:
        self._raw = raw
        self._items: list | None = None
        self._n = columns.n
        self.columns = columns

    def _values(self) -> list:
        if self._items is None:
            self._items = orjson.loads(self._raw)["items"]
        return self._items

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i: Any) -> Any:
        return self._values()[i]

    def __iter__(self) -> Iterator[Any]:
        return iter(self._values())

    def __repr__(self) -> str:
        return f"<DecodedItems: {self._n} items>"


def _pose_rows(poses: list[_Pose]) -> np.ndarray:
    return np.fromiter(chain.from_iterable(map(_xyh, poses)), dtype=float, count=3 * len(poses)).reshape(-1, 3)


def _optional(values: list[float | None]) -> tuple[np.ndarray, np.ndarray]:
    """(float64 with NaN for None, None mask)."""
    arr = np.array(values, dtype=float)  # None -> NaN
    return arr, np.isnan(arr)


def decode_batch(raw: bytes) -> tuple[dict[str, Any], DecodedItems] | None:
    """(the body's fields other than ``items`` that it sets, its items) when ``raw`` is a batch of
    the common form whose every item is valid; None otherwise (see the module docstring)."""
    try:
        body = _DECODER.decode(raw)
    except (msgspec.DecodeError, msgspec.ValidationError):
        return None
    items = body.items
    n = len(items)
    cols = _empty(n)
    start, goal = _pose_rows(list(map(attrgetter("start"), items))), _pose_rows(list(map(attrgetter("goal"), items)))
    limits = list(map(attrgetter("limits"), items))
    k = np.fromiter(map(attrgetter("max_curvature"), limits), dtype=float, count=n)
    rate, rate_none = _optional(list(map(attrgetter("max_curvature_rate"), limits)))
    accel, accel_none = _optional(list(map(attrgetter("max_curvature_accel"), limits)))
    speed = np.fromiter(map(attrgetter("speed"), items), dtype=float, count=n)
    if not numbers_ok(start, goal, k, rate, rate_none, accel, accel_none, speed).all():
        return None
    cols.update(
        start=start,
        goal=goal,
        max_curvature=k,
        max_curvature_rate=rate,
        max_curvature_accel=accel,
        speed=speed,
    )
    if not (
        _read_shapes(items, cols["c"])
        and _read_words(items, cols["words"])
        and _read_sampling(items, cols["step"], cols["count"])
        and _read_comfort(items, cols["max_lateral_accel"], cols["max_lateral_jerk"])
    ):
        return None
    fields = {name: getattr(body, name) for name in ("format", "samples") if getattr(body, name) is not msgspec.UNSET}
    valid = np.ones(n, dtype=bool)
    return fields, DecodedItems(raw, with_groups(cols, valid, {}, {}, {}))


def _present(items: list[_Item], name: str, absent: Any) -> list[tuple[int, Any]]:
    values = list(map(attrgetter(name), items))
    if values.count(absent) == len(values):
        return []
    return [(i, v) for i, v in enumerate(values) if v is not absent]


def _rows(items: list[_Item], name: str) -> tuple[np.ndarray, list[Any]] | None:
    """(indices, values) of the items whose ``name`` is not null, or None when none is."""
    present = _present(items, name, None)
    if not present:
        return None
    return np.array([i for i, _ in present], dtype=np.int64), [v for _, v in present]


def _read_shapes(items: list[_Item], c: list) -> bool:
    """shape.c: a number in [C_MIN, C_MAX] or "auto" (the default)."""
    for i, shape in _present(items, "shape", msgspec.UNSET):
        v = shape.c
        if type(v) is str:
            continue  # "auto"
        if not C_MIN <= v <= C_MAX:  # a JSON number is finite (msgspec refuses one past float64)
            return False
        c[i] = v
    return True


def _read_words(items: list[_Item], words: list) -> bool:
    """words: 1..6 distinct words (their names and count checked by the decoder), or null."""
    for i, w in _present(items, "words", None):
        if len(set(w)) != len(w):
            return False
        words[i] = tuple(w)
    return True


def _read_sampling(items: list[_Item], step: np.ndarray, count: np.ndarray) -> bool:
    """sampling: null, or exactly one of step (> 0, finite) and count (an integer >= 1)."""
    got = _rows(items, "sampling")
    if got is None:
        return True
    idx, sampling = got
    counts = [s.count for s in sampling]
    st, st_none = _optional([s.step for s in sampling])
    ct_none = np.array([c is None for c in counts], dtype=bool)
    if (st_none == ct_none).any():
        return False  # both or neither
    ct = np.array([min(max(c, 0), COUNT_CAP) if c is not None else 1 for c in counts], dtype=np.int64)
    with np.errstate(invalid="ignore"):
        if not (st_none | (np.isfinite(st) & (st > 0.0))).all() or not (ct >= 1).all():
            return False
    step[idx] = st
    count[idx] = np.where(ct_none, -1, ct)
    return True


def _read_comfort(items: list[_Item], accel: np.ndarray, jerk: np.ndarray) -> bool:
    """comfort: null, or max_lateral_accel and max_lateral_jerk, each null or > 0 (finite)."""
    got = _rows(items, "comfort")
    if got is None:
        return True
    idx, comfort = got
    for name, out in (("max_lateral_accel", accel), ("max_lateral_jerk", jerk)):
        arr, none = _optional([getattr(s, name) for s in comfort])
        with np.errstate(invalid="ignore"):
            if not (none | (np.isfinite(arr) & (arr > 0.0))).all():
                return False
        out[idx] = arr
    return True
