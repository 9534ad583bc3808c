"""Wrapping angles (rad) to [0, 2 pi) fast where their range is known."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["wrap_2pi"]

TWO_PI = 2.0 * math.pi


def wrap_2pi(x: np.ndarray) -> np.ndarray:
    """np.mod(x, 2 pi) for x in (-4 pi, 4 pi), to the bit, in about half its time.

    np.mod takes fmod, exact here (x, x - 2 pi or x + 2 pi), then adds 2 pi to a negative
    remainder; x + 0.0 turns -0.0 into np.mod's +0.0.  Outside that range it is wrong.
    """
    y = np.where(x < 0.0, x + TWO_PI, x + 0.0)  # [-2 pi, 0): x + 2 pi
    np.subtract(x, TWO_PI, out=y, where=x >= TWO_PI)  # [2 pi, 4 pi): fmod exact, no addition
    low = x < -TWO_PI
    if low.any():  # (-4 pi, -2 pi): (x + 2 pi) exact, + 2 pi
        y[low] = (x[low] + TWO_PI) + TWO_PI
    return y
