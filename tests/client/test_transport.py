"""smoothpath.client.transport.HTTPClientTransport (a socket and httptools' parser, also behind httpx's
transport interface) against scripted loopback servers (framing: Content-Length, chunked, to the end of the
connection, 1xx; answers in pieces; keep-alive, one send per request, and a connection the server closed),
and against the real one through Client (the same answers as over httpx's own transport)."""

from __future__ import annotations

import socket
import threading

import httpx
import numpy as np
import pytest

from smoothpath.client import Client, SmoothpathError
from smoothpath.client import transport as transport_module
from smoothpath.client.transport import HTTPClientTransport, usable_for


class Scripted:
    """A loopback server answering each request it reads with the next raw answer of ``answers``;
    ``close_after`` answers on a connection, it closes it (0: keep it open)."""

    def __init__(self, answers: list[bytes], close_after: int = 0) -> None:
        self.answers = list(answers)
        self.close_after = close_after
        self.requests: list[bytes] = []
        self.connections = 0
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(10)
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}"
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while self.answers:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.connections += 1
            with conn:
                conn.settimeout(10)
                served = 0
                data = b""
                while self.answers:
                    while b"\r\n\r\n" not in data:
                        chunk = conn.recv(65536)
                        if not chunk:
                            break
                        data += chunk
                    if b"\r\n\r\n" not in data:
                        break
                    head, _, data = data.partition(b"\r\n\r\n")
                    length = 0
                    for line in head.split(b"\r\n"):
                        if line.lower().startswith(b"content-length:"):
                            length = int(line.split(b":")[1])
                    while len(data) < length:
                        data += conn.recv(65536)
                    self.requests.append(head + b"\r\n\r\n" + data[:length])
                    data = data[length:]
                    conn.sendall(self.answers.pop(0))
                    served += 1
                    if self.close_after and served >= self.close_after:
                        break

    def stop(self) -> None:
        self.sock.close()
        self.thread.join(5)


def _ok(body: bytes = b'{"a": 1}', extra: bytes = b"") -> bytes:
    return (
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: "
        + str(len(body)).encode()
        + b"\r\n"
        + extra
        + b"\r\n"
        + body
    )


def _client(server: Scripted) -> httpx.Client:
    return httpx.Client(base_url=server.url, transport=HTTPClientTransport(), timeout=5)


def test_content_length_answers_on_one_kept_connection():
    server = Scripted([_ok(b'{"n": 1}'), _ok(b'{"n": 2}'), _ok(b'{"n": 3}')])
    with _client(server) as http:
        got = [
            http.post("/plan", content=b'{"x": 1}', headers={"content-type": "application/json"}).json()
            for _ in range(3)
        ]
    server.stop()
    assert got == [{"n": 1}, {"n": 2}, {"n": 3}] and server.connections == 1
    first = server.requests[0]
    assert first.startswith(b"POST /plan HTTP/1.1\r\n") and first.endswith(b'\r\n\r\n{"x": 1}')
    assert b"content-length: 8" in first.lower() and b"host: 127.0.0.1:" in first.lower()


def test_a_request_leaves_in_one_system_call(monkeypatch):
    """The head and the body of a request are written by one send (one packet for a small request,
    the server reads it as one event): joined when small, as two buffers of one sendmsg when large
    (the body not copied)."""
    import smoothpath.client.transport as transport

    calls = []

    class Recorder:
        def __init__(self, sock):
            self._sock = sock

        def __getattr__(self, name):
            return getattr(self._sock, name)

        def sendall(self, data):
            calls.append(("sendall", [bytes(data)]))
            return self._sock.sendall(data)

        def sendmsg(self, buffers):
            buffers = [bytes(b) for b in buffers]
            calls.append(("sendmsg", buffers))
            return self._sock.sendmsg(buffers)

    create = socket.create_connection
    monkeypatch.setattr(transport.socket, "create_connection", lambda *a, **k: Recorder(create(*a, **k)))
    server = Scripted([_ok(), _ok()])
    small, large = b'{"start": {"x": 0}}' * 20, b'{"start": {"x": 0}}' * 20_000
    with _client(server) as http_client:
        for body in (small, large):
            assert http_client.post("/plan", content=body).json() == {"a": 1}
    server.stop()
    assert [c[0] for c in calls] == ["sendall", "sendmsg"]
    (one,) = calls[0][1]
    assert one.startswith(b"POST /plan HTTP/1.1\r\n") and one.endswith(b"\r\n\r\n" + small)
    head, body = calls[1][1]
    assert head.startswith(b"POST /plan HTTP/1.1\r\n") and head.endswith(b"\r\n\r\n") and body == large
    assert f"content-length: {len(large)}".encode() in head.lower()
    assert server.requests[1].endswith(large) and server.connections == 1


