"""Service settings, read from ``SMOOTHPATH_*`` environment variables.

Plain frozen dataclasses (no pydantic-settings): ``Settings.from_env()`` reads
the environment once, validates every value and names the variable at fault.
An unset or empty variable keeps its default, except ``SMOOTHPATH_API_KEYS``: set
to no key it is refused, so that a deployment's missing secret cannot turn
authentication off.  A ``SMOOTHPATH_*`` variable that is no setting (a misspelt
name) is ignored; :func:`unknown_variables` lists them, and the app logs them as
a warning when it reads its settings from the environment.

==================================  ===========  ===================================
variable                            default      meaning
==================================  ===========  ===================================
SMOOTHPATH_HOST                     127.0.0.1    interface uvicorn binds
SMOOTHPATH_PORT                     8000         TCP port
SMOOTHPATH_WORKERS                  1            uvicorn worker processes
SMOOTHPATH_LOG_LEVEL                info         uvicorn / service log level
SMOOTHPATH_MAX_SAMPLES              100000       cap on samples in one answer
SMOOTHPATH_POSE_TABLE_CACHE_SIZE    32           pose tables kept (LRU)
SMOOTHPATH_MAX_BODY_BYTES           4194304      largest request body (413 over it)
SMOOTHPATH_MAX_WAYPOINTS            50           most via points in one /plan (<= 1000)
SMOOTHPATH_MAX_OBSTACLES            1000         most obstacles in one /plan or batch (<= 10000)
SMOOTHPATH_MAX_OBSTACLE_VERTICES    20000        most positions in all obstacles and keep_in
SMOOTHPATH_SOLVE_BUDGET_S           10           solve-time budget of one request (s)
SMOOTHPATH_MAX_IN_FLIGHT            64           solver requests admitted per worker
SMOOTHPATH_MAX_CONCURRENT_ROUTES    2            routes (via points) solved at once per worker
SMOOTHPATH_PLAN_THREADS             1            threads solving two-pose /plan per worker (FIFO); 0: FastAPI's pool
SMOOTHPATH_PLAN_INLINE_SAMPLES      1000         two-pose /plan of at most this many samples: in the event loop
SMOOTHPATH_MALLOC_THRESHOLD_MB      32           glibc mmap threshold (MiB; trim: twice it); 0: glibc's defaults
SMOOTHPATH_FAST_PATH                on           plain POST /plan and /plan/batch around FastAPI's request handling
SMOOTHPATH_GC_PAUSE                 on           the cyclic garbage collector paused while a batch is read and answered
SMOOTHPATH_STREAM_PIECE_KB          2048         a list batch answer over this many KiB is sent in pieces
SMOOTHPATH_LOG_FORMAT               json         log lines: json (one object a line) or text
SMOOTHPATH_API_KEYS                 (none)       comma-separated API keys; set: a key is required (set to
                                                 no key, such as an empty value, it is refused)
SMOOTHPATH_CORS_ORIGINS             (none)       comma-separated allowed origins, or *
SMOOTHPATH_WARM_MAX_CURVATURE       1            warm-up shape: max curvature, 1/m
SMOOTHPATH_WARM_MAX_CURVATURE_RATE  (none)       warm-up shape: curvature rate, 1/m^2
SMOOTHPATH_WARM_MAX_CURVATURE_ACCEL (none)       warm-up shape: curvature accel, 1/m^3
SMOOTHPATH_WARM_C                   auto         warm-up shape: c in [0.2, 10] or auto
==================================  ===========  ===================================
"""

from __future__ import annotations

import difflib
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["ENV_PREFIX", "SETTING_NAMES", "Settings", "SettingsError", "WarmShape", "unknown_variables"]

ENV_PREFIX = "SMOOTHPATH_"
#: The schema's (and the core's) own cap on via points; SMOOTHPATH_MAX_WAYPOINTS may only lower it.
MAX_WAYPOINTS_LIMIT = 1000
#: The schema's own cap on obstacles; SMOOTHPATH_MAX_OBSTACLES may only lower it.
MAX_OBSTACLES_LIMIT = 10_000
#: Largest SMOOTHPATH_MAX_OBSTACLE_VERTICES (a 4 MiB body holds about 200 000 positions).
MAX_OBSTACLE_VERTICES_LIMIT = 1_000_000
_LOG_LEVELS = ("critical", "error", "warning", "info", "debug", "trace")
_LOG_FORMATS = ("json", "text")
_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")
#: Shortest API key accepted (characters).
MIN_API_KEY_LENGTH = 16


class SettingsError(ValueError):
    """A setting (environment variable) has a value the service cannot use."""


