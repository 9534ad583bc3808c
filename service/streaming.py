"""A large answer sent while it is still being written (POST /plan/batch, the ``list`` format).

The list answer of a large batch is tens of megabytes of text: 17.8 MB for 10 000
items.  Written whole and then sent, the client starts reading only after the last
byte is written.  :func:`piecewise` sends it as the pieces of an iterator
(:func:`service.batch_text.list_pieces`) instead, with chunked transfer encoding:

* the first piece is written in the route's thread, before the answer starts, so an
  exception there is still answered by the error handler (an answer of one piece is
  a plain response with a Content-Length, as before; the route asks for one piece for
  an HTTP/1.0 request, which cannot read chunks);
* the later ones are written by one thread of the event loop's executor, at most
  ``MAX_AHEAD`` pieces ahead of the one being sent, and handed to the event loop,
  which sends each while the thread writes the next: the client (and the network)
  take in the first pieces while the last ones are written, and neither the loop
  nor a thread-pool hop per piece waits on the other.

With ``Accept-Encoding: gzip`` the pieces go through one gzip stream (the level of
:mod:`service.compression`), written by that thread too.  Each piece is written with
the cyclic collector paused (:mod:`service.gcpause`), not the time between them, so
a slow client never keeps the collector off.  When the client goes away the thread
stops after the piece it is writing.  An exception while a later piece is written
(a bug: the numbers were checked before the first) ends the answer short, and the
connection with it, so the client sees an incomplete answer, never a wrong one.

What it saves: 8 % of the time to the last byte of a 10 000-item list answer, 2 % of a
2000-item answer with 50 samples each, and about 20 MB of a worker's peak memory
(docs/batch.md has the figures).
"""

from __future__ import annotations

import asyncio
import logging
import threading
import zlib
from collections.abc import AsyncIterator, Iterator

from starlette.responses import Response, StreamingResponse

from .compression import GZIP_LEVEL, accepts_gzip, compressed
from .gcpause import paused

__all__ = ["piecewise", "MAX_AHEAD"]

logger = logging.getLogger("smoothpath.service")

#: Pieces written but not yet sent, at most (so at most this many pieces' bytes held at once
#: besides the one being sent, whatever the client's speed).
MAX_AHEAD = 4


def piecewise(
    count: int,
    pieces: Iterator[bytes],
    accept_encoding: str | None,
    pause_gc: bool = True,
    media_type: str = "application/json",
) -> Response:
    """The answer made of the ``count`` pieces of ``pieces``: a plain (maybe gzip-encoded)
    Response when there is one, else a chunked StreamingResponse whose first piece is written
    now (in the caller's thread) and the others while it is being sent."""
    first = next(pieces)
    if count <= 1:
        return compressed(first, accept_encoding, media_type)
    gzip = accepts_gzip(accept_encoding)
    headers = {"Vary": "Accept-Encoding"}
    if gzip:
        headers["Content-Encoding"] = "gzip"
    return StreamingResponse(_sent(_written(first, pieces, gzip, pause_gc)), media_type=media_type, headers=headers)


def _written(first: bytes, pieces: Iterator[bytes], gzip: bool, pause_gc: bool) -> Iterator[bytes]:
    """``first``, then the rest of ``pieces`` (each written with the collector paused), through
    one gzip stream when ``gzip``."""
    packer = zlib.compressobj(GZIP_LEVEL, zlib.DEFLATED, 31) if gzip else None  # wbits 31: gzip
    piece: bytes | None = first
    while piece is not None:
        if packer is None:
            yield piece
        else:
            out = packer.compress(piece)
            if out:
                yield out
        with paused(pause_gc):
            piece = next(pieces, None)
    if packer is not None:
        yield packer.flush()


async def _sent(steps: Iterator[bytes]) -> AsyncIterator[bytes]:
    """The items of ``steps``, each taken by one thread of the loop's executor (at most MAX_AHEAD
    ahead of this generator) and yielded in the loop as it arrives; an exception of ``steps`` is
    raised here.  Closed early (the client gone), the thread stops at its next piece."""
    loop = asyncio.get_running_loop()
    queue: asyncio.Queue = asyncio.Queue()
    room = threading.Semaphore(MAX_AHEAD)
    stop = threading.Event()
    done = object()

    def hand(item: object) -> None:
        try:
            loop.call_soon_threadsafe(queue.put_nowait, item)
        except RuntimeError:  # the loop is closed: nobody is waiting
            stop.set()

    def produce() -> None:
        try:
            for piece in steps:
                room.acquire()
                if stop.is_set():
                    return
                hand(piece)
            hand(done)
        except BaseException as exc:  # handed to the loop, raised there
            if not stop.is_set():
                hand(exc)

    loop.run_in_executor(None, produce)
    try:
        while True:
            piece = await queue.get()
            if piece is done:
                return
            if isinstance(piece, BaseException):
                # a bug (the numbers were checked before the first piece): the answer ends short
                logger.error(
                    "%s while writing a piece of a streamed answer; the answer ends short",
                    type(piece).__name__,
                    exc_info=piece,
                )
                raise piece
            room.release()
            yield piece
    finally:
        stop.set()
        room.release()  # a thread waiting for room sees the stop