def test_answers_in_small_pieces_and_large_answers():
    """An answer read as the socket gives it, in pieces of a few bytes or of megabytes, both framings."""
    import time

    import smoothpath.client.transport as transport

    big = b'{"x": "' + b"y" * 3_000_000 + b'"}'
    chunked = (
        b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n"
        + b"".join(
            f"{len(big[i : i + 70000]):x}\r\n".encode() + big[i : i + 70000] + b"\r\n"
            for i in range(0, len(big), 70000)
        )
        + b"0\r\n\r\n"
    )
    for raw, expect in (
        (_ok(b'{"n": 12345}', b"X-Request-Id: r1\r\n"), b'{"n": 12345}'),
        (_ok(big), big),
        (chunked, big),
    ):
        ours, theirs = socket.socketpair()
        conn = transport._Connection.__new__(transport._Connection)
        conn.sock, conn.reusable, conn.timeout, conn.reader, conn.limits = ours, True, None, None, [None, None]

        def dribble(raw=raw, theirs=theirs):
            step = 3 if len(raw) < 1000 else 1 << 20
            for i in range(0, len(raw), step):
                theirs.sendall(raw[i : i + step])
                if step == 3:
                    time.sleep(0.001)

        writer = threading.Thread(target=dribble)
        writer.start()
        answer = conn.receive(5.0, reused=False)
        writer.join()
        ours.close()
        theirs.close()
        assert answer.status_code == 200 and answer.content == expect and conn.reusable
        if expect != big:
            assert answer.headers.get("x-request-id") == "r1" and answer.headers["X-REQUEST-ID"] == "r1"
            assert answer.reason_phrase == "OK" and dict(answer.headers)["content-length"] == "12"


def test_a_connection_the_server_closed_is_replaced_and_the_request_sent_again():
    server = Scripted([_ok(b'{"n": 1}'), _ok(b'{"n": 2}')], close_after=1)  # a keep-alive time-out
    with _client(server) as http:
        assert http.post("/plan", content=b"{}").json() == {"n": 1}
        assert http.post("/plan", content=b"{}").json() == {"n": 2}
    server.stop()
    assert server.connections == 2 and len(server.requests) == 2


#: A chunked answer (with a chunk extension and a trailer), a 1xx then the answer, and an answer
#: ended by the connection: {"a": [1, 2]}, {"b": 2}, {"c": 3}.
CHUNKED = (
    b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n"
    b'4\r\n{"a"\r\n5;ext=1\r\n: [1,\r\n3\r\n 2]\r\n1\r\n}\r\n0\r\nX-Trailer: t\r\n\r\n'
)
INTERIM = b"HTTP/1.1 100 Continue\r\n\r\n" + _ok(b'{"b": 2}')
UNFRAMED = b'HTTP/1.1 200 OK\r\nConnection: close\r\n\r\n{"c": 3}'


