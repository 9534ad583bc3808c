"""Figure 11 of bench/run.py: paths among obstacles (core.planners.obstacles, docs/obstacles.md).

Per scenario family of bench/obstacle_scenarios.py: the share solved, the solve time of
``plan_in_world`` (one call per scenario, table warm; median and p95, also as ratios to figure 1's
obstacle-free single-solve median of the same run), the certified ``min_clearance`` and the length
against a geometric lower bound: the shortest path of a point keeping the same clearance (the
obstacles grown by it with round joins inscribed in the true buffers, the visibility graph of their
reflex vertices, core.world.roadmap.Roadmap.visibility_path).  Then POST /plan/batch end to end
(httpx.ASGITransport, samples off): 1000 legs on one 200-obstacle map, mostly clear, against the same
legs without obstacles, per item.
"""

from __future__ import annotations

import asyncio
import math
import time

import numpy as np
import obstacle_scenarios as SC

from smoothpath.core.errors import NoPath
from smoothpath.core.planners.obstacles import plan_in_world
from smoothpath.core.shapes.tuning import Limits, tune
from smoothpath.core.world.polygons import build_world
from smoothpath.core.world.roadmap import Roadmap

__all__ = ["fig_obstacles", "COUNTS", "QUICK_COUNTS"]

#: Scenarios per family (make bench), and with --quick.
COUNTS = {"wall_gap": 30, "slalom": 30, "u_trap": 30, "corridor": 30, "boxes20": 50, "boxes200": 12}
QUICK_COUNTS = {"wall_gap": 6, "slalom": 6, "u_trap": 6, "corridor": 6, "boxes20": 10, "boxes200": 3}
BUDGET_S = 10.0
BATCH_LEGS = 1000


def _lower_bound(world, s) -> float | None:
    pts = [s["start"][:2], s["goal"][:2]]
    rm = Roadmap(world, s["clearance"], points=pts, pad=4.0 + s["clearance"], join="round")
    found = rm.visibility_path(pts[0], pts[1])
    return None if found is None else found[0]


def _family(table, family: str, count: int) -> dict:
    times, clear, ratios, solved, fails, methods = [], [], [], 0, [], {}
    for s in SC.scenarios(family, count, seed=0):
        world = build_world([[o] for o in s["obstacles"]], s["keep_in"])
        t0 = time.perf_counter()
        try:
            found = plan_in_world(
                table, s["start"], s["goal"], world, s["clearance"], deadline=time.perf_counter() + BUDGET_S
            )
        except NoPath as exc:
            times.append(time.perf_counter() - t0)
            fails.append({"seed": s["seed"], "message": exc.message[:200]})
            continue
        times.append(time.perf_counter() - t0)
        solved += 1
        methods[found.method] = methods.get(found.method, 0) + 1
        clear.append(found.clearance.lower - s["clearance"])
        lb = _lower_bound(world, s)
        if lb:
            ratios.append(found.plan.length / lb)
    t = np.array(times) * 1e3
    return {
        "scenarios": count,
        "solved": solved,
        "share_solved": solved / count,
        "methods": methods,
        "median_ms": float(np.median(t)),
        "p95_ms": float(np.percentile(t, 95)),
        "max_ms": float(t.max()),
        "min_clearance_over_asked": {
            "median": float(np.median(clear)) if clear else None,
            "min": float(np.min(clear)) if clear else None,
        },
        "length_over_lower_bound": {
            "median": float(np.median(ratios)) if ratios else None,
            "p95": float(np.percentile(ratios, 95)) if ratios else None,
            "max": float(np.max(ratios)) if ratios else None,
        },
        "ratios": ratios,
        "failures": fails[:5],
    }


def _fleet_legs(rng, world, n: int):
    """Legs of 4-12 m on the map whose straight segment keeps 1 m from every obstacle (mostly clear)."""
    legs = []
    while len(legs) < n:
        a = rng.uniform(2.0, 98.0, 2)
        ang = rng.uniform(-math.pi, math.pi)
        b = a + rng.uniform(4.0, 12.0) * np.array([math.cos(ang), math.sin(ang)])
        d, _ = world.chord_distances(a[:1], a[1:], b[:1], b[1:])
        if d[0] < 1.0:
            continue
        legs.append(
            ((float(a[0]), float(a[1]), ang + rng.normal(0, 0.3)), (float(b[0]), float(b[1]), ang + rng.normal(0, 0.3)))
        )
    return legs


