"""Contract tests of smoothpath.client: the real server (a `python -m smoothpath.service` on a free
loopback port, with an API key) driven through Client and AsyncClient; the retry policy against
scripted answers (httpx.MockTransport)."""

from __future__ import annotations

import asyncio
import math

import httpx
import numpy as np
import orjson
import pytest

from smoothpath.client import (
    MAX_BATCH_ITEMS,
    AsyncClient,
    Client,
    PlanResult,
    ProfileResult,
    SmoothpathError,
    plan_body,
)

KEY = "client-test-key-0123456789"
FIG13 = {
    "start": {"x": 10.0, "y": 0.0, "heading": math.pi / 6},
    "goal": {"x": 0.0, "y": 10.0, "heading": math.pi / 3},
    "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
    "sampling": {"count": 200},
}
GEO = {
    "frame": "wgs84",
    "start": (47.3686, 8.5392, 45.0),
    "goal": (47.3712, 8.5468, 120.0),
    "limits": {"max_curvature": 0.05, "max_curvature_rate": 0.005},
    "sampling": 40,
}


@pytest.fixture(scope="module")
def service(running_service):
    with running_service({"SMOOTHPATH_API_KEYS": KEY}) as running:
        yield running.base


@pytest.fixture()
def sp(service):
    with Client(service, api_key=KEY, timeout=30) as client:
        yield client


def test_the_client_caps_batches_at_the_servers_item_cap():
    from smoothpath.service.batch_schemas import MAX_BATCH_ITEMS as SERVER_CAP

    assert MAX_BATCH_ITEMS == SERVER_CAP


def test_plan_gives_typed_results_with_numpy_columns_equal_to_the_json(sp, service):
    result = sp.plan(FIG13)
    raw = httpx.post(f"{service}/plan", json=FIG13, headers={"X-API-Key": KEY}).json()
    assert isinstance(result, PlanResult) and result.word == raw["word"] and result.length == raw["length"]
    assert len(result.samples) == 200 and result.samples.x.dtype == np.float64
    for column in ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel"):
        assert np.array_equal(getattr(result.samples, column), raw["samples"][column])
    assert result.samples.lat is None and result.frame is None
    assert np.array_equal(result.guidance.t, raw["guidance"]["t"]) and result.guidance.speed == 1.0
    assert result.checks.within_limits and result.checks.end_position_error < 1e-9
    assert result.segments[0].kind in ("line", "arc", "transition") and len(result.turns) == len(raw["turns"])
    assert result.dubins.word == raw["dubins"]["word"] and result.parameters == raw["parameters"]
    # tuples and numbers for the poses, the limits and the count give the same request
    same = sp.plan(
        start=(10.0, 0.0, math.pi / 6),
        goal=(0.0, 10.0, math.pi / 3),
        limits={"max_curvature": 1.0, "max_curvature_rate": 1.0},
        sampling=200,
    )
    assert np.array_equal(same.samples.y, result.samples.y)


def test_plan_reads_binary_columns_by_default_and_base64_or_json_when_asked(service):
    """Client.plan asks for the binary-columns answer (raw float64 after a JSON head: the same numbers to
    the bit as the JSON answer's); columns="base64" and "json" ask for those; the async client does the
    same."""
    from smoothpath.client.client import BASE64_MEDIA_TYPE, BINARY_MEDIA_TYPE
    from smoothpath.service import base64_columns, binary_columns

    assert BINARY_MEDIA_TYPE == binary_columns.MEDIA_TYPE and BASE64_MEDIA_TYPE == base64_columns.MEDIA_TYPE
    with (
        Client(service, api_key=KEY) as raw,
        Client(service, api_key=KEY, columns="base64") as packed,
        Client(service, api_key=KEY, columns="json") as plain,
    ):
        for body in (FIG13, GEO, {**FIG13, "waypoints": [(4.0, 7.0)], "sampling": {"step": 0.5}}):
            r, a, b = raw.plan(body), packed.plan(body), plain.plan(body)
            assert r.raw["column_encoding"] == "float64le-tail" and r.raw["samples"]["x"]["count"] == len(r.samples)
            assert isinstance(a.raw["samples"]["x"], str) and a.raw["column_encoding"] == "base64-float64le"
            assert isinstance(b.raw["samples"]["x"], list) and "column_encoding" not in b.raw
            assert len(r.samples) == len(a.samples) == len(b.samples) == len(b.raw["samples"]["x"])
            names = ["s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel"]
            if body is GEO:
                names += ["lat", "lon", "course"]
            for name in names:
                x, y, z = getattr(r.samples, name), getattr(a.samples, name), getattr(b.samples, name)
                assert x.dtype == y.dtype == np.float64 and x.flags.writeable and y.flags.writeable, name
                assert np.array_equal(x, z) and np.array_equal(y, z), name
            for name in ("t", "turn_rate", "lateral_accel", "lateral_jerk"):
                assert np.array_equal(getattr(r.guidance, name), getattr(b.guidance, name)), name
                assert np.array_equal(getattr(a.guidance, name), getattr(b.guidance, name)), name
            for one in (r, a):
                assert one.guidance.cost == b.guidance.cost and one.length == b.length and one.segments == b.segments
    with pytest.raises(ValueError, match="columns"):
        Client(service, columns="msgpack")  # type: ignore[arg-type]  # refused at run time too

    async def run():
        async with AsyncClient(service, api_key=KEY) as sp:
            return await sp.plan(FIG13)

    one = asyncio.run(run())
    assert one.raw["samples"]["x"] == {"offset": 1600, "count": 200} and len(one.samples) == 200
    assert np.array_equal(one.samples.x, Client(service, api_key=KEY, columns="json").plan(FIG13).samples.x)