def test_chunked_interim_and_unframed_answers():
    server = Scripted([CHUNKED, INTERIM, UNFRAMED])
    with _client(server) as http:
        assert http.post("/x", content=b"{}").json() == {"a": [1, 2]}
        assert http.post("/x", content=b"{}").json() == {"b": 2}
        response = http.post("/x", content=b"{}")
        assert response.json() == {"c": 3} and response.status_code == 200
    server.stop()
    assert server.connections == 1


def test_an_answer_to_head_has_no_body_whatever_its_content_length():
    server = Scripted([b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\n", _ok(b'{"n": 2}')])
    with _client(server) as http:
        head = http.head("/health")
        assert head.status_code == 200 and head.content == b"" and head.headers["content-length"] == "5"
        assert http.post("/plan", content=b"{}").json() == {"n": 2}
    server.stop()
    assert server.requests[0].startswith(b"HEAD /health HTTP/1.1\r\n")
    assert b"content-length" not in server.requests[0].lower()


def test_errors_are_httpx_errors():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]  # nothing listens there once closed
    with httpx.Client(transport=HTTPClientTransport(), timeout=2) as http:
        with pytest.raises(httpx.ConnectError):
            http.post(f"http://127.0.0.1:{port}/plan", content=b"{}")
    silent = Scripted([])  # listens, never accepts: the request waits unanswered
    with httpx.Client(transport=HTTPClientTransport(), timeout=0.3) as http, pytest.raises(httpx.ReadTimeout):
        http.post(silent.url + "/plan", content=b"{}")
    silent.stop()
    garbage = Scripted([b"SMTP ready\r\n\r\n"])
    with _client(garbage) as http, pytest.raises(httpx.RemoteProtocolError):
        http.post("/plan", content=b"{}")
    garbage.stop()
    with pytest.raises(httpx.UnsupportedProtocol):
        HTTPClientTransport().handle_request(httpx.Request("GET", "https://127.0.0.1/"))


def test_the_transport_is_used_only_for_plain_http_without_a_proxy(monkeypatch):
    assert usable_for("http://127.0.0.1:8000") and not usable_for("https://example.invalid")
    monkeypatch.setenv("HTTP_PROXY", "http://proxy.invalid:3128")
    monkeypatch.setenv("NO_PROXY", "")
    assert not usable_for("http://planner.invalid:8000")
    assert usable_for("http://planner.invalid:8000", trust_env=False)


def test_against_the_real_server_both_transports_agree(running_service):
    from test_client import FIG13, GEO, KEY  # noqa: PLC0415 - the contract tests' requests

    with running_service({"SMOOTHPATH_API_KEYS": KEY}) as service:
        with (
            Client(service.base, api_key=KEY) as fast,
            Client(service.base, api_key=KEY, fast_transport=False) as plain,
        ):
            assert isinstance(fast._transport, HTTPClientTransport)
            assert not isinstance(plain._transport, HTTPClientTransport)
            for body in (FIG13, GEO):
                a, b = fast.plan(body), plain.plan(body)
                assert a.word == b.word and np.array_equal(a.samples.x, b.samples.x)
                assert np.array_equal(
                    a.samples.course if a.samples.course is not None else [],
                    b.samples.course if b.samples.course is not None else [],
                )
            for client in (fast, plain):
                with pytest.raises(SmoothpathError) as caught:
                    client.plan({**FIG13, "limits": {"max_curvature": "one"}})
                assert caught.value.field == "limits.max_curvature" and caught.value.status == 422
            assert fast.health() == plain.health() == {"status": "ok"}
            many = fast.plan_batch([FIG13] * 50)
            assert len(many) == 50 and len({r.length for r in many}) == 1


def test_batch_answers_are_asked_gzipped_and_inflated():
    """Client.plan_batch sends Accept-Encoding: gzip (the service gzips answers of 64 KiB or more)
    and reads a gzip answer inflated; one that does not inflate is a bad_response."""
    import gzip
    import json

    one = json.loads(_answer_body())
    packed = gzip.compress(json.dumps({"results": [{**one, "index": 0}, {**one, "index": 1}], "errors": 0}).encode())
    good = (
        b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Encoding: gzip\r\nContent-Length: "
        + str(len(packed)).encode()
        + b"\r\n\r\n"
        + packed
    )
    bad = b"HTTP/1.1 200 OK\r\nContent-Encoding: gzip\r\nContent-Length: 4\r\n\r\nnope"
    server = Scripted([good, bad])
    with Client(server.url, retries=0) as sp:
        results = sp.plan_batch([{"start": (0, 0, 0), "goal": (5, 0, 0), "limits": 1.0}] * 2)
        assert [r.length for r in results] == [one["length"]] * 2
        with pytest.raises(SmoothpathError) as caught:
            sp.plan_batch([{"start": (0, 0, 0), "goal": (5, 0, 0), "limits": 1.0}])
    server.stop()
    assert caught.value.code == "bad_response"
    assert b"accept-encoding: gzip" in server.requests[0].lower()


def _answer_body() -> bytes:
    from test_client import _answer  # noqa: PLC0415 - a real /plan answer (3 samples)

    return _answer()


@pytest.mark.parametrize(
    "raw",
    [
        [],
        [(b"Content-Type", b"application/json")],
        [(b"Content-Encoding", b"gzip")],
        [(b"content-encoding", b" GZIP ")],
        [(b"CONTENT-ENCODING", b"gzip"), (b"Content-Encoding", b"br")],
        [(b"X-Other", b"1"), (b"Content-encoding", b"identity"), (b"content-Encoding", b"gzip")],
    ],
)
def test_an_answers_content_encoding_is_read_from_the_raw_pairs_as_httpx_reads_it(raw):
    from smoothpath.client.transport import Headers

    headers = Headers(list(raw))
    assert headers.joined(b"content-encoding") == httpx.Headers(raw).get("content-encoding")
    for name in ("content-type", "x-other", "content-encoding"):  # the names read after the first
        assert headers.joined(name.encode()) == httpx.Headers(raw).get(name), name
    assert headers._index is None  # no index built for the check every answer goes through
    assert headers.get("content-encoding") == httpx.Headers(raw).get("content-encoding")


def test_a_plain_answer_is_not_given_a_header_index():
    from smoothpath.client.transport import Answer, Headers, decode_content

    answer = Answer(200, Headers([(b"Content-Type", b"application/json"), (b"Content-Length", b"2")]), b"{}")
    assert decode_content(answer) is answer and answer.headers._index is None


def test_read_and_write_time_outs_end_a_call_at_their_time():
    import time as clock

    silent = Scripted([])  # listens, never reads nor answers
    try:
        for timeout in (0.2, 0.5):
            with httpx.Client(transport=HTTPClientTransport(), timeout=timeout) as http:
                t0 = clock.perf_counter()
                with pytest.raises(httpx.ReadTimeout):
                    http.post(silent.url + "/plan", content=b"{}")
                assert timeout * 0.9 <= clock.perf_counter() - t0 <= timeout + 1.0
        big = b"x" * (64 << 20)  # more than the socket buffers hold: the write waits for a reader
        with httpx.Client(transport=HTTPClientTransport(), timeout=httpx.Timeout(5, write=0.3)) as http:
            t0 = clock.perf_counter()
            with pytest.raises(httpx.WriteTimeout):
                http.post(silent.url + "/plan", content=big)
            assert clock.perf_counter() - t0 <= 5.0
    finally:
        silent.stop()


def test_a_kept_connection_takes_each_calls_own_time_out():
    server = Scripted([_ok(b"{}"), _ok(b"{}")])
    transport = HTTPClientTransport()
    try:
        with httpx.Client(transport=transport, timeout=None) as http:
            assert http.post(server.url + "/plan", content=b"{}").status_code == 200
            assert http.post(server.url + "/plan", content=b"{}", timeout=3.0).status_code == 200
            (conn,) = next(iter(transport._idle.values()))  # one connection, kept
            if transport_module.KERNEL_TIMEOUTS:  # blocking, with the kernel's limits of the last call
                assert conn.sock.gettimeout() is None and conn.limits == [3.0, 3.0]
            else:
                assert conn.sock.gettimeout() == 3.0
    finally:
        server.stop()


@pytest.mark.parametrize("piece", [None, 1, 7])
def test_interim_answers_leave_nothing_of_theirs_in_the_answer(piece):
    """Two 1xx answers (one with headers and a reason of its own) before the answer, read whole or
    in pieces of ``piece`` bytes: the answer has the final status, reason, headers and body only,
    and the connection stays usable."""
    from smoothpath.client.transport import _Reader

    interim = b"HTTP/1.1 100 Continue\r\n\r\nHTTP/1.1 103 Early Hints\r\nLink: </style.css>; rel=preload\r\n\r\n"
    data = interim + _ok(b'{"b": 2}')
    reader = _Reader()
    chunks = [data] if piece is None else [data[i : i + piece] for i in range(0, len(data), piece)]
    done = [reader.take(c, False) for c in chunks]
    assert done[-1] and not any(done[:-1])
    answer = reader.answer()
    assert answer.status_code == 200 and answer.reason_phrase == "OK" and answer.content == b'{"b": 2}'
    assert answer.headers.raw == [(b"Content-Type", b"application/json"), (b"Content-Length", b"8")]
    assert reader.keep_alive


@pytest.mark.parametrize(
    "base, host",
    [
        ("http://[::1]:8124", b"[::1]:8124"),  # an IPv6 literal in brackets (RFC 3986 authority)
        ("http://bücher.example:81", b"xn--bcher-kva.example:81"),  # an IDNA name as its ASCII form
        ("http://127.0.0.1:8000/prefix", b"127.0.0.1:8000"),
        ("http://api.example", b"api.example"),  # the default port is not written
    ],
)
def test_the_host_field_of_a_request_is_its_urls_authority(base, host):
    """The Host field the client writes is the URL's authority as httpx writes it: a strict proxy
    answers 400 to "Host: ::1:8124" or to a name that is not ASCII."""
    from smoothpath.client import Client

    with Client(base, retries=0) as client:
        _, _, head = client._policy.wire("/plan", client._policy.plan_headers)
        assert head.split(b"\r\n")[1] == b"Host: " + host, head
        assert head.startswith(b"POST " + httpx.URL(base + "/plan").raw_path + b" HTTP/1.1\r\n")
        request = httpx.Request("POST", base + "/plan", content=b"{}")
        assert request.headers["host"].encode() == host  # httpx's own, for the requests through it


def test_a_redirect_is_an_error_naming_where_it_points():
    """A proxy's 3xx (http to https, say) is raised as http_<status> with its Location, for plan,
    plan_batch and the GETs, sync and async: not followed, and not 'the answer is not JSON'."""
    import asyncio

    from smoothpath.client import AsyncClient

    moved = b"HTTP/1.1 308 Permanent Redirect\r\nLocation: https://planner.example/plan\r\nContent-Length: 0\r\n\r\n"
    server = Scripted([moved] * 6)
    item = {"start": (0, 0, 0), "goal": (1, 1, 0), "limits": 1}

    def check(caught: pytest.ExceptionInfo) -> None:
        error = caught.value
        assert (error.code, error.status) == ("http_308", 308)
        assert "https://planner.example/plan" in error.message and "base_url" in error.message

    with Client(server.url, retries=0) as client:
        for call in (lambda: client.plan(item), lambda: client.plan_batch([item]), client.health):
            with pytest.raises(SmoothpathError) as caught:
                call()
            check(caught)

    async def go() -> None:
        async with AsyncClient(server.url, retries=0) as client:
            for call in (lambda: client.plan(item), lambda: client.plan_batch([item]), client.health):
                with pytest.raises(SmoothpathError) as caught:
                    await call()
                check(caught)

    asyncio.run(go())
    server.stop()
