#!/usr/bin/env python3
"""Near poses against the independent reference, at scale (``make verify``).

Run from the repository root::

    python bench/verify.py [--pairs 24000] [--seed 18] [--out bench/results/verify.json]

The same comparison as tests/service/test_near_reference.py on more pairs: seeded near pairs
(positions uniform in [-3, 3]^2 m, headings uniform in [-pi, pi)) spread evenly over the six
tunings of tests/reference/compare.py (rate bound alone, rate and acceleration, acceleration
alone; c = 1 and "auto"), each planned by POST /plan (the app in-process, its lifespan running,
two samples per answer) and compared with the reference's best CSC or zero-junction CCC path
(tests/reference: its own quadrature and dense scans in turn length).  An answer counts as
longer when it exceeds the reference by more than 1e-9 relative; every answer is also
re-integrated by the reference's quadrature (goal to 1e-9 m).  Prints a summary and writes it
to a JSON file (bench/results/ is gitignored); exits 1 if any answer is longer or misses its goal.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
for path in (ROOT, ROOT / "tests"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

import numpy as np  # noqa: E402

DEFAULT_OUT = ROOT / "bench" / "results" / "verify.json"
POS_TOL = 1e-9  # m (k_max = 1): the goal reached by the reference's re-integration
HEAD_TOL = 1e-9  # rad


def _git_commit():
    try:
        return (
            subprocess.run(
                ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.SubprocessError):
        return None


def _body(start, goal, rate, accel, c) -> dict:
    limits = {"max_curvature": 1.0}
    if rate is not None:
        limits["max_curvature_rate"] = rate
    if accel is not None:
        limits["max_curvature_accel"] = accel
    pose = lambda r: {"x": float(r[0]), "y": float(r[1]), "heading": float(r[2])}  # noqa: E731
    return {"start": pose(start), "goal": pose(goal), "limits": limits, "shape": {"c": c}, "sampling": {"count": 2}}


def verify_tuning(client, tuning, starts, goals) -> dict:
    """Plan every pair through /plan and compare with the reference: the figures of one tuning."""
    from reference.compare import REL_TOL, Reference
    from reference.turns import integrate_segments

    from smoothpath.core.shapes.tuning import Limits, tune

    t0 = time.perf_counter()
    answers = []
    for s, g in zip(starts, goals):
        r = client.post("/plan", json=_body(s, g, *tuning))
        if r.status_code != 200:
            raise SystemExit(f"verify: /plan answered {r.status_code} for {s.tolist()} -> {g.tolist()}: {r.text}")
        answers.append(r.json())
    t_plan = time.perf_counter() - t0
    lengths = np.array([a["length"] for a in answers])
    c = answers[0]["parameters"]["c"]
    missed_goal = 0
    for s, g, a in zip(starts, goals, answers):
        x, y, th = integrate_segments(a["segments"], s, c)
        if not (
            math.hypot(x - g[0], y - g[1]) <= POS_TOL
            and abs(math.remainder(th - g[2], 2 * math.pi)) <= HEAD_TOL
            and a["checks"]["within_limits"]
        ):
            missed_goal += 1
    t0 = time.perf_counter()
    best, words, _ = Reference(tune(Limits(1.0, tuning[0], tuning[1]), tuning[2])).best(
        starts, goals, budget=lengths / (1.0 + REL_TOL)
    )
    t_ref = time.perf_counter() - t0
    longer = np.flatnonzero(lengths > best * (1.0 + REL_TOL))
    ratio = lengths[longer] / best[longer]
    return {
        "limits": {"max_curvature": 1.0, "max_curvature_rate": tuning[0], "max_curvature_accel": tuning[1]},
        "c": tuning[2],
        "c_effective": c,
        "pairs": int(len(starts)),
        "longer": int(longer.size),
        "longer_by_10_percent": int(np.sum(ratio > 1.1)),
        "worst_ratio": float(ratio.max()) if ratio.size else 1.0,
        "missed_goal": missed_goal,
        "plan_s": round(t_plan, 2),
        "reference_s": round(t_ref, 2),
        "examples": [
            {
                "start": starts[i].tolist(),
                "goal": goals[i].tolist(),
                "length": float(lengths[i]),
                "reference": float(best[i]),
                "reference_word": words[i],
            }
            for i in longer[:5]
        ],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=24_000, help="near pairs in all (spread over the six tunings)")
    ap.add_argument("--seed", type=int, default=18, help="seed of the pairs (tuning k uses seed * 1000 + k)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="JSON output")
    args = ap.parse_args(argv)
    given = sys.argv[1:] if argv is None else list(argv)

    from fastapi.testclient import TestClient
    from reference.compare import BOX, REL_TOL, TUNINGS, near_pairs

    from smoothpath.service.app import create_app
    from smoothpath.service.settings import Settings

    per = -(-args.pairs // len(TUNINGS))
    began = time.perf_counter()
    result = {
        "command": "make verify" + (f" VERIFY_ARGS='{' '.join(given)}'" if given else ""),
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "git_commit": _git_commit(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "pairs_per_tuning": per,
        "seed": args.seed,
        "positions_m": [-BOX, BOX],
        "rel_tol": REL_TOL,
        "tunings": [],
    }
    print(f"verify: {per * len(TUNINGS)} near pairs ({per} per tuning), seed {args.seed}", flush=True)
    app = create_app(Settings())
    with TestClient(app, raise_server_exceptions=False) as client:
        for k, tuning in enumerate(TUNINGS):
            starts, goals = near_pairs(args.seed * 1000 + k, per)
            row = verify_tuning(client, tuning, starts, goals)
            result["tunings"].append(row)
            print(
                f"  rate {tuning[0]!s:>4}  accel {tuning[1]!s:>4}  c {tuning[2]!s:>4}: {row['pairs']} pairs, "
                f"{row['longer']} longer than the reference (worst {row['worst_ratio']:.4f}), "
                f"{row['missed_goal']} off the goal  [/plan {row['plan_s']} s, reference {row['reference_s']} s]",
                flush=True,
            )
    total = sum(r["pairs"] for r in result["tunings"])
    longer = sum(r["longer"] for r in result["tunings"])
    missed = sum(r["missed_goal"] for r in result["tunings"])
    result.update(pairs=total, longer=longer, missed_goal=missed, elapsed_s=round(time.perf_counter() - began, 1))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(
        f"verify: {total} pairs, {longer} answers longer than the reference by more than {REL_TOL:g} relative, "
        f"{missed} off the goal; {result['elapsed_s']} s; written to {out}"
    )
    return 0 if longer == 0 and missed == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