def test_plan_takes_whichever_representation_the_server_answers(service):
    """A server that knows no binary columns answers base64 or JSON to the client's Accept: the results are
    the same; a binary-columns answer that is not one is a bad_response error, not a wrong result: at once
    when its head is not a plan's, when a column is read for a column its tail does not hold."""
    with Client(service, api_key=KEY, columns="json") as plain:
        reference = plain.plan(FIG13)
    with Client(service, api_key=KEY, columns="base64") as packed:
        b64 = packed._post("/plan", plan_body(FIG13), packed._policy.plan_headers)

    def binary(spots: dict) -> bytes:
        """The reference plan as a binary-columns body whose sample columns are all ``x``'s values,
        each at its spot of ``spots`` (offset, count) or after the one before it."""
        head, tail, at = dict(reference.raw), b"", 0
        head["samples"] = {}
        for name in reference.raw["samples"]:
            spot = spots.get(name, {})
            head["samples"][name] = (
                {"offset": at, "count": len(reference.samples), **spot} if type(spot) is dict else spot
            )
            tail += reference.samples.x.astype("<f8").tobytes()
            at = len(tail)
        head["guidance"] = {k: v for k, v in reference.raw["guidance"].items() if type(v) is not list}
        return orjson.dumps(head) + b"\n" + tail

    media = b"application/vnd.smoothpath.binary-columns"
    answers = {
        "json": (b"application/json", httpx.Response(200, json=reference.raw).content),
        "base64": (b"application/vnd.smoothpath.base64+json", b64.content),
        "binary": (media, binary({})),
        "no line feed": (media, b'{"word": "LSL"}'),
        "a head not a plan's": (media, b'{"word":"LSL","samples":{"s":{"offset":0,"count":3}}}\n' + bytes(24)),
        "a JSON answer not a plan's": (b"application/json", b'{"word": "LSL", "length": 1.0}'),
        "a JSON array": (b"application/json", b"[1, 2]"),
        "past the tail": (media, binary({"s": {"offset": 7 * 8 * len(reference.samples) - 8}})),
        "a negative offset": (media, binary({"y": {"offset": -8}})),
        "a count not a number": (media, binary({"y": {"count": "200"}})),
        "not a column": (media, binary({"y": [0, 200]})),
    }
    for name, (media, content) in answers.items():
        seen = []

        def handler(request, media=media, content=content, seen=seen):
            seen.append(request.headers["accept"])
            return httpx.Response(200, headers={"content-type": media.decode()}, content=content)

        with Client("http://scripted", transport=httpx.MockTransport(handler), retries=0) as scripted:
            if name in ("json", "base64"):
                got = scripted.plan(FIG13)
                assert got.length == reference.length and np.array_equal(got.samples.y, reference.samples.y)
                assert np.array_equal(got.guidance.lateral_jerk, reference.guidance.lateral_jerk)
            elif name == "binary":
                got = scripted.plan(FIG13)
                assert len(got.samples) == len(reference.samples) and got.segments == reference.segments
                for column in ("s", "y", "curvature_accel"):
                    assert np.array_equal(getattr(got.samples, column), reference.samples.x), column
            elif name in ("no line feed", "a head not a plan's", "a JSON answer not a plan's", "a JSON array"):
                with pytest.raises(SmoothpathError) as caught:
                    scripted.plan(FIG13)
                assert caught.value.code == "bad_response", name
            else:  # a plan's head: the plan, and an error for the column its tail does not hold
                got = scripted.plan(FIG13)
                assert got.length == reference.length and np.array_equal(got.samples.x, reference.samples.x)
                bad = "s" if name == "past the tail" else "y"
                for _ in range(2):  # a column that failed is not kept: read again, it fails again
                    with pytest.raises(SmoothpathError) as caught:
                        getattr(got.samples, bad)
                    assert caught.value.code == "bad_response" and f"column {bad} " in caught.value.message, name
                if bad == "s":  # the sample count is the first column's, checked as the column is
                    with pytest.raises(SmoothpathError, match="column s "):
                        len(got.samples)
                else:
                    assert len(got.samples) == len(reference.samples)
        assert seen[0].startswith("application/vnd.smoothpath.binary-columns, ")


