"""`python -m service` really serves: start it on a free loopback port, talk to it, stop it."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
START_TIMEOUT_S = 120


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _get(url: str) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(url, timeout=5) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_python_m_service_serves_on_the_configured_port() -> None:
    port = _free_port()
    env = {**os.environ, "SMOOTHPATH_HOST": "127.0.0.1", "SMOOTHPATH_PORT": str(port), "SMOOTHPATH_WORKERS": "1"}
    process = subprocess.Popen(
        [sys.executable, "-m", "service"], cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        status = None
        while time.monotonic() < deadline:
            assert process.poll() is None, f"server exited early:\n{process.stdout.read() if process.stdout else ''}"
            try:
                status, body = _get(f"{base}/ready")
            except (urllib.error.URLError, ConnectionError, OSError):
                status = None
            if status == 200:
                break
            time.sleep(0.2)
        assert status == 200, "server did not become ready"
        assert body["status"] == "ready"
        assert _get(f"{base}/health") == (200, {"status": "ok"})

        request = urllib.request.Request(
            f"{base}/profile",
            data=json.dumps({"limits": {"max_curvature": 1.0}, "sampling": {"count": 3}}).encode(),
            headers={"Content-Type": "application/json"},
            method="POST",
        )
        with urllib.request.urlopen(request, timeout=30) as response:
            assert response.status == 200
            answer = json.loads(response.read())
        assert len(answer["samples"]["s"]) == 3
        # uvicorn's C parser and libuv loop (dependencies of the project), not h11 and asyncio: with one
        # worker the server process itself serves, and has their extension modules mapped
        maps = Path(f"/proc/{process.pid}/maps")
        if maps.exists():
            mapped = maps.read_text()
            assert "httptools" in mapped and "uvloop" in mapped, "the server runs without httptools/uvloop"
    finally:
        process.terminate()
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)
        if process.stdout:
            process.stdout.close()
