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

import numpy as np
import orjson

from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS

__all__ = ["list_text"]

_NUMPY = orjson.OPT_SERIALIZE_NUMPY
_COMMA = ord(",")
_CHECK_KEYS = ("end_position_error", "end_heading_error", "max_abs_curvature", "max_abs_curvature_rate",
               "max_abs_curvature_accel")
_SAMPLE_KEYS = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
_GUIDANCE_ARRAYS = ("t", "turn_rate", "lateral_accel", "lateral_jerk")
_GUIDANCE_ROW = ("speed", "duration", "cost_lateral_accel_squared", "cost_lateral_jerk_squared",
                 "cost_turn_rate_squared")

#: Values of one segment: its prefix (kind; a comma unless first), s0, length, k0, k1, its suffix (c).
_SEG_VALUES = 6
_SEG_PRE = [[(b"" if first else b",") + b'{"kind":"' + kind.encode() + b'","s0":' for kind in SEGMENT_KINDS]
            for first in (False, True)]
_SEG_TEMPLATE = b'%s%s,"length":%s,"curvature_start":%s,"curvature_end":%s%s'
#: Values of one turn: prefix (direction; a comma unless first), angle, kind, peak.
_TURN_VALUES = 4
_TURN_PRE = [[(b"" if first else b",") + b'{"direction":"' + d + b'","angle":' for d in (b"R", b"L")]
             for first in (False, True)]
_TURN_KIND = [b',"kind":"' + kind.encode() + b'","peak_curvature":' for kind in TURN_KINDS]
_TURN_TEMPLATE = b"%s%s%s%s}"
#: Values of a row before its segments: head (a comma, word), length, dubins head, dubins length,
#: parameters; after its turns: the five checks, within_limits, solve time, units (and samples), index.
_HEAD_VALUES = 5
_HEAD_TEMPLATE = b"%s%s%s%s%s"
_TAIL_VALUES = 8
_CHECKS_TEMPLATE = (b'],"waypoint_s":[],"checks":{"end_position_error":%s,"end_heading_error":%s,'
                    b'"max_abs_curvature":%s,"max_abs_curvature_rate":%s,"max_abs_curvature_accel":%s%s%s')
_INDEX_TEMPLATE = b',"index":%s}'
#: With samples: the values of a row's samples (its seven arrays) and guidance (speed, duration,
#: the four arrays at the samples, three cost terms, duration again), between units and index.
_SAMPLE_VALUES = 17
_SAMPLE_TEMPLATE = (b',"samples":{"s":[%s]' + b"".join(b',"' + key.encode() + b'":[%s]' for key in
                                                      ("x", "y", "heading", "curvature", "curvature_rate",
                                                       "curvature_accel"))
                    + b'},"guidance":{"speed":%s,"duration":%s,"t":[%s],"turn_rate":[%s],"lateral_accel":[%s],'
                    b'"lateral_jerk":[%s],"cost":{"lateral_accel_squared":%s,"lateral_jerk_squared":%s,'
                    b'"turn_rate_squared":%s,"duration":%s}}')
_WITHIN = [b',"within_limits":' + v + b',"waypoint_errors":[]},"solve_time_ms":' for v in (b"false", b"true")]
#: Most turns of a row, plus one (the row's template is chosen by segments * _TURN_CODES + turns).
_TURN_CODES = 4


def _template(segments: int, turns: int, tail: bytes) -> bytes:
    return _HEAD_TEMPLATE + _SEG_TEMPLATE * segments + b'],"turns":[' + _TURN_TEMPLATE * turns + tail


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
        out.append(values[at:at + size])
        at += size
    return out


def _objects(values: list) -> np.ndarray:
    arr = np.empty(len(values), dtype=object)
    arr[:] = values
    return arr


