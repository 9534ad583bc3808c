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


@pytest.mark.parametrize(("values", "places"), [(3, 4), (40, 9), (385, 9), (2, 70)])
def test_digit_codes_are_equal_exactly_when_the_rows_digits_are(values, places):
    """_digit_code: rows of up to ``places`` digits (fewer for some rows, none for one) drawn from
    ``values`` distinct digit values, sparse among 0..999, sometimes more places than one int64
    code holds; two rows get the same codes exactly when they have the same digits at the same
    places (the templates are chosen by these codes: a merged pair would write one row's text for
    another's)."""
    from smoothpath.service.batch_text import _digit_code

    rng = np.random.default_rng(values * 1000 + places)
    pool = rng.choice(1000, size=values, replace=False)
    m = 400
    lengths = rng.integers(0, places + 1, size=m)
    lengths[0] = 0
    base_rows = [tuple(rng.choice(pool, size=k).tolist()) for k in lengths[: m // 2]]
    digit_rows = base_rows + [base_rows[j] for j in rng.integers(0, len(base_rows), size=m - m // 2)]
    order = rng.permutation(m)
    digit_rows = [digit_rows[j] for j in order]
    rows = np.array([r for r, d in enumerate(digit_rows) for _ in d], dtype=np.int64)
    rank = np.array([j for d in digit_rows for j in range(len(d))], dtype=np.int64)
    digit = np.array([v for d in digit_rows for v in d], dtype=np.int64)
    codes = _digit_code(rows, rank, digit, m)
    assert all(c.dtype == np.int64 and c.shape == (m,) for c in codes)
    if values ** (places + 1) >= 2**62:
        assert len(codes) > 1  # more places than one code holds
    got = list(zip(*(c.tolist() for c in codes)))
    for a in range(m):
        for b in range(a + 1, m):
            assert (got[a] == got[b]) == (digit_rows[a] == digit_rows[b]), (digit_rows[a], digit_rows[b])


def test_body_templates_are_kept_from_batch_to_batch_and_bounded():
    """The body templates of a batch's shapes are made once and reused by the next batch of the
    same tuning (the same text), the cache bounded at TEMPLATE_CACHE."""
    from smoothpath.service.batch_text import TEMPLATE_CACHE, _body_template, list_text
    from smoothpath.service.batch_writer import _UNITS

    p = _planned(_items(30, seed=21), False)
    n = int(p.index[-1]) + 1
    _body_template.cache_clear()
    first = list_text(p, n, {}, _UNITS)
    made = _body_template.cache_info()
    assert made.misses > 0 and made.currsize == made.misses
    again = list_text(p, n, {}, _UNITS)
    after = _body_template.cache_info()
    assert again == first == _reference(p, n, {}, False)
    assert after.misses == made.misses and after.hits >= made.hits + made.misses
    assert after.maxsize == TEMPLATE_CACHE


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


# ------------------------------------------------------------------ list_text against a reference


def _planned(items: list[dict], with_samples: bool):
    """The Planned rows of ``items`` (all valid, of the decoder's common form) as the route plans them."""
    from smoothpath.core.geometry.table_cache import PoseTableCache
    from smoothpath.service.batch_decode import decode_batch
    from smoothpath.service.limits import Budget
    from smoothpath.service.routes.batch import _plan_items

    decoded = decode_batch(orjson.dumps({"items": items, "samples": with_samples}))
    assert decoded is not None
    _, rows = decoded
    planned, answers, errors = _plan_items(
        rows, rows.columns, PoseTableCache(), Budget(100.0, route="/plan/batch"), with_samples, 100_000
    )
    assert planned is not None and not answers and not errors
    return planned


def _reference(p, n: int, errors: dict, with_samples: bool) -> bytes:
    """The list answer of ``p`` written the slow way: a dict per result, orjson once."""
    from smoothpath.core.batch_answer import SEGMENT_KINDS, TURN_KINDS
    from smoothpath.service.batch_writer import UNITS

    results: dict[int, dict] = dict(errors)
    for r, index in enumerate(p.index.tolist()):
        c, tl, k, rate, accel = (float(v) for v in p.params[r])
        segments = [
            {
                "kind": SEGMENT_KINDS[int(p.seg_kind[r, j])],
                "s0": float(p.seg_s0[r, j]),
                "length": float(p.seg_length[r, j]),
                "curvature_start": float(p.seg_k0[r, j]),
                "curvature_end": float(p.seg_k1[r, j]),
                "c": c if SEGMENT_KINDS[int(p.seg_kind[r, j])] == "transition" else None,
            }
            for j in np.nonzero(p.seg_mask[r])[0].tolist()
        ]
        turns = [
            {
                "direction": "L" if p.turn_left[r, j] else "R",
                "angle": float(p.turn_angle[r, j]),
                "kind": TURN_KINDS[int(p.turn_kind[r, j])],
                "peak_curvature": float(p.turn_peak[r, j]),
            }
            for j in np.nonzero(p.turn_mask[r])[0].tolist()
        ]
        checks = {
            key: float(p.checks[key][r])
            for key in (
                "end_position_error",
                "end_heading_error",
                "max_abs_curvature",
                "max_abs_curvature_rate",
                "max_abs_curvature_accel",
            )
        }
        res = {
            "word": p.word[r],
            "length": float(p.length[r]),
            "dubins": {"word": p.dubins_word[r], "length": float(p.dubins_length[r]), "waypoint_headings": []},
            "parameters": {
                "c": c,
                "transition_length": tl,
                "max_curvature": k,
                "max_curvature_rate": rate,
                "max_curvature_accel": accel,
            },
            "segments": segments,
            "turns": turns,
            "waypoint_s": [],
            "checks": {
                **checks,
                "within_limits": bool(p.checks["within_limits"][r]),
                "waypoint_errors": [],
                "min_clearance": None,
                "min_clearance_s": None,
            },
            "avoidance": None,
            "solve_time_ms": float(p.solve_ms[r]),
            "units": UNITS,
        }
        if with_samples:
            a, b = int(p.sample_offsets[r]), int(p.sample_offsets[r + 1])
            g = p.guidance
            res["samples"] = {key: p.samples[key][a:b].tolist() for key in p.samples}
            res["guidance"] = {
                "speed": float(g["speed"][r]),
                "duration": float(g["duration"][r]),
                **{key: g[key][a:b].tolist() for key in ("t", "turn_rate", "lateral_accel", "lateral_jerk")},
                "cost": {
                    "lateral_accel_squared": float(g["cost_lateral_accel_squared"][r]),
                    "lateral_jerk_squared": float(g["cost_lateral_jerk_squared"][r]),
                    "turn_rate_squared": float(g["cost_turn_rate_squared"][r]),
                    "duration": float(g["duration"][r]),
                },
            }
        res["index"] = index
        results[index] = res
    return orjson.dumps({"results": [results[i] for i in sorted(results)], "count": n, "errors": len(errors)})


@pytest.mark.parametrize("with_samples", [False, True])
def test_the_list_text_is_the_reference_writers_to_the_byte(with_samples):
    """list_text leaves the values of +0.0 and plus or minus max_curvature, c and the parameters to
    the templates and writes each index as the digits of a float: its text must be, byte for byte,
    what a dict per result gives, with a -0.0 where a template would write "0.0", a curvature and a
    peak one ulp from max_curvature, indices of 1 to 6 digits, two tunings, words restricted, and
    errors (one with "%" and one with a NUL in its text) before, between and after."""
    from smoothpath.core.batch_answer import SEGMENT_KINDS
    from smoothpath.service.batch_text import _MAX_SOLVE_TEXTS, list_text
    from smoothpath.service.batch_writer import _UNITS

    other = {"max_curvature": 0.5, "max_curvature_rate": 2.0}
    items = _items(60, seed=5) + [dict(item, limits=other) for item in _items(15, seed=6)]
    items += [dict(FIG13, goal=FIG13["start"]), dict(FIG13, words=["LSL", "RSR"]), dict(FIG13, words=["RSL"])]
    p = _planned([dict(item, sampling={"count": 5}) for item in items], with_samples)
    m = p.index.size
    # item indices of 1 to 6 digits, across each power of ten, with room for errors between them
    p.index = np.array(
        [0, 2, 9, 10, 11, 98, 99, 100, 101, 998, 999, 1000, 1001, 9999, 10000, 99998, 99999, 100000]
        + list(range(100002, 100002 + 2 * (m - 18), 2)),
        dtype=np.int64,
    )
    # -0.0 where the rows have +0.0 (the templates' "0.0" is only for +0.0)
    zero = (p.seg_k0.view(np.uint64) == 0) & p.seg_mask
    rows, cols = np.nonzero(zero)
    p.seg_k0[rows[::7], cols[::7]] = -0.0
    p.seg_s0[3, 0] = -0.0
    line = np.argwhere(p.seg_mask & (p.seg_kind == SEGMENT_KINDS.index("line")) & (p.seg_k1.view(np.uint64) == 0))
    p.seg_k1[line[0][0], line[0][1]] = -0.0
    # one ulp from max_curvature (the templates write the row's max_curvature, and minus it, themselves)
    arc = np.argwhere(p.seg_mask & (p.seg_kind == SEGMENT_KINDS.index("arc")))
    assert arc.shape[0] >= 2 and (np.abs(p.seg_k1[arc[:, 0], arc[:, 1]]) == p.params[arc[:, 0], 2]).all()
    p.seg_k1[arc[0][0], arc[0][1]] = np.nextafter(p.seg_k1[arc[0][0], arc[0][1]], 0.0)
    large = np.argwhere(p.turn_mask & (np.abs(p.turn_peak) == p.params[:, 2:3]))
    p.turn_peak[large[1][0], large[1][1]] = np.nextafter(p.turn_peak[large[1][0], large[1][1]], 0.0)
    # values next to the ones the templates write themselves: a full transition's length one ulp
    # from transition_length, -0.0 errors, max_abs_curvature and max_abs_curvature_accel one ulp
    # from the limits (each class is met as it is by other rows)
    full = np.argwhere(
        p.seg_mask & (p.seg_kind == SEGMENT_KINDS.index("transition")) & (p.seg_length == p.params[:, 1:2])
    )
    assert full.shape[0] >= 2
    p.seg_length[full[0][0], full[0][1]] = np.nextafter(p.params[full[0][0], 1], 0.0)
    checks = p.checks
    for key in ("end_position_error", "end_heading_error"):
        assert (np.asarray(checks[key]).view(np.uint64) == 0).sum() >= 2
        checks[key][np.flatnonzero(np.asarray(checks[key]).view(np.uint64) == 0)[0]] = -0.0
    for key, col in (("max_abs_curvature", 2), ("max_abs_curvature_accel", 4)):
        hits = np.flatnonzero(checks[key] == p.params[:, col])
        assert hits.size >= 2
        checks[key][hits[0]] = np.nextafter(p.params[hits[0], col], 0.0)
    n = int(p.index[-1]) + 2
    errors = {
        1: {"index": 1, "code": "invalid_input", "message": "100% wrong: %s %d %(x)s", "field": "words"},
        12: {"index": 12, "code": "invalid_input", "message": "a NUL \u0000 here", "field": None},
        n - 1: {"index": n - 1, "code": "limit_exceeded", "message": "last", "field": "sampling"},
    }
    got = list_text(p, n, errors, _UNITS, with_samples)
    assert got == _reference(p, n, errors, with_samples)
    assert b'"curvature_start":-0.0' in got and b'"s0":-0.0' in got and b'"curvature_end":-0.0' in got
    assert b'"index":100000}' in got and b'"index":9,' not in got  # no ".0" after an index
    assert b'"end_position_error":-0.0' in got and b'"end_heading_error":-0.0' in got
    # errors alone, and rows alone
    assert list_text(p, n, {}, _UNITS, with_samples) == _reference(p, n, {}, with_samples)
    # solve times: a few distinct ones (one per chunk, written by the tails) and one per row
    # (more than the tails write: values of their own)
    p.solve_ms = np.where(np.arange(m) % 3 == 0, 0.25, p.solve_ms)
    p.solve_ms[5] = 1.0 / 3.0
    assert list_text(p, n, errors, _UNITS, with_samples) == _reference(p, n, errors, with_samples)
    p.solve_ms = 0.01 * np.arange(m) + 1.0 / 7.0
    assert m > _MAX_SOLVE_TEXTS
    assert list_text(p, n, errors, _UNITS, with_samples) == _reference(p, n, errors, with_samples)


@pytest.mark.parametrize("with_samples", [False, True])
def test_the_pieces_of_the_list_text_are_the_whole_text_cut_between_results(with_samples):
    """list_pieces cuts the answer between templates (a result's body and tail, an error) near
    every ``piece_bytes`` of estimated text: joined, its pieces are the one-piece text at every
    size, one template a piece at the smallest, one piece when the size is 0 or past the answer's;
    the count it gives is the number of pieces the iterator yields, none of them empty."""
    from smoothpath.service.batch_text import list_pieces, list_text
    from smoothpath.service.batch_writer import _UNITS

    items = _items(40, seed=11) + [dict(FIG13, goal=FIG13["start"]), dict(FIG13, words=["RSL"])]
    p = _planned([dict(item, sampling={"count": 7}) for item in items], with_samples)
    m = p.index.size
    p.index = np.arange(1, 2 * m, 2, dtype=np.int64)  # errors between the rows
    n = 2 * m + 1
    errors = {
        i: {"index": i, "code": "invalid_input", "message": f"{i}% off", "field": "limits"} for i in (0, 6, 14, n - 1)
    }
    whole = list_text(p, n, errors, _UNITS, with_samples)
    assert whole == _reference(p, n, errors, with_samples)
    sizes = {}
    for piece_bytes in (1, 700, 5000, 40_000, 0, 10**9):
        count, pieces = list_pieces(p, n, errors, _UNITS, with_samples, piece_bytes)
        got = list(pieces)
        assert len(got) == count and all(got)
        assert b"".join(got) == whole
        sizes[piece_bytes] = count
        if count > 1:  # cut between results: each piece after the first starts at a result's "," or tail
            assert all(piece[:1] == b"," or piece.startswith(b'],"waypoint_s"') for piece in got[1:])
    assert sizes[1] == 2 * m + len(errors)  # one template a piece
    assert sizes[0] == sizes[10**9] == 1
    for piece_bytes in (1, 3000):  # no errors
        count, pieces = list_pieces(p, n, {}, _UNITS, with_samples, piece_bytes)
        assert count > 1 and b"".join(pieces) == list_text(p, n, {}, _UNITS, with_samples)
    assert sizes[1] > sizes[700] > sizes[5000] > sizes[40_000] > 1
