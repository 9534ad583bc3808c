"""`python -m smoothpath.service` really serves: start it on a free loopback port (tests/conftest.py), talk to it,
stop it."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from pathlib import Path


def _get(url: str) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(url, timeout=5) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_python_m_service_serves_on_the_configured_port(running_service) -> None:
    with running_service() as service:
        base = service.base
        status, body = _get(f"{base}/ready")
        assert status == 200 and body["status"] == "ready"
        assert _get(f"{base}/health") == (200, {"status": "ok"})

        request = urllib.request.Request(
            f"{base}/profile",
            data=json.dumps({"limits": {"max_curvature": 1.0}, "sampling": {"count": 3}}).encode(),
            headers={"Content-Type": "application/json"},
            method="POST",
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            assert response.status == 200
            answer = json.loads(response.read())
            # a Date (RFC 9110 asks it of an origin server), but no Server header naming the software
            assert response.headers["date"] and response.headers.get("server") is None
        assert len(answer["samples"]["s"]) == 3
        # uvicorn's C parser and libuv loop (dependencies of the project), not h11 and asyncio: with one
        # worker the server process itself serves, and has their extension modules mapped
        maps = Path(f"/proc/{service.process.pid}/maps")
        if maps.exists():
            mapped = maps.read_text()
            assert "httptools" in mapped and "uvloop" in mapped, "the server runs without httptools/uvloop"


def test_a_large_batch_answer_is_sent_chunked_over_real_http(running_service) -> None:
    """A list answer larger than one piece (stream_piece_kb, by default 2 MiB) goes out with chunked
    transfer encoding through uvicorn, whole and in order, gzip-encoded too when asked, and for a
    gzip-compressed body too; to an HTTP/1.0 client in one piece with its Content-Length."""
    import gzip
    import http.client
    import math
    import random
    import socket

    from smoothpath.service.settings import Settings

    rng = random.Random(3)
    n = 1500
    items = [
        {
            "start": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            "goal": {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)},
            "limits": {"max_curvature": 1.0},
        }
        for _ in range(n)
    ]
    body = json.dumps({"items": items}).encode()
    with running_service() as service:
        port = int(service.base.rsplit(":", 1)[1])
        answers = {}
        for encoding in ("identity", "gzip"):
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
            conn.request(
                "POST",
                "/plan/batch",
                body,
                {"Content-Type": "application/json", "Accept-Encoding": encoding},
            )
            response = conn.getresponse()
            assert response.status == 200
            assert response.getheader("Transfer-Encoding") == "chunked" and response.getheader("Content-Length") is None
            content = response.read()  # http.client joins the chunks
            conn.close()
            if encoding == "gzip":
                assert response.getheader("Content-Encoding") == "gzip"
                content = gzip.decompress(content)
            else:
                assert len(content) > Settings().stream_piece_kb * 1024
            answers[encoding] = json.loads(content)
        for answer in answers.values():
            assert answer["count"] == n and answer["errors"] == 0
            assert [r["index"] for r in answer["results"]] == list(range(n))
        assert [r["length"] for r in answers["gzip"]["results"]] == [
            r["length"] for r in answers["identity"]["results"]
        ]
        # the body sent gzip-compressed (a fifth of its bytes): inflated by the service, the same answer
        packed = gzip.compress(body)
        assert len(packed) < len(body) / 3
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
        conn.request("POST", "/plan/batch", packed, {"Content-Type": "application/json", "Content-Encoding": "gzip"})
        response = conn.getresponse()
        assert response.status == 200
        inflated = json.loads(response.read())
        conn.close()
        assert [r["length"] for r in inflated["results"]] == [r["length"] for r in answers["identity"]["results"]]
        # an HTTP/1.0 client (nginx's default proxy_http_version) cannot read chunks: one piece, with its length
        with socket.create_connection(("127.0.0.1", port), timeout=60) as sock:
            sock.sendall(
                b"POST /plan/batch HTTP/1.0\r\nContent-Type: application/json\r\nContent-Length: "
                + str(len(body)).encode()
                + b"\r\n\r\n"
                + body
            )
            raw = b""
            while chunk := sock.recv(1 << 20):
                raw += chunk
        head, _, content = raw.partition(b"\r\n\r\n")
        fields = dict(line.split(": ", 1) for line in head.decode("latin-1").lower().split("\r\n")[1:])
        assert "transfer-encoding" not in fields and int(fields["content-length"]) == len(content)
        answer = json.loads(content)
        assert [r["length"] for r in answer["results"]] == [r["length"] for r in answers["identity"]["results"]]
