"""An /plan answer's path re-integrated from its ``segments`` alone, by the documented laws.

No code of core's: each segment's curvature is evaluated on a fine grid from the laws of
docs/how-it-works.md and docs/ramp.md -- a line or an arc its constant ``curvature_start``; a
bump ``transition`` k0 + (k1 - k0) h(u/L), h(v) = (tanh(c tan(pi v - pi/2)) + 1)/2; a ``ramp``
k0 + S int b, k' = S b with S = (k1 - k0)/(L - r), b the unit bump beta over the ramp length r at
each end and 1 between (the three pieces each on a grid of its own: r can be far shorter than L)
-- and the heading and position by composite Simpson (scipy's cumulative_simpson).  Also the
largest |k| and, on the transitions, the largest |k'| and |k''| by finite differences on the same
grids (about 1e-6 and 1e-3 relative: enough to catch a bound exceeded, not to certify one).

:func:`random_case` draws the seeded random requests that tests/service/test_independent_checks.py
and ``make verify`` check with it: a tuning (k_max log-uniform over two decades, a rate bound, an
acceleration bound, c, the family) and poses of five kinds (near, farther, far, straight ahead or
the start itself, tiny offsets), some with via points.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import cumulative_simpson

__all__ = ["unit_bump", "reintegrate", "path_points", "position_at", "random_case", "check_answer", "POINTS"]

#: Grid points per segment (per piece of a ramp).
POINTS = 4001


def unit_bump(x: np.ndarray, c: float) -> np.ndarray:
    """The unit bump (tanh(c tan(pi x - pi/2)) + 1) / 2 on [0, 1]: 0 before, 1 after."""
    x = np.clip(x, 0.0, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        out = (np.tanh(c * np.tan(math.pi * x - math.pi / 2)) + 1.0) / 2.0
    return np.where(x <= 0.0, 0.0, np.where(x >= 1.0, 1.0, out))


def _pieces(seg: dict, length: float | None = None) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """(arc length grid from the segment's start, curvature there, is a transition) of each piece of
    ``seg``, cut at ``length`` when given (a line or an arc only)."""
    L, k0, k1, kind = seg["length"], seg["curvature_start"], seg["curvature_end"], seg["kind"]
    if kind in ("line", "arc"):
        u = np.linspace(0.0, L if length is None else length, POINTS)
        return [(u, np.full(u.size, k0), False)]
    assert length is None, "a via point on a transition is not cut here"
    c = seg["c"]
    if kind == "transition":
        u = np.linspace(0.0, L, POINTS)
        return [(u, k0 + (k1 - k0) * unit_bump(u / L, c), True)]
    assert kind == "ramp", kind
    r = seg.get("ramp_length") or 0.0
    S = (k1 - k0) / (L - r)
    if r <= 0.0:  # the clothoid
        u = np.linspace(0.0, L, POINTS)
        return [(u, k0 + S * u, True)]
    u1 = np.linspace(0.0, r, POINTS)
    ka = k0 + S * cumulative_simpson(unit_bump(u1 / r, c), x=u1, initial=0.0)
    u2 = np.linspace(r, L - r, POINTS)
    kb = ka[-1] + S * (u2 - r)
    u3 = np.linspace(L - r, L, POINTS)
    kc = kb[-1] + S * cumulative_simpson(unit_bump((L - u3) / r, c), x=u3, initial=0.0)
    return [(u1, ka, True), (u2, kb, True), (u3, kc, True)]


def reintegrate(start, segments) -> tuple[tuple[float, float, float], dict[str, float]]:
    """(end pose (x, y, heading), {"curvature", "curvature_rate", "curvature_accel": largest
    magnitudes}) of the path of ``segments`` (an answer's list) from ``start`` (x, y, heading)."""
    x, y, th = (float(v) for v in start)
    top = {"curvature": 0.0, "curvature_rate": 0.0, "curvature_accel": 0.0}
    for seg in segments:
        for u, k, transition in _pieces(seg):
            if u[-1] <= u[0]:
                continue
            top["curvature"] = max(top["curvature"], float(np.abs(k).max()))
            if transition:
                d1 = np.gradient(k, u)
                d2 = np.gradient(d1, u)
                top["curvature_rate"] = max(top["curvature_rate"], float(np.abs(d1[2:-2]).max()))
                top["curvature_accel"] = max(top["curvature_accel"], float(np.abs(d2[4:-4]).max()))
            x, y, th = _advance(x, y, th, u - u[0], k)
    return (x, y, th), top


def _advance(x: float, y: float, th: float, u: np.ndarray, k: np.ndarray) -> tuple[float, float, float]:
    px, py, h = _trace(x, y, th, u, k)
    return float(px[-1]), float(py[-1]), float(h[-1])


def _trace(x: float, y: float, th: float, u: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, ...]:
    """(x, y, heading) at every point of the grid ``u`` (from 0) of curvature ``k``."""
    h = th + cumulative_simpson(k, x=u, initial=0.0)
    px = x + cumulative_simpson(np.cos(h), x=u, initial=0.0)
    py = y + cumulative_simpson(np.sin(h), x=u, initial=0.0)
    return px, py, h


def path_points(start, segments) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, curvature) at the grid points of every segment of the path (POINTS per piece), in
    path order: the dense path a clearance check measures."""
    x, y, th = (float(v) for v in start)
    xs, ys, ks = [np.array([x])], [np.array([y])], [np.array([0.0])]
    for seg in segments:
        for u, k, _ in _pieces(seg):
            if u[-1] <= u[0]:
                continue
            px, py, h = _trace(x, y, th, u - u[0], k)
            xs.append(px[1:])
            ys.append(py[1:])
            ks.append(k[1:])
            x, y, th = float(px[-1]), float(py[-1]), float(h[-1])
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ks)


def position_at(start, segments, s: float) -> tuple[float, float] | None:
    """(x, y) of the path at arc length ``s``, or None when ``s`` falls inside a transition."""
    x, y, th = (float(v) for v in start)
    for seg in segments:
        end = seg["s0"] + seg["length"]
        if end <= s:
            for u, k, _ in _pieces(seg):
                if u[-1] > u[0]:
                    x, y, th = _advance(x, y, th, u - u[0], k)
            continue
        part = s - seg["s0"]
        if part > 0.0:
            if seg["kind"] not in ("line", "arc"):
                return None
            ((u, k, _),) = _pieces(seg, part)
            x, y, th = _advance(x, y, th, u, k)
        break
    return x, y


def random_case(rng: np.random.Generator, via: bool = True) -> dict:
    """A seeded random /plan request (see the module docstring)."""
    k = float(np.exp(rng.uniform(math.log(0.05), math.log(5.0))))
    limits: dict = {"max_curvature": k}
    if rng.random() < 0.8:
        limits["max_curvature_rate"] = float(k * k * np.exp(rng.uniform(math.log(0.05), math.log(20.0))))
    if rng.random() < 0.4:
        limits["max_curvature_accel"] = float(k**3 * np.exp(rng.uniform(math.log(0.1), math.log(50.0))))
    shape: dict = {"family": "ramp" if rng.random() < 0.35 else "bump"}
    if rng.random() < 0.3:
        shape["c"] = float(rng.uniform(0.3, 3.0))
    R = 1.0 / k
    kind = int(rng.integers(5))
    s = rng.uniform(-50.0, 50.0, 2) * R
    th = float(rng.uniform(-math.pi, math.pi))
    ahead = np.array([math.cos(th), math.sin(th)])
    if kind == 0:  # near
        g = s + rng.uniform(-3.0, 3.0, 2) * R
    elif kind == 1:
        g = s + rng.uniform(-15.0, 15.0, 2) * R
    elif kind == 2:  # far
        g = s + rng.uniform(-100.0, 100.0, 2) * R
    elif kind == 3:  # straight ahead, or the start itself
        g = s + (rng.uniform(0.0, 20.0) * R if rng.random() < 0.7 else 0.0) * ahead
    else:  # tiny offsets
        g = s + rng.normal(0.0, 1e-3, 2) * R
    tg = th if kind == 3 and rng.random() < 0.7 else float(rng.uniform(-math.pi, math.pi))
    body = {
        "start": {"x": float(s[0]), "y": float(s[1]), "heading": th},
        "goal": {"x": float(g[0]), "y": float(g[1]), "heading": tg},
        "limits": limits,
        "shape": shape,
        "sampling": {"count": 2},
    }
    if via and rng.random() < 0.2:
        body["waypoints"] = [
            {"x": float(w[0]), "y": float(w[1])}
            for w in (s + rng.uniform(-20.0, 20.0, 2) * R for _ in range(int(rng.integers(1, 4))))
        ]
    return body


#: Tolerances of check_answer: the goal and via points to this of the scale (the larger of the
#: turning radius and the path length), the heading to this (rad), |k| to this relative; the rate
#: and acceleration by finite differences to RATE_RTOL and ACCEL_RTOL relative.
END_RTOL = 1e-9
HEAD_TOL = 1e-9
CURVATURE_RTOL = 1e-9
RATE_RTOL = 1e-4
ACCEL_RTOL = 1e-3


def check_answer(body: dict, answer: dict) -> list[str]:
    """What is wrong with ``answer`` (a /plan answer of ``body``, local frame), by independent
    re-integration: an empty list when it reaches the goal and its via points and keeps its bounds."""
    st, gl, lim = body["start"], body["goal"], body["limits"]
    start = (st["x"], st["y"], st["heading"])
    end, top = reintegrate(start, answer["segments"])
    k = lim["max_curvature"]
    scale = max(1.0 / k, answer["length"])
    out = []
    e_pos = math.hypot(end[0] - gl["x"], end[1] - gl["y"]) / scale
    e_head = abs(math.remainder(end[2] - gl["heading"], 2 * math.pi))
    if not (e_pos <= END_RTOL and e_head <= HEAD_TOL):
        out.append(f"the re-integrated end misses the goal by {e_pos:.3g} of the scale and {e_head:.3g} rad")
    for w, s in zip(body.get("waypoints") or [], answer.get("waypoint_s") or []):
        at = position_at(start, answer["segments"], s)
        if at is not None and not math.hypot(at[0] - w["x"], at[1] - w["y"]) / scale <= END_RTOL:
            out.append(f"via point ({w['x']}, {w['y']}) missed at s = {s}: {at}")
    if not top["curvature"] <= k * (1 + CURVATURE_RTOL):
        out.append(f"|k| reaches {top['curvature']} > {k}")
    rate, accel = lim.get("max_curvature_rate"), lim.get("max_curvature_accel")
    if rate is not None and not top["curvature_rate"] <= rate * (1 + RATE_RTOL):
        out.append(f"|k'| reaches {top['curvature_rate']} > {rate}")
    if accel is not None and not top["curvature_accel"] <= accel * (1 + ACCEL_RTOL):
        out.append(f"|k''| reaches {top['curvature_accel']} > {accel}")
    return out
