"""JSON of a POST /plan/batch answer, written from arrays.

Both formats are written from the arrays of :class:`service.batch_planned.Planned`
(every planned item's numbers, in item order) and the per-item errors:

* ``list`` (the default): ``{"results": [...], "count", "errors"}``, each result the
  /plan answer of its item with its ``index`` -- the same keys in the same order as
  POST /plan -- written as text from the arrays by :mod:`service.batch_text` (the
  numbers of whole columns by one orjson call, a template per result shape), without
  a Python object per number.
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
from collections.abc import Iterator

import numpy as np
import orjson

from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS

from .batch_planned import Planned
from .batch_text import list_pieces, same_bits
from .responses import NonFiniteOutputError

__all__ = ["Planned", "write_list_pieces", "write_columnar", "finite"]

_NUMPY = orjson.OPT_SERIALIZE_NUMPY
_UNITS = orjson.dumps(
    {"length": "m", "angle": "rad", "curvature": "1/m", "curvature_rate": "1/m^2", "curvature_accel": "1/m^3"}
)
UNITS = orjson.loads(_UNITS)


def finite(arr: np.ndarray, where: str) -> np.ndarray:
    """``arr`` (C-contiguous) if all its numbers are finite, else NonFiniteOutputError naming ``where``."""
    arr = np.ascontiguousarray(arr)
    if arr.dtype.kind == "f" and arr.size:
        flat = arr.reshape(-1)
        with np.errstate(over="ignore", invalid="ignore"):
            # the sum is finite if every number is (an overflow only sends it to the full test)
            if not math.isfinite(float(flat.sum())) and not np.isfinite(flat).all():
                raise NonFiniteOutputError(f"{where}[{int(np.argmin(np.isfinite(flat)))}]")
    return arr


_CHECK_KEYS = (
    "end_position_error",
    "end_heading_error",
    "max_abs_curvature",
    "max_abs_curvature_rate",
    "max_abs_curvature_accel",
)


def write_list_pieces(
    p: Planned,
    n: int,
    errors: dict,
    with_samples: bool = False,
    answers: dict | None = None,
    piece_bytes: int | None = None,
) -> tuple[int, Iterator[bytes]]:
    """The ``list`` answer of a batch of ``n`` items (see the module docstring) as (how many
    pieces, an iterator writing each in turn; their concatenation is the answer): every array is
    checked finite once, then the text is written by :func:`service.batch_text.list_pieces`
    in pieces of about ``piece_bytes`` (0: one; None: ``batch_text.PIECE_BYTES``).

    ``answers`` (index -> answer dict, each already checked finite) are the items answered one
    by one (by /plan's own code: another family than the bump, a wgs84 batch, a batch among
    obstacles); a batch has either those or rows of ``p``, never both, and is one piece."""
    if answers:
        assert not p.index.size, "a batch is answered either from arrays or item by item"
        text = orjson.dumps({"results": _results(n, errors, answers), "count": n, "errors": len(errors)}, option=_NUMPY)
        return 1, iter((text,))
    if p.index.size:
        _finite_list(p, with_samples)
    return list_pieces(p, n, errors, _UNITS, with_samples, piece_bytes)


def _finite_list(p: Planned, with_samples: bool) -> None:
    sm, tm = p.seg_mask, p.turn_mask
    finite(p.params, "$.parameters")
    finite(p.seg_s0[sm], "$.segments.s0")
    finite(p.seg_length[sm], "$.segments.length")
    finite(p.seg_k0[sm], "$.segments.curvature_start")
    finite(p.seg_k1[sm], "$.segments.curvature_end")
    finite(p.turn_angle[tm], "$.turns.angle")
    finite(p.turn_peak[tm], "$.turns.peak_curvature")
    for key in _CHECK_KEYS:
        finite(p.checks[key], f"$.checks.{key}")
    finite(p.length, "$.length")
    finite(p.dubins_length, "$.dubins.length")
    finite(p.solve_ms, "$.solve_time_ms")
    if with_samples:
        assert p.samples is not None and p.guidance is not None, "the rows were sampled (with_samples)"
        for key, arr in p.samples.items():
            finite(arr, f"$.samples.{key}")
        for key, arr in p.guidance.items():
            finite(arr, f"$.guidance.{key}")


def write_columnar(p: Planned, n: int, errors: dict, with_samples: bool = False, answers: dict | None = None) -> bytes:
    """The ``columnar`` answer (see the module docstring); with ``answers`` (the items answered one
    by one, as for :func:`write_list_pieces`) the rows are gathered from the answer dicts."""
    if answers:
        assert not p.index.size, "a batch is answered either from arrays or item by item"
        return orjson.dumps(_columnar_of(_results(n, errors, answers), n, errors, with_samples), option=_NUMPY)
    seg_off = np.zeros(p.index.size + 1, dtype=np.int64)
    np.cumsum(p.seg_mask.sum(axis=1), out=seg_off[1:])
    turn_off = np.zeros(p.index.size + 1, dtype=np.int64)
    np.cumsum(p.turn_mask.sum(axis=1), out=turn_off[1:])
    ch = p.checks
    rows = {
        "index": p.index,
        "word": p.word,
        "length": finite(p.length, "$.rows.length"),
        "dubins_word": p.dubins_word,
        "dubins_length": finite(p.dubins_length, "$.rows.dubins_length"),
    }
    params = finite(p.params, "$.rows.parameters")
    for j, key in enumerate(("c", "transition_length", "max_curvature", "max_curvature_rate", "max_curvature_accel")):
        rows[key] = np.ascontiguousarray(params[:, j])
    for key in _CHECK_KEYS:
        rows[key] = finite(ch[key], f"$.rows.{key}")
    rows["within_limits"] = np.ascontiguousarray(ch["within_limits"], dtype=bool)
    rows["min_clearance"] = rows["min_clearance_s"] = [None] * p.index.size  # no obstacles on this route
    rows["solve_time_ms"] = finite(p.solve_ms, "$.rows.solve_time_ms")
    kind = p.seg_kind[p.seg_mask]
    out: dict = {
        "format": "columnar",
        "count": n,
        "planned": int(p.index.size),
        "rows": rows,
        "segments": {
            "offsets": seg_off,
            "kind": _labels(_SEGMENT_TEXT, kind),
            "s0": finite(p.seg_s0[p.seg_mask], "$.segments.s0"),
            "length": finite(p.seg_length[p.seg_mask], "$.segments.length"),
            "curvature_start": finite(p.seg_k0[p.seg_mask], "$.segments.curvature_start"),
            "curvature_end": finite(p.seg_k1[p.seg_mask], "$.segments.curvature_end"),
        },
        "turns": {
            "offsets": turn_off,
            "direction": _labels(_DIRECTION_TEXT, p.turn_left[p.turn_mask]),
            "angle": finite(p.turn_angle[p.turn_mask], "$.turns.angle"),
            "kind": _labels(_TURN_TEXT, p.turn_kind[p.turn_mask]),
            "peak_curvature": finite(p.turn_peak[p.turn_mask], "$.turns.peak_curvature"),
        },
    }
    if with_samples:
        assert p.samples is not None and p.guidance is not None, "the rows were sampled (with_samples)"
        written: list = []  # (array, its text): an array of the same bits as one written is not written again
        out["samples"] = {
            "offsets": p.sample_offsets,
            **{k: _text_once(finite(v, f"$.samples.{k}"), written) for k, v in p.samples.items()},
        }
        g = p.guidance
        out["guidance"] = {
            "speed": finite(g["speed"], "$.guidance.speed"),
            "duration": finite(g["duration"], "$.guidance.duration"),
            **{
                k: _text_once(finite(g[k], f"$.guidance.{k}"), written)
                for k in ("t", "turn_rate", "lateral_accel", "lateral_jerk")
            },
            **{
                k[5:]: finite(g[k], f"$.guidance.{k}")
                for k in ("cost_lateral_accel_squared", "cost_lateral_jerk_squared", "cost_turn_rate_squared")
            },
        }
    out["errors"] = [errors[i] for i in sorted(errors)]
    out["units"] = UNITS
    return orjson.dumps(out, option=_NUMPY)


#: The JSON text of each value of a categorical column (by its code: SEGMENT_KINDS, TURN_KINDS,
#: turn_left), as an object array to index with the codes.
_SEGMENT_TEXT = np.array([orjson.dumps(k) for k in SEGMENT_KINDS], dtype=object)
_TURN_TEXT = np.array([orjson.dumps(k) for k in TURN_KINDS], dtype=object)
_DIRECTION_TEXT = np.array([b'"R"', b'"L"'], dtype=object)


def _labels(text: np.ndarray, codes: np.ndarray) -> orjson.Fragment:
    """The JSON array of the labels of ``codes`` (``text[code]``, the labels' JSON text), written
    as one join: the text orjson writes for the list of those strings."""
    return orjson.Fragment(b"[" + b",".join(text[codes.astype(np.intp)].tolist()) + b"]")


def _text_once(arr: np.ndarray, written: list) -> orjson.Fragment:
    """The JSON text of ``arr`` (orjson's), or the text already written for an array of the same bits."""
    for other, text in written:
        if same_bits(arr, other):
            return text
    text = orjson.Fragment(orjson.dumps(arr, option=_NUMPY))
    written.append((arr, text))
    return text


def _results(n: int, errors: dict, answers: dict) -> list:
    """The results in item order: each item's answer dict or its error."""
    results: list = [None] * n
    for i, err in errors.items():
        results[i] = err
    for i, answer in answers.items():
        results[i] = answer
    return results


def _columnar_of(results: list, n: int, errors: dict, with_samples: bool) -> dict:
    """The ``columnar`` answer gathered from per-item answer dicts (``results``, in item order):
    what :func:`write_columnar` writes from arrays, plus, when a row is of family ramp, the
    rows' ``family``, ``ramp_length`` and ``curvature_accel_bounded`` and the segments'
    ``ramp_length`` (null for other rows and segments)."""
    planned = [r for r in results if r is not None and "word" in r]
    ramp = any(r["parameters"].get("family") == "ramp" for r in planned)
    rows: dict = {
        "index": [r["index"] for r in planned],
        "word": [r["word"] for r in planned],
        "length": [r["length"] for r in planned],
        "dubins_word": [r["dubins"]["word"] for r in planned],
        "dubins_length": [r["dubins"]["length"] for r in planned],
    }
    for key in ("c", "transition_length", "max_curvature", "max_curvature_rate", "max_curvature_accel"):
        rows[key] = [r["parameters"][key] for r in planned]
    for key in (*_CHECK_KEYS, "within_limits", "min_clearance", "min_clearance_s"):
        rows[key] = [r["checks"].get(key) for r in planned]
    if any(r.get("avoidance") is not None for r in planned):  # a batch among obstacles
        rows["avoidance"] = [r.get("avoidance") for r in planned]
    rows["solve_time_ms"] = [r["solve_time_ms"] for r in planned]
    if any("frame" in r for r in planned):  # a wgs84 batch: every row has its frame block
        rows["frame"] = [r.get("frame") for r in planned]
    if ramp:
        rows["family"] = [r["parameters"].get("family", "bump") for r in planned]
        for key in ("ramp_length", "curvature_accel_bounded"):
            rows[key] = [r["parameters"].get(key) for r in planned]

    def flat(part: str, keys: tuple) -> dict:
        offsets = [0]
        out: dict = {key: [] for key in keys}
        for r in planned:
            pieces = r[part]
            offsets.append(offsets[-1] + len(pieces))
            for key in keys:
                out[key].extend(piece.get(key) for piece in pieces)
        return {"offsets": offsets, **out}

    seg_keys = ("kind", "s0", "length", "curvature_start", "curvature_end") + (("ramp_length",) if ramp else ())
    out = {
        "format": "columnar",
        "count": n,
        "planned": len(planned),
        "rows": rows,
        "segments": flat("segments", seg_keys),
        "turns": flat("turns", ("direction", "angle", "kind", "peak_curvature")),
    }
    if with_samples:
        keys: tuple[str, ...] = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
        if planned and "lat" in planned[0]["samples"]:
            keys += ("lat", "lon", "course")
        offsets = np.zeros(len(planned) + 1, dtype=np.int64)
        np.cumsum([len(r["samples"]["s"]) for r in planned], out=offsets[1:])
        out["samples"] = {"offsets": offsets, **{key: _concat([r["samples"][key] for r in planned]) for key in keys}}
        g = [r["guidance"] for r in planned]
        out["guidance"] = {
            "speed": [x["speed"] for x in g],
            "duration": [x["duration"] for x in g],
            **{key: _concat([x[key] for x in g]) for key in ("t", "turn_rate", "lateral_accel", "lateral_jerk")},
            **{
                key: [x["cost"][key] for x in g]
                for key in ("lateral_accel_squared", "lateral_jerk_squared", "turn_rate_squared")
            },
        }
    out["errors"] = [errors[i] for i in sorted(errors)]
    out["units"] = planned[0]["units"] if planned else UNITS
    return out


def _concat(parts: list) -> np.ndarray:
    return np.concatenate([np.asarray(p, dtype=float) for p in parts]) if parts else np.zeros(0)
