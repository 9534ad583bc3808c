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
to a JSON file (bench/results/ is gitignored).  Then (``--symmetry-pairs``, 2000 per tuning by
default) near pairs of six tunings with long transitions (4.2 to 22 turning radii, bump and ramp)
planned both ways through POST /plan/batch: A -> B and B -> A with both headings turned by pi
(the same path driven backwards), whose shortest lengths are the same.  Then (``--exact-cases``,
4000 by default) seeded random requests of tests/reference/reintegrate.py (k_max over two
decades, rate and acceleration bounds or none, c, both families; poses near, far, straight ahead,
at the start, a hair away; a fifth through via points) by POST /plan, each re-integrated from its
segments by the documented laws (no code of core's): goal and via points to 1e-9 of the scale,
heading to 1e-9 rad, bounds kept.  Then (``--world-cases``, 400 by default) seeded random worlds
of tests/reference/clearance.py (boxes and polygons, a keep-in square, clearances of 0 to 2 m, via
points) by POST /plan, each path checked by independent geometry (its re-integrated chords'
distances by shapely: the clearance kept, ``min_clearance`` sound) or refused with a 422
``no_path``.  Exits 1 if any answer is longer than the reference, misses its goal, a pair's two
lengths differ by more than 1e-9, or a random case or world fails its check.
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


#: Tunings of the symmetry check (limits 1, rate, accel; c; family): full transitions from 4.2 to
#: 22 turning radii (docs/near-poses.md: the three-small-turn box scaled to them).
SYMMETRY_TUNINGS = (
    (1.0, 0.5, "auto", "bump"),
    (1.0, 0.5, 2.5, "bump"),
    (0.3, None, 2.5, "bump"),
    (0.1, None, "auto", "bump"),
    (1.0, 0.5, 8.0, "bump"),
    (0.05, 0.5, "auto", "ramp"),
)
SYMMETRY_TOL = 1e-9  # relative
SYMMETRY_BATCH = 1000  # items per POST /plan/batch (a pair's two ways in one)


def verify_symmetry(client, tuning, pairs: int, seed: int) -> dict:
    """Near pairs of one long-transition tuning both ways (A -> B, and B -> A with both headings
    turned by pi: the same path driven backwards) through POST /plan/batch: the two lengths of
    a pair are the same when both answers are the shortest (tests/core/test_long_transition_roots.py)."""
    from reference.compare import near_disc_pairs

    from smoothpath.core.geometry.table_cache import PoseTableCache
    from smoothpath.core.shapes.tuning import Limits, tune
    from smoothpath.core.words.fast_csc import FAR_FACTOR

    rate, accel, c, family = tuning
    tuned = tune(Limits(1.0, rate, accel), c, family)
    reach = PoseTableCache().get(tuned).reach
    starts, goals = near_disc_pairs(FAR_FACTOR * reach, pairs, seed)
    turn = np.array([0.0, 0.0, math.pi])
    items = []
    for s, g in zip(starts, goals):
        for x, y in ((s, g), (g + turn, s + turn)):
            body = _body(x, y, rate, accel, c)
            body["shape"]["family"] = family
            del body["sampling"]
            items.append(body)
    t0 = time.perf_counter()
    lengths = np.empty(len(items))
    for first in range(0, len(items), SYMMETRY_BATCH):  # (each batch well within the solve budget)
        r = client.post("/plan/batch", json={"items": items[first : first + SYMMETRY_BATCH], "format": "columnar"})
        if r.status_code != 200:
            raise SystemExit(f"verify: /plan/batch answered {r.status_code}: {r.text[:300]}")
        answer = r.json()
        if answer["errors"]:
            raise SystemExit(f"verify: /plan/batch item errors: {answer['errors'][:3]}")
        lengths[first + np.asarray(answer["rows"]["index"])] = answer["rows"]["length"]
    there, back = lengths[0::2], lengths[1::2]
    rel = np.abs(there - back) / np.minimum(there, back)
    differ = np.flatnonzero(rel > SYMMETRY_TOL)
    return {
        "limits": {"max_curvature": 1.0, "max_curvature_rate": rate, "max_curvature_accel": accel},
        "c": c,
        "family": family,
        "transition_length": tuned.transition_length,
        "pairs": pairs,
        "differ": int(differ.size),
        "worst_rel": float(rel.max()),
        "batch_s": round(time.perf_counter() - t0, 2),
        "examples": [
            {"start": starts[i].tolist(), "goal": goals[i].tolist(), "there": there[i], "back": back[i]}
            for i in differ[:5]
        ],
    }


def _random_requests(client, cases: int, seed: int, draw, check, refusal) -> dict:
    """``cases`` seeded random /plan requests (``draw(rng)``: a body, or None to draw again), each
    answer checked by ``check(body, answer)`` (a list of problems); a non-200 answer is counted by
    ``refusal(status, answer)`` (its key among the expected refusals, or None: a failure)."""
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    planned, failed, refused, examples, answers = 0, 0, {}, [], []
    done = 0
    while done < cases:
        body = draw(rng)
        if body is None:
            continue
        done += 1
        r = client.post("/plan", json=body)
        answer = r.json()
        if r.status_code != 200:
            key = refusal(r.status_code, answer)
            if key is None:
                failed += 1
                examples.append({"body": body, "status": r.status_code, "answer": answer})
            else:
                refused[key] = refused.get(key, 0) + 1
            continue
        planned += 1
        answers.append((body, answer))
        problems = check(body, answer)
        if problems:
            failed += 1
            if len(examples) < 5:
                examples.append({"body": body, "problems": problems})
    row = {"cases": cases, "seed": seed, "planned": planned, "refused": refused, "failed": failed}
    row.update(elapsed_s=round(time.perf_counter() - t0, 1), examples=examples[:5])
    return row, answers


def verify_exact(client, cases: int, seed: int) -> dict:
    """Seeded random /plan requests (tests/reference/reintegrate.random_case), each answer checked by
    independent re-integration (reintegrate.check_answer); a 422 (a tuning past the documented
    bound, or poses too far apart to represent) is counted apart, by its field."""
    from reference.reintegrate import check_answer, random_case

    row, answers = _random_requests(
        client, cases, seed, random_case, check_answer, lambda status, a: a.get("field") if status == 422 else None
    )
    families: dict = {}
    for body, _ in answers:
        families[body["shape"]["family"]] = families.get(body["shape"]["family"], 0) + 1
    row["families"] = families
    return row


def verify_worlds(client, cases: int, seed: int) -> dict:
    """Seeded random worlds (tests/reference/clearance.random_world_case), each answer checked by
    independent geometry (clearance.check_clearance); a 422 ``no_path`` is counted apart."""
    from reference.clearance import check_clearance, random_world_case

    row, answers = _random_requests(
        client,
        cases,
        seed,
        random_world_case,
        check_clearance,
        lambda status, a: "no_path" if status == 422 and a.get("code") == "no_path" else None,
    )
    row["no_path"] = row["refused"].get("no_path", 0)
    margins = [a["checks"]["min_clearance"] - b["clearance"] for b, a in answers]
    row["least_margin_m"] = min(margins) if margins else None
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=24_000, help="near pairs in all (spread over the six tunings)")
    ap.add_argument("--seed", type=int, default=18, help="seed of the pairs (tuning k uses seed * 1000 + k)")
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="JSON output")
    ap.add_argument(
        "--symmetry-pairs",
        type=int,
        default=2000,
        help="near pairs per long-transition tuning planned both ways (0: no symmetry check)",
    )
    ap.add_argument(
        "--exact-cases",
        type=int,
        default=4000,
        help="random requests re-integrated independently (0: no such check)",
    )
    ap.add_argument(
        "--world-cases",
        type=int,
        default=400,
        help="random worlds of obstacles checked by independent geometry (0: no such check)",
    )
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
        result["symmetry"] = []
        for k, tuning in enumerate(SYMMETRY_TUNINGS if args.symmetry_pairs > 0 else ()):
            row = verify_symmetry(client, tuning, args.symmetry_pairs, args.seed * 1000 + 500 + k)
            result["symmetry"].append(row)
            print(
                f"  both ways: rate {tuning[0]!s:>4}  accel {tuning[1]!s:>4}  c {tuning[2]!s:>4}  {tuning[3]} "
                f"(L1 {row['transition_length']:.1f}): {row['pairs']} pairs, {row['differ']} of different lengths "
                f"(worst {row['worst_rel']:.2g} relative)  [/plan/batch {row['batch_s']} s]",
                flush=True,
            )
        result["exact"] = None
        if args.exact_cases > 0:
            row = verify_exact(client, args.exact_cases, args.seed * 1000 + 900)
            result["exact"] = row
            print(
                f"  random tunings and poses: {row['cases']} requests, {row['planned']} planned "
                f"({', '.join(f'{n} {f}' for f, n in sorted(row['families'].items()))}), refused {row['refused']}, "
                f"{row['failed']} failing the independent re-integration  [{row['elapsed_s']} s]",
                flush=True,
            )
        result["worlds"] = None
        if args.world_cases > 0:
            row = verify_worlds(client, args.world_cases, args.seed * 1000 + 950)
            result["worlds"] = row
            print(
                f"  random worlds of obstacles: {row['cases']} requests, {row['planned']} planned, "
                f"{row['no_path']} no_path, {row['failed']} failing the independent geometry "
                f"(least min_clearance - clearance {row['least_margin_m']})  [{row['elapsed_s']} s]",
                flush=True,
            )
    total = sum(r["pairs"] for r in result["tunings"])
    longer = sum(r["longer"] for r in result["tunings"])
    missed = sum(r["missed_goal"] for r in result["tunings"])
    differ = sum(r["differ"] for r in result["symmetry"])
    inexact = result["exact"]["failed"] if result["exact"] else 0
    unclear = result["worlds"]["failed"] if result["worlds"] else 0
    result.update(
        pairs=total,
        longer=longer,
        missed_goal=missed,
        differ=differ,
        inexact=inexact,
        unclear=unclear,
        elapsed_s=round(time.perf_counter() - began, 1),
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(
        f"verify: {total} pairs, {longer} answers longer than the reference by more than {REL_TOL:g} relative, "
        f"{missed} off the goal; {differ} pairs of long transitions of different lengths both ways; "
        f"{inexact} random requests failing the independent re-integration; {unclear} random worlds failing "
        f"the independent geometry; {result['elapsed_s']} s; written to {out}"
    )
    return 0 if longer == 0 and missed == 0 and differ == 0 and inexact == 0 and unclear == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
