"""The Python client's overhead on POST /plan with 200 samples, against the raw server time.

A real server (``python -m smoothpath.service``, one worker, bench/server_process.py) on a free
loopback port answers the same /plan requests (the default 200 samples) to:

* ``raw``: a minimal blocking HTTP/1.1 keep-alive client on a socket: the request's bytes written
  (the body serialised beforehand), the status line, headers and Content-Length body read, nothing
  parsed: the server's time as a client sees it, request sent to last byte received; the JSON answer;
* ``raw_own``: the same with the request the client sends (its ``Accept``, which ranks
  ``application/vnd.smoothpath.binary-columns`` first: a one-line JSON head, then the sample and
  guidance columns as raw float64);
* ``client``: ``smoothpath.client.Client.plan`` as it comes (its HTTPClientTransport: a socket and
  httptools; binary columns; the answer parsed, the typed result built and its sample count read),
  from the request's dict to the result;
* ``client_base64``: the same with ``columns="base64"`` (the columns as base64 float64 strings);
* ``client_columns``: the same, then reading the columns a tracker needs (``s``, ``x``, ``y``,
  ``heading``, ``curvature``: each a float64 numpy array, decoded on first access);
* ``client_json``: ``client`` with ``columns="json"`` (the JSON answer, 2 200 decimal numbers);
* ``client_httpx_transport``: the same as ``client`` with ``fast_transport=False`` (httpx's own
  transport: httpcore, h11; httpx Request and Response objects);
* ``httpx``: httpx.Client posting the same bytes as ``raw``, the JSON answer parsed with orjson.

Each way is measured against a baseline in a run of its own (PAIRS): every repeat runs each pair
in turn, sending each query to the baseline and the way, interleaved, in alternating order; the time of a query is the
median of its repeats, each figure the median over the queries, and the pair's ratio the way's
figure over the baseline's.  That is one round; the figure is ROUNDS rounds, each on a server
process of its own (a new process, new connections: a round's ratio moves by several per cent
with where the processes run and how their memory lies, more than the queries' medians do within
a round), and each ratio is the median of the rounds' ratios (``round_ratios`` lists them).  The
client's ratio, ``ratio``, is over ``raw_own`` (the server time of the request it sends);
``ratio_vs_json`` over ``raw`` (the plain JSON /plan's).  Run alone:
``python bench/client_overhead.py [--queries N] [--repeats R] [--rounds K]``; ``make bench`` runs
it as its section 10.  ``--steps`` times the client's steps inside the call instead (:func:`fig_steps`).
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
#: (baseline, way): each way measured against its baseline in a run of its own, the two
#: interleaved call by call (another way's calls between them would empty the caches a way's own
#: calls leave warm, as a program calling the client in a loop has them).
PAIRS = (
    ("raw_own", "client"),
    ("raw", "client"),
    ("raw_own", "client_columns"),
    ("raw", "client_base64"),
    ("raw", "client_json"),
    ("raw", "client_httpx_transport"),
    ("raw", "httpx"),
)
SAMPLES = 200
#: Rounds of the figure, each on a server process of its own; a ratio is the median of the rounds'.
ROUNDS = 3


def client_accept() -> str:
    """The Accept header of the client's /plan (its default ``columns="binary"``)."""
    from smoothpath.client.client import _PLAN_HEADERS

    return _PLAN_HEADERS["binary"]["accept"]


class RawHTTP:
    """One blocking keep-alive HTTP/1.1 connection: write a POST, read status, headers and body."""

    def __init__(self, port: int, accept: str = "application/json") -> None:
        self.sock = socket.create_connection((HOST, port))
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.head = (f"Host: {HOST}:{port}\r\nContent-Type: application/json\r\nAccept: {accept}\r\n").encode()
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


def _bodies(poses) -> list[dict]:
    return [
        {
            "start": {"x": x0, "y": y0, "heading": t0},
            "goal": {"x": x1, "y": y1, "heading": t1},
            "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
        }
        for (x0, y0, t0), (x1, y1, t1) in poses
    ]


