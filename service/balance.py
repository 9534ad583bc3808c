"""Connections shared evenly among the uvicorn workers (``SMOOTHPATH_WORKERS`` > 1, Linux).

uvicorn's workers accept from one listening socket, which each has in its event
loop (epoll): when a connection arrives, every worker is woken and the first to
call ``accept()`` takes it.  With the solver in threads of their own
(:mod:`service.fastpath`) the event loops are mostly asleep in epoll, and the
kernel wakes them in the same order every time, so one worker takes most of the
keep-alive connections (measured with ``make load``'s 32: 30/2, 26/6, 25/7, ...):
that worker answers at half the speed while the other idles.

Here each worker accepts in a thread of its own that blocks in ``accept()``
instead: Linux queues the threads blocked in ``accept()`` on a listening socket
and wakes one at a time, first come first served, so new connections go round the
workers in turn.  The thread hands each connection to its worker's event loop
(``loop.connect_accepted_socket``), which serves it with uvicorn's protocol as
its own server would.  ``accept()`` times out every ``POLL_S`` (``SO_RCVTIMEO``)
so that the thread sees the server close (a timed-out thread queues again
behind the others, so the timeout is long: the turns stay even); a connection
it accepts after the close is closed, as a closed server's would be refused.

:func:`new_event_loop` is the ``loop`` given to uvicorn (service/__main__.py): the
loop uvicorn would use (uvloop when installed, else asyncio's) whose
``create_server(sock=...)`` -- what each worker calls with the shared socket --
returns an :class:`AcceptThreadServer`; anything else is the loop's own.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import struct
import sys
import threading
from typing import Any

__all__ = ["AcceptThreadServer", "POLL_S", "available", "new_event_loop"]

logger = logging.getLogger("smoothpath.service")

#: Longest time a blocked accept() waits before it looks whether the server was closed (s).
POLL_S = 1.0


def available() -> bool:
    """First-come-first-served accept() wake-ups are Linux's."""
    return sys.platform.startswith("linux")


def _base_loop() -> type:
    try:
        import uvloop
    except ImportError:
        return asyncio.SelectorEventLoop
    return uvloop.Loop


class AcceptThreadServer:
    """What ``create_server(sock=...)`` returns here: a thread accepts, the event loop serves."""

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        protocol_factory: Any,
        sock: socket.socket,
        ssl: Any = None,
        backlog: int = 100,
    ) -> None:
        self._loop = loop
        self._factory = protocol_factory
        self._sock = sock
        self._ssl = ssl
        self._serving = True
        self._tasks: set[asyncio.Task] = set()
        sock.listen(backlog)
        # Every worker accepts this way, so the listening socket (one open file shared by the
        # workers) is made blocking, with a receive timeout that accept() honours.
        sock.setblocking(True)
        seconds, micros = divmod(int(POLL_S * 1e6), 1_000_000)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", seconds, micros))
        self._thread = threading.Thread(target=self._accept_forever, name="smoothpath-accept", daemon=True)
        self._thread.start()

    # -- the accepting thread
    def _accept_forever(self) -> None:
        while self._serving:
            try:
                conn, _ = self._sock.accept()
            except (BlockingIOError, InterruptedError, TimeoutError):
                continue  # the receive timeout: look at _serving again
            except OSError as exc:
                if not self._serving:
                    break
                logger.warning("accept() failed: %s; retrying", exc)  # e.g. out of file descriptors
                threading.Event().wait(0.1)
                continue
            if not self._serving:
                conn.close()
                break
            try:
                self._loop.call_soon_threadsafe(self._adopt, conn)
            except RuntimeError:  # the event loop is closed
                conn.close()
                break

    # -- in the event loop
    def _adopt(self, conn: socket.socket) -> None:
        conn.setblocking(False)
        task = self._loop.create_task(self._serve(conn))
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _serve(self, conn: socket.socket) -> None:
        try:
            await self._loop.connect_accepted_socket(self._factory, conn, ssl=self._ssl)
        except Exception as exc:  # as asyncio's own server: a connection that fails to start is dropped
            logger.warning("could not serve an accepted connection: %s", exc)
            conn.close()

    # -- the asyncio.Server interface uvicorn uses
    @property
    def sockets(self) -> tuple[socket.socket, ...]:
        return (self._sock,)

    def get_loop(self) -> asyncio.AbstractEventLoop:
        return self._loop

    def is_serving(self) -> bool:
        return self._serving

    def close(self) -> None:
        """Stop accepting; connections already served go on, as with asyncio's server.  The thread
        ends at its next accept() (within ``POLL_S``), or with the process (it is a daemon)."""
        self._serving = False

    async def wait_closed(self) -> None:
        pass

    async def start_serving(self) -> None:
        pass

    async def serve_forever(self) -> None:
        while self._serving:
            await asyncio.sleep(POLL_S)


def _make_loop_class() -> type:
    base = _base_loop()

    class BalancedLoop(base):  # type: ignore[misc, valid-type]
        """The event loop uvicorn would use, whose ``create_server(sock=...)`` accepts in a thread."""

        async def create_server(
            self,
            protocol_factory: Any,
            host: Any = None,
            port: Any = None,
            *,
            sock: socket.socket | None = None,
            **kwargs: Any,
        ) -> Any:
            if (
                sock is not None
                and host is None
                and port is None
                and available()
                and sock.family in (socket.AF_INET, socket.AF_INET6)
                and sock.type == socket.SOCK_STREAM
            ):
                return AcceptThreadServer(
                    self, protocol_factory, sock, ssl=kwargs.get("ssl"), backlog=kwargs.get("backlog") or 100
                )
            return await super().create_server(protocol_factory, host, port, sock=sock, **kwargs)

    BalancedLoop.__name__ = BalancedLoop.__qualname__ = f"Balanced{base.__name__}"
    return BalancedLoop


_LOOP_CLASS: type | None = None


def new_event_loop() -> asyncio.AbstractEventLoop:
    """uvicorn's ``loop`` (a loop factory) for several workers."""
    global _LOOP_CLASS
    if _LOOP_CLASS is None:
        _LOOP_CLASS = _make_loop_class()
    return _LOOP_CLASS()
