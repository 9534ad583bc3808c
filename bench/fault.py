#!/usr/bin/env python3
"""smoothpath fault check (``make fault``): kill one uvicorn worker during a load run.

Starts ``python -m smoothpath.service`` with 2 workers on 127.0.0.1 and a free port (its own
process group, log level warning), waits for GET /ready, and runs a closed loop
of POST /plan on ``--concurrency`` keep-alive connections (default 8), each
sending its next request as soon as it has read the previous answer:

1. ``--before`` s (default 3) of load;
2. SIGKILL of one worker (a child of the uvicorn parent, found in /proc), the
   load going on, until the parent has started a replacement worker and that
   one's start-up is over (at most ``--replace-timeout`` s);
3. ``--after`` s (default 4) more of load on fresh connections (opened apart,
   so that both workers get some), while the replacement's CPU time is
   watched to show that it serves.

Every request is recorded (connection, send and answer times, outcome).  A
request fails when its connection breaks before the answer is read: that can
only happen to the request in flight on a connection the killed worker held,
so the check passes when every failure is on a distinct connection (at most
one per connection, i.e. no accepted request lost beyond the one in flight),
every failure happened within ``FAILURE_WINDOW_S`` of the kill, no answer was
a non-200, the worker was replaced, and the replacement served (its CPU time
rose during phase 3).  Every connection that failed reconnects and goes on.

The server is always stopped at the end (SIGTERM, then SIGKILL of its process
group).  Traffic goes only to 127.0.0.1; every loop is bounded in time.

    python bench/fault.py [--concurrency 8] [--before 3] [--after 4] [--out bench/results/fault.json]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import random
import signal
import sys
import tempfile
import time
from pathlib import Path

BENCH = str(Path(__file__).resolve().parent)  # server_process lives here; on sys.path also when loaded by file path
if BENCH not in sys.path:
    sys.path.insert(0, BENCH)
from raw_http import RawClient as Connection  # noqa: E402
from server_process import HOST, ServiceProcess, cpu_seconds, free_port, signals_interrupt  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "bench" / "results" / "fault.json"
WORKERS = 2
START_TIMEOUT_S = 90.0
REQUEST_TIMEOUT_S = 30.0
#: Failures must all fall within this many seconds after the kill.
FAILURE_WINDOW_S = 2.0
#: CPU seconds the replacement worker must use in phase 3 to count as serving (start-up excluded).
SERVING_CPU_S = 0.05


# ------------------------------------------------------------------ client
def bodies(seed: int, n: int = 512) -> list[bytes]:
    rng = random.Random(seed)

    def pose() -> dict:
        return {"x": rng.uniform(-20, 20), "y": rng.uniform(-20, 20), "heading": rng.uniform(-math.pi, math.pi)}

    return [
        json.dumps(
            {
                "start": pose(),
                "goal": pose(),
                "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
                "sampling": {"count": 50},
            }
        ).encode()
        for _ in range(n)
    ]


async def load(
    port: int,
    concurrency: int,
    until,
    records: list[dict],
    phase: str,
    payloads: list[bytes],
    stagger: float,
    hard_stop: float,
) -> None:
    """Closed loop on ``concurrency`` connections until ``until()`` is true (or ``hard_stop``, monotonic)."""
    counter = iter(range(1 << 62))

    async def one(i: int) -> None:
        await asyncio.sleep(i * stagger)
        conn = Connection(port)
        try:
            while not until() and time.monotonic() < hard_stop:
                n = next(counter)
                t0 = time.monotonic()
                record = {"phase": phase, "conn": f"{phase}-{i}", "t_send": t0, "ok": False}
                try:
                    status, content = await asyncio.wait_for(
                        conn.post("/plan", payloads[n % len(payloads)]), REQUEST_TIMEOUT_S
                    )
                    record["status"] = status
                    record["ok"] = status == 200 and b'"word"' in content
                except Exception as exc:  # a broken connection: the failure is recorded, the loop goes on
                    record["error"] = f"{type(exc).__name__}: {exc}"[:200]
                record["t_done"] = time.monotonic()
                records.append(record)
        finally:
            await conn.close()

    await asyncio.gather(*(one(i) for i in range(concurrency)))


# ------------------------------------------------------------------ run
def run(args: argparse.Namespace) -> dict:
    port = free_port()
    log = Path(tempfile.gettempdir()) / f"smoothpath-fault-{port}.log"
    print(f"starting python -m smoothpath.service on {HOST}:{port} with {WORKERS} workers (log {log})", flush=True)
    # python -m smoothpath.service makes its own PROMETHEUS_MULTIPROC_DIR
    server = ServiceProcess(port, WORKERS, log, drop_env=("PROMETHEUS_MULTIPROC_DIR",))
    try:
        server.wait_ready(START_TIMEOUT_S, until=lambda: len(server.workers()) == WORKERS)
        before = server.workers()
        assert len(before) == WORKERS, before
        victim = before[0]
        print(
            f"ready: workers {before}; {args.concurrency} connections, kill worker {victim} after {args.before:g} s",
            flush=True,
        )
        payloads = bodies(args.seed)
        records: list[dict] = []
        state: dict = {"kill_t": None, "replacement": None, "replaced_t": None}
        t_start = time.monotonic()
        hard_stop = t_start + args.before + args.replace_timeout + 5.0

        async def killer() -> None:
            await asyncio.sleep(args.before)
            state["kill_t"] = time.monotonic()
            os.kill(victim, signal.SIGKILL)
            print(f"  t={state['kill_t'] - t_start:.2f} s: SIGKILL worker {victim}", flush=True)
            deadline = state["kill_t"] + args.replace_timeout
            while time.monotonic() < deadline:
                new = [pid for pid in server.workers() if pid not in before]
                if new:
                    state["replacement"] = new[0]
                    break
                await asyncio.sleep(0.05)
            if state["replacement"] is None:
                return
            print(
                f"  t={time.monotonic() - t_start:.2f} s: replacement worker {state['replacement']} started", flush=True
            )
            # its start-up (imports, cache warm-up) is over when its CPU time stops rising fast
            last, still = cpu_seconds(state["replacement"]) or 0.0, 0
            while time.monotonic() < deadline and still < 3:
                await asyncio.sleep(0.2)
                now = cpu_seconds(state["replacement"])
                if now is None:
                    break
                still = still + 1 if now - last < 0.02 else 0
                last = now
            state["replaced_t"] = time.monotonic()
            print(f"  t={state['replaced_t'] - t_start:.2f} s: replacement worker up", flush=True)

        async def phases_1_2() -> None:
            await asyncio.gather(
                killer(),
                load(
                    port,
                    args.concurrency,
                    lambda: (
                        state["replaced_t"] is not None
                        or (state["kill_t"] is not None and time.monotonic() > state["kill_t"] + args.replace_timeout)
                    ),
                    records,
                    "load",
                    payloads,
                    0.05,
                    hard_stop,
                ),
            )

        asyncio.run(phases_1_2())
        replacement = state["replacement"]
        cpu_a = cpu_seconds(replacement) if replacement else None
        t_after = time.monotonic()
        asyncio.run(
            load(
                port,
                args.concurrency,
                lambda: time.monotonic() > t_after + args.after,
                records,
                "after",
                payloads,
                0.05,
                t_after + args.after + 5.0,
            )
        )
        cpu_b = cpu_seconds(replacement) if replacement else None
        alive = server.process.poll() is None
        ready_status = server.get("/ready")[0] if alive else None
        workers_end = server.workers() if alive else []
    finally:
        code = server.stop()
        print(f"server stopped (exit status {code})", flush=True)
    return summarise(args, records, state, victim, before, workers_end, cpu_a, cpu_b, alive, ready_status, t_start)


def summarise(args, records, state, victim, before, workers_end, cpu_a, cpu_b, alive, ready_status, t_start) -> dict:
    kill_t = state["kill_t"]
    failed = [r for r in records if "error" in r]
    non_200 = [r for r in records if "status" in r and not r["ok"]]
    per_conn: dict[str, int] = {}
    for r in failed:
        per_conn[r["conn"]] = per_conn.get(r["conn"], 0) + 1
    late = [r for r in failed if kill_t is None or r["t_done"] - kill_t > FAILURE_WINDOW_S or r["t_done"] < kill_t]
    in_flight_at_kill = sum(1 for r in records if kill_t is not None and r["t_send"] <= kill_t < r["t_done"])
    after = [r for r in records if r["phase"] == "after"]
    served_cpu = None if cpu_a is None or cpu_b is None else cpu_b - cpu_a
    checks = {
        "worker killed": kill_t is not None,
        "at most one failure per connection (the request in flight)": all(n <= 1 for n in per_conn.values()),
        f"failures only within {FAILURE_WINDOW_S:g} s of the kill": not late,
        "failures at most the connections": len(failed) <= args.concurrency,
        "no non-200 answer": not non_200,
        "worker replaced": state["replacement"] is not None and state["replacement"] in workers_end,
        f"{WORKERS} workers at the end": len(workers_end) == WORKERS,
        "replacement served (CPU time rose)": served_cpu is not None and served_cpu >= SERVING_CPU_S,
        "after the kill every request answered": bool(after) and all(r["ok"] for r in after),
        "server alive and ready": alive and ready_status == 200,
    }
    result = {
        "config": {
            "concurrency": args.concurrency,
            "before_s": args.before,
            "after_s": args.after,
            "workers": WORKERS,
            "seed": args.seed,
            "host": HOST,
        },
        "workers_before": before,
        "killed": victim,
        "replacement": state["replacement"],
        "workers_end": workers_end,
        "kill_at_s": None if kill_t is None else kill_t - t_start,
        "replacement_up_after_s": None
        if state["replaced_t"] is None or kill_t is None
        else state["replaced_t"] - kill_t,
        "requests_sent": len(records),
        "answered_200": sum(1 for r in records if r["ok"]),
        "failed": len(failed),
        "non_200": len(non_200),
        "in_flight_at_kill": in_flight_at_kill,
        "failed_connections": sorted(per_conn),
        "failure_errors": sorted({r["error"] for r in failed}),
        "after_phase_requests": len(after),
        "replacement_cpu_s_in_after_phase": served_cpu,
        "checks": checks,
        "passed": all(checks.values()),
    }
    return result


def _f(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def print_result(result: dict) -> None:
    print()
    print(
        f"requests sent {result['requests_sent']}, answered 200 {result['answered_200']}, failed {result['failed']} "
        f"(in flight at the kill: {result['in_flight_at_kill']}), non-200 {result['non_200']}"
    )
    if result["failure_errors"]:
        print(f"failures: {', '.join(result['failure_errors'])}")
    up = result["replacement_up_after_s"]
    print(
        f"killed worker {result['killed']}; replacement {result['replacement']}"
        + ("" if up is None else f" up {up:.2f} s after the kill")
        + f"; workers at the end {result['workers_end']}; after the kill {result['after_phase_requests']} requests, "
        f"replacement CPU {_f(result['replacement_cpu_s_in_after_phase'])} s"
    )
    for name, ok in result["checks"].items():
        print(f"  {'PASS' if ok else 'FAIL'}  {name}")
    print("fault check " + ("PASSED" if result["passed"] else "FAILED"))


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--concurrency", type=int, default=8, help="keep-alive connections (default 8)")
    ap.add_argument("--before", type=float, default=3.0, help="seconds of load before the kill (default 3)")
    ap.add_argument("--after", type=float, default=4.0, help="seconds of load once the replacement is up (default 4)")
    ap.add_argument("--replace-timeout", type=float, default=30.0, help="most seconds to wait for the replacement")
    ap.add_argument("--seed", type=int, default=20240613)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="JSON result (default bench/results/fault.json)")
    args = ap.parse_args(argv)
    if args.concurrency < 1 or args.before <= 0 or args.after <= 0 or args.replace_timeout <= 0:
        ap.error("--concurrency >= 1, --before, --after and --replace-timeout > 0")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        with signals_interrupt():
            result = run(args)
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    print_result(result)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0 if result["passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
