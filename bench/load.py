#!/usr/bin/env python3
"""smoothpath HTTP load check (``make load``): the real server, real sockets, fixed time.

Starts ``python -m smoothpath.service`` (uvicorn, ``--workers`` processes, default 2) on
127.0.0.1 and a free port, waits for GET /ready, then runs two phases, each for
``--duration`` seconds (default 10) with ``--concurrency`` keep-alive
connections (default 32), each connection sending its next request as soon as
the previous answer has been read (a closed loop):

* ``plan``: POST /plan, a seeded random two-pose query per request (positions
  uniform in [-20, 20]^2 m, headings uniform in [-pi, pi), k_max = 1 1/m,
  sigma_max = 1 1/m^2), the service's default of 200 samples;
* ``batch``: POST /plan/batch with ``--batch-items`` (default 100) such
  queries and ``"samples": false``.

Reported per phase: requests/s, latency p50/p95/p99/max (ms, from writing the
request to having read the whole answer) of the answers that arrive within the
window, errors (transport errors, non-200
answers, answers that are not JSON -- every batch answer and one /plan answer in
``PARSE_EVERY`` (8) is parsed, the other /plan answers are checked by their
shape -- and for batches any per-item error), the CPU
taken by the client (this process) and by each server worker, read from /proc,
because client and server share the machine (the server's CPU per request is
the figure least sensitive to other load on the machine), and the connections
each worker held (read from /proc: the workers accept from one socket, and a
worker holding most of them leaves the other idle).  A short warm-up
(``--warmup`` s, default 1) precedes each phase and is not counted.

The client is a minimal asyncio HTTP/1.1 keep-alive client (``--client raw``,
the default).  ``--client httpx`` uses ``httpx.AsyncClient`` instead; it costs
several times more client CPU per request, which on a 2-core machine is taken
from the server (``make load LOAD_ARGS="--client httpx"`` to compare).

The server is always stopped at the end, also on Ctrl-C, SIGTERM or an error:
SIGTERM, then SIGKILL of its process group after a timeout.  Traffic goes only
to 127.0.0.1.  The table is printed and the figures written to
bench/results/load.json (``--out``).

    python bench/load.py [--duration 10] [--concurrency 32] [--workers 2] [--client raw|httpx]
"""

from __future__ import annotations

import argparse
import asyncio
import datetime as _dt
import json
import math
import os
import platform
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import orjson

BENCH = str(Path(__file__).resolve().parent)  # server_process lives here; on sys.path also when loaded by file path
if BENCH not in sys.path:
    sys.path.insert(0, BENCH)
from raw_http import RawClient  # noqa: E402
from server_process import HOST, cpu_seconds, established_connections, free_port, signals_interrupt  # noqa: E402
from server_process import ServiceProcess as Server  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "bench" / "results" / "load.json"
HALF_WIDTH = 20.0  # m
LIMITS = {"max_curvature": 1.0, "max_curvature_rate": 1.0}
POOL = 4096  # distinct /plan bodies, cycled
BATCH_POOL = 64  # distinct /plan/batch bodies, cycled
START_TIMEOUT_S = 60.0

#: Targets of the issue, for POST /plan over HTTP (2 workers, 200 samples, 32 connections).
TARGET_PLAN_RPS = 1000.0
TARGET_PLAN_P99_MS = 25.0


# ------------------------------------------------------------------ bodies --
def make_queries(n: int, rng: random.Random) -> list[dict]:
    def pose() -> dict:
        return {
            "x": rng.uniform(-HALF_WIDTH, HALF_WIDTH),
            "y": rng.uniform(-HALF_WIDTH, HALF_WIDTH),
            "heading": rng.uniform(-math.pi, math.pi),
        }

    return [{"start": pose(), "goal": pose(), "limits": LIMITS} for _ in range(n)]


def plan_bodies(seed: int) -> list[bytes]:
    return [orjson.dumps(q) for q in make_queries(POOL, random.Random(seed))]


def batch_bodies(seed: int, items: int) -> list[bytes]:
    rng = random.Random(seed + 1)
    return [orjson.dumps({"items": make_queries(items, rng), "samples": False}) for _ in range(BATCH_POOL)]


