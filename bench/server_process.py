"""``python -m smoothpath.service`` as a process of its own, for the benchmarks (``make load``, ``make fault``).

The server runs on 127.0.0.1 and a free port in its own process group (its own
session), with its output in a log file; ``ServiceProcess.stop()`` always ends
the whole group: SIGTERM, then SIGKILL of the group if anything is left, then a
bounded wait.  Process facts (children, group members, CPU time) are read from
/proc.

Imported by ``bench/load.py`` and ``bench/fault.py`` as a sibling module (they
put bench/ on ``sys.path``, also when loaded by file path from the tests).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
HOST = "127.0.0.1"  # the only address the benchmarks talk to
STOP_TIMEOUT_S = 15.0


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


@contextmanager
def signals_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP end the run like Ctrl-C (KeyboardInterrupt), so that the server
    (in its own session) is stopped too; the previous handlers come back at the end."""
    previous = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        try:
            previous[sig] = signal.signal(sig, _interrupt)
        except (ValueError, OSError):  # not the main thread
            pass
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind((HOST, 0))
        return sock.getsockname()[1]


def _stat(pid: int) -> list[str] | None:
    """The fields of /proc/<pid>/stat after the command name (state, ppid, pgrp, ...), or None."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text[text.rindex(")") + 2 :].split()


def _processes() -> Iterator[tuple[int, list[str]]]:
    """(pid, stat fields) of every process in /proc that could be read."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            fields = _stat(int(entry))
            if fields is not None:
                yield int(entry), fields


def cpu_seconds(pid: int) -> float | None:
    """utime + stime of a process (s), from /proc/<pid>/stat."""
    fields = _stat(pid)
    if fields is None:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def established_connections(pids: list[int], port: int) -> list[int | None]:
    """For each of ``pids``: the established TCP connections on local ``port`` it holds (accepted
    sockets), matching the socket inodes of /proc/<pid>/fd against /proc/net/tcp{,6}; None if unknown."""
    established: set[str] = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            # sl local_address rem_address st ... inode: state 01 is ESTABLISHED
            if len(fields) > 9 and fields[3] == "01" and int(fields[1].rsplit(":", 1)[1], 16) == port:
                established.add(fields[9])
    counts: list[int | None] = []
    for pid in pids:
        try:
            fds = os.listdir(f"/proc/{pid}/fd")
        except OSError:
            counts.append(None)
            continue
        n = 0
        for fd in fds:
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:[") and link[8:-1] in established:
                n += 1
        counts.append(n)
    return counts


class ServiceProcess:
    """``python -m smoothpath.service`` with ``workers`` workers in its own process group; ``stop()``
    ends the whole group.

    ``drop_env`` names variables of this process's environment not to pass on.
    """

    def __init__(self, port: int, workers: int, log_path: Path, drop_env: tuple[str, ...] = ()) -> None:
        self.port = port
        self.base = f"http://{HOST}:{port}"
        env = {
            **os.environ,
            "SMOOTHPATH_HOST": HOST,
            "SMOOTHPATH_PORT": str(port),
            "SMOOTHPATH_WORKERS": str(workers),
            # warning: no access log line per request (it would cost server CPU)
            "SMOOTHPATH_LOG_LEVEL": "warning",
        }
        for name in drop_env:
            env.pop(name, None)
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.process = subprocess.Popen(
            [sys.executable, "-m", "smoothpath.service"],
            cwd=ROOT,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.pgid = self.process.pid  # start_new_session: the server leads its own group

    def get(self, path: str, timeout: float = 2.0) -> tuple[int, bytes]:
        try:
            with urllib.request.urlopen(f"{self.base}{path}", timeout=timeout) as response:
                return response.status, response.read()
        except urllib.error.HTTPError as error:
            return error.code, error.read()

    def wait_ready(self, timeout: float, until: Callable[[], bool] | None = None) -> dict:
        """The answer of GET /ready once it is 200 (and ``until()`` is true); RuntimeError on exit or timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited early (status {self.process.returncode}):\n{self.log_tail()}")
            try:
                status, content = self.get("/ready")
                if status == 200 and (until is None or until()):
                    return json.loads(content)
            except (urllib.error.URLError, ConnectionError, OSError):
                pass
            time.sleep(0.1)
        raise RuntimeError(f"server not ready after {timeout:.0f} s:\n{self.log_tail()}")

    def children(self) -> list[int]:
        """All child processes of the server (the uvicorn workers and helpers), from /proc; [] if unknown."""
        try:
            return sorted(pid for pid, fields in _processes() if int(fields[1]) == self.process.pid)
        except OSError:
            return []

    def workers(self) -> list[int]:
        """The uvicorn worker processes: live children of the server started by multiprocessing's spawn."""
        pids = []
        for pid, fields in _processes():
            if fields[0] == "Z" or int(fields[1]) != self.process.pid:
                continue
            try:
                cmdline = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if b"spawn_main" in cmdline and b"resource_tracker" not in cmdline:
                pids.append(pid)
        return sorted(pids)

    def group_members(self) -> list[int]:
        """Live (not zombie) processes of the server's process group, from /proc."""
        return [pid for pid, fields in _processes() if fields[0] != "Z" and int(fields[2]) == self.pgid]

    def log_tail(self, n: int = 40) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""

    def stop(self) -> int | None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                pass
        # the group is ours: take down any process left behind (or everything, if SIGTERM was not enough)
        if self.group_members():
            try:
                os.killpg(self.pgid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        try:
            self.process.wait(timeout=STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            pass
        deadline = time.monotonic() + STOP_TIMEOUT_S
        while self.group_members() and time.monotonic() < deadline:
            time.sleep(0.05)
        self._log.close()
        return self.process.returncode