def fig_client(poses, repeats: int = 5, warmup: int = 20, rounds: int = ROUNDS) -> dict:
    """The figure (see the module docstring); ``poses`` as bench/run.py makes them."""
    try:
        import httpx  # noqa: F401

        from smoothpath.client import Client  # noqa: F401
    except ImportError as exc:
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    results = [_round(poses, repeats, warmup) for _ in range(rounds)]
    cpu: dict[str, list[float]] = {}
    for _, round_cpu in results:
        for name, values in round_cpu.items():
            cpu.setdefault(name, []).extend(values)
    out: dict = {
        "available": True,
        "queries": len(poses),
        "repeats": repeats,
        "rounds": rounds,
        "samples": SAMPLES,
        "target_ratio": TARGET_RATIO,
        "client_cpu_us": {name: statistics.median(v) * 1e6 for name, v in cpu.items()},
        "pairs": [],
    }
    for j, pair in enumerate(PAIRS):
        per_round = [times[j] for times, _ in results]  # (baseline us, way us) of each round
        ratios = [way / base for base, way in per_round]
        out["pairs"].append(
            {
                "baseline": pair[0],
                "way": pair[1],
                "baseline_us": statistics.median(b for b, _ in per_round),
                "way_us": statistics.median(w for _, w in per_round),
                "ratio": statistics.median(ratios),
                "round_ratios": ratios,
            }
        )
    first = {(p["baseline"], p["way"]): p for p in out["pairs"]}
    target = first[("raw_own", "client")]
    out["raw_own_median_us"] = target["baseline_us"]
    out["client_median_us"] = target["way_us"]
    out["ratio"] = target["ratio"]
    out["round_ratios"] = target["round_ratios"]
    vs_json = first[("raw", "client")]
    out["raw_median_us"] = vs_json["baseline_us"]
    out["ratio_vs_json"] = vs_json["ratio"]
    out["round_ratios_vs_json"] = vs_json["round_ratios"]
    for p in out["pairs"]:
        if p["way"] != "client":
            out[f"{p['way']}_ratio"] = p["ratio"]
            out[f"{p['way']}_median_us"] = p["way_us"]
    return out


def _round(poses, repeats: int, warmup: int) -> tuple[list[tuple[float, float]], dict[str, list[float]]]:
    """One round on a server process of its own: per pair of PAIRS (baseline, way) their medians (us),
    and the client-side CPU times (s) of every call of each way."""
    import httpx

    from smoothpath.client import Client

    bodies = _bodies(poses)
    raws = [orjson.dumps(b) for b in bodies]
    log = Path(tempfile.mkstemp(prefix="smoothpath-client-bench-", suffix=".log")[1])
    server = ServiceProcess(free_port(), 1, log)
    try:
        server.wait_ready(60.0)
        raw = RawHTTP(server.port)
        raw_own = RawHTTP(server.port, accept=client_accept())
        clients = {
            "client": Client(server.base, retries=0),
            "client_base64": Client(server.base, retries=0, columns="base64"),
            "client_json": Client(server.base, retries=0, columns="json"),
            "client_columns": Client(server.base, retries=0),
            "client_httpx_transport": Client(server.base, retries=0, fast_transport=False),
        }
        plain = httpx.Client(base_url=server.base)
        headers = {"content-type": "application/json", "accept": "application/json"}

        def by_raw(i: int) -> None:
            status, _ = raw.post("/plan", raws[i])
            assert status == 200, status

        def by_raw_own(i: int) -> None:
            status, content = raw_own.post("/plan", raws[i])
            assert status == 200 and b'"column_encoding":"float64le-tail"' in content, status

        def by(client):
            def call(i: int) -> None:
                result = client.plan(bodies[i])
                assert result.length > 0 and len(result.samples) == SAMPLES

            return call

        def by_columns(client):
            def call(i: int) -> None:
                samples = client.plan(bodies[i]).samples
                columns = (samples.s, samples.x, samples.y, samples.heading, samples.curvature)
                assert all(c.shape == (SAMPLES,) for c in columns)

            return call

        def by_httpx(i: int) -> None:
            response = plain.post("/plan", content=orjson.dumps(bodies[i]), headers=headers)
            assert response.status_code == 200
            orjson.loads(response.content)

        ways = {
            "raw": by_raw,
            "raw_own": by_raw_own,
            **{name: (by_columns if name == "client_columns" else by)(c) for name, c in clients.items()},
            "httpx": by_httpx,
        }
        for i in range(min(warmup, len(bodies))):
            for fn in ways.values():
                fn(i)
        # each pair interleaved call by call, in a rotating order, the baseline first on even repeats
        times = {pair: np.empty((2, repeats, len(bodies))) for pair in PAIRS}
        cpu: dict[str, list[float]] = {pair[1]: [] for pair in PAIRS}
        for r in range(repeats):  # every pair once per repeat: the machine's drift falls on all alike
            for pair in PAIRS:
                for i in range(len(bodies)):
                    for k in (0, 1) if (r + i) % 2 == 0 else (1, 0):
                        c0, t0 = time.process_time(), time.perf_counter()
                        ways[pair[k]](i)
                        times[pair][k, r, i] = time.perf_counter() - t0
                        if k == 1:
                            cpu[pair[1]].append(time.process_time() - c0)
                        else:
                            cpu.setdefault(pair[0], []).append(time.process_time() - c0)
        raw.close()
        raw_own.close()
        for c in clients.values():
            c.close()
        plain.close()
    finally:
        server.stop()
        log.unlink(missing_ok=True)

    def median(t: np.ndarray) -> float:
        return float(np.median(np.median(t, axis=0))) * 1e6  # per query over the repeats, then over queries

    return [(median(times[pair][0]), median(times[pair][1])) for pair in PAIRS], cpu