def test_a_geographic_plan_and_its_geojson(sp):
    result = sp.plan(GEO)
    assert result.frame.name == "wgs84" and result.frame.projection.startswith("+proj=tmerc")
    assert abs(result.samples.lat[0] - 47.3686) < 1e-9 and abs(result.samples.lon[-1] - 8.5468) < 1e-9
    assert abs(result.samples.course[-1] - 120.0) < 1e-7 and result.samples.course.shape == (40,)
    assert result.frame.scale_error_bound < 1e-8 and result.units["course"] == "deg"
    doc = sp.plan_geojson(GEO)
    assert doc["type"] == "FeatureCollection" and doc["features"][0]["geometry"]["type"] == "LineString"
    assert np.allclose(
        doc["features"][0]["geometry"]["coordinates"],
        np.column_stack([result.samples.lon, result.samples.lat]),
        rtol=0,
        atol=0,
    )


def test_profile(sp):
    result = sp.profile(limits=1.0, kind="turn", turn_angle=1.0, family={"count": 4}, sampling=50)
    assert isinstance(result, ProfileResult) and len(result.samples) == 50
    assert result.turn["kind"] in ("large", "small") and result.family["small"].x.shape == (4,)
    assert abs(result.samples.heading[-1] - 1.0) < 1e-9 and result.end_pose[2] == pytest.approx(1.0)


def test_errors_carry_the_services_code_field_and_message(sp, service):
    with pytest.raises(SmoothpathError) as caught:
        sp.plan({**FIG13, "limits": {"max_curvature": -1}})
    e = caught.value
    assert (e.code, e.field, e.status) == ("invalid_input", "limits.max_curvature", 422)
    assert e.message.startswith("limits.max_curvature:") and e.detail and e.request_id
    with Client(service) as no_key, pytest.raises(SmoothpathError) as caught:
        no_key.plan(FIG13)
    assert (caught.value.code, caught.value.status, caught.value.field) == ("unauthorized", 401, None)
    with Client(service, api_key=KEY, timeout=1e-6) as hasty, pytest.raises(SmoothpathError) as caught:
        hasty.plan({**FIG13, "sampling": {"count": 50_000}})
    assert caught.value.code == "timeout" and caught.value.status is None
    assert sp.health() == {"status": "ok"} and sp.ready()["status"] == "ready"


def test_plan_batch_splits_at_the_cap_and_keeps_the_order(service):
    rng = np.random.default_rng(22)
    items = [
        {"start": (0.0, 0.0, 0.0), "goal": (float(x), float(y), float(h)), "limits": 1.0}
        for x, y, h in rng.uniform(-15, 15, (8, 3))
    ]
    items[5] = {**items[5], "limits": {"max_curvature": 0}}  # refused on its own
    seen = []
    with Client(service, api_key=KEY, max_batch_items=3) as sp:
        split = sp.plan_batch(items, progress=lambda done, total: seen.append((done, total)))
    with Client(service, api_key=KEY) as sp:
        whole = sp.plan_batch(items)
        alone = [sp.plan(item) for item in items[:2]]
    assert seen == [(3, 8), (6, 8), (8, 8)]  # three requests
    assert [r.index for r in split] == list(range(8))
    assert isinstance(split[5], SmoothpathError) and split[5].code == "invalid_input"
    assert split[5].field == "limits.max_curvature" and split[5].index == 5
    assert [getattr(r, "length", None) for r in split] == [getattr(r, "length", None) for r in whole]
    # a batch item's answer is its /plan answer to 1e-12 (docs/api.md)
    assert [r.length for r in split[:2]] == pytest.approx([r.length for r in alone], rel=1e-12, abs=0.0)
    assert split[0].samples is None
    with Client(service, api_key=KEY, max_batch_items=2) as sp_geo:
        geo = sp_geo.plan_batch([{k: v for k, v in GEO.items() if k != "frame"}] * 3, frame="wgs84", samples=True)
    assert [r.index for r in geo] == [0, 1, 2] and all(r.frame.name == "wgs84" for r in geo)
    assert abs(geo[2].samples.lat[-1] - 47.3712) < 1e-9


