"""Prometheus metrics (GET /metrics): requests, latency, solve time, pose-table cache.

==========================================  =========  ==========================================
metric                                      type       labels / meaning
==========================================  =========  ==========================================
smoothpath_requests_total                   counter    route, method, status: answers sent
smoothpath_request_duration_seconds         histogram  route, method, status: time to answer
smoothpath_solve_duration_seconds           histogram  route: solver time of one request
smoothpath_pose_table_cache_hits_total      counter    pose-table cache hits
smoothpath_pose_table_cache_misses_total    counter    pose-table cache misses (a table built)
smoothpath_pose_table_cache_size            gauge      pose tables held (summed over workers)
smoothpath_pose_table_cache_maxsize         gauge      pose tables one worker holds at most
smoothpath_solver_requests_in_flight        gauge      solver requests admitted (summed over workers)
==========================================  =========  ==========================================

``route`` is the route template (``/plan``; ``/web`` for the page's files, ``/docs-assets``), or
``unmatched`` for a path no route serves, so that random paths cannot grow the
number of series.

With several uvicorn workers each is its own process: ``python -m smoothpath.service``
then sets ``PROMETHEUS_MULTIPROC_DIR`` (a fresh directory) before the workers
start, every worker writes its samples there, and GET /metrics -- whichever
worker answers it -- reports the sums over all workers (prometheus-client's
multiprocess mode; gauges of live workers only).  With one worker the
metrics live in the process.
"""

from __future__ import annotations

import os
import threading
import weakref
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, generate_latest

__all__ = ["CONTENT_TYPE", "MULTIPROC_ENV", "observe_request", "observe_solve", "render", "set_in_flight", "sync_cache"]

#: Text exposition format 0.0.4 (every Prometheus version reads it).
CONTENT_TYPE = "text/plain; version=0.0.4; charset=utf-8"
MULTIPROC_ENV = "PROMETHEUS_MULTIPROC_DIR"

_LATENCY_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)
_SOLVE_BUCKETS = (0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0)

REGISTRY = CollectorRegistry()
REQUESTS = Counter(
    "smoothpath_requests_total",
    "HTTP answers sent, by route template, method and status.",
    ["route", "method", "status"],
    registry=REGISTRY,
)
LATENCY = Histogram(
    "smoothpath_request_duration_seconds",
    "Time from the request to the end of its answer (s).",
    ["route", "method", "status"],
    buckets=_LATENCY_BUCKETS,
    registry=REGISTRY,
)
SOLVE = Histogram(
    "smoothpath_solve_duration_seconds",
    "Solver time of one request (s), samples excluded; a batch counts once.",
    ["route"],
    buckets=_SOLVE_BUCKETS,
    registry=REGISTRY,
)
CACHE_HITS = Counter("smoothpath_pose_table_cache_hits_total", "Pose-table cache hits.", registry=REGISTRY)
CACHE_MISSES = Counter(
    "smoothpath_pose_table_cache_misses_total", "Pose-table cache misses (a table was built).", registry=REGISTRY
)
CACHE_SIZE = Gauge(
    "smoothpath_pose_table_cache_size",
    "Pose tables held (summed over live workers).",
    registry=REGISTRY,
    multiprocess_mode="livesum",
)
CACHE_MAXSIZE = Gauge(
    "smoothpath_pose_table_cache_maxsize",
    "Pose tables one worker holds at most.",
    registry=REGISTRY,
    multiprocess_mode="livemax",
)
IN_FLIGHT = Gauge(
    "smoothpath_solver_requests_in_flight",
    "Solver requests admitted into a worker (summed over live workers).",
    registry=REGISTRY,
    multiprocess_mode="livesum",
)

_lock = threading.Lock()
_seen: weakref.WeakKeyDictionary[Any, tuple[int, int]] = weakref.WeakKeyDictionary()
_gauges: list[Any] = [None, None]  # the cache size and maxsize last set (a gauge is set only on a change)


#: The labelled children already made, by label values: ``labels()`` checks and locks on every call.
#: As bounded as the series themselves (route templates, methods, statuses).
_request_children: dict[tuple[str, str, int], tuple[Any, Any]] = {}
_solve_children: dict[str, Any] = {}


def observe_request(route: str, method: str, status: int, seconds: float) -> None:
    key = (route, method, status)
    children = _request_children.get(key)
    if children is None:
        labels = (route, method, str(status))
        children = _request_children[key] = (REQUESTS.labels(*labels), LATENCY.labels(*labels))
    children[0].inc()
    children[1].observe(seconds)


def observe_solve(route: str, seconds: float) -> None:
    child = _solve_children.get(route)
    if child is None:
        child = _solve_children[route] = SOLVE.labels(route)
    child.observe(seconds)


def set_in_flight(n: int) -> None:
    IN_FLIGHT.set(n)


def sync_cache(cache: Any) -> None:
    """Bring the cache counters up to ``cache.stats()`` (the core keeps the counts; we add the increase)."""
    if cache is None:
        return
    stats = cache.stats()
    with _lock:
        hits, misses = _seen.get(cache, (0, 0))
        if stats["hits"] > hits:
            CACHE_HITS.inc(stats["hits"] - hits)
        if stats["misses"] > misses:
            CACHE_MISSES.inc(stats["misses"] - misses)
        _seen[cache] = (max(hits, stats["hits"]), max(misses, stats["misses"]))
        if _gauges[0] != stats["size"]:
            CACHE_SIZE.set(stats["size"])
            _gauges[0] = stats["size"]
        if _gauges[1] != stats["maxsize"]:
            CACHE_MAXSIZE.set(stats["maxsize"])
            _gauges[1] = stats["maxsize"]


def render() -> bytes:
    """The exposition text: this process's metrics, or every worker's in multiprocess mode."""
    if os.environ.get(MULTIPROC_ENV):
        from prometheus_client import multiprocess

        registry = CollectorRegistry()
        multiprocess.MultiProcessCollector(registry)
        return generate_latest(registry)
    return generate_latest(REGISTRY)


def reap_dead_workers() -> None:
    """Drop the live-gauge files of workers that died (multiprocess mode), e.g. one killed and replaced."""
    path = os.environ.get(MULTIPROC_ENV)
    if not path:
        return
    import glob

    from prometheus_client import multiprocess

    for name in glob.glob(os.path.join(path, "gauge_live*_*.db")):
        try:
            pid = int(os.path.basename(name).rsplit("_", 1)[1].split(".")[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _alive(pid):
            try:
                multiprocess.mark_process_dead(pid, path)
            except FileNotFoundError:  # another worker starting at the same time removed it first
                pass


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
