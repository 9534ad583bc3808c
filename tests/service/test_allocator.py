"""smoothpath.service.allocator: glibc's malloc thresholds keep large numpy temporaries on the heap."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from smoothpath.service.allocator import MAX_THRESHOLD_MB, _libc, set_malloc_thresholds
from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
GLIBC = _libc() is not None

#: Page faults of three core.planners.batch.solve_batch calls of 20 000 queries (after one to warm up).
#: Smaller batches show less, and not always, since their temporaries are smaller: at the
#: benchmark's 10 000 queries (about 13 MB at the peak), 9300 faults with glibc's defaults in
#: two runs of three and 38 in the third (the heap then stayed below glibc's adapted trim
#: threshold), against 55 tuned.
_FAULTS = """
import json, math, resource, sys
import numpy as np
sys.path.insert(0, {root!r})
from smoothpath.service.allocator import set_malloc_thresholds
applied = set_malloc_thresholds({mb})
from smoothpath.core.planners.batch import solve_batch
from smoothpath.core.geometry.pose_table import PoseTable
from smoothpath.core.shapes.tuning import Limits, tune
table = PoseTable(tune(Limits(1.0, 1.0)))
rng = np.random.default_rng(1)
n = 20000
starts = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
goals = np.column_stack([rng.uniform(-20, 20, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
solve_batch(table, starts, goals)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(3):
    solve_batch(table, starts, goals)
print(json.dumps({{"applied": applied, "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before}}))
"""


def _faults(mb: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", _FAULTS.format(root=str(ROOT), mb=mb)],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    return json.loads(out.stdout)


@pytest.mark.skipif(not GLIBC, reason="mallopt is glibc's")
def test_thresholds_keep_a_batchs_arrays_from_faulting_in_again() -> None:
    default, tuned = _faults(0), _faults(32)
    assert default["applied"] is False and tuned["applied"] is True
    # measured: 17 700-19 900 faults with glibc's defaults (arrays mapped or trimmed and faulted in
    # again), about 1100 tuned
    assert default["faults"] > 500
    assert 10 * tuned["faults"] < default["faults"], (default, tuned)


def test_zero_leaves_the_defaults_and_bad_values_are_refused() -> None:
    assert set_malloc_thresholds(0) is False
    for bad in (-1, MAX_THRESHOLD_MB + 1):
        with pytest.raises(ValueError, match="mb must be"):
            set_malloc_thresholds(bad)


def test_each_worker_sets_them_at_start_up_unless_turned_off() -> None:
    for mb, expected in ((32, GLIBC), (0, False)):
        app = create_app(Settings(malloc_threshold_mb=mb))
        with TestClient(app):
            assert app.state.malloc_tuned is expected
