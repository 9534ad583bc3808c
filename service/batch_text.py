"""The ``list`` answer of POST /plan/batch as text, written from arrays without an object per value.

A result of the list format is the /plan answer of its item: tens of numbers in
nested objects.  Building them as Python dicts and floats (a million objects for
10 000 items) and serialising those cost several times the solve.  Here the
answer is assembled from pieces of text instead:

* the text of every number, all columns at once: the numbers of a kind (the
  per-row floats, the segments', the turns') are concatenated into one float64
  array and written by one orjson call (the same shortest round-trip text orjson
  writes for each Python float), split at its commas into one ``bytes`` per
  value; the item indices likewise (one call on an int64 array);
* the text between the numbers, from a template per part of a result (the row's
  head and tail, a segment, a turn): constant pieces, chosen per value of a
  categorical field (the word, the segment kind and whether it is the first of
  its row, the turn direction and kind, ``within_limits``, each distinct
  ``parameters`` object);
* the samples and guidance (``samples: true``): one orjson call per flat array;
  row ``r``'s array text is the slice of that text between the commas that bound
  its values, found with one comparison over the bytes (no number is parsed or
  written twice).

Every piece has its place in one object array, computed from the per-row segment
and turn counts with array operations; the per-item errors (one orjson call
each) are inserted at their item's place, and one ``bytes.join`` writes the
answer.  The text is the one ``orjson.dumps`` writes for the objects of the
list format (the same keys in the same order, the same numbers), which
``tests/service/test_batch_endpoint.py`` checks.
"""

from __future__ import annotations

from itertools import chain, repeat
from typing import TYPE_CHECKING

import numpy as np
import orjson

from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS

if TYPE_CHECKING:
    from .batch_planned import Planned

__all__ = ["list_text"]

_NUMPY = orjson.OPT_SERIALIZE_NUMPY
_COMMA = ord(",")
_CLOSE = ord("]")
_CHECK_KEYS = (
    "end_position_error",
    "end_heading_error",
    "max_abs_curvature",
    "max_abs_curvature_rate",
    "max_abs_curvature_accel",
)
_SAMPLE_KEYS = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
_GUIDANCE_ARRAYS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")
_GUIDANCE_ROW = (
    "speed",
    "duration",
    "cost_lateral_accel_squared",
    "cost_lateral_jerk_squared",
    "cost_turn_rate_squared",
)

