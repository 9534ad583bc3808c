"""`python -m smoothpath.service` really serves: start it on a free loopback port (tests/conftest.py), talk to it,
stop it."""

from __future__ import annotations

import json
import urllib.error
import urllib.request
from pathlib import Path


def _get(url: str) -> tuple[int, dict]:
    try:
        with urllib.request.urlopen(url, timeout=5) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_python_m_service_serves_on_the_configured_port(running_service) -> None:
    with running_service() as service:
        base = service.base
        status, body = _get(f"{base}/ready")
        assert status == 200 and body["status"] == "ready"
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
        maps = Path(f"/proc/{service.process.pid}/maps")
        if maps.exists():
            mapped = maps.read_text()
            assert "httptools" in mapped and "uvloop" in mapped, "the server runs without httptools/uvloop"
