"""Independent checks of a planned path: end errors and bounds.

The end pose is re-integrated from the returned segment list alone
(``core.geometry.path.reintegrate``: closed forms and direct quadrature of the shape,
not the pose table), and the maxima are the exact maxima over the segments.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .geometry.path import Path, reintegrate, true_maxima
from .shapes.tuning import Tuning

__all__ = ["path_checks", "BOUND_RTOL", "END_ERROR_RTOL", "end_error_limit", "end_missed"]

#: Relative slack when comparing a reached maximum with its bound.
BOUND_RTOL = 1e-9
#: The accuracy the service promises: the re-integrated end within this of the scale (the
#: larger of the turning radius and the path length, m) of the goal's position, and within
#: this (rad) of its heading.  The solvers hit the goal to round-off (about 1e-14 of the
#: scale); an answer that misses it by more is wrong, and is never sent (core.errors.SolverFailure).
END_ERROR_RTOL = 1e-9


def end_error_limit(k_max: float, length: float) -> float:
    """Largest end position error (m) of a right answer: END_ERROR_RTOL of max(1 / k_max, length)."""
    return END_ERROR_RTOL * max(1.0 / k_max, length)


def end_missed(checks: dict, k_max: float, length: float) -> str | None:
    """Why the checks of a path of ``length`` (m) show that it misses its goal (END_ERROR_RTOL), or
    None when it does not (a NaN error misses too)."""
    err, herr = checks["end_position_error"], checks["end_heading_error"]
    if err <= end_error_limit(k_max, length) and herr <= END_ERROR_RTOL:
        return None
    return f"the re-integrated end misses the goal by {err:.3g} m, {herr:.3g} rad"


def _angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2.0 * math.pi))


def path_checks(path: Path, goal: Sequence[float], tuning: Tuning) -> dict:
    """End errors (m, rad) against ``goal`` and maxima against the limits in force.

    Errors are measured in the frame of the start: the displacement re-integrated from the
    origin against the goal's from the start (exact for nearby floats), so they do not include
    the rounding of large absolute coordinates.
    """
    sx, sy, sth = path.start
    dx, dy, th = reintegrate(path, (0.0, 0.0, sth))
    err = math.hypot(dx - (goal[0] - sx), dy - (goal[1] - sy))
    m = true_maxima(path)
    lim = tuning.limits
    both_omitted = lim.max_curvature_rate is None and lim.max_curvature_accel is None
    ok = m["curvature"] <= tuning.k_max * (1 + BOUND_RTOL)
    # A bound is checked when given, or implied (both omitted); one omitted alone is unbounded.
    if lim.max_curvature_rate is not None or both_omitted:
        ok = ok and m["curvature_rate"] <= tuning.max_curvature_rate * (1 + BOUND_RTOL)
    if lim.max_curvature_accel is not None or both_omitted:
        ok = ok and m["curvature_accel"] <= tuning.max_curvature_accel * (1 + BOUND_RTOL)
    return {
        "end_position_error": err,
        "end_heading_error": _angle_diff(th, goal[2]),
        "max_abs_curvature": m["curvature"],
        "max_abs_curvature_rate": m["curvature_rate"],
        "max_abs_curvature_accel": m["curvature_accel"],
        "within_limits": bool(ok),
    }
