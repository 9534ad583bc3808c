"""smoothpath.client.async_transport.AsyncHTTPClientTransport (asyncio streams and httptools' parser, also
behind httpx's asynchronous transport interface) against the scripted loopback servers of test_transport
(framing, keep-alive, one retry on a connection the server closed, HEAD, errors), and AsyncClient over it
against the real server (the same answers as over httpx's own transport)."""

from __future__ import annotations

import asyncio
import socket

import httpx
import numpy as np
import pytest
from test_transport import CHUNKED, INTERIM, UNFRAMED, Scripted, _ok

from smoothpath.client import AsyncClient, SmoothpathError
from smoothpath.client.async_transport import AsyncHTTPClientTransport


def _run(coro):
    return asyncio.run(coro)


def _client(server: Scripted, timeout: float = 5) -> httpx.AsyncClient:
    return httpx.AsyncClient(base_url=server.url, transport=AsyncHTTPClientTransport(), timeout=timeout)


def test_content_length_answers_on_one_kept_connection_and_large_bodies():
    large = b'{"start": {"x": 0}}' * 20_000
    server = Scripted([_ok(b'{"n": 1}'), _ok(b'{"n": 2}'), _ok(b'{"n": 3}')])

    async def go():
        async with _client(server) as http:
            got = [(await http.post("/plan", content=b'{"x": 1}')).json() for _ in range(2)]
            got.append((await http.post("/plan", content=large)).json())
            return got

    assert _run(go()) == [{"n": 1}, {"n": 2}, {"n": 3}]
    server.stop()
    assert server.connections == 1 and server.requests[2].endswith(large)
    first = server.requests[0]
    assert first.startswith(b"POST /plan HTTP/1.1\r\n") and first.endswith(b'\r\n\r\n{"x": 1}')
    assert b"content-length: 8" in first.lower() and b"host: 127.0.0.1:" in first.lower()