def _slices(arr: np.ndarray, offsets: np.ndarray) -> list:
    """The text inside the brackets of ``orjson.dumps(arr)`` for each row's values
    ``arr[offsets[r]:offsets[r + 1]]``: one call, sliced between the commas (memoryviews)."""
    text = orjson.dumps(np.ascontiguousarray(arr), option=_NUMPY)
    m = offsets.size - 1
    if arr.size == 0:
        return [b""] * m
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
    view = memoryview(text)           # slices without copies (bytes % reads any buffer)
    return [view[i:j] for i, j in zip(a.tolist(), b.tolist())]


def list_text(p, n: int, errors: dict, units: bytes, with_samples: bool = False) -> bytes:
    """The ``list`` answer (``{"results": [...], "count", "errors"}``) of the planned rows ``p`` (a
    :class:`service.batch_writer.Planned` whose arrays were checked finite) and the per-item
    ``errors`` (index -> error object) of a batch of ``n`` items; ``units`` is the units object's text.

    The answer is one format string (each row's template, chosen by its segment and turn counts,
    an error's ``%s``) applied to one tuple of text values (bytes ``%``: one C call)."""
    m = int(p.index.size)
    sm, tm = p.seg_mask, p.turn_mask
    ns = sm.sum(axis=1).astype(np.int64)
    nt = tm.sum(axis=1).astype(np.int64)
    size = _HEAD_VALUES + _SEG_VALUES * ns + _TURN_VALUES * nt + _TAIL_VALUES + (_SAMPLE_VALUES if with_samples else 0)
    base = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(size, out=base[1:])
    values = np.empty(int(base[-1]), dtype=object)
    templates = np.empty(m, dtype=object)
    if m:
        _fill(values, templates, p, base[:-1], ns, nt, units, with_samples)
    if errors:
        at = sorted(errors)
        k = np.searchsorted(p.index, np.array(at, dtype=np.int64)) if m else np.zeros(len(at), dtype=np.int64)
        values = np.insert(values, base[k], _objects([b"," + orjson.dumps(errors[i], option=_NUMPY) for i in at]))
        templates = np.insert(templates, k, b"%s")
    out = values.tolist()
    if out:
        out[0] = out[0][1:]            # no comma before the first result
    fmt = b"".join(templates.tolist())
    head = b'{"results":['
    end = b'],"count":' + str(n).encode() + b',"errors":' + str(len(errors)).encode() + b"}"
    return head + fmt % tuple(out) + end if out else head + end


