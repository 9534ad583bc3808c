"""service.streaming: an answer sent while its later pieces are written by a thread."""

from __future__ import annotations

import asyncio
import gc
import gzip
import threading
import time

import pytest
from starlette.responses import StreamingResponse

from smoothpath.service.streaming import MAX_AHEAD, piecewise


def _collect(response: StreamingResponse) -> bytes:
    async def run() -> bytes:
        return b"".join([chunk async for chunk in response.body_iterator])

    return asyncio.run(run())


def test_one_piece_is_a_plain_answer_with_its_length():
    response = piecewise(1, iter([b'{"a":1}']), None)
    assert not isinstance(response, StreamingResponse)
    assert response.body == b'{"a":1}' and response.headers["content-length"] == "7"
    assert response.headers["vary"] == "Accept-Encoding"


def test_the_pieces_arrive_in_order_and_gzip_is_one_stream_of_them():
    pieces = [bytes([65 + i]) * (1000 + i) for i in range(12)]
    plain = piecewise(len(pieces), iter(pieces), "identity")
    assert isinstance(plain, StreamingResponse) and "content-length" not in plain.headers
    assert plain.headers.get("content-encoding") is None
    assert _collect(plain) == b"".join(pieces)
    packed = piecewise(len(pieces), iter(pieces), "gzip")
    assert packed.headers["content-encoding"] == "gzip" and packed.headers["vary"] == "Accept-Encoding"
    assert gzip.decompress(_collect(packed)) == b"".join(pieces)


def test_each_later_piece_is_written_in_another_thread_with_the_collector_paused():
    seen = []

    def pieces():
        yield b"first"  # written by the caller
        for i in range(5):
            seen.append((threading.current_thread() is threading.main_thread(), gc.isenabled()))
            yield b"%d" % i

    assert gc.isenabled()
    response = piecewise(6, pieces(), None, pause_gc=True)
    assert _collect(response) == b"first01234"
    assert len(seen) == 5 and not any(main for main, _ in seen) and not any(on for _, on in seen)
    assert gc.isenabled()  # on again between pieces and after them
    seen.clear()
    assert _collect(piecewise(6, pieces(), None, pause_gc=False)) == b"first01234"
    assert all(on for _, on in seen)


def test_an_exception_while_writing_a_later_piece_ends_the_answer_with_it(caplog):
    def pieces():
        yield b"one"
        yield b"two"
        raise RuntimeError("a bug in piece three")

    response = piecewise(3, pieces(), None)

    async def run() -> list:
        got = []
        with pytest.raises(RuntimeError, match="piece three"):
            async for chunk in response.body_iterator:
                got.append(chunk)
        return got

    with caplog.at_level("ERROR", logger="smoothpath.service"):
        assert asyncio.run(run()) == [b"one", b"two"]
    logged = [r for r in caplog.records if "streamed answer" in r.getMessage()]
    assert len(logged) == 1 and logged[0].exc_info is not None and "piece three" in str(logged[0].exc_info[1])


def test_the_thread_writes_at_most_max_ahead_pieces_ahead_and_stops_when_the_answer_is_dropped():
    written = []

    def pieces():
        yield b"0"
        for i in range(1, 10_000):
            written.append(i)
            yield b"%d" % i

    response = piecewise(10_000, pieces(), None)

    async def run() -> int:
        it = response.body_iterator
        assert await it.__anext__() == b"0"
        await asyncio.sleep(0.2)  # the thread runs ahead, as far as it may
        ahead = len(written)
        await it.aclose()  # the client went away
        return ahead

    ahead = asyncio.run(run())
    assert 1 <= ahead <= MAX_AHEAD + 1
    time.sleep(0.2)
    assert len(written) <= ahead + 1  # it stopped (after the piece it was writing, at most)
