"""HTTP/1.1 over plain TCP for the client: a socket, and httptools (llhttp, in C) to read the answers.

A /plan with 200 samples costs the server about 1 ms here; the client's target is to add at most a
tenth to that.  httpx's own transport (httpcore over h11, a pure-Python state machine) with httpx's
Request and Response objects costs about 0.5 ms more CPU per call than this module
(bench/client_overhead.py, figure 10 of ``make bench``).  This transport writes a request as one
prebuilt head and the body in one system call, and hands what the socket gives to httptools'
response parser: the parsing, framing included (Content-Length, chunked with extensions and
trailers, to the end of the connection, 1xx interim answers, keep-alive), is llhttp's, the C parser
uvicorn serves with (a dependency of the service already).

:class:`HTTPClientTransport` serves two ways:

* :meth:`HTTPClientTransport.exchange`: a POST's bytes in, an :class:`Answer` (status, headers,
  content) out; :class:`~smoothpath.client.Client` sends its POSTs so;
* :meth:`HTTPClientTransport.handle_request`: httpx's transport interface (``httpx.Request`` in,
  ``httpx.Response`` out), for httpx.Client's own requests (the GETs) and any other use;

with httpx's exceptions either way (``ConnectError``, ``ConnectTimeout``, ``ReadTimeout``,
``WriteTimeout``, ``ReadError``, ``WriteError``, ``RemoteProtocolError``).  It keeps idle
connections (a few per host, reused; an answer that ends its connection closes it) and, when a
reused connection turns out closed by the server meanwhile (its keep-alive time-out) before any byte
of the answer, sends the request once more on a new one.  TLS (``https://``), proxies and HTTP/2 it
leaves to httpx's transport (:class:`~smoothpath.client.Client` picks that one for such URLs).
"""

from __future__ import annotations

import os
import socket
import struct
import sys
import weakref
import zlib
from collections import deque
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import httptools
import httpx

__all__ = [
    "Answer",
    "HTTPClientTransport",
    "Headers",
    "decode_content",
    "request_head",
    "request_message",
    "usable_for",
]

#: Idle connections kept per (host, port).
MAX_IDLE = 8
#: Bytes asked of the socket per read.
READ_SIZE = 1 << 16
#: Read and write time-outs as the kernel's socket options (SO_RCVTIMEO, SO_SNDTIMEO, a struct
#: timeval) on a blocking socket: each read or write is one system call.  A socket with a Python
#: time-out (settimeout) polls before each of them (two system calls, a few microseconds per call).
KERNEL_TIMEOUTS = sys.platform.startswith("linux") and struct.calcsize("l") == 8


class Headers(Mapping[str, str]):
    """An answer's headers, kept as the raw pairs; httpx.Headers (case-insensitive lookup, repeated
    fields joined) is built from them only when one is looked up, which a 2xx answer never needs."""

    __slots__ = ("_index", "_lower", "raw")

    def __init__(self, raw: list[tuple[bytes, bytes]]) -> None:
        self.raw = raw
        self._index: httpx.Headers | None = None
        self._lower: dict[bytes, bytes] | None = None  # lower-case name -> joined raw value (joined)

    def _lookup(self) -> httpx.Headers:
        if self._index is None:
            self._index = httpx.Headers(self.raw)
        return self._index

    def __getitem__(self, name: str) -> str:
        return self._lookup()[name]

    def get(self, name: str, default: Any = None) -> Any:
        return self._lookup().get(name, default)

    def joined(self, name: bytes) -> str | None:
        """The value of the field ``name`` (lower case) as ``get`` gives it for an ASCII value
        (repeated fields joined by ", "), or None: read from the raw pairs, without the index."""
        lower = self._lower
        if lower is None:  # one pass over the fields for every name asked (an answer asks two or three)
            lower = self._lower = {}
            for key, value in self.raw:
                key = key.lower()
                lower[key] = value if key not in lower else lower[key] + b", " + value
        found = lower.get(name)
        return None if found is None else found.decode("latin-1")

    def __iter__(self) -> Iterator[str]:
        return iter(self._lookup().keys())

    def __len__(self) -> int:
        return len(self._lookup())


@dataclass(slots=True)
class Answer:
    """What :meth:`HTTPClientTransport.exchange` reads: the status, the headers and the whole body."""

    status_code: int
    headers: Headers
    content: bytes
    reason_phrase: str = ""

    @property
    def text(self) -> str:
        return self.content.decode("utf-8", errors="replace")


