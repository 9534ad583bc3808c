"""A minimal HTTP/1.1 keep-alive client for the benchmark programs (make load, make fault).

Writing a POST and reading status, headers and a body (Content-Length or chunked) by hand
costs the client about 0.2 ms of CPU per request, an order of magnitude less
than httpx, which matters when client and server share a 2-core machine.
"""

from __future__ import annotations

import asyncio

from server_process import HOST

__all__ = ["RawClient"]


class RawClient:
    """One HTTP/1.1 keep-alive connection: write a POST, read status, headers and the body."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None
        self.opened = 0  # connections opened so far (the fault test counts reconnects)
        self._head = (f"Host: {HOST}:{port}\r\nContent-Type: application/json\r\nAccept: application/json\r\n").encode()

    async def _connect(self) -> None:
        self.reader, self.writer = await asyncio.open_connection(HOST, self.port, limit=1 << 22)
        self.opened += 1

    async def post(self, path: str, body: bytes) -> tuple[int, bytes]:
        if self.writer is None or (self.reader is not None and self.reader.at_eof()):
            await self.close()  # never opened, or closed by the server since the last answer
            await self._connect()
        assert self.reader is not None and self.writer is not None
        self.writer.write(
            b"POST "
            + path.encode()
            + b" HTTP/1.1\r\n"
            + self._head
            + b"Content-Length: "
            + str(len(body)).encode()
            + b"\r\n\r\n"
            + body
        )
        try:
            await self.writer.drain()
            head = await self.reader.readuntil(b"\r\n\r\n")
            status = int(head[9:12])
            length, close, chunked = None, False, False
            for line in head.split(b"\r\n")[1:]:
                name, _, value = line.partition(b":")
                name = name.strip().lower()
                if name == b"content-length":
                    length = int(value)
                elif name == b"connection" and value.strip().lower() == b"close":
                    close = True
                elif name == b"transfer-encoding":
                    if value.strip().lower() != b"chunked":
                        raise ValueError(f"transfer encoding {value.strip()!r} is not supported by this client")
                    chunked = True
            if chunked:
                content = await self._chunks()
            elif length is None:
                raise ValueError("answer without Content-Length or chunked encoding")
            else:
                content = await self.reader.readexactly(length)
        except BaseException:
            await self.close()
            raise
        if close:
            await self.close()
        return status, content

    async def _chunks(self) -> bytes:
        """A chunked body (RFC 9112 7.1): size lines, chunks, the last (size 0) and its trailer."""
        assert self.reader is not None
        parts = []
        while True:
            line = await self.reader.readuntil(b"\r\n")
            size = int(line.split(b";", 1)[0], 16)
            if size == 0:
                while await self.reader.readuntil(b"\r\n") != b"\r\n":
                    pass  # trailer fields
                return b"".join(parts)
            parts.append(await self.reader.readexactly(size))
            if await self.reader.readexactly(2) != b"\r\n":
                raise ValueError("a chunk not followed by CRLF")

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            try:
                await self.writer.wait_closed()
            except (ConnectionError, OSError):
                pass
        self.reader = self.writer = None
