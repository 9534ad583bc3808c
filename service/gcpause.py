"""The cyclic garbage collector paused while a large answer is built (POST /plan/batch).

A batch of 10 000 items is a hundred thousand JSON objects parsed, then columns,
arrays and text: none of it holds a reference cycle, all of it is freed by reference
counting.  With the collector running, every 700 new containers start a collection
of the young ones, and each promotion of that many objects to an older generation
starts a scan of all of them again: for a batch, about as much CPU as reading its
columns.  :func:`paused` turns the collector off for the block and back on after it
if it was on (nested blocks and concurrent requests only keep it off longer; the
cyclic garbage of other requests meanwhile waits for the next collection).

What it saves (SMOOTHPATH_GC_PAUSE=off turns it off): 14 % of the server CPU of a
10 000-item batch, 274 against 320 ms per call (``make special-paths SPECIAL_ARGS="--rounds
5 --variants 'gc_pause off'"``: make bench figure 8's list batch, one worker, medians of 5
interleaved rounds; 2026-12-20, the 2-core development machine, the test suite running
beside it).
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["paused"]


@contextmanager
def paused(pause: bool = True) -> Iterator[None]:
    """The collector off inside the block (and on again after it, if it was on before); with
    ``pause`` false (SMOOTHPATH_GC_PAUSE=off) the block runs as it is."""
    if not pause:
        yield
        return
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
