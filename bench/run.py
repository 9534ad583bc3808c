#!/usr/bin/env python3
"""smoothpath benchmark: solve times, quality against references, start-up, HTTP.

Run from the repository root::

    python bench/run.py [--quick] [--out bench/results/latest.json] [--seed N]

Not a test: it prints one section per figure, a summary table (figure, value,
unit, target, status) and writes every figure, plus machine information, to a
JSON file.  See bench/README.md for what each figure means.

Timing method: ``time.perf_counter`` around each call, a warm-up before every
timed loop, the garbage collector left on, every query repeated ``R`` times
(interleaved: all queries, then all queries again, ...); a query's time is the
median of its repeats, and the figures are the median and p95 of those over
the queries, in microseconds per query.
"""

from __future__ import annotations

import argparse
import asyncio
import datetime as _dt
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from smoothpath.core.checks import path_checks  # noqa: E402
from smoothpath.core.dubins import dubins_shortest, dubins_shortest_batch  # noqa: E402
from smoothpath.core.geometry.path import sample_positions  # noqa: E402
from smoothpath.core.geometry.table_cache import PoseTableCache  # noqa: E402
from smoothpath.core.planners.two_pose import plan_two_pose  # noqa: E402
from smoothpath.core.shapes.tuning import Limits, tune  # noqa: E402

REFERENCE_FILE = ROOT / "bench" / "cc-dubins-reference.json"
DEFAULT_OUT = ROOT / "bench" / "results" / "latest.json"

#: Project targets (upper bounds).
TARGET_SOLVE_US = 100.0
TARGET_SOLVE_SAMPLES_US = 300.0
TARGET_BATCH_US = 3.0
TARGET_STARTUP_S = 1.0
TARGET_RSS_MB = 200.0
#: The ramp family (issue 21, docs/ramp.md), k_max = 1, sigma = 1: without rho, the median of
#: ramp/clothoid and the share of queries longer than the clothoid planner by more than
#: RAMP_LONGER_REL; at rho = 10, the median and the worst ramp/clothoid; and the core batch with
#: the ramp against the bump at the same bounds, in the same run.
TARGET_RAMP_CLOTHOID_MEDIAN = 1.0001
TARGET_RAMP_LONGER_SHARE = 0.01
RAMP_LONGER_REL = 1e-6
TARGET_RAMP_RHO10_MEDIAN = 1.008
TARGET_RAMP_RHO10_WORST = 1.3
TARGET_RAMP_BATCH_RATIO = 1.1
#: The ramp rows: name, and rho_max (None: absent), at k_max = 1 and sigma_max = 1.
RAMP_CASES = (("rho absent", None), ("rho=10", 10.0), ("rho=1", 1.0))
TARGET_CLIENT_RATIO = 1.10  # the client adds at most 10 % to the server time of a /plan (200 samples)

SAMPLE_COUNT = 200
BATCH_N = 10_000
NEAR_DISTANCE = 4.0  # m; a reference query with |p1 - p0| < 4 is "near"
CHECK_TOL = 1e-9  # m and rad, end errors of a valid path
HALF_WIDTH = 20.0  # m; positions uniform in [-20, 20]^2
LIMITS = Limits(1.0, 1.0)  # k_max = 1 1/m, sigma_max = 1 1/m^2
LIMITS_NO_RATE = Limits(1.0)
SHAPE_C = "auto"


# ------------------------------------------------------------------ helpers --
def stats_us(values_s) -> dict:
    """Median, p95, mean, min, max (microseconds) of times in seconds."""
    a = np.asarray(values_s, dtype=float) * 1e6
    return {
        "median_us": float(np.median(a)),
        "p95_us": float(np.percentile(a, 95)),
        "mean_us": float(a.mean()),
        "min_us": float(a.min()),
        "max_us": float(a.max()),
        "n": int(a.size),
    }


def dist_stats(values) -> dict:
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {"n": 0, "median": None, "p95": None, "max": None, "min": None, "mean": None}
    return {
        "n": int(a.size),
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "max": float(a.max()),
        "min": float(a.min()),
        "mean": float(a.mean()),
    }


def time_per_query(fn, queries, repeats: int, warmup: int, describe=None, slowest: int = 5) -> dict:
    """Per-query median over ``repeats`` interleaved passes; stats over the queries.

    With ``describe(query) -> dict`` the ``slowest`` queries are listed too.
    """
    for q in queries[:warmup]:
        fn(q)
    per = np.empty((repeats, len(queries)))
    clock = time.perf_counter
    for r in range(repeats):
        for i, q in enumerate(queries):
            t0 = clock()
            fn(q)
            per[r, i] = clock() - t0
    med = np.median(per, axis=0)
    out = stats_us(med)
    out["repeats"] = repeats
    out["warmup_calls"] = min(warmup, len(queries))
    if describe is not None:
        out["slowest"] = [
            {"index": int(i), "time_us": float(med[i] * 1e6), **describe(queries[i])}
            for i in np.argsort(med)[::-1][:slowest]
        ]
    return out


def random_queries(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 6) rows x0, y0, th0, x1, y1, th1: positions in [-20, 20]^2, headings in [-pi, pi)."""
    xy = rng.uniform(-HALF_WIDTH, HALF_WIDTH, size=(n, 4))
    th = rng.uniform(-math.pi, math.pi, size=(n, 2))
    return np.column_stack([xy[:, 0], xy[:, 1], th[:, 0], xy[:, 2], xy[:, 3], th[:, 1]])


def as_poses(rows: np.ndarray) -> list:
    return [((float(r[0]), float(r[1]), float(r[2])), (float(r[3]), float(r[4]), float(r[5]))) for r in rows]


def finite_or_none(obj):
    """Replace NaN / inf by None, recursively, so the JSON is strict."""
    if isinstance(obj, dict):
        return {str(k): finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_none(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def machine_info() -> dict:
    info = {
        "date_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "python": sys.version.split()[0],
        "python_implementation": platform.python_implementation(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
    }
    try:
        info["cpu_affinity"] = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        info["cpu_affinity"] = None
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu_model"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    for mod in ("scipy", "fastapi", "httpx", "ompl"):
        try:
            m = __import__(mod)
            info[mod] = getattr(m, "__version__", "installed")
        except Exception:  # noqa: BLE001 - only informative
            info[mod] = None
    try:
        info["git_commit"] = (
            subprocess.run(
                ["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10
            ).stdout.strip()
            or None
        )
    except Exception:  # noqa: BLE001
        info["git_commit"] = None
    return info


def section(title: str) -> None:
    print(f"\n== {title} " + "=" * max(0, 74 - len(title)), flush=True)


# ------------------------------------------------------------------ figures --
def fig_tables() -> dict:
    """Cold tune + pose-table build (first time in this process), then warm look-ups."""
    cache = PoseTableCache()
    out = {}
    for name, lim in (("limits_k1_s1", LIMITS), ("limits_k1", LIMITS_NO_RATE)):
        t0 = time.perf_counter()
        tuning = tune(lim, SHAPE_C)
        t1 = time.perf_counter()
        cache.get(tuning)
        t2 = time.perf_counter()
        out[name] = {
            "tune_cold_us": (t1 - t0) * 1e6,
            "table_build_us": (t2 - t1) * 1e6,
            "c": tuning.c,
            "p_hat": tuning.p_hat,
            "q_hat": tuning.q_hat,
        }
    lookups = []
    for _ in range(200):
        t0 = time.perf_counter()
        cache.get(tune(LIMITS, SHAPE_C))
        lookups.append(time.perf_counter() - t0)
    out["tune_and_cache_get_warm"] = stats_us(lookups)
    return out, cache


def fig_solve(cache, poses, repeats, warmup) -> dict:
    out = {}
    for name, lim in (("limits_k1_s1", LIMITS), ("limits_k1", LIMITS_NO_RATE)):
        table = cache.get(tune(lim, SHAPE_C))
        out[name] = time_per_query(
            lambda q, t=table: plan_two_pose(t, q[0], q[1]),
            poses,
            repeats,
            warmup,
            describe=lambda q, t=table: describe_plan(t, q),
        )
        words = [plan_two_pose(table, q[0], q[1]).word for q in poses]
        out[name]["words"] = {w: words.count(w) for w in sorted(set(words))}
    return out


def describe_plan(table, q) -> dict:
    plan = plan_two_pose(table, q[0], q[1])
    return {
        "start": list(q[0]),
        "goal": list(q[1]),
        "word": plan.word,
        "distance_m": math.hypot(q[1][0] - q[0][0], q[1][1] - q[0][1]),
        "length": plan.length,
        "dubins_length": plan.dubins.length if plan.dubins else None,
    }


def fig_solve_samples(cache, poses, repeats, warmup, fresh=()) -> dict:
    table = cache.get(tune(LIMITS, SHAPE_C))

    def run(q):
        plan = plan_two_pose(table, q[0], q[1])
        plan.path.sample(sample_positions(plan.length, count=SAMPLE_COUNT))

    out = time_per_query(run, poses, repeats, warmup)
    out["samples"] = SAMPLE_COUNT
    # the same on queries seen once each (as a server sees them): the panel memo of
    # core.geometry.path hits only for transitions other paths share (the full rises and falls)
    if fresh:
        out["first_call"] = time_per_query(run, fresh, 1, 0)
    # the sampling alone, on precomputed plans
    plans = [plan_two_pose(table, q[0], q[1]) for q in poses]
    out["sampling_only"] = time_per_query(
        lambda p: p.path.sample(sample_positions(p.length, count=SAMPLE_COUNT)), plans, repeats, warmup
    )
    return out


def fig_smooth_batch(cache, rows, batch_repeats) -> dict:
    """smoothpath.core.planners.batch.solve_batch at N = 100, 1000, 10000: per-query time and the far share."""
    from smoothpath.core.planners.batch import solve_batch

    table = cache.get(tune(LIMITS, SHAPE_C))
    starts, goals = rows[:, :3], rows[:, 3:]
    solve_batch(table, starts[:100], goals[:100])  # warm-up
    out = {}
    for n in (100, 1000, BATCH_N):
        times, cpu = [], []
        for _ in range(max(1, batch_repeats if n < BATCH_N else 3)):
            t0, c0 = time.perf_counter(), time.process_time()
            res = solve_batch(table, starts[:n], goals[:n])
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        med = statistics.median(times)
        out[str(n)] = {
            "n_queries": n,
            "per_query_us": med / n * 1e6,
            "cpu_per_query_us": statistics.median(cpu) / n * 1e6,
            "vectorised_fraction": float(res.vector.mean()),
        }
    # what limits it: the far queries (one Newton run for all) and the near ones
    # (core.planners.near: grids and seeds for every candidate word), timed apart at N = 10000
    from smoothpath.core.words.fast_csc import FAR_FACTOR

    k = table.tuning.k_max
    dist = np.hypot(rows[:BATCH_N, 3] - rows[:BATCH_N, 0], rows[:BATCH_N, 4] - rows[:BATCH_N, 1]) * k
    far = dist > FAR_FACTOR * table.reach
    for name, sel in (("far", far), ("near", ~far)):
        idx = np.nonzero(sel)[0]
        cpu = []
        for _ in range(max(1, batch_repeats)):
            c0 = time.process_time()
            solve_batch(table, starts[idx], goals[idx])
            cpu.append(time.process_time() - c0)
        out[f"{name}_at_{BATCH_N}"] = {
            "n_queries": int(idx.size),
            "share": float(idx.size / BATCH_N),
            "cpu_per_query_us": statistics.median(cpu) / max(1, idx.size) * 1e6,
        }
    # as a service worker runs it: in a process of its own that sets glibc's malloc thresholds
    # first (service.allocator, at start-up as each worker does; the figures above are with
    # glibc's defaults, in this process)
    out[f"{BATCH_N} (service malloc)"] = _batch_in_service_process(rows[:BATCH_N], 5)
    # and the same fresh process with glibc's defaults, for comparison
    out[f"{BATCH_N} (fresh process, glibc malloc)"] = _batch_in_service_process(rows[:BATCH_N], 5, service=False)
    return out


_BATCH_CHILD = r"""
import json, statistics, sys, time
root, path, repeats, service = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"
sys.path[:0] = [root, root + "/bench"]
from smoothpath.service.allocator import set_malloc_thresholds
from smoothpath.service.settings import Settings
mb = Settings().malloc_threshold_mb if service else 0
applied = set_malloc_thresholds(mb)             # first, as a service worker does at start-up
import numpy as np
from run import LIMITS, SHAPE_C
from smoothpath.core.planners.batch import solve_batch
from smoothpath.core.geometry.table_cache import PoseTableCache
from smoothpath.core.shapes.tuning import tune
rows = np.load(path)
table = PoseTableCache().get(tune(LIMITS, SHAPE_C))
starts, goals = rows[:, :3], rows[:, 3:]
solve_batch(table, starts[:100], goals[:100])
solve_batch(table, starts, goals)               # warm the heap
times, cpu = [], []
for _ in range(repeats):
    t0, c0 = time.perf_counter(), time.process_time()
    res = solve_batch(table, starts, goals)
    times.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
