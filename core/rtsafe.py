"""Vectorised safeguarded Newton on brackets: every bracket of every query at once."""

from __future__ import annotations

import numpy as np

__all__ = ["rtsafe"]


def rtsafe(f_df, a, b, fa, fb, iters: int, xtol: float):
    """Roots in brackets [a, b] (1-D arrays, f(a) f(b) <= 0), all together.

    Newton safeguarded by bisection (Numerical Recipes' rtsafe): every bracket takes
    the same steps, at most ``iters``, until its step is below ``xtol`` or f is 0
    exactly; ``f_df(x, i)`` gives f and df/dx at x for the brackets of index array i
    (only the live ones are evaluated).  Returns the roots.
    """
    swap = fa > 0.0                              # orient so that f(a) <= 0 <= f(b)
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
    # in-place masked updates (putmask) instead of np.where: the same values, fewer temporaries
    # (these arrays are small and each numpy call's overhead dominates)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(iters):
            if idx.size == 0:
                break
            bis = (((x - b) * df - f) * ((x - a) * df - f) > 0.0) | (np.abs(2.0 * f) > np.abs(dx_old * df))
            step = f / df                                 # Newton, or half the bracket where bis
            np.putmask(step, bis, 0.5 * (b - a))
            x_new = x - step
            np.putmask(x_new, bis, a + step)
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
