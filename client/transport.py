"""A small HTTP/1.1 keep-alive transport for httpx, for plain ``http://`` services.

httpx's own transport (httpcore over h11) costs about 0.6 ms of CPU per request here, half the
server time of a /plan with 200 samples (bench/client_overhead.py); this one writes the request in
one ``sendall`` and reads the status line, the headers and a Content-Length or chunked body
straight from the socket, at about a tenth of that.  It is an ``httpx.BaseTransport``: the
client still builds ``httpx.Request`` objects and gets ``httpx.Response`` objects and httpx's
exceptions (``ConnectError``, ``ConnectTimeout``, ``ReadTimeout``, ``WriteError``,
``RemoteProtocolError``).

What it does not do, it leaves to httpx's transport (:class:`Client` picks that one for such
URLs): TLS (``https://``), proxies, HTTP/2.  Idle connections are kept (one per concurrent
request) and reused; a reused connection the server closed meanwhile (its keep-alive time-out)
is replaced and the request sent again, once, when not a byte of the answer had come.
"""

from __future__ import annotations

import socket
import threading
from typing import Any

import httpx

__all__ = ["KeepAliveTransport"]

_MAX_HEAD = 64 * 1024
_RECV = 1 << 16


def _timeouts(request: httpx.Request) -> tuple[float | None, float | None]:
    t = request.extensions.get("timeout") or {}
    return t.get("connect"), t.get("read")


class _Connection:
    __slots__ = ("sock", "buffer", "used")

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.buffer = b""
        self.used = False


