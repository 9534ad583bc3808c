"""The ``list`` answer of POST /plan/batch as text, written from arrays without an object per value.

A result of the list format is the /plan answer of its item: tens of numbers in
nested objects.  Building them as Python dicts and floats (a million objects for
10 000 items) and serialising those cost several times the solve.  Here the
answer is assembled from pieces of text instead:

* the text of every number: the numbers of every row laid out in their places in one
  float64 array, written by one orjson call per piece (the same shortest round-trip text
  orjson writes for each Python float) and split at its commas into one ``bytes`` per
  value; the item index is laid out as a float too, its template's ``%.Ns``
  writing the N digits before the ".0" orjson writes after them;
* the text between the numbers, from two templates per result, each chosen by its shape:
  constant pieces chosen per value of a categorical field (the body's word, segment kinds
  and turns' direction and kind, each distinct ``parameters`` object and so its ``c``; the
  tail's ``within_limits`` and the index's number of digits), and the values with the bits
  of a constant written in as that text rather than as values: the segments' s0,
  curvature_start and curvature_end and the turns' peaks of +0.0 or plus or minus the row's
  max_curvature (a line's curvatures, a rise's start, a path's first s0, an arc's
  curvatures, a large turn's peak), a full rise's or fall's length (transition_length), the
  end errors of +0.0, a max_abs_curvature of max_curvature, a max_abs_curvature_accel of
  max_curvature_accel, and the solve time (one per chunk) while the batch has few;
* the samples and guidance (``samples: true``): one orjson call per flat array;
  row ``r``'s array text is the slice of that text between the commas that bound
  its values, found with one comparison over the bytes (no number is parsed or
  written twice).

The places are computed from the per-row segment and turn counts with array
operations; the per-item errors (one orjson call each, "%" doubled) are templates
of their own at their item's place, and one bytes ``%`` of the joined templates
writes each piece of the answer (:func:`list_pieces`: pieces of about 2 MiB, written
one after another as :mod:`service.streaming` sends them; one piece for
:func:`list_text`).  The text is the one ``orjson.dumps`` writes for the objects of the
list format (the same keys in the same order, the same numbers), which
``tests/service/test_batch_text.py`` checks against a dict per result and
``tests/service/test_batch_endpoint.py`` through the endpoint.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import lru_cache
from itertools import chain, repeat
from typing import TYPE_CHECKING

import numpy as np
import orjson

from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS

if TYPE_CHECKING:
    from .batch_planned import Planned

__all__ = ["list_text", "list_pieces", "PIECE_BYTES"]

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

#: A value the template writes itself, by its class: 0 a value of its own, 1 +0.0, 2 the row's
#: max_curvature, 3 minus it (the same bits: a line's curvatures, a rise's start, an arc's).
_CLASSES = 4
#: A row's text is two templates.  Its body (from its word to its turns) is chosen by its shape,
#: integers: each segment one digit (its kind's index in SEGMENT_KINDS + 3 * the classes of its
#: s0, curvature_start and curvature_end in base 4 + 192 * whether its length has the bits of the
#: row's transition_length (a full rise or fall)), each turn one digit (2 * left + its index in
#: TURN_KINDS + 4 * its peak's class), written as codes by :func:`_digit_code`, then the Dubins
#: word, the word and its parameters object.  Its tail (the checks to the index) by its
#: parameters object, its within_limits, its solve time (when the batch has few distinct ones),
#: its index's number of digits and the classes of four checks (_TAIL_CLASSES).
#: A tail written for each distinct solve time while there are at most this many (one per chunk
#: of a group: a batch of many tunings has as many), else the solve time is a value of its own.
_MAX_SOLVE_TEXTS = 64
#: The text of +0.0 (the bits 0).
_ZERO = b"0.0"
#: The checks a tail writes itself when their bits are those of (their _TAIL_CLASSES bit):
#: end_position_error and end_heading_error +0.0 (1, 2), max_abs_curvature the row's
#: max_curvature (4) and max_abs_curvature_accel its max_curvature_accel (8).
_TAIL_CLASSES = 16
#: Values of a row, as laid out before the +0.0 ones are dropped: length, dubins length, then per
#: segment s0, length, curvature_start, curvature_end, per turn angle and peak, the five checks,
#: the solve time and the index (a float: the template's "%.Ns" writes its N digits before ".0").
_HEAD_VALUES = 2
_SEG_VALUES = 4
_TAIL_VALUES = 7
#: orjson writes an integral float below 1e16 as its digits and ".0" (1e16 as "1e16").
_MAX_INDEX = 10**15
_POW10 = 10 ** np.arange(1, 16, dtype=np.int64)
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
#: The size a piece of :func:`list_pieces` is cut at by default (bytes, as estimated from its
#: templates and numbers): small enough that the first pieces are on their way while the later
#: ones are written, large enough that its fixed cost (a C call or two, a thread hop) is nothing.
PIECE_BYTES = 2 << 20
#: The bytes a number's text is taken to have when a piece's size is estimated.
_NUMBER_BYTES = 19
#: Body templates kept from batch to batch (each a few hundred bytes; a batch of one tuning has
#: about a hundred distinct ones, the same again in the next batch of that tuning).
TEMPLATE_CACHE = 4096


@lru_cache(maxsize=TEMPLATE_CACHE)
def _body_template(
    word: str,
    dubins_word: str,
    params: bytes,
    constants: tuple[bytes, ...],
    segs: tuple,
    turns: tuple,
) -> bytes:
    """The format string of one result's body (a comma first, up to its turns' end): its word,
    parameters object, segment kinds (``segs``: (kind, class code: _fill's seg_class)) and turns
    (``turns``: (left, kind, class of the peak)) as text; a value of class 1-3 as the text of
    +0.0, max_curvature or minus it (``constants[1:3]``), a full transition's length as that of
    transition_length (``constants[3]``); c (``constants[0]``, the parameters') after a
    transition's curvatures; a ``%s`` for each other number."""
    c = constants[0]
    text = (b"%s", _ZERO, constants[1], constants[2])
    length = (b',"length":%s,"curvature_start":', b',"length":' + constants[3] + b',"curvature_start":')
    head = (
        b',{"word":'
        + orjson.dumps(word).replace(b"%", b"%%")
        + b',"length":%s,"dubins":{"word":'
        + orjson.dumps(dubins_word).replace(b"%", b"%%")
        + b',"length":%s,"waypoint_headings":[]},"parameters":'
        + params
        + b',"segments":['
    )
    seg = b",".join(
        b'{"kind":"'
        + SEGMENT_KINDS[k].encode()
        + b'","s0":'
        + text[z % _CLASSES]
        + length[z // _CLASSES**3]
        + text[z // _CLASSES % _CLASSES]
        + b',"curvature_end":'
        + text[z // _CLASSES**2 % _CLASSES]
        + b',"c":'
        + (c if k == _TRANSITION else b"null")
        + b"}"
        for k, z in segs
    )
    trn = b",".join(
        b'{"direction":"'
        + (b"L" if left else b"R")
        + b'","angle":%s,"kind":"'
        + TURN_KINDS[k].encode()
        + b'","peak_curvature":'
        + text[z]
        + b"}"
        for left, k, z in turns
    )
    return head + seg + b'],"turns":[' + trn


def _tail_template(classes: int, within: bool, kmax: bytes, accel: bytes, solve: bytes, end: bytes) -> bytes:
    """The format string of one result's tail (from the end of its turns): its checks, a check of
    _TAIL_CLASSES bit set in ``classes`` as the text of +0.0, ``kmax`` or ``accel``, within_limits,
    the solve time ``solve`` (its text, or ``%s``), then ``end`` (units to the index)."""
    return (
        b'],"waypoint_s":[],"checks":{"end_position_error":'
        + (_ZERO if classes & 1 else b"%s")
        + b',"end_heading_error":'
        + (_ZERO if classes & 2 else b"%s")
        + b',"max_abs_curvature":'
        + (kmax if classes & 4 else b"%s")
        + b',"max_abs_curvature_rate":%s,"max_abs_curvature_accel":'
        + (accel if classes & 8 else b"%s")
        + b',"within_limits":'
        + (b"true" if within else b"false")
        + b',"waypoint_errors":[],"min_clearance":null,"min_clearance_s":null},"avoidance":null,"solve_time_ms":'
        + solve
        + b',"units":'
        + end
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
    ``errors`` (index -> error object) of a batch of ``n`` items, in one piece; ``units`` is the
    units object's text.  :func:`list_pieces` with no limit on a piece."""
    return next(list_pieces(p, n, errors, units, with_samples, piece_bytes=0)[1])


def list_pieces(
    p: Planned, n: int, errors: dict, units: bytes, with_samples: bool = False, piece_bytes: int | None = None
) -> tuple[int, Iterator[bytes]]:
    """The text of :func:`list_text` in consecutive pieces of about ``piece_bytes`` each (0: one
    piece; None: :data:`PIECE_BYTES`): (how many, an iterator that writes each when it is asked
    for), so that the answer can be sent while its next piece is being written.

    The templates of every row (each chosen by its shape) and the numbers laid out in order are
    made first, for all rows at once; a piece is then the format string of its run of templates
    (and error texts) applied to the text of its run of numbers (one orjson call and one bytes
    ``%``: C calls), its rows' samples put in after it."""
    m = int(p.index.size)
    kept = np.zeros(0)
    counts = sizes = np.zeros(0, dtype=np.int64)
    templates = np.empty(2 * m, dtype=object)  # each row's body and tail
    samples = None
    if m:
        kept, counts, sizes, samples = _fill(templates, p, units, with_samples)
    tails = np.zeros(2 * m, dtype=np.int64)
    tails[1::2] = 1
    if errors:
        at = sorted(errors)
        k = np.searchsorted(p.index, np.array(at, dtype=np.int64)) if m else np.zeros(len(at), dtype=np.int64)
        texts = [b"," + orjson.dumps(errors[i], option=_NUMPY).replace(b"%", b"%%") for i in at]
        templates = np.insert(templates, 2 * k, _objects(texts))
        counts = np.insert(counts, 2 * k, 0)
        sizes = np.insert(sizes, 2 * k, [len(t) for t in texts])
        tails = np.insert(tails, 2 * k, 0)
    if templates.size:
        templates[0] = templates[0][1:]  # no comma before the first result
    head = b'{"results":['
    end = b'],"count":' + str(n).encode() + b',"errors":' + str(len(errors)).encode() + b"}"
    t = int(templates.size)
    bounds = [0, t]
    if piece_bytes is None:
        piece_bytes = PIECE_BYTES
    if piece_bytes > 0 and t:
        total = np.cumsum(sizes)
        cuts = np.unique(np.searchsorted(total, np.arange(piece_bytes, int(total[-1]), piece_bytes), side="right"))
        bounds = [0, *cuts[(cuts > 0) & (cuts < t)].tolist(), t]
    value_at = np.zeros(t + 1, dtype=np.int64)
    np.cumsum(counts, out=value_at[1:])
    row_at = np.zeros(t + 1, dtype=np.int64)
    np.cumsum(tails, out=row_at[1:])
    return len(bounds) - 1, _pieces(templates.tolist(), kept, bounds, value_at, row_at, head, end, samples)


def _pieces(
    entries: list,
    kept: np.ndarray,
    bounds: list[int],
    value_at: np.ndarray,
    row_at: np.ndarray,
    head: bytes,
    end: bytes,
    samples: list | None,
) -> Iterator[bytes]:
    """The pieces of :func:`list_pieces`: piece ``j`` is the templates ``entries[bounds[j]:bounds[j +
    1]]`` (``head`` before the first, ``end`` after the last) applied to the text of the numbers
    ``kept[value_at[a]:value_at[b]]``, with the samples of the rows ``row_at[a]:row_at[b]``."""
    t = len(entries)
    for j in range(len(bounds) - 1):
        a, b = bounds[j], bounds[j + 1]
        numbers = kept[value_at[a] : value_at[b]]
        values = orjson.dumps(numbers, option=_NUMPY)[1:-1].split(b",") if numbers.size else []
        parts = entries[a:b]
        if j == 0:
            parts.insert(0, head)
        if b == t:
            parts.append(end)
        # the piece from one format string: no copy of the text to add its head and end
        text = b"".join(parts) % tuple(values)
        if samples is not None:
            ra, rb = int(row_at[a]), int(row_at[b])
            text = b"".join(_with_samples(text, [column[ra:rb] for column in samples]))
        yield text


def _with_samples(text: bytes, samples: list) -> list:
    """The pieces of the answer: ``text`` (the answer but the samples, a NUL where a row's samples
    go: JSON text holds none) cut there, each row's samples object (the constant text of _SAMPLE_TEMPLATE between
    its values, slices of the arrays' text) in its place; one ``bytes.join`` copies each byte once."""
    parts = text.split(b"\0")
    m = len(parts) - 1
    if not m:
        return [text]
    # row by row: its text, then each label and its value (C-level zips: a numpy object array
    # would take each memoryview for an array to convert)
    columns: list = [parts[:-1]]
    for j, label in enumerate(_SAMPLE_TEMPLATE.split(b"%s")):
        columns.append(repeat(label, m))
        if j < len(samples):
            columns.append(samples[j])
    return [*chain.from_iterable(zip(*columns)), parts[-1]]


def _shapes(codes: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(first, inverse) of the distinct rows of the non-negative int64 ``codes`` (one column per
    part of the shape): the columns combined into one integer while the product fits int64 (else
    both first numbered by np.unique), ``first`` the first row of each."""
    acc = codes[0]
    for code in codes[1:]:
        if (int(acc.max()) + 1) * (int(code.max()) + 1) >= 2**62:
            acc = np.unique(acc, return_inverse=True)[1].ravel()
            code = np.unique(code, return_inverse=True)[1].ravel()
        acc = acc * (int(code.max()) + 1) + code
    _, first, which = np.unique(acc, return_index=True, return_inverse=True)
    return first, which.ravel()


def _digit_code(rows: np.ndarray, rank: np.ndarray, digit: np.ndarray, m: int) -> list[np.ndarray]:
    """Each row's digits (the non-negative ``digit`` at place ``rank`` of row ``rows``, each place
    of a row at most once) as int64 codes, equal for two rows exactly when their digits are: the
    distinct digit values numbered 1, 2, ... (0: no digit at a place), a row's numbers at its
    places written in that base, one code per group of places whose number fits int64."""
    if not digit.size:
        return [np.zeros(m, dtype=np.int64)]
    present = np.zeros(int(digit.max()) + 1, dtype=bool)
    present[digit] = True
    number = np.cumsum(present)  # a digit value -> its number among the values present
    base = int(number[-1]) + 1
    places = int(rank.max()) + 1
    grid = np.zeros((m, places), dtype=np.int64)
    grid[rows, rank] = number[digit]
    per = 1
    while base ** (per + 1) < 2**62:
        per += 1
    return [
        grid[:, lo : lo + per] @ base ** np.arange(min(per, places - lo), dtype=np.int64)
        for lo in range(0, places, per)
    ]


def _classes(values: np.ndarray, kmax: np.ndarray) -> np.ndarray:
    """The class (``_CLASSES``) of each of ``values`` (float64) whose row has max_curvature
    ``kmax``, by its bits: 1 +0.0, 2 kmax, 3 -kmax, else 0 (a -0.0 is 0: its text is "-0.0")."""
    bits = np.ascontiguousarray(values).view(np.uint64)
    cls = np.where(bits == 0, 1, 0)
    cls[bits == kmax.view(np.uint64)] = 2
    cls[bits == (-kmax).view(np.uint64)] = 3
    return cls


def _same(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where the float64 arrays ``a`` and ``b`` have the same bits (the same JSON text)."""
    return np.ascontiguousarray(a).view(np.uint64) == np.ascontiguousarray(b).view(np.uint64)


def _offsets(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(offsets, row of each entry, its rank in its row) of rows of ``counts`` entries."""
    off = np.zeros(counts.size + 1, dtype=np.int64)
    np.cumsum(counts, out=off[1:])
    row = np.repeat(np.arange(counts.size), counts)
    return off, row, np.arange(row.size) - off[:-1][row]


def _fill(
    templates: np.ndarray, p: Planned, units: bytes, with_samples: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list | None]:
    """The numbers of the rows of ``p`` that the templates do not write, in order (float64), how
    many of them each template takes and each template's estimated size with them (bytes), one of
    each per row's body and tail, and (``with_samples``) the columns of the text values of their
    samples objects (_SAMPLE_TEMPLATE's, one list per value, a row each); each row's body and tail
    templates into ``templates`` (2 per row; a NUL in the tail where its samples go).

    Every number of the rows is laid out in its place in one float64 array (the index as a float:
    its template writes the digits before its ".0"); the values a template writes itself are left
    out (a segment's s0 and curvatures and a turn's peak with the bits of +0.0 or of plus or minus
    the row's max_curvature, a full transition's length, the checks of _TAIL_CLASSES, the solve
    time of a batch of few chunks; the parameters object and c); the rest is written by one
    orjson call per piece and cut at its commas (:func:`list_pieces`): no object per value but
    the ``bytes`` of its text."""
    m = p.index.size
    sm, tm = p.seg_mask, p.turn_mask
    kind = p.seg_kind[sm].astype(np.int64)
    ns = sm.sum(axis=1).astype(np.int64)
    nt = tm.sum(axis=1).astype(np.int64)
    seg_off, seg_row, rank = _offsets(ns)
    turn_off, turn_row, trank = _offsets(nt)
    first_params = p.params[0]
    if (p.params == first_params).all():
        uniq, pid = first_params[None, :], np.zeros(m, dtype=np.int64)
    else:
        uniq, pid = np.unique(p.params, axis=0, return_inverse=True)
        pid = pid.ravel()
    kmax = np.ascontiguousarray(p.params[:, 2])
    s0, sl, k0, k1 = p.seg_s0[sm], p.seg_length[sm], p.seg_k0[sm], p.seg_k1[sm]
    peak = p.turn_peak[tm]
    seg_kmax = kmax[seg_row]
    c_s0, c_k0, c_k1 = (_classes(a, seg_kmax) for a in (s0, k0, k1))
    c_len = (kind == _TRANSITION) & _same(sl, p.params[seg_row, 1])
    c_peak = _classes(peak, kmax[turn_row])
    seg_class = c_s0 + _CLASSES * c_k0 + _CLASSES**2 * c_k1 + _CLASSES**3 * c_len
    checks = [np.ascontiguousarray(p.checks[key], dtype=float) for key in _CHECK_KEYS]
    tail_class = (
        (checks[0].view(np.uint64) == 0)
        + 2 * (checks[1].view(np.uint64) == 0)
        + 4 * _same(checks[2], kmax)
        + 8 * _same(checks[4], p.params[:, 4])
    )
    if m and (p.solve_ms == p.solve_ms[0]).all():  # one chunk: one solve time
        solve_values, sid = p.solve_ms[:1], np.zeros(m, dtype=np.int64)
    else:
        solve_values, sid = np.unique(p.solve_ms, return_inverse=True)
        sid = sid.ravel()
    solve_own = solve_values.size > _MAX_SOLVE_TEXTS
    if solve_own:
        sid = np.zeros(m, dtype=np.int64)
    # the values in their places (head, segments, turns, tail), then the templates' ones dropped
    base = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(_HEAD_VALUES + _SEG_VALUES * ns + 2 * nt + _TAIL_VALUES, out=base[1:])
    b = base[:-1]
    flat = np.empty(int(base[-1]))
    keep = np.ones(flat.size, dtype=bool)
    flat[b] = p.length
    flat[b + 1] = p.dubins_length
    sb = b[seg_row] + _HEAD_VALUES + _SEG_VALUES * rank
    flat[sb], flat[sb + 1], flat[sb + 2], flat[sb + 3] = s0, sl, k0, k1
    keep[sb], keep[sb + 1], keep[sb + 2], keep[sb + 3] = c_s0 == 0, ~c_len, c_k0 == 0, c_k1 == 0
    tb = b[turn_row] + _HEAD_VALUES + _SEG_VALUES * ns[turn_row] + 2 * trank
    flat[tb], flat[tb + 1] = p.turn_angle[tm], peak
    keep[tb + 1] = c_peak == 0
    eb = b + _HEAD_VALUES + _SEG_VALUES * ns + 2 * nt
    for j, column in enumerate(checks):
        flat[eb + j] = column
    for j, bit in ((0, 1), (1, 2), (2, 4), (4, 8)):
        keep[eb + j] = (tail_class & bit) == 0
    flat[eb + 5] = p.solve_ms
    keep[eb + 5] = solve_own
    index = np.ascontiguousarray(p.index, dtype=np.int64)
    assert int(index.max()) < _MAX_INDEX, "an index orjson writes as digits and .0"
    flat[eb + 6] = index
    kept = flat[keep]
    at = np.zeros(flat.size + 1, dtype=np.int64)
    np.cumsum(keep, out=at[1:])
    counts = np.empty(2 * m, dtype=np.int64)  # the values of each row's body and of its tail
    counts[0::2] = at[eb] - at[b]
    counts[1::2] = at[base[1:]] - at[eb]
    # each row's body shape (its segments' kinds and value classes, turns, words and parameters)
    # and tail shape (parameters, solve time, within_limits, the digits of its index, check classes)
    left = p.turn_left[tm].astype(np.int64)
    tkind = p.turn_kind[tm].astype(np.int64)
    words = sorted(set(p.word))
    dwords = sorted(set(p.dubins_word))
    word_id = {w: j for j, w in enumerate(words)}
    dword_id = {w: j for j, w in enumerate(dwords)}
    wid = np.fromiter(map(word_id.__getitem__, p.word), dtype=np.int64, count=m)
    did = np.fromiter(map(dword_id.__getitem__, p.dubins_word), dtype=np.int64, count=m)
    within = np.asarray(p.checks["within_limits"], dtype=bool).astype(np.int64)
    digits = 1 + np.searchsorted(_POW10, index, side="right")
    rest = (did * len(words) + wid) * uniq.shape[0] + pid
    codes = _digit_code(seg_row, rank, kind + 3 * seg_class, m)
    codes += _digit_code(turn_row, trank, 2 * left + tkind + 4 * c_peak, m)
    first, which = _shapes([*codes, rest])
    tail_code = (((pid * (sid.max() + 1) + sid) * 2 + within) * 16 + digits) * _TAIL_CLASSES + tail_class
    _, tail_first, tail_which = np.unique(tail_code, return_index=True, return_inverse=True)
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
    constants = list(
        zip(
            *(
                orjson.dumps(np.ascontiguousarray(col), option=_NUMPY)[1:-1].split(b",")
                for col in (uniq[:, 0], uniq[:, 2], -uniq[:, 2], uniq[:, 1], uniq[:, 4])
            )
        )
    )
    solve = [b"%s"] if solve_own else orjson.dumps(solve_values, option=_NUMPY)[1:-1].split(b",")
    rows = []
    for r in first.tolist():
        sr, tr = slice(seg_off[r], seg_off[r + 1]), slice(turn_off[r], turn_off[r + 1])
        segs = tuple(zip(kind[sr].tolist(), seg_class[sr].tolist()))
        turns = tuple(zip(left[tr].tolist(), tkind[tr].tolist(), c_peak[tr].tolist()))
        rows.append(_body_template(p.word[r], p.dubins_word[r], params[pid[r]], constants[pid[r]][:4], segs, turns))
    templates[0::2] = _objects(rows)[which]
    end = units.replace(b"%", b"%%") + (b"\0" if with_samples else b"")
    tails = []
    for r in tail_first.tolist():
        q = int(pid[r])
        index_end = end + b',"index":%.' + str(int(digits[r])).encode() + b"s}"
        kq, aq = constants[q][1], constants[q][4]
        tails.append(_tail_template(int(tail_class[r]), bool(within[r]), kq, aq, solve[sid[r]], index_end))
    templates[1::2] = _objects(tails)[tail_which.ravel()]
    sizes = _NUMBER_BYTES * counts  # the estimated bytes of each template and its numbers
    sizes[0::2] += np.fromiter(map(len, rows), dtype=np.int64, count=len(rows))[which]
    sizes[1::2] += np.fromiter(map(len, tails), dtype=np.int64, count=len(tails))[tail_which.ravel()]
    if not with_samples:
        return kept, counts, sizes, None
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
    n_arrays = len(_SAMPLE_KEYS) + len(_GUIDANCE_ARRAYS)
    sizes[1::2] += _NUMBER_BYTES * n_arrays * np.diff(off) + len(_SAMPLE_TEMPLATE)
    return kept, counts, sizes, columns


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
