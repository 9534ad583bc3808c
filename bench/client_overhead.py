"""The Python client's overhead on POST /plan with 200 samples, against the raw server time, per transport.

A real server (``python -m smoothpath.service``, one worker, bench/server_process.py) on a free
loopback port answers the same /plan requests (the default 200 samples) to:

* ``raw``: a minimal blocking HTTP/1.1 keep-alive client on a socket: the request's bytes written
  (the body serialised beforehand), the status line, headers and Content-Length body read, nothing
  parsed: the server's time as a client sees it, request sent to last byte received;
* ``client``: ``smoothpath.client.Client.plan`` as it comes (its HTTPClientTransport, the standard
  library's http.client; the JSON parsed, the typed result built), from the request's dict to the result;
* ``client_httpx_transport``: the same with ``fast_transport=False`` (httpx's own transport: httpcore, h11);
* ``client_urllib3``: the same over urllib3's HTTPConnectionPool behind httpx's transport interface
  (:class:`Urllib3Transport` below, the least per-request work it allows);
* ``client_httpcore``: the same over httpcore's ConnectionPool used directly (:class:`HttpcoreTransport`);
* ``httpx``: httpx.Client posting the same bytes, the answer parsed with orjson.

Interleaved (each repeat sends every query to each way, in a rotating order), the time of a query
is the median of its repeats, and each figure the median over the queries; a way's ratio is its
median / raw's.  Run alone: ``python bench/client_overhead.py [--queries N] [--repeats R]``;
``make bench`` runs it as its section 10.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
for path in (ROOT, ROOT / "bench"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

import numpy as np  # noqa: E402
import orjson  # noqa: E402
from server_process import HOST, ServiceProcess, free_port  # noqa: E402

#: The project's target: the client adds at most 10 % to the server time.
TARGET_RATIO = 1.10
SAMPLES = 200


class RawHTTP:
    """One blocking keep-alive HTTP/1.1 connection: write a POST, read status, headers and body."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection((HOST, port))
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.head = (f"Host: {HOST}:{port}\r\nContent-Type: application/json\r\nAccept: application/json\r\n").encode()
        self.buffer = b""

    def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        self.sock.sendall(
            b"POST "
            + path.encode()
            + b" HTTP/1.1\r\n"
            + self.head
            + b"Content-Length: "
            + str(len(body)).encode()
            + b"\r\n\r\n"
            + body
        )
        data = self.buffer
        while b"\r\n\r\n" not in data:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError("the server closed the connection")
            data += chunk
        head, _, rest = data.partition(b"\r\n\r\n")
        length = None
        for line in head.split(b"\r\n")[1:]:
            name, _, value = line.partition(b":")
            if name.strip().lower() == b"content-length":
                length = int(value)
        if length is None:
            raise ValueError("answer without Content-Length")
        while len(rest) < length:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError("the server closed the connection")
            rest += chunk
        self.buffer = rest[length:]
        return int(head[9:12]), rest[:length]

    def close(self) -> None:
        self.sock.close()


def _candidates():
    """The library transports the client could use instead of http.client (for the comparison)."""
    import httpcore
    import httpx
    import urllib3

    class Urllib3Transport(httpx.BaseTransport):
        """urllib3's HTTPConnectionPool behind httpx's transport interface."""

        def __init__(self) -> None:
            self._pools: dict = {}

        def handle_request(self, request: httpx.Request) -> httpx.Response:
            url = request.url
            key = (url.host, url.port)
            pool = self._pools.get(key)
            if pool is None:
                pool = self._pools[key] = urllib3.HTTPConnectionPool(url.host, url.port, maxsize=4, retries=False)
            t = request.extensions.get("timeout") or {}
            timeout = urllib3.Timeout(connect=t.get("connect"), read=t.get("read"))
            r = pool.urlopen(
                request.method,
                url.raw_path.decode("ascii"),
                body=request.content,
                headers=request.headers,
                retries=False,
                redirect=False,
                assert_same_host=False,
                preload_content=True,
                timeout=timeout,
            )
            return httpx.Response(r.status, headers=r.headers.items(), content=r.data, request=request)

        def close(self) -> None:
            for pool in self._pools.values():
                pool.close()

    class HttpcoreTransport(httpx.BaseTransport):
        """httpcore's ConnectionPool used directly (what httpx's transport wraps, without its mapping)."""

        def __init__(self) -> None:
            self._pool = httpcore.ConnectionPool()

        def handle_request(self, request: httpx.Request) -> httpx.Response:
            url = request.url
            req = httpcore.Request(
                method=request.method,
                url=httpcore.URL(scheme=url.raw_scheme, host=url.raw_host, port=url.port, target=url.raw_path),
                headers=request.headers.raw,
                content=request.content,
                extensions=request.extensions,
            )
            resp = self._pool.handle_request(req)
            try:
                content = resp.read()
            finally:
                resp.close()
            return httpx.Response(resp.status, headers=resp.headers, content=content, request=request)

        def close(self) -> None:
            self._pool.close()

    return Urllib3Transport, HttpcoreTransport


