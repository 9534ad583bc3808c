"""The asynchronous twin of :mod:`smoothpath.client.transport`: HTTP/1.1 over plain TCP on asyncio
streams, answers read by httptools, for :class:`~smoothpath.client.AsyncClient`.

The request's head, the framing rules, the kept connections and the one retry of a request on a
kept connection the server had closed are those of :class:`~smoothpath.client.transport.HTTPClientTransport`
(the answer is read by the same :class:`~smoothpath.client.transport._Reader`); only the waiting
differs: the connection is an asyncio stream and each time-out an ``asyncio.timeout``.  A connection
belongs to the event loop that opened it: a kept connection of another loop (one ``asyncio.run``
after another, each with its own loop, the first one closed) is dropped, not used, and a new one
opened in the running loop.

:meth:`AsyncHTTPClientTransport.exchange` is what AsyncClient posts through (bytes in, an
:class:`~smoothpath.client.transport.Answer` out); :meth:`AsyncHTTPClientTransport.handle_async_request`
is httpx's asynchronous transport interface, for httpx.AsyncClient's own requests.
"""

from __future__ import annotations

import asyncio
import socket
from typing import Any

import httpx

from .transport import (
    _KEEPERS,
    MAX_IDLE,
    READ_SIZE,
    Answer,
    _Reader,
    _Stale,
    _timeouts,
    read_error,
    request_head,
    request_message,
    write_error,
)

__all__ = ["AsyncHTTPClientTransport"]