n = rows.shape[0]
print(json.dumps({"n_queries": n, "malloc_threshold_mb": mb, "applied": applied, "repeats": repeats,
                  "per_query_us": statistics.median(times) / n * 1e6,
                  "cpu_per_query_us": statistics.median(cpu) / n * 1e6,
                  "vectorised_fraction": float(res.vector.mean())}))
"""


def _batch_in_service_process(rows, repeats: int, service: bool = True) -> dict:
    """solve_batch on ``rows`` in a child process with the service's malloc thresholds (or,
    ``service`` False, glibc's defaults)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "rows.npy")
        np.save(path, np.ascontiguousarray(rows))
        proc = subprocess.run(
            [sys.executable, "-c", _BATCH_CHILD, str(ROOT), path, str(repeats), "1" if service else "0"],
            capture_output=True,
            text=True,
            timeout=600,
            cwd=str(ROOT),
        )
    if proc.returncode != 0:
        return {"available": False, "error": proc.stderr.strip()[-2000:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _batch_references(R: dict) -> tuple[float | None, float | None]:
    """The core batch (us/query) and OMPL's Dubins (us) figure 8's ratios are against: their medians
    over the measurements between its rounds, else figure 3's."""
    refs = (R.get("batch_http") or {}).get("references") or {}
    core = statistics.median(refs["core_us"]) if refs.get("core_us") else None
    ompl = statistics.median(refs["ompl_us"]) if refs.get("ompl_us") else None
    if core is None:
        core = R["smooth_batch"].get(f"{BATCH_N} (service malloc)", {}).get("per_query_us")
    if ompl is None and R["dubins"]["ompl"].get("available"):
        ompl = R["dubins"]["ompl"].get("median_us")
    return core, ompl


def round_ratio(v: dict, refs: dict, key: str) -> float | None:
    """Figure 8's ratio of a case to a reference: the median over the rounds of the round's time
    per item over the reference measured right after that round (``refs[key]``, one per round), so
    that a drift of the machine's speed between rounds falls on both; None without them."""
    times, ref = v.get("per_round_us") or [], refs.get(key) or []
    if not times or len(times) != len(ref):
        return None
    return statistics.median(t / r for t, r in zip(times, ref))


def _ompl_distance():
    """OMPL's Dubins distance (turning radius 1 m) of a query ((x0, y0, t0), (x1, y1, t1)): setX/setY/
    setYaw on two preallocated states, then distance(). Raises ImportError without OMPL."""
    import ompl.base as ob

    space = ob.DubinsStateSpace(1.0)
    a, b = space.allocState(), space.allocState()

    def ompl_distance(q):
        (x0, y0, t0), (x1, y1, t1) = q
        a.setX(x0), a.setY(y0), a.setYaw(t0)
        b.setX(x1), b.setY(y1), b.setYaw(t1)
        return space.distance(a, b)

    return ompl_distance


def fig_dubins(rows, poses, repeats, warmup, batch_repeats) -> dict:
    out = {}
    out["scalar"] = time_per_query(lambda q: dubins_shortest(q[0], q[1], 1.0), poses, repeats, warmup)
    # batch, at N = 10000 (and at the scalar N for comparison)
    cols = [np.ascontiguousarray(rows[:, j]) for j in range(6)]
    dubins_shortest_batch(*(c[:100] for c in cols), 1.0)  # warm-up
    for label, n in (("batch", BATCH_N), ("batch_small", len(poses))):
        sub = [c[:n] for c in cols]
        times = []
        for _ in range(batch_repeats):
            t0 = time.perf_counter()
            dubins_shortest_batch(*sub, 1.0)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        out[label] = {
            "n_queries": n,
            "repeats": batch_repeats,
            "call_median_ms": med * 1e3,
            "call_min_ms": min(times) * 1e3,
            "per_query_us": med / n * 1e6,
        }
    # OMPL
    try:
        ompl_distance = _ompl_distance()
    except Exception as exc:  # noqa: BLE001
        out["ompl"] = {"available": False, "error": f"{type(exc).__name__}: {exc}"}
        return out
    res = time_per_query(ompl_distance, poses, repeats, warmup)
    ours = np.array([dubins_shortest(q[0], q[1], 1.0).length for q in poses])
    ref = np.array([ompl_distance(q) for q in poses])
    res["available"] = True
    res["max_rel_diff_vs_ours"] = float(np.max(np.abs(ours - ref) / np.maximum(ref, 1.0)))
    res["note"] = "per query: setX/setY/setYaw on two preallocated states + distance()"
    out["ompl"] = res
    return out


def fig_quality(table_cache, n_ref: int) -> dict:
    with open(REFERENCE_FILE) as fh:
        ref = json.load(fh)
    queries = np.asarray(ref["queries"], dtype=float)[:n_ref]
    dub = np.asarray(ref["dubins_length"], dtype=float)[:n_ref]
    cc = np.asarray(ref["cc_dubins_length"]["1.0"], dtype=float)[:n_ref]
    tuning = tune(LIMITS, SHAPE_C)
    table = table_cache.get(tuning)
    ours = np.full(len(queries), np.nan)
    our_dubins = np.full(len(queries), np.nan)
    words = []
    failures = []
    for i, q in enumerate(queries):
        start, goal = tuple(map(float, q[:3])), tuple(map(float, q[3:]))
        try:
            plan = plan_two_pose(table, start, goal)
            chk = path_checks(plan.path, goal, tuning)
        except Exception as exc:  # noqa: BLE001 - every failure is reported
            failures.append({"index": i, "query": q.tolist(), "error": f"{type(exc).__name__}: {exc}"})
            words.append(None)
            continue
        ours[i] = plan.length
        our_dubins[i] = plan.dubins.length if plan.dubins is not None else np.nan
        words.append(plan.word)
        ok = chk["end_position_error"] <= CHECK_TOL and chk["end_heading_error"] <= CHECK_TOL and chk["within_limits"]
        if not ok:
            failures.append({"index": i, "query": q.tolist(), "word": plan.word, "checks": chk})
    dist = np.hypot(queries[:, 3] - queries[:, 0], queries[:, 4] - queries[:, 1])
    good = np.isfinite(ours)
    groups = {"all": good, "near": good & (dist < NEAR_DISTANCE), "far": good & (dist >= NEAR_DISTANCE)}
    out = {
        "n_queries": int(len(queries)),
        "sigma_max": 1.0,
        "k_max": 1.0,
        "c": tuning.c,
        "near_threshold_m": NEAR_DISTANCE,
        "valid": int(len(queries) - len(failures)),
        "invalid": len(failures),
        "failures": failures,
        "dubins_ref_max_abs_diff": float(np.nanmax(np.abs(our_dubins - dub))),
        "words": {w: words.count(w) for w in sorted(set(w for w in words if w))},
    }

    def worst(ratio, k=5):
        idx = [int(i) for i in np.argsort(np.where(good, ratio, -np.inf))[::-1][:k]]
        return [
            {
                "index": i,
                "query": queries[i].tolist(),
                "distance_m": float(dist[i]),
                "word": words[i],
                "ours": float(ours[i]),
                "clothoid": float(cc[i]),
                "dubins": float(dub[i]),
                "ratio": float(ratio[i]),
            }
            for i in idx
        ]

    with np.errstate(invalid="ignore"):
        out["worst_ours_over_clothoid"] = worst(ours / cc)
        out["worst_ours_over_dubins"] = worst(ours / dub)
    for g, m in groups.items():
        out[g] = {
            "n": int(m.sum()),
            "ours_over_dubins": dist_stats(ours[m] / dub[m]),
            "clothoid_over_dubins": dist_stats(cc[m] / dub[m]),
            "ours_over_clothoid": dist_stats(ours[m] / cc[m]),
            "ours_shorter_than_clothoid": int(np.sum(ours[m] < cc[m])),
        }
    return out


# start-up: a worker's process, measured from spawn to ready ---------------------
_STARTUP_CHILD = r"""
import sys, time
t_spawn = float(sys.argv[2])
t0 = time.perf_counter(); m0 = time.monotonic()
sys.path.insert(0, sys.argv[1])
import asyncio, json, math
import uvicorn  # noqa: F401  (a worker imports it)
from smoothpath.service.app import create_app
t_imp = time.perf_counter()
app = create_app()
t_app = time.perf_counter()

def rss():
    out = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(("VmRSS:", "VmHWM:")):
                out[line.split(":")[0]] = int(line.split()[1]) / 1024.0
    return out

async def main():
    async with app.router.lifespan_context(app):
        t_ready = time.perf_counter(); m_ready = time.monotonic()
        ready = bool(app.state.ready)
        rss_ready = rss()
        # warm-up, as a worker that has served requests: the bench shape, plans, samples
        from smoothpath.core.geometry.path import sample_positions
        from smoothpath.core.planners.two_pose import plan_two_pose
        from smoothpath.core.shapes.tuning import Limits, tune
        import numpy as np
        rng = np.random.default_rng(7)
        for lim in (Limits(1.0, 1.0), Limits(1.0)):
            table = app.state.cache.get(tune(lim, "auto"))
            for _ in range(50):
                x = rng.uniform(-20, 20, 4); h = rng.uniform(-math.pi, math.pi, 2)
                p = plan_two_pose(table, (x[0], x[1], h[0]), (x[2], x[3], h[1]))
                p.path.sample(sample_positions(p.length, count=200))
        rss_warm = rss()
    print(json.dumps({
        "spawn_to_ready_s": m_ready - t_spawn, "interpreter_start_s": m0 - t_spawn,
        "imports_s": t_imp - t0, "create_app_s": t_app - t_imp, "lifespan_s": t_ready - t_app,
        "ready": ready, "rss_ready_mb": rss_ready.get("VmRSS"), "rss_warm_mb": rss_warm.get("VmRSS"),
        "hwm_warm_mb": rss_warm.get("VmHWM")}))

asyncio.run(main())
"""


def fig_startup(runs: int) -> dict:
    results, errors = [], []
    for i in range(runs + 1):  # the first run is a warm-up (file cache)
        t_spawn = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-c", _STARTUP_CHILD, str(ROOT), repr(t_spawn)],
            capture_output=True,
            text=True,
            timeout=120,
            cwd=str(ROOT),
        )
        wall = time.monotonic() - t_spawn
        if proc.returncode != 0:
            errors.append(proc.stderr.strip()[-2000:])
            continue
        try:
            r = json.loads(proc.stdout.strip().splitlines()[-1])
        except (ValueError, IndexError):
            errors.append("bad child output: " + proc.stdout[-500:] + proc.stderr[-1500:])
            continue
        r["process_wall_s"] = wall
        if i > 0:
            results.append(r)
    if not results:
        return {"available": False, "errors": errors}
    keys = [k for k, v in results[0].items() if isinstance(v, float)]
    out = {
        "available": True,
        "runs": len(results),
        "warmup_runs": 1,
        "errors": errors,
        "ready": all(r["ready"] for r in results),
    }
    for k in keys:
        out[k] = float(statistics.median(r[k] for r in results if r.get(k) is not None))
    out["per_run"] = results
    return out


# HTTP ------------------------------------------------------------------------------
def route_list(app) -> list:
    """Sorted (path, METHOD) of the app: its route tree (included routers too) and its OpenAPI paths."""
    found = set()

    def walk(routes, prefix):
        for r in routes:
            path, methods = getattr(r, "path", None), getattr(r, "methods", None)
            if path is not None and methods:
                found.update((prefix + path, m.upper()) for m in methods)
            sub = getattr(r, "original_router", None) or getattr(r, "app", None)
            ctx = getattr(r, "include_context", None)
            sub_routes = getattr(sub, "routes", None)
            if sub_routes is not None and sub is not app:
                walk(sub_routes, prefix + (getattr(ctx, "prefix", "") or "") + (path or "" if methods is None else ""))

    walk(app.routes, "")
    try:
        for path, ops in app.openapi().get("paths", {}).items():
            found.update((path, m.upper()) for m in ops)
    except Exception:  # noqa: BLE001 - the route tree alone is enough
        pass
    return sorted(found)


def fig_http(poses, warmup: int) -> dict:
    from smoothpath.service.app import create_app

    app = create_app()
    routes = route_list(app)
    if ("/plan", "POST") not in routes:
        return {
            "available": False,
            "reason": "POST /plan is not a route of the app",
            "routes": [f"{m} {p}" for p, m in routes],
        }
    import httpx

    def body(q):
        (x0, y0, t0), (x1, y1, t1) = q
        return {
            "start": {"x": x0, "y": y0, "heading": t0},
            "goal": {"x": x1, "y": y1, "heading": t1},
            "limits": {"max_curvature": 1, "max_curvature_rate": 1},
        }

    async def go():
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://bench") as client:
                first = await client.post("/plan", json=body(poses[0]))
                if first.status_code != 200:
                    return {"available": True, "ok": False, "status": first.status_code, "error": first.text[:2000]}
                sample_keys = None
                try:
                    js = first.json()
                    sample_keys = sorted(js.keys()) if isinstance(js, dict) else None
                except ValueError:
                    pass
                for q in poses[:warmup]:
                    await client.post("/plan", json=body(q))
                times, bad, sizes, server_ms = [], [], [], []
                for i, q in enumerate(poses):
                    t0 = time.perf_counter()
                    r = await client.post("/plan", json=body(q))
                    times.append(time.perf_counter() - t0)
                    sizes.append(len(r.content))
                    if r.status_code == 200:
                        try:
                            v = r.json().get("solve_time_ms")
                            if isinstance(v, (int, float)):
                                server_ms.append(float(v))
                        except (ValueError, AttributeError):
                            pass
                    if r.status_code != 200 and len(bad) < 10:
                        bad.append({"index": i, "status": r.status_code, "error": r.text[:500]})
                res = stats_us(times)
                res.update(
                    {
                        "available": True,
                        "ok": not bad,
                        "non_200": bad,
                        "response_bytes_median": float(np.median(sizes)),
                        "response_keys": sample_keys,
                        "samples": "service default (200)",
                        "server_solve_time_ms_median": float(np.median(server_ms)) if server_ms else None,
                    }
                )
                return res

    return asyncio.run(go())


# waypoint routes ---------------------------------------------------------------------
def fig_routes(cache, runs: int, budget_s: float) -> dict:
    try:
        from smoothpath.core.planners.route import plan_route
    except Exception as exc:  # noqa: BLE001 - missing or broken module: not available
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    tuning = tune(LIMITS, SHAPE_C)
    table = cache.get(tuning)
    rng = np.random.default_rng(4242)

    def make(n_via):
        s = random_queries(rng, 1)[0]
        vias = rng.uniform(-HALF_WIDTH, HALF_WIDTH, size=(n_via, 2))
        return (
            (float(s[0]), float(s[1]), float(s[2])),
            [tuple(map(float, v)) for v in vias],
            (float(s[3]), float(s[4]), float(s[5])),
        )

    def length_of(res):
        for name in ("length",):
            if hasattr(res, name):
                return float(getattr(res, name))
        return float(res.path.length)

    out = {"available": True}
    try:
        start, vias, goal = make(3)
        plan_route(table, start, vias, goal)  # warm-up
    except Exception as exc:  # noqa: BLE001
        return {
            "available": False,
            "reason": f"plan_route raised {type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc()[-2000:],
        }
    for n_via in (10, 50):
        times, ratios, errors, valid = [], [], [], []
        spent = 0.0
        for _ in range(runs):
            if spent > budget_s:
                break
            start, vias, goal = make(n_via)
            t0 = time.perf_counter()
            try:
                res = plan_route(table, start, vias, goal)
            except Exception as exc:  # noqa: BLE001
                errors.append(f"{type(exc).__name__}: {exc}")
                spent += time.perf_counter() - t0
                continue
            dt = time.perf_counter() - t0
            spent += dt
            times.append(dt)
            try:
                ratios.append(length_of(res) / float(res.dubins_length))
            except Exception as exc:  # noqa: BLE001
                errors.append(f"ratio: {type(exc).__name__}: {exc}")
            path = getattr(res, "path", None)
            if path is not None and hasattr(path, "segments"):
                try:
                    chk = path_checks(path, goal, tuning)
                    valid.append(
                        bool(
                            chk["end_position_error"] <= CHECK_TOL
                            and chk["end_heading_error"] <= CHECK_TOL
                            and chk["within_limits"]
                        )
                    )
                except Exception as exc:  # noqa: BLE001
                    errors.append(f"checks: {type(exc).__name__}: {exc}")
        entry = {"via_points": n_via, "runs": len(times), "errors": errors}
        if times:
            entry.update({"median_ms": float(np.median(times)) * 1e3, "max_ms": float(np.max(times)) * 1e3})
        entry["length_over_dubins"] = dist_stats(ratios)
        entry["valid"] = f"{sum(valid)}/{len(valid)}" if valid else None
        out[f"via_{n_via}"] = entry
    return out


# POST /plan/batch end to end -------------------------------------------------------------
BATCH_HTTP_REPEATS = 9


def _batch_items(rows, sampling=None) -> list:
    out = []
    for r in rows:
        it = {
            "start": {"x": float(r[0]), "y": float(r[1]), "heading": float(r[2])},
            "goal": {"x": float(r[3]), "y": float(r[4]), "heading": float(r[5])},
            "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
        }
        if sampling is not None:
            it["sampling"] = sampling
        out.append(it)
    return out


def _vm(pid: int) -> dict:
    out = {}
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(("VmRSS", "VmHWM")):
                key, value = line.split(":")
                out[key] = int(value.split()[0]) / 1024.0
    except OSError:
        pass
    return out


def _gzip_cost(answers: dict) -> dict:
    """What gzip (the service's level, service.compression) costs and gains on the 10 000-item answers
    of this run: bytes before and after, and the CPU time of compressing them here (median of 3)."""
    import zlib

    from smoothpath.service.compression import GZIP_LEVEL

    out = {}
    for fmt, content in answers.items():
        times = []
        for _ in range(3):
            c0 = time.process_time()
            packer = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, 31)
            packed = packer.compress(content) + packer.flush()
            times.append(time.process_time() - c0)
        cpu = statistics.median(times)
        out[fmt] = {
            "bytes": len(content),
            "gzip_bytes": len(packed),
            "ratio": len(content) / len(packed),
            "cpu_ms": cpu * 1e3,
            "ns_per_byte": cpu / len(content) * 1e9,
            "breakeven_mb_per_s": (len(content) - len(packed)) / cpu / 1e6 if cpu > 0 else None,
        }
    return out