def test_a_batch_item_that_is_not_a_mapping_is_its_own_error_and_a_plan_request_must_be_one(sp):
    """Items read from a file can be anything: one that is not a mapping goes to the service as it
    is and comes back as its per-item error, the others planned; Client.plan refuses a non-mapping."""
    good = {"start": (0.0, 0.0, 0.0), "goal": (6.0, 2.0, 1.0), "limits": 1.0}
    results = sp.plan_batch([good, 5, None, [1, 2], "item", good])
    assert [type(r).__name__ for r in results] == ["PlanResult", *["SmoothpathError"] * 4, "PlanResult"]
    for r in results[1:5]:
        assert r.code == "invalid_input" and r.field == "body" and r.message == "body: Input should be a JSON object"
    assert [r.index for r in results] == list(range(6)) and results[5].length == results[0].length
    geo = sp.plan_batch([{k: v for k, v in GEO.items() if k != "frame"}, 7], frame="wgs84")
    assert geo[0].frame.name == "wgs84" and geo[1].index == 1 and geo[1].field == "body"
    for bad in (5, [good], "plan"):
        with pytest.raises(TypeError, match="a /plan request is a mapping"):
            sp.plan(bad)


def test_the_client_knows_the_servers_default_body_limit():
    from smoothpath.client import MAX_BATCH_BYTES
    from smoothpath.service.settings import Settings

    assert MAX_BATCH_BYTES == Settings().max_body_bytes


def test_plan_batch_keeps_every_request_under_the_body_limit(running_service, service):
    """Against a server whose body limit (SMOOTHPATH_MAX_BODY_BYTES) is 16 KiB, a batch of 120 items
    (about 40 kB of JSON) in one request is refused with 413; a client told the limit
    (max_batch_bytes) halves its requests until each body fits, and its answers are the one-request
    answers of a server without that limit, in order; the async client the same, several at a time.
    An item too large on its own is sent and refused by the service."""
    rng = np.random.default_rng(5)
    items = [
        {"start": (float(x0), float(y0), float(h0)), "goal": (float(x1), float(y1), float(h1)), "limits": 1.0}
        for x0, y0, h0, x1, y1, h1 in rng.uniform(-15, 15, (120, 6))
    ]
    with Client(service, api_key=KEY) as roomy:
        reference = roomy.plan_batch(items)
    limit = 16 * 1024
    with running_service({"SMOOTHPATH_API_KEYS": KEY, "SMOOTHPATH_MAX_BODY_BYTES": str(limit)}) as small:
        with Client(small.base, api_key=KEY) as unaware, pytest.raises(SmoothpathError) as caught:
            unaware.plan_batch(items)
        assert (caught.value.code, caught.value.status) == ("limit_exceeded", 413)
        sizes: list = []
        with Client(small.base, api_key=KEY, max_batch_bytes=limit) as sp:
            post = sp._post

            def counted(path, body, headers):
                sizes.append(len(body))
                return post(path, body, headers)

            sp._post = counted  # type: ignore[method-assign]
            seen: list = []
            split = sp.plan_batch(items, progress=lambda done, total: seen.append(done))
            with pytest.raises(SmoothpathError) as caught:
                sp.plan_batch([{**items[0], "note": "x" * limit}])
        assert len(sizes) >= 3 and max(sizes[:-1]) <= limit and sizes[-1] > limit
        assert seen[-1] == len(items) and seen == sorted(seen) and len(seen) == len(sizes) - 1
        assert [r.index for r in split] == list(range(len(items)))
        assert [r.length for r in split] == [r.length for r in reference] and split[7].segments == reference[7].segments
        assert (caught.value.code, caught.value.status) == ("limit_exceeded", 413)

        async def run():
            async with AsyncClient(small.base, api_key=KEY, max_batch_bytes=limit, max_batch_items=50) as a:
                return await a.plan_batch(items, concurrency=3)

        together = asyncio.run(run())
        assert [r.index for r in together] == list(range(len(items)))
        assert [r.length for r in together] == [r.length for r in reference]