class _Reader:
    """httptools' callbacks for one answer: collect the status line's reason, headers and body."""

    __slots__ = ("body", "complete", "head_done", "headers", "keep_alive", "parser", "reason")

    def __init__(self) -> None:
        self.parser: Any = httptools.HttpResponseParser(self)  # one per connection, answer after answer
        self.reset()

    def reset(self) -> None:
        """Ready for the next answer on the connection (and after a 1xx interim answer)."""
        self.keep_alive = False
        self.headers: list[tuple[bytes, bytes]] = []
        self.body: list[bytes] = []
        self.reason = b""
        self.complete = False
        self.head_done = False

    def on_status(self, status: bytes) -> None:  # in pieces when the status line arrives so
        self.reason += status

    def on_header(self, name: bytes, value: bytes) -> None:
        self.headers.append((name, value))

    def framed(self) -> bool:
        """Whether the answer has a Content-Length or is chunked: it does not end with the connection."""
        for name, value in self.headers:
            lower = name.lower()
            if lower == b"content-length" or (lower == b"transfer-encoding" and b"chunked" in value.lower()):
                return True
        return False

    def on_headers_complete(self) -> None:
        self.head_done = True

    def on_body(self, body: bytes) -> None:
        self.body.append(body)

    def on_message_complete(self) -> None:
        parser = self.parser
        if parser.get_status_code() < 200:  # a 1xx interim answer: the real one follows
            self.reset()
            return
        self.complete = True
        self.keep_alive = parser.should_keep_alive()  # llhttp's flags, before it resets them

    def take(self, data: bytes, head_only: bool) -> bool:
        """Feed what the connection gave; True once the answer is complete (a 1xx interim answer
        is passed over).  Raises httpx.RemoteProtocolError for what is not an HTTP/1.1 answer."""
        parser = self.parser
        try:
            parser.feed_data(data)
        except httptools.HttpParserUpgrade as exc:
            raise httpx.RemoteProtocolError("the server switched protocols") from exc
        except httptools.HttpParserError as exc:
            raise httpx.RemoteProtocolError(f"not an HTTP/1.1 answer: {exc}") from exc
        if head_only and self.head_done and parser.get_status_code() >= 200:
            # an answer to HEAD has no body, whatever its head says (and the parser, not told so,
            # would wait for one): complete, and the connection is not used again
            self.complete = True
            self.keep_alive = False
            return True
        return self.complete

    def at_end(self, head_only: bool) -> None:
        """The connection ended before the answer was complete: fine for an answer without a
        Content-Length or chunks, whose body ends with the connection; else a protocol error."""
        if self.head_done and not head_only and not self.framed():
            self.complete = True
            self.keep_alive = False
            return
        raise httpx.RemoteProtocolError("the server closed the connection before the answer's end")

    def answer(self) -> Answer:
        body = self.body
        content = body[0] if len(body) == 1 else b"".join(body)
        return Answer(self.parser.get_status_code(), Headers(self.headers), content, self.reason.decode("latin-1"))


class _Stale(Exception):
    """A reused connection was found closed before any byte of the answer."""


def write_error(exc: OSError, reused: bool) -> Exception:
    """httpx's error for ``exc``, raised while writing a request (_Stale: a reused connection the
    server had closed)."""
    if isinstance(exc, TimeoutError):
        return httpx.WriteTimeout(str(exc) or "timed out")
    if isinstance(exc, (BrokenPipeError, ConnectionResetError)):
        return _Stale() if reused else httpx.WriteError(str(exc) or type(exc).__name__)
    return httpx.WriteError(str(exc))


def read_error(exc: OSError, stale: bool) -> Exception:
    """httpx's error for ``exc``, raised while reading an answer (``stale``: nothing read yet on a
    reused connection, which a reset then means the server had closed: _Stale)."""
    if isinstance(exc, TimeoutError):
        return httpx.ReadTimeout(str(exc) or "timed out")
    if isinstance(exc, ConnectionResetError):
        return _Stale() if stale else httpx.ReadError(str(exc) or type(exc).__name__)
    return httpx.ReadError(str(exc))


