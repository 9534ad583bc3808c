"""The planned items of a POST /plan/batch answer as arrays (:class:`Planned`), which
:mod:`service.batch_writer` and :mod:`service.batch_text` write as JSON."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Planned"]


@dataclass
class Planned:
    """The planned items of a batch (rows r = 0 .. m-1, in item order; ``index[r]`` is the item).

    Padded per row: segments (``seg_mask`` (m, P), kind, s0, length, k0, k1) and turns
    (``turn_mask`` (m, 3), angle, left, kind, peak); per row: ``word`` (list of str),
    ``length``, ``dubins_word`` (list of str), ``dubins_length``, ``params`` (m, 5: c,
    transition_length, max_curvature, max_curvature_rate, max_curvature_accel), the
    checks (dict of arrays), ``solve_ms``; ``samples`` and ``guidance`` (dicts of flat
    arrays with ``sample_offsets``) when asked.
    """

    index: np.ndarray
    word: list
    length: np.ndarray
    dubins_word: list
    dubins_length: np.ndarray
    params: np.ndarray
    seg_mask: np.ndarray
    seg_kind: np.ndarray
    seg_s0: np.ndarray
    seg_length: np.ndarray
    seg_k0: np.ndarray
    seg_k1: np.ndarray
    turn_mask: np.ndarray
    turn_angle: np.ndarray
    turn_left: np.ndarray
    turn_kind: np.ndarray
    turn_peak: np.ndarray
    checks: dict
    solve_ms: np.ndarray
    samples: dict | None = None
    guidance: dict | None = None
    sample_offsets: np.ndarray | None = None
    extra: dict = field(default_factory=dict)
