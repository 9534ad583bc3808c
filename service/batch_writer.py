"""JSON of a POST /plan/batch answer, written from arrays.

Both formats are written from the arrays of :class:`service.batch_writer.Planned`
(every planned item's numbers, in item order) and the per-item errors:

* ``list`` (the default): ``{"results": [...], "count", "errors"}``, each result the
  /plan answer of its item with its ``index`` -- the same keys in the same order as
  POST /plan.  Each array is checked once and turned into Python numbers by one
  ``tolist``; segments and turns are plain dicts sliced per row, the constant parts
  (units, each distinct ``parameters``) and the samples (one orjson call per row on
  views of the flat arrays) are ``orjson.Fragment`` s, and orjson writes the whole
  answer in one call.
* ``columnar``: one array per field across the planned items, the variable-length
  parts (segments, turns, samples) as flat arrays with per-item offsets (Arrow's list
  layout), and the errors as a list of ``{index, code, message, field, detail}``; one
  orjson call.

Strict JSON: every array is checked finite once (:func:`finite`) before it is
written; an item whose numbers are not finite never gets here (``core.batch_answer``
refuses it), so a failure of that check is a bug (NonFiniteOutputError, a 500).
"""

from __future__ import annotations

import gc
import math
from dataclasses import dataclass, field

import numpy as np
import orjson

from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS

from .responses import NonFiniteOutputError

__all__ = ["Planned", "write_list", "write_columnar", "finite"]

_NUMPY = orjson.OPT_SERIALIZE_NUMPY
_UNITS = orjson.dumps({"length": "m", "angle": "rad", "curvature": "1/m", "curvature_rate": "1/m^2",
                       "curvature_accel": "1/m^3"})
UNITS = orjson.loads(_UNITS)
_UNITS_FRAGMENT = orjson.Fragment(_UNITS)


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


_CHECK_KEYS = ("end_position_error", "end_heading_error", "max_abs_curvature", "max_abs_curvature_rate",
               "max_abs_curvature_accel")