def test_chunked_interim_unframed_and_head_answers():
    server = Scripted([CHUNKED, INTERIM, UNFRAMED])

    async def go():
        async with _client(server) as http:
            a = (await http.post("/x", content=b"{}")).json()
            b = (await http.post("/x", content=b"{}")).json()
            c = await http.post("/x", content=b"{}")
            return a, b, c

    a, b, c = _run(go())
    server.stop()
    assert a == {"a": [1, 2]} and b == {"b": 2} and c.json() == {"c": 3} and server.connections == 1
    head_server = Scripted([b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\n", _ok(b'{"n": 2}')])

    async def heads():
        async with _client(head_server) as http:
            head = await http.head("/health")
            return head, (await http.post("/plan", content=b"{}")).json()

    head, after = _run(heads())
    head_server.stop()
    assert head.status_code == 200 and head.content == b"" and after == {"n": 2}


def test_a_connection_the_server_closed_is_replaced_and_the_request_sent_again():
    server = Scripted([_ok(b'{"n": 1}'), _ok(b'{"n": 2}')], close_after=1)

    async def go():
        async with _client(server) as http:
            first = (await http.post("/plan", content=b"{}")).json()
            await asyncio.sleep(0.05)  # the server's close reaches the kept connection
            return first, (await http.post("/plan", content=b"{}")).json()

    assert _run(go()) == ({"n": 1}, {"n": 2})
    server.stop()
    assert server.connections == 2 and len(server.requests) == 2


def test_one_event_loop_after_another_each_on_its_own_connection():
    """A transport used by one asyncio.run after another (each its own loop, the last one closed)
    does not reuse the earlier loop's kept connection: it shuts it down (the server, which serves
    one connection at a time, sees it end and accepts the next) and opens one in the running loop."""
    from smoothpath.client.transport import request_head

    server = Scripted([_ok(b'{"n": 1}'), _ok(b'{"n": 2}'), _ok(b'{"n": 3}')])
    transport = AsyncHTTPClientTransport()
    host, port = "127.0.0.1", int(server.url.rsplit(":", 1)[1])
    head = request_head("POST", "/plan", f"{host}:{port}", {"content-type": "application/json"})

    async def one() -> bytes:
        answer = await transport.exchange(host, port, head, b"{}", (5, 5, 5))
        return answer.content

    assert [_run(one()) for _ in range(3)] == [b'{"n": 1}', b'{"n": 2}', b'{"n": 3}']
    _run(transport.aclose())
    server.stop()
    assert server.connections == 3 and len(server.requests) == 3


def test_errors_are_httpx_errors():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    silent = Scripted([])  # listens, never answers
    garbage = Scripted([b"SMTP ready\r\n\r\n"])

    async def go():
        async with httpx.AsyncClient(transport=AsyncHTTPClientTransport(), timeout=2) as http:
            with pytest.raises(httpx.ConnectError):
                await http.post(f"http://127.0.0.1:{port}/plan", content=b"{}")
        async with _client(silent, timeout=0.3) as http:
            with pytest.raises(httpx.ReadTimeout):
                await http.post("/plan", content=b"{}")
        async with _client(garbage) as http:
            with pytest.raises(httpx.RemoteProtocolError):
                await http.post("/plan", content=b"{}")
        with pytest.raises(httpx.UnsupportedProtocol):
            await AsyncHTTPClientTransport().handle_async_request(httpx.Request("GET", "https://127.0.0.1/"))

    _run(go())
    silent.stop()
    garbage.stop()


def test_async_client_over_both_transports_agrees(running_service):
    from test_client import FIG13, GEO, KEY  # noqa: PLC0415 - the contract tests' requests

    async def go(base: str):
        async with (
            AsyncClient(base, api_key=KEY) as fast,
            AsyncClient(base, api_key=KEY, fast_transport=False) as plain,
        ):
            assert isinstance(fast._transport, AsyncHTTPClientTransport)
            assert not isinstance(plain._transport, AsyncHTTPClientTransport)
            for body in (FIG13, GEO):
                a, b = await fast.plan(body), await plain.plan(body)
                assert a.word == b.word and np.array_equal(a.samples.x, b.samples.x)
            for client in (fast, plain):
                with pytest.raises(SmoothpathError) as caught:
                    await client.plan({**FIG13, "limits": {"max_curvature": "one"}})
                assert caught.value.field == "limits.max_curvature" and caught.value.status == 422
            assert await fast.health() == await plain.health() == {"status": "ok"}
            many = await fast.plan_batch([FIG13] * 30, concurrency=3)
            assert len(many) == 30 and len({r.length for r in many}) == 1

    with running_service({"SMOOTHPATH_API_KEYS": KEY}) as service:
        _run(go(service.base))


def test_an_async_client_serves_one_asyncio_run_after_another(running_service):
    """A script (or a notebook) that calls asyncio.run for each step with one AsyncClient: every
    step is answered (the client's kept connection of the step before belongs to a closed loop)."""
    from test_client import FIG13  # noqa: PLC0415 - the contract tests' request

    with running_service() as service:
        client = AsyncClient(service.base)

        async def step() -> tuple[float, dict]:
            return (await client.plan(FIG13)).length, await client.health()

        answers = [_run(step()) for _ in range(3)]
        _run(client.aclose())
    assert answers[0][1] == {"status": "ok"} and answers.count(answers[0]) == 3


def test_a_forked_child_forgets_the_kept_connections_of_its_parent():
    """Both transports register for os.register_at_fork: in a child the connections kept by the
    parent are gone (it would share their TCP streams), in the parent they stay."""
    import collections
    import os

    from smoothpath.client.transport import HTTPClientTransport, request_head

    server = Scripted([_ok(b'{"n": 1}')])
    host, port = "127.0.0.1", int(server.url.rsplit(":", 1)[1])
    head = request_head("POST", "/plan", f"{host}:{port}", {"content-type": "application/json"})
    keeper = AsyncHTTPClientTransport()
    assert _run(keeper.exchange(host, port, head, b"{}", (5, 5, 5))).content == b'{"n": 1}'
    plain = HTTPClientTransport()
    plain._idle[("example", 1)] = collections.deque()  # a pool of its own
    assert keeper._idle[(host, port)]
    pid = os.fork()
    if pid == 0:  # the child: exit status 0 when both transports hold nothing
        os._exit(0 if not keeper._idle and not plain._idle else 1)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert keeper._idle[(host, port)]  # the parent keeps its connection
    _run(keeper.aclose())
    server.stop()