LABELS = {
    "client": "Client.plan (binary columns)",
    "client_columns": "Client.plan, then 5 columns read",
    "client_base64": "Client.plan, columns='base64'",
    "client_json": "Client.plan, columns='json' (JSON)",
    "client_httpx_transport": "Client.plan over httpx's own transport",
    "httpx": "httpx.Client alone (JSON, orjson, no typed result)",
}


def describe(v: dict) -> str:
    if not v.get("available"):
        return f"not available: {v.get('reason')}"
    cpu = v["client_cpu_us"]
    lines = [
        f"{v['rounds']} rounds (a server process each) of {v['queries']} queries x {v['repeats']} repeats, "
        f"{v['samples']} samples, each way against a raw client in a run of its own; medians of the rounds; "
        f"target ratio <= {v['target_ratio']:.2f} (client-side CPU of the raw clients {cpu['raw']:.0f} / "
        f"{cpu['raw_own']:.0f} us, JSON / the client's request)"
    ]
    for p in v["pairs"]:
        rounds = ", ".join(f"{r:.3f}" for r in p["round_ratios"])
        lines.append(
            f"  {LABELS[p['way']]}: {p['way_us']:.0f} us over {p['baseline']} {p['baseline_us']:.0f} us, "
            f"ratio {p['ratio']:.3f} (rounds {rounds}), client-side CPU {cpu[p['way']]:.0f} us"
        )
    return "\n".join(lines)


STEPS = (
    ("request", "the request's body and its JSON, the head"),
    ("exchange", "the exchange: the send, the wait, httptools reading the answer"),
    ("checks", "the Content-Encoding, retry and Content-Type checks"),
    ("answer", "the answer: its JSON head, the columns left in place"),
    ("result", "the typed result and its sample count"),
)


