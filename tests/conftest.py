"""Fixtures shared by the test directories: a real `python -m smoothpath.service` on a free loopback port."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
START_TIMEOUT_S = 120
STOP_TIMEOUT_S = 20


@dataclass
class Service:
    """A running server: its base URL and process."""

    base: str
    process: subprocess.Popen


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _ready(base: str) -> bool:
    try:
        with urllib.request.urlopen(f"{base}/ready", timeout=5) as response:
            return response.status == 200
    except (urllib.error.URLError, ConnectionError, OSError):
        return False


@contextmanager
def _running_service(extra_env: dict | None = None) -> Iterator[Service]:
    """`python -m smoothpath.service` with one worker on a free loopback port, until the block ends: the
    test fails (with the server's log) if it exits early or is not ready in START_TIMEOUT_S."""
    port = _free_port()
    env = {
        **os.environ,
        "SMOOTHPATH_HOST": "127.0.0.1",
        "SMOOTHPATH_PORT": str(port),
        "SMOOTHPATH_WORKERS": "1",
        "SMOOTHPATH_LOG_LEVEL": "warning",
        **(extra_env or {}),
    }
    with tempfile.TemporaryFile(mode="w+") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "smoothpath.service"], cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT
        )
        base = f"http://127.0.0.1:{port}"
        try:
            deadline = time.monotonic() + START_TIMEOUT_S
            while not _ready(base):
                if process.poll() is not None:
                    log.seek(0)
                    pytest.fail(f"the server exited early:\n{log.read()}")
                if time.monotonic() > deadline:
                    pytest.fail("the server did not become ready")
                time.sleep(0.1)
            yield Service(base, process)
        finally:
            process.terminate()
            try:
                process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=10)


@pytest.fixture(scope="session")
def running_service():
    """The context manager that runs a real server (extra environment as its argument)."""
    return _running_service
