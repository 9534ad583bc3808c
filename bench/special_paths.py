#!/usr/bin/env python3
"""What each runtime special path of the service saves, measured (``make special-paths``).

Each special path has a setting that turns it off (docs/operations.md).  This runs
``bench/load.py`` (the real server, 2 workers, real sockets, a closed loop of 32 connections)
with every path on, and with each one off in turn, ``--rounds`` times interleaved (all
variants once, then all again, each round starting one variant later), and reports per
variant the medians over the rounds of: requests/s, the p99 latency, the server CPU per
request (the figure least sensitive to other load on the machine) and, for the batch phase,
the server CPU per /plan/batch call.  Each path is judged on the figure it was made for:

* ``fast_path`` (SMOOTHPATH_FAST_PATH=0): server CPU per /plan;
* ``inline`` (SMOOTHPATH_PLAN_INLINE_SAMPLES=0): server CPU per /plan;
* ``plan_threads`` (SMOOTHPATH_PLAN_THREADS=0, with inline solving off too, since the plan
  threads take what is not solved inline): /plan requests/s and p99 against inline off alone;
* ``malloc`` (SMOOTHPATH_MALLOC_THRESHOLD_MB=0): server CPU per /plan/batch call;
* ``gc_pause`` (SMOOTHPATH_GC_PAUSE=0): server CPU per call of make bench figure 8's batch of
  10 000 items (one worker; the time per item beside it);
* ``streaming`` (SMOOTHPATH_STREAM_PIECE_KB=0; not a special path, how a large answer is
  framed, measured here all the same): the time per item of that batch, request sent to last
  byte received (it saves time, not CPU).

The saving is (figure with the path off - figure with it on) / figure with it off, for a
cost (CPU, latency), and (on - off) / on for requests/s; the JSON (``--out``, default
bench/results/special_paths.json) holds every run.

    python bench/special_paths.py [--rounds 3] [--duration 8] [--variants "inline off,malloc off"]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "bench" / "results" / "special_paths.json"

#: name -> (environment of the variant, the phase and figure it is judged on, the baseline variant)
VARIANTS = {
    "all on": ({}, None, None),
    "fast_path off": ({"SMOOTHPATH_FAST_PATH": "0"}, ("plan", "server_cpu_ms_per_request"), "all on"),
    "inline off": ({"SMOOTHPATH_PLAN_INLINE_SAMPLES": "0"}, ("plan", "server_cpu_ms_per_request"), "all on"),
    "inline and plan_threads off": (
        {"SMOOTHPATH_PLAN_INLINE_SAMPLES": "0", "SMOOTHPATH_PLAN_THREADS": "0"},
        ("plan", "requests_per_s"),
        "inline off",
    ),
    "malloc off": ({"SMOOTHPATH_MALLOC_THRESHOLD_MB": "0"}, ("batch", "server_cpu_ms_per_request"), "all on"),
    "gc_pause off": ({"SMOOTHPATH_GC_PAUSE": "0"}, ("batch10k", "server_cpu_ms_per_request"), "all on"),
    "streaming off": ({"SMOOTHPATH_STREAM_PIECE_KB": "0"}, ("batch10k", "per_item_us"), "all on"),
}
#: The batch10k phase: POST /plan/batch of this many items (make bench figure 8's list case), one
#: worker, this many requests after a warm-up one.
BATCH10K_ITEMS = 10_000
BATCH10K_REQUESTS = 5


def _figures(result: dict) -> dict:
    out = {}
    for phase in result["phases"]:
        out[phase["phase"].split()[0]] = {
            "requests_per_s": phase["requests_per_s"],
            "p99": phase["latency_ms"]["p99"],
            "server_cpu_ms_per_request": phase["server_cpu_ms_per_request"],
            "errors": phase["errors"],
            "connections": phase["server_connections_per_process"],
        }
    return out


def run_load(env: dict, duration: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "load.json"
        subprocess.run(
            [sys.executable, str(ROOT / "bench" / "load.py"), "--duration", str(duration), "--out", str(out)],
            env={**os.environ, **env},
            check=True,
            cwd=ROOT,
            stdout=subprocess.DEVNULL,
        )
        return _figures(json.loads(out.read_text()))


def run_batch10k(env: dict) -> dict:
    """make bench figure 8's 10 000-item list batch (bench/run.py's queries and items): the real
    server with one worker, the body encoded once, BATCH10K_REQUESTS requests after a warm-up;
    the median time per item (request sent to last byte received) and the worker's CPU per call."""
    import asyncio
    import time

    sys.path.insert(0, str(ROOT / "bench"))
    import numpy as np
    import run as bench_run
    from raw_http import RawClient
    from server_process import ServiceProcess, cpu_seconds, free_port

    rows = bench_run.random_queries(np.random.default_rng(20240613), BATCH10K_ITEMS)
    body = json.dumps({"items": bench_run._batch_items(rows)}).encode()
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            server = ServiceProcess(free_port(), 1, Path(tmp) / "server.log")
            try:
                server.wait_ready(60)

                async def go() -> tuple[list[float], float]:
                    client = RawClient(server.port)
                    try:
                        status, _ = await client.post("/plan/batch", body)
                        assert status == 200, status
                        cpu0 = cpu_seconds(server.process.pid) or 0.0
                        times = []
                        for _ in range(BATCH10K_REQUESTS):
                            t0 = time.perf_counter()
                            status, _ = await client.post("/plan/batch", body)
                            times.append(time.perf_counter() - t0)
                            assert status == 200, status
                        return times, (cpu_seconds(server.process.pid) or 0.0) - cpu0
                    finally:
                        await client.close()

                times, cpu = asyncio.run(go())
            finally:
                server.stop()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return {
        "per_item_us": statistics.median(times) / BATCH10K_ITEMS * 1e6,
        "server_cpu_ms_per_request": cpu / BATCH10K_REQUESTS * 1e3,
    }