class _AsyncConnection:
    """One TCP connection to (host, port), as an asyncio stream pair."""

    __slots__ = ("answers", "loop", "reusable", "stream", "writer")

    def __init__(self, stream: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.stream = stream
        self.writer = writer
        self.reusable = True
        self.answers: _Reader | None = None
        #: The event loop the connection belongs to.
        self.loop = asyncio.get_running_loop()

    @classmethod
    async def open(cls, host: str, port: int, timeout: float | None) -> _AsyncConnection:
        try:
            async with asyncio.timeout(timeout):
                stream, writer = await asyncio.open_connection(host, port, limit=READ_SIZE)
        except TimeoutError as exc:
            raise httpx.ConnectTimeout(str(exc) or "connect timed out") from exc
        except OSError as exc:
            raise httpx.ConnectError(str(exc)) from exc
        return cls(stream, writer)  # asyncio sets TCP_NODELAY on its TCP streams

    def close(self) -> None:
        self.reusable = False
        self.writer.close()

    def discard(self) -> None:
        """Close a connection of another event loop than the running one, from outside it: its
        loop closes it if that loop still runs; a closed loop's connection is shut down (the server
        sees it end), and its socket is closed when its transport is collected."""
        self.reusable = False
        transport = self.writer.transport
        if not self.loop.is_closed():
            self.loop.call_soon_threadsafe(transport.abort)
            return
        try:
            transport.close()  # marks it closing; the closed loop cannot run the rest
        except RuntimeError:
            pass
        sock = transport.get_extra_info("socket")
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    async def send(self, head: bytes, body: bytes, timeout: float | None, reused: bool) -> None:
        try:
            async with asyncio.timeout(timeout):
                if len(body) <= 1 << 16:
                    self.writer.write(head + body)
                else:
                    self.writer.writelines((head, body))
                await self.writer.drain()
        except OSError as exc:  # TimeoutError included
            raise write_error(exc, reused) from exc

    async def receive(self, timeout: float | None, reused: bool, head_only: bool = False) -> Answer:
        reader = self.answers
        if reader is None:
            reader = self.answers = _Reader()
        else:
            reader.reset()
        got = 0
        try:
            async with asyncio.timeout(timeout):
                while True:
                    data = await self.stream.read(READ_SIZE)
                    if not data:
                        if got == 0 and reused:
                            raise _Stale
                        reader.at_end(head_only)
                        break
                    got += len(data)
                    if reader.take(data, head_only):
                        break
        except OSError as exc:  # TimeoutError included
            raise read_error(exc, got == 0 and reused) from exc
        if not reader.keep_alive:
            self.reusable = False
        return reader.answer()


class AsyncHTTPClientTransport(httpx.AsyncBaseTransport):
    """HTTP/1.1 over plain TCP on asyncio, answers read by httptools, kept connections (see the
    module docstring)."""

    def __init__(self) -> None:
        self._idle: dict[tuple[str, int], list[_AsyncConnection]] = {}
        _KEEPERS.add(self)  # a forked child forgets the parent's connections

    def forget_inherited(self) -> None:
        """Drop the kept connections (in a forked child: the parent's, and of the parent's loop);
        their sockets' copies in this process close when their transports are collected."""
        self._idle = {}

    async def _take(self, host: str, port: int, connect_timeout: float | None) -> tuple[_AsyncConnection, bool]:
        idle = self._idle.get((host, port))
        loop = asyncio.get_running_loop()
        while idle:
            conn = idle.pop()
            if conn.loop is loop:
                return conn, True
            conn.discard()  # kept by an earlier event loop
        return await _AsyncConnection.open(host, port, connect_timeout), False

    def _give_back(self, host: str, port: int, conn: _AsyncConnection) -> None:
        idle = self._idle.setdefault((host, port), [])
        if len(idle) < MAX_IDLE:
            idle.append(conn)
        else:
            conn.close()

    async def aclose(self) -> None:
        idle, self._idle = self._idle, {}
        loop = asyncio.get_running_loop()
        for conns in idle.values():
            for conn in conns:
                if conn.loop is not loop:
                    conn.discard()
                    continue
                conn.close()
                try:
                    await conn.writer.wait_closed()
                except OSError:
                    pass

    async def exchange(
        self,
        host: str,
        port: int,
        head: bytes,
        body: bytes,
        timeouts: tuple[float | None, float | None, float | None] = (None, None, None),
        length: bool = True,
        head_only: bool = False,
    ) -> Answer:
        """As :meth:`smoothpath.client.transport.HTTPClientTransport.exchange`, awaited."""
        connect_timeout, read_timeout, write_timeout = timeouts
        message = request_message(head, body, length)
        for attempt in (0, 1):
            conn, reused = await self._take(host, port, connect_timeout)
            try:
                await conn.send(message, body, write_timeout, reused)
                answer = await conn.receive(read_timeout, reused, head_only)
            except _Stale:
                conn.close()
                if attempt == 0:  # closed by the server while idle: once more, anew
                    continue
                raise httpx.ReadError("the server closed the connection") from None  # pragma: no cover
            except BaseException:
                conn.close()
                raise
            if conn.reusable:
                self._give_back(host, port, conn)
            else:
                conn.close()
            return answer
        raise httpx.RemoteProtocolError("the server closed the connection twice")  # pragma: no cover

    async def handle_async_request(self, request: httpx.Request) -> httpx.Response:
        url = request.url
        if url.scheme != "http":
            raise httpx.UnsupportedProtocol(f"AsyncHTTPClientTransport speaks plain http, not {url.scheme}")
        host, port = url.host, url.port or 80
        authority = request.headers.get("host") or url.netloc.decode("ascii")  # [::1]:8000 for IPv6
        head = request_head(request.method, url.raw_path.decode("ascii"), authority, list(request.headers.raw))
        body = await request.aread()
        method = request.method
        answer = await self.exchange(
            host, port, head, body, _timeouts(request), method in ("POST", "PUT", "PATCH"), method == "HEAD"
        )
        extensions: dict[str, Any] = {
            "http_version": b"HTTP/1.1",
            "reason_phrase": answer.reason_phrase.encode("latin-1"),
        }
        return httpx.Response(
            answer.status_code,
            headers=answer.headers.raw,
            content=answer.content,
            request=request,
            extensions=extensions,
        )
