"""glibc malloc thresholds for a worker that makes large numpy temporaries.

With glibc's defaults, an array above the mmap threshold (128 KiB at first, raised
as such arrays are freed, up to 32 MiB) is mapped and unmapped around each use,
and free memory above the trim threshold goes back to the kernel at once; either
way the next array of that size is faulted in again, page by page.  A batch of
10 000 queries (core.planners.batch) in a worker's own process takes 7.4 µs of wall time per
query with the thresholds set and 9.2 µs with glibc's defaults (7.3 against 8.7 µs of CPU:
20 % and 16 % saved; ``make bench`` figure 3, 2026-12-20, the 2-core development machine):
the page faults and system time of arrays mapped and unmapped on every call.  For
``make load``'s 100-item batches, whose arrays stay below glibc's thresholds, it saves 2 % of
the server CPU (``make special-paths``).  Setting both thresholds (setting
one only turns off glibc's adjustment of the other, which measured worse) keeps
such arrays on the heap: no faults, no system time, about 2 MB more resident.

``set_malloc_thresholds(mb)`` sets the mmap threshold to ``mb`` MiB and the trim
threshold to twice that (SMOOTHPATH_MALLOC_THRESHOLD_MB; 0 leaves glibc's
defaults).  It is process-wide, so the service calls it once per worker at
start-up; a program that calls core.planners.batch itself can call it too.  Elsewhere
than on glibc it does nothing and returns False.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import sys

__all__ = ["set_malloc_thresholds", "M_TRIM_THRESHOLD", "M_MMAP_THRESHOLD"]

logger = logging.getLogger("smoothpath.service")

#: mallopt parameters (glibc's malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: glibc refuses mmap thresholds above HEAP_MAX / 2: 32 MiB on 64-bit.
MAX_THRESHOLD_MB = 32


def _libc():
    if not sys.platform.startswith("linux"):
        return None
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        return libc if hasattr(libc, "mallopt") and hasattr(libc, "gnu_get_libc_version") else None
    except OSError:
        return None


def set_malloc_thresholds(mb: int) -> bool:
    """Set glibc's mmap threshold to ``mb`` MiB and its trim threshold to 2 ``mb`` MiB.

    Returns whether both were set (False for ``mb`` = 0, off glibc, or if mallopt refuses).
    """
    if not 0 <= mb <= MAX_THRESHOLD_MB:
        raise ValueError(f"mb must be in [0, {MAX_THRESHOLD_MB}], got {mb!r}")
    if mb == 0:
        return False
    libc = _libc()
    if libc is None:
        return False
    size = mb << 20
    ok = libc.mallopt(M_MMAP_THRESHOLD, ctypes.c_int(size)) == 1
    ok = libc.mallopt(M_TRIM_THRESHOLD, ctypes.c_int(2 * size)) == 1 and ok
    if not ok:
        logger.warning("mallopt refused the thresholds (%d MiB); glibc's defaults stay", mb)
    return ok
