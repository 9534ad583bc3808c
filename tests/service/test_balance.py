"""Several uvicorn workers take new connections in turn (service/balance.py)."""

from __future__ import annotations

import asyncio
import importlib.util
import queue
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

from smoothpath.service import balance

ROOT = Path(__file__).resolve().parents[2]
linux_only = pytest.mark.skipif(not balance.available(), reason="first-come-first-served accept() is Linux's")


def _server_process_module():
    spec = importlib.util.spec_from_file_location(
        "smoothpath_bench_server_process", ROOT / "bench" / "server_process.py"
    )
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _wait_until_blocked_in_accept(threads: list[threading.Thread], timeout_s: float = 10.0) -> None:
    """Until every thread sleeps in accept().  On a loaded machine a thread that has just handed a
    connection over can wait for a CPU (state R) long enough for the next connections to arrive,
    and a thread that runs takes whatever is queued, out of turn: the turns are the kernel's among
    the threads blocked in accept() (state S, and Linux's wchan names inet_csk_accept; where
    the kernel hides wchan it reads 0, and state S is taken as enough)."""
    deadline = time.monotonic() + timeout_s
    while True:
        states = []
        for t in threads:
            task = Path(f"/proc/self/task/{t.native_id}")
            states.append(
                (
                    task.joinpath("stat").read_text().rsplit(")", 1)[1].split()[0],
                    task.joinpath("wchan").read_text().strip(),
                )
            )
        if all(state == "S" and wchan in ("inet_csk_accept", "0") for state, wchan in states):
            return
        assert time.monotonic() < deadline, f"the accept threads are not blocked in accept(): {states}"
        time.sleep(0.0005)


@linux_only
def test_two_accepting_servers_on_one_socket_take_the_connections_in_turn() -> None:
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    loop = balance.new_event_loop()
    runner = threading.Thread(target=loop.run_forever, daemon=True)
    runner.start()
    adopted: queue.Queue[int] = queue.Queue()

    class Tagged(asyncio.Protocol):
        def __init__(self, which: int) -> None:
            self.which = which

        def connection_made(self, transport) -> None:
            adopted.put(self.which)

    async def start(which: int):
        return await loop.create_server(lambda: Tagged(which), sock=listener, backlog=64)

    servers = [asyncio.run_coroutine_threadsafe(start(i), loop).result(10) for i in (0, 1)]
    assert all(isinstance(s, balance.AcceptThreadServer) for s in servers)
    clients, order = [], []
    try:
        for _ in range(20):
            _wait_until_blocked_in_accept([server._thread for server in servers])
            clients.append(socket.create_connection(("127.0.0.1", port)))
            order.append(adopted.get(timeout=10))
        assert order.count(0) == order.count(1) == 10, order
        assert all(a != b for a, b in zip(order, order[1:])), order  # strictly in turn
    finally:
        for server in servers:
            server.close()
        for client in clients:
            client.close()
        for server in servers:
            server._thread.join(10)
            assert not server._thread.is_alive()
        loop.call_soon_threadsafe(loop.stop)
        runner.join(10)
        loop.close()
        listener.close()


def test_create_server_without_a_socket_is_the_loops_own() -> None:
    loop = balance.new_event_loop()
    try:
        server = loop.run_until_complete(loop.create_server(asyncio.Protocol, "127.0.0.1", 0))
        assert not isinstance(server, balance.AcceptThreadServer)
        server.close()
        loop.run_until_complete(server.wait_closed())
    finally:
        loop.close()


def test_python_m_service_balances_only_with_several_workers() -> None:
    from smoothpath.service.__main__ import server_implementation

    assert server_implementation(1)["loop"] == "uvloop"
    expected = "smoothpath.service.balance:new_event_loop" if balance.available() else "uvloop"
    assert server_implementation(2)["loop"] == expected


@linux_only
def test_two_workers_of_python_m_service_take_new_connections_in_turn(tmp_path) -> None:
    sp = _server_process_module()
    port = sp.free_port()
    server = sp.ServiceProcess(port, 2, tmp_path / "server.log")
    clients: list[socket.socket] = []

    def connect() -> None:
        sock = socket.create_connection((sp.HOST, port), timeout=30)
        sock.sendall(b"GET /health HTTP/1.1\r\nHost: x\r\n\r\n")
        answer = b""
        while not answer.endswith(b'{"status":"ok"}'):
            chunk = sock.recv(4096)
            assert chunk, answer
            answer += chunk
        clients.append(sock)

    try:
        server.wait_ready(120, until=lambda: len(server.workers()) == 2)
        workers = server.workers()
        # until both workers serve (the second may still be starting when the first answers /ready)
        for _ in range(200):
            connect()
            if all(sp.established_connections(workers, port)):
                break
        before = sp.established_connections(workers, port)
        assert all(before), before
        for _ in range(16):
            connect()
        after = sp.established_connections(workers, port)
        taken = [b - a for a, b in zip(before, after)]
        assert sum(taken) == 16 and abs(taken[0] - taken[1]) <= 2, taken
    finally:
        for sock in clients:
            sock.close()
        server.stop()
