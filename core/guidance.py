"""The guidance law at constant speed, comfort speed and the paper's Eq. (6) terms.

At constant speed v along a path with curvature k(s):
turn rate = v k (rad/s), lateral acceleration = v^2 k (m/s^2) and lateral
jerk = v^3 k' (m/s^3), at time t = s / v.  Given comfort limits on |lateral
acceleration| and |lateral jerk|, the largest admissible constant speed is
min(v_max, sqrt(a_max / max|k|), cbrt(j_max / max|k'|)).

Cost terms of Eq. (6) for the path at speed v (tangential acceleration and jerk
are zero at constant speed):
int a_N^2 dt = v^3 int k^2 ds,  int J_N^2 dt = v^5 int k'^2 ds,
int (dtheta/dt)^2 dt = v int k^2 ds, duration T = length / v.
The integrals over s are exact per segment: for a transition k0 -> k1 over L,
int k^2 = L (k0^2 + k0 D + D^2 I2) and int k'^2 = D^2 J / L, with D = k1 - k0,
I2 = int_0^1 h^2 dv and J = int_0^1 (dh/dv)^2 dv computed once per shape; for a ramp,
by core.ramp_quadrature.square_integrals.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import cast

import numpy as np

from .geometry.path import Path, true_maxima
from .shapes.quadrature import heading_nodes
from .shapes.ramp_quadrature import square_integrals
from .shapes.ramp_shape import RampShape
from .shapes.shape import TanhTanShape

__all__ = ["comfort_speed", "guidance", "cost_terms", "shape_integrals"]


@lru_cache(maxsize=256)
def _integrals(shape: TanhTanShape) -> tuple[float, float]:
    v, w, _ = heading_nodes(shape)
    return float(np.sum(w * shape.h(v) ** 2)), float(np.sum(w * shape.dh(v) ** 2))


def shape_integrals(shape: TanhTanShape) -> tuple[float, float]:
    """(I2, J) = (int_0^1 h^2 dv, int_0^1 (dh/dv)^2 dv) for the shape."""
    return _integrals(shape)


def comfort_speed(
    path: Path, speed: float, max_lateral_accel: float | None = None, max_lateral_jerk: float | None = None
) -> float:
    """Largest constant speed (m/s) <= ``speed`` within the comfort limits."""
    m = true_maxima(path)
    v = speed
    if max_lateral_accel is not None and m["curvature"] > 0:
        v = min(v, math.sqrt(max_lateral_accel / m["curvature"]))
    if max_lateral_jerk is not None and m["curvature_rate"] > 0:
        v = min(v, (max_lateral_jerk / m["curvature_rate"]) ** (1.0 / 3.0))
    return v


def guidance(samples: dict, s: np.ndarray, v: float) -> dict:
    """Time law at speed v (m/s) from path samples at arc lengths s (m)."""
    k = samples["curvature"]
    return {
        "t": s / v,
        "turn_rate": v * k,
        "lateral_accel": v * v * k,
        "lateral_jerk": v**3 * samples["curvature_rate"],
    }


def cost_terms(path: Path, v: float) -> dict:
    """Terms of Eq. (6) at constant speed v: integrals over time and the duration."""
    ik2 = ikp2 = 0.0
    integrals: tuple[float, float] | None = None  # (I2, J) of the shape, once a transition needs them
    for g in path.segments:
        k0 = g.curvature_start
        if g.kind == "transition":
            if integrals is None:
                integrals = shape_integrals(cast(TanhTanShape, path.shape))  # transitions: the bump's shape
            I2, J = integrals
            D = g.curvature_end - k0
            ik2 += g.length * (k0 * k0 + k0 * D + D * D * I2)
            ikp2 += D * D * J / g.length
        elif g.kind == "ramp":  # closed forms of core.ramp_quadrature
            shape = cast(RampShape, path.shape)  # a path of ramps has the ramp's shape
            a, b = square_integrals(shape, k0, g.curvature_end, g.length, cast(float, g.ramp_length))
            ik2 += a
            ikp2 += b
        else:
            ik2 += k0 * k0 * g.length
    return {
        "lateral_accel_squared": v**3 * ik2,
        "lateral_jerk_squared": v**5 * ikp2,
        "turn_rate_squared": v * ik2,
        "duration": path.length / v,
    }