def test_plan_batch_can_send_its_bodies_gzip_compressed(service):
    """compress_batches=True: every /plan/batch body goes gzip-compressed (Content-Encoding: gzip,
    its JSON within max_batch_bytes), the service inflates it, and the answers are the plain
    client's, in order; the async client the same."""
    import gzip

    import orjson

    rng = np.random.default_rng(6)
    items = [
        {"start": (float(x0), float(y0), float(h0)), "goal": (float(x1), float(y1), float(h1)), "limits": 1.0}
        for x0, y0, h0, x1, y1, h1 in rng.uniform(-15, 15, (120, 6))
    ]
    with Client(service, api_key=KEY) as plain:
        reference = plain.plan_batch(items, samples=True)
    limit = 16 * 1024
    sent: list = []
    with Client(service, api_key=KEY, max_batch_bytes=limit, compress_batches=True) as sp:
        post = sp._post

        def recorded(path, body, headers):
            sent.append((headers, body))
            return post(path, body, headers)

        sp._post = recorded  # type: ignore[method-assign]
        packed = sp.plan_batch(items, samples=True)
    assert len(sent) >= 2
    inflated = [gzip.decompress(body) for _, body in sent]
    assert all(headers["content-encoding"] == "gzip" for headers, _ in sent)
    assert all(len(body) <= limit for body in inflated)
    assert sum(map(len, (body for _, body in sent))) < sum(map(len, inflated)) / 2
    assert sum(len(orjson.loads(body)["items"]) for body in inflated) == len(items)
    assert [r.index for r in packed] == list(range(len(items)))
    assert [r.length for r in packed] == [r.length for r in reference] and packed[9].segments == reference[9].segments
    assert np.array_equal(packed[3].samples.x, reference[3].samples.x)

    async def run():
        async with AsyncClient(service, api_key=KEY, max_batch_bytes=limit, compress_batches=True) as a:
            return await a.plan_batch(items, concurrency=2)

    together = asyncio.run(run())
    assert [r.length for r in together] == [r.length for r in reference]


_SHARED: dict = {}  # the client a forked child inherits (test_a_client_shared_across_fork_...)


def _forked_plans(i: int) -> list[float]:
    """In a forked child: plan to goals of its own with the parent's client; the last x of each."""
    client = _SHARED["client"]
    return [
        client.plan(start=(0, 0, 0), goal=(5.0 + i + 0.1 * k, 3.0, 0.5), limits=1.0, sampling=3).samples.x[-1]
        for k in range(15)
    ]


def test_a_client_shared_across_fork_answers_each_process_its_own_plans(service):
    """A Client made before a fork (a process pool of the fork start method) with a connection
    kept: each child gets the answers to its own requests (sharing the parent's TCP connection,
    the children read one another's answers, or bytes that do not parse), and the parent's kept
    connection still serves it afterwards."""
    import multiprocessing

    from smoothpath.client.transport import HTTPClientTransport

    with Client(service, api_key=KEY) as sp:
        first = sp.plan(FIG13).length
        _SHARED["client"] = sp
        assert isinstance(sp._direct, HTTPClientTransport) and sp._direct._idle  # a connection kept
        (kept,) = [c for conns in sp._direct._idle.values() for c in conns]
        try:
            with multiprocessing.get_context("fork").Pool(4) as pool:
                got = pool.map(_forked_plans, range(8))
        finally:
            _SHARED.clear()
        for i, xs in enumerate(got):
            assert xs == pytest.approx([5.0 + i + 0.1 * k for k in range(15)], abs=1e-9), i
        assert sp.plan(FIG13).length == first
        assert [c for conns in sp._direct._idle.values() for c in conns] == [kept]  # the same connection


def test_results_and_errors_survive_pickle_and_copy(sp, service):
    """What a process pool sends between processes (and copy.copy, copy.deepcopy): every result type,
    with its columns in each representation, and the one exception type with all its attributes."""
    import copy
    import pickle

    def same_plan(a: PlanResult, b: PlanResult) -> None:
        assert type(b) is PlanResult and b == a and b.index == a.index and b.segments == a.segments
        if a.samples is None:
            assert b.samples is None
            return
        for name in ("s", "x", "y", "heading", "curvature", "curvature_rate", "curvature_accel", "lat", "lon"):
            x, y = getattr(a.samples, name), getattr(b.samples, name)
            assert (x is None and y is None) or np.array_equal(x, y), name
        assert np.array_equal(a.guidance.lateral_jerk, b.guidance.lateral_jerk) and b.guidance.cost == a.guidance.cost
        assert b.checks.end_position_error == a.checks.end_position_error
        assert np.array_equal(b.checks.waypoint_errors, a.checks.waypoint_errors)

    plans = [sp.plan(FIG13), sp.plan(GEO)]
    for columns in ("base64", "json"):
        with Client(service, api_key=KEY, columns=columns) as other:
            plans.append(other.plan(FIG13))
    items = [{"start": (0.0, 0.0, 0.0), "goal": (6.0, 2.0, 1.0), "limits": 1.0}] * 2
    batch = sp.plan_batch([items[0], {**items[1], "limits": {"max_curvature": 0}}], samples=True)
    plans.append(batch[0])
    _ = plans[0].samples.x  # a column already built, and one not: both come back
    for plan in plans:
        for twin in (pickle.loads(pickle.dumps(plan)), copy.copy(plan), copy.deepcopy(plan)):
            same_plan(plan, twin)
        alone = pickle.loads(pickle.dumps(plan.samples))
        assert type(alone) is type(plan.samples) and np.array_equal(alone.y, plan.samples.y)
    profile = sp.profile(limits=1.0, kind="turn", turn_angle=1.0)
    back = pickle.loads(pickle.dumps(profile))
    assert np.array_equal(back.samples.curvature, profile.samples.curvature) and back.end_pose == profile.end_pose
    with pytest.raises(SmoothpathError) as caught:
        sp.plan({**FIG13, "limits": {"max_curvature": -1}})
    for error in (caught.value, batch[1]):
        for twin in (pickle.loads(pickle.dumps(error)), copy.copy(error), copy.deepcopy(error)):
            assert type(twin) is SmoothpathError and twin == error and str(twin) == str(error)
            assert vars(twin) == vars(error)  # status, detail, request_id, retry_after, index too
    assert batch[1].index == 1 and caught.value.request_id and caught.value.detail