def fig_batch_http(rows, probe=None) -> dict:
    """POST /plan/batch over real HTTP: ``python -m service``, one uvicorn worker, loopback; the
    body encoded once before timing, request sent to last byte received (bench/raw_http.py),
    median of BATCH_HTTP_REPEATS rounds (one request per case each) after a warm-up request per
    case; the worker's peak RSS after each case's warm-up.  ``probe()`` (the references: a dict of
    numbers) is called after every round; its values are in ``references``, one list per key."""
    sys.path.insert(0, str(ROOT / "bench"))
    import tempfile

    from raw_http import RawClient
    from server_process import ServiceProcess, free_port

    cases = [
        ("1000 list", 1000, "list", None),
        ("10000 list", BATCH_N, "list", None),
        ("10000 columnar", BATCH_N, "columnar", None),
        ("2000 list, 50 samples", 2000, "list", {"count": 50}),
        ("2000 columnar, 50 samples", 2000, "columnar", {"count": 50}),
    ]
    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        server = ServiceProcess(free_port(), 1, Path(tmp) / "server.log")
        try:
            server.wait_ready(60)
            pid = server.process.pid
            out["rss_ready_mb"] = _vm(pid).get("VmRSS")

            answers: dict = {}

            async def go():
                client = RawClient(server.port)
                try:
                    # a warm-up request per case, in order (the worker's peak RSS after each), then
                    # BATCH_HTTP_REPEATS rounds of one request per case: a burst of load on this shared
                    # machine falls on all the cases alike
                    bodies = {}
                    for name, n, fmt, sampling in cases:
                        body = json.dumps(
                            {"items": _batch_items(rows[:n], sampling), "format": fmt, "samples": sampling is not None}
                        ).encode()
                        status, content = await client.post("/plan/batch", body)
                        if status != 200:
                            out[name] = {"ok": False, "status": status, "error": content[:500].decode(errors="replace")}
                            continue
                        answer = json.loads(content)
                        errors = answer["errors"] if isinstance(answer["errors"], int) else len(answer["errors"])
                        out[name] = {
                            "ok": True,
                            "n_items": n,
                            "format": fmt,
                            "samples_per_item": None if sampling is None else sampling["count"],
                            "errors": errors,
                            "request_bytes": len(body),
                            "response_bytes": len(content),
                            "worker_peak_rss_mb": _vm(pid).get("VmHWM"),
                        }
                        bodies[name] = body
                        if n == BATCH_N:
                            answers[fmt] = content
                    times = {name: [] for name in bodies}
                    references: dict = {}
                    for _ in range(BATCH_HTTP_REPEATS):
                        for name, body in bodies.items():
                            t0 = time.perf_counter()
                            status, content = await client.post("/plan/batch", body)
                            times[name].append(time.perf_counter() - t0)
                            out[name]["ok"] = out[name]["ok"] and status == 200
                        for key, value in (probe() if probe is not None else {}).items():
                            references.setdefault(key, []).append(value)
                    out["references"] = references
                    for name, ts in times.items():
                        n = out[name]["n_items"]
                        out[name]["per_item_us"] = statistics.median(ts) / n * 1e6
                        out[name]["min_per_item_us"] = min(ts) / n * 1e6
                        # each round's time, beside the references measured right after that round
                        out[name]["per_round_us"] = [t / n * 1e6 for t in ts]
                    # gzip: the 10 000-item list answer again with Accept-Encoding: gzip
                    body = json.dumps({"items": _batch_items(rows[:BATCH_N])}).encode()
                    client._head += b"Accept-Encoding: gzip\r\n"
                    await client.close()
                    await client.post("/plan/batch", body)
                    times = []
                    for _ in range(BATCH_HTTP_REPEATS):
                        t0 = time.perf_counter()
                        status, content = await client.post("/plan/batch", body)
                        times.append(time.perf_counter() - t0)
                    out["10000 list, gzip"] = {
                        "ok": status == 200,
                        "n_items": BATCH_N,
                        "per_item_us": statistics.median(times) / BATCH_N * 1e6,
                        "response_bytes": len(content),
                    }
                    out["gzip"] = _gzip_cost(answers)
                finally:
                    await client.close()

            asyncio.run(go())
        finally:
            server.stop()
    return out