def saving(on: float, off: float, figure: str) -> float:
    """The share of the figure the path saves (positive: the path helps)."""
    if figure == "requests_per_s":
        return (on - off) / on
    return (off - on) / off


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=8.0, help="seconds per load phase (default 8)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument(
        "--variants", default="", help="comma-separated names of VARIANTS to run (their baselines too; default all)"
    )
    args = ap.parse_args()
    chosen = [v.strip() for v in args.variants.split(",") if v.strip()] or list(VARIANTS)
    unknown = [v for v in chosen if v not in VARIANTS]
    if unknown:
        ap.error(f"unknown variants {unknown}; known: {list(VARIANTS)}")
    names = [n for n in VARIANTS if n in chosen or any(VARIANTS[c][2] == n for c in chosen)]
    runs: dict[str, list] = {name: [] for name in names}
    for r in range(args.rounds):
        # each round starts one variant later: a drift of the machine's speed within a round falls
        # on every variant in turn, not always on the last ones
        for name in names[r % len(names) :] + names[: r % len(names)]:
            env, judged, _ = VARIANTS[name]
            needs = {VARIANTS[c][1][0] for c in chosen if VARIANTS[c][1] and name in (c, VARIANTS[c][2])}
            fig = {}
            if needs - {"batch10k"}:
                fig.update(run_load(env, args.duration))
                print(
                    f"round {r + 1} {name:<28} plan {fig['plan']['requests_per_s']:7.0f} req/s, p99 "
                    f"{fig['plan']['p99']:6.1f} ms, {fig['plan']['server_cpu_ms_per_request']:.3f} ms CPU/req; "
                    f"batch {fig['batch']['server_cpu_ms_per_request']:.1f} ms CPU/call",
                    flush=True,
                )
            if "batch10k" in needs:
                fig["batch10k"] = run_batch10k(env)
                print(
                    f"round {r + 1} {name:<28} batch of {BATCH10K_ITEMS}: "
                    f"{fig['batch10k']['per_item_us']:.1f} us/item, "
                    f"{fig['batch10k']['server_cpu_ms_per_request']:.0f} ms CPU/call",
                    flush=True,
                )
            runs[name].append(fig)

    def median(name: str, phase: str, figure: str) -> float:
        return statistics.median(run[phase][figure] for run in runs[name])

    report = {}
    print(f"\n{'special path off':<28} {'judged on':<34} {'on':>9} {'off':>9} {'saves':>7}")
    for name in names:
        _, judged, base = VARIANTS[name]
        if judged is None:
            continue
        phase, figure = judged
        on, off = median(base, phase, figure), median(name, phase, figure)
        share = saving(on, off, figure)
        report[name] = {"phase": phase, "figure": figure, "baseline": base, "on": on, "off": off, "saves": share}
        print(f"{name:<28} {phase + ' ' + figure:<34} {on:9.3f} {off:9.3f} {100 * share:6.1f}%")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {
                "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
                "rounds": args.rounds,
                "duration_s": args.duration,
                "report": report,
                "runs": runs,
            },
            indent=2,
        )
        + "\n"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
