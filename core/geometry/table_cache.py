"""The cache of pose tables: one per normalised shape, of the tuning's family, bounded (LRU).

A pose table (``core.geometry.pose_table``, ``core.geometry.ramp_table``) is an immutable
object handed to the solvers; this cache builds each once (the first request of a shape pays
for it) and hands the same table to every thread.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import cast

from ..shapes.ramp_tuning import RampTuning
from ..shapes.tuning import Tuning
from .pose_table import PoseTable
from .ramp_table import RampPoseTable

__all__ = ["PoseTableCache"]


def _new_table(tuning: Tuning | RampTuning) -> PoseTable:
    """The pose table of the tuning's family (the ramp's from core.ramp_table)."""
    if getattr(tuning, "family", "bump") == "ramp":
        return RampPoseTable(cast(RampTuning, tuning))
    return PoseTable(cast(Tuning, tuning))


class PoseTableCache:
    """Bounded LRU of :class:`PoseTable` keyed by the normalised shape; thread-safe."""

    def __init__(self, maxsize: int = 32) -> None:
        if maxsize < 1:
            raise ValueError("maxsize must be >= 1")
        self.maxsize = maxsize
        self._tables: OrderedDict[tuple, PoseTable] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, tuning: Tuning | RampTuning) -> PoseTable:
        key = tuning.key
        with self._lock:
            table = self._tables.get(key)
            if table is not None:
                self._tables.move_to_end(key)
                self.hits += 1
                return table.with_tuning(tuning)
            self.misses += 1
        table = _new_table(tuning)
        with self._lock:
            self._tables[key] = table
            self._tables.move_to_end(key)
            while len(self._tables) > self.maxsize:
                self._tables.popitem(last=False)
        return table

    def stats(self) -> dict:
        with self._lock:
            return {"hits": self.hits, "misses": self.misses, "size": len(self._tables), "maxsize": self.maxsize}