# client overhead --------------------------------------------------------------------
def fig_client_overhead(poses, repeats: int, rounds: int) -> dict:
    """bench/client_overhead.py: Client.plan against a raw socket client, ``rounds`` rounds on a real
    server each (the median of their ratios has the target TARGET_CLIENT_RATIO)."""
    bench_dir = str(ROOT / "bench")
    if bench_dir not in sys.path:
        sys.path.insert(0, bench_dir)
    try:
        from client_overhead import fig_client
    except Exception as exc:  # noqa: BLE001
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    try:
        return fig_client(poses, repeats, rounds=rounds)
    except Exception as exc:  # noqa: BLE001
        return {
            "available": False,
            "reason": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc()[-2000:],
        }


# ------------------------------------------------------------------- output --
def fmt(v, nd=1):
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, float) and not math.isfinite(v):
        return "-"
    a = abs(v)
    if a != 0 and (a < 10 ** (-nd) or a >= 1e6):
        return f"{v:.3g}"
    return f"{v:.{nd}f}"


def status(value, target, lower_is_better=True):
    if target is None or not isinstance(value, (int, float)):
        return ""
    return "PASS" if (value <= target if lower_is_better else value >= target) else "FAIL"


def _plan_all(table, tuning, queries):
    """Lengths, words, elements and validity (path_checks: end errors <= CHECK_TOL and every bound
    in force) of the queries (rows x0, y0, th0, x1, y1, th1), by core.batch.solve_many (the scalar
    solver's answers, tested) and core.planner.assemble, for one table."""
    from smoothpath.core.planners.batch import solve_many
    from smoothpath.core.planners.two_pose import assemble

    starts = [tuple(map(float, q[:3])) for q in queries]
    goals = [tuple(map(float, q[3:])) for q in queries]
    lengths = np.full(len(queries), np.nan)
    words, elems, failures = [None] * len(queries), [None] * len(queries), []
    for i, res in enumerate(solve_many(table, queries[:, :3], queries[:, 3:])):
        if isinstance(res, Exception):
            failures.append({"index": i, "error": f"{type(res).__name__}: {res}"})
            continue
        try:
            plan = assemble(table, starts[i], goals[i], res[1], res[2])
            chk = path_checks(plan.path, goals[i], tuning)
        except Exception as exc:  # noqa: BLE001 - every failure is reported
            failures.append({"index": i, "error": f"{type(exc).__name__}: {exc}"})
            continue
        lengths[i], words[i], elems[i] = plan.length, plan.word, res[2]
        if not (
            chk["end_position_error"] <= CHECK_TOL and chk["end_heading_error"] <= CHECK_TOL and chk["within_limits"]
        ):
            failures.append({"index": i, "word": plan.word, "checks": chk})
    return lengths, words, elems, failures


