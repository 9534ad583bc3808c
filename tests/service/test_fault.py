"""Killing one of two uvicorn workers under load loses only the requests in flight on it, and the
worker is replaced (bench/fault.py, ``make fault``, here in a shorter run)."""

from __future__ import annotations

import json


def test_a_killed_worker_loses_only_its_requests_in_flight_and_is_replaced(tmp_path, capsys, bench_script) -> None:
    fault = bench_script("fault")
    out = tmp_path / "fault.json"
    status = fault.main(["--concurrency", "4", "--before", "1.5", "--after", "2", "--out", str(out)])
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert status == 0 and result["passed"], printed
    assert all(result["checks"].values()), result["checks"]
    assert result["failed"] <= 4 and result["non_200"] == 0
    assert result["answered_200"] + result["failed"] == result["requests_sent"]
    assert result["replacement"] not in result["workers_before"]
    assert "server stopped" in printed