#: Digits of a row's template code: a segment's kind (1 + its index in SEGMENT_KINDS; 0: none),
#: a turn's (1 + 2 * left + its index in TURN_KINDS).
_SEG_BASE, _TURN_BASE = 4, 5
_SEG_LABELS = b',"length":%s,"curvature_start":%s,"curvature_end":%s,"c":'
_CHECKS_TEMPLATE = (
    b'],"waypoint_s":[],"checks":{"end_position_error":%s,"end_heading_error":%s,'
    b'"max_abs_curvature":%s,"max_abs_curvature_rate":%s,"max_abs_curvature_accel":%s,'
    b'"within_limits":'
)
_AFTER_CHECKS = (
    b',"waypoint_errors":[],"min_clearance":null,"min_clearance_s":null},"avoidance":null,"solve_time_ms":%s,"units":'
)
_INDEX_TEMPLATE = b',"index":%s}'
#: Values of a row: length, dubins length, parameters, then per segment s0, length, k0, k1 (and c
#: for a transition), per turn angle and peak, the five checks, the solve time, (the samples,) index.
_HEAD_VALUES = 3
_TAIL_VALUES = 7
#: With samples: a row's samples (its seven arrays) and guidance (speed, duration, the four arrays
#: at the samples, three cost terms, duration again), between units and index.
_SAMPLE_TEMPLATE = (
    b',"samples":{"s":[%s]'
    + b"".join(
        b',"' + key.encode() + b'":[%s]'
        for key in ("x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
    )
    + b'},"guidance":{"speed":%s,"duration":%s,"t":[%s],"turn_rate":[%s],"lateral_accel":[%s],'
    b'"lateral_jerk":[%s],"cost":{"lateral_accel_squared":%s,"lateral_jerk_squared":%s,'
    b'"turn_rate_squared":%s,"duration":%s}}'
)
_TRANSITION = SEGMENT_KINDS.index("transition")


def _template(word: str, dubins_word: str, kinds: list, turns: list, within: bool, tail: bytes) -> bytes:
    """The format string of one result (a comma first): its word, segment kinds and turns
    (direction, kind) and within_limits as text, a ``%s`` for each number."""
    head = (
        b',{"word":'
        + orjson.dumps(word)
        + b',"length":%s,"dubins":{"word":'
        + orjson.dumps(dubins_word)
        + b',"length":%s,"waypoint_headings":[]},"parameters":%s,"segments":['
    )
    segs = b",".join(
        b'{"kind":"'
        + SEGMENT_KINDS[k].encode()
        + b'","s0":%s'
        + _SEG_LABELS
        + (b"%s}" if k == _TRANSITION else b"null}")
        for k in kinds
    )
    trn = b",".join(
        b'{"direction":"'
        + (b"L" if left else b"R")
        + b'","angle":%s,"kind":"'
        + TURN_KINDS[k].encode()
        + b'","peak_curvature":%s}'
        for left, k in turns
    )
    return (
        head + segs + b'],"turns":[' + trn + _CHECKS_TEMPLATE + (b"true" if within else b"false") + _AFTER_CHECKS + tail
    )


def _texts(arrays: list) -> list:
    """The orjson text of every number of ``arrays`` (float64, in order), one list per array."""
    sizes = [a.size for a in arrays]
    total = sum(sizes)
    if total == 0:
        return [[] for _ in arrays]
    flat = np.concatenate([np.ascontiguousarray(a, dtype=float).reshape(-1) for a in arrays])
    values = orjson.dumps(flat, option=_NUMPY)[1:-1].split(b",")
    out, at = [], 0
    for size in sizes:
        out.append(values[at : at + size])
        at += size
    return out


def _objects(values: list) -> np.ndarray:
    arr = np.empty(len(values), dtype=object)
    arr[:] = values
    return arr


def _slices(arr: np.ndarray, offsets: np.ndarray) -> list:
    """The text inside the brackets of ``orjson.dumps(arr)`` for each row's values
    ``arr[offsets[r]:offsets[r + 1]]``: one call, sliced between the commas (memoryviews)."""
    m = offsets.size - 1
    if arr.size == 0:
        return [b""] * m
    per_row = arr.size // m if m else 0
    if (
        m
        and per_row
        and arr.size == per_row * m
        and offsets[1] == per_row
        and bool((np.diff(offsets) == per_row).all())
    ):
        # as many values in every row (the common case): the rows of a 2-D array, ``[[...],[...]]``,
        # row r ending at the r-th "]" (found with one comparison over the bytes) and the next one
        # beginning after the "],[" there
        text = orjson.dumps(np.ascontiguousarray(arr).reshape(m, per_row), option=_NUMPY)
        ends = np.flatnonzero(np.frombuffer(text, dtype=np.uint8) == _CLOSE)[:m]
        view = memoryview(text)
        return [view[i:j] for i, j in zip([2, *(ends[:-1] + 3).tolist()], ends.tolist())]
    text = orjson.dumps(np.ascontiguousarray(arr), option=_NUMPY)
    commas = np.flatnonzero(np.frombuffer(text, dtype=np.uint8) == _COMMA)
    # value e spans [begin[e], end[e]): after the comma before it (or "["), up to the comma after it (or "]")
    begin = np.empty(arr.size, dtype=np.int64)
    begin[0] = 1
    begin[1:] = commas + 1
    end = np.empty(arr.size, dtype=np.int64)
    end[:-1] = commas
    end[-1] = len(text) - 1
    first, last = offsets[:-1], offsets[1:] - 1
    empty = last < first
    a = np.where(empty, 0, begin[np.minimum(first, arr.size - 1)])
    b = np.where(empty, 0, end[np.maximum(last, 0)])
    view = memoryview(text)  # slices without copies (bytes % reads any buffer)
    return [view[i:j] for i, j in zip(a.tolist(), b.tolist())]


def list_text(p: Planned, n: int, errors: dict, units: bytes, with_samples: bool = False) -> bytes:
    """The ``list`` answer (``{"results": [...], "count", "errors"}``) of the planned rows ``p`` (a
    :class:`service.batch_planned.Planned` whose arrays were checked finite) and the per-item
    ``errors`` (index -> error object) of a batch of ``n`` items; ``units`` is the units object's text.

    The answer is one format string (each row's template, chosen by its shape: word, Dubins word,
    segment kinds, turns and within_limits; an error's ``%s``) applied to one tuple of the text of
    every number (bytes ``%``: one C call)."""
    m = int(p.index.size)
    values = np.empty(0, dtype=object)
    templates = np.empty(m, dtype=object)
    samples = None
    if m:
        values, samples = _fill(templates, p, units, with_samples)
    first_is_error = bool(errors) and (not m or min(errors) < int(p.index[0]))
    if errors:
        at = sorted(errors)
        k = np.searchsorted(p.index, np.array(at, dtype=np.int64)) if m else np.zeros(len(at), dtype=np.int64)
        where = _row_starts(p)[k]
        values = np.insert(values, where, _objects([b"," + orjson.dumps(errors[i], option=_NUMPY) for i in at]))
        templates = np.insert(templates, k, b"%s")
    out = values.tolist()
    if first_is_error:
        out[0] = out[0][1:]  # no comma before the first result
    elif m:
        templates[0] = templates[0][1:]
    fmt = b"".join(templates.tolist())
    head = b'{"results":['
    end = b'],"count":' + str(n).encode() + b',"errors":' + str(len(errors)).encode() + b"}"
    if samples is None:
        return head + fmt % tuple(out) + end
    return b"".join(_with_samples(fmt % tuple(out), samples, head, end))


def _with_samples(text: bytes, samples: list, head: bytes, end: bytes) -> list:
    """The pieces of the answer: ``text`` (every result, a NUL where a row's samples go: JSON text
    holds none) cut there, each row's samples object (the constant text of _SAMPLE_TEMPLATE between
    its values, slices of the arrays' text) in its place; one ``bytes.join`` copies each byte once."""
    parts = text.split(b"\0")
    m = len(parts) - 1
    if not m:
        return [head, text, end]
    # row by row: its text, then each label and its value (C-level zips: a numpy object array
    # would take each memoryview for an array to convert)
    columns: list = [parts[:-1]]
    for j, label in enumerate(_SAMPLE_TEMPLATE.split(b"%s")):
        columns.append(repeat(label, m))
        if j < len(samples):
            columns.append(samples[j])
    return [head, *chain.from_iterable(zip(*columns)), parts[-1], end]


def _counts(p: Planned) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    sm, tm = p.seg_mask, p.turn_mask
    kind = p.seg_kind[sm].astype(np.int64)
    ns = sm.sum(axis=1).astype(np.int64)
    seg_row = np.repeat(np.arange(ns.size), ns)
    nc = np.bincount(seg_row, weights=kind == _TRANSITION, minlength=ns.size).astype(np.int64)
    return kind, ns, seg_row, nc, tm.sum(axis=1).astype(np.int64)


def _row_starts(p: Planned) -> np.ndarray:
    """The index of each row's first value (and the total after the last)."""
    _, ns, _, nc, nt = _counts(p)
    size = _HEAD_VALUES + 4 * ns + nc + 2 * nt + _TAIL_VALUES
    base = np.zeros(ns.size + 1, dtype=np.int64)
    np.cumsum(size, out=base[1:])
    return base


def _fill(templates: np.ndarray, p: Planned, units: bytes, with_samples: bool) -> tuple[np.ndarray, list | None]:
    """The text values of the rows of ``p``, in order, and (``with_samples``) the columns of the
    text values of their samples objects (_SAMPLE_TEMPLATE's, one list per value, a row each);
    each row's template into ``templates`` (a NUL where its samples go)."""
    m = p.index.size
    sm, tm = p.seg_mask, p.turn_mask
    kind, ns, seg_row, nc, nt = _counts(p)
    base = _row_starts(p)
    b = base[:-1]
    values = np.empty(int(base[-1]), dtype=object)
    row_f = [p.length, p.dubins_length, *(p.checks[key] for key in _CHECK_KEYS), p.solve_ms]
    seg_f = [p.seg_s0[sm], p.seg_length[sm], p.seg_k0[sm], p.seg_k1[sm]]
    turn_f = [p.turn_angle[tm], p.turn_peak[tm]]
    texts = _texts(row_f + seg_f + turn_f)
    L, DL, E0, E1, E2, E3, E4, MS = texts[:8]
    S0, SL, K0, K1 = texts[8:12]
    TA, TP = texts[12:14]
    # each row's shape as one integer: words, within_limits, segment kinds and turns as digits
    seg_off = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(ns, out=seg_off[1:])
    rank = np.arange(seg_row.size) - seg_off[:-1][seg_row]
    turn_row = np.repeat(np.arange(m), nt)
    turn_off = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(nt, out=turn_off[1:])
    trank = np.arange(turn_row.size) - turn_off[:-1][turn_row]
    left = p.turn_left[tm].astype(np.int64)
    tkind = p.turn_kind[tm].astype(np.int64)
    seg_code = np.zeros(m, dtype=np.int64)
    np.add.at(seg_code, seg_row, (kind + 1) * _SEG_BASE**rank)
    turn_code = np.zeros(m, dtype=np.int64)
    np.add.at(turn_code, turn_row, (1 + 2 * left + tkind) * _TURN_BASE**trank)
    words = sorted(set(p.word))
    dwords = sorted(set(p.dubins_word))
    word_id = {w: j for j, w in enumerate(words)}
    dword_id = {w: j for j, w in enumerate(dwords)}
    wid = np.fromiter(map(word_id.__getitem__, p.word), dtype=np.int64, count=m)
    did = np.fromiter(map(dword_id.__getitem__, p.dubins_word), dtype=np.int64, count=m)
    within = np.asarray(p.checks["within_limits"], dtype=bool).astype(np.int64)
    code = (((seg_code * _TURN_BASE**3 + turn_code) * 2 + within) * len(dwords) + did) * len(words) + wid
    shapes, first, which = np.unique(code, return_index=True, return_inverse=True)
    tail = units.replace(b"%", b"%%") + (b"\0" if with_samples else b"") + _INDEX_TEMPLATE
    rows = []
    for r in first.tolist():
        segs = kind[seg_off[r] : seg_off[r + 1]].tolist()
        turns = list(zip(left[turn_off[r] : turn_off[r + 1]].tolist(), tkind[turn_off[r] : turn_off[r + 1]].tolist()))
        rows.append(_template(p.word[r], p.dubins_word[r], segs, turns, bool(within[r]), tail))
    templates[:] = _objects(rows)[which.ravel()]
    # the values: head
    values[b] = _objects(L)
    values[b + 1] = _objects(DL)
    first_params = p.params[0]
    if (p.params == first_params).all():
        uniq, inverse = first_params[None, :], np.zeros(m, dtype=np.int64)
    else:
        uniq, inverse = np.unique(p.params, axis=0, return_inverse=True)
        inverse = inverse.ravel()
    params = [
        orjson.dumps(
            {
                "c": float(r[0]),
                "transition_length": float(r[1]),
                "max_curvature": float(r[2]),
                "max_curvature_rate": float(r[3]),
                "max_curvature_accel": float(r[4]),
            }
        )
        for r in uniq
    ]
    values[b + 2] = _objects(params)[inverse]
    # segments: s0, length, k0, k1, and the row's c after a transition's
    tr = (kind == _TRANSITION).astype(np.int64)
    before = np.cumsum(4 + tr) - (4 + tr)  # values of the segments before, in the row
    sb = b[seg_row] + _HEAD_VALUES + before - (before[seg_off[:-1][seg_row]] if seg_row.size else 0)
    values[sb] = _objects(S0)
    values[sb + 1] = _objects(SL)
    values[sb + 2] = _objects(K0)
    values[sb + 3] = _objects(K1)
    c_text = _objects(orjson.dumps(np.ascontiguousarray(uniq[:, 0]), option=_NUMPY)[1:-1].split(b","))
    t = np.nonzero(tr)[0]
    values[sb[t] + 4] = c_text[inverse[seg_row[t]]]
    # turns: angle, peak
    tb0 = b + _HEAD_VALUES + 4 * ns + nc
    tb = tb0[turn_row] + 2 * trank
    values[tb] = _objects(TA)
    values[tb + 1] = _objects(TP)
    # tail: the checks, the solve time, the samples, the index
    eb = tb0 + 2 * nt
    for j, col in enumerate((E0, E1, E2, E3, E4, MS)):
        values[eb + j] = _objects(col)
    eb = eb + 6
    values[eb] = _objects(orjson.dumps(np.ascontiguousarray(p.index, dtype=np.int64), option=_NUMPY)[1:-1].split(b","))
    if not with_samples:
        return values, None
    off = p.sample_offsets
    g = p.guidance
    assert p.samples is not None and g is not None and off is not None, "the rows were sampled (with_samples)"
    per_row = _texts([g[key] for key in _GUIDANCE_ROW])
    written: list = []  # (array, its rows' text): an array equal to one already written is not written again
    columns = (
        [_slices_once(p.samples[key], off, written) for key in _SAMPLE_KEYS]
        + per_row[:2]
        + [_slices_once(g[key], off, written) for key in _GUIDANCE_ARRAYS]
        + per_row[2:]
        + per_row[1:2]
    )
    return values, columns


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the float64 arrays ``a`` and ``b`` hold the same numbers bit for bit (so the same
    JSON text: 0.0 and -0.0 differ).  At speed 1 the guidance's time, turn rate, lateral
    acceleration and jerk are the samples' s, curvature, curvature and curvature rate."""
    if a.shape != b.shape or a.dtype != np.float64 or b.dtype != np.float64:
        return False
    if a is b or not a.size:
        return True
    x, y = np.ascontiguousarray(a).view(np.uint64), np.ascontiguousarray(b).view(np.uint64)
    return bool(x[0] == y[0]) and bool(np.array_equal(x, y))


def _slices_once(arr: np.ndarray, offsets: np.ndarray, written: list) -> list:
    """:func:`_slices` of ``arr``, or the text already written for an array of the same bits."""
    for other, text in written:
        if same_bits(arr, other):
            return text
    text = _slices(arr, offsets)
    written.append((arr, text))
    return text