# ------------------------------------------------------------------ clients --
class HttpxClient:
    """The same interface over one shared ``httpx.AsyncClient`` (its pool has ``concurrency`` connections)."""

    def __init__(self, shared) -> None:
        self.shared = shared

    async def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        r = await self.shared.post(path, content=body, headers={"Content-Type": "application/json"})
        return r.status_code, r.content

    async def close(self) -> None:
        pass


# ------------------------------------------------------------------ phases --
#: A /plan answer is parsed as JSON one time in this many (and whenever its shape looks wrong); the
#: others are checked by status and shape only: parsing a 28 kB answer costs the client ~40 us, a
#: third of its CPU per request, taken from the server on a 2-core machine.
PARSE_EVERY = 8
_PLAN_HEAD = b'{"word":'
_PLAN_SAMPLES = b'"samples":{"s":['


def check_answer(path: str, status: int, content: bytes, parse: bool = True) -> tuple[bool, int]:
    """(answer ok, per-item errors in it); ``parse=False``: a /plan answer by its shape only."""
    if status != 200:
        return False, 0
    if (
        path == "/plan"
        and not parse
        and content.startswith(_PLAN_HEAD)
        and content.endswith(b"}")
        and _PLAN_SAMPLES in content
    ):
        return True, 0
    try:
        answer = orjson.loads(content)
    except orjson.JSONDecodeError:
        return False, 0
    if path == "/plan/batch":
        item_errors = int(answer.get("errors", 0))
        return item_errors == 0 and len(answer.get("results", ())) == answer.get("count"), item_errors
    return isinstance(answer, dict) and "word" in answer and "samples" in answer, 0


async def drive(
    clients, path: str, bodies: list[bytes], warmup: float, seconds: float, stagger: float, server: Server
) -> dict:
    """Closed loop on every connection: ``warmup`` s, then a window of ``seconds`` s that is counted.

    The loops run through warm-up and window without a pause (an idle keep-alive
    connection would be closed by the server).  Connection ``i`` starts ``i * stagger``
    seconds late (0: all at once).  A request counts if its answer arrives inside the
    window; CPU is read at the window's ends.  No request starts after the window, and
    those in flight at its end are finished (uncounted) before returning.
    """
    latencies: list[float] = []
    errors = item_errors = 0
    messages: dict[str, int] = {}
    counter = iter(range(1 << 62))
    t_begin = time.perf_counter()
    t_measure = t_begin + warmup
    deadline = t_measure + seconds
    snapshot: dict[str, object] = {}
    workers = server.children()

    def take(tag: str) -> None:
        snapshot[tag] = (time.perf_counter(), time.process_time(), [cpu_seconds(p) for p in workers], proc_stat())
        if tag == "start":  # every connection is open by now (after the warm-up)
            snapshot["connections"] = established_connections(workers, server.port)

    async def at(t: float, tag: str) -> None:
        await asyncio.sleep(max(0.0, t - time.perf_counter()))
        take(tag)

    async def loop(i: int, client) -> None:
        nonlocal errors, item_errors
        if stagger:
            await asyncio.sleep(i * stagger)
        while True:
            t0 = time.perf_counter()
            if t0 >= deadline:
                return
            n = next(counter)
            body = bodies[n % len(bodies)]
            try:
                status, content = await client.post(path, body)
                ok, n_item = check_answer(path, status, content, parse=n % PARSE_EVERY == 0)
                why = None if ok else f"HTTP {status}: {content[:300].decode(errors='replace')}"
            except Exception as exc:  # transport errors count as errors, the loop goes on
                ok, n_item, why = False, 0, f"{type(exc).__name__}: {exc}"
            t1 = time.perf_counter()
            if t_measure <= t1 < deadline:
                latencies.append(t1 - t0)
                item_errors += n_item
                if not ok:
                    errors += 1
                    messages[why] = messages.get(why, 0) + 1

    await asyncio.gather(at(t_measure, "start"), at(deadline, "end"), *(loop(i, c) for i, c in enumerate(clients)))
    (t_a, c_a, w_a, s_a), (t_b, c_b, w_b, s_b) = snapshot["start"], snapshot["end"]
    server_cpu = [None if a is None or b is None else b - a for a, b in zip(w_a, w_b)]
    return {
        "latencies": latencies,
        "errors": errors,
        "item_errors": item_errors,
        "elapsed": t_b - t_a,
        "messages": messages,
        "client_cpu": c_b - c_a,
        "server_cpu": server_cpu,
        "machine_cpu": machine_cpu_split(s_a, s_b),
        "workers": workers,
        "connections": snapshot.get("connections"),
    }


