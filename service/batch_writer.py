"""JSON of a POST /plan/batch answer, written from arrays.

Both formats are written from the arrays of :class:`service.batch_writer.Planned`
(every planned item's numbers, in item order) and the per-item errors:

* ``list`` (the default): ``{"results": [...], "count", "errors"}``, each result the
  /plan answer of its item with its ``index`` -- the same keys in the same order as
  POST /plan.  The body is assembled from fragments: each numeric array is serialised
  once by orjson (``OPT_SERIALIZE_NUMPY``) and split into its numbers, which are
  placed, with the constant pieces of the objects around them, into one flat array of
  fragments by index arithmetic (no Python object per segment), then joined once.
* ``columnar``: one array per field across the planned items, the variable-length
  parts (segments, turns, samples) as flat arrays with per-item offsets (Arrow's list
  layout), and the errors as a list of ``{index, code, message, field, detail}``; one
  orjson call.

Strict JSON: every array is checked finite once (:func:`finite`) before it is
written; an item whose numbers are not finite never gets here (``core.batch_answer``
refuses it), so a failure of that check is a bug (NonFiniteOutputError, a 500).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import orjson

from core.batch_answer import SEGMENT_KINDS, TURN_KINDS

from .responses import NonFiniteOutputError

__all__ = ["Planned", "write_list", "write_columnar", "finite"]

_NUMPY = orjson.OPT_SERIALIZE_NUMPY
_UNITS = orjson.dumps({"length": "m", "angle": "rad", "curvature": "1/m", "curvature_rate": "1/m^2",
                       "curvature_accel": "1/m^3"})
UNITS = orjson.loads(_UNITS)


def finite(arr: np.ndarray, where: str) -> np.ndarray:
    """``arr`` (C-contiguous) if all its numbers are finite, else NonFiniteOutputError naming ``where``."""
    arr = np.ascontiguousarray(arr)
    if arr.dtype.kind == "f" and arr.size:
        flat = arr.reshape(-1)
        with np.errstate(over="ignore", invalid="ignore"):
            if not math.isfinite(float(flat.dot(flat))) and not np.isfinite(flat).all():
                raise NonFiniteOutputError(f"{where}[{int(np.argmin(np.isfinite(flat)))}]")
    return arr


@dataclass
class Planned:
    """The planned items of a batch (rows r = 0 .. m-1, in item order; ``index[r]`` is the item).

    Padded per row: segments (``seg_mask`` (m, P), kind, s0, length, k0, k1) and turns
    (``turn_mask`` (m, 3), angle, left, kind, peak); per row: ``word`` (list of str),
    ``length``, ``dubins_word`` (list of str), ``dubins_length``, ``params`` (m, 5: c,
    transition_length, max_curvature, max_curvature_rate, max_curvature_accel), the
    checks (dict of arrays), ``solve_ms``; ``samples`` and ``guidance`` (dicts of flat
    arrays with ``sample_offsets``) when asked.
    """

    index: np.ndarray
    word: list
    length: np.ndarray
    dubins_word: list
    dubins_length: np.ndarray
    params: np.ndarray
    seg_mask: np.ndarray
    seg_kind: np.ndarray
    seg_s0: np.ndarray
    seg_length: np.ndarray
    seg_k0: np.ndarray
    seg_k1: np.ndarray
    turn_mask: np.ndarray
    turn_angle: np.ndarray
    turn_left: np.ndarray
    turn_kind: np.ndarray
    turn_peak: np.ndarray
    checks: dict
    solve_ms: np.ndarray
    samples: dict | None = None
    guidance: dict | None = None
    sample_offsets: np.ndarray | None = None
    extra: dict = field(default_factory=dict)


def _numbers(arr: np.ndarray, where: str) -> np.ndarray:
    """The JSON text of every number of ``arr`` (1-D), as an object array of bytes."""
    arr = finite(arr, where)
    if arr.size == 0:
        return np.empty(0, dtype=object)
    text = orjson.dumps(arr, option=_NUMPY)
    out = np.empty(arr.size, dtype=object)
    out[:] = text[1:-1].split(b",")
    return out


def _fill(total: int, parts) -> list:
    buf = np.empty(total, dtype=object)
    for pos, values in parts:
        buf[pos] = values
    return buf.tolist()


_SEG_HEAD = np.array([b'{"kind":"' + k.encode() + b'","s0":' for k in SEGMENT_KINDS], dtype=object)
_SEG_C = [b',"c":null}', b',"c":null}']           # lines and arcs; transitions: ',"c":<c>}'
_TURN_HEAD = np.array([b'{"direction":"R","angle":', b'{"direction":"L","angle":'], dtype=object)
_TURN_KIND = np.array([b',"kind":"' + k.encode() + b'","peak_curvature":' for k in TURN_KINDS], dtype=object)
_TRUE_FALSE = np.array([b"false", b"true"], dtype=object)
_CHECK_KEYS = ("end_position_error", "end_heading_error", "max_abs_curvature", "max_abs_curvature_rate",
               "max_abs_curvature_accel")


def write_list(p: Planned, n: int, errors: dict, with_samples: bool = False) -> bytes:
    """The ``list`` answer of a batch of ``n`` items (see the module docstring)."""
    m = p.index.size
    n_err = len(errors)
    # per row: its pieces are  head, segments, middle, turns, tail  (samples inside the tail)
    seg_rows = np.nonzero(p.seg_mask)[0]                     # row of each segment, in order
    turn_rows = np.nonzero(p.turn_mask)[0]
    n_seg = p.seg_mask.sum(axis=1)
    n_turn = p.turn_mask.sum(axis=1)
    SEG_W, TURN_W = 11, 7
    HEAD_W, MID_W = 7, 1
    TAIL_W = 22 if not with_samples else 22 + 2
    row_w = HEAD_W + SEG_W * n_seg + MID_W + TURN_W * n_turn + TAIL_W
    # items in order: a planned row or an error (one fragment), with a separator before each but the first
    width = np.ones(n, dtype=np.int64)
    width[p.index] = row_w
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(width + 1, out=start[1:])                      # +1: the separator
    total = int(start[-1]) + 2
    base = start[p.index] + 1                                # first piece of each row
    parts = []
    seps = np.full(n, b",", dtype=object)
    seps[0] = b'{"results":['
    parts.append((start[:-1], seps))
    if n_err:
        ei = np.fromiter(errors, dtype=np.int64, count=n_err)
        frag = np.empty(n_err, dtype=object)
        frag[:] = [orjson.dumps(errors[i]) for i in ei.tolist()]
        parts.append((start[ei] + 1, frag))
    end = np.empty(2, dtype=object)
    end[:] = [b"],", b'"count":' + str(n).encode() + b',"errors":' + str(n_err).encode() + b"}"]
    parts.append((np.array([total - 2, total - 1]), end))
    if m:
        words = np.array([b'{"word":"' + w.encode() + b'","length":' for w in p.word], dtype=object)
        dwords = np.array([b',"dubins":{"word":"' + w.encode() + b'","length":' for w in p.dubins_word], dtype=object)
        params = _params_fragments(p.params)
        parts += [(base, words), (base + 1, _numbers(p.length, "$.length")), (base + 2, dwords),
                  (base + 3, _numbers(p.dubins_length, "$.dubins.length")),
                  (base + 4, np.full(m, b',"waypoint_headings":[]},"parameters":', dtype=object)),
                  (base + 5, params), (base + 6, np.full(m, b',"segments":[', dtype=object))]
        # segments: 11 pieces each, rows' segments in order
        rank = np.arange(seg_rows.size) - np.repeat(np.cumsum(n_seg) - n_seg, n_seg)
        s_pos = base[seg_rows] + 7 + SEG_W * rank
        kind = p.seg_kind[p.seg_mask]
        c_frag = np.empty(kind.size, dtype=object)
        c_row = np.array([b',"c":' + orjson.dumps(float(c)) + b'}' for c in p.params[:, 0]], dtype=object)
        c_frag[:] = np.where(kind == 2, c_row[seg_rows], b',"c":null}')
        sep = np.full(kind.size, b",", dtype=object)
        last = np.cumsum(n_seg)[n_seg > 0] - 1
        sep[last] = b""
        parts += [(s_pos, _SEG_HEAD[kind]), (s_pos + 1, _numbers(p.seg_s0[p.seg_mask], "$.segments.s0")),
                  (s_pos + 2, np.full(kind.size, b',"length":', dtype=object)),
                  (s_pos + 3, _numbers(p.seg_length[p.seg_mask], "$.segments.length")),
                  (s_pos + 4, np.full(kind.size, b',"curvature_start":', dtype=object)),
                  (s_pos + 5, _numbers(p.seg_k0[p.seg_mask], "$.segments.curvature_start")),
                  (s_pos + 6, np.full(kind.size, b',"curvature_end":', dtype=object)),
                  (s_pos + 7, _numbers(p.seg_k1[p.seg_mask], "$.segments.curvature_end")),
                  (s_pos + 8, c_frag), (s_pos + 9, sep), (s_pos + 10, np.full(kind.size, b"", dtype=object))]
        mid = base + 7 + SEG_W * n_seg
        parts.append((mid, np.full(m, b'],"turns":[', dtype=object)))
        rank = np.arange(turn_rows.size) - np.repeat(np.cumsum(n_turn) - n_turn, n_turn)
        t_pos = mid + 1
        t_pos = t_pos[turn_rows] + TURN_W * rank
        tsep = np.full(turn_rows.size, b"},", dtype=object)
        tsep[np.cumsum(n_turn)[n_turn > 0] - 1] = b"}"
        parts += [(t_pos, _TURN_HEAD[p.turn_left[p.turn_mask].astype(np.int64)]),
                  (t_pos + 1, _numbers(p.turn_angle[p.turn_mask], "$.turns.angle")),
                  (t_pos + 2, _TURN_KIND[p.turn_kind[p.turn_mask].astype(np.int64)]),
                  (t_pos + 3, _numbers(p.turn_peak[p.turn_mask], "$.turns.peak_curvature")),
                  (t_pos + 4, tsep), (t_pos + 5, np.full(turn_rows.size, b"", dtype=object)),
                  (t_pos + 6, np.full(turn_rows.size, b"", dtype=object))]
        tail = mid + 1 + TURN_W * n_turn
        ch = p.checks
        parts.append((tail, np.full(m, b'],"waypoint_s":[],"checks":{"end_position_error":', dtype=object)))
        for j, key in enumerate(_CHECK_KEYS):
            parts.append((tail + 1 + 2 * j, _numbers(ch[key], f"$.checks.{key}")))
            if j + 1 < len(_CHECK_KEYS):
                parts.append((tail + 2 + 2 * j, np.full(m, b',"' + _CHECK_KEYS[j + 1].encode() + b'":', dtype=object)))
        parts.append((tail + 10, np.full(m, b',"within_limits":', dtype=object)))
        parts.append((tail + 11, _TRUE_FALSE[ch["within_limits"].astype(np.int64)]))
        parts.append((tail + 12, np.full(m, b',"waypoint_errors":[]},"solve_time_ms":', dtype=object)))
        parts.append((tail + 13, _numbers(p.solve_ms, "$.solve_time_ms")))
        parts.append((tail + 14, np.full(m, b',"units":' + _UNITS, dtype=object)))
        j = 15
        if with_samples:
            parts.append((tail + j, np.array([b',"samples":' + f for f in _sample_objects(p)], dtype=object)))
            parts.append((tail + j + 1, np.array([b',"guidance":' + f for f in _guidance_objects(p)], dtype=object)))
            j += 2
        parts.append((tail + j, np.full(m, b',"index":', dtype=object)))
        parts.append((tail + j + 1, _numbers(p.index, "$.index")))
        parts.append((tail + j + 2, np.full(m, b"}", dtype=object)))
        for k in range(j + 3, TAIL_W):
            parts.append((tail + k, np.full(m, b"", dtype=object)))
    return b"".join(_fill(total, parts))


def _params_fragments(params: np.ndarray) -> np.ndarray:
    """The "parameters" object of each row (one orjson call per distinct row)."""
    out = np.empty(params.shape[0], dtype=object)
    uniq, inverse = np.unique(params, axis=0, return_inverse=True)
    frags = [orjson.dumps({"c": float(r[0]), "transition_length": float(r[1]), "max_curvature": float(r[2]),
                           "max_curvature_rate": float(r[3]), "max_curvature_accel": float(r[4])})
             for r in finite(uniq, "$.parameters")]
    out[:] = [frags[j] for j in inverse.ravel().tolist()]
    return out


def _row_slices(offsets: np.ndarray):
    return zip(offsets[:-1].tolist(), offsets[1:].tolist())


def _sample_objects(p: Planned) -> list:
    """The "samples" object of each row, each array serialised once over all rows and cut at the offsets."""
    keys = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
    return _objects(p, p.samples, keys, "$.samples")


def _guidance_objects(p: Planned) -> list:
    g = p.guidance
    head = []
    per = _objects(p, g, ("t", "turn_rate", "lateral_accel", "lateral_jerk"), "$.guidance", braces=False)
    for r, body in enumerate(per):
        cost = orjson.dumps({"lateral_accel_squared": float(g["cost_lateral_accel_squared"][r]),
                             "lateral_jerk_squared": float(g["cost_lateral_jerk_squared"][r]),
                             "turn_rate_squared": float(g["cost_turn_rate_squared"][r]),
                             "duration": float(g["duration"][r])})
        head.append(b'{"speed":' + orjson.dumps(float(g["speed"][r])) + b',"duration":' +
                    orjson.dumps(float(g["duration"][r])) + b"," + body + b',"cost":' + cost + b"}")
    return head


def _objects(p: Planned, arrays: dict, keys, where: str, braces: bool = True) -> list:
    off = p.sample_offsets
    cut = {}
    for key in keys:
        nums = _numbers(arrays[key], f"{where}.{key}").tolist()
        cut[key] = [b",".join(nums[a:b]) for a, b in _row_slices(off)]
    out = []
    for r in range(off.size - 1):
        body = b",".join(b'"' + key.encode() + b'":[' + cut[key][r] + b"]" for key in keys)
        out.append(b"{" + body + b"}" if braces else body)
    return out


def write_columnar(p: Planned, n: int, errors: dict, with_samples: bool = False) -> bytes:
    """The ``columnar`` answer (see the module docstring)."""
    seg_off = np.zeros(p.index.size + 1, dtype=np.int64)
    np.cumsum(p.seg_mask.sum(axis=1), out=seg_off[1:])
    turn_off = np.zeros(p.index.size + 1, dtype=np.int64)
    np.cumsum(p.turn_mask.sum(axis=1), out=turn_off[1:])
    ch = p.checks
    rows = {"index": p.index, "word": p.word, "length": finite(p.length, "$.rows.length"),
            "dubins_word": p.dubins_word, "dubins_length": finite(p.dubins_length, "$.rows.dubins_length")}
    params = finite(p.params, "$.rows.parameters")
    for j, key in enumerate(("c", "transition_length", "max_curvature", "max_curvature_rate", "max_curvature_accel")):
        rows[key] = np.ascontiguousarray(params[:, j])
    for key in _CHECK_KEYS:
        rows[key] = finite(ch[key], f"$.rows.{key}")
    rows["within_limits"] = np.ascontiguousarray(ch["within_limits"], dtype=bool)
    rows["solve_time_ms"] = finite(p.solve_ms, "$.rows.solve_time_ms")
    kind = p.seg_kind[p.seg_mask]
    out = {
        "format": "columnar", "count": n, "planned": int(p.index.size),
        "rows": rows,
        "segments": {"offsets": seg_off, "kind": [SEGMENT_KINDS[k] for k in kind.tolist()],
                     "s0": finite(p.seg_s0[p.seg_mask], "$.segments.s0"),
                     "length": finite(p.seg_length[p.seg_mask], "$.segments.length"),
                     "curvature_start": finite(p.seg_k0[p.seg_mask], "$.segments.curvature_start"),
                     "curvature_end": finite(p.seg_k1[p.seg_mask], "$.segments.curvature_end")},
        "turns": {"offsets": turn_off,
                  "direction": ["L" if v else "R" for v in p.turn_left[p.turn_mask].tolist()],
                  "angle": finite(p.turn_angle[p.turn_mask], "$.turns.angle"),
                  "kind": [TURN_KINDS[k] for k in p.turn_kind[p.turn_mask].tolist()],
                  "peak_curvature": finite(p.turn_peak[p.turn_mask], "$.turns.peak_curvature")},
    }
    if with_samples:
        out["samples"] = {"offsets": p.sample_offsets,
                          **{k: finite(v, f"$.samples.{k}") for k, v in p.samples.items()}}
        g = p.guidance
        out["guidance"] = {"speed": finite(g["speed"], "$.guidance.speed"),
                           "duration": finite(g["duration"], "$.guidance.duration"),
                           **{k: finite(g[k], f"$.guidance.{k}") for k in ("t", "turn_rate", "lateral_accel", "lateral_jerk")},
                           **{k[5:]: finite(g[k], f"$.guidance.{k}") for k in
                              ("cost_lateral_accel_squared", "cost_lateral_jerk_squared", "cost_turn_rate_squared")}}
    out["errors"] = [errors[i] for i in sorted(errors)]
    out["units"] = UNITS
    return orjson.dumps(out, option=_NUMPY)