def _positive_finite(name: str, value: float | None, *, optional: bool) -> None:
    if value is None:
        if not optional:
            raise SettingsError(f"{name} is required")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SettingsError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise SettingsError(f"{name} must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class WarmShape:
    """The curve shape whose pose table is built at start-up (before /ready is 200)."""

    max_curvature: float = 1.0
    max_curvature_rate: float | None = None
    max_curvature_accel: float | None = None
    c: float | str = "auto"

    def __post_init__(self) -> None:
        _positive_finite(f"{ENV_PREFIX}WARM_MAX_CURVATURE", self.max_curvature, optional=False)
        _positive_finite(f"{ENV_PREFIX}WARM_MAX_CURVATURE_RATE", self.max_curvature_rate, optional=True)
        _positive_finite(f"{ENV_PREFIX}WARM_MAX_CURVATURE_ACCEL", self.max_curvature_accel, optional=True)
        if self.c != "auto":
            if isinstance(self.c, bool) or not isinstance(self.c, (int, float)) or not (0.2 <= self.c <= 10):
                raise SettingsError(f"{ENV_PREFIX}WARM_C must be 'auto' or a number in [0.2, 10], got {self.c!r}")


@dataclass(frozen=True)
class Settings:
    host: str = "127.0.0.1"
    port: int = 8000
    workers: int = 1
    log_level: str = "info"
    max_samples: int = 100_000
    pose_table_cache_size: int = 32
    #: Largest request body in bytes (a 10000-item batch is about 2 MB).
    max_body_bytes: int = 4 * 1024 * 1024
    #: Most via points of one /plan (a route costs up to ~0.2 s of CPU per via point).
    max_waypoints: int = 50
    #: Most obstacles (GeoJSON Polygons or MultiPolygons) in one /plan or /plan/batch.
    max_obstacles: int = 1000
    #: Most positions in all rings of the obstacles and the keep-in polygon of one request.
    max_obstacle_vertices: int = 20_000
    #: Solve-time budget of one request (s).
    solve_budget_s: float = 10.0
    #: Solver requests (POST /plan, /plan/batch, /profile) admitted into one worker at once.
    max_in_flight: int = 64
    #: Routes through via points solved at once by one worker.
    max_concurrent_routes: int = 2
    #: Threads of one worker that solve two-pose POST /plan requests, in arrival order
    #: (service.fastpath); only one thread runs Python at a time (the GIL), so more of them
    #: add switching, not speed, but let a small request pass one with very many samples.
    plan_threads: int = 1
    #: Two-pose POST /plan requests asking for at most this many samples (by count; the
    #: default is 200) are solved in the event loop itself, without a thread hand-off: each
    #: holds the loop for about 0.3-2 ms, and a hand-off costs about 0.1 ms of CPU (the GIL
    #: changing threads twice).  More samples, or a step: the plan threads.  0: always them.
    plan_inline_samples: int = 1000
    #: glibc's mmap threshold (MiB) for each worker, its trim threshold twice that
    #: (service.allocator: large numpy temporaries stay on the heap, no page faults); 0:
    #: glibc's own (adaptive) defaults.
    malloc_threshold_mb: int = 32
    #: The plain two-pose POST /plan and POST /plan/batch go around FastAPI's request handling
    #: (service.fastpath, service.batch_fastpath).
    fast_path: bool = True
    #: The cyclic garbage collector paused while a POST /plan/batch is parsed, planned and written
    #: (service.gcpause).
    gc_pause: bool = True
    #: A POST /plan/batch list answer of more than this many KiB is sent in pieces of about that
    #: size while the next is written (chunked; service.streaming); 0: in one piece, with a
    #: Content-Length.
    stream_piece_kb: int = 2048
    log_format: str = "json"
    #: API keys; empty: no authentication.  Never shown by repr (nor logged).
    api_keys: tuple[str, ...] = field(default=(), repr=False)
    cors_origins: tuple[str, ...] = ()
    warm: WarmShape = field(default_factory=WarmShape)

    def __post_init__(self) -> None:
        if not self.host:
            raise SettingsError(f"{ENV_PREFIX}HOST must not be empty")
        _int_in(f"{ENV_PREFIX}PORT", self.port, 1, 65535)
        _int_in(f"{ENV_PREFIX}WORKERS", self.workers, 1, 512)
        _int_in(f"{ENV_PREFIX}MAX_SAMPLES", self.max_samples, 1, 100_000_000)
        _int_in(f"{ENV_PREFIX}POSE_TABLE_CACHE_SIZE", self.pose_table_cache_size, 1, 1_000_000)
        _int_in(f"{ENV_PREFIX}MAX_BODY_BYTES", self.max_body_bytes, 1024, 1 << 30)
        _int_in(f"{ENV_PREFIX}MAX_WAYPOINTS", self.max_waypoints, 0, MAX_WAYPOINTS_LIMIT)
        _int_in(f"{ENV_PREFIX}MAX_OBSTACLES", self.max_obstacles, 0, MAX_OBSTACLES_LIMIT)
        _int_in(f"{ENV_PREFIX}MAX_OBSTACLE_VERTICES", self.max_obstacle_vertices, 0, MAX_OBSTACLE_VERTICES_LIMIT)
        _int_in(f"{ENV_PREFIX}MAX_IN_FLIGHT", self.max_in_flight, 1, 100_000)
        _int_in(f"{ENV_PREFIX}MAX_CONCURRENT_ROUTES", self.max_concurrent_routes, 1, 10_000)
        _int_in(f"{ENV_PREFIX}PLAN_THREADS", self.plan_threads, 0, 64)
        _int_in(f"{ENV_PREFIX}PLAN_INLINE_SAMPLES", self.plan_inline_samples, 0, 100_000)
        _int_in(f"{ENV_PREFIX}MALLOC_THRESHOLD_MB", self.malloc_threshold_mb, 0, 32)
        _int_in(f"{ENV_PREFIX}STREAM_PIECE_KB", self.stream_piece_kb, 0, 1 << 20)
        for name in ("fast_path", "gc_pause"):
            if not isinstance(getattr(self, name), bool):
                raise SettingsError(f"{ENV_PREFIX}{name.upper()} must be on or off, got {getattr(self, name)!r}")
        _positive_finite(f"{ENV_PREFIX}SOLVE_BUDGET_S", self.solve_budget_s, optional=False)
        if self.solve_budget_s > 3600:
            raise SettingsError(f"{ENV_PREFIX}SOLVE_BUDGET_S must be at most 3600, got {self.solve_budget_s!r}")
        if self.log_format not in _LOG_FORMATS:
            raise SettingsError(
                f"{ENV_PREFIX}LOG_FORMAT must be one of {', '.join(_LOG_FORMATS)}, got {self.log_format!r}"
            )
        for key in self.api_keys:
            if len(key) < MIN_API_KEY_LENGTH or any(ch.isspace() or ch == "," for ch in key) or not key.isprintable():
                raise SettingsError(
                    f"{ENV_PREFIX}API_KEYS: every key must be at least {MIN_API_KEY_LENGTH} printable "
                    "characters without spaces or commas"
                )
        for origin in self.cors_origins:
            if origin != "*" and not (origin.startswith("http://") or origin.startswith("https://")):
                raise SettingsError(
                    f"{ENV_PREFIX}CORS_ORIGINS: each origin must be * or start with http:// or https://, got {origin!r}"
                )
        if self.log_level not in _LOG_LEVELS:
            raise SettingsError(
                f"{ENV_PREFIX}LOG_LEVEL must be one of {', '.join(_LOG_LEVELS)}, got {self.log_level!r}"
            )

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Settings:
        """Build settings from ``environ`` (default ``os.environ``); unset or empty variables keep defaults."""
        env = os.environ if environ is None else environ
        default = cls()

        def raw(name: str) -> str | None:
            if name not in SETTING_NAMES:  # pragma: no cover - every name read is listed (tests)
                raise KeyError(f"{ENV_PREFIX}{name} is not in SETTING_NAMES")
            value = env.get(ENV_PREFIX + name)
            if value is None or not value.strip():
                return None
            return value.strip()

        def as_int(name: str, fallback: int) -> int:
            value = raw(name)
            if value is None:
                return fallback
            try:
                return int(value)
            except ValueError:
                raise SettingsError(f"{ENV_PREFIX}{name} must be an integer, got {value!r}") from None

        def as_float(name: str, fallback: float | None) -> float | None:
            value = raw(name)
            if value is None:
                return fallback
            try:
                return float(value)
            except ValueError:
                raise SettingsError(f"{ENV_PREFIX}{name} must be a number, got {value!r}") from None

        def as_bool(name: str, fallback: bool) -> bool:
            value = raw(name)
            if value is None:
                return fallback
            if value.lower() in _TRUE:
                return True
            if value.lower() in _FALSE:
                return False
            raise SettingsError(f"{ENV_PREFIX}{name} must be on or off (1/0, true/false, yes/no), got {value!r}")

        def as_list(name: str) -> tuple[str, ...]:
            value = raw(name)
            return () if value is None else tuple(part.strip() for part in value.split(",") if part.strip())

        api_keys = as_list("API_KEYS")
        if not api_keys and ENV_PREFIX + "API_KEYS" in env:
            # fail closed: an empty secret (a deployment's missing value) must not turn authentication off
            raise SettingsError(
                f"{ENV_PREFIX}API_KEYS is set but holds no key ({env[ENV_PREFIX + 'API_KEYS']!r}); give the keys, "
                "or unset the variable to serve without authentication"
            )

        c_raw = raw("WARM_C")
        c: float | str = default.warm.c
        if c_raw is not None:
            c = "auto" if c_raw.lower() == "auto" else as_float("WARM_C", None)  # type: ignore[assignment]

        warm = WarmShape(
            max_curvature=as_float("WARM_MAX_CURVATURE", default.warm.max_curvature),  # type: ignore[arg-type]
            max_curvature_rate=as_float("WARM_MAX_CURVATURE_RATE", default.warm.max_curvature_rate),
            max_curvature_accel=as_float("WARM_MAX_CURVATURE_ACCEL", default.warm.max_curvature_accel),
            c=c,
        )
        return cls(
            host=raw("HOST") or default.host,
            port=as_int("PORT", default.port),
            workers=as_int("WORKERS", default.workers),
            log_level=(raw("LOG_LEVEL") or default.log_level).lower(),
            max_samples=as_int("MAX_SAMPLES", default.max_samples),
            pose_table_cache_size=as_int("POSE_TABLE_CACHE_SIZE", default.pose_table_cache_size),
            max_body_bytes=as_int("MAX_BODY_BYTES", default.max_body_bytes),
            max_waypoints=as_int("MAX_WAYPOINTS", default.max_waypoints),
            max_obstacles=as_int("MAX_OBSTACLES", default.max_obstacles),
            max_obstacle_vertices=as_int("MAX_OBSTACLE_VERTICES", default.max_obstacle_vertices),
            solve_budget_s=as_float("SOLVE_BUDGET_S", default.solve_budget_s),  # type: ignore[arg-type]
            max_in_flight=as_int("MAX_IN_FLIGHT", default.max_in_flight),
            max_concurrent_routes=as_int("MAX_CONCURRENT_ROUTES", default.max_concurrent_routes),
            plan_threads=as_int("PLAN_THREADS", default.plan_threads),
            plan_inline_samples=as_int("PLAN_INLINE_SAMPLES", default.plan_inline_samples),
            malloc_threshold_mb=as_int("MALLOC_THRESHOLD_MB", default.malloc_threshold_mb),
            fast_path=as_bool("FAST_PATH", default.fast_path),
            gc_pause=as_bool("GC_PAUSE", default.gc_pause),
            stream_piece_kb=as_int("STREAM_PIECE_KB", default.stream_piece_kb),
            log_format=(raw("LOG_FORMAT") or default.log_format).lower(),
            api_keys=api_keys,
            cors_origins=tuple(origin.rstrip("/") if origin != "*" else origin for origin in as_list("CORS_ORIGINS")),
            warm=warm,
        )


#: The variables :meth:`Settings.from_env` reads, without the prefix.
SETTING_NAMES = (
    "HOST",
    "PORT",
    "WORKERS",
    "LOG_LEVEL",
    "LOG_FORMAT",
    "MAX_SAMPLES",
    "POSE_TABLE_CACHE_SIZE",
    "MAX_BODY_BYTES",
    "MAX_WAYPOINTS",
    "MAX_OBSTACLES",
    "MAX_OBSTACLE_VERTICES",
    "SOLVE_BUDGET_S",
    "MAX_IN_FLIGHT",
    "MAX_CONCURRENT_ROUTES",
    "PLAN_THREADS",
    "PLAN_INLINE_SAMPLES",
    "MALLOC_THRESHOLD_MB",
    "FAST_PATH",
    "GC_PAUSE",
    "STREAM_PIECE_KB",
    "API_KEYS",
    "CORS_ORIGINS",
    "WARM_MAX_CURVATURE",
    "WARM_MAX_CURVATURE_RATE",
    "WARM_MAX_CURVATURE_ACCEL",
    "WARM_C",
)


def unknown_variables(environ: Mapping[str, str] | None = None) -> list[tuple[str, str | None]]:
    """The ``SMOOTHPATH_*`` variables of ``environ`` (default ``os.environ``) that are no setting,
    each with the setting whose name it most resembles, or None (a misspelt name would otherwise
    be ignored in silence): ``[("SMOOTHPATH_MAX_SAMPLE", "SMOOTHPATH_MAX_SAMPLES")]``."""
    env = os.environ if environ is None else environ
    out: list[tuple[str, str | None]] = []
    for name in sorted(env):
        if not name.startswith(ENV_PREFIX) or name[len(ENV_PREFIX) :] in SETTING_NAMES:
            continue
        close = difflib.get_close_matches(name[len(ENV_PREFIX) :], SETTING_NAMES, n=1, cutoff=0.8)
        out.append((name, ENV_PREFIX + close[0] if close else None))
    return out


def _int_in(name: str, value: int, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SettingsError(f"{name} must be an integer, got {value!r}")
    if not low <= value <= high:
        raise SettingsError(f"{name} must be in [{low}, {high}], got {value}")