def _bodies(poses) -> list[dict]:
    return [
        {
            "start": {"x": x0, "y": y0, "heading": t0},
            "goal": {"x": x1, "y": y1, "heading": t1},
            "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
        }
        for (x0, y0, t0), (x1, y1, t1) in poses
    ]


def fig_client(poses, repeats: int = 5, warmup: int = 20) -> dict:
    """The figure (see the module docstring); ``poses`` as bench/run.py makes them."""
    try:
        import httpx

        from smoothpath.client import Client
    except ImportError as exc:
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    bodies = _bodies(poses)
    raws = [orjson.dumps(b) for b in bodies]
    log = Path(tempfile.mkstemp(prefix="smoothpath-client-bench-", suffix=".log")[1])
    server = ServiceProcess(free_port(), 1, log)
    try:
        server.wait_ready(60.0)
        raw = RawHTTP(server.port)
        Urllib3Transport, HttpcoreTransport = _candidates()
        clients = {
            "client": Client(server.base, retries=0),
            "client_httpx_transport": Client(server.base, retries=0, fast_transport=False),
            "client_urllib3": Client(server.base, retries=0, transport=Urllib3Transport()),
            "client_httpcore": Client(server.base, retries=0, transport=HttpcoreTransport()),
        }
        plain = httpx.Client(base_url=server.base)
        headers = {"content-type": "application/json", "accept": "application/json"}

        def by_raw(i: int) -> None:
            status, _ = raw.post("/plan", raws[i])
            assert status == 200, status

        def by(client):
            def call(i: int) -> None:
                result = client.plan(bodies[i])
                assert result.length > 0 and len(result.samples) == SAMPLES

            return call

        def by_httpx(i: int) -> None:
            response = plain.post("/plan", content=orjson.dumps(bodies[i]), headers=headers)
            assert response.status_code == 200
            orjson.loads(response.content)

        ways = {"raw": by_raw, **{name: by(c) for name, c in clients.items()}, "httpx": by_httpx}
        for i in range(min(warmup, len(bodies))):
            for fn in ways.values():
                fn(i)
        times = {name: np.empty((repeats, len(bodies))) for name in ways}
        cpu = {name: [] for name in ways}
        order = list(ways)
        for r in range(repeats):
            for i in range(len(bodies)):
                for name in order[r % len(order) :] + order[: r % len(order)]:  # a rotating order
                    c0, t0 = time.process_time(), time.perf_counter()
                    ways[name](i)
                    times[name][r, i] = time.perf_counter() - t0
                    cpu[name].append(time.process_time() - c0)
        raw.close()
        for c in clients.values():
            c.close()
        plain.close()
    finally:
        server.stop()
        log.unlink(missing_ok=True)
    med = {name: float(np.median(np.median(t, axis=0))) * 1e6 for name, t in times.items()}
    p95 = {name: float(np.percentile(np.median(t, axis=0), 95)) * 1e6 for name, t in times.items()}
    out = {
        "available": True,
        "queries": len(bodies),
        "repeats": repeats,
        "samples": SAMPLES,
        "raw_p95_us": p95["raw"],
        "client_p95_us": p95["client"],
        "target_ratio": TARGET_RATIO,
        "client_cpu_us": {name: statistics.median(v) * 1e6 for name, v in cpu.items()},
    }
    for name in ways:
        out[f"{name}_median_us"] = med[name]
        if name != "raw":
            out["ratio" if name == "client" else f"{name}_ratio"] = med[name] / med["raw"]
    return out


def describe(v: dict) -> str:
    if not v.get("available"):
        return f"not available: {v.get('reason')}"
    cpu = v["client_cpu_us"]
    names = [
        ("client", "Client.plan over http.client (the client's transport)", "ratio"),
        ("client_httpx_transport", "over httpx's own transport", "client_httpx_transport_ratio"),
        ("client_urllib3", "over urllib3's HTTPConnectionPool", "client_urllib3_ratio"),
        ("client_httpcore", "over httpcore directly", "client_httpcore_ratio"),
        ("httpx", "httpx.Client alone (orjson, no typed result)", "httpx_ratio"),
    ]
    lines = [
        f"{v['queries']} queries x {v['repeats']} repeats, {v['samples']} samples: raw server time "
        f"{v['raw_median_us']:.0f} us (client-side CPU {cpu['raw']:.0f} us); "
        f"target ratio <= {v['target_ratio']:.2f}"
    ]
    for name, label, key in names:
        lines.append(
            f"  {label}: {v[name + '_median_us']:.0f} us, ratio {v[key]:.3f}, client-side CPU {cpu[name]:.0f} us"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--queries", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=20240613)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    xy = rng.uniform(-20, 20, (args.queries, 4))
    th = rng.uniform(-np.pi, np.pi, (args.queries, 2))
    poses = [((float(a[0]), float(a[1]), float(t[0])), (float(a[2]), float(a[3]), float(t[1]))) for a, t in zip(xy, th)]
    v = fig_client(poses, args.repeats)
    print(describe(v))
    print(json.dumps(v, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