def fig_steps(poses, repeats: int = 10, warmup: int = 20) -> dict:
    """``Client.plan``'s steps (STEPS) timed inside the call, each call interleaved with a raw
    client's (its whole call: ``raw``), on a server process of its own; and each step but the
    exchange in a tight loop over the last answer.  Medians in us.  The steps are the client's
    own internals, called in the order ``Client.plan`` calls them, without its retry loop."""
    import timeit

    from smoothpath.client import Client
    from smoothpath.client.client import _content_type, _dumps, _loads, plan_body
    from smoothpath.client.results import PlanResult, binary_answer
    from smoothpath.client.transport import decode_content

    bodies = _bodies(poses)
    raws = [orjson.dumps(b) for b in bodies]
    log = Path(tempfile.mkstemp(prefix="smoothpath-client-steps-", suffix=".log")[1])
    server = ServiceProcess(free_port(), 1, log)
    clock = time.perf_counter_ns
    times: dict[str, list[float]] = {name: [] for name, _ in STEPS}
    times["raw"] = []
    try:
        server.wait_ready(60.0)
        raw = RawHTTP(server.port, accept=client_accept())
        client = Client(server.base, retries=0)
        policy, transport, headers = client._policy, client._direct, client._policy.plan_headers
        assert transport is not None, "the client's own transport serves a plain http:// URL"
        last: list = []
        media = client_accept().split(",")[0]  # the binary columns, which the client ranks first

        def staged(i: int) -> None:
            t0 = clock()
            content = _dumps(plan_body(bodies[i]))
            host, port, head = policy.wire("/plan", headers)
            t1 = clock()
            answer = transport.exchange(host, port, head, content, policy.timeouts)
            t2 = clock()
            answer = decode_content(answer)
            assert policy.retryable(answer) is None and _content_type(answer) == media
            t3 = clock()
            top, tail = binary_answer(answer.content, _loads)
            t4 = clock()
            result = PlanResult(top, tail)
            assert result.length > 0 and len(result.samples) == SAMPLES
            t5 = clock()
            for (name, _), a, b in zip(STEPS, (t0, t1, t2, t3, t4), (t1, t2, t3, t4, t5)):
                times[name].append((b - a) / 1e3)
            last[:] = [i, answer, top, tail]

        def by_raw(i: int) -> None:
            t0 = clock()
            raw.post("/plan", raws[i])
            times["raw"].append((clock() - t0) / 1e3)

        for i in range(min(warmup, len(bodies))):
            staged(i)
            by_raw(i)
        for values in times.values():
            values.clear()
        for r in range(repeats):
            for i in range(len(bodies)):
                for call in (staged, by_raw) if (r + i) % 2 else (by_raw, staged):
                    call(i)
        i, answer, top, tail = last

        def tight(fn) -> float:
            return timeit.timeit(fn, number=5000) / 5000 * 1e6

        loop = {
            "request": tight(lambda: (_dumps(plan_body(bodies[i])), policy.wire("/plan", headers))),
            "checks": tight(lambda: (decode_content(answer), policy.retryable(answer), _content_type(answer))),
            "answer": tight(lambda: binary_answer(answer.content, _loads)),
            "result": tight(lambda: _length_and_count(PlanResult(top, tail))),
        }
        raw.close()
        client.close()
    finally:
        server.stop()
        log.unlink(missing_ok=True)
    return {
        "calls": len(times["raw"]),
        "in_call_us": {name: statistics.median(v) for name, v in times.items()},
        "tight_loop_us": loop,
    }


def _length_and_count(result) -> tuple[float, int]:
    return result.length, len(result.samples)


def describe_steps(v: dict) -> str:
    lines = [f"Client.plan's steps, medians of {v['calls']} calls interleaved with a raw client's (us):"]
    for name, label in STEPS:
        tight = v["tight_loop_us"].get(name)
        lines.append(
            f"  {label}: {v['in_call_us'][name]:.1f}" + ("" if tight is None else f" (tight loop {tight:.1f})")
        )
    lines.append(f"  the raw client's whole call: {v['in_call_us']['raw']:.1f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--queries", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=ROUNDS)
    ap.add_argument("--seed", type=int, default=20240613)
    ap.add_argument("--steps", action="store_true", help="time Client.plan's steps inside the call instead")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    xy = rng.uniform(-20, 20, (args.queries, 4))
    th = rng.uniform(-np.pi, np.pi, (args.queries, 2))
    poses = [((float(a[0]), float(a[1]), float(t[0])), (float(a[2]), float(a[3]), float(t[1]))) for a, t in zip(xy, th)]
    if args.steps:
        steps = fig_steps(poses, max(args.repeats, 10))
        print(describe_steps(steps))
        print(json.dumps(steps, indent=2))
        return 0
    v = fig_client(poses, args.repeats, rounds=args.rounds)
    print(describe(v))
    print(json.dumps(v, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