def fig_ramp_quality(table_cache, n_ref: int) -> dict:
    """The ramp family on the reference queries at sigma = 1, for each of RAMP_CASES: query by query
    against the clothoid planner's lengths and against the bump at the same bounds."""
    with open(REFERENCE_FILE) as fh:
        ref = json.load(fh)
    queries = np.asarray(ref["queries"], dtype=float)[:n_ref]
    cc = np.asarray(ref["cc_dubins_length"]["1.0"], dtype=float)[:n_ref]
    out = {"n_queries": int(len(queries)), "k_max": 1.0, "sigma_max": 1.0, "longer_rel": RAMP_LONGER_REL}
    for name, rho in RAMP_CASES:
        lim = Limits(1.0, 1.0, rho)
        t0 = time.perf_counter()
        ramp_t = tune(lim, SHAPE_C, "ramp")
        ramp, words, elems, fails = _plan_all(table_cache.get(ramp_t), ramp_t, queries)
        bump_t = tune(lim, SHAPE_C)
        bump, _, _, bump_fails = _plan_all(table_cache.get(bump_t), bump_t, queries)
        with np.errstate(invalid="ignore"):
            over_cc, over_bump = ramp / cc, ramp / bump
        good = np.isfinite(over_cc)
        longer = np.flatnonzero(good & (over_cc > 1.0 + RAMP_LONGER_REL))
        out[name] = {
            "max_curvature_accel": rho,
            "c": ramp_t.c,
            "ramp_length": ramp_t.ramp_length,
            "transition_length": ramp_t.transition_length,
            "bump_transition_length": bump_t.transition_length,
            "valid": int(len(queries) - len(fails)),
            "failures": fails,
            "bump_failures": len(bump_fails),
            "ramp_over_clothoid": dist_stats(over_cc[good]),
            "ramp_over_bump": dist_stats(over_bump[np.isfinite(over_bump)]),
            "bump_over_clothoid": dist_stats((bump / cc)[np.isfinite(bump)]),
            "ramp_shorter_than_clothoid": int(np.sum(over_cc[good] < 1.0)),
            "longer_than_clothoid": int(longer.size),
            "longer_share": float(longer.size / max(1, good.sum())),
            "longer": [
                {
                    "index": int(i),
                    "word": words[i],
                    "ratio": float(over_cc[i]),
                    "ramp": float(ramp[i]),
                    "clothoid": float(cc[i]),
                    "elements": [list(e) for e in elems[i]],
                }
                for i in longer[np.argsort(-over_cc[longer])][:20]
            ],
            "worst": [
                {
                    "index": int(i),
                    "word": words[i],
                    "ratio": float(over_cc[i]),
                    "ramp": float(ramp[i]),
                    "clothoid": float(cc[i]),
                    "bump": float(bump[i]),
                }
                for i in np.argsort(np.where(good, -over_cc, np.inf))[:5]
            ],
            "elapsed_s": time.perf_counter() - t0,
        }
    return out


def fig_ramp_batch(table_cache, rows, repeats: int) -> dict:
    """smoothpath.core.planners.batch.solve_batch at N = BATCH_N with the ramp and with the bump at the same bounds
    (sigma = 1, and rho = 10), in this run: the calls interleaved (bump, ramp, bump, ...), the
    median wall clock and CPU per query of each, and their ratio."""
    from smoothpath.core.planners.batch import solve_batch

    starts, goals = rows[:BATCH_N, :3], rows[:BATCH_N, 3:]
    out = {}
    for name, lim in (("k=1 s=1", LIMITS), ("k=1 s=1 rho=10", Limits(1.0, 1.0, 10.0))):
        tables = {f: table_cache.get(tune(lim, SHAPE_C, f)) for f in ("bump", "ramp")}
        for t in tables.values():  # warm-up: tables' lazily built extras, heap
            solve_batch(t, starts[:200], goals[:200])
            solve_batch(t, starts, goals)
        wall = {f: [] for f in tables}
        cpu = {f: [] for f in tables}
        for _ in range(repeats):
            for f, t in tables.items():
                t0, c0 = time.perf_counter(), time.process_time()
                solve_batch(t, starts, goals)
                wall[f].append(time.perf_counter() - t0)
                cpu[f].append(time.process_time() - c0)
        n = starts.shape[0]
        e = {
            f: {
                "per_query_us": statistics.median(wall[f]) / n * 1e6,
                "cpu_per_query_us": statistics.median(cpu[f]) / n * 1e6,
            }
            for f in tables
        }
        e["ratio"] = e["ramp"]["per_query_us"] / e["bump"]["per_query_us"]
        e["cpu_ratio"] = e["ramp"]["cpu_per_query_us"] / e["bump"]["cpu_per_query_us"]
        e["n_queries"], e["repeats"] = n, repeats
        out[name] = e
    return out