class KeepAliveTransport(httpx.BaseTransport):
    """HTTP/1.1 over plain TCP with keep-alive connections (see the module docstring)."""

    def __init__(self) -> None:
        self._idle: dict[tuple[str, int], list[_Connection]] = {}
        self._lock = threading.Lock()

    # -- connections
    def _take(self, host: str, port: int, connect_timeout: float | None) -> _Connection:
        with self._lock:
            idle = self._idle.get((host, port))
            if idle:
                return idle.pop()
        try:
            sock = socket.create_connection((host, port), timeout=connect_timeout)
        except socket.timeout as exc:
            raise httpx.ConnectTimeout(str(exc) or "connect timed out") from exc
        except OSError as exc:
            raise httpx.ConnectError(str(exc)) from exc
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return _Connection(sock)

    def _give_back(self, host: str, port: int, conn: _Connection) -> None:
        conn.used = True
        with self._lock:
            self._idle.setdefault((host, port), []).append(conn)

    def close(self) -> None:
        with self._lock:
            idle, self._idle = self._idle, {}
        for conns in idle.values():
            for conn in conns:
                conn.sock.close()

    # -- one exchange
    def handle_request(self, request: httpx.Request) -> httpx.Response:
        url = request.url
        if url.scheme != "http":
            raise httpx.UnsupportedProtocol(f"KeepAliveTransport speaks plain http, not {url.scheme}")
        host, port = url.host, url.port or 80
        connect_timeout, read_timeout = _timeouts(request)
        body = request.read()
        target = url.raw_path.decode("ascii")
        head = [f"{request.method} {target} HTTP/1.1"]
        for name, value in request.headers.multi_items():
            if name.lower() != "transfer-encoding":
                head.append(f"{name}: {value}")
        if "content-length" not in request.headers and (body or request.method in ("POST", "PUT", "PATCH")):
            head.append(f"Content-Length: {len(body)}")
        raw = ("\r\n".join(head) + "\r\n\r\n").encode("latin-1") + body
        for attempt in (0, 1):
            conn = self._take(host, port, connect_timeout)
            reused = conn.used
            try:
                conn.sock.settimeout(read_timeout)
                try:
                    conn.sock.sendall(raw)
                except socket.timeout as exc:
                    raise httpx.WriteTimeout(str(exc) or "write timed out") from exc
                except OSError as exc:
                    if reused and attempt == 0:
                        raise _Stale() from exc
                    raise httpx.WriteError(str(exc)) from exc
                status, headers, content, keep = self._read(conn, request.method, reused and attempt == 0)
            except _Stale:
                conn.sock.close()
                continue
            except BaseException:
                conn.sock.close()
                raise
            if keep:
                self._give_back(host, port, conn)
            else:
                conn.sock.close()
            return httpx.Response(status, headers=headers, content=content, request=request,
                                  extensions={"http_version": b"HTTP/1.1"})
        raise httpx.RemoteProtocolError("the server closed the connection twice")  # pragma: no cover

    def _recv(self, conn: _Connection) -> bytes:
        try:
            chunk = conn.sock.recv(_RECV)
        except socket.timeout as exc:
            raise httpx.ReadTimeout(str(exc) or "read timed out") from exc
        except OSError as exc:
            raise httpx.ReadError(str(exc)) from exc
        return chunk

    def _read(self, conn: _Connection, method: str, may_be_stale: bool) -> tuple[int, list, bytes, bool]:
        data = conn.buffer
        while True:
            end = data.find(b"\r\n\r\n")
            if end >= 0:
                break
            if len(data) > _MAX_HEAD:
                raise httpx.RemoteProtocolError("answer headers too large")
            try:
                chunk = self._recv(conn)
            except httpx.ReadError:
                if may_be_stale and not data:
                    raise _Stale() from None
                raise
            if not chunk:
                if may_be_stale and not data:
                    raise _Stale()
                raise httpx.RemoteProtocolError("the server closed the connection before answering")
            data += chunk
        lines = data[:end].decode("latin-1").split("\r\n")
        rest = data[end + 4:]
        try:
            version, code = lines[0].split(" ", 2)[:2]
            status = int(code)
        except ValueError:
            raise httpx.RemoteProtocolError(f"not an HTTP status line: {lines[0][:80]!r}") from None
        headers, length, chunked, keep = [], None, False, version == "HTTP/1.1"
        for line in lines[1:]:
            name, _, value = line.partition(":")
            name, value = name.strip(), value.strip()
            headers.append((name, value))
            low = name.lower()
            if low == "content-length":
                length = int(value)
            elif low == "transfer-encoding" and "chunked" in value.lower():
                chunked = True
            elif low == "connection":
                keep = "close" not in value.lower() and (keep or "keep-alive" in value.lower())
        if status < 200 and status != 101:             # 1xx: an interim answer, read the next one
            conn.buffer = rest
            return self._read(conn, method, False)
        if method == "HEAD" or status in (204, 304):
            conn.buffer = rest
            return status, headers, b"", keep
        if chunked:
            content, rest = self._chunked(conn, rest)
        elif length is not None:
            while len(rest) < length:
                chunk = self._recv(conn)
                if not chunk:
                    raise httpx.RemoteProtocolError("the server closed the connection within the answer")
                rest += chunk
            content, rest = rest[:length], rest[length:]
        else:                                            # to the end of the connection
            parts = [rest]
            while True:
                chunk = self._recv(conn)
                if not chunk:
                    break
                parts.append(chunk)
            content, rest, keep = b"".join(parts), b"", False
        conn.buffer = rest
        return status, headers, content, keep

    def _chunked(self, conn: _Connection, data: bytes) -> tuple[bytes, bytes]:
        parts = []
        while True:
            while b"\r\n" not in data:
                chunk = self._recv(conn)
                if not chunk:
                    raise httpx.RemoteProtocolError("the server closed the connection within a chunked answer")
                data += chunk
            line, _, data = data.partition(b"\r\n")
            size = int(line.split(b";", 1)[0].strip() or b"0", 16)
            if size == 0:                          # then trailers (if any) up to an empty line
                while True:
                    while b"\r\n" not in data:
                        chunk = self._recv(conn)
                        if not chunk:
                            raise httpx.RemoteProtocolError("the server closed the connection within a chunked answer")
                        data += chunk
                    line, _, data = data.partition(b"\r\n")
                    if not line:
                        return b"".join(parts), data
            while len(data) < size + 2:
                chunk = self._recv(conn)
                if not chunk:
                    raise httpx.RemoteProtocolError("the server closed the connection within a chunk")
                data += chunk
            parts.append(data[:size])
            data = data[size + 2:]


class _Stale(Exception):
    """A reused connection the server had closed: try the request once more on a new one."""


def usable_for(url: str, trust_env: bool = True) -> bool:
    """Whether :class:`KeepAliveTransport` can serve ``url``: plain http, and no proxy for it."""
    parsed = httpx.URL(url)
    if parsed.scheme != "http":
        return False
    if trust_env:
        import urllib.request

        proxies: dict[str, Any] = urllib.request.getproxies()
        if ("http" in proxies or "all" in proxies) and not urllib.request.proxy_bypass(parsed.host):
            return False
    return True
