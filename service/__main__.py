"""``python -m smoothpath.service``: serve the app with uvicorn, host/port/workers from SMOOTHPATH_* settings.

With more than one worker the Prometheus metrics of all workers are gathered
through prometheus-client's multiprocess mode: ``PROMETHEUS_MULTIPROC_DIR`` is
set here, before any worker starts (a fresh temporary directory, removed at
exit, unless the environment names one, which is then emptied first).
uvicorn's own access log is off: the service writes one JSON access line per
request, with its request id (logger ``smoothpath.access``).  uvicorn's ``Server`` header
is off too.

The HTTP parser and the event loop are uvicorn's fast ones when installed (they
are dependencies of the project): ``httptools`` (C, llhttp) instead of the
pure-Python ``h11``, and ``uvloop`` (libuv) instead of asyncio's loop; together
they take about 0.1 ms less CPU per /plan request (the parser most of it).
Without them (e.g. uvloop on Windows) the server falls back to h11 and asyncio
(:func:`server_implementation`).
"""

from __future__ import annotations

import atexit
import glob
import importlib.util
import os
import shutil
import sys
import tempfile
from typing import Any, TypedDict

import uvicorn

from .settings import Settings, SettingsError

MULTIPROC_ENV = "PROMETHEUS_MULTIPROC_DIR"  # = service.metrics.MULTIPROC_ENV (not imported: see above)


def log_config(level: str, fmt: str = "json") -> dict[str, Any]:
    """uvicorn's logging set-up, plus the service's own ``smoothpath`` loggers on the same handler."""
    from .observability import log_config as config

    return config(level, fmt)


class ServerImplementation(TypedDict):
    """uvicorn.run's ``http`` and ``loop`` arguments."""

    http: str
    loop: str


def server_implementation() -> ServerImplementation:
    """uvicorn's ``http`` and ``loop``: httptools and uvloop when importable, else h11 and asyncio."""

    def installed(name: str) -> bool:
        return importlib.util.find_spec(name) is not None

    loop = "uvloop" if installed("uvloop") else "asyncio"
    return {"http": "httptools" if installed("httptools") else "h11", "loop": loop}


def _multiprocess_metrics_dir() -> None:
    path = os.environ.get(MULTIPROC_ENV)
    if path:
        os.makedirs(path, exist_ok=True)
        for stale in glob.glob(os.path.join(path, "*.db")):
            os.remove(stale)
        return
    path = tempfile.mkdtemp(prefix="smoothpath-metrics-")
    os.environ[MULTIPROC_ENV] = path
    atexit.register(shutil.rmtree, path, ignore_errors=True)


def main() -> int:
    try:
        settings = Settings.from_env()
    except SettingsError as exc:
        print(f"smoothpath: bad setting: {exc}", file=sys.stderr)
        return 2
    if settings.workers > 1:
        _multiprocess_metrics_dir()  # before anything imports prometheus_client
    uvicorn.run(
        "smoothpath.service.app:create_app",
        factory=True,
        host=settings.host,
        port=settings.port,
        workers=settings.workers,
        log_level=settings.log_level,
        log_config=log_config(settings.log_level, settings.log_format),
        access_log=False,
        # no "server: uvicorn" on every answer: it tells a scanner what to probe, and a client
        # nothing (each answer still has its Date, which RFC 9110 asks of an origin server)
        server_header=False,
        timeout_graceful_shutdown=30,
        **server_implementation(),
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