def _fill(values: np.ndarray, templates: np.ndarray, p, b: np.ndarray, ns, nt, units: bytes, with_samples: bool):
    """The text values of the rows of ``p`` (row r's from ``b[r]``) and each row's template."""
    m = b.size
    sm, tm = p.seg_mask, p.turn_mask
    row_f = [p.length, p.dubins_length, *(p.checks[key] for key in _CHECK_KEYS), p.solve_ms]
    seg_f = [p.seg_s0[sm], p.seg_length[sm], p.seg_k0[sm], p.seg_k1[sm]]
    turn_f = [p.turn_angle[tm], p.turn_peak[tm]]
    texts = _texts(row_f + seg_f + turn_f)
    L, DL, E0, E1, E2, E3, E4, MS = texts[:8]
    S0, SL, K0, K1 = texts[8:12]
    TA, TP = texts[12:14]
    code = ns * _TURN_CODES + nt
    kinds = np.unique(code)
    tail = _CHECKS_TEMPLATE + b',"units":' + units.replace(b"%", b"%%") + \
        (_SAMPLE_TEMPLATE if with_samples else b"") + _INDEX_TEMPLATE
    chosen = _objects([_template(int(c) // _TURN_CODES, int(c) % _TURN_CODES, tail) for c in kinds.tolist()])
    templates[:] = chosen[np.searchsorted(kinds, code)]
    # head
    words = {w: b',{"word":' + orjson.dumps(w) + b',"length":' for w in set(p.word)}
    values[b] = _objects([words[w] for w in p.word])
    values[b + 1] = _objects(L)
    dwords = {w: b',"dubins":{"word":' + orjson.dumps(w) + b',"length":' for w in set(p.dubins_word)}
    values[b + 2] = _objects([dwords[w] for w in p.dubins_word])
    values[b + 3] = _objects(DL)
    first_params = p.params[0]
    if (p.params == first_params).all():
        uniq, inverse = first_params[None, :], np.zeros(m, dtype=np.int64)
    else:
        uniq, inverse = np.unique(p.params, axis=0, return_inverse=True)
    params = [b',"waypoint_headings":[]},"parameters":' + orjson.dumps(
        {"c": float(r[0]), "transition_length": float(r[1]), "max_curvature": float(r[2]),
         "max_curvature_rate": float(r[3]), "max_curvature_accel": float(r[4])}) + b',"segments":[' for r in uniq]
    values[b + 4] = _objects(params)[inverse.ravel()]
    # segments: the row and rank of each; the c of a transition is its row's, null for lines and arcs
    seg_row = np.repeat(np.arange(m), ns)
    seg_off = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(ns, out=seg_off[1:])
    rank = np.arange(seg_row.size) - seg_off[:-1][seg_row]
    sb = b[seg_row] + _HEAD_VALUES + _SEG_VALUES * rank
    kind = p.seg_kind[sm].astype(np.int64)
    pre = _objects(_SEG_PRE[0] + _SEG_PRE[1])
    values[sb] = pre[kind + len(SEGMENT_KINDS) * (rank == 0)]
    values[sb + 1] = _objects(S0)
    values[sb + 2] = _objects(SL)
    values[sb + 3] = _objects(K0)
    values[sb + 4] = _objects(K1)
    c_uniq, c_inv = np.unique(uniq[:, 0], return_inverse=True)
    c_text = orjson.dumps(c_uniq, option=_NUMPY)[1:-1].split(b",")
    suffix = _objects([b',"c":null}'] + [b',"c":' + t + b"}" for t in c_text])
    c_row = c_inv.ravel()[inverse.ravel()]
    values[sb + 5] = suffix[np.where(kind == SEGMENT_KINDS.index("transition"), c_row[seg_row] + 1, 0)]
    # turns
    tb0 = b + _HEAD_VALUES + _SEG_VALUES * ns
    turn_row = np.repeat(np.arange(m), nt)
    turn_off = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(nt, out=turn_off[1:])
    trank = np.arange(turn_row.size) - turn_off[:-1][turn_row]
    tb = tb0[turn_row] + _TURN_VALUES * trank
    values[tb] = _objects(_TURN_PRE[0] + _TURN_PRE[1])[p.turn_left[tm].astype(np.int64) + 2 * (trank == 0)]
    values[tb + 1] = _objects(TA)
    values[tb + 2] = _objects(_TURN_KIND)[p.turn_kind[tm].astype(np.int64)]
    values[tb + 3] = _objects(TP)
    # tail
    eb = tb0 + _TURN_VALUES * nt
    for j, col in enumerate((E0, E1, E2, E3, E4)):
        values[eb + j] = _objects(col)
    values[eb + 5] = _objects(_WITHIN)[np.asarray(p.checks["within_limits"], dtype=bool).astype(np.int64)]
    values[eb + 6] = _objects(MS)
    if with_samples:
        off = p.sample_offsets
        g = p.guidance
        per_row = _texts([g[key] for key in _GUIDANCE_ROW])
        columns = [_slices(p.samples[key], off) for key in _SAMPLE_KEYS] + per_row[:2] + \
            [_slices(g[key], off) for key in _GUIDANCE_ARRAYS] + per_row[2:] + per_row[1:2]
        for j, col in enumerate(columns):
            values[eb + 7 + j] = _objects(col)
        eb = eb + _SAMPLE_VALUES
    values[eb + 7] = _objects(orjson.dumps(np.ascontiguousarray(p.index, dtype=np.int64), option=_NUMPY)[1:-1]
                              .split(b","))