def write_list(p: Planned, n: int, errors: dict, with_samples: bool = False, answers: dict | None = None) -> bytes:
    """The ``list`` answer of a batch of ``n`` items (see the module docstring); ``answers``
    (index -> answer dict, finite) are items answered one by one, placed at their index.

    The objects are plain dicts and lists (orjson writes them in one call), made with the
    cyclic garbage collector paused: they hold no cycles, and the collections their tens of
    thousands of containers would set off (each scanning all of them) cost more than
    building them."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        return orjson.dumps({"results": _results(p, n, errors, with_samples, answers or {}, fragments=True),
                             "count": n, "errors": len(errors)}, option=_NUMPY)
    finally:
        if enabled:
            gc.enable()


def _results(p: Planned, n: int, errors: dict, with_samples: bool, answers: dict, fragments: bool) -> list:
    """The list of results: per item its answer (a dict) or its error; ``fragments``: the samples
    and guidance as pre-written JSON (else as dicts of arrays)."""
    m = p.index.size
    results: list = [None] * n
    for i, err in errors.items():
        results[i] = err
    for i, answer in answers.items():
        results[i] = answer
    if m:
        seg_off = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(p.seg_mask.sum(axis=1), out=seg_off[1:])
        turn_off = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(p.turn_mask.sum(axis=1), out=turn_off[1:])
        sm = p.seg_mask
        kinds = p.seg_kind[sm]
        c_row = finite(p.params[:, 0], "$.parameters.c").tolist()
        seg_row = np.repeat(np.arange(m), np.diff(seg_off))
        c_seg = [c_row[r] if k == 2 else None for r, k in zip(seg_row.tolist(), kinds.tolist())]
        names = [SEGMENT_KINDS[k] for k in kinds.tolist()]
        segs = [{"kind": k, "s0": a, "length": b, "curvature_start": c, "curvature_end": d, "c": e}
                for k, a, b, c, d, e in zip(names, finite(p.seg_s0[sm], "$.segments.s0").tolist(),
                                            finite(p.seg_length[sm], "$.segments.length").tolist(),
                                            finite(p.seg_k0[sm], "$.segments.curvature_start").tolist(),
                                            finite(p.seg_k1[sm], "$.segments.curvature_end").tolist(), c_seg)]
        tm = p.turn_mask
        turns = [{"direction": "L" if d else "R", "angle": a, "kind": TURN_KINDS[k], "peak_curvature": q}
                 for d, a, k, q in zip(p.turn_left[tm].tolist(), finite(p.turn_angle[tm], "$.turns.angle").tolist(),
                                       p.turn_kind[tm].tolist(), finite(p.turn_peak[tm], "$.turns.peak_curvature").tolist())]
        params = _params_objects(p.params) if fragments else [orjson.loads(f) for f in _params_fragments(p.params)]
        ch = p.checks
        cols = [finite(ch[key], f"$.checks.{key}").tolist() for key in _CHECK_KEYS]
        within = ch["within_limits"].tolist()
        so, to = seg_off.tolist(), turn_off.tolist()
        samples = (_sample_objects(p) if fragments else _sample_dicts(p)) if with_samples else None
        guidance = (_guidance_objects(p) if fragments else _guidance_dicts(p)) if with_samples else None
        for r, (i, w, L, dw, dL, ms, e0, e1, e2, e3, e4, ok) in enumerate(zip(
                p.index.tolist(), p.word, finite(p.length, "$.length").tolist(), p.dubins_word,
                finite(p.dubins_length, "$.dubins.length").tolist(), finite(p.solve_ms, "$.solve_time_ms").tolist(),
                *cols, within)):
            res = {"word": w, "length": L, "dubins": {"word": dw, "length": dL, "waypoint_headings": []},
                   "parameters": params[r], "segments": segs[so[r]:so[r + 1]], "turns": turns[to[r]:to[r + 1]],
                   "waypoint_s": [],
                   "checks": {"end_position_error": e0, "end_heading_error": e1, "max_abs_curvature": e2,
                              "max_abs_curvature_rate": e3, "max_abs_curvature_accel": e4, "within_limits": ok,
                              "waypoint_errors": [], "min_clearance": None, "min_clearance_s": None},
                   "avoidance": None, "solve_time_ms": ms, "units": _UNITS_FRAGMENT}
            if with_samples:
                res["samples"] = orjson.Fragment(samples[r]) if fragments else samples[r]
                res["guidance"] = orjson.Fragment(guidance[r]) if fragments else guidance[r]
            res["index"] = i
            results[i] = res
    return results


def _params_objects(params: np.ndarray) -> list:
    """The "parameters" object of each row (one Fragment per distinct row)."""
    uniq, inverse = np.unique(finite(params, "$.parameters"), axis=0, return_inverse=True)
    frags = [orjson.Fragment(orjson.dumps({"c": float(r[0]), "transition_length": float(r[1]),
                                           "max_curvature": float(r[2]), "max_curvature_rate": float(r[3]),
                                           "max_curvature_accel": float(r[4])})) for r in uniq]
    return [frags[j] for j in inverse.ravel().tolist()]


def _params_fragments(params: np.ndarray) -> np.ndarray:
    """The "parameters" object of each row (one orjson call per distinct row)."""
    out = np.empty(params.shape[0], dtype=object)
    uniq, inverse = np.unique(params, axis=0, return_inverse=True)
    frags = [orjson.dumps({"c": float(r[0]), "transition_length": float(r[1]), "max_curvature": float(r[2]),
                           "max_curvature_rate": float(r[3]), "max_curvature_accel": float(r[4])})
             for r in finite(uniq, "$.parameters")]
    out[:] = [frags[j] for j in inverse.ravel().tolist()]
    return out


def _sample_dicts(p: Planned) -> list:
    """The "samples" object of each row as a dict of array views."""
    keys = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
    flat = {key: finite(p.samples[key], f"$.samples.{key}") for key in keys}
    off = p.sample_offsets.tolist()
    return [{key: flat[key][a:b] for key in keys} for a, b in zip(off, off[1:])]


def _guidance_dicts(p: Planned) -> list:
    """The "guidance" object of each row as a dict (per-sample values as array views)."""
    return [orjson.loads(text) for text in _guidance_objects(p)]


def _sample_objects(p: Planned) -> list:
    """The "samples" object of each row: one orjson call per row on views of the flat arrays."""
    keys = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
    flat = {key: finite(p.samples[key], f"$.samples.{key}") for key in keys}
    off = p.sample_offsets.tolist()
    return [orjson.dumps({key: flat[key][a:b] for key in keys}, option=_NUMPY) for a, b in zip(off, off[1:])]


def _guidance_objects(p: Planned) -> list:
    """The "guidance" object of each row (speed, duration, the time law at the samples, cost)."""
    g = p.guidance
    keys = ("t", "turn_rate", "lateral_accel", "lateral_jerk")
    flat = {key: finite(g[key], f"$.guidance.{key}") for key in keys}
    per = {key: finite(g[key], f"$.guidance.{key}").tolist() for key in
           ("speed", "duration", "cost_lateral_accel_squared", "cost_lateral_jerk_squared", "cost_turn_rate_squared")}
    off = p.sample_offsets.tolist()
    out = []
    for r, (a, b) in enumerate(zip(off, off[1:])):
        out.append(orjson.dumps({"speed": per["speed"][r], "duration": per["duration"][r],
                                 **{key: flat[key][a:b] for key in keys},
                                 "cost": {"lateral_accel_squared": per["cost_lateral_accel_squared"][r],
                                          "lateral_jerk_squared": per["cost_lateral_jerk_squared"][r],
                                          "turn_rate_squared": per["cost_turn_rate_squared"][r],
                                          "duration": per["duration"][r]}}, option=_NUMPY))
    return out


def write_columnar(p: Planned, n: int, errors: dict, with_samples: bool = False,
                   answers: dict | None = None) -> bytes:
    """The ``columnar`` answer (see the module docstring); with ``answers`` (items answered one
    by one, as answer dicts) every row is gathered from the answer dicts instead."""
    if answers:
        enabled = gc.isenabled()
        gc.disable()
        try:
            results = _results(p, n, errors, with_samples, answers, fragments=False)
        finally:
            if enabled:
                gc.enable()
        return orjson.dumps(_columnar_of(results, n, errors, with_samples), option=_NUMPY)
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
    rows["min_clearance"] = rows["min_clearance_s"] = [None] * p.index.size     # no obstacles on this route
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


def _columnar_of(results: list, n: int, errors: dict, with_samples: bool) -> dict:
    """The ``columnar`` answer gathered from per-item answer dicts (``results``, in item order):
    what :func:`write_columnar` writes from arrays, plus, when a row is of family ramp, the
    rows' ``family``, ``ramp_length`` and ``curvature_accel_bounded`` and the segments'
    ``ramp_length`` (null for other rows and segments)."""
    planned = [r for r in results if r is not None and "word" in r]
    ramp = any(r["parameters"].get("family") == "ramp" for r in planned)
    rows: dict = {"index": [r["index"] for r in planned], "word": [r["word"] for r in planned],
                  "length": [r["length"] for r in planned],
                  "dubins_word": [r["dubins"]["word"] for r in planned],
                  "dubins_length": [r["dubins"]["length"] for r in planned]}
    for key in ("c", "transition_length", "max_curvature", "max_curvature_rate", "max_curvature_accel"):
        rows[key] = [r["parameters"][key] for r in planned]
    for key in (*_CHECK_KEYS, "within_limits", "min_clearance", "min_clearance_s"):
        rows[key] = [r["checks"].get(key) for r in planned]
    if any(r.get("avoidance") is not None for r in planned):     # a batch among obstacles
        rows["avoidance"] = [r.get("avoidance") for r in planned]
    rows["solve_time_ms"] = [r["solve_time_ms"] for r in planned]
    if any("frame" in r for r in planned):        # a wgs84 batch: every row has its frame block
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
    out = {"format": "columnar", "count": n, "planned": len(planned), "rows": rows,
           "segments": flat("segments", seg_keys),
           "turns": flat("turns", ("direction", "angle", "kind", "peak_curvature"))}
    if with_samples:
        keys = ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel")
        if planned and "lat" in planned[0]["samples"]:
            keys += ("lat", "lon", "course")
        offsets = np.zeros(len(planned) + 1, dtype=np.int64)
        np.cumsum([len(r["samples"]["s"]) for r in planned], out=offsets[1:])
        out["samples"] = {"offsets": offsets,
                          **{key: _concat([r["samples"][key] for r in planned]) for key in keys}}
        g = [r["guidance"] for r in planned]
        out["guidance"] = {"speed": [x["speed"] for x in g], "duration": [x["duration"] for x in g],
                           **{key: _concat([x[key] for x in g]) for key in ("t", "turn_rate", "lateral_accel",
                                                                             "lateral_jerk")},
                           **{key: [x["cost"][key] for x in g] for key in ("lateral_accel_squared",
                                                                           "lateral_jerk_squared",
                                                                           "turn_rate_squared")}}
    out["errors"] = [errors[i] for i in sorted(errors)]
    out["units"] = planned[0]["units"] if planned else UNITS
    return out


def _concat(parts: list) -> np.ndarray:
    return np.concatenate([np.asarray(p, dtype=float) for p in parts]) if parts else np.zeros(0)
