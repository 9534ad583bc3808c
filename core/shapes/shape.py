"""The transition shape: the tanh(c*tan) bump of the paper (Eqs. 7-10, App. B).

A transition from curvature ``k0`` to ``k1`` over arc length ``L`` is

    k(u) = k0 + (k1 - k0) * h(u / L),       u in [0, L]
    h(v) = (tanh(c * tan(pi*v - pi/2)) + 1) / 2,   v in [0, 1]

(NOTES.md, "Notation").  Everything the rest of the core needs from a shape is
behind :class:`TanhTanShape`: ``h`` and its first two derivatives on the
normalised interval, and their true maxima ``max_dh`` and ``max_d2h``
(NOTES.md points 3 and 4: the maximum of |k'| is ``a*c*d`` only for c >= 1, and
the maximum of |k''| is ``a*d^2*gamma(c)`` with gamma depending on c).  A
second shape family only has to provide the same attributes.

With ``t = tan(pi*v - pi/2)`` (so ``dt/dv = pi*(1+t^2)``):

    dh/dv   = (pi/2)   * c (1+t^2) sech^2(ct)
    d2h/dv2 = (pi^2/2) * 2c (1+t^2) sech^2(ct) (t - c (1+t^2) tanh(ct))

so for a transition of amplitude ``D = k1 - k0`` over ``L``:
``max|k'| = |D| * max_dh / L`` and ``max|k''| = |D| * max_d2h / L^2``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy.optimize import minimize_scalar

__all__ = ["TanhTanShape", "slope_factor", "bend_factor", "C_MIN", "C_MAX"]

#: Admissible range of the shape number c (dimensionless).
C_MIN = 0.2
C_MAX = 10.0
#: Absolute tolerance (in t) of the search for the maxima of the derivatives.
_T_XTOL = 1e-12


def _sech2(x: np.ndarray) -> np.ndarray:
    """sech^2(x) without overflow for large |x|."""
    e = np.exp(-2.0 * np.abs(x))
    return 4.0 * e / (1.0 + e) ** 2


def _slope_t(t, c):
    """c (1+t^2) sech^2(ct): dh/dv divided by pi/2, as a function of t."""
    return c * (1.0 + t * t) * _sech2(c * t)


def _bend_t(t, c):
    """2c (1+t^2) sech^2(ct) (t - c(1+t^2) tanh(ct)): d2h/dv2 / (pi^2/2)."""
    w = 1.0 + t * t
    return 2.0 * c * w * _sech2(c * t) * (t - c * w * np.tanh(c * t))


def _max_abs(fun: Callable[[np.ndarray | np.float64, float], np.ndarray], c: float) -> float:
    """Maximum over t >= 0 of |fun(t, c)| (both functions are even in |.|)."""
    t_hi = 10.0 + 20.0 / c
    t = np.linspace(0.0, t_hi, 8001)
    v = np.abs(fun(t, c))
    i = int(np.argmax(v))
    lo, hi = t[max(i - 1, 0)], t[min(i + 1, t.size - 1)]
    res = minimize_scalar(
        lambda x: -abs(float(fun(np.float64(x), c))), bounds=(lo, hi), method="bounded", options={"xatol": _T_XTOL}
    )
    return max(float(-res.fun), float(v[i]))


@lru_cache(maxsize=4096)
def slope_factor(c: float) -> float:
    """m(c) = max_t c(1+t^2) sech^2(ct)  (= c for c >= 1; NOTES.md point 4)."""
    if c >= 1.0:
        return float(c)
    return _max_abs(_slope_t, float(c))


@lru_cache(maxsize=4096)
def bend_factor(c: float) -> float:
    """gamma(c) = max_t |2c(1+t^2) sech^2(ct)(t - c(1+t^2) tanh(ct))| (point 3)."""
    return _max_abs(_bend_t, float(c))


class TanhTanShape:
    """The normalised transition h(v) = (tanh(c tan(pi v - pi/2)) + 1)/2.

    Parameters
    ----------
    c : float
        Shape number, dimensionless, in [C_MIN, C_MAX].

    Attributes
    ----------
    max_dh : float
        max over v of |dh/dv| = (pi/2) m(c).
    max_d2h : float
        max over v of |d2h/dv2| = (pi^2/2) gamma(c), computed on first use: the search for the
        shortest transition's c (core.shapes.tuning) builds a shape per candidate c and, without
        an acceleration bound, reads only max_dh.
    """

    family = "tanh_tan"
    __slots__ = ("_max_d2h", "c", "max_dh")

    def __init__(self, c: float) -> None:
        c = float(c)
        if not (C_MIN <= c <= C_MAX):
            raise ValueError(f"c must lie in [{C_MIN}, {C_MAX}], got {c}")
        self.c = c
        self.max_dh = 0.5 * math.pi * slope_factor(c)
        self._max_d2h: float | None = None

    @property
    def max_d2h(self) -> float:
        value = self._max_d2h
        if value is None:
            value = self._max_d2h = 0.5 * math.pi**2 * bend_factor(self.c)
        return value

    def __repr__(self) -> str:
        return f"TanhTanShape(c={self.c!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, TanhTanShape) and other.c == self.c

    def __hash__(self) -> int:
        return hash((self.family, self.c))

    @staticmethod
    def _t(v: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore", invalid="ignore"):
            return np.tan(np.pi * v - 0.5 * np.pi)

    def h(self, v: npt.ArrayLike) -> np.ndarray:
        """h(v) on [0, 1]; 0 before, 1 after.  Same shape as ``v``."""
        v = np.asarray(v, dtype=float)
        t = self._t(np.clip(v, 0.0, 1.0))
        out = 0.5 * (np.tanh(self.c * t) + 1.0)
        return np.where(v <= 0.0, 0.0, np.where(v >= 1.0, 1.0, out))

    def dh(self, v: npt.ArrayLike) -> np.ndarray:
        """dh/dv; exactly 0 at and outside the interval ends."""
        v = np.asarray(v, dtype=float)
        inside = (v > 0.0) & (v < 1.0)
        t = self._t(np.where(inside, v, 0.5))
        return np.where(inside, 0.5 * np.pi * _slope_t(t, self.c), 0.0)

    def h_derivs(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(h, dh/dv, d2h/dv2) at ``v >= 0`` in one pass, equal to :meth:`h`, :meth:`dh`, :meth:`d2h`.

        t = tan(pi v - pi/2), tanh(ct) and sech^2(ct) are shared between the three, with
        the same floating-point operations as the three methods (a test checks the values
        are identical).  Their masks are not needed: v is clipped to 1, and at v = 0 and
        v = 1, t = tan(-+pi/2) is about -+1.6e16 (finite), where tanh(ct) = -+1 and
        sech^2(ct) = 0 give h = 0 or 1 and zero derivatives exactly.
        """
        c = self.c
        t = np.tan(np.pi * np.minimum(v, 1.0) - 0.5 * np.pi)
        ct = c * t
        th = np.tanh(ct)
        e = np.exp(-2.0 * np.abs(ct))
        s2 = 4.0 * e / (1.0 + e) ** 2  # sech^2(ct), as _sech2
        cw = c * (1.0 + t * t)
        return (0.5 * (th + 1.0), (0.5 * np.pi) * (cw * s2), (0.5 * np.pi**2) * (((2.0 * cw) * s2) * (t - cw * th)))

    def d2h(self, v: npt.ArrayLike) -> np.ndarray:
        """d2h/dv2; exactly 0 at and outside the interval ends."""
        v = np.asarray(v, dtype=float)
        inside = (v > 0.0) & (v < 1.0)
        t = self._t(np.where(inside, v, 0.5))
        return np.where(inside, 0.5 * np.pi**2 * _bend_t(t, self.c), 0.0)