def proc_stat() -> list[int] | None:
    """The machine-wide 'cpu' line of /proc/stat (jiffies), or None."""
    try:
        with open("/proc/stat") as fh:
            first = fh.readline().split()
        return [int(v) for v in first[1:]] if first and first[0] == "cpu" else None
    except OSError:
        return None


def machine_cpu_split(a: list[int] | None, b: list[int] | None) -> dict | None:
    """Shares (%) of all CPU time over the window: busy (user+nice+system+irq), idle (+iowait), steal."""
    if a is None or b is None:
        return None
    d = [y - x for x, y in zip(a, b)]
    total = sum(d[:8]) or 1
    user, nice, system, idle, iowait, irq, softirq, steal = (d + [0] * 8)[:8]
    return {
        "busy_pct": 100.0 * (user + nice + system + irq + softirq) / total,
        "idle_pct": 100.0 * (idle + iowait) / total,
        "steal_pct": 100.0 * steal / total,
    }


def summarise(name: str, path: str, run: dict, items_per_request: int) -> dict:
    lat = np.asarray(run["latencies"]) * 1e3
    n = int(lat.size)
    elapsed = run["elapsed"]
    pct = (lambda q: float(np.percentile(lat, q))) if n else (lambda q: None)
    server_cpu = run["server_cpu"]
    known = [c for c in server_cpu if c is not None]
    return {
        "phase": name,
        "path": path,
        "requests": n,
        "errors": run["errors"],
        "item_errors": run["item_errors"],
        "error_messages": dict(sorted(run["messages"].items(), key=lambda kv: -kv[1])[:5]),
        "elapsed_s": elapsed,
        "requests_per_s": n / elapsed if elapsed > 0 else 0.0,
        "items_per_s": n * items_per_request / elapsed if elapsed > 0 else 0.0,
        "latency_ms": {
            "p50": pct(50),
            "p95": pct(95),
            "p99": pct(99),
            "max": float(lat.max()) if n else None,
            "mean": float(lat.mean()) if n else None,
        },
        "client_cpu_s": run["client_cpu"],
        "client_cpu_pct_of_one_core": 100.0 * run["client_cpu"] / elapsed if elapsed else None,
        "server_pids": run["workers"],
        # keep-alive connections each server process held at the window's start (from /proc): how the
        # uvicorn workers shared them (they accept from one listening socket)
        "server_connections_per_process": run["connections"],
        "server_cpu_s_per_process": server_cpu,
        "server_cpu_pct_of_one_core": 100.0 * sum(known) / elapsed if known and elapsed else None,
        # comparable across runs on a busy machine: server CPU per answer, and what it allows
        "server_cpu_ms_per_request": 1e3 * sum(known) / n if known and n else None,
        "client_cpu_ms_per_request": 1e3 * run["client_cpu"] / n if n else None,
        "machine_cpu": run["machine_cpu"],
    }


async def run_phase(
    name: str, path: str, bodies: list[bytes], args, port: int, server: Server, items_per_request: int
) -> dict:
    if args.client == "httpx":
        import httpx

        shared = httpx.AsyncClient(
            base_url=f"http://{HOST}:{port}",
            timeout=120.0,
            limits=httpx.Limits(max_connections=args.concurrency, max_keepalive_connections=args.concurrency),
        )
        clients = [HttpxClient(shared) for _ in range(args.concurrency)]
    else:
        shared = None
        clients = [RawClient(port) for _ in range(args.concurrency)]
    stagger = args.stagger_ms / 1e3 if args.connect == "staggered" else 0.0
    try:
        run = await drive(clients, path, bodies, args.warmup, args.duration, stagger, server)
    finally:
        for c in clients:
            await c.close()
        if shared is not None:
            await shared.aclose()
    return summarise(name, path, run, items_per_request)