class _Connection:
    """One TCP connection to (host, port)."""

    __slots__ = ("limits", "reader", "reusable", "sock", "timeout")

    def __init__(self, host: str, port: int, timeout: float | None) -> None:
        try:
            self.sock = socket.create_connection((host, port), timeout=timeout)
        except TimeoutError as exc:
            raise httpx.ConnectTimeout(str(exc) or "connect timed out") from exc
        except OSError as exc:
            raise httpx.ConnectError(str(exc)) from exc
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.reusable = True
        self.timeout = timeout
        #: With KERNEL_TIMEOUTS: the socket is blocking, and these are its (SO_RCVTIMEO, SO_SNDTIMEO).
        self.limits: list[float | None] = [None, None]
        if KERNEL_TIMEOUTS:
            self.sock.settimeout(None)
            self.timeout = None
        self.reader: _Reader | None = None

    def _limit(self, timeout: float | None, option: int = 0) -> None:
        """The time-out of the next reads (``option`` 0) or writes (1)."""
        if not KERNEL_TIMEOUTS:
            if timeout != self.timeout:  # settimeout costs a system call or two
                self.sock.settimeout(timeout)
                self.timeout = timeout
            return
        if timeout != self.limits[option]:
            seconds = 0.0 if timeout is None else max(timeout, 1e-6)  # 0: no limit
            whole = int(seconds)
            self.sock.setsockopt(
                socket.SOL_SOCKET,
                socket.SO_SNDTIMEO if option else socket.SO_RCVTIMEO,
                struct.pack("ll", whole, int((seconds - whole) * 1e6)),
            )
            self.limits[option] = timeout

    def close(self) -> None:
        self.reusable = False
        self.sock.close()

    def send(self, head: bytes, body: bytes, timeout: float | None, reused: bool) -> None:
        sock = self.sock
        try:
            self._limit(timeout, 1)
            if len(body) <= 1 << 16:
                sock.sendall(head + body)
            else:  # head and body in one system call, without copying the body
                sent = sock.sendmsg([head, body])
                if sent < len(head):
                    sock.sendall(memoryview(head)[sent:])
                    sock.sendall(body)
                elif sent < len(head) + len(body):
                    sock.sendall(memoryview(body)[sent - len(head) :])
        except OSError as exc:  # TimeoutError included
            raise write_error(_timed_out(exc), reused) from exc

    def receive(self, timeout: float | None, reused: bool, head_only: bool = False) -> Answer:
        reader = self.reader
        if reader is None:
            reader = self.reader = _Reader()
        else:
            reader.reset()
        sock = self.sock
        got = 0
        try:
            self._limit(timeout)
            while True:
                data = sock.recv(READ_SIZE)
                if not data:
                    if got == 0 and reused:
                        raise _Stale
                    reader.at_end(head_only)
                    break
                got += len(data)
                if reader.take(data, head_only):
                    break
        except OSError as exc:  # TimeoutError included
            raise read_error(_timed_out(exc), got == 0 and reused) from exc
        if not reader.keep_alive:
            self.reusable = False
        return reader.answer()


def _timed_out(exc: OSError) -> OSError:
    """A blocking socket's read or write past its SO_RCVTIMEO or SO_SNDTIMEO fails with EAGAIN: a
    time-out, as a socket with a Python time-out reports it."""
    if KERNEL_TIMEOUTS and isinstance(exc, BlockingIOError):
        return TimeoutError("timed out")
    return exc


def _timeouts(request: httpx.Request) -> tuple[float | None, float | None, float | None]:
    t = request.extensions.get("timeout") or {}
    return t.get("connect"), t.get("read"), t.get("write")


def request_head(method: str, target: str, host: str, headers: Mapping[str, str] | list[tuple[bytes, bytes]]) -> bytes:
    """A request's head up to (not including) its Content-Length line: the request line, Host and
    ``headers`` (a Content-Length or Host among them is left out: the transport writes its own)."""
    pairs = (
        headers
        if isinstance(headers, list)
        else [(k.encode("latin-1"), v.encode("latin-1")) for k, v in headers.items()]
    )
    lines = [f"{method} {target} HTTP/1.1\r\nHost: {host}\r\n".encode("latin-1")]
    for name, value in pairs:
        if name.lower() not in (b"content-length", b"host", b"transfer-encoding"):
            lines.append(name + b": " + value + b"\r\n")
    return b"".join(lines)


def decode_content(answer: Answer) -> Answer:
    """``answer`` with a gzip body (``Content-Encoding: gzip``, which a client asks for with
    ``Accept-Encoding: gzip``) inflated; any other answer as it is."""
    encoding = answer.headers.joined(b"content-encoding")  # every answer: no index built for it
    if encoding is None or encoding.strip().lower() != "gzip":
        return answer
    try:
        content = zlib.decompress(answer.content, wbits=31)
    except zlib.error as exc:
        raise httpx.DecodingError(f"the gzip answer does not inflate: {exc}") from exc
    return Answer(answer.status_code, answer.headers, content, answer.reason_phrase)


def request_message(head: bytes, body: bytes, length: bool = True) -> bytes:
    """``head`` (from :func:`request_head`) completed: its Content-Length line when there is a body
    or ``length``, and the blank line that ends it."""
    if body or length:
        return head + b"Content-Length: " + str(len(body)).encode() + b"\r\n\r\n"
    return head + b"\r\n"