def test_a_closed_client_sends_nothing(service):
    """After close (the end of its with block), every call raises httpx's RuntimeError, as its GETs
    already did, instead of opening a connection nothing would close; the async client the same."""
    import socket

    body = {"start": (0.0, 0.0, 0.0), "goal": (6.0, 2.0, 1.0), "limits": 1.0}
    opened: list = []
    real = socket.create_connection

    def counting(*args, **kwargs):
        opened.append(args[0])
        return real(*args, **kwargs)

    for fast in (True, False):
        with Client(service, api_key=KEY, fast_transport=fast) as sp:
            assert sp.plan(body).length > 0
        calls = (
            lambda: sp.plan(body),
            lambda: sp.plan_geojson(body),
            lambda: sp.profile(limits=1.0),
            lambda: sp.plan_batch([body]),
            sp.health,
        )
        socket.create_connection, opened[:] = counting, []
        try:
            for call in calls:
                with pytest.raises(RuntimeError, match="closed"):
                    call()
        finally:
            socket.create_connection = real
        assert opened == [], fast

    async def run():
        async with AsyncClient(service, api_key=KEY) as sp:
            assert (await sp.plan(body)).length > 0
        for call in (sp.plan(body), sp.profile(limits=1.0), sp.plan_batch([body])):
            with pytest.raises(RuntimeError, match="closed"):
                await call

    asyncio.run(run())


def test_the_async_client(service):
    async def run():
        async with AsyncClient(service, api_key=KEY, max_batch_items=2) as sp:
            one = await sp.plan(FIG13)
            many = await sp.plan_batch(
                [FIG13, {**FIG13, "limits": 0.5}, FIG13, {**FIG13, "speed": -1}, FIG13], concurrency=3
            )
            with pytest.raises(SmoothpathError) as caught:
                await sp.profile(limits=-1.0)
            return one, many, caught.value, await sp.plan_geojson(GEO)

    one, many, error, doc = asyncio.run(run())
    assert one.word and [r.index for r in many] == [0, 1, 2, 3, 4]
    # a batch item's answer is its /plan answer to 1e-12 (docs/api.md: the batch's vectorised Newton
    # and /plan's scalar one may end a last bit apart); items of one batch shape are equal
    assert many[0].length == many[2].length == pytest.approx(one.length, rel=1e-12, abs=0.0)
    assert many[1].length > one.length
    assert isinstance(many[3], SmoothpathError) and many[3].field == "speed"
    assert error.code == "invalid_input" and error.field == "limits.max_curvature"
    assert doc["frame"]["name"] == "wgs84"


# ------------------------------------------------------------------------------ retries --
ANSWER = None


def _answer() -> bytes:
    global ANSWER
    if ANSWER is None:
        from fastapi.testclient import TestClient

        from smoothpath.service.app import create_app
        from smoothpath.service.settings import Settings

        with TestClient(create_app(Settings())) as local:
            ANSWER = local.post("/plan", json={**FIG13, "sampling": {"count": 3}}).content
    return ANSWER


def _scripted(script: list):
    """A MockTransport answering from ``script`` (status, headers, code) in turn; the requests seen."""
    seen: list[httpx.Request] = []

    def handler(request: httpx.Request) -> httpx.Response:
        seen.append(request)
        step = script[min(len(seen), len(script)) - 1]
        if isinstance(step, Exception):
            raise step
        status, headers, code = step
        if status == 200:
            return httpx.Response(200, content=_answer(), headers={"content-type": "application/json"})
        if code is None:
            return httpx.Response(status, text="<html>bad gateway</html>", headers=headers)
        return httpx.Response(
            status, json={"code": code, "message": f"{code} now", "field": None, "detail": None}, headers=headers
        )

    return httpx.MockTransport(handler), seen