# ------------------------------------------------------------------ report --
def machine_info() -> dict:
    info = {
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
    }
    try:
        info["cpu_affinity"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        pass
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu_model"] = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        info["git_commit"] = (
            subprocess.run(
                ["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=5
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.SubprocessError):
        info["git_commit"] = None
    return info


def _f(value, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def print_table(phases: list[dict], targets: list[dict]) -> None:
    cols = ("phase", "req/s", "items/s", "p50 ms", "p95 ms", "p99 ms", "max ms", "errors", "client CPU", "server CPU")
    rows = []
    for p in phases:
        lat = p["latency_ms"]
        rows.append(
            (
                p["phase"],
                _f(p["requests_per_s"], ".1f"),
                _f(p["items_per_s"], ".0f"),
                _f(lat["p50"], ".2f"),
                _f(lat["p95"], ".2f"),
                _f(lat["p99"], ".2f"),
                _f(lat["max"], ".1f"),
                f"{p['errors']}" + (f" ({p['item_errors']} items)" if p["item_errors"] else ""),
                _f(p["client_cpu_pct_of_one_core"], ".0f") + " %",
                _f(p["server_cpu_pct_of_one_core"], ".0f") + " %",
            )
        )
    widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(cols)]
    print("  ".join(c.rjust(w) for c, w in zip(cols, widths)))
    for r in rows:
        print("  ".join(v.rjust(w) for v, w in zip(r, widths)))
    print("(CPU in % of one core over the phase; the client runs on the same machine as the server)")
    for p in phases:
        conns = p.get("server_connections_per_process") or [None] * len(p["server_pids"])
        split = ", ".join(
            f"pid {pid}: {_f(c, '.2f')} s, {_f(n, 'd')} connections"
            for pid, c, n in zip(p["server_pids"], p["server_cpu_s_per_process"], conns)
        )
        m = p["machine_cpu"]
        machine = (
            ""
            if m is None
            else (f"; machine: busy {m['busy_pct']:.0f} %, idle {m['idle_pct']:.0f} %, steal {m['steal_pct']:.0f} %")
        )
        print(f"{p['phase']}: server processes {split}; client {p['client_cpu_s']:.2f} s{machine}")
        if p["server_cpu_ms_per_request"] is not None:
            workers = len([c for c in p["server_cpu_s_per_process"] if c and c > 0.05]) or 1
            print(
                f"{p['phase']}: server CPU {p['server_cpu_ms_per_request']:.2f} ms per request (client "
                f"{p['client_cpu_ms_per_request']:.2f} ms), i.e. at most "
                f"{1e3 * workers / p['server_cpu_ms_per_request']:.0f} requests/s on {workers} busy "
                "worker(s) with a core each"
            )
    for p in phases:
        if p["error_messages"]:
            print(f"{p['phase']} errors: {p['error_messages']}")
    print()
    for t in targets:
        print(f"target {t['figure']}: {t['value']} (target {t['target']}) {t['status']}")


def targets_for(plan: dict | None) -> list[dict]:
    if plan is None:
        return []
    lat = plan["latency_ms"]
    return [
        {
            "figure": "/plan requests/s",
            "value": round(plan["requests_per_s"], 1),
            "target": f">= {TARGET_PLAN_RPS:g}",
            "status": "PASS" if plan["requests_per_s"] >= TARGET_PLAN_RPS else "FAIL",
        },
        {
            "figure": "/plan p99 latency (ms)",
            "value": None if lat["p99"] is None else round(lat["p99"], 2),
            "target": f"< {TARGET_PLAN_P99_MS:g}",
            "status": "PASS" if lat["p99"] is not None and lat["p99"] < TARGET_PLAN_P99_MS else "FAIL",
        },
        {
            "figure": "/plan errors",
            "value": plan["errors"],
            "target": "0",
            "status": "PASS" if plan["errors"] == 0 and plan["requests"] > 0 else "FAIL",
        },
    ]


# -------------------------------------------------------------------- main --
def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per phase (default 10)")
    ap.add_argument("--warmup", type=float, default=1.0, help="uncounted seconds before each phase (default 1)")
    ap.add_argument("--concurrency", type=int, default=32, help="connections, each one request at a time (default 32)")
    ap.add_argument("--workers", type=int, default=2, help="uvicorn worker processes (default 2)")
    ap.add_argument("--batch-items", type=int, default=100, help="items per /plan/batch request (default 100)")
    ap.add_argument("--phases", default="plan,batch", help="comma-separated: plan, batch (default both)")
    ap.add_argument("--client", choices=("raw", "httpx"), default="raw", help="HTTP client (default raw)")
    ap.add_argument(
        "--connect",
        choices=("staggered", "burst"),
        default="staggered",
        help="open the connections --stagger-ms apart (default) or all at once",
    )
    ap.add_argument("--stagger-ms", type=float, default=10.0, help="delay between connection starts (default 10)")
    ap.add_argument("--seed", type=int, default=20240613)
    ap.add_argument(
        "--out", type=Path, default=DEFAULT_OUT, help=f"JSON output (default {DEFAULT_OUT.relative_to(ROOT)})"
    )
    args = ap.parse_args(argv)
    if args.duration <= 0 or args.warmup < 0 or args.concurrency < 1 or args.workers < 1 or args.batch_items < 1:
        ap.error("--duration must be > 0, --warmup >= 0, --concurrency, --workers and --batch-items >= 1")
    args.phases = [p.strip() for p in args.phases.split(",") if p.strip()]
    if not args.phases or any(p not in ("plan", "batch") for p in args.phases):
        ap.error("--phases takes plan and/or batch")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    with signals_interrupt():
        return _run(args)


def _run(args: argparse.Namespace) -> int:
    port = free_port()
    log = Path(tempfile.gettempdir()) / f"smoothpath-load-{port}.log"
    print(f"starting python -m smoothpath.service on {HOST}:{port} with {args.workers} workers (log {log})", flush=True)
    t_spawn = time.monotonic()
    server = Server(port, args.workers, log)
    phases: list[dict] = []
    status = 1
    try:
        ready = server.wait_ready(START_TIMEOUT_S)
        startup_s = time.monotonic() - t_spawn
        print(
            f"ready after {startup_s:.2f} s: {ready}; {args.concurrency} connections, {args.duration:g} s per "
            f"phase, {args.client} client",
            flush=True,
        )
        plans = plan_bodies(args.seed)
        for name in args.phases:
            if name == "plan":
                phase = asyncio.run(run_phase("plan", "/plan", plans, args, port, server, 1))
            else:
                bodies = batch_bodies(args.seed, args.batch_items)
                phase = asyncio.run(
                    run_phase(f"batch x{args.batch_items}", "/plan/batch", bodies, args, port, server, args.batch_items)
                )
            phases.append(phase)
            lat = phase["latency_ms"]
            print(
                f"  {phase['phase']}: {phase['requests']} requests, {phase['requests_per_s']:.1f}/s, "
                f"p99 {_f(lat['p99'], '.2f')} ms, {phase['errors']} errors",
                flush=True,
            )
        if server.process.poll() is not None:
            raise RuntimeError(f"server died during the run:\n{server.log_tail()}")
        targets = targets_for(next((p for p in phases if p["path"] == "/plan"), None))
        print()
        print_table(phases, targets)
        result = {
            "config": {
                "duration_s": args.duration,
                "warmup_s": args.warmup,
                "concurrency": args.concurrency,
                "workers": args.workers,
                "batch_items": args.batch_items,
                "client": args.client,
                "connect": args.connect,
                "stagger_ms": args.stagger_ms,
                "seed": args.seed,
                "limits": LIMITS,
                "samples_per_plan": 200,
                "host": HOST,
                "server_log_level": "warning",
            },
            "machine": machine_info(),
            "startup_s": startup_s,
            "phases": phases,
            "targets": targets,
        }
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.out}")
        status = 0
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        status = 130
    finally:
        code = server.stop()
        print(f"server stopped (exit status {code})", flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
