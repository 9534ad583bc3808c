"""bench/load.py (``make load``) works end to end on a tiny run and always stops its server.

The load check itself is not a test; this only runs it for half a second per
phase with two connections, to keep the script from rotting.
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def load(bench_script):
    return bench_script("load")


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2] != "Z"


def test_a_short_run_reports_both_phases_and_stops_the_server(load, tmp_path, capsys):
    out = tmp_path / "load.json"
    status = load.main(
        [
            "--duration",
            "0.5",
            "--warmup",
            "0.2",
            "--concurrency",
            "2",
            "--batch-items",
            "3",
            "--stagger-ms",
            "1",
            "--out",
            str(out),
        ]
    )
    printed = capsys.readouterr().out
    assert status == 0, printed
    result = json.loads(out.read_text())
    plan, batch = result["phases"]
    assert (plan["path"], batch["path"]) == ("/plan", "/plan/batch")
    assert plan["requests"] > 0 and plan["errors"] == 0, plan
    assert batch["errors"] == 0 and batch["item_errors"] == 0, batch
    assert plan["latency_ms"]["p50"] <= plan["latency_ms"]["p99"] <= plan["latency_ms"]["max"]
    assert {t["figure"] for t in result["targets"]} == {"/plan requests/s", "/plan p99 latency (ms)", "/plan errors"}
    assert "req/s" in printed and "p99 ms" in printed and "server stopped" in printed
    pids = plan["server_pids"]
    assert pids, "the server's worker processes were not found"
    assert not any(_alive(pid) for pid in pids), "a server process outlived the run"


def test_the_server_is_stopped_when_the_run_fails(load, tmp_path, monkeypatch):
    monkeypatch.setenv("SMOOTHPATH_MAX_SAMPLES", "0")  # the server refuses to start: a bad setting
    started = []
    real = load.Server

    def spy(*args, **kwargs):
        server = real(*args, **kwargs)
        started.append(server)
        return server

    monkeypatch.setattr(load, "Server", spy)
    with pytest.raises(RuntimeError, match="exited early"):
        load.main(["--duration", "0.5", "--out", str(tmp_path / "never.json")])
    (server,) = started
    assert server.process.returncode is not None
    assert not (tmp_path / "never.json").exists()
    with socket.socket() as sock:  # nothing listens on its port
        assert sock.connect_ex(("127.0.0.1", server.port)) != 0
    assert os.path.exists(server.log_path) and "SMOOTHPATH_MAX_SAMPLES" in Path(server.log_path).read_text()