#: Every transport of this process that keeps connections (this module's and the async one's), so
#: that a forked child forgets the connections it inherited (:func:`_forget_after_fork`).
_KEEPERS: weakref.WeakSet[Any] = weakref.WeakSet()


def _forget_after_fork() -> None:
    """In a forked child: drop every kept connection inherited from the parent.  The parent goes
    on using them; a child sending on the same TCP connection would read the parent's answers
    (or the other children's) as its own.  Closing the child's copy of a socket ends nothing for
    the parent (the connection lives while a process holds it)."""
    for keeper in list(_KEEPERS):
        keeper.forget_inherited()


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_forget_after_fork)


class HTTPClientTransport(httpx.BaseTransport):
    """HTTP/1.1 over plain TCP, answers read by httptools, kept connections (see the module docstring).

    Fork-safe: a process forked while connections are kept (a process pool of the fork start
    method) opens its own, rather than sharing the parent's TCP connections."""

    def __init__(self) -> None:
        # idle connections per (host, port): deques, whose append and pop are atomic (no lock to take)
        self._idle: dict[tuple[str, int], deque[_Connection]] = {}
        _KEEPERS.add(self)

    def forget_inherited(self) -> None:
        """Drop the kept connections (in a forked child: they are the parent's); each socket's copy
        in this process is closed, which leaves the connection to the parent."""
        idle, self._idle = self._idle, {}
        for conns in idle.values():
            for conn in conns:
                conn.reusable = False
                conn.sock.close()

    def _take(self, host: str, port: int, connect_timeout: float | None) -> tuple[_Connection, bool]:
        """An idle connection to (host, port) and True, or a new one (connected) and False."""
        idle = self._idle.get((host, port))
        if idle:
            try:
                return idle.pop(), True
            except IndexError:  # taken by another thread meanwhile
                pass
        return _Connection(host, port, connect_timeout), False

    def _give_back(self, host: str, port: int, conn: _Connection) -> None:
        idle = self._idle.get((host, port))
        if idle is None:
            idle = self._idle.setdefault((host, port), deque())
        if len(idle) < MAX_IDLE:
            idle.append(conn)
            return
        conn.close()

    def close(self) -> None:
        idle, self._idle = self._idle, {}
        for conns in idle.values():
            while conns:
                conns.pop().close()

    def exchange(
        self,
        host: str,
        port: int,
        head: bytes,
        body: bytes,
        timeouts: tuple[float | None, float | None, float | None] = (None, None, None),
        length: bool = True,
        head_only: bool = False,
    ) -> Answer:
        """Send ``head`` (from :func:`request_head`) with ``body`` to (host, port) and read the answer.

        ``timeouts`` are (connect, read, write) in seconds (None: no limit); ``length``: whether the
        head gets a Content-Length line (always when there is a body); ``head_only`` for a HEAD
        request (an answer without a body whatever its Content-Length says)."""
        connect_timeout, read_timeout, write_timeout = timeouts
        message = request_message(head, body, length)
        for attempt in (0, 1):
            conn, reused = self._take(host, port, connect_timeout)
            try:
                conn.send(message, body, write_timeout, reused)
                answer = conn.receive(read_timeout, reused, head_only)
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

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        url = request.url
        if url.scheme != "http":
            raise httpx.UnsupportedProtocol(f"HTTPClientTransport speaks plain http, not {url.scheme}")
        host, port = url.host, url.port or 80
        authority = request.headers.get("host") or url.netloc.decode("ascii")  # [::1]:8000 for IPv6
        head = request_head(request.method, url.raw_path.decode("ascii"), authority, list(request.headers.raw))
        body = request.read()
        method = request.method
        answer = self.exchange(
            host, port, head, body, _timeouts(request), method in ("POST", "PUT", "PATCH"), method == "HEAD"
        )
        return httpx.Response(
            answer.status_code,
            headers=answer.headers.raw,
            content=answer.content,
            request=request,
            extensions={"http_version": b"HTTP/1.1", "reason_phrase": answer.reason_phrase.encode("latin-1")},
        )


def usable_for(url: str, trust_env: bool = True) -> bool:
    """Whether :class:`HTTPClientTransport` can serve ``url``: plain http, and no proxy for it."""
    parsed = httpx.URL(url)
    if parsed.scheme != "http":
        return False
    if trust_env:
        import urllib.request

        proxies: dict[str, Any] = urllib.request.getproxies()
        if ("http" in proxies or "all" in proxies) and not urllib.request.proxy_bypass(parsed.host):
            return False
    return True
