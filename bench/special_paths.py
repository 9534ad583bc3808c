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
* ``malloc`` (SMOOTHPATH_MALLOC_THRESHOLD_MB=0): server CPU per /plan/batch call.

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
}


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
            env = VARIANTS[name][0]
            fig = run_load(env, args.duration)
            runs[name].append(fig)
            print(
                f"round {r + 1} {name:<28} plan {fig['plan']['requests_per_s']:7.0f} req/s, p99 "
                f"{fig['plan']['p99']:6.1f} ms, {fig['plan']['server_cpu_ms_per_request']:.3f} ms CPU/req; "
                f"batch {fig['batch']['server_cpu_ms_per_request']:.1f} ms CPU/call",
                flush=True,
            )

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
