"""An httpx transport over the standard library's ``http.client``, for plain ``http://`` services.

httpx's own transport (httpcore over h11) costs about 1.4 ms of CPU per /plan here, most of it in
h11's pure-Python state machine; urllib3's HTTPConnectionPool and httpcore driven directly cost
about as much (urllib3 also writes the headers and the body in two packets, which the server
reads as two events).  The standard library's HTTP/1.1 implementation, ``http.client``, writes a
request (its two sends corked into one packet, on Linux) and parses the answer (Content-Length, chunked with
extensions and trailers, to the end of the connection, 1xx interim answers, keep-alive) at about
two thirds of that (bench/client_overhead.py, figure 10 of ``make bench``, measures the four).
It is wrapped here in httpx's transport interface: the client still builds ``httpx.Request``
objects and gets ``httpx.Response`` objects and httpx's exceptions (``ConnectError``,
``ConnectTimeout``, ``ReadTimeout``, ``WriteTimeout``, ``ReadError``, ``WriteError``,
``RemoteProtocolError``).

What this module adds to ``http.client`` is only the keeping of idle connections (one per
concurrent request, reused; http.client says when an answer ends its connection) and, for a
reused connection the server had closed meanwhile (its keep-alive time-out), one more try of the
request on a new connection.  TLS (``https://``), proxies and HTTP/2 it leaves to httpx's
transport (:class:`~smoothpath.client.Client` picks that one for such URLs).
"""

from __future__ import annotations

import http.client
import socket
import threading
from typing import Any

import httpx

__all__ = ["HTTPClientTransport", "usable_for"]

#: Idle connections kept per (host, port).
MAX_IDLE = 8
#: http.client sends a request's head and its body in two sends; corked (Linux), the kernel sends
#: them as one packet once uncorked, so the server reads the request in one event.
_CORK = getattr(socket, "TCP_CORK", 0)


def _timeouts(request: httpx.Request) -> tuple[float | None, float | None, float | None]:
    t = request.extensions.get("timeout") or {}
    return t.get("connect"), t.get("read"), t.get("write")


class HTTPClientTransport(httpx.BaseTransport):
    """HTTP/1.1 over plain TCP with ``http.client`` and kept connections (see the module docstring)."""

    def __init__(self) -> None:
        self._idle: dict[tuple[str, int], list[http.client.HTTPConnection]] = {}
        self._lock = threading.Lock()

    def _take(self, host: str, port: int, connect_timeout: float | None) -> tuple[http.client.HTTPConnection, bool]:
        """An idle connection to (host, port) and True, or a new one (connected) and False."""
        with self._lock:
            idle = self._idle.get((host, port))
            if idle:
                return idle.pop(), True
        conn = http.client.HTTPConnection(host, port, timeout=connect_timeout)
        try:
            conn.connect()  # http.client sets TCP_NODELAY
        except TimeoutError as exc:
            raise httpx.ConnectTimeout(str(exc) or "connect timed out") from exc
        except OSError as exc:
            raise httpx.ConnectError(str(exc)) from exc
        return conn, False

    def _give_back(self, host: str, port: int, conn: http.client.HTTPConnection) -> None:
        with self._lock:
            idle = self._idle.setdefault((host, port), [])
            if len(idle) < MAX_IDLE:
                idle.append(conn)
                return
        conn.close()

    def close(self) -> None:
        with self._lock:
            idle, self._idle = self._idle, {}
        for conns in idle.values():
            for conn in conns:
                conn.close()

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        url = request.url
        if url.scheme != "http":
            raise httpx.UnsupportedProtocol(f"HTTPClientTransport speaks plain http, not {url.scheme}")
        host, port = url.host, url.port or 80
        connect_timeout, read_timeout, write_timeout = _timeouts(request)
        body = request.read()
        target = url.raw_path.decode("ascii")
        headers = request.headers
        for attempt in (0, 1):
            conn, reused = self._take(host, port, connect_timeout)
            stage = "write"
            try:
                sock = conn.sock
                sock.settimeout(write_timeout)
                if _CORK:  # the head and the body leave in one packet
                    sock.setsockopt(socket.IPPROTO_TCP, _CORK, 1)
                conn.request(request.method, target, body, headers)
                if _CORK:
                    sock.setsockopt(socket.IPPROTO_TCP, _CORK, 0)
                stage = "read"
                conn.sock.settimeout(read_timeout)
                answer = conn.getresponse()
                content = answer.read()
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError) as exc:
                conn.close()
                if reused and attempt == 0:  # closed by the server while idle: once more, anew
                    continue
                error = httpx.WriteError if stage == "write" else httpx.ReadError
                raise error(str(exc) or type(exc).__name__) from exc
            except TimeoutError as exc:
                conn.close()
                raise (httpx.WriteTimeout if stage == "write" else httpx.ReadTimeout)(str(exc) or "timed out") from exc
            except http.client.HTTPException as exc:
                conn.close()
                raise httpx.RemoteProtocolError(f"{type(exc).__name__}: {exc}") from exc
            except OSError as exc:
                conn.close()
                raise (httpx.WriteError if stage == "write" else httpx.ReadError)(str(exc)) from exc
            except BaseException:
                conn.close()
                raise
            if answer.will_close:
                conn.close()
            else:
                self._give_back(host, port, conn)
            return httpx.Response(
                answer.status,
                headers=answer.getheaders(),
                content=content,
                request=request,
                extensions={"http_version": b"HTTP/1.1"},
            )
        raise httpx.RemoteProtocolError("the server closed the connection twice")  # pragma: no cover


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