def _client(script, **options):
    transport, seen = _scripted(script)
    client = Client("http://scripted", transport=transport, **options)
    sleeps: list[float] = []
    client._sleep = sleeps.append
    return client, seen, sleeps


def test_a_503_is_tried_again_after_its_retry_after():
    client, seen, sleeps = _client(
        [(503, {"Retry-After": "2"}, "busy"), (503, {"Retry-After": "1"}, "not_ready"), (200, {}, None)]
    )
    assert client.plan(FIG13).word
    assert len(seen) == 3 and sleeps == [2.0, 1.0]
    assert seen[0].content == seen[2].content  # the same request each time


def test_without_retry_after_the_backoff_grows_and_the_tries_end():
    client, seen, sleeps = _client([(503, {}, "over_budget")], retries=4, backoff=0.5, max_backoff=3.0)
    with pytest.raises(SmoothpathError) as caught:
        client.plan(FIG13)
    assert caught.value.code == "over_budget" and caught.value.status == 503
    assert len(seen) == 5 and len(sleeps) == 4
    for attempt, delay in enumerate(sleeps):  # half to all of min(3, 0.5 * 2^n)
        top = min(3.0, 0.5 * 2**attempt)
        assert 0.5 * top <= delay <= top


def test_other_errors_are_not_tried_again():
    for status, code in (
        (422, "invalid_input"),
        (503, "something_else"),
        (500, "internal_error"),
        (401, "unauthorized"),
    ):
        client, seen, sleeps = _client([(status, {}, code), (200, {}, None)])
        with pytest.raises(SmoothpathError) as caught:
            client.plan(FIG13)
        assert caught.value.code == code and len(seen) == 1 and not sleeps
    client, seen, _ = _client([(502, {}, None)])
    with pytest.raises(SmoothpathError) as caught:
        client.plan(FIG13)
    assert caught.value.code == "http_502" and caught.value.status == 502


def test_a_refused_connection_is_tried_again_then_reported():
    refused = httpx.ConnectError("connection refused")
    client, seen, sleeps = _client([refused, refused, (200, {}, None)])
    assert client.plan(FIG13).word and len(seen) == 3 and len(sleeps) == 2
    client, seen, _ = _client([refused], retries=2)
    with pytest.raises(SmoothpathError) as caught:
        client.plan(FIG13)
    assert caught.value.code == "network_error" and len(seen) == 3
    client, seen, _ = _client([httpx.ReadTimeout("slow")])
    with pytest.raises(SmoothpathError) as caught:
        client.plan(FIG13)
    assert caught.value.code == "timeout" and len(seen) == 1


def test_the_async_client_retries_the_same_way():
    seen: list = []

    async def handler(request):
        seen.append(request)
        if len(seen) == 1:
            return httpx.Response(
                503,
                json={"code": "busy", "message": "busy", "field": None, "detail": None},
                headers={"Retry-After": "3"},
            )
        return httpx.Response(200, content=_answer())

    async def run():
        client = AsyncClient("http://scripted", transport=httpx.MockTransport(handler))
        sleeps = []

        async def sleep(delay):
            sleeps.append(delay)

        client._sleep = sleep
        result = await client.plan(FIG13)
        await client.aclose()
        return result, sleeps

    result, sleeps = asyncio.run(run())
    assert result.word and sleeps == [3.0] and len(seen) == 2


def test_request_bodies_from_tuples():
    assert plan_body(start=(1, 2, 3), goal=(4, 5, 6), limits=2, waypoints=[(7, 8)], sampling=9) == {
        "start": {"x": 1.0, "y": 2.0, "heading": 3.0},
        "goal": {"x": 4.0, "y": 5.0, "heading": 6.0},
        "limits": {"max_curvature": 2.0},
        "waypoints": [{"x": 7.0, "y": 8.0}],
        "sampling": {"count": 9},
    }
    geo = plan_body(
        {"frame": "wgs84"},
        start=(47.0, 8.0, 90.0),
        goal={"lat": 47.1, "lon": 8.0, "course": 0.0},
        waypoints=[(47.05, 8.01)],
    )
    assert geo["start"] == {"lat": 47.0, "lon": 8.0, "course": 90.0} and geo["waypoints"] == [
        {"lat": 47.05, "lon": 8.01}
    ]
    assert geo["goal"] == {"lat": 47.1, "lon": 8.0, "course": 0.0}
    # a request already in the service's form is passed as it is, as a copy (the caller's dict untouched)
    request = {**FIG13, "waypoints": None}
    body = plan_body(request, sampling=None, frame=None)
    assert body == request and body is not request and body["start"] is FIG13["start"]
    body["limits"] = 2.0
    assert request["limits"] == FIG13["limits"]