def summary_rows(R: dict) -> list:
    rows = []

    def add(fig, value, unit, target=None, target_text=None, nd=1):
        rows.append(
            (
                fig,
                fmt(value, nd) if not isinstance(value, str) else value,
                unit,
                target_text if target_text is not None else (f"<= {fmt(target, nd)}" if target is not None else ""),
                status(value, target),
            )
        )

    s = R["solve"]
    add("1 solve k=1 s=1: median", s["limits_k1_s1"]["median_us"], "us", TARGET_SOLVE_US)
    add("1 solve k=1 s=1: p95", s["limits_k1_s1"]["p95_us"], "us")
    add("1 solve k=1 (no rate): median", s["limits_k1"]["median_us"], "us", TARGET_SOLVE_US)
    add("1 solve k=1 (no rate): p95", s["limits_k1"]["p95_us"], "us")
    t = R["tables"]
    add("1 tune+table build, cold", t["limits_k1_s1"]["tune_cold_us"] + t["limits_k1_s1"]["table_build_us"], "us")
    add("1 tune+cache.get, warm: median", t["tune_and_cache_get_warm"]["median_us"], "us")
    ss = R["solve_samples"]
    add(f"2 solve+{SAMPLE_COUNT} samples: median", ss["median_us"], "us", TARGET_SOLVE_SAMPLES_US)
    add(f"2 solve+{SAMPLE_COUNT} samples: p95", ss["p95_us"], "us")
    add(f"2 sampling only ({SAMPLE_COUNT}): median", ss["sampling_only"]["median_us"], "us")
    if "first_call" in ss:
        add(f"2 solve+{SAMPLE_COUNT} samples, first call per query: median", ss["first_call"]["median_us"], "us")
        add(f"2 solve+{SAMPLE_COUNT} samples, first call per query: p95", ss["first_call"]["p95_us"], "us")
    d = R["dubins"]
    add("3 Dubins scalar (ours): median", d["scalar"]["median_us"], "us", nd=2)
    add("3 Dubins scalar (ours): p95", d["scalar"]["p95_us"], "us", nd=2)
    add(f"3 Dubins batch (ours) N={BATCH_N}", d["batch"]["per_query_us"], "us/query", nd=3)
    add(f"3 Dubins batch (ours) N={d['batch_small']['n_queries']}", d["batch_small"]["per_query_us"], "us/query", nd=3)
    if d["ompl"].get("available"):
        add("3 OMPL DubinsStateSpace: median", d["ompl"]["median_us"], "us", nd=2)
        add("3 OMPL DubinsStateSpace: p95", d["ompl"]["p95_us"], "us", nd=2)
        add("3 OMPL vs ours: max rel diff", d["ompl"]["max_rel_diff_vs_ours"], "-", nd=2)
    else:
        add("3 OMPL DubinsStateSpace", "not available", "")
    for n, v in R["smooth_batch"].items():
        if "_at_" in n:
            add(
                f"3   {n.split('_')[0]} queries only (share {v['share']:.3f}), cpu",
                v["cpu_per_query_us"],
                "us/query",
                nd=2,
            )
            continue
        if "malloc" in n and not v.get("per_query_us"):
            rows.append((f"3 smooth batch N={n}", "failed", "", f"<= {TARGET_BATCH_US} us/query", "FAIL"))
            continue
        # the target is the batch as the service runs it: in a worker that set the malloc
        # thresholds at start-up (glibc's defaults, in the bench's own process, are the row above)
        add(
            f"3 smooth batch N={n}",
            v["per_query_us"],
            "us/query",
            TARGET_BATCH_US if n == f"{BATCH_N} (service malloc)" else None,
        )
        if n.startswith(str(BATCH_N)):
            add(f"3 smooth batch N={n}, cpu", v["cpu_per_query_us"], "us/query")
        if n.isdigit():
            add(f"3   far share (Newton for all) N={n}", v["vectorised_fraction"], "-", nd=3)
    q = R["quality"]
    n = q["n_queries"]
    for g in ("all", "near", "far"):
        G = q[g]
        lab = f"{g} (n={G['n']})"
        for key, name in (
            ("ours_over_dubins", "ours/Dubins"),
            ("clothoid_over_dubins", "clothoid/Dubins"),
            ("ours_over_clothoid", "ours/clothoid"),
        ):
            st = G[key]
            rows.append(
                (
                    f"4 {name} {lab}",
                    f"{fmt(st['median'], 4)} / {fmt(st['p95'], 4)} / {fmt(st['max'], 4)}",
                    "med/p95/max",
                    "",
                    "",
                )
            )
    pct = 100.0 * q["valid"] / n if n else 0.0
    rows.append(("4 valid paths", f"{q['valid']}/{n} ({pct:.1f}%)", "", "100%", "PASS" if q["valid"] == n else "FAIL"))
    rq = R.get("ramp_quality")
    if rq:
        nq = rq["n_queries"]
        for name, _ in RAMP_CASES:
            e = rq[name]
            oc, ob = e["ramp_over_clothoid"], e["ramp_over_bump"]
            rows.append(
                (
                    f"9 ramp {name}: ramp/clothoid",
                    f"{fmt(oc['median'], 5)} / {fmt(oc['p95'], 4)} / {fmt(oc['max'], 4)}",
                    "med/p95/max",
                    "",
                    "",
                )
            )
            rows.append(
                (
                    f"9 ramp {name}: ramp/bump",
                    f"{fmt(ob['median'], 4)} / {fmt(ob['p95'], 4)} / {fmt(ob['max'], 4)}",
                    "med/p95/max",
                    "",
                    "",
                )
            )
            rows.append(
                (f"9 ramp {name}: bump/clothoid median", fmt(e["bump_over_clothoid"]["median"], 4), "-", "", "")
            )
            if name == "rho absent":
                add(f"9 ramp {name}: ramp/clothoid median", oc["median"], "-", TARGET_RAMP_CLOTHOID_MEDIAN, nd=6)
                rows.append(
                    (
                        f"9 ramp {name}: longer than clothoid by > {RAMP_LONGER_REL:g}",
                        f"{e['longer_than_clothoid']}/{nq} ({100 * e['longer_share']:.2f}%)",
                        "",
                        f"<= {100 * TARGET_RAMP_LONGER_SHARE:g}%",
                        status(e["longer_share"], TARGET_RAMP_LONGER_SHARE),
                    )
                )
            if name == "rho=10":
                add(f"9 ramp {name}: ramp/clothoid median", oc["median"], "-", TARGET_RAMP_RHO10_MEDIAN, nd=4)
                add(f"9 ramp {name}: ramp/clothoid worst", oc["max"], "-", TARGET_RAMP_RHO10_WORST, nd=4)
            rows.append(
                (
                    f"9 ramp {name}: valid paths (all bounds)",
                    f"{e['valid']}/{nq}",
                    "",
                    "100%",
                    "PASS" if e["valid"] == nq else "FAIL",
                )
            )
    rb = R.get("ramp_batch")
    if rb:
        for name, e in rb.items():
            add(f"9 batch N={e['n_queries']} {name}: ramp", e["ramp"]["per_query_us"], "us/query", nd=2)
            add(f"9 batch N={e['n_queries']} {name}: bump", e["bump"]["per_query_us"], "us/query", nd=2)
            # the target on CPU time (this process's own): on a shared machine the wall clock also
            # holds the other processes' load, which differs between the interleaved calls
            add(
                f"9 batch N={e['n_queries']} {name}: ramp/bump cpu time",
                e["cpu_ratio"],
                "-",
                TARGET_RAMP_BATCH_RATIO,
                nd=3,
            )
            add(f"9 batch N={e['n_queries']} {name}: ramp/bump wall time", e["ratio"], "-", nd=3)
    st = R["startup"]
    if st.get("available"):
        add("5 start-up: spawn -> ready", st["spawn_to_ready_s"], "s", TARGET_STARTUP_S, nd=3)
        add("5   imports (uvicorn, service)", st["imports_s"], "s", nd=3)
        add("5   create_app()", st["create_app_s"], "s", nd=4)
        add("5   lifespan to ready", st["lifespan_s"], "s", nd=4)
        add("5 RSS warm worker", st["rss_warm_mb"], "MB", TARGET_RSS_MB)
    else:
        rows.append(("5 start-up", "failed", "", f"<= {TARGET_STARTUP_S} s", "FAIL"))
    h = R["http"]
    if not h.get("available"):
        rows.append(("6 POST /plan (httpx ASGI)", "not available", "", "", ""))
    elif not h.get("ok", True) and "median_us" not in h:
        rows.append(("6 POST /plan (httpx ASGI)", f"HTTP {h['status']}", "", "", "FAIL"))
    else:
        add("6 POST /plan (httpx ASGI): median", h["median_us"], "us")
        add("6 POST /plan (httpx ASGI): p95", h["p95_us"], "us")
    b = R.get("batch_http") or {}
    core, ompl = _batch_references(R)
    if b.get("references"):
        add("8 references between the rounds: core batch N=10000 (service malloc)", core, "us/query")
        add("8 references between the rounds: OMPL's Dubins", ompl, "us")
    targets = {
        "10000 list": (4.0, 15.0),
        "10000 columnar": (2.5, 15.0),
        "2000 list, 50 samples": (12.0, None),
        "2000 columnar, 50 samples": (12.0, None),
    }
    refs = b.get("references") or {}
    for name, v in b.items():
        if not isinstance(v, dict) or "per_item_us" not in v:
            continue
        add(f"8 POST /plan/batch {name}", v["per_item_us"], "us/item")
        tc, to = targets.get(name, (None, None))
        # the ratio judged: per round (round_ratio); the ratio of the medians beside it
        for label, key, ref, target, nd in (
            ("core batch", "core_us", core, tc, 2),
            ("OMPL Dubins", "ompl_us", ompl, to, 1),
        ):
            per_round = round_ratio(v, refs, key)
            if per_round is not None:
                add(f"8   {name} / {label}", per_round, "x", target, nd=nd)
            if ref:
                judged = per_round is None
                add(
                    f"8   {name} / {label}" + ("" if judged else " (medians)"),
                    v["per_item_us"] / ref,
                    "x",
                    target if judged else None,
                    nd=nd,
                )
        if v.get("worker_peak_rss_mb"):
            add(f"8   {name}: worker peak RSS", v["worker_peak_rss_mb"], "MB", 400.0 if "samples" in name else 300.0)
    c = R.get("client", {})
    if c.get("available"):
        add("10 client: raw server time /plan (200 samples, JSON): median", c["raw_median_us"], "us")
        add("10 client: raw server time, binary columns (the client's request)", c["raw_own_median_us"], "us")
        add("10 client: Client.plan end to end: median", c["client_median_us"], "us")
        add(
            "10 client: Client.plan / raw server time of its request (median of rounds)",
            c["ratio"],
            "-",
            TARGET_CLIENT_RATIO,
            nd=3,
        )
        add(
            "10 client: Client.plan / raw server time, JSON (median of rounds)",
            c["ratio_vs_json"],
            "-",
            TARGET_CLIENT_RATIO,
            nd=3,
        )
        for key, label in (
            ("client_base64_ratio", "with columns='base64'"),
            ("client_json_ratio", "with columns='json'"),
            ("client_httpx_transport_ratio", "over httpx's own transport"),
        ):
            if key in c:
                add(f"10 client: Client.plan {label} / raw server time, JSON", c[key], "-", nd=3)
    else:
        rows.append(("10 client overhead", "not available", "", f"<= {TARGET_CLIENT_RATIO}", ""))
    r = R["routes"]
    if not r.get("available"):
        rows.append(("7 waypoint routes", "not available", "", "", ""))
    else:
        for n_via in (10, 50):
            e = r[f"via_{n_via}"]
            add(f"7 route {n_via} vias: median", e.get("median_ms"), "ms")
            rows.append(
                (
                    f"7 route {n_via} vias: smooth/Dubins",
                    f"{fmt(e['length_over_dubins']['median'], 4)} (max {fmt(e['length_over_dubins']['max'], 4)})",
                    "median",
                    "",
                    "",
                )
            )
    o = R.get("obstacles")
    if o:
        fam = o["families"]
        add("11 corridor: share solved", fam["corridor"]["share_solved"], "", None, ">= 1", nd=3)
        rows[-1] = rows[-1][:4] + (("PASS" if fam["corridor"]["share_solved"] >= 1.0 else "FAIL"),)
        add("11 boxes20: share solved", fam["boxes20"]["share_solved"], "", None, ">= 0.98", nd=3)
        rows[-1] = rows[-1][:4] + (("PASS" if fam["boxes20"]["share_solved"] >= 0.98 else "FAIL"),)
        add("11 boxes20: median solve / figure 1", fam["boxes20"]["median_over_reference"], "x", 700, nd=0)
        add("11 boxes20: p95 solve / figure 1", fam["boxes20"]["p95_over_reference"], "x", 4000, nd=0)
        add("11 boxes200: median solve / figure 1", fam["boxes200"]["median_over_reference"], "x", 4000, nd=0)
        add("11 length / point lower bound: median", o["length_over_lower_bound_median"], "", 1.25, nd=3)
        add("11 batch 1000 legs, 200 obstacles / plain", o["batch"]["ratio"], "x per item", 20, nd=2)
        least = min(
            (
                v["min_clearance_over_asked"]["min"]
                for v in fam.values()
                if v["min_clearance_over_asked"]["min"] is not None
            ),
            default=None,
        )
        add("11 least (min_clearance - clearance)", least, "m", None, ">= 0", nd=4)
        rows[-1] = rows[-1][:4] + (("PASS" if least is not None and least >= 0 else "FAIL"),)
    return rows


