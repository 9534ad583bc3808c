"""POST /plan/batch contract tests through the ASGI app (the session ``client`` fixture)."""

from __future__ import annotations

import json
import math
import random

import pytest
from fastapi.testclient import TestClient

import smoothpath.core.planners.batch
from smoothpath.core.errors import SolverFailure
from smoothpath.service.app import create_app
from smoothpath.service.batch_schemas import MAX_BATCH_ITEMS

FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.radians(30)},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.radians(60)},
    "limits": {"max_curvature": 1.0},
    "shape": {"c": 1.0},
}
RATE = {"max_curvature": 1.0, "max_curvature_rate": 1.0}
TOL = 1e-12


def _queries(n: int, seed: int = 7, limits=RATE) -> list[dict]:
    rng = random.Random(seed)
    return [
        {
            "start": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            "goal": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            "limits": limits,
        }
        for _ in range(n)
    ]


def _batch(client, items, **extra):
    return client.post("/plan/batch", json={"items": items, **extra})


def _single(client, item) -> dict:
    r = client.post("/plan", json=item)
    assert r.status_code == 200, r.text
    return r.json()


def _same(a, b, where="$"):
    """Recursive equality, floats to 1e-12 (relative or absolute)."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), f"{where}: keys {sorted(a)} != {sorted(b)}"
        for key in a:
            _same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), f"{where}: lengths differ"
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert b == pytest.approx(a, rel=TOL, abs=TOL), f"{where}: {a!r} != {b!r}"
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def _without(answer: dict, *keys: str) -> dict:
    return {k: v for k, v in answer.items() if k not in keys}


# ------------------------------------------------------------------ answers


def test_results_are_in_order_with_their_index(client):
    items = _queries(9, seed=1)
    r = _batch(client, items)
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["count"] == 9 and d["errors"] == 0
    assert [res["index"] for res in d["results"]] == list(range(9))
    for item, res in zip(items, d["results"]):
        assert "samples" not in res
        single = _single(client, item)
        assert res["word"] == single["word"]
        assert res["length"] == pytest.approx(single["length"], abs=TOL)


@pytest.mark.parametrize("samples", [False, True])
def test_each_result_is_the_plan_answer_for_its_item(client, samples):
    items = [
        FIG13,
        dict(FIG13, sampling={"count": 17}),
        dict(FIG13, words=["RSR"]),
        dict(FIG13, speed=2.5, comfort={"max_lateral_accel": 1.0}),
    ] + _queries(8, seed=2)
    d = _batch(client, items, samples=samples).json()
    assert d["errors"] == 0
    for i, (item, res) in enumerate(zip(items, d["results"])):
        single = _single(client, item)
        assert res["index"] == i
        assert res["word"] == single["word"]
        assert res["length"] == pytest.approx(single["length"], abs=TOL)
        _same(single["segments"], res["segments"], f"item {i} segments")
        expected = (
            _without(single, "solve_time_ms") if samples else _without(single, "solve_time_ms", "samples", "guidance")
        )
        _same(expected, _without(res, "solve_time_ms", "index"), f"item {i}")
        assert res["solve_time_ms"] >= 0.0


def test_samples_false_omits_samples_and_guidance(client):
    d = _batch(client, [FIG13, dict(FIG13, sampling={"count": 5})]).json()
    for res in d["results"]:
        assert "samples" not in res and "guidance" not in res
        assert res["segments"] and res["checks"]["within_limits"] is True
    d = _batch(client, [FIG13, dict(FIG13, sampling={"count": 5})], samples=True).json()
    assert [len(res["samples"]["s"]) for res in d["results"]] == [200, 5]
    assert [len(res["guidance"]["t"]) for res in d["results"]] == [200, 5]


def test_items_with_different_limits_in_one_batch(client):
    rate = dict(FIG13, limits=RATE, shape={"c": "auto"})
    tight = dict(
        FIG13, limits={"max_curvature": 2.0, "max_curvature_rate": 1.0, "max_curvature_accel": 3.0}, shape={"c": "auto"}
    )
    items = [FIG13, rate, tight, FIG13, rate]
    d = _batch(client, items).json()
    assert d["errors"] == 0
    params = [(res["parameters"]["max_curvature"], res["parameters"]["max_curvature_rate"]) for res in d["results"]]
    assert params == [
        (1.0, pytest.approx(math.pi / 2)),
        (1.0, 1.0),
        (2.0, 1.0),
        (1.0, pytest.approx(math.pi / 2)),
        (1.0, 1.0),
    ]
    for item, res in zip(items, d["results"]):
        single = _single(client, item)
        assert res["word"] == single["word"]
        assert res["length"] == pytest.approx(single["length"], abs=TOL)
        _same(single["parameters"], res["parameters"])
        assert res["checks"]["within_limits"] is True
    lengths = [res["length"] for res in d["results"]]
    assert lengths[0] == lengths[3] and lengths[1] == lengths[4]
    assert len({round(x, 9) for x in lengths[:3]}) == 3  # the README's 16.678 m and 17.134 m, and a third


def test_limits_that_share_a_normalised_shape_keep_their_own_scale(client):
    # k_max = 0.5 and 1 with c = 1 share one normalised pose table; each must keep its own scale
    half = dict(FIG13, limits={"max_curvature": 0.5})
    d = _batch(client, [FIG13, half, FIG13]).json()
    assert d["errors"] == 0
    assert [res["parameters"]["max_curvature"] for res in d["results"]] == [1.0, 0.5, 1.0]
    assert d["results"][1]["checks"]["within_limits"] is True
    assert d["results"][1]["checks"]["max_abs_curvature"] <= 0.5 + 1e-12
    assert d["results"][1]["length"] > d["results"][0]["length"] + 1.0
    assert d["results"][1]["length"] == pytest.approx(_single(client, half)["length"], abs=TOL)


def test_items_sharing_limits_shape_and_words_are_solved_together(client, monkeypatch):
    calls = []
    real = smoothpath.core.planners.batch.solve_batch

    def spy(table, starts, goals, words=None):
        calls.append(([tuple(p) for p in starts], () if words is None else tuple(words)))
        return real(table, starts, goals, words)

    monkeypatch.setattr(smoothpath.core.planners.batch, "solve_batch", spy)
    a = _queries(3, seed=3, limits={"max_curvature": 1.0})
    b = _queries(2, seed=4, limits={"max_curvature": 0.5})
    items = [a[0], b[0], a[1], dict(a[2], words=["LSL", "RSR"]), b[1], dict(a[0], shape={"c": 2.0}), a[2]]
    d = _batch(client, items).json()
    assert d["errors"] == 0, d
    start = [tuple(item["start"].values()) for item in items]
    assert sorted(calls) == sorted(
        [
            ([start[0], start[2], start[6]], ()),
            ([start[1], start[4]], ()),
            ([start[3]], ("LSL", "RSR")),
            ([start[5]], ()),
        ]
    )
    assert d["results"][3]["word"] in ("LSL", "RSR")


def test_response_is_strict_json(client):
    r = _batch(client, _queries(5, seed=5) + [dict(FIG13, sampling={"step": 0.05})], samples=True)
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/json"
    assert "NaN" not in r.text and "Infinity" not in r.text
    json.loads(r.text, parse_constant=lambda c: pytest.fail(f"non-finite {c}"))


# ------------------------------------------------------------ per-item errors

BAD_ITEMS = [
    (dict(FIG13, limits={"max_curvature": -1}), "limits.max_curvature", "greater_than"),
    ({"start": FIG13["start"], "limits": FIG13["limits"]}, "goal", "missing"),
    (dict(FIG13, colour="red"), "colour", "extra_forbidden"),
    (dict(FIG13, goal={"x": 1e12, "y": 0.0, "heading": 0.0}), "goal.x", "less_than_equal"),
    (dict(FIG13, goal={"x": 9e8, "y": 0.0, "heading": 0.0}, limits={"max_curvature": 100.0}), "goal", "invalid_input"),
    (dict(FIG13, limits={"max_curvature": 1e-300}), "limits.max_curvature", "invalid_input"),
    (
        dict(FIG13, limits={"max_curvature": 1, "max_curvature_rate": 1e-4}),
        "limits.max_curvature_rate",
        "invalid_input",
    ),
    (dict(FIG13, sampling={"count": 10**7}), "sampling.count", "limit_exceeded"),
    (dict(FIG13, words=["LSL", "LSL"]), "words", "unique"),
    (dict(FIG13, waypoints=[{"x": 5.0, "y": 5.0}]), "waypoints", "invalid_input"),
    (dict(FIG13, start={"x": "1", "y": 0, "heading": 0}), "start.x", "float_type"),
    ([1, 2, 3], "body", "model_type"),
]


@pytest.mark.parametrize("samples", [False, True])
@pytest.mark.parametrize("bad,field,kind", BAD_ITEMS, ids=[f"{f}-{k}" for _, f, k in BAD_ITEMS])
def test_a_bad_item_is_an_error_at_its_index_and_the_others_succeed(client, bad, field, kind, samples):
    good = _queries(4, seed=6)
    items = good[:2] + [bad] + good[2:]
    r = _batch(client, items, samples=samples)
    assert r.status_code == 200, r.text
    d = r.json()
    if field == "sampling.count" and not samples:  # nothing is sampled, so nothing is refused
        assert d["errors"] == 0 and "samples" not in d["results"][2]
        return
    assert d["count"] == 5 and d["errors"] == 1
    err = d["results"][2]
    assert err["index"] == 2
    assert err["code"] == ("limit_exceeded" if kind == "limit_exceeded" else "invalid_input")
    assert err["field"] == field
    assert err["message"].startswith(f"{field}: "), err["message"]
    assert err["detail"][0]["type"] == kind
    assert err["detail"][0]["loc"][:3] == ["body", "items", 2]
    expected_loc = [] if field == "body" else field.split(".")
    assert err["detail"][0]["loc"][3:] == expected_loc
    assert "word" not in err
    for i in (0, 1, 3, 4):
        res = d["results"][i]
        assert res["index"] == i and "code" not in res
        assert res["word"] == _single(client, items[i])["word"]


def test_a_bad_item_says_what_plan_would_say(client):
    bad = dict(FIG13, limits={"max_curvature": 0}, speed=-1)
    single = client.post("/plan", json=bad)
    assert single.status_code == 422
    err = _batch(client, [FIG13, bad]).json()["results"][1]
    assert err["message"] == single.json()["message"]
    assert [e["loc"][3:] for e in err["detail"]] == [e["loc"][1:] for e in single.json()["detail"]]


def test_a_solver_failure_on_one_item_is_logged_and_the_others_succeed(client, monkeypatch, caplog):
    real = smoothpath.core.planners.batch.solve_batch

    def failing_second(table, starts, goals, words=None):
        out = real(table, starts, goals, words)
        out.vector[1] = False
        out.scalar[1] = SolverFailure(None, "no root met the tolerance")
        return out

    monkeypatch.setattr(smoothpath.core.planners.batch, "solve_batch", failing_second)
    items = _queries(3, seed=8)
    with caplog.at_level("ERROR", logger="smoothpath.service"):
        d = _batch(client, items).json()
    assert d["errors"] == 1
    assert d["results"][1]["code"] == "solver_failure" and d["results"][1]["index"] == 1
    assert "bug" in d["results"][1]["message"]
    assert "word" in d["results"][0] and "word" in d["results"][2]
    assert any("item 1" in rec.getMessage() for rec in caplog.records)


@pytest.mark.parametrize("miss", [0.5, 2.0])  # times END_ERROR_RTOL of the scale
def test_an_answer_that_misses_its_goal_is_refused_by_the_batch_as_by_plan(client, monkeypatch, miss):
    """The product's accuracy: the re-integrated end within END_ERROR_RTOL of max(turning radius,
    length) of the goal (core.checks.end_missed).  Past it an answer is wrong: the batch answers
    that item with a per-item solver_failure and /plan with a 500 solver_failure; within it both
    answer, with the error reported."""
    import smoothpath.core.batch_answer as batch_answer
    import smoothpath.core.checks as checks
    from smoothpath.core.checks import END_ERROR_RTOL

    items = _queries(3, seed=11)
    lengths = [_single(client, item)["length"] for item in items]
    off = miss * END_ERROR_RTOL * max(1.0, lengths[1])
    real_checks, real_path_checks = batch_answer._checks, checks.path_checks

    def batch_checks(ans, *args):
        real_checks(ans, *args)
        if ans.n == 3:
            ans.checks["end_position_error"][1] += off

    def plan_checks(path, goal, tuning):
        got = real_path_checks(path, goal, tuning)
        got["end_position_error"] += off
        return got

    monkeypatch.setattr(batch_answer, "_checks", batch_checks)
    d = _batch(client, items).json()
    monkeypatch.setattr(checks, "path_checks", plan_checks)
    single = client.post("/plan", json=items[1])
    assert "word" in d["results"][0] and "word" in d["results"][2]
    if miss < 1.0:
        assert d["errors"] == 0 and single.status_code == 200
        assert d["results"][1]["checks"]["end_position_error"] == pytest.approx(off, rel=1e-3)
        assert single.json()["checks"]["end_position_error"] == pytest.approx(off, rel=1e-3)
    else:
        assert d["errors"] == 1 and d["results"][1]["code"] == "solver_failure"
        assert single.status_code == 500 and single.json()["code"] == "solver_failure"


def test_a_crash_of_the_batch_solver_fails_only_its_group(client, monkeypatch, caplog):
    real = smoothpath.core.planners.batch.solve_batch

    def crash_on_half(table, starts, goals, words=None):
        if table.tuning.k_max == 0.5:
            raise ZeroDivisionError("boom")
        return real(table, starts, goals, words)

    monkeypatch.setattr(smoothpath.core.planners.batch, "solve_batch", crash_on_half)
    half = _queries(2, seed=9, limits={"max_curvature": 0.5})
    items = [FIG13, half[0], FIG13, half[1]]
    with caplog.at_level("ERROR", logger="smoothpath.service"):
        d = _batch(client, items).json()
    assert d["errors"] == 2
    assert [r.get("code") for r in d["results"]] == [None, "internal_error", None, "internal_error"]
    assert d["results"][1]["message"] == "internal error" and "boom" not in json.dumps(d)
    assert sum("ZeroDivisionError" in rec.getMessage() for rec in caplog.records) == 1  # logged once per group


def test_samples_of_the_whole_answer_are_capped_at_max_samples(client, settings):
    per_item = settings.max_samples // 2 + 1
    items = [dict(FIG13, sampling={"count": per_item})] * 3
    d = _batch(client, items, samples=True).json()
    assert len(d["results"][0]["samples"]["s"]) == per_item
    for err in d["results"][1:]:
        assert err["code"] == "limit_exceeded" and err["field"] == "sampling"
        assert str(settings.max_samples) in err["message"]
    assert d["errors"] == 2
    # without samples nothing is sampled, so nothing is refused
    assert _batch(client, items).json()["errors"] == 0


# ------------------------------------------------------- the batch itself


@pytest.mark.parametrize(
    "body,field",
    [
        ({"items": []}, "items"),
        ({}, "items"),
        ({"items": {"a": 1}}, "items"),
        ({"items": [FIG13], "samples": "yes"}, "samples"),
        ({"items": [FIG13], "samples": 1}, "samples"),
        ({"items": [FIG13], "colour": "red"}, "colour"),
        ([FIG13], "body"),
    ],
)
def test_an_invalid_batch_is_422_naming_the_field(client, body, field):
    r = client.post("/plan/batch", json=body)
    assert r.status_code == 422, r.text
    d = r.json()
    assert d["code"] == "invalid_input"
    assert d["message"].startswith(f"{field}: "), d["message"]


def test_more_items_than_the_cap_is_422_naming_items(client):
    item = {
        "start": {"x": 0, "y": 0, "heading": 0},
        "goal": {"x": 1, "y": 0, "heading": 0},
        "limits": {"max_curvature": 1},
    }
    r = _batch(client, [item] * (MAX_BATCH_ITEMS + 1))
    assert r.status_code == 422, r.text
    d = r.json()
    assert d["message"].startswith("items: ") and str(MAX_BATCH_ITEMS) in d["message"]
    assert d["detail"][0]["type"] == "too_long"
    assert d["code"] == "limit_exceeded" and d["field"] == "items"


def test_malformed_json_is_422(client):
    r = client.post("/plan/batch", content='{"items": [{"start": ', headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["code"] == "invalid_input"


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e400"])
def test_a_non_finite_number_in_one_item_is_an_error_for_that_item(client, literal):
    good = json.dumps(FIG13)
    bad = good.replace('"x": 10.0', f'"x": {literal}')
    assert bad != good
    r = client.post(
        "/plan/batch", content=f'{{"items": [{good}, {bad}, {good}]}}', headers={"content-type": "application/json"}
    )
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["errors"] == 1 and "word" in d["results"][0] and "word" in d["results"][2]
    err = d["results"][1]
    assert err["field"] == "start.x" and err["detail"][0]["type"] == "finite_number", err
    assert err["detail"][0]["input"] in ("NaN", "Infinity", "-Infinity")


def test_before_start_up_the_batch_is_503():
    app = create_app()  # no lifespan: the cache is not warm
    with_no_lifespan = TestClient(app, raise_server_exceptions=False)
    r = with_no_lifespan.post("/plan/batch", json={"items": [FIG13]})
    assert r.status_code == 503 and r.json()["code"] == "not_ready"


def test_openapi_documents_items_as_plan_requests_and_both_results(client):
    doc = client.get("/openapi.json").json()
    req = doc["components"]["schemas"]["BatchRequest"]["properties"]["items"]
    assert req["items"] == {"$ref": "#/components/schemas/PlanRequest"}
    assert (req["minItems"], req["maxItems"]) == (1, MAX_BATCH_ITEMS)
    results = doc["components"]["schemas"]["BatchResponse"]["properties"]["results"]["items"]["anyOf"]
    assert {r["$ref"].rsplit("/", 1)[1] for r in results} == {"BatchPlanResult", "GeoBatchPlanResult", "BatchItemError"}
    assert "index" in doc["components"]["schemas"]["BatchPlanResult"]["properties"]


# ------------------------------------------------------------------ columnar format and gzip


@pytest.mark.parametrize("samples", [False, True])
def test_the_list_answer_is_the_text_orjson_writes_for_its_objects(client, samples):
    """The list answer is written as text from arrays (service.batch_text): it must be exactly what
    orjson writes for the objects it holds (compact, the keys in order, each number's shortest
    round-trip text), with errors between results, words restricted, degenerate items and samples."""
    import orjson

    items = (
        [
            {"start": 1},
            FIG13,
            dict(FIG13, sampling={"count": 1}),
            dict(FIG13, goal=FIG13["start"]),
            dict(FIG13, words=["LRL", "RLR"]),
            dict(FIG13, limits={"max_curvature": -1.0}),
            dict(FIG13, shape={"c": 3.0}, speed=2.0, comfort={"max_lateral_accel": 0.5}),
            dict(FIG13, words=["LSL\u0000"]),
        ]
        + _queries(20, seed=21)
        + [None]
    )  # a NUL in an error's text
    r = _batch(client, items, samples=samples)
    assert r.status_code == 200
    assert r.content == orjson.dumps(orjson.loads(r.content))
    d = r.json()
    assert [res["index"] for res in d["results"]] == list(range(len(items)))
    assert all("code" in d["results"][i] for i in (0, 5, 7, len(items) - 1)) and "word" in d["results"][1]
    assert d["results"][7]["detail"][0]["input"] == "LSL\u0000"  # read back whole
    assert d["errors"] == sum("code" in res for res in d["results"]) < len(items) // 2


@pytest.mark.parametrize("samples", [False, True])
def test_the_columnar_answer_holds_the_list_answer(client, samples):
    import numpy as np

    items = _queries(12, seed=21) + [
        dict(FIG13, limits={"max_curvature": 0}),
        dict(FIG13, sampling={"count": 7}),
        dict(FIG13, words=["RSR"]),
        dict(FIG13, goal=FIG13["start"]),
    ]
    listed = _batch(client, items, samples=samples).json()["results"]
    col = _batch(client, items, samples=samples, format="columnar").json()
    assert col["format"] == "columnar" and col["count"] == len(items)
    assert [e["index"] for e in col["errors"]] == [r["index"] for r in listed if "code" in r] == [12]
    assert col["errors"][0] == listed[12]
    rows = col["rows"]
    assert rows["index"] == [r["index"] for r in listed if "word" in r] and col["planned"] == len(rows["index"])
    seg, turns = col["segments"], col["turns"]
    for r, i in enumerate(rows["index"]):
        res = listed[i]
        assert rows["word"][r] == res["word"] and rows["length"][r] == res["length"]
        assert rows["dubins_word"][r] == res["dubins"]["word"] and rows["dubins_length"][r] == res["dubins"]["length"]
        for key in ("c", "transition_length", "max_curvature", "max_curvature_rate", "max_curvature_accel"):
            assert rows[key][r] == res["parameters"][key]
        for key, value in res["checks"].items():
            if key != "waypoint_errors":
                assert rows[key][r] == value
        a, b = seg["offsets"][r], seg["offsets"][r + 1]
        assert [
            {k: seg[k][j] for k in ("kind", "s0", "length", "curvature_start", "curvature_end")}
            | {"c": rows["c"][r] if seg["kind"][j] == "transition" else None}
            for j in range(a, b)
        ] == res["segments"]
        a, b = turns["offsets"][r], turns["offsets"][r + 1]
        assert [{k: turns[k][j] for k in ("direction", "angle", "kind", "peak_curvature")} for j in range(a, b)] == res[
            "turns"
        ]
        if samples:
            a, b = col["samples"]["offsets"][r], col["samples"]["offsets"][r + 1]
            for key, value in res["samples"].items():
                assert col["samples"][key][a:b] == value
            for key in ("t", "turn_rate", "lateral_accel", "lateral_jerk"):
                assert col["guidance"][key][a:b] == res["guidance"][key]
            assert col["guidance"]["speed"][r] == res["guidance"]["speed"]
            assert col["guidance"]["lateral_jerk_squared"][r] == res["guidance"]["cost"]["lateral_jerk_squared"]
        else:
            assert "samples" not in col
    # numpy: the per-segment item of every segment from the offsets
    off = np.array(seg["offsets"])
    row_of = np.repeat(np.arange(len(rows["index"])), np.diff(off))
    assert row_of.size == len(seg["kind"])


def test_large_answers_are_gzipped_when_asked(client):
    import gzip

    items = _queries(200, seed=22)
    plain = client.post("/plan/batch", json={"items": items}, headers={"Accept-Encoding": "identity"})
    assert plain.headers.get("content-encoding") is None and plain.headers["vary"] == "Accept-Encoding"
    r = client.post("/plan/batch", json={"items": items}, headers={"Accept-Encoding": "gzip"})
    assert r.headers["content-encoding"] == "gzip"

    def timeless(d):
        return [_without(res, "solve_time_ms") for res in d["results"]]

    assert timeless(r.json()) == timeless(plain.json())  # httpx decodes it
    assert int(r.headers["content-length"]) < len(plain.content) / 3
    small = client.post("/plan/batch", json={"items": items[:2]}, headers={"Accept-Encoding": "gzip"})
    assert small.headers.get("content-encoding") is None
    raw = client.post("/plan/batch", json={"items": items}, headers={"Accept-Encoding": "gzip;q=0, identity"})
    assert raw.headers.get("content-encoding") is None
    assert gzip.decompress(gzip.compress(plain.content)) == plain.content


@pytest.mark.parametrize("samples", [False, True])
def test_a_large_list_answer_is_sent_in_pieces_that_make_the_same_answer(client, samples):
    """A list answer of more than the server's stream_piece_kb is streamed (chunked: no
    Content-Length); its text is the one-piece answer's (stream_piece_kb 0, or an answer of one
    piece), errors between its results, and with Accept-Encoding: gzip one gzip stream of that text."""
    import orjson

    from smoothpath.service.settings import Settings

    items = _queries(30, seed=23) + [{"start": 1}] + _queries(9, seed=24) + [dict(FIG13, sampling={"count": 2})]
    body = {"items": items, "samples": samples}
    with TestClient(create_app(Settings(stream_piece_kb=0))) as whole_client:
        whole = whole_client.post("/plan/batch", json=body, headers={"Accept-Encoding": "identity"})
    assert int(whole.headers["content-length"]) == len(whole.content)
    one = client.post("/plan/batch", json=body, headers={"Accept-Encoding": "identity"})  # 2 MiB pieces: one
    assert int(one.headers["content-length"]) == len(one.content)
    with TestClient(create_app(Settings(stream_piece_kb=2))) as cut_client:
        cut = cut_client.post("/plan/batch", json=body, headers={"Accept-Encoding": "identity"})
        packed = cut_client.post("/plan/batch", json=body, headers={"Accept-Encoding": "gzip"})
    assert cut.status_code == packed.status_code == 200
    assert "content-length" not in cut.headers and cut.headers["vary"] == "Accept-Encoding"
    assert packed.headers["content-encoding"] == "gzip" and "content-length" not in packed.headers

    def timeless(content: bytes) -> list:
        return [_without(res, "solve_time_ms") for res in orjson.loads(content)["results"]]

    assert cut.content == orjson.dumps(orjson.loads(cut.content))
    assert timeless(cut.content) == timeless(whole.content) == timeless(packed.content) == timeless(one.content)
    assert cut.json()["results"][30]["field"] == "start" and cut.json()["errors"] == 1


def test_items_with_their_own_frame_or_map_are_found_with_or_without_the_quick_pass():
    from smoothpath.service.routes.batch import _own_frame_or_map

    plain = {"start": {"x": 0, "y": 0, "heading": 0}, "goal": {"x": 5, "y": 0, "heading": 0}, "limits": {}}
    assert _own_frame_or_map([plain] * 5) == set()
    assert _own_frame_or_map([plain, {**plain, "frame": "local"}]) == set()
    assert _own_frame_or_map([plain, {**plain, "frame": "wgs84"}, plain]) == {1}
    assert _own_frame_or_map([{**plain, "obstacles": []}, plain, {**plain, "keep_in": None}]) == {0, 2}
    # items that are not dicts (each answered with its own schema error): the slow pass, same answer
    assert _own_frame_or_map([7, plain, {**plain, "clearance": 1.0}, [{"a": 1}], "frame"]) == {2}
    assert _own_frame_or_map([None, plain]) == set()


def test_a_group_whose_far_pair_needs_the_grid_is_answered(client):
    """Two items (limits 2, 0.3, 5) whose far LSR pair is solved on the grid, beside a near item:
    the batch solver once divided by that root's index instead of the curvature scale, and every
    item of the group was an internal error."""
    limits = {"max_curvature": 2.0, "max_curvature_rate": 0.3, "max_curvature_accel": 5.0}
    items = [
        {
            "start": {"x": -1.578012703046923, "y": -17.25611851722477, "heading": 1.9481785343358622},
            "goal": {"x": -5.4825663910697475, "y": 3.0431531460401757, "heading": -0.20945838872289402},
            "limits": limits,
        },
        {
            "start": {"x": -2.5393825231982206, "y": -6.876815555043375, "heading": -0.26072366282259773},
            "goal": {"x": -3.1544455977320354, "y": -12.230410755425364, "heading": 0.5575868999301199},
            "limits": limits,
        },
    ]
    d = _batch(client, items).json()
    assert d["errors"] == 0, d["results"]
    for item, result in zip(items, d["results"]):
        alone = _single(client, item)
        assert result["word"] == alone["word"]
        assert result["length"] == pytest.approx(alone["length"], rel=TOL, abs=TOL)
