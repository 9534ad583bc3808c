"""Vectorised safeguarded Newton on brackets: every bracket of every query at once."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["rtsafe"]

#: ``f_df(x, i)``: f and df/dx at x for the brackets of index array i.
FDf = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

#: Up to this many brackets the bookkeeping runs in plain Python (the same operations, so the
#: same roots to the bit); f_df is still called with arrays.
FEW_BRACKETS = 24
#: A bracket whose last step was below this and whose next would be a bisection has stalled at
#: round-off (f is noise there: with a small slope, Newton's steps of 1e-16 / f' can stay above
#: xtol); it stops where it is instead of bisecting the bracket down to xtol (~40 steps).
STALL_STEP = 1e-12


def rtsafe(
    f_df: FDf, a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray, iters: int, xtol: float
) -> np.ndarray:
    """Roots in brackets [a, b] (1-D arrays, f(a) f(b) <= 0), all together.

    Newton safeguarded by bisection (Numerical Recipes' rtsafe): every bracket takes
    the same steps, at most ``iters``, until its step is below ``xtol``, f is 0
    exactly or it stalls at round-off (STALL_STEP); ``f_df(x, i)`` gives f and df/dx at x
    for the brackets of index array i (only the live ones are evaluated).  Returns the roots.
    """
    if a.size <= FEW_BRACKETS:
        return _rtsafe_few(f_df, a, b, fa, fb, iters, xtol)
    swap = fa > 0.0  # orient so that f(a) <= 0 <= f(b)
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    fa, fb = np.where(swap, fb, fa), np.where(swap, fa, fb)
    # start at the secant point (the linear interpolation of f), not the midpoint: Newton then
    # starts close to a simple root
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a - fa * (b - a) / (fb - fa)
    x = np.where(np.isfinite(x), x, 0.5 * (a + b))
    x = np.where(fa == 0.0, a, np.where(fb == 0.0, b, x))
    dx_old = np.abs(b - a)
    dx = dx_old.copy()
    every = np.arange(x.size)
    f, df = f_df(x, every)
    live = f != 0.0
    idx = live.nonzero()[0]
    # in-place masked updates (putmask) instead of np.where: the same values, fewer temporaries;
    # _rtsafe_few takes the same steps for a few brackets
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(iters):
            if idx.size == 0:
                break
            bis = (((x - b) * df - f) * ((x - a) * df - f) > 0.0) | (np.abs(2.0 * f) > np.abs(dx_old * df))
            stall = bis & (np.abs(dx) < STALL_STEP)  # at a root to round-off: stay and stop
            step = f / df  # Newton, or half the bracket where bis
            np.putmask(step, bis, 0.5 * (b - a))
            np.putmask(step, stall, 0.0)
            x_new = x - step
            np.putmask(x_new, bis & ~stall, a + step)
            np.putmask(dx_old, live, dx)
            np.putmask(dx, live, step)
            np.putmask(x, live, x_new)
            live &= ~(np.abs(step) < xtol)
            idx = live.nonzero()[0]
            if idx.size == 0:
                break
            fi, dfi = f_df(x[idx], idx)
            f[idx], df[idx] = fi, dfi
            xi = x[idx]
            a[idx] = np.where(fi < 0.0, xi, a[idx])
            b[idx] = np.where(fi > 0.0, xi, b[idx])
            moving = fi != 0.0
            live[idx] = moving
            idx = idx[moving]
    return x


def _div(f: float, df: float) -> float:
    """f / df as numpy divides (a zero divisor gives +-inf or nan, not an exception)."""
    if df != 0.0:
        return f / df
    if f != f or f == 0.0:
        return math.nan
    return math.copysign(math.inf, f) * math.copysign(1.0, df)


def _rtsafe_few(
    f_df: FDf, a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray, iters: int, xtol: float
) -> np.ndarray:
    """:func:`rtsafe` for a few brackets: the same steps, element by element in plain Python."""
    a, b, fa, fb = a.tolist(), b.tolist(), fa.tolist(), fb.tolist()
    n = len(a)
    x = [0.0] * n
    for k in range(n):
        if fa[k] > 0.0:  # orient so that f(a) <= 0 <= f(b)
            a[k], b[k], fa[k], fb[k] = b[k], a[k], fb[k], fa[k]
        ak, bk, fak, fbk = a[k], b[k], fa[k], fb[k]
        den = fbk - fak
        xk = ak - _div(fak * (bk - ak), den) if den != 0.0 else math.nan
        if not math.isfinite(xk):
            xk = 0.5 * (ak + bk)
        x[k] = ak if fak == 0.0 else (bk if fbk == 0.0 else xk)
    dx_old = [abs(bk - ak) for ak, bk in zip(a, b)]
    dx = list(dx_old)
    f, df = (v.tolist() for v in f_df(np.array(x), np.arange(n)))
    live = [v != 0.0 for v in f]
    idx = [k for k in range(n) if live[k]]
    for _ in range(iters):
        if not idx:
            break
        for k in idx:  # the non-live ones would not change
            xk, ak, bk, fk, dk = x[k], a[k], b[k], f[k], df[k]
            bis = (((xk - bk) * dk - fk) * ((xk - ak) * dk - fk) > 0.0) or (abs(2.0 * fk) > abs(dx_old[k] * dk))
            if bis and abs(dx[k]) < STALL_STEP:  # at a root to round-off: stay and stop (as rtsafe)
                dx_old[k] = dx[k]
                dx[k] = 0.0
                live[k] = False
                continue
            step = 0.5 * (bk - ak) if bis else _div(fk, dk)
            dx_old[k] = dx[k]
            dx[k] = step
            x[k] = ak + step if bis else xk - step
            if abs(step) < xtol:
                live[k] = False
        idx = [k for k in idx if live[k]]
        if not idx:
            break
        fi, dfi = (v.tolist() for v in f_df(np.array([x[k] for k in idx]), np.array(idx)))
        moving = []
        for k, fk, dk in zip(idx, fi, dfi):
            f[k], df[k] = fk, dk
            if fk < 0.0:
                a[k] = x[k]
            if fk > 0.0:
                b[k] = x[k]
            if fk != 0.0:
                moving.append(k)
            else:
                live[k] = False
        idx = moving
    return np.array(x)