def print_table(rows) -> None:
    head = ("figure", "value", "unit", "target", "status")
    w = [max(len(str(r[i])) for r in list(rows) + [head]) for i in range(5)]
    line = "  ".join("-" * x for x in w)
    print("  ".join(h.ljust(w[i]) for i, h in enumerate(head)))
    print(line)
    for r in rows:
        print("  ".join((str(c).rjust(w[i]) if i == 1 else str(c).ljust(w[i])) for i, c in enumerate(r)).rstrip())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer queries and repeats (under ~40 s)")
    ap.add_argument("--out", default=None, help=f"JSON output (default {DEFAULT_OUT.relative_to(ROOT)})")
    ap.add_argument("--seed", type=int, default=20240613, help="seed of the random queries")
    args = ap.parse_args(argv)
    quick = args.quick
    out_path = Path(args.out) if args.out else DEFAULT_OUT
    n = 50 if quick else 300
    repeats = 3 if quick else 5
    warmup = 10 if quick else 30
    n_ref = 200 if quick else 2000
    t_begin = time.perf_counter()

    R = {
        "mode": "quick" if quick else "normal",
        "seed": args.seed,
        "config": {
            "n_queries": n,
            "repeats": repeats,
            "warmup_calls": warmup,
            "n_reference": n_ref,
            "limits": {"max_curvature": 1.0, "max_curvature_rate": 1.0},
            "shape_c": SHAPE_C,
            "positions": f"uniform [-{HALF_WIDTH:g}, {HALF_WIDTH:g}]^2",
            "headings": "uniform [-pi, pi)",
            "timer": "time.perf_counter",
            "gc": "enabled",
            "samples": SAMPLE_COUNT,
        },
        "targets": {
            "solve_median_us": TARGET_SOLVE_US,
            "solve_samples_median_us": TARGET_SOLVE_SAMPLES_US,
            "smooth_batch_us_per_query": TARGET_BATCH_US,
            "startup_s": TARGET_STARTUP_S,
            "rss_mb": TARGET_RSS_MB,
            "client_over_raw": TARGET_CLIENT_RATIO,
        },
        "machine": machine_info(),
    }
    m = R["machine"]
    print(
        f"smoothpath bench ({R['mode']}) {m['date_utc']}  python {m['python']}  numpy {m['numpy']}  "
        f"cpus {m['cpu_count']} (affinity {m['cpu_affinity']})  {m.get('cpu_model', '')}"
    )

    rng = np.random.default_rng(args.seed)
    rows_all = random_queries(rng, max(BATCH_N, n))
    poses = as_poses(rows_all[:n])

    section("pose tables")
    R["tables"], cache = fig_tables()
    for k in ("limits_k1_s1", "limits_k1"):
        t = R["tables"][k]
        print(
            f"{k}: c = {t['c']:.6g}, tune (cold) {fmt(t['tune_cold_us'])} us, table build {fmt(t['table_build_us'])} us"
        )
    print(f"tune + cache.get (warm): median {fmt(R['tables']['tune_and_cache_get_warm']['median_us'], 2)} us")

    section(f"1. single-query solve, N={n}, {repeats} repeats, table warm")
    R["solve"] = fig_solve(cache, poses, repeats, warmup)
    for k, v in R["solve"].items():
        print(
            f"{k}: median {fmt(v['median_us'])} us, p95 {fmt(v['p95_us'])} us, max {fmt(v['max_us'])} us; "
            f"words {v['words']}"
        )
        sl = v["slowest"][0]
        print(f"  slowest: #{sl['index']} {fmt(sl['time_us'])} us, {sl['word']}, distance {fmt(sl['distance_m'], 2)} m")

    section(f"2. solve + {SAMPLE_COUNT} samples")
    fresh = as_poses(random_queries(np.random.default_rng(args.seed + 1), 4 * n))
    R["solve_samples"] = fig_solve_samples(cache, poses, repeats, warmup, fresh)
    v = R["solve_samples"]
    print(
        f"solve+sample: median {fmt(v['median_us'])} us, p95 {fmt(v['p95_us'])} us; "
        f"sampling alone: median {fmt(v['sampling_only']['median_us'])} us; "
        f"first call of {len(fresh)} other queries: median {fmt(v['first_call']['median_us'])} us"
    )

    section("3. Dubins reference (same queries)")
    R["dubins"] = fig_dubins(rows_all, poses, repeats, warmup, 5 if quick else 15)
    d = R["dubins"]
    print(f"ours scalar: median {fmt(d['scalar']['median_us'], 2)} us, p95 {fmt(d['scalar']['p95_us'], 2)} us")
    for k in ("batch", "batch_small"):
        print(
            f"ours {k} N={d[k]['n_queries']}: {fmt(d[k]['per_query_us'], 3)} us/query "
            f"(call median {fmt(d[k]['call_median_ms'], 3)} ms)"
        )
    if d["ompl"].get("available"):
        print(
            f"OMPL DubinsStateSpace.distance: median {fmt(d['ompl']['median_us'], 2)} us, "
            f"p95 {fmt(d['ompl']['p95_us'], 2)} us; max rel diff vs ours {d['ompl']['max_rel_diff_vs_ours']:.2e}"
        )
    else:
        print(f"OMPL: not available ({d['ompl']['error']})")
    R["smooth_batch"] = fig_smooth_batch(cache, rows_all, 5 if quick else 15)
    for n, v in R["smooth_batch"].items():
        if "_at_" in n:
            print(
                f"  {n}: {v['n_queries']} queries (share {v['share']:.3f}), "
                f"cpu {fmt(v['cpu_per_query_us'], 2)} us/query"
            )
            continue
        if "malloc" in n:
            if not v.get("per_query_us"):
                print(f"smooth batch N={n}: failed: {v.get('error')}")
                continue
            how = (
                f"glibc's malloc thresholds at {v['malloc_threshold_mb']} MiB as each service worker sets them"
                if v["malloc_threshold_mb"]
                else "glibc's malloc defaults"
            )
            print(
                f"smooth batch N={n}: {fmt(v['per_query_us'], 2)} us/query (cpu {fmt(v['cpu_per_query_us'], 2)}), "
                f"in a process of its own with {how} (applied: {v['applied']}), median of {v['repeats']}"
            )
            continue
        print(
            f"smooth batch N={n}: {fmt(v['per_query_us'], 2)} us/query (cpu {fmt(v['cpu_per_query_us'], 2)}), "
            f"far share {v['vectorised_fraction']:.3f} (the rest: near poses, core.planners.near for all at once)"
        )

    section(f"4. quality vs {REFERENCE_FILE.name} (first {n_ref}), k_max=1, sigma_max=1")
    t0 = time.perf_counter()
    R["quality"] = q = fig_quality(cache, n_ref)
    q["elapsed_s"] = time.perf_counter() - t0
    print(f"valid paths: {q['valid']}/{q['n_queries']}   (words: {q['words']})")
    print(f"our Dubins vs file's dubins_length: max abs diff {q['dubins_ref_max_abs_diff']:.2e} m")
    w = q["worst_ours_over_clothoid"][0]
    print(
        f"worst ours/clothoid: #{w['index']} ratio {w['ratio']:.4f} ({w['word']}, distance {w['distance_m']:.2f} m, "
        f"ours {w['ours']:.4f} m, clothoid {w['clothoid']:.4f} m, Dubins {w['dubins']:.4f} m)"
    )
    for f in q["failures"]:
        print(f"  FAILURE #{f['index']}: {json.dumps(finite_or_none(f))}")
    print(f"{'group':<6} {'n':>5}  {'ratio':<20} {'median':>8} {'p95':>8} {'max':>8} {'min':>8}")
    for g in ("all", "near", "far"):
        for key in ("ours_over_dubins", "clothoid_over_dubins", "ours_over_clothoid"):
            st = q[g][key]
            print(
                f"{g:<6} {q[g]['n']:>5}  {key:<20} "
                + " ".join(f"{fmt(st[s], 4):>8}" for s in ("median", "p95", "max", "min"))
            )
        print(f"{g:<6} {q[g]['n']:>5}  ours shorter than clothoid: {q[g]['ours_shorter_than_clothoid']}")

    section(f"9. the ramp family vs {REFERENCE_FILE.name} and the bump (first {n_ref}), k_max=1, sigma_max=1")
    R["ramp_quality"] = rq = fig_ramp_quality(cache, n_ref)
    print(
        f"{'case':<11} {'ratio':<18} {'median':>9} {'p95':>8} {'max':>8} {'min':>8}  valid  "
        f"longer (> {RAMP_LONGER_REL:g})"
    )
    for name, _ in RAMP_CASES:
        e = rq[name]
        for key in ("ramp_over_clothoid", "ramp_over_bump", "bump_over_clothoid"):
            st = e[key]
            extra = (
                f"  {e['valid']}/{rq['n_queries']}  {e['longer_than_clothoid']}" if key == "ramp_over_clothoid" else ""
            )
            print(
                f"{name:<11} {key:<18} {fmt(st['median'], 6):>9} {fmt(st['p95'], 4):>8} {fmt(st['max'], 4):>8} "
                f"{fmt(st['min'], 4):>8}{extra}"
            )
        for f in e["failures"][:5]:
            print(f"  FAILURE #{f['index']}: {json.dumps(finite_or_none(f))}")
        if name == "rho absent":
            for L in e["longer"]:
                print(
                    f"  longer #{L['index']}: {L['word']} ramp {L['ramp']:.9f} m, clothoid {L['clothoid']:.9f} m "
                    f"(ratio {L['ratio']:.7f})"
                )
    R["ramp_batch"] = rb = fig_ramp_batch(cache, rows_all, 3 if quick else 7)
    for name, e in rb.items():
        print(
            f"batch N={e['n_queries']} {name}: ramp {fmt(e['ramp']['per_query_us'], 2)} us/query "
            f"(cpu {fmt(e['ramp']['cpu_per_query_us'], 2)}), bump {fmt(e['bump']['per_query_us'], 2)} "
            f"(cpu {fmt(e['bump']['cpu_per_query_us'], 2)}): ratio {e['ratio']:.3f} (cpu {e['cpu_ratio']:.3f}), "
            f"median of {e['repeats']} interleaved calls each"
        )

    section("5. start-up of one worker (subprocess: python -c, imports + create_app + lifespan)")
    R["startup"] = st = fig_startup(1 if quick else 3)
    if st.get("available"):
        print(
            f"spawn -> ready {fmt(st['spawn_to_ready_s'], 3)} s (interpreter {fmt(st['interpreter_start_s'], 3)} s, "
            f"imports {fmt(st['imports_s'], 3)} s, create_app {fmt(st['create_app_s'], 4)} s, "
            f"lifespan {fmt(st['lifespan_s'], 4)} s); RSS ready {fmt(st['rss_ready_mb'])} MB, "
            f"warm {fmt(st['rss_warm_mb'])} MB (peak {fmt(st['hwm_warm_mb'])} MB)"
        )
    for e in st.get("errors", []):
        print("  start-up error:", e)

    section("6. POST /plan through httpx.ASGITransport")
    try:
        R["http"] = h = fig_http(poses, warmup)
    except Exception as exc:  # noqa: BLE001
        R["http"] = h = {
            "available": True,
            "ok": False,
            "status": "exception",
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc()[-3000:],
        }
    if not h.get("available"):
        print(f"not available: {h['reason']} (routes: {', '.join(h['routes'])})")
    elif "median_us" in h:
        print(
            f"median {fmt(h['median_us'])} us, p95 {fmt(h['p95_us'])} us over {h['n']} sequential requests "
            f"(server-reported solve_time_ms median {fmt(h.get('server_solve_time_ms_median'), 3)}, "
            f"response {fmt(h['response_bytes_median'], 0)} bytes)"
        )
        for b in h.get("non_200", []):
            print(f"  non-200: {b}")
    else:
        print(f"error: HTTP {h['status']}: {h['error']}")

    section("7. waypoint routes (core.planners.route.plan_route)")
    R["routes"] = r = fig_routes(cache, 3 if quick else 5, 4.0 if quick else 40.0)
    if not r.get("available"):
        print(f"not available: {r['reason']}")
    else:
        for n_via in (10, 50):
            e = r[f"via_{n_via}"]
            print(
                f"{n_via} vias: {e['runs']} runs, median {fmt(e.get('median_ms'))} ms, smooth/Dubins median "
                f"{fmt(e['length_over_dubins']['median'], 4)} max {fmt(e['length_over_dubins']['max'], 4)}, "
                f"valid {e['valid']}" + (f", errors {e['errors']}" if e["errors"] else "")
            )

    section("8. POST /plan/batch end to end (python -m service, 1 worker, loopback)")
    try:
        ompl_fn = _ompl_distance() if d["ompl"].get("available") else None
    except Exception:  # noqa: BLE001
        ompl_fn = None

    def probe() -> dict:
        # the references of the ratios, measured after every round of requests (the speed of this
        # shared machine drifts within minutes): the core batch in a process of its own with the
        # service's malloc thresholds (figure 3's row), and OMPL's Dubins on figure 1's queries
        got = {}
        now = _batch_in_service_process(rows_all[:BATCH_N], 3)
        if now.get("per_query_us"):
            got["core_us"] = now["per_query_us"]
        if ompl_fn is not None:
            got["ompl_us"] = time_per_query(ompl_fn, poses, 3, 10)["median_us"]
        return got

    try:
        R["batch_http"] = bh = fig_batch_http(rows_all, probe)
    except Exception as exc:  # noqa: BLE001
        R["batch_http"] = bh = {"error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()[-3000:]}
        print("error:", bh["error"])
    core, ompl = _batch_references(R)
    refs = bh.get("references") or {}
    if refs.get("core_us"):
        print(
            f"references, measured after each of the {len(refs['core_us'])} rounds (medians): core batch "
            f"N={BATCH_N} (service malloc) {fmt(core, 2)} us/query (figure 3: "
            f"{fmt(R['smooth_batch'].get(f'{BATCH_N} (service malloc)', {}).get('per_query_us'), 2)}), OMPL's "
            f"Dubins {fmt(ompl, 2)} us (figure 3: {fmt(d['ompl'].get('median_us'), 2)})"
        )
    for name, v in bh.items():
        if isinstance(v, dict) and "per_item_us" in v:
            rc, ro = round_ratio(v, refs, "core_us"), round_ratio(v, refs, "ompl_us")
            ratios = (f"; {v['per_item_us'] / core:.2f}x the core batch ({fmt(core, 2)} us/query)" if core else "") + (
                f", {v['per_item_us'] / ompl:.1f}x OMPL's Dubins ({fmt(ompl, 2)} us)" if ompl else ""
            )
            if rc is not None and ro is not None:
                ratios += f"; per round (judged): {rc:.2f}x the core batch, {ro:.1f}x OMPL"
            print(
                f"{name}: {fmt(v['per_item_us'], 1)} us/item{ratios}; {v['response_bytes'] / 1e6:.1f} MB"
                + (f", worker peak RSS {fmt(v['worker_peak_rss_mb'])} MB" if v.get("worker_peak_rss_mb") else "")
            )
    for name, g in (bh.get("gzip") or {}).items():
        print(
            f"gzip (level of service.compression) of the 10000-item {name} answer: {g['bytes'] / 1e6:.1f} MB -> "
            f"{g['gzip_bytes'] / 1e6:.2f} MB ({g['ratio']:.1f}x) for {fmt(g['cpu_ms'])} ms of CPU "
            f"({fmt(g['ns_per_byte'], 1)} ns per byte); it pays where the link carries less than "
            f"{fmt(g['breakeven_mb_per_s'], 0)} MB/s"
        )
    section(f"10. client overhead: smoothpath.client.Client.plan against the raw server time ({SAMPLE_COUNT} samples)")
    R["client"] = fig_client_overhead(poses[: 40 if quick else 100], 3 if quick else 5, 1 if quick else 3)
    from client_overhead import describe as describe_client

    print(describe_client(R["client"]))

    section("11. paths among obstacles (core.planners.obstacles; bench/obstacles_bench.py)")
    sys.path.insert(0, str(ROOT / "bench"))
    from obstacles_bench import fig_obstacles, print_figure  # noqa: E402

    R["obstacles"] = fig_obstacles(cache, quick, R["solve"]["limits_k1_s1"]["median_us"])
    print_figure(R["obstacles"], fmt)

    R["elapsed_s"] = time.perf_counter() - t_begin
    rows = summary_rows(R)
    R["summary"] = [dict(zip(("figure", "value", "unit", "target", "status"), row)) for row in rows]
    section(f"summary ({R['mode']}, {R['elapsed_s']:.1f} s)")
    print_table(rows)

    out_path.parent.mkdir(parents=True, exist_ok=True)
    with open(out_path, "w") as fh:
        json.dump(finite_or_none(R), fh, indent=2, allow_nan=False)
        fh.write("\n")
    print(f"\nwrote {out_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