def test_request_bodies_from_numpy_values(sp):
    """Poses and via points as numpy arrays, numpy numbers for the limits and the count: the same body
    as from tuples and Python numbers; numbers of another count, or what is not a list of via points,
    go to the service as they are, which names the field (never a client-side TypeError)."""
    from_tuples = plan_body(start=(1, 2, 3), goal=(4, 5, 6), limits=2, waypoints=[(7, 8), (9, 1)], sampling=9)
    from_numpy = plan_body(
        start=np.array([1.0, 2.0, 3.0]),
        goal=(np.int64(4), np.float32(5.0), np.float64(6.0)),
        limits=np.int64(2),
        waypoints=np.array([[7.0, 8.0], [9.0, 1.0]]),
        sampling=np.int32(9),
    )
    assert from_numpy == from_tuples and type(from_numpy["sampling"]["count"]) is int
    assert plan_body(limits=np.float64(0.5))["limits"] == {"max_curvature": 0.5}
    assert plan_body(limits=True)["limits"] is True and plan_body(sampling=np.True_)["sampling"] is np.True_
    geo = plan_body(frame="wgs84", start=np.array([47.0, 8.0, 90.0]), waypoints=np.array([[47.05, 8.01]]))
    assert geo["start"] == {"lat": 47.0, "lon": 8.0, "course": 90.0} and geo["waypoints"] == [
        {"lat": 47.05, "lon": 8.01}
    ]
    assert plan_body(waypoints=(p for p in [(7, 8), (9, 1)]))["waypoints"] == from_tuples["waypoints"]  # a generator
    assert plan_body(waypoints=iter(np.array([[7.0, 8.0], [9.0, 1.0]])))["waypoints"] == from_tuples["waypoints"]
    assert plan_body(start=(1, 2))["start"] == (1, 2) and plan_body(start=(1, 2, 3, 4))["start"] == (1, 2, 3, 4)
    assert plan_body(waypoints=5)["waypoints"] == 5 and plan_body(start=(0, 0, "east"))["start"] == (0, 0, "east")
    numpy_plan = sp.plan(
        start=np.zeros(3), goal=np.array([6.0, 2.0, 1.0]), limits=np.float64(1.0), sampling=np.int64(20)
    )
    plain = sp.plan(start=(0, 0, 0), goal=(6.0, 2.0, 1.0), limits=1.0, sampling=20)
    assert numpy_plan.length == plain.length and np.array_equal(numpy_plan.samples.x, plain.samples.x)
    for fields, field in (
        ({"start": (0.0, 0.0, 0.0, 1.0)}, "start"),
        ({"start": np.zeros(2)}, "start"),
        ({"waypoints": 5}, "waypoints"),
        ({"waypoints": [(1.0, 2.0, 3.0)]}, "waypoints.0"),
        ({"goal": (6.0, 2.0, None)}, "goal"),
    ):
        with pytest.raises(SmoothpathError) as caught:
            sp.plan({"start": (0, 0, 0), "goal": (6.0, 2.0, 1.0), "limits": 1.0, **fields})
        assert caught.value.code == "invalid_input" and caught.value.field == field, caught.value


def test_plan_results_are_read_only_lazy_and_count_base64_rows_exactly():
    """PlanResult builds its members on first access from its answer; it is read-only, equal by its
    answer, refuses an answer without a plan's members; the row count of base64 columns (every
    padding: 1 to 9 rows) is the decoded column's."""
    from dataclasses import FrozenInstanceError

    from fastapi.testclient import TestClient

    from smoothpath.client.results import plan_result
    from smoothpath.service.app import create_app
    from smoothpath.service.base64_columns import MEDIA_TYPE
    from smoothpath.service.settings import Settings

    with TestClient(create_app(Settings())) as local:
        for count in range(1, 10):
            body = {**FIG13, "sampling": {"count": count}}
            packed = plan_result(local.post("/plan", json=body, headers={"Accept": MEDIA_TYPE}).json())
            plain = plan_result(local.post("/plan", json=body).json())
            assert len(packed.samples) == len(plain.samples) == count == packed.samples.x.size
            assert len(packed.guidance) == count
            assert np.array_equal(packed.samples.heading, plain.samples.heading)
    result = plain
    assert result.samples is result.samples and result.segments is result.segments  # built once, kept
    assert result.segments == tuple(result.segments) and result.checks.within_limits
    assert result.index is None and result.frame is None and result.word in repr(result)
    with pytest.raises(FrozenInstanceError):
        result.length = 1.0  # type: ignore[misc]
    assert result == plan_result(dict(result.raw)) and result != plan_result({**result.raw, "length": 0.5})
    with pytest.raises(KeyError, match="checks"):
        plan_result({k: v for k, v in result.raw.items() if k != "checks"})