def _batch(legs, obstacles, repeats: int) -> dict:
    import httpx

    from smoothpath.service.app import create_app

    app = create_app()

    def item(a, b):
        return {
            "start": {"x": a[0], "y": a[1], "heading": a[2]},
            "goal": {"x": b[0], "y": b[1], "heading": b[2]},
            "limits": {"max_curvature": 1, "max_curvature_rate": 1},
        }

    plain = {"items": [item(a, b) for a, b in legs]}
    shared = dict(plain, obstacles=[{"type": "Polygon", "coordinates": o} for o in obstacles], clearance=0.25)

    async def go():
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://bench", timeout=120) as client:
                out = {}
                for name, body in (("plain", plain), ("obstacles", shared)):
                    await client.post("/plan/batch", json=body)  # warm-up
                    times, errors, methods = [], 0, {}
                    for _ in range(repeats):
                        t0 = time.perf_counter()
                        r = await client.post("/plan/batch", json=body)
                        times.append(time.perf_counter() - t0)
                        js = r.json()
                        errors = js["errors"]
                        for res in js["results"]:
                            m = (res.get("avoidance") or {}).get("method", "error" if "code" in res else "none")
                            methods[m] = methods.get(m, 0) + 1
                    out[name] = {
                        "per_item_us": float(np.median(times)) / len(legs) * 1e6,
                        "errors": errors,
                        "methods": {k: v // repeats for k, v in methods.items()},
                    }
                return out

    res = asyncio.run(go())
    res["legs"] = len(legs)
    res["ratio"] = res["obstacles"]["per_item_us"] / res["plain"]["per_item_us"]
    return res


def fig_obstacles(cache, quick: bool, reference_us: float) -> dict:
    """The figure (a dict for the JSON result); ``reference_us`` is figure 1's median (us)."""
    table = cache.get(tune(Limits(1.0, 1.0), "auto"))
    counts = QUICK_COUNTS if quick else COUNTS
    out = {"reference_solve_median_us": reference_us, "families": {}}
    all_ratios = []
    for family in SC.FAMILIES:
        f = _family(table, family, counts[family])
        f["median_over_reference"] = f["median_ms"] * 1e3 / reference_us
        f["p95_over_reference"] = f["p95_ms"] * 1e3 / reference_us
        all_ratios += f.pop("ratios")
        out["families"][family] = f
    out["length_over_lower_bound_median"] = float(np.median(all_ratios)) if all_ratios else None
    rng = np.random.default_rng(77)
    s = SC.scenario("boxes200", 12345)
    world = build_world([[o] for o in s["obstacles"]], None)
    legs = _fleet_legs(rng, world, 200 if quick else BATCH_LEGS)
    out["batch"] = _batch(legs, s["obstacles"], 1 if quick else 3)
    return out


def print_figure(f: dict, fmt) -> None:
    print(f"reference: figure 1's median {fmt(f['reference_solve_median_us'])} us")
    print(
        f"{'family':<9} {'solved':>9} {'median ms':>10} {'(x ref)':>8} {'p95 ms':>8} {'(x ref)':>8} "
        f"{'clear-asked min':>15} {'len/LB med':>10} {'max':>6}  methods"
    )
    for name, v in f["families"].items():
        c, r = v["min_clearance_over_asked"], v["length_over_lower_bound"]
        print(
            f"{name:<9} {v['solved']:>4}/{v['scenarios']:<4} {fmt(v['median_ms'], 1):>10} "
            f"{fmt(v['median_over_reference'], 0):>8} "
            f"{fmt(v['p95_ms'], 1):>8} {fmt(v['p95_over_reference'], 0):>8} {fmt(c['min'], 4):>15} "
            f"{fmt(r['median'], 3):>10} {fmt(r['max'], 3):>6}  {v['methods']}"
        )
        for fail in v["failures"][:2]:
            print(f"    no path (seed {fail['seed']}): {fail['message']}")
    print(f"length / lower bound, median over all solved scenarios: {fmt(f['length_over_lower_bound_median'], 3)}")
    b = f["batch"]
    print(
        f"POST /plan/batch, {b['legs']} legs on one 200-obstacle map: {fmt(b['obstacles']['per_item_us'])} us/item "
        f"against {fmt(b['plain']['per_item_us'])} us/item without obstacles (x {fmt(b['ratio'], 2)}); "
        f"methods {b['obstacles']['methods']}, errors {b['obstacles']['errors']}"
    )
